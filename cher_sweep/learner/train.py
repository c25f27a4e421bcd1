"""run_training(): the DDPG + HER / CHER / HEREBP loop (docs/algorithm.md A4, A9, A10).

Runs without Ray. The sweep layer wraps it; ``python -m cher_sweep.train`` runs it alone.

    epochs → cycles: rollout → store → normaliser update → n_batches × (sample → select) → n_batches updates → polyak
           → test rollouts → report(metrics, state)
"""

from __future__ import annotations

import os
import platform
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch

from .. import metrics as M
from ..metrics import to_json
from ..config import TrainConfig
from ..schema import ConfigError
from .ddpg import DDPG, NonFiniteError, exploration_actions
from .envs import RewardFn, cli_config, env_spec, make_env, rng_state, set_rng_state
from .replay import ReplayBuffers
from .rollout import Rollouts
from .stepping import make_stepper
from .seeding import generator, int_seeds
from .selection import make_selector
from ..cli import ArgumentParser

# report(metrics, state): state() builds the whole-run state dict on demand, so a
# reporter that does not checkpoint this epoch pays nothing for it.
Report = Callable[[dict[str, Any], Callable[[], dict]], None]

STATE_VERSION = 2  # 2: the running test-success sum (test/success_auc)


class TrainingError(RuntimeError):
    """The run cannot go on (non-finite values, bad restore state); the message says where."""


@dataclass(frozen=True)
class _TrainStats:
    """What an epoch's training cycles leave for its metrics."""
    success: list[np.ndarray]  # per cycle: (n_envs,) train success at the last step
    loss_q: torch.Tensor       # (cycles · batches,) critic losses
    loss_pi: torch.Tensor      # (cycles · batches,) actor losses
    q: torch.Tensor            # (cycles · batches · batch rows, 1) Q of the updated batches
    select_s: float            # seconds in buffers.sample (candidates, selection, reward)


@dataclass(frozen=True)
class _TestStats:
    """Means over an epoch's test rollouts."""
    success: float       # test/success_rate
    mean_q: float        # test/mean_Q
    met_at_reset: float  # share of episodes whose goal was already met at t = 0


def machine() -> dict[str, str]:
    """What a run's floats depend on beside its code, config and seed: the CPU, and the kernel set torch
    picked for it (at one thread, as ``Learner`` runs). CPUs whose kernels differ (AVX2, AVX512) may round a
    matmul differently, so a seed gives its curve bit for bit on the same kind of CPU, not on every one."""
    cpu = platform.processor()
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next((line.split(":", 1)[1].strip() for line in f if line.startswith("model name")), cpu)
    except OSError:
        pass
    return {"arch": platform.machine(), "cpu": cpu, "torch_kernels": torch.backends.cpu.get_cpu_capability()}


class Learner:
    """Everything a run holds; ``state_dict`` covers all of it for bit-exact resumption."""

    def __init__(self, cfg: TrainConfig):
        self.cfg = cfg
        if cfg.device == "cuda" and not torch.cuda.is_available():  # before the envs are built
            raise ConfigError("device", "cuda", "allowed: cpu (no CUDA device is visible)")
        torch.set_num_threads(1)  # one CPU per trial; parallelism comes from Tune
        envs = [make_env(cfg.env) for _ in range(cfg.n_envs)]
        test_envs = [make_env(cfg.env) for _ in range(cfg.n_envs)]
        self.spec = spec = env_spec(cfg.env, envs[0])
        # Env j of the evaluator gets the same seed as training env j (A10).
        for env, test_env, s in zip(envs, test_envs, int_seeds(cfg.seed, "envs", cfg.n_envs)):
            env.reset(seed=s)
            test_env.reset(seed=s)
        self.envs, self.test_envs = envs, test_envs
        self.T = T = spec.T
        gamma = 1.0 - 1.0 / T if cfg.ddpg.gamma == "auto" else cfg.ddpg.gamma
        tgen = torch.Generator().manual_seed(int_seeds(cfg.seed, "torch", 1)[0])
        self.agent = DDPG(spec.obs_dim, spec.goal_dim, spec.act_dim, cfg.ddpg, gamma, tgen, cfg.device,
                          cfg.workers)
        self.reward = RewardFn(envs[0], cfg.env, cfg.legacy_pen_reward)
        # test/met_at_reset asks whether a goal is really met: Pen's legacy batched reward is what the
        # learner may train on, not the truth (and it indexes row 2, so fails on fewer than 3 envs).
        self.goal_met = RewardFn(envs[0], cfg.env)
        # Never allocate beyond what the run stores: the paper's runs never fill the buffer (A7).
        self.buffers = ReplayBuffers(cfg.workers, cfg.buffer_size // T, T,
                                     {"o": spec.obs_dim, "ag": spec.goal_dim, "g": spec.goal_dim, "u": spec.act_dim})
        self.selector = make_selector(cfg, T)
        dims = (spec.obs_dim, spec.goal_dim, spec.act_dim)
        self.rollouts = Rollouts(make_stepper(envs, cfg.env_backend, cfg.env), T, *dims)
        self.test_rollouts = Rollouts(make_stepper(test_envs, cfg.env_backend, cfg.env, note=False), T, *dims)
        self.rng = {k: generator(cfg.seed, k) for k in ("exploration", "sampling", "selection")}
        self.epoch = 0
        self.counters = {M.ENV_STEPS: 0, M.TEST_ENV_STEPS: 0, M.GRAD_STEPS: 0, M.EPISODES: 0, M.TIME_S: 0.0,
                         M.CPU_TIME_S: 0.0}
        self.test_success_sum = 0.0  # Σ of test/success_rate over the epochs so far (for the running AUC)

    # ---- one epoch ---------------------------------------------------------------
    def _explore(self, o: np.ndarray, g: np.ndarray) -> np.ndarray:
        c = self.cfg
        return exploration_actions(self.agent.act(o, g), self.rng["exploration"], c.noise_eps, c.random_eps,
                                   self.agent.max_u)

    def _per_worker(self, a: np.ndarray) -> np.ndarray:
        """(N, ...) episodes → (W, R, ...): env j belongs to worker j // R."""
        return a.reshape((self.cfg.workers, self.cfg.rollouts_per_worker) + a.shape[1:])

    def run_epoch(self) -> dict[str, Any]:
        """One epoch: the training cycles, then the test rollouts, then their metrics.

        The steps run in this order on purpose: each consumes the generators and env states the
        next one starts from, so the same seed gives the same curve bit for bit (and a restored
        run continues it).
        """
        self.epoch += 1
        t0, c0 = time.perf_counter(), time.process_time()
        self.selector.on_epoch_start(self.epoch)
        self.rollouts.regenerated = self.test_rollouts.regenerated = 0
        train = self._train_cycles()
        test = self._evaluate()
        # The epoch's wall time covers training and evaluation, not building the metrics.
        epoch_s = time.perf_counter() - t0
        self.counters[M.TIME_S] += epoch_s
        # This process's CPU time (one torch thread): what the epoch cost in core time, however many other
        # processes share the cores. A run restored from a checkpoint without it cannot know its total.
        if M.CPU_TIME_S in self.counters:
            self.counters[M.CPU_TIME_S] += time.process_time() - c0
        self.test_success_sum += test.success
        return self._epoch_metrics(train, test, epoch_s)

    def _timed_sample(self, k: int, **kw) -> tuple[dict[str, np.ndarray], float]:
        """buffers.sample(k, ...) with this run's selector, generators and reward; and its seconds
        (selection's share of the epoch, metrics.SELECT_TIME_S)."""
        cfg, ts = self.cfg, time.perf_counter()
        batch = self.buffers.sample(k, self.selector, self.rng["sampling"], self.rng["selection"], cfg.future_p,
                                    self.reward, **kw)
        return batch, time.perf_counter() - ts

    def _train_cycles(self) -> _TrainStats:
        """cfg.cycles × (rollout → store → normaliser update → cfg.batches updates → polyak).

        Raises NonFiniteError when a loss is not finite, before the test rollouts run.
        """
        cfg, agent, sel = self.cfg, self.agent, self.selector
        select_s = 0.0
        train_success, losses_q, losses_pi, q_vals = [], [], [], []
        for _cycle in range(cfg.cycles):
            ep = self.rollouts.run(self._explore)
            train_success.append(ep["success"])
            stored = {k: self._per_worker(ep[k]) for k in ("o", "ag", "g", "u")}
            slots = self.buffers.store(stored, self.rng["sampling"])
            sel.on_store(slots, stored["ag"])
            self.counters[M.ENV_STEPS] += cfg.n_envs * self.T
            self.counters[M.EPISODES] += cfg.n_envs
            # Normaliser: R·T relabelled samples per worker from its new episodes (A5), or CHER's selection (B2).
            nb, dt = self._timed_sample(cfg.rollouts_per_worker * self.T, from_slots=slots)
            select_s += dt
            agent.update_normalizers(nb["o"], nb["g"])
            # The cycle's batches first, then its updates. Sampling reads only the replay, the selector and
            # the sampling/selection generators, none of which an update touches, so these are the batches
            # (and stream positions) that sampling before each update gives; drawn together, they skip the
            # cold caches that each update leaves for the sampler (and each sampler call for the update).
            ts = time.perf_counter()
            batches = self.buffers.sample_batches(cfg.batches, cfg.batch_size, sel, self.rng["sampling"],
                                                  self.rng["selection"], cfg.future_p, self.reward)
            select_s += time.perf_counter() - ts
            cyc_q = []
            for batch in batches:
                out = agent.update(batch)
                losses_q.append(out["loss_q"])
                losses_pi.append(out["loss_pi"])
                cyc_q.append(out["q"])
            agent.polyak_update()
            q_vals.append(torch.cat(cyc_q))
            self.counters[M.GRAD_STEPS] += cfg.batches
        lq, lpi = torch.stack(losses_q), torch.stack(losses_pi)
        for name, v in (("critic loss", lq), ("actor loss", lpi)):
            if not torch.isfinite(v).all():
                raise NonFiniteError(name)
        return _TrainStats(train_success, lq, lpi, torch.cat(q_vals), select_s)

    def _evaluate(self) -> _TestStats:
        """cfg.test_rollouts deterministic rollouts of the current policy on the test envs (A10)."""
        cfg, agent = self.cfg, self.agent
        test_success, test_q, test_met = [], [], []

        def act_test(o, g):
            return agent.act(o, g, with_q=True, target=cfg.ddpg.test_with_polyak)

        for _ in range(cfg.test_rollouts):
            te = self.test_rollouts.run(act_test, with_q=True)
            test_success.append(te["success"])
            test_q.append(te["mean_q"])
            test_met.append(self.goal_met(te["ag"][:, 0], te["g"][:, 0]) == 0)
            self.counters[M.TEST_ENV_STEPS] += cfg.n_envs * self.T
        return _TestStats(float(np.mean(test_success)), float(np.mean(test_q)), float(np.mean(test_met)))

    def _epoch_metrics(self, train: _TrainStats, test: _TestStats, epoch_s: float) -> dict[str, Any]:
        """The epoch's metrics dict, keyed by cher_sweep.metrics names."""
        cfg, agent = self.cfg, self.agent
        lq, lpi, q_all = train.loss_q, train.loss_pi, train.q
        res: dict[str, Any] = {
            M.EPOCH: self.epoch,
            M.TEST_SUCCESS: test.success,
            M.TEST_SUCCESS_AUC: self.test_success_sum / self.epoch,
            M.TRAIN_SUCCESS: float(np.mean(train.success)),
            M.TEST_MEAN_Q: test.mean_q,
            M.TEST_MET_AT_RESET: test.met_at_reset,
            **self.counters,
            M.EPOCH_TIME_S: epoch_s,
            M.STEPS_PER_S: cfg.cycles * cfg.n_envs * self.T / epoch_s,
            M.SELECT_TIME_S: train.select_s,
            M.REGENERATED: self.rollouts.regenerated + self.test_rollouts.regenerated,
            M.LOSS_Q: float(lq.mean()), M.LOSS_PI: float(lpi.mean()),
            M.Q_MEAN: float(q_all.mean()), M.Q_MIN: float(q_all.min()), M.Q_MAX: float(q_all.max()),
            M.STATS_O_MEAN: float(agent.o_norm.mean.mean()), M.STATS_O_STD: float(agent.o_norm.std.mean()),
            M.STATS_G_MEAN: float(agent.g_norm.mean.mean()), M.STATS_G_STD: float(agent.g_norm.std.mean()),
        }
        res.update(self.selector.epoch_stats())
        return res

    # ---- state -------------------------------------------------------------------
    def state_dict(self, buffers: bool = True) -> dict:
        """buffers=False leaves the replay out ("buffers": None): cher_sweep.sweep.checkpoints saves it
        incrementally instead of copying the whole buffer every epoch."""
        return {
            "version": STATE_VERSION,
            "config": self.cfg.to_dict(),
            "epoch": self.epoch,
            "counters": dict(self.counters),
            "test_success_sum": self.test_success_sum,
            "agent": self.agent.state_dict(),
            "buffers": self.buffers.state_dict() if buffers else None,
            "selector": self.selector.state_dict(),
            "rng": {k: g.bit_generator.state for k, g in self.rng.items()},
            "envs": [rng_state(e) for e in self.envs],
            "test_envs": [rng_state(e) for e in self.test_envs],
        }

    def load_state_dict(self, s: dict) -> None:
        if s.get("version") != STATE_VERSION:
            raise TrainingError(f"restore: state version {s.get('version')!r}, this code reads {STATE_VERSION}")
        mine, theirs = self.cfg.to_dict(), dict(s["config"])
        # A run may be extended (more epochs), and either env backend continues it (they step
        # bit-identically; older checkpoints predate the key); anything else must match exactly.
        for k in ("epochs", "env_backend"):
            mine.pop(k, None), theirs.pop(k, None)
        if mine != theirs:
            diff = sorted(k for k in set(mine) | set(theirs) if mine.get(k) != theirs.get(k))
            raise TrainingError(f"restore: the checkpoint was made with a different config (keys: {', '.join(diff)})")
        self.epoch = int(s["epoch"])
        self.counters = dict(s["counters"])
        self.test_success_sum = float(s["test_success_sum"])
        self.agent.load_state_dict(s["agent"])
        self.buffers.load_state_dict(s["buffers"])
        self.selector.load_state_dict(s["selector"])
        for k, st in s["rng"].items():
            self.rng[k].bit_generator.state = st
        for e, st in zip(self.envs, s["envs"]):
            set_rng_state(e, st)
        for e, st in zip(self.test_envs, s["test_envs"]):
            set_rng_state(e, st)


def train_epoch(learner: Learner, artifact_dir: str | os.PathLike | None = None) -> dict[str, Any]:
    """One epoch of ``learner`` as run_training does it: TrainingError on non-finite values, and
    the selection snapshot for cfg.snapshot_epochs in ``artifact_dir/selection_snapshots/epoch_XXX.npz``.

    Shared with the sweep's seed groups, which step several learners in lockstep.
    """
    cfg = learner.cfg
    try:
        res = learner.run_epoch()
    except NonFiniteError as e:
        raise TrainingError(f"epoch {learner.epoch}: non-finite {e} (seed {cfg.seed}, env {cfg.env})") from None
    if artifact_dir is not None and learner.epoch in cfg.snapshot_epochs:
        snap = learner.selector.snapshot()
        if snap is not None:
            d = Path(artifact_dir) / "selection_snapshots"
            d.mkdir(parents=True, exist_ok=True)
            np.savez_compressed(d / f"epoch_{learner.epoch:03d}.npz", epoch=learner.epoch, **snap)
    return res


def run_training(cfg: TrainConfig, report: Report | None = None, restore: dict | None = None,
                 artifact_dir: str | os.PathLike | None = None) -> list[dict[str, Any]]:
    """Train for cfg.epochs epochs (continuing from ``restore`` if given).

    report(metrics, state) is called once per epoch; ``state()`` returns the whole
    learner state, which ``restore`` accepts. Selection snapshots for cfg.snapshot_epochs
    go to ``artifact_dir/selection_snapshots/epoch_XXX.npz``. Returns the epochs' metrics.
    """
    learner = Learner(cfg)
    if restore is not None:
        learner.load_state_dict(restore)
    history = []
    while learner.epoch < cfg.epochs:
        res = train_epoch(learner, artifact_dir)
        history.append(res)
        if report is not None:
            report(res, learner.state_dict)
    return history


# --------------------------------------------------------------------------------------
# CLI


def _fmt(res: dict) -> str:
    return (f"epoch {res[M.EPOCH]:3d}  test {res[M.TEST_SUCCESS]:.3f} (met at reset {res[M.TEST_MET_AT_RESET]:.3f})  "
            f"train {res[M.TRAIN_SUCCESS]:.3f}  "
            f"env_steps {res[M.ENV_STEPS]:8d}  grad_steps {res[M.GRAD_STEPS]:6d}  "
            f"time {res[M.TIME_S]:7.1f}s  {res[M.STEPS_PER_S]:6.0f} steps/s")


def main(argv: list[str] | None = None) -> int:
    p = ArgumentParser(prog="python -m cher_sweep.train", description=__doc__.splitlines()[0])
    p.add_argument("--env", default="FetchReach-v4")
    p.add_argument("--method", default="her", help="ddpg | her | cher | herebp")
    p.add_argument("--scale", default="paper", help="paper | laptop | smoke (budget presets)")
    p.add_argument("--epochs", type=int)
    p.add_argument("--cycles", type=int)
    p.add_argument("--workers", type=int)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--device", default="cpu")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="any config key, dotted (e.g. cher.lambda0=0.5); value parsed as YAML")
    p.add_argument("--json", action="store_true", help="one JSON object per epoch")
    a = p.parse_args(argv)
    d: dict[str, Any] = {"env": a.env, "method": a.method, "scale": a.scale, "seed": a.seed, "device": a.device}
    for k in ("epochs", "cycles", "workers"):
        if getattr(a, k) is not None:
            d[k] = getattr(a, k)
    try:
        cfg = cli_config(d, a.set)
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2

    def report(res, _state):
        # As the sweep files write it: λ = ∞ as "inf", NaN as null (strict JSON; json.dumps writes Infinity).
        print(to_json(res) if a.json else _fmt(res), flush=True)

    try:
        run_training(cfg, report)
    except ConfigError as e:  # what only this machine can refuse (--device cuda without a CUDA device)
        print(f"error: command line: {e}", file=sys.stderr)
        return 2
    except TrainingError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # `... --json | head`: the reader has gone, which is not an error
        sys.stderr.close()
        return 0
    return 0


if __name__ == "__main__":
    sys.exit(main())

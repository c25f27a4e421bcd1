"""--dry-run: every trial's budget and a core-hours estimate from rates measured here (no Ray)."""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass
from typing import Any

from .. import metrics as M
from ..config import TrainConfig
from .spec import SweepSpec


# An allowance for the loop's cost beyond env steps, policy calls, updates and CHER selection
# (storing, sampling, normaliser, Python). Checked once here: a laptop-scale FetchReach HER
# epoch measured 3.9 s; the estimate from rates measured at a load average of ~2 gave 4.7 s.
LOOP_OVERHEAD = 1.15


@dataclass(frozen=True)
class TrialBudget:
    point: dict[str, Any]
    seeds: list[int]
    env: str
    method: str
    workers: int
    epochs: int
    env_steps: int        # training env steps, all seeds of the trial
    test_env_steps: int
    grad_steps: int       # gradient steps, all seeds of the trial
    seconds: float        # estimated wall seconds on one core


class _Rates:
    """Per-call times measured here, cached by shape: env step, policy call, update, selection."""

    def __init__(self):
        self.step: dict[tuple[str, str], float] = {}  # (env id, env_backend)
        self.act: dict[tuple, float] = {}
        self.upd: dict[tuple, float] = {}
        self.sel: dict[tuple, float | None] = {}
        self.notes: list[str] = []

    @staticmethod
    def _time(fn, n: int, warm: int = 2) -> float:
        for _ in range(warm):
            fn()
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        return (time.perf_counter() - t0) / n

    def measure(self, cfg: TrainConfig) -> tuple[float, float, float, float]:
        import numpy as np  # noqa: PLC0415
        import torch  # noqa: PLC0415

        from ..learner.ddpg import DDPG  # noqa: PLC0415
        from ..learner.envs import env_spec, make_env  # noqa: PLC0415
        torch.set_num_threads(1)
        env_id = cfg.env
        skey_env = (env_id, cfg.env_backend)
        if skey_env not in self.step:
            from ..learner.stepping import make_stepper  # noqa: PLC0415
            env = make_env(env_id)
            sp = env_spec(env_id, env)
            rng = np.random.default_rng(0)
            env.reset(seed=0)
            st = make_stepper([env], cfg.env_backend, env_id)  # the backend the trials step with
            o, ag = np.zeros((1, sp.obs_dim)), np.zeros((1, sp.goal_dim))
            for _ in range(10):  # warm-up
                st.step(rng.uniform(-1, 1, (1, sp.act_dim)).astype(np.float32), o, ag)
            n = 3 * sp.T
            t0 = time.perf_counter()
            for i in range(n):
                if i % sp.T == 0:
                    env.reset()
                st.step(rng.uniform(-1, 1, (1, sp.act_dim)).astype(np.float32), o, ag)
            self.step[skey_env] = (time.perf_counter() - t0) / n
            self._spec = getattr(self, "_spec", {})
            self._spec[env_id] = sp
        sp = self._spec[env_id]
        B = cfg.batch_size * cfg.workers
        key = (sp.obs_dim, sp.goal_dim, sp.act_dim, cfg.ddpg.hidden, cfg.ddpg.layers)
        if (key, cfg.n_envs) not in self.act or (key, B) not in self.upd:
            agent = DDPG(sp.obs_dim, sp.goal_dim, sp.act_dim, cfg.ddpg, 0.98, torch.Generator().manual_seed(0))
            rng = np.random.default_rng(0)
            o = rng.standard_normal((cfg.n_envs, sp.obs_dim)).astype(np.float32)
            g = rng.standard_normal((cfg.n_envs, sp.goal_dim)).astype(np.float32)
            self.act[(key, cfg.n_envs)] = self._time(lambda: agent.act(o, g), 50, warm=5)
            batch = {"o": rng.standard_normal((B, sp.obs_dim)).astype(np.float32),
                     "o2": rng.standard_normal((B, sp.obs_dim)).astype(np.float32),
                     "g": rng.standard_normal((B, sp.goal_dim)).astype(np.float32),
                     "u": rng.uniform(-1, 1, (B, sp.act_dim)).astype(np.float32),
                     "r": -rng.integers(0, 2, B).astype(np.float32)}
            self.upd[(key, B)] = self._time(lambda: agent.update(batch), 15, warm=5)
        skey = (cfg.method, env_id, cfg.workers, json.dumps(cfg.cher.__dict__, sort_keys=True, default=str))
        if skey not in self.sel:
            self.sel[skey] = self._selection(cfg, sp)
        return self.step[skey_env], self.act[(key, cfg.n_envs)], self.upd[(key, B)], self.sel[skey] or 0.0

    def _selection(self, cfg: TrainConfig, sp) -> float | None:
        """Seconds per CHER selection call (all workers) on random candidates; 0 for the others."""
        if cfg.method != "cher":
            return 0.0
        import numpy as np  # noqa: PLC0415

        from ..learner.selection import Candidates, make_selector  # noqa: PLC0415
        try:
            sel = make_selector(cfg, sp.T)
        except (NotImplementedError, ImportError) as e:
            self.notes.append(f"CHER selection time not included ({e})")
            return None
        rng = np.random.default_rng(0)
        W, C, dg = cfg.workers, cfg.cher.candidates, sp.goal_dim
        a = lambda: rng.standard_normal((W, C, dg))  # noqa: E731
        cands = Candidates(g=a(), ag=a(), ag_next=a(), desired=a(), relabelled=rng.random((W, C)) < 0.8,
                           episode=np.zeros((W, C), int), t=np.zeros((W, C), int))
        return self._time(lambda: sel.select(cands, rng), 5, warm=1)


def budget(cfg: TrainConfig, T: int) -> tuple[int, int, int]:
    """(training env steps, test env steps, gradient steps) of one run."""
    per_batch = cfg.n_envs * T
    return cfg.epochs * cfg.cycles * per_batch, cfg.epochs * cfg.test_rollouts * per_batch, cfg.epochs * cfg.cycles * cfg.batches


def estimate_seconds(cfg: TrainConfig, T: int, t_step: float, t_act: float, t_upd: float, t_sel: float) -> float:
    """One run's single-core seconds from per-call times (the formula format_plan prints):

        LOOP_OVERHEAD × (E·(C + R)·T · (n_envs·t_step + t_act) + E·C·B · t_upd + [CHER] E·C·(B + s) · t_sel)

    E epochs, C cycles, R test rollouts, T steps per episode, B batches per cycle, s = 1 when the
    normaliser's samples go through CHER's selection (cher.select_normalizer), else 0."""
    vec_steps = cfg.epochs * (cfg.cycles + cfg.test_rollouts) * T
    grads = cfg.epochs * cfg.cycles * cfg.batches
    sel_calls = cfg.epochs * cfg.cycles * (cfg.batches + (1 if cfg.cher.select_normalizer else 0))
    return LOOP_OVERHEAD * (vec_steps * (cfg.n_envs * t_step + t_act) + grads * t_upd
                            + (sel_calls * t_sel if cfg.method == "cher" else 0.0))


def plan(spec: SweepSpec, measure: bool = True, rates: _Rates | None = None) -> tuple[list[TrialBudget], list[str]]:
    """Every trial's budget and estimated single-core seconds. Search mode: num_samples trials at
    the base budget (an upper bound: pruning stops some early)."""
    from ..learner.envs import env_spec  # noqa: PLC0415
    rates = rates or _Rates()
    out: list[TrialBudget] = []
    for point, seeds in spec.trials():
        cfg = spec.train_config(point, seeds[0])
        if measure:
            t_step, t_act, t_upd, t_sel = rates.measure(cfg)
            T = rates._spec[cfg.env].T
        else:
            T = env_spec(cfg.env).T
        steps, test_steps, grads = budget(cfg, T)
        seconds = estimate_seconds(cfg, T, t_step, t_act, t_upd, t_sel) if measure else 0.0
        n = len(seeds)
        out.append(TrialBudget(point, seeds, cfg.env, cfg.method, cfg.workers, cfg.epochs, n * steps,
                               n * test_steps, n * grads, n * seconds))
    notes = sorted(set(rates.notes))
    if measure:
        for (env_id, backend), t in rates.step.items():
            notes.append(f"measured here: {env_id} {1e3 * t:.3f} ms per env step ({backend} backend)")
        for (key, b), t in rates.upd.items():
            notes.append(f"measured here: update of batch {b} (obs {key[0]}, goal {key[1]}) {1e3 * t:.2f} ms")
        sel: dict[tuple, list[float]] = {}
        for skey, t in rates.sel.items():
            if skey[0] == "cher" and t:
                sel.setdefault((skey[1], skey[2]), []).append(1e3 * t)
        for (env_id, w), ts in sel.items():
            span = f"{min(ts):.2f}" if len(ts) == 1 else f"{min(ts):.2f}–{max(ts):.2f}"
            notes.append(f"measured here: CHER selection, {env_id}, {w} worker(s) {span} ms per call")
        notes.append(f"load average {os.getloadavg()[0]:.2f} while measuring (other load slows these rates)")
    return out, notes


def format_plan(spec: SweepSpec, budgets: list[TrialBudget], notes: list[str], cpus: int | None = None) -> str:
    keys: list[str] = []
    for b in budgets:
        keys += [k for k in b.point if k not in keys and k not in ("env", "method")]
    head = ["#", "env", "method", *keys, "seeds", "epochs", "env_steps", "grad_steps", "core_min"]
    lines = []
    for i, b in enumerate(budgets):
        lines.append([str(i), b.env, b.method, *(str(b.point.get(k, "")) for k in keys),
                      ",".join(map(str, b.seeds)), str(b.epochs), f"{b.env_steps:,}", f"{b.grad_steps:,}",
                      f"{b.seconds / 60:.1f}"])
    widths = [max(len(h), *(len(r[j]) for r in lines)) for j, h in enumerate(head)]
    fmt = lambda r: "  ".join(c.rjust(w) if j >= len(head) - 4 else c.ljust(w)  # noqa: E731
                              for j, (c, w) in enumerate(zip(r, widths)))
    steps = sum(b.env_steps for b in budgets)
    test = sum(b.test_env_steps for b in budgets)
    grads = sum(b.grad_steps for b in budgets)
    core_h = M.core_hours(sum(b.seconds for b in budgets) * spec.resources["cpu"])
    cpus = cpus or os.cpu_count() or 1
    conc = max(1, int(cpus // spec.resources["cpu"]))
    kind = "trials" if spec.search is None else f"trials (Optuna samples × {spec.search.seeds_per_trial} seeds; " \
                                                "an upper bound, pruning stops some early)"
    out = [f"sweep {spec.name} ({spec.scale} scale): {len(budgets)} {kind}", fmt(head), *map(fmt, lines),
           f"total: {steps:,} training env steps (+ {test:,} test), {grads:,} gradient steps, "
           f"≈ {core_h:.2f} core-hours (≈ {core_h / conc:.2f} h wall at {conc} trial(s) at once on {cpus} CPUs)",
           f"estimate = {LOOP_OVERHEAD} × (env steps × step time + policy calls + updates + CHER selections)"]
    out += [f"  {n}" for n in notes]
    return "\n".join(out)

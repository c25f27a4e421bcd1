"""The floor of a run's test score: the share of its test goals already met when the episode starts.

A policy that holds the hand or arm still scores about this without having learned anything. On
HandReach it is far from zero: gymnasium-robotics samples the hand's initial fingertip positions as
the goal with probability 0.1, so about 1 test episode in 10 starts solved. The learner reports it
per epoch as ``test/met_at_reset``; ``met_at_reset`` recomputes it for runs made before that metric
existed, from the seed and the budget alone.

It can, because it does not depend on the policy: the robotics envs draw from their RNG only in
``reset()`` (the goal, and the initial object pose of the manipulate envs), and a reset restores the
initial simulator state, so the test envs' goals and their achieved goals at reset follow from the
seed and the number of test episodes before them. ``tests/learner/test_floor.py`` checks this against the
learner's own metric.

    python -m cher_sweep.floor --env HandReach-v3 --scale paper --epochs 10 --seeds 5
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np

from ..config import TrainConfig
from ..schema import ConfigError
from ..yamlutil import unflatten
from .envs import RewardFn, cli_config, make_env
from .seeding import int_seeds
from ..cli import ArgumentParser

# Each seed resets every test env once per test episode of its whole run: a mistyped count
# (--seeds 1000000) would run for days, where a floor needs a few dozen seeds at most.
MAX_SEEDS = 1_000


def met_at_reset(cfg: TrainConfig) -> np.ndarray:
    """(epochs,) per epoch, the share of ``cfg``'s test episodes whose desired goal is met at reset.

    Mirrors ``train.Learner``: test env j is reset with training env j's seed (A10), then runs
    ``test_rollouts`` batches of one episode per env each epoch.
    """
    envs = [make_env(cfg.env) for _ in range(cfg.n_envs)]
    for env, s in zip(envs, int_seeds(cfg.seed, "envs", cfg.n_envs)):
        env.reset(seed=s)
    reward = RewardFn(envs[0], cfg.env)  # the truth, as train.Learner.goal_met (not Pen's legacy reward)
    out = np.empty(cfg.epochs)
    for e in range(cfg.epochs):
        met = []
        for _ in range(cfg.test_rollouts):
            obs = [env.reset()[0] for env in envs]
            ag = np.stack([o["achieved_goal"] for o in obs]).astype(np.float32)
            g = np.stack([o["desired_goal"] for o in obs]).astype(np.float32)
            met.append(reward(ag, g) == 0)
        out[e] = float(np.mean(met))
    for env in envs:
        env.close()
    return out


def main(argv: list[str] | None = None) -> int:
    p = ArgumentParser(prog="python -m cher_sweep.floor", description=__doc__.splitlines()[0])
    p.add_argument("--env", default="HandReach-v3")
    p.add_argument("--scale", default="paper", help="paper | laptop | smoke (budget presets)")
    p.add_argument("--epochs", type=int)
    p.add_argument("--seeds", type=int, default=5, help="seeds 0..N-1")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="a budget key (workers, rollouts_per_worker, test_rollouts), dotted; value parsed as YAML")
    a = p.parse_args(argv)
    d: dict[str, Any] = {"env": a.env, "scale": a.scale}
    if a.epochs is not None:
        d["epochs"] = a.epochs
    if not 1 <= a.seeds <= MAX_SEEDS:
        print(f"error: command line: --seeds: got {a.seeds}; allowed: a count ≥ 1 and ≤ {MAX_SEEDS:,} "
              "(cher_sweep.learner.floor.MAX_SEEDS)", file=sys.stderr)
        return 2
    try:
        base = cli_config(d, a.set)
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"# {base.env}, scale {base.scale}: {base.n_envs} test envs x {base.test_rollouts} episodes per epoch; "
          f"share of test goals met at reset")
    print("seed  " + "  ".join(f"e{e + 1:<4d}" for e in range(base.epochs)) + "  mean")
    rows = []
    for s in range(a.seeds):
        row = met_at_reset(TrainConfig.from_dict({**unflatten(d), "seed": s}, source="command line"))
        rows.append(row)
        print(f"{s:<4d}  " + "  ".join(f"{v:.3f}" for v in row) + f"  {row.mean():.3f}", flush=True)
    print(f"all   mean {np.mean(rows):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

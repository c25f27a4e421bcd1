"""Loop overhead: one training epoch vs. the same env steps alone + the same updates alone.

    .venv/bin/python bench/throughput.py [--cycles 5] [--repeats 3]

For FetchReach-v4 and HandReach-v3 at workers = 1 and 20, measured side by side in
one run (medians over repeats):
  epoch    the loop's epoch wall time (rollouts, storing, normaliser, sampling, updates, tests)
  env      the same number of env steps with the env alone (random actions, same resets)
  updates  the same number of gradient updates alone (same batch size, pre-sampled batch)
  ratio    epoch / (env + updates)
The last line is `overhead <ratio>` for the worst case. Target ≤ 1.3.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from cher_sweep.config import TrainConfig
from cher_sweep.train import Learner


def env_alone(learner: Learner, n_batches: int) -> float:
    """Step every env of the learner T steps per batch with random actions, resets included."""
    envs = learner.envs
    du = learner.spec.act_dim
    rng = np.random.default_rng(0)
    t0 = time.perf_counter()
    for _ in range(n_batches):
        for env in envs:
            env.reset()
        for _t in range(learner.T):
            a = rng.uniform(-1, 1, size=(len(envs), du)).astype(np.float32)
            for j, env in enumerate(envs):
                env.step(a[j])
    return time.perf_counter() - t0


def updates_alone(learner: Learner, n_updates: int) -> float:
    c = learner.cfg
    batch = learner.buffers.sample(c.batch_size, learner.selector, np.random.default_rng(1),
                                   np.random.default_rng(2), c.future_p, learner.reward)
    t0 = time.perf_counter()
    for _ in range(n_updates):
        learner.agent.update(batch)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cycles", type=int, default=5)
    ap.add_argument("--test-rollouts", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--envs", nargs="+", default=["FetchReach-v4", "HandReach-v3"])
    ap.add_argument("--workers", nargs="+", type=int, default=[1, 20])
    a = ap.parse_args()
    print(f"{'env':16s} {'W':>3s} {'epoch_s':>8s} {'env_s':>8s} {'upd_s':>8s} {'ratio':>6s}  env_steps grad_steps")
    worst = 0.0
    for env in a.envs:
        for w in a.workers:
            cfg = TrainConfig.from_dict({"env": env, "workers": w, "cycles": a.cycles, "test_rollouts": a.test_rollouts,
                                         "epochs": 1 + a.repeats})
            L = Learner(cfg)
            L.run_epoch()  # warm-up: buffer allocation, first-touch
            ep_t, env_t, upd_t = [], [], []
            n_rollout_batches = cfg.cycles + cfg.test_rollouts
            for _ in range(a.repeats):
                ep_t.append(L.run_epoch()["epoch_time_s"])
                env_t.append(env_alone(L, n_rollout_batches))
                upd_t.append(updates_alone(L, cfg.cycles * cfg.batches))
            e, s, u = (statistics.median(x) for x in (ep_t, env_t, upd_t))
            ratio = e / (s + u)
            worst = max(worst, ratio)
            steps = n_rollout_batches * cfg.n_envs * L.T
            print(f"{env:16s} {w:3d} {e:8.2f} {s:8.2f} {u:8.2f} {ratio:6.3f}  {steps:9d} {cfg.cycles * cfg.batches:10d}",
                  flush=True)
    print(f"overhead {worst:.3f}")


if __name__ == "__main__":
    main()

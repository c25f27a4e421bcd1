"""Env stepping and loop overhead, measured side by side in one run (medians over repeats).

    .venv/bin/python bench/throughput.py [--cycles 5] [--repeats 3]

1. Per paper env, µs per env step (zero actions, one env, resets outside the timer) of
   gymnasium-robotics' step() (`gym_us`), of the direct MuJoCo backend (`mujoco_us`) and of
   `mj_step(nstep=n_substeps)` alone on the same model (`physics_us`), alternating episode by episode.
   → `env_overhead <r>`: mujoco_us / physics_us, worst env. Target ≤ 1.2.
2. A laptop-scale HandReach HER epoch with env_backend gymnasium and mujoco, alternating.
   → `backend_speedup <r>x`: gymnasium epoch / mujoco epoch. Target ≥ 1.5.
3. For FetchReach-v4 and HandReach-v3 at workers = 1 and 20 (default backend, mujoco):
  epoch    the loop's epoch wall time (rollouts, storing, normaliser, sampling, updates, tests)
  env      the same number of env steps with the env alone (random actions, same resets)
  updates  the same number of gradient updates alone (same batch size, pre-sampled batch)
  ratio    epoch / (env + updates)
   → `overhead <ratio>` for the worst case. Target ≤ 1.3.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import gymnasium as gym
import mujoco
import numpy as np

from cher_sweep.config import PAPER_ENVS, TrainConfig
from cher_sweep.learner.envs import make_env
from cher_sweep.learner.stepping import GymnasiumStepper, MujocoStepper
from cher_sweep.learner.train import Learner


def per_step_us(env_id: str, n_steps: int, repeats: int) -> tuple[float, float, float]:
    """Median µs per step: gymnasium step(), the MuJoCo backend, mj_step alone (zero actions).

    The three alternate episode by episode (T steps each, resets outside the timer), so load
    drift on a shared machine hits them alike; the median is over all those episodes.
    """
    T = gym.spec(env_id).max_episode_steps
    envs = [make_env(env_id) for _ in range(3)]
    for e in envs:
        e.reset(seed=0)
    du = envs[0].action_space.shape[0]
    a = np.zeros((1, du), np.float32)
    sp = envs[0].observation_space
    o, ag, g = (np.zeros((1, sp[k].shape[0])) for k in ("observation", "achieved_goal", "desired_goal"))
    steppers = [GymnasiumStepper([envs[0]]), MujocoStepper([envs[1]])]
    phys = envs[2]

    def stepper_episode(st) -> float:
        st.reset(o, ag, g)
        t0 = time.perf_counter()
        for _ in range(T):
            st.step(a, o, ag)
        return (time.perf_counter() - t0) / T * 1e6

    def physics_episode() -> float:
        m, d, n = phys.model, phys.data, phys.n_substeps
        phys.reset()
        phys.step(a[0])  # sets the controls (and Fetch's mocap) of a zero action once
        t0 = time.perf_counter()
        for _ in range(T):
            mujoco.mj_step(m, d, nstep=n)
        return (time.perf_counter() - t0) / T * 1e6

    g_us, m_us, p_us = [], [], []
    for _ in range(max(1, repeats * n_steps // T)):
        g_us.append(stepper_episode(steppers[0]))
        m_us.append(stepper_episode(steppers[1]))
        p_us.append(physics_episode())
    return statistics.median(g_us), statistics.median(m_us), statistics.median(p_us)


# The budget this bench has always timed (the hand envs' laptop preset before HandReach's was calibrated):
# keeps its numbers comparable across commits and an epoch a few seconds long.
OLD_LAPTOP_HAND_REACH = {"epochs": 10, "cycles": 10, "batches": 40, "workers": 2, "test_rollouts": 5}


def backend_epochs(repeats: int) -> tuple[float, float]:
    """Median epoch seconds of a laptop HandReach HER run, gymnasium vs mujoco backend, alternating."""
    learners = {b: Learner(TrainConfig.from_dict({"env": "HandReach-v3", "scale": "laptop", "env_backend": b,
                                                  **OLD_LAPTOP_HAND_REACH, "epochs": 1 + repeats}))
                for b in ("gymnasium", "mujoco")}
    times: dict[str, list[float]] = {b: [] for b in learners}
    for L in learners.values():
        L.run_epoch()  # warm-up
    for _ in range(repeats):
        for b, L in learners.items():
            times[b].append(L.run_epoch()["epoch_time_s"])
    return statistics.median(times["gymnasium"]), statistics.median(times["mujoco"])


def env_alone(learner: Learner, n_batches: int) -> float:
    """Step every env of the learner T steps per batch with random actions, resets included,
    through the learner's own stepping backend."""
    st = learner.rollouts.stepper
    N, du = len(st.envs), learner.spec.act_dim
    sp = learner.spec
    o, ag, g = np.zeros((N, sp.obs_dim)), np.zeros((N, sp.goal_dim)), np.zeros((N, sp.goal_dim))
    rng = np.random.default_rng(0)
    t0 = time.perf_counter()
    for _ in range(n_batches):
        st.reset(o, ag, g)
        for _t in range(learner.T):
            st.step(rng.uniform(-1, 1, size=(N, du)).astype(np.float32), o, ag)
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
    ap = argparse.ArgumentParser(allow_abbrev=False)
    ap.add_argument("--cycles", type=int, default=5)
    ap.add_argument("--test-rollouts", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--envs", nargs="+", default=["FetchReach-v4", "HandReach-v3"])
    ap.add_argument("--workers", nargs="+", type=int, default=[1, 20])
    ap.add_argument("--steps", type=int, default=1500, help="env steps per repeat in part 1")
    a = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    print(f"{'env':34s} {'gym_us':>7s} {'mujoco_us':>9s} {'physics_us':>10s} {'mujoco/phys':>11s} {'gym/mujoco':>10s}")
    env_over = 0.0
    for env in PAPER_ENVS:
        g_us, m_us, p_us = per_step_us(env, a.steps, max(a.repeats, 3))
        env_over = max(env_over, m_us / p_us)
        print(f"{env:34s} {g_us:7.0f} {m_us:9.0f} {p_us:10.0f} {m_us / p_us:11.3f} {g_us / m_us:10.2f}", flush=True)
    print(f"env_overhead {env_over:.3f}")
    eg, em = backend_epochs(a.repeats)
    print(f"laptop HandReach HER epoch: gymnasium {eg:.2f}s  mujoco {em:.2f}s")
    print(f"backend_speedup {eg / em:.2f}x", flush=True)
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

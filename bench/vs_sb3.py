"""Wall time of Stable-Baselines3 DDPG + HerReplayBuffer vs ours on FetchReach-v4, same budget.

    make bench-sb3        # installs the optional `bench` extra (stable-baselines3), then runs this

Both sides: 2 envs, cycles of 50 steps per env followed by 40 gradient steps on batches of
64, the same 3×256 actor and critic, future relabelling with k = 4, `--epochs` × 10 cycles.
Ours also runs one test rollout batch per epoch (extra env steps SB3 does not do; counted
against us). SB3 gets learning_starts = one cycle, so it takes one cycle's updates fewer.
Both clocks start once the learner is built (SB3's after `DDPG(...)`, ours after `Learner(cfg)`).
Also measured, interleaved: our env steps alone (our default stepping backend, random actions)
and our 2,000 updates alone (batch 64, one pre-sampled batch). Prints the medians of --repeats,
the ceiling SB3 / (env alone + updates alone), and last `vs_sb3 <SB3 / ours>x`.
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch


def _cfg(epochs: int, seed: int):
    from cher_sweep.config import TrainConfig
    return TrainConfig.from_dict({"env": "FetchReach-v4", "method": "her", "epochs": epochs, "cycles": 10,
                                  "batches": 40, "batch_size": 64, "workers": 1, "rollouts_per_worker": 2,
                                  "test_rollouts": 1, "seed": seed})


def ours(epochs: int, seed: int) -> float:
    from cher_sweep.learner.train import Learner, train_epoch
    learner = Learner(_cfg(epochs, seed))
    t0 = time.perf_counter()
    h = [train_epoch(learner) for _ in range(epochs)]
    dt = time.perf_counter() - t0
    print(f"  ours: {dt:6.1f}s  env_steps {h[-1]['env_steps']} (+{h[-1]['test_env_steps']} test)  "
          f"grad_steps {h[-1]['grad_steps']}  final test success {h[-1]['test/success_rate']:.2f}", flush=True)
    return dt


def sb3(epochs: int, seed: int) -> float:
    import gymnasium as gym
    import gymnasium_robotics
    import numpy as np
    from stable_baselines3 import DDPG, HerReplayBuffer
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.noise import NormalActionNoise

    gym.register_envs(gymnasium_robotics)
    env = make_vec_env("FetchReach-v4", n_envs=2, seed=seed)
    steps = epochs * 10 * 2 * 50
    model = DDPG("MultiInputPolicy", env, replay_buffer_class=HerReplayBuffer,
                 replay_buffer_kwargs=dict(n_sampled_goal=4, goal_selection_strategy="future"),
                 policy_kwargs=dict(net_arch=[256, 256, 256]), batch_size=64, learning_rate=1e-3,
                 gamma=0.98, tau=0.05, learning_starts=100, train_freq=(50, "step"), gradient_steps=40,
                 action_noise=NormalActionNoise(np.zeros(4), 0.2 * np.ones(4)), buffer_size=1_000_000,
                 seed=seed, device="cpu", verbose=0)
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps)
    dt = time.perf_counter() - t0
    print(f"  sb3:  {dt:6.1f}s  env_steps {model.num_timesteps}  grad_steps {model._n_updates}", flush=True)
    return dt


def env_alone(epochs: int) -> float:
    """Our env steps (training + test) with random actions and nothing else, through our default
    stepping backend: the floor of env time for our learner."""
    import numpy as np

    from cher_sweep.config import TrainConfig
    from cher_sweep.learner.envs import make_env
    from cher_sweep.learner.stepping import make_stepper
    envs = [make_env("FetchReach-v4") for _ in range(2)]
    for j, e in enumerate(envs):
        e.reset(seed=j)
    st = make_stepper(envs, TrainConfig().env_backend)
    rng = np.random.default_rng(0)
    o, ag, g = np.zeros((2, 10)), np.zeros((2, 3)), np.zeros((2, 3))
    t0 = time.perf_counter()
    for _ in range(epochs * 11):  # 10 training cycles + 1 test batch per epoch
        st.reset(o, ag, g)
        for _t in range(50):
            st.step(rng.uniform(-1, 1, (2, 4)).astype(np.float32), o, ag)
    return time.perf_counter() - t0


def updates_alone(epochs: int) -> float:
    """Our epochs × 10 × 40 gradient updates at batch 64 on one pre-sampled batch."""
    from cher_sweep.learner.train import Learner
    L = Learner(_cfg(1, 0))
    L.run_epoch()  # fills the buffer
    c = L.cfg
    import numpy as np
    batch = L.buffers.sample(64, L.selector, np.random.default_rng(1), np.random.default_rng(2), c.future_p, L.reward)
    t0 = time.perf_counter()
    for _ in range(epochs * 10 * 40):
        L.agent.update(batch)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(allow_abbrev=False)
    ap.add_argument("--epochs", type=int, default=5)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    torch.set_num_threads(1)
    import os
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    o, s, e, u = [], [], [], []
    for r in range(a.repeats):  # interleaved, so drift in machine load hits all four
        o.append(ours(a.epochs, r))
        s.append(sb3(a.epochs, r))
        e.append(env_alone(a.epochs))
        u.append(updates_alone(a.epochs))
        print(f"  env alone {e[-1]:.1f}s  updates alone {u[-1]:.1f}s", flush=True)
    mo, ms, me, mu = (statistics.median(x) for x in (o, s, e, u))
    print(f"ours {mo:.1f}s  sb3 {ms:.1f}s  env alone {me:.1f}s  updates alone {mu:.1f}s  (medians of {a.repeats})")
    print(f"ours / (env alone + updates alone) = {mo / (me + mu):.2f}")
    print(f"ceiling: sb3 / (env alone + updates alone) = {ms / (me + mu):.2f}x")
    print(f"vs_sb3 {ms / mo:.2f}x")


if __name__ == "__main__":
    main()

"""Wall time of Stable-Baselines3 DDPG + HerReplayBuffer vs ours on FetchReach-v4, same budget.

    make bench-sb3        # installs the optional `bench` extra (stable-baselines3), then runs this
    .venv/bin/python bench/vs_sb3.py [--reps 7] [--epochs 5] [--no-sb3]

Both sides: 2 envs, cycles of 50 steps per env followed by 40 gradient steps on batches of
64, the same 3×256 actor and critic, future relabelling with k = 4, `--epochs` × 10 cycles.
Ours also runs one test rollout batch per epoch (extra env steps SB3 does not do; counted
against us). SB3 gets learning_starts = one cycle, so it takes one cycle's updates fewer.
Both clocks start once the learner is built (SB3's after `DDPG(...)`, ours after `Learner(cfg)`).
Also measured: our env steps alone (our default stepping backend, random actions) and our
2,000 updates alone (batch 64, one pre-sampled batch); their sum is the floor of our run.

`--reps` reps (default 7). In each, ours, env alone and updates alone take turns epoch by
epoch (one training epoch; its 11 rollout batches alone; its 400 updates alone), so load drift
on a shared machine hits the three alike; SB3's run comes before them in even reps and after
them in odd ones, and the three's order rotates rep by rep. Every arm records wall and CPU time
(this process's, one torch thread). Printed: each rep's times and its share
(env alone + updates alone) / ours; then the medians over reps of each arm, of the shares
(wall and CPU), the ceiling SB3 / (env alone + updates alone), and last `vs_sb3 <SB3 / ours>x`.
The share is vs_sb3 / ceiling: how much of the most any learner with our updates could gain
over SB3 we get.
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


class _Clock:
    """Wall and CPU seconds summed over its with-blocks."""

    def __init__(self):
        self.wall = self.cpu = 0.0

    def __enter__(self):
        self._w0, self._c0 = time.perf_counter(), time.process_time()
        return self

    def __exit__(self, *exc):
        self.wall += time.perf_counter() - self._w0
        self.cpu += time.process_time() - self._c0


class Ours:
    """Our training run, one epoch per call (the learner is built before the clock starts)."""

    def __init__(self, epochs: int, seed: int):
        from cher_sweep.learner.train import Learner
        self.learner, self.clock, self.last = Learner(_cfg(epochs, seed)), _Clock(), {}

    def epoch(self) -> None:
        from cher_sweep.learner.train import train_epoch
        with self.clock:
            self.last = train_epoch(self.learner)

    def line(self) -> str:
        h = self.last
        return (f"env_steps {h['env_steps']} (+{h['test_env_steps']} test)  grad_steps {h['grad_steps']}  "
                f"final test success {h['test/success_rate']:.2f}")


class EnvAlone:
    """Our env steps (training + test) with random actions and nothing else, through our default
    stepping backend: the floor of env time for our learner. One epoch's worth per call."""

    def __init__(self):
        import numpy as np

        from cher_sweep.config import TrainConfig
        from cher_sweep.learner.envs import make_env
        from cher_sweep.learner.stepping import make_stepper
        envs = [make_env("FetchReach-v4") for _ in range(2)]
        for j, e in enumerate(envs):
            e.reset(seed=j)
        self.st = make_stepper(envs, TrainConfig().env_backend)
        self.rng = np.random.default_rng(0)
        self.bufs = np.zeros((2, 10)), np.zeros((2, 3)), np.zeros((2, 3))
        self.clock = _Clock()

    def epoch(self) -> None:
        import numpy as np
        st, rng, (o, ag, g) = self.st, self.rng, self.bufs
        with self.clock:
            for _ in range(11):  # 10 training cycles + 1 test batch
                st.reset(o, ag, g)
                for _t in range(50):
                    st.step(rng.uniform(-1, 1, (2, 4)).astype(np.float32), o, ag)

    def line(self) -> str:
        return "alone"


class UpdatesAlone:
    """Our 10 × 40 gradient updates of an epoch at batch 64 on one pre-sampled batch, per call."""

    def __init__(self):
        import numpy as np

        from cher_sweep.learner.train import Learner
        L = Learner(_cfg(1, 0))
        L.run_epoch()  # fills the buffer
        c = L.cfg
        self.agent = L.agent
        self.batch = L.buffers.sample(64, L.selector, np.random.default_rng(1), np.random.default_rng(2), c.future_p,
                                      L.reward)
        self.clock = _Clock()

    def epoch(self) -> None:
        with self.clock:
            for _ in range(10 * 40):
                self.agent.update(self.batch)

    def line(self) -> str:
        return "alone"


def sb3(epochs: int, seed: int) -> _Clock:
    """SB3's whole run (its learn() call), timed."""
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
    c = _Clock()
    with c:
        model.learn(total_timesteps=steps)
    print(f"  sb3   {c.wall:6.1f}s ({c.cpu:5.1f}s CPU)  env_steps {model.num_timesteps}  grad_steps {model._n_updates}",
          flush=True)
    return c


def main() -> None:
    ap = argparse.ArgumentParser(allow_abbrev=False)
    ap.add_argument("--epochs", type=int, default=5)
    ap.add_argument("--reps", "--repeats", dest="reps", type=int, default=7,
                    help="reps (medians over them); --repeats is the old name")
    ap.add_argument("--no-sb3", action="store_true",
                    help="leave SB3 out: ours, env alone and updates alone only (the share, no vs_sb3)")
    a = ap.parse_args()
    torch.set_num_threads(1)
    import os
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    runs: dict[str, list[_Clock]] = {k: [] for k in ("ours", "sb3", "env", "upd")}
    share: dict[str, list[float]] = {"wall": [], "cpu": []}
    for r in range(a.reps):
        print(f"rep {r + 1}/{a.reps}", flush=True)
        if not a.no_sb3 and r % 2 == 0:
            runs["sb3"].append(sb3(a.epochs, r))
        arms = {"ours": Ours(a.epochs, r), "env": EnvAlone(), "upd": UpdatesAlone()}
        order = list(arms)[r % 3:] + list(arms)[:r % 3]
        for _ in range(a.epochs):  # the three take turns epoch by epoch
            for k in order:
                arms[k].epoch()
        for k in order:
            c = arms[k].clock
            runs[k].append(c)
            print(f"  {k:5s} {c.wall:6.1f}s ({c.cpu:5.1f}s CPU)  {arms[k].line()}", flush=True)
        if not a.no_sb3 and r % 2 == 1:
            runs["sb3"].append(sb3(a.epochs, r))
        for clock in share:
            o, e, u = (getattr(runs[k][-1], clock) for k in ("ours", "env", "upd"))
            share[clock].append((e + u) / o)
        print(f"  share (env alone + updates alone) / ours: {share['wall'][-1]:.3f} wall, {share['cpu'][-1]:.3f} CPU",
              flush=True)
    med = {k: {c: statistics.median(getattr(x, c) for x in v) for c in ("wall", "cpu")} for k, v in runs.items() if v}
    print(f"medians of {a.reps} reps, wall (CPU): " + "  ".join(
        f"{n} {med[k]['wall']:.1f}s ({med[k]['cpu']:.1f}s)" for k, n in
        (("ours", "ours"), ("sb3", "sb3"), ("env", "env alone"), ("upd", "updates alone")) if k in med))
    floor = {c: med["env"][c] + med["upd"][c] for c in ("wall", "cpu")}
    print(f"ours / (env alone + updates alone) = {med['ours']['wall'] / floor['wall']:.3f} wall, "
          f"{med['ours']['cpu'] / floor['cpu']:.3f} CPU (medians of the arms)")
    print(f"share (env alone + updates alone) / ours, median of the reps: {statistics.median(share['wall']):.3f} wall "
          f"(range {min(share['wall']):.3f}-{max(share['wall']):.3f}), {statistics.median(share['cpu']):.3f} CPU "
          f"(range {min(share['cpu']):.3f}-{max(share['cpu']):.3f})")
    if "sb3" in med:
        print(f"ceiling: sb3 / (env alone + updates alone) = {med['sb3']['wall'] / floor['wall']:.2f}x")
        print(f"vs_sb3 {med['sb3']['wall'] / med['ours']['wall']:.2f}x")


if __name__ == "__main__":
    main()

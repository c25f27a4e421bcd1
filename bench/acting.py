"""What the policy call costs per env step inside the loop, and what another kernel would save.

    .venv/bin/python bench/acting.py [--reps 7] [--steps 2750]

The acting half of what our loop adds over "env alone + updates alone" (docs/benchmarks.md, the
vs_sb3 row). Three arms take turns rep by rep, each `--steps` steps of 2 FetchReach envs through our
default stepping backend (2,750 is one `bench/vs_sb3.py` run: 5 epochs of 10 cycles and a test
batch, 50 steps each):
  env      the step alone, random actions (vs_sb3's env-alone arm);
  ours     the step, then ``DDPG.act`` at batch 2 and ``exploration_actions``, as a training rollout;
  numpy    the step, then the same normalisation and the same weights through numpy float32 matmuls
           (a kernel we do not ship: it changes the actions' last bits, so every curve).
The agent is a Learner's after one training epoch (fitted normalisers, trained weights).
Times are this process's CPU time (one torch thread), which a shared machine's load disturbs less
than wall time. Printed: each arm's median µs per step over reps; the policy's µs per step in the loop
(arm − env) for ours and numpy; the largest |Δu| between the two kernels on the last rep's inputs;
and last `numpy_saves <s> s per vs_sb3 run (<ratio>x ours)`.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import torch


def _learner():
    from cher_sweep.config import TrainConfig
    from cher_sweep.learner.train import Learner
    cfg = TrainConfig.from_dict({"env": "FetchReach-v4", "method": "her", "epochs": 1, "cycles": 10,
                                 "batches": 40, "batch_size": 64, "workers": 1, "rollouts_per_worker": 2,
                                 "test_rollouts": 1, "seed": 0})
    L = Learner(cfg)
    L.run_epoch()
    return L


class NumpyPolicy:
    """π(o, g) of ``agent`` in numpy float32: clip, normalise o‖g, 3×(matmul + ReLU), matmul, tanh."""

    def __init__(self, agent):
        self.agent = agent
        lin = [m for m in agent.actor.net if isinstance(m, torch.nn.Linear)]
        self.layers = [(m.weight.detach().numpy().T.copy(), m.bias.detach().numpy().copy()) for m in lin]

    def __call__(self, o: np.ndarray, g: np.ndarray) -> np.ndarray:
        a = self.agent
        x = a._input(o, g).numpy()
        last = len(self.layers) - 1
        for i, (w, b) in enumerate(self.layers):
            x = x @ w
            x += b
            if i < last:
                np.maximum(x, 0.0, out=x)
        return a.max_u * np.tanh(x)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    ap.add_argument("--reps", type=int, default=7)
    ap.add_argument("--steps", type=int, default=2750)
    args = ap.parse_args()
    torch.set_num_threads(1)

    from cher_sweep.learner.ddpg import exploration_actions
    from cher_sweep.learner.envs import make_env
    from cher_sweep.learner.stepping import make_stepper

    L = _learner()
    agent, c = L.agent, L.cfg
    npol = NumpyPolicy(agent)
    envs = [make_env("FetchReach-v4") for _ in range(2)]
    for j, e in enumerate(envs):
        e.reset(seed=j)
    st = make_stepper(envs, L.cfg.env_backend)
    o, ag, g = np.zeros((2, 10)), np.zeros((2, 3)), np.zeros((2, 3))
    # Observations as a rollout hands them to the policy: float32.
    o32, g32 = np.zeros((2, 10), np.float32), np.zeros((2, 3), np.float32)

    def run(kind: str, rng: np.random.Generator) -> float:
        u = rng.uniform(-1, 1, (2, 4)).astype(np.float32)
        t0 = time.process_time()
        for t in range(args.steps):
            if t % 50 == 0:
                st.reset(o, ag, g)
            st.step(u, o, ag)
            if kind == "env":
                u = rng.uniform(-1, 1, (2, 4)).astype(np.float32)
                continue
            o32[:], g32[:] = o, g
            greedy = agent.act(o32, g32) if kind == "ours" else npol(o32, g32)
            u = exploration_actions(greedy, rng, c.noise_eps, c.random_eps, agent.max_u)
        return (time.process_time() - t0) / args.steps * 1e6

    kinds = ("env", "ours", "numpy")
    times: dict[str, list[float]] = {k: [] for k in kinds}
    for r in range(args.reps):
        for k in kinds[r % 3:] + kinds[:r % 3]:  # the order rotates, so drift hits all three alike
            times[k].append(run(k, np.random.default_rng(r)))
        print(f"rep {r}: " + "  ".join(f"{k} {times[k][-1]:.1f} µs" for k in kinds), flush=True)

    med = {k: statistics.median(v) for k, v in times.items()}
    pol = {k: statistics.median(a - e for a, e in zip(times[k], times["env"])) for k in ("ours", "numpy")}
    du = float(np.abs(agent.act(o32, g32) - npol(o32, g32)).max())
    print("median µs per step: " + "  ".join(f"{k} {med[k]:.1f}" for k in kinds))
    print(f"policy in the loop, µs per step: ours {pol['ours']:.1f}  numpy {pol['numpy']:.1f}")
    print(f"largest |Δu| numpy vs ours: {du:.2e} (not the same bits)" if du else "numpy vs ours: the same bits")
    saved = (pol["ours"] - pol["numpy"]) * 2750 / 1e6
    print(f"numpy_saves {saved:.2f} s per vs_sb3 run ({pol['numpy'] / pol['ours']:.2f}x ours)")


if __name__ == "__main__":
    main()

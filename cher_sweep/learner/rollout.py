"""N·R envs stepped together with one batched policy call per step (A6, A10)."""

from __future__ import annotations

from typing import Callable

import numpy as np

from .ddpg import NonFiniteError
from .stepping import Stepper

Policy = Callable[[np.ndarray, np.ndarray], np.ndarray]

# Baselines retried a failed batch without limit; a policy that keeps producing bad states
# (NaN weights, say) would loop for ever, so after this many discarded batches in a row we stop.
MAX_REGENERATIONS = 10


class Rollouts:
    """Runs one batch of episodes on ``stepper.envs`` (W·R of them, env j = worker j // R).

    Every batch resets all envs and runs exactly T steps; termination and the env's
    own reward are ignored (A6). A batch during which MuJoCo flagged a bad simulation
    state, or whose observations are not finite, is discarded and regenerated (A6), and
    ``regenerated`` counts the discarded batches since the caller last reset it.
    """

    def __init__(self, stepper: Stepper, T: int, obs_dim: int, goal_dim: int, act_dim: int):
        self.stepper, self.T = stepper, T
        self.dims = (obs_dim, goal_dim, act_dim)
        self.regenerated = 0

    @property
    def envs(self) -> list:
        return self.stepper.envs

    def run(self, policy: Policy, with_q: bool = False) -> dict[str, np.ndarray]:
        """Returns o (N, T+1, do), ag (N, T+1, dg), g (N, T, dg), u (N, T, du), success (N,)
        = info['is_success'] at the last step. With with_q, policy returns (actions, Q (N,)) and
        the result also holds mean_q, the mean Q over all steps."""
        for _ in range(MAX_REGENERATIONS + 1):
            out = self._run_once(policy, with_q)
            if out is not None:
                return out
            self.regenerated += 1
        raise NonFiniteError(f"simulation state ({MAX_REGENERATIONS + 1} rollout batches in a row were unstable)")

    def _run_once(self, policy: Policy, with_q: bool) -> dict[str, np.ndarray] | None:
        N, T = len(self.envs), self.T
        do, dg, du = self.dims
        o = np.empty((N, T + 1, do), np.float32)
        ag = np.empty((N, T + 1, dg), np.float32)
        g = np.empty((N, T, dg), np.float32)
        u = np.empty((N, T, du), np.float32)
        q_sum = 0.0
        st = self.stepper
        st.reset(o[:, 0], ag[:, 0], g[:, 0])
        g[:, 1:] = g[:, :1]
        for t in range(T):
            if with_q:
                a, q = policy(o[:, t], g[:, t])
                q_sum += float(q.sum())
            else:
                a = policy(o[:, t], g[:, t])
            u[:, t] = a
            if st.step(a, o[:, t + 1], ag[:, t + 1]):
                return None  # mujoco-py raised here; baselines regenerated the batch
        if not (np.isfinite(o).all() and np.isfinite(ag).all()):
            return None
        out = {"o": o, "ag": ag, "g": g, "u": u, "success": st.success()}
        if with_q:
            out["mean_q"] = np.float32(q_sum / (N * T))
        return out

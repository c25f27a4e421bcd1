"""N·R envs stepped together with one batched policy call per step (A6, A10)."""

from __future__ import annotations

from typing import Callable

import numpy as np

from .ddpg import NonFiniteError

Policy = Callable[[np.ndarray, np.ndarray], np.ndarray]


class Rollouts:
    """Runs one batch of episodes on ``envs`` (W·R of them, env j = worker j // R).

    Every batch resets all envs and runs exactly T steps; termination and the env's
    own reward are ignored (A6).
    """

    def __init__(self, envs: list, T: int, obs_dim: int, goal_dim: int, act_dim: int):
        self.envs, self.T = envs, T
        self.dims = (obs_dim, goal_dim, act_dim)

    def run(self, policy: Policy, with_q: bool = False) -> dict[str, np.ndarray]:
        """Returns o (N, T+1, do), ag (N, T+1, dg), g (N, T, dg), u (N, T, du), success (N,)
        = info['is_success'] at the last step. With with_q, policy returns (actions, Q (N,)) and
        the result also holds mean_q, the mean Q over all steps."""
        N, T = len(self.envs), self.T
        do, dg, du = self.dims
        o = np.empty((N, T + 1, do), np.float32)
        ag = np.empty((N, T + 1, dg), np.float32)
        g = np.empty((N, T, dg), np.float32)
        u = np.empty((N, T, du), np.float32)
        success = np.zeros(N, np.float32)
        q_sum = 0.0
        for j, env in enumerate(self.envs):
            obs, _ = env.reset()
            o[j, 0], ag[j, 0] = obs["observation"], obs["achieved_goal"]
            g[j, :] = obs["desired_goal"]
        for t in range(T):
            if with_q:
                a, q = policy(o[:, t], g[:, t])
                q_sum += float(q.sum())
            else:
                a = policy(o[:, t], g[:, t])
            u[:, t] = a
            for j, env in enumerate(self.envs):
                obs, _, _, _, info = env.step(a[j])
                o[j, t + 1], ag[j, t + 1] = obs["observation"], obs["achieved_goal"]
                if t == T - 1:
                    success[j] = info["is_success"]
        if not (np.isfinite(o).all() and np.isfinite(ag).all()):
            raise NonFiniteError("observation")
        out = {"o": o, "ag": ag, "g": g, "u": u, "success": success}
        if with_q:
            out["mean_q"] = np.float32(q_sum / (N * T))
        return out

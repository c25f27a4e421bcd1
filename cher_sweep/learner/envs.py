"""gymnasium-robotics goal envs: construction, goal facts, and a correct batched reward."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import contextlib
import io

import gymnasium as gym
import numpy as np

# gymnasium-robotics prints a notice about the Adroit envs to stderr at import; it is not ours to show.
with contextlib.redirect_stderr(io.StringIO()):
    import gymnasium_robotics
from gymnasium_robotics.utils import rotations

from ..config import PAPER_ENVS, TrainConfig
from ..schema import ConfigError, suggest
from ..yamlutil import parse_sets, unflatten

gym.register_envs(gymnasium_robotics)


@dataclass(frozen=True)
class EnvSpec:
    """Facts about a goal env that the learner needs before it has stepped it."""

    env_id: str
    obs_dim: int
    goal_dim: int
    act_dim: int
    T: int  # episode length (the TimeLimit); rollouts run exactly T steps (A6)
    max_u: float


def _needs_mujoco_py(env_id: str) -> bool:
    """Whether a registered id is one of gymnasium-robotics' mujoco_py envs (Fetch v1, Hand v0): listed,
    but not buildable here (mujoco_py is not installed, and does not build on current MuJoCo)."""
    return "MujocoPy" in str(gym.registry[env_id].entry_point)


def _buildable_twin(env_id: str) -> str | None:
    """The newest id of the same task that gymnasium-robotics builds with mujoco ("FetchReach-v1" →
    "FetchReach-v4"), or None."""
    task = env_id.rsplit("-v", 1)[0]
    twins = [k for k in gym.registry if k.rsplit("-v", 1)[0] == task and not _needs_mujoco_py(k)]
    return max(twins, key=lambda k: int(k.rsplit("-v", 1)[1]), default=None)


def check_env_id(env_id: str) -> None:
    """Raise ConfigError('env', ...) unless env_id is a registered goal env that builds here: an old
    mujoco_py id is refused at validation, naming the id to use, before anything starts."""
    if env_id not in gym.registry:
        robotics = [k for k in gym.registry if k.startswith(("Fetch", "Hand"))]
        raise ConfigError("env", env_id, "allowed: a gymnasium-robotics goal env id such as "
                          + ", ".join(PAPER_ENVS) + suggest(env_id, robotics))
    if _needs_mujoco_py(env_id):
        twin = _buildable_twin(env_id)
        raise ConfigError("env", env_id, f"allowed: {twin or 'an id of ' + ', '.join(PAPER_ENVS)} ({env_id} is "
                          "gymnasium-robotics' mujoco_py version, which does not build on current MuJoCo)")


def cli_config(flags: dict[str, Any], sets: list[str]) -> TrainConfig:
    """A CLI's TrainConfig: its flags, then its ``--set KEY=VALUE`` list, then the env id checked.
    Raises ConfigError (one line, naming the flag or dotted key)."""
    cfg = TrainConfig.from_dict(unflatten({**flags, **parse_sets(sets)}), source="command line")
    check_env_id(cfg.env)
    return cfg


def make_env(env_id: str) -> gym.Env:
    """The raw goal env, without gymnasium's wrappers.

    We step exactly T steps and ignore termination (A6), so TimeLimit and the
    order/passive checkers add only per-step overhead.
    """
    check_env_id(env_id)
    return gym.make(env_id, disable_env_checker=True).unwrapped


def env_spec(env_id: str, env: gym.Env | None = None) -> EnvSpec:
    check_env_id(env_id)
    env = env if env is not None else make_env(env_id)
    space = env.observation_space
    T = gym.spec(env_id).max_episode_steps
    if T is None:
        raise ConfigError("env", env_id, "allowed: an env registered with max_episode_steps")
    high = np.asarray(env.action_space.high)
    return EnvSpec(env_id, space["observation"].shape[0], space["desired_goal"].shape[0],
                   env.action_space.shape[0], int(T), float(high.max()))


def is_pen(env_id: str) -> bool:
    return env_id.startswith("HandManipulatePen")


class RewardFn:
    """r = compute_reward(ag', g) over any leading batch shape → float32 (docs/algorithm.md A8 step 4).

    gymnasium 1.x wrappers do not forward compute_reward, so it goes through the raw
    env. Block/Egg assert on 3-D batches, hence the flattening. Pen's batched reward
    is wrong upstream (D): its z-ignoring step writes batch *row* 2 instead of the
    Euler-z *column*. Unless ``legacy_pen_reward`` asks for that behaviour on purpose,
    we compute Pen's reward with the column fixed.
    """

    def __init__(self, env: gym.Env, env_id: str, legacy_pen_reward: bool = False):
        self._env = env
        self._fixed_pen = is_pen(env_id) and not legacy_pen_reward

    def __call__(self, ag: np.ndarray, g: np.ndarray) -> np.ndarray:
        lead = ag.shape[:-1]
        a = ag.reshape(-1, ag.shape[-1]).astype(np.float64)
        b = g.reshape(-1, g.shape[-1]).astype(np.float64)
        if self._fixed_pen:
            r = manipulate_sparse_reward(self._env, a, b)
        else:
            r = np.asarray(self._env.compute_reward(a, b, None))
        return r.astype(np.float32).reshape(lead)


def manipulate_sparse_reward(env: Any, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Sparse reward of a HandManipulate env for (B, 7) goals, z-ignoring done per row.

    Mirrors gymnasium-robotics' ``_goal_distance`` but sets the last-axis Euler z
    (``[..., 2]``) instead of the row ``[2]``.
    """
    d_pos = np.zeros(a.shape[0])
    d_rot = np.zeros(a.shape[0])
    if env.target_position != "ignore":
        d_pos = np.linalg.norm(a[:, :3] - b[:, :3], axis=-1)
    if env.target_rotation != "ignore":
        qa, qb = a[:, 3:], b[:, 3:]
        if env.ignore_z_target_rotation:
            ea, eb = rotations.quat2euler(qa), rotations.quat2euler(qb)
            ea[..., 2] = eb[..., 2]
            qa = rotations.euler2quat(ea)
        qd = rotations.quat_mul(qa, rotations.quat_conjugate(qb))
        d_rot = 2 * np.arccos(np.clip(qd[..., 0], -1.0, 1.0))
    ok = (d_pos < env.distance_threshold) & (d_rot < env.rotation_threshold)
    return ok.astype(np.float32) - 1.0


def rng_state(env: gym.Env) -> dict:
    """The env's generator state: all an env carries across episodes, since every rollout resets."""
    return env.np_random.bit_generator.state


def set_rng_state(env: gym.Env, state: dict) -> None:
    env.np_random.bit_generator.state = state

"""Env stepping backends: gymnasium-robotics' own ``step()``, and a direct MuJoCo stepper equal to it bit for bit.

Both step a list of raw (unwrapped) gymnasium-robotics envs together and write
observation and achieved goal into caller-owned rows. Reset is always gymnasium-robotics'
own ``reset()`` (goal sampling and initial-state randomness happen there, once per episode).

The MuJoCo backend does what ``BaseRobotEnv.step()`` does that matters, in the same order
and with the same float dtypes, but with every joint, actuator, site and mocap address
looked up once instead of by name on every step:

    clip the action to the action space → set ctrl (and mocap for Fetch) as ``_set_action``
    → ``mj_step(nstep=n_substeps)`` → the env's step callback → observation by array indexing

Success (``info['is_success']``) is computed only when asked for (the final step, A6);
the env's own reward is never needed (the sampler recomputes rewards, A8).

Instability (A6): MuJoCo 3 does not raise on a bad state the way mujoco-py did; it warns
(``mjWARN_BADQACC``, ``mjWARN_BADCTRL``, …), bumps ``data.warning[i].number`` and, for a
bad qpos/qvel/qacc, silently resets the state. Both backends therefore report whether any
warning counter moved during the step, so the caller can discard the rollout batch as
baselines did when mujoco-py raised.
"""

from __future__ import annotations

import sys
from typing import Protocol

import mujoco
import numpy as np
from gymnasium_robotics.envs.fetch.fetch_env import MujocoFetchEnv
from gymnasium_robotics.envs.robot_env import BaseRobotEnv
from gymnasium_robotics.envs.shadow_dexterous_hand.hand_env import MujocoHandEnv
from gymnasium_robotics.envs.shadow_dexterous_hand.manipulate import MujocoManipulateEnv
from gymnasium_robotics.envs.shadow_dexterous_hand.reach import FINGERTIP_SITE_NAMES, MujocoHandReachEnv
from gymnasium_robotics.utils import rotations

from ..config import EnvBackend


class Stepper(Protocol):
    envs: list

    def reset(self, o: np.ndarray, ag: np.ndarray, g: np.ndarray) -> None:
        """Reset every env (gymnasium's reset()); write o (N, do), ag (N, dg), g (N, dg)."""

    def step(self, a: np.ndarray, o: np.ndarray, ag: np.ndarray) -> bool:
        """Step env j with a[j] (a: (N, du)); write o[j], ag[j]. True if MuJoCo warned (bad state)."""

    def success(self) -> np.ndarray:
        """(N,) float32: ``info['is_success']`` of the last step."""


def _warnings(env) -> np.ndarray:
    # A live view of the int counters: no per-step attribute lookups through the bindings.
    return env.data.warning.number


class GymnasiumStepper:
    """The reference: ``env.step()`` per env, as gymnasium-robotics defines it."""

    def __init__(self, envs: list):
        self.envs = envs
        self._warn = [_warnings(e) for e in envs]
        self._success = np.zeros(len(envs), np.float32)

    def reset(self, o, ag, g) -> None:
        for j, env in enumerate(self.envs):
            obs, _ = env.reset()
            o[j], ag[j], g[j] = obs["observation"], obs["achieved_goal"], obs["desired_goal"]

    def step(self, a, o, ag) -> bool:
        bad = False
        for j, env in enumerate(self.envs):
            before = int(self._warn[j].sum())
            obs, _, _, _, info = env.step(a[j])
            o[j], ag[j] = obs["observation"], obs["achieved_goal"]
            self._success[j] = info["is_success"]
            bad |= int(self._warn[j].sum()) != before
        return bad

    def success(self) -> np.ndarray:
        return self._success.copy()


# --------------------------------------------------------------------------------------
# the direct MuJoCo backend: one driver per env, with its addresses and array views

def _robot_joint_addresses(env) -> tuple[np.ndarray, np.ndarray]:
    """qpos and qvel indices of ``robot_get_obs``: joints named robot*, in model order.

    Returns None where a joint is not 1-D (that helper stacks per-joint arrays, so only
    hinge/slide joints give the flat vectors we index here).
    """
    m = env.model
    qa, da = [], []
    for name in env._model_names.joint_names:
        if not name.startswith("robot"):
            continue
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        if m.jnt_type[jid] not in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
            return None
        qa.append(m.jnt_qposadr[jid])
        da.append(m.jnt_dofadr[jid])
    return np.asarray(qa, np.intp), np.asarray(da, np.intp)


class _Driver:
    """Addresses and views of one env's model/data (the views stay valid: MjData never reallocates)."""

    def __init__(self, env):
        self.env = env
        self.m, self.d = env.model, env.data
        self.nstep = env.n_substeps
        d = self.d
        self.qpos, self.qvel, self.ctrl = d.qpos, d.qvel, d.ctrl
        self.site_xpos = d.site_xpos
        self.warn = _warnings(env)
        self.ag_dim = env.observation_space["achieved_goal"].shape[0]


class _FetchDriver(_Driver):
    """``MujocoFetchEnv``: mocap + gripper ctrl, block-gripper callback, ``generate_mujoco_observations``."""

    def __init__(self, env):
        super().__init__(env)
        m, d = self.m, self.d
        self.dt = env.n_substeps * m.opt.timestep  # the same expression, so the same double
        self.xpos, self.xquat = d.xpos, d.xquat
        self.mocap_pos, self.mocap_quat = d.mocap_pos, d.mocap_quat
        # reset_mocap2body_xpos: every weld, in model order (a later one overwrites an earlier one).
        self.welds = []
        for eq_type, o1, o2 in zip(m.eq_type, m.eq_obj1id, m.eq_obj2id):
            if eq_type != mujoco.mjtEq.mjEQ_WELD:
                continue
            mid = m.body_mocapid[o1]
            body = o2
            if mid == -1:
                mid, body = m.body_mocapid[o2], o1
            self.welds.append((int(mid), int(body)))
        # ctrl_set_action: the 2 gripper entries after the 7 mocap ones, only when the model has actuators.
        self.gripper = []
        if len(d.ctrl) > 0:
            for i in range(2):
                pos = m.actuator_biastype[i] != 0
                self.gripper.append((i, pos, int(m.jnt_qposadr[m.actuator_trnid[i, 0]]) if pos else -1))
        self.block = bool(env.block_gripper)
        adr = lambda n: int(m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)])  # noqa: E731
        if self.block:
            self.finger_adr = (adr("robot0:l_gripper_finger_joint"), adr("robot0:r_gripper_finger_joint"))
        qa, da = _robot_joint_addresses(env)
        self.grip_q, self.grip_d = qa[-2:], da[-2:]
        site = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, n)  # noqa: E731
        self.grip = site("robot0:grip")
        self.has_object = bool(env.has_object)
        self.jacp = np.zeros((3, m.nv))
        if self.has_object:
            self.obj = site("object0")
            self.site_xmat = d.site_xmat
            self.jacp_o, self.jacr_o = np.zeros((3, m.nv)), np.zeros((3, m.nv))

    @staticmethod
    def prepare(a: np.ndarray) -> np.ndarray:
        # `pos_ctrl *= 0.05` on the (float32) action copy: the same product, batched.
        return a[:, :3] * 0.05

    def apply(self, a: np.ndarray, pos_ctrl: np.ndarray) -> None:
        for i, pos, qadr in self.gripper:
            g = 0.0 if self.block else a[3]
            # data.ctrl[i] = action[i] (torque) or qpos[idx] + action[i] (position actuator)
            self.ctrl[i] = self.qpos[qadr] + np.float64(g) if pos else np.float64(g)
        for mid, body in self.welds:
            self.mocap_pos[mid] = self.xpos[body]
            self.mocap_quat[mid] = self.xquat[body]
        # mocap_pos + pos_delta, mocap_quat + quat_delta with the fixed [1, 0, 1, 0] rotation
        self.mocap_pos[0] = self.mocap_pos[0] + pos_ctrl.astype(np.float64)
        self.mocap_quat[0] = self.mocap_quat[0] + _FETCH_ROT

    def callback(self) -> None:
        if self.block:
            self.qpos[self.finger_adr[0]] = 0.0
            self.qpos[self.finger_adr[1]] = 0.0
            # The callback's mj_forward matters only for what is read before the next mj_step,
            # which recomputes everything from qpos/qvel/ctrl/mocap (and the warm start that
            # mj_step itself saved): the observation reads site_xpos (kinematics) and
            # mj_jacSite, which needs cdof and subtree_com (comPos). Those two stages are the
            # same arithmetic on the same inputs, hence the same bits (tested), at ~1/8 the cost.
            mujoco.mj_kinematics(self.m, self.d)
            mujoco.mj_comPos(self.m, self.d)

    def observe(self, o: np.ndarray, ag: np.ndarray) -> None:
        m, d, dt = self.m, self.d, self.dt
        grip_pos = self.site_xpos[self.grip]
        mujoco.mj_jacSite(m, d, self.jacp, None, self.grip)
        grip_velp = (self.jacp @ self.qvel) * dt
        gripper_state = self.qpos[self.grip_q]
        gripper_vel = self.qvel[self.grip_d] * dt
        if not self.has_object:
            o[0:3], o[3:5], o[5:8], o[8:10] = grip_pos, gripper_state, grip_velp, gripper_vel
            ag[:] = grip_pos
            return
        object_pos = self.site_xpos[self.obj]
        object_rot = rotations.mat2euler(self.site_xmat[self.obj].reshape(3, 3))
        mujoco.mj_jacSite(m, d, self.jacp_o, None, self.obj)
        object_velp = (self.jacp_o @ self.qvel) * dt
        mujoco.mj_jacSite(m, d, None, self.jacr_o, self.obj)
        object_velr = (self.jacr_o @ self.qvel) * dt
        object_rel_pos = object_pos - grip_pos
        object_velp -= grip_velp
        o[0:3], o[3:6], o[6:9], o[9:11] = grip_pos, object_pos, object_rel_pos, gripper_state
        o[11:14], o[14:17], o[17:20], o[20:23], o[23:25] = object_rot, object_velp, object_velr, grip_velp, gripper_vel
        ag[:] = object_pos


_FETCH_ROT = np.array([1.0, 0.0, 1.0, 0.0])


class _HandDriver(_Driver):
    """``MujocoHandEnv._set_action`` with absolute control: ctrl = clip(centre + a·range, ctrlrange)."""

    def __init__(self, env):
        super().__init__(env)
        self.qa, self.da = _robot_joint_addresses(env)
        self.nq = len(self.qa)

    @classmethod
    def prepare_for(cls, env, a: np.ndarray) -> np.ndarray:
        ctrlrange = env.model.actuator_ctrlrange
        actuation_range = (ctrlrange[:, 1] - ctrlrange[:, 0]) / 2.0
        actuation_center = (ctrlrange[:, 1] + ctrlrange[:, 0]) / 2.0
        return np.clip(actuation_center + a * actuation_range, ctrlrange[:, 0], ctrlrange[:, 1])

    def apply(self, a: np.ndarray, ctrl: np.ndarray) -> None:
        self.ctrl[:] = ctrl

    def callback(self) -> None:
        pass


class _HandReachDriver(_HandDriver):
    def __init__(self, env):
        super().__init__(env)
        self.tips = np.asarray([mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_SITE, n) for n in FINGERTIP_SITE_NAMES])

    def observe(self, o: np.ndarray, ag: np.ndarray) -> None:
        n = self.nq
        tips = self.site_xpos[self.tips].ravel()
        o[:n], o[n:2 * n], o[2 * n:] = self.qpos[self.qa], self.qvel[self.da], tips
        ag[:] = tips


class _ManipulateDriver(_HandDriver):
    def __init__(self, env):
        super().__init__(env)
        jid = mujoco.mj_name2id(self.m, mujoco.mjtObj.mjOBJ_JOINT, "object:joint")
        self.obj_q = int(self.m.jnt_qposadr[jid])
        self.obj_d = int(self.m.jnt_dofadr[jid])

    def observe(self, o: np.ndarray, ag: np.ndarray) -> None:
        n, q, v = self.nq, self.obj_q, self.obj_d
        o[:n], o[n:2 * n] = self.qpos[self.qa], self.qvel[self.da]
        o[2 * n:2 * n + 6], o[2 * n + 6:] = self.qvel[v:v + 6], self.qpos[q:q + 7]
        ag[:] = self.qpos[q:q + 7]


def _driver_class(env) -> type[_Driver] | None:
    """The driver that reproduces this env's step(), or None when we do not know its step exactly."""
    cls = type(env)
    if getattr(env, "render_mode", None) is not None or cls.step is not BaseRobotEnv.step:
        return None
    if isinstance(env, MujocoFetchEnv):
        same = (cls._set_action is MujocoFetchEnv._set_action and cls._step_callback is MujocoFetchEnv._step_callback
                and cls.generate_mujoco_observations is MujocoFetchEnv.generate_mujoco_observations
                and cls._get_obs is MujocoFetchEnv._get_obs and env.model.nmocap == 1)
        return _FetchDriver if same and _robot_joint_addresses(env) is not None else None
    if isinstance(env, MujocoHandEnv):
        if env.relative_control or cls._set_action is not MujocoHandEnv._set_action \
                or cls._step_callback is not BaseRobotEnv._step_callback or _robot_joint_addresses(env) is None:
            return None
        if isinstance(env, MujocoHandReachEnv) and cls._get_obs is MujocoHandReachEnv._get_obs:
            return _HandReachDriver
        if isinstance(env, MujocoManipulateEnv) and cls._get_obs is MujocoManipulateEnv._get_obs:
            return _ManipulateDriver
    return None


class MujocoStepper:
    """All N envs stepped through their model/data directly; bit-identical to ``GymnasiumStepper``."""

    def __init__(self, envs: list):
        self.envs = envs
        cls = _driver_class(envs[0])
        assert cls is not None and all(type(e) is type(envs[0]) for e in envs)
        self.drivers = [cls(e) for e in envs]
        self._prepare = (cls.prepare if cls is _FetchDriver else
                         (lambda a, env=envs[0]: _HandDriver.prepare_for(env, a)))
        space = envs[0].action_space
        self.low, self.high = space.low, space.high
        self._ag = np.zeros((len(envs), self.drivers[0].ag_dim))  # float64, as _get_obs returns it
        self._warned = [int(d.warn.sum()) for d in self.drivers]

    def reset(self, o, ag, g) -> None:
        for j, env in enumerate(self.envs):
            obs, _ = env.reset()
            o[j], ag[j], g[j] = obs["observation"], obs["achieved_goal"], obs["desired_goal"]
            self._ag[j] = obs["achieved_goal"]
        # reset() may clear (mj_resetData) or raise (a manipulate env's settling steps) warnings
        self._warned = [int(d.warn.sum()) for d in self.drivers]

    def step(self, a, o, ag) -> bool:
        a = np.clip(a, self.low, self.high)  # as step() does, before _set_action
        prep = self._prepare(a)
        bad = False
        ag64, warned = self._ag, self._warned
        for j, drv in enumerate(self.drivers):
            drv.apply(a[j], prep[j])
            mujoco.mj_step(drv.m, drv.d, nstep=drv.nstep)
            drv.callback()
            drv.observe(o[j], ag64[j])
            ag[j] = ag64[j]
            w = int(drv.warn.sum())
            if w != warned[j]:
                warned[j], bad = w, True
        return bad

    def success(self) -> np.ndarray:
        return np.array([e._is_success(self._ag[j], e.goal) for j, e in enumerate(self.envs)], np.float32)


def supports_mujoco(env) -> bool:
    return _driver_class(env) is not None


def make_stepper(envs: list, backend: EnvBackend, env_id: str = "", note: bool = True) -> Stepper:
    """The stepper for ``backend``; an env whose step() we do not reproduce falls back to gymnasium
    (with a one-line note on stderr unless ``note`` is False)."""
    if backend == "mujoco":
        if supports_mujoco(envs[0]):
            return MujocoStepper(envs)
        if note:
            print(f"note: env_backend mujoco does not cover {env_id or type(envs[0]).__name__}; "
                  "stepping it with gymnasium", file=sys.stderr)
    return GymnasiumStepper(envs)

"""The direct MuJoCo stepping backend equals gymnasium-robotics' step() bit for bit."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
import torch

from cher_sweep import metrics as M
from cher_sweep.config import PAPER_ENVS, DDPGConfig, TrainConfig
from cher_sweep.learner.ddpg import DDPG, NonFiniteError, exploration_actions
from cher_sweep.learner.envs import make_env
from cher_sweep.learner.rollout import MAX_REGENERATIONS, Rollouts
from cher_sweep.learner.stepping import GymnasiumStepper, MujocoStepper, make_stepper
from cher_sweep.learner.train import Learner, main
from conftest import TIMING



def twin_steppers(env_id: str, seeds: list[int]):
    """The same envs twice, seeded alike: one list stepped by gymnasium, the other by MuJoCo directly."""
    a, b = [make_env(env_id) for _ in seeds], [make_env(env_id) for _ in seeds]
    for s, ea, eb in zip(seeds, a, b):
        ea.reset(seed=s)
        eb.reset(seed=s)
    return GymnasiumStepper(a), MujocoStepper(b)


def dims(env):
    sp = env.observation_space
    return sp["observation"].shape[0], sp["desired_goal"].shape[0], env.action_space.shape[0]


def assert_same_episodes(env_id: str, seeds: list[int], episodes: int, action_seed: int) -> None:
    """Whole episodes, float64 (what _get_obs returns): observations, goals, warnings, final success."""
    ref, fast = twin_steppers(env_id, seeds)
    do, dg, du = dims(ref.envs[0])
    T = gym.spec(env_id).max_episode_steps
    rng = np.random.default_rng(action_seed)
    N = len(seeds)
    for ep in range(episodes):
        bufs = [[np.full((N, d), np.nan) for d in (do, dg, dg)] for _ in range(2)]
        ref.reset(*bufs[0])
        fast.reset(*bufs[1])
        for x, y in zip(*bufs):
            np.testing.assert_array_equal(x, y)
        (o1, ag1, _), (o2, ag2, _) = bufs
        for t in range(T):
            # beyond ±1 too, so that step()'s clipping is exercised
            a = rng.uniform(-1.3, 1.3, size=(N, du)).astype(np.float32)
            assert ref.step(a, o1, ag1) == fast.step(a, o2, ag2) == False  # noqa: E712
            assert np.array_equal(o1, o2) and np.array_equal(ag1, ag2), f"{env_id} episode {ep} step {t}"
        np.testing.assert_array_equal(ref.success(), fast.success())


@pytest.mark.parametrize("env_id", PAPER_ENVS)
def test_random_actions_bit_identical(env_id):
    assert_same_episodes(env_id, seeds=[0, 7], episodes=1, action_seed=0)


@pytest.mark.slow
@pytest.mark.parametrize("env_id", PAPER_ENVS + ("FetchPush-v4", "FetchPickAndPlace-v4"))
def test_random_actions_bit_identical_more_seeds(env_id):
    for s in range(3):
        assert_same_episodes(env_id, seeds=[10 * s, 10 * s + 1, 10 * s + 2], episodes=3, action_seed=s)


def policy_rollouts(env_id: str, seeds: list[int], batches: int, torch_seed: int):
    """Exploring DDPG actions (a fresh actor, noise and random actions) through Rollouts, both backends."""
    ref, fast = twin_steppers(env_id, seeds)
    do, dg, du = dims(ref.envs[0])
    T = gym.spec(env_id).max_episode_steps
    agent = DDPG(do, dg, du, DDPGConfig(), 0.98, torch.Generator().manual_seed(torch_seed))
    out = []
    for st in (ref, fast):
        rng = np.random.default_rng(torch_seed)
        pol = lambda o, g: exploration_actions(agent.act(o, g), rng, 0.2, 0.3, 1.0)  # noqa: E731
        r = Rollouts(st, T, do, dg, du)
        out.append([r.run(pol) for _ in range(batches)])
    return out


@pytest.mark.parametrize("env_id", PAPER_ENVS)
def test_policy_rollouts_bit_identical(env_id):
    ref, fast = policy_rollouts(env_id, [3, 4], batches=1, torch_seed=0)
    for x, y in zip(ref, fast):
        for k in ("o", "ag", "g", "u", "success"):
            np.testing.assert_array_equal(x[k], y[k], err_msg=k)


@pytest.mark.slow
@pytest.mark.parametrize("env_id", PAPER_ENVS)
def test_policy_rollouts_bit_identical_more_seeds(env_id):
    for s in range(3):
        ref, fast = policy_rollouts(env_id, [s, s + 100], batches=3, torch_seed=s)
        for x, y in zip(ref, fast):
            for k in ("o", "ag", "g", "u", "success"):
                np.testing.assert_array_equal(x[k], y[k], err_msg=k)


def test_unknown_step_falls_back_to_gymnasium(capsys):
    envs = [make_env("HandManipulateBlock_BooleanTouchSensors-v1")]
    st = make_stepper(envs, "mujoco", "HandManipulateBlock_BooleanTouchSensors-v1")
    assert isinstance(st, GymnasiumStepper)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "HandManipulateBlock_BooleanTouchSensors-v1" in err[0]
    assert isinstance(make_stepper([make_env("HandReach-v3")], "mujoco"), MujocoStepper)


# ---- instability (A6) --------------------------------------------------------------

@pytest.mark.parametrize("env_id", ["FetchReach-v4", "HandReach-v3"])
def test_non_finite_action_is_flagged_by_both_backends(env_id):
    ref, fast = twin_steppers(env_id, [0])
    do, dg, du = dims(ref.envs[0])
    for st in (ref, fast):
        o, ag, g = np.zeros((1, do)), np.zeros((1, dg)), np.zeros((1, dg))
        st.reset(o, ag, g)
        assert not st.step(np.zeros((1, du), np.float32), o, ag)
        # Fetch: NaN mocap → bad qacc, MuJoCo resets the state; hand: NaN ctrl, zeroed. Obs stay finite.
        assert st.step(np.full((1, du), np.nan, np.float32), o, ag)
        assert np.isfinite(o).all()


def nan_once(policy, env_index: int = 0):
    calls = {"n": 0}

    def pol(o, g, **kw):
        if kw:  # test rollouts (with Q) stay as they are
            return policy(o, g, **kw)
        a = policy(o, g)
        calls["n"] += 1
        if calls["n"] == 1:
            a = a.copy()
            a[env_index] = np.nan
        return a
    return pol


@pytest.mark.parametrize("env_id", ["FetchReach-v4", "HandManipulateEggFull-v1"])
def test_unstable_batch_is_regenerated_identically(env_id):
    results = []
    for backend in (GymnasiumStepper, MujocoStepper):
        envs = [make_env(env_id) for _ in range(2)]
        for j, e in enumerate(envs):
            e.reset(seed=j)
        do, dg, du = dims(envs[0])
        rng = np.random.default_rng(0)
        r = Rollouts(backend(envs), gym.spec(env_id).max_episode_steps, do, dg, du)
        out = r.run(nan_once(lambda o, g: rng.uniform(-1, 1, (len(o), du)).astype(np.float32), env_index=1))
        assert r.regenerated == 1 and np.isfinite(out["u"]).all() and np.isfinite(out["o"]).all()
        results.append(out)
    for k in ("o", "ag", "g", "u", "success"):
        np.testing.assert_array_equal(results[0][k], results[1][k])


def test_persistently_unstable_policy_stops_the_run():
    envs = [make_env("HandReach-v3")]
    r = Rollouts(MujocoStepper(envs), 50, *dims(envs[0]))
    with pytest.raises(NonFiniteError, match="simulation state"):
        r.run(lambda o, g: np.full((1, 20), np.nan, np.float32))
    assert r.regenerated == MAX_REGENERATIONS + 1


def test_learner_counts_regenerated_batches():
    L = Learner(TrainConfig.from_dict({"env": "FetchReach-v4", "scale": "smoke", "epochs": 1}))
    L.agent.act = nan_once(L.agent.act)
    res = L.run_epoch()
    assert res[M.REGENERATED] == 1
    assert np.isfinite(L.buffers.data["o"][:, :L.buffers.n_stored]).all()


# ---- end to end ----------------------------------------------------------------------

def cli_lines(capsys, env_id: str, backend: str) -> list[dict]:
    assert main(["--env", env_id, "--scale", "smoke", "--epochs", "2", "--json", "--set", f"env_backend={backend}"]) == 0
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert len(lines) == 2
    return [{k: v for k, v in d.items() if k not in TIMING} for d in lines]


@pytest.mark.parametrize("env_id", ["FetchReach-v4"])
def test_cli_json_identical_between_backends(capsys, env_id):
    assert cli_lines(capsys, env_id, "gymnasium") == cli_lines(capsys, env_id, "mujoco")


@pytest.mark.slow
@pytest.mark.parametrize("env_id", PAPER_ENVS[1:])
def test_cli_json_identical_between_backends_hand(capsys, env_id):
    assert cli_lines(capsys, env_id, "gymnasium") == cli_lines(capsys, env_id, "mujoco")


def test_env_backend_is_recorded_and_validated():
    from cher_sweep.schema import ConfigError
    assert TrainConfig().env_backend == "mujoco"
    assert TrainConfig.from_dict({"env_backend": "gymnasium"}).to_dict()["env_backend"] == "gymnasium"
    with pytest.raises(ConfigError, match="env_backend: got 'mjc'; allowed: mujoco | gymnasium"):
        TrainConfig.from_dict({"env_backend": "mjc"})


def test_checkpoint_of_one_backend_continues_on_the_other():
    from cher_sweep.learner.train import run_training
    base = {"env": "FetchReach-v4", "scale": "smoke", "epochs": 2}
    whole = run_training(TrainConfig.from_dict({**base, "env_backend": "gymnasium"}))
    states = []
    run_training(TrainConfig.from_dict({**base, "epochs": 1, "env_backend": "gymnasium"}),
                 report=lambda res, state: states.append(state()))
    rest = run_training(TrainConfig.from_dict({**base, "env_backend": "mujoco"}), restore=states[-1])
    drop = lambda d: {k: v for k, v in d.items() if k not in TIMING}  # noqa: E731
    assert drop(rest[-1]) == drop(whole[-1])

import numpy as np
import pytest

from pathlib import Path

from cher_sweep.config import PAPER_ENVS
from cher_sweep.schema import ConfigError
from cher_sweep.learner.envs import RewardFn, check_env_id, env_spec, make_env

PEN = "HandManipulatePenRotate-v1"
ROOT = Path(__file__).resolve().parents[2]


def random_goals(env, rng, n):
    """Goals around the env's own: reached, rotated a little, rotated a lot, and z-only rotations."""
    env.reset(seed=int(rng.integers(1 << 30)))
    g = np.repeat(env.goal[None], n, 0).astype(np.float64)
    ag = g.copy()
    ag[:, 3:] += rng.normal(scale=rng.choice([0.0, 0.02, 0.3], size=(n, 1)), size=(n, 4))
    ag[:, 3:] /= np.linalg.norm(ag[:, 3:], axis=1, keepdims=True)
    return ag, g


def test_pen_batched_reward_equals_per_row_reward():
    env = make_env(PEN)
    rng = np.random.default_rng(0)
    fixed = RewardFn(env, PEN)
    for _ in range(5):
        ag, g = random_goals(env, rng, 64)
        # a pure rotation about z must be ignored by Pen's success test
        from gymnasium_robotics.utils import rotations
        e = rotations.quat2euler(g[:8, 3:])
        e[:, 2] += rng.uniform(-3, 3, 8)
        ag[:8, 3:] = rotations.euler2quat(e)
        per_row = np.array([env.compute_reward(ag[i], g[i], None) for i in range(len(g))], np.float32)
        np.testing.assert_array_equal(fixed(ag, g), per_row)
        assert (per_row[:8] == 0).all()


def test_legacy_pen_reward_reproduces_the_upstream_batch_bug():
    env = make_env(PEN)
    rng = np.random.default_rng(1)
    ag, g = random_goals(env, rng, 64)
    legacy = RewardFn(env, PEN, legacy_pen_reward=True)
    np.testing.assert_array_equal(legacy(ag, g), env.compute_reward(ag, g, None))
    with pytest.raises(IndexError):
        legacy(ag[:2], g[:2])  # B < 3 raises upstream (docs/algorithm.md D)
    assert RewardFn(env, PEN)(ag[:2], g[:2]).shape == (2,)


@pytest.mark.parametrize("env_id", ["FetchReach-v4", "HandManipulateBlockRotateXYZ-v1"])
def test_batched_reward_any_leading_shape(env_id):
    env = make_env(env_id)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    d = env.goal.shape[0]
    g = env.goal + rng.normal(scale=0.01, size=(4, 5, d))
    ag = env.goal + rng.normal(scale=0.01, size=(4, 5, d))
    r = RewardFn(env, env_id)(ag, g)
    assert r.shape == (4, 5) and r.dtype == np.float32
    per = np.array([[env.compute_reward(ag[i, j], g[i, j], None) for j in range(5)] for i in range(4)])
    np.testing.assert_array_equal(r, per)


def test_env_facts_of_the_paper_envs():
    facts = {e: env_spec(e) for e in PAPER_ENVS}
    assert (facts["FetchReach-v4"].obs_dim, facts["FetchReach-v4"].goal_dim, facts["FetchReach-v4"].act_dim) == (10, 3, 4)
    assert facts["FetchReach-v4"].T == 50 and facts["HandReach-v3"].T == 50
    assert facts["HandReach-v3"].goal_dim == 15
    assert all(facts[e].T == 100 and facts[e].goal_dim == 7 for e in PAPER_ENVS[2:])


def test_unknown_env_is_a_config_error_with_a_suggestion():
    with pytest.raises(ConfigError, match="env: got 'FetchReach-v9'.*did you mean"):
        check_env_id("FetchReach-v9")


@pytest.mark.parametrize("old, new", [("FetchReach-v1", "FetchReach-v4"), ("HandReach-v0", "HandReach-v3"),
                                      ("HandManipulateBlockRotateXYZ-v0", "HandManipulateBlockRotateXYZ-v1")])
def test_an_old_mujoco_py_id_is_refused_naming_the_one_that_builds(old, new):
    with pytest.raises(ConfigError) as e:
        check_env_id(old)
    msg = str(e.value)
    assert msg.startswith(f"env: got {old!r}; allowed: {new} (") and "mujoco_py" in msg and "\n" not in msg


def test_an_old_id_is_one_line_before_a_dry_run_starts(tmp_path):
    import subprocess
    import sys
    r = subprocess.run([sys.executable, "-m", "cher_sweep.run", "search_spaces/fetchreach.yaml", "--dry-run",
                        "--set", "env=FetchReach-v1", "--storage", str(tmp_path)], cwd=ROOT, capture_output=True,
                       text=True, timeout=300, check=False)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr[-2000:]
    assert r.stderr.strip().count("\n") == 0 and "FetchReach-v4" in r.stderr, r.stderr

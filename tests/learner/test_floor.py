"""test/met_at_reset, the floor of a test score, and its recomputation from the seed alone."""

import numpy as np

from cher_sweep import metrics as M
from cher_sweep.config import TrainConfig
from cher_sweep.learner.envs import make_env
from cher_sweep.learner.floor import main, met_at_reset
from cher_sweep.learner.seeding import int_seeds
from cher_sweep.learner.train import run_training


def hand(**kw):
    d = {"env": "HandReach-v3", "scale": "smoke", "epochs": 3, "cycles": 1, "batches": 2, "workers": 2,
         "test_rollouts": 5, "seed": 1}
    d.update(kw)
    return TrainConfig.from_dict(d)


def test_learner_reports_what_the_seed_alone_gives_whatever_the_policy():
    cfg = hand()
    her = [h[M.TEST_MET_AT_RESET] for h in run_training(cfg)]
    ddpg = [h[M.TEST_MET_AT_RESET] for h in run_training(hand(method="ddpg", cycles=2))]
    assert her == ddpg  # a different policy and training: same test goals, same floor
    np.testing.assert_array_equal(her, met_at_reset(cfg))
    assert 0 < sum(her) and max(her) < 0.5  # HandReach: about 1 goal in 10 is the initial pose


def test_floor_counts_the_goals_that_are_the_initial_pose():
    # Plain-loop oracle: on HandReach the goals met at reset are exactly those equal to the initial pose.
    cfg = hand(epochs=2, seed=4)
    envs = [make_env(cfg.env) for _ in range(cfg.n_envs)]
    for env, s in zip(envs, int_seeds(cfg.seed, "envs", cfg.n_envs)):
        env.reset(seed=s)
    want = []
    for _ in range(cfg.epochs):
        hits = 0
        for _ in range(cfg.test_rollouts):
            for env in envs:
                obs, _ = env.reset()
                hits += bool(np.allclose(obs["desired_goal"], env.initial_goal))
        want.append(hits / (cfg.test_rollouts * cfg.n_envs))
    np.testing.assert_allclose(met_at_reset(cfg), want)


def test_cli_prints_one_row_per_seed_and_rejects_bad_input(capsys):
    assert main(["--env", "HandReach-v3", "--scale", "smoke", "--epochs", "2", "--seeds", "2"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[2].startswith("0 ") and out[3].startswith("1 ") and out[-1].startswith("all   mean")
    assert main(["--env", "HandRech-v3"]) == 2
    assert "env" in capsys.readouterr().err
    assert main(["--seeds", "0"]) == 2
    assert main(["--set", "test_rollouts=[1"]) == 2
    assert "test_rollouts: got '[1'; the value must parse as YAML" in capsys.readouterr().err


def test_pen_with_the_legacy_reward_reports_the_true_floor_on_few_envs():
    # Upstream's batched Pen reward indexes row 2: the floor must not go through it (1 worker, 2 envs).
    cfg = TrainConfig.from_dict({"env": "HandManipulatePenRotate-v1", "scale": "smoke", "epochs": 1, "cycles": 1,
                                 "batches": 1, "test_rollouts": 2, "legacy_pen_reward": True})
    got = [h[M.TEST_MET_AT_RESET] for h in run_training(cfg)]
    np.testing.assert_array_equal(got, met_at_reset(cfg))


def test_cli_bounds_the_seed_count(capsys):
    assert main(["--seeds", str(10**9)]) == 2
    assert capsys.readouterr().err.strip() == ("error: command line: --seeds: got 1000000000; allowed: a count ≥ 1 "
                                               "and ≤ 1,000 (cher_sweep.learner.floor.MAX_SEEDS)")

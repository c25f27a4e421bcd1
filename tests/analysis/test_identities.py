"""Identical configurations have one identity (cher_sweep.config.constant_lambda): λ0 = 0 is fixed λ = 0
under any η and schedule, and η = 0 at λ0 = c is fixed λ = c. Each pair trains the same curve, run for run
(a short run without Ray), and carries one group_id, so a sweep trains it once; the id its config as
written had stays among the ids its runs may carry (runs recorded before the rule)."""

from __future__ import annotations

import pytest

from cher_sweep.config import TrainConfig, group_id, group_ids
from cher_sweep.learner.train import run_training
from cher_sweep.sweep.spec import load_spec

from conftest import untimed


def cher(**cher_keys) -> TrainConfig:
    return TrainConfig.from_dict({"env": "FetchReach-v4", "scale": "smoke", "method": "cher", "epochs": 3,
                                  "cycles": 2, "batches": 2, "test_rollouts": 2, "workers": 2, "seed": 3,
                                  "cher": cher_keys})


PAIRS = {
    "lambda0 = 0 is fixed 0": (cher(lambda0=0.0), cher(lambda_schedule="fixed", fixed_lambda=0.0)),
    "lambda0 = 0 under a fast eta is fixed 0": (cher(lambda0=0.0, lambda_growth_per_epoch=7.752),
                                                 cher(lambda_schedule="fixed", fixed_lambda=0.0)),
    "lambda0 = 0 per episode is fixed 0": (cher(lambda0=0.0, lambda_schedule="per_episode"),
                                           cher(lambda_schedule="fixed", fixed_lambda=0.0)),
    "eta = 0 at lambda0 = 1 is fixed 1": (cher(lambda_growth_per_epoch=1.0),
                                          cher(lambda_schedule="fixed", fixed_lambda=1.0)),
    "eta = 0 at lambda0 = 2.5 is fixed 2.5": (cher(lambda0=2.5, lambda_growth_per_epoch=1.0),
                                              cher(lambda_schedule="fixed", fixed_lambda=2.5)),
    "a fixed lambda ignores lambda0 and its pace": (cher(lambda_schedule="fixed", fixed_lambda=10.0, lambda0=4.0,
                                                         lambda_growth_per_epoch=7.752),
                                                    cher(lambda_schedule="fixed", fixed_lambda=10.0)),
}


@pytest.mark.parametrize("a, b", PAIRS.values(), ids=PAIRS.keys())
def test_identical_configurations_train_one_curve_and_have_one_id(a, b):
    assert group_id(a) == group_id(b)
    assert untimed(run_training(a)) == untimed(run_training(b))


def test_a_moving_lambda_is_not_merged():
    """The curriculum (λ0 = 1, the authors' growth) is not fixed λ = 1: λ moves, and the curves differ."""
    moving, fixed = cher(), cher(lambda_schedule="fixed", fixed_lambda=1.0)
    assert group_id(moving) != group_id(fixed)
    assert group_ids(moving) == (group_id(moving),)


def test_runs_recorded_as_written_stay_the_configurations():
    """A λ0 = 0 run recorded before the rule carries the id of its config as written: still one of its ids;
    a fixed-λ config's id is what it always was (the committed fixed-λ runs keep theirs)."""
    lam0, fixed = PAIRS["lambda0 = 0 is fixed 0"]
    assert group_ids(lam0)[0] == group_id(fixed) and len(group_ids(lam0)) == 2
    assert group_ids(fixed) == (group_id(fixed),)


def test_a_sweep_holding_both_forms_trains_them_once(tmp_path):
    spec = tmp_path / "both.yaml"
    spec.write_text("name: both\nscale: smoke\nbase: {env: FetchReach-v4, method: cher}\n"
                    "grid:\n  - {cher.lambda0: [0, 1]}\n  - {cher.lambda_schedule: [fixed], cher.fixed_lambda: [0]}\n")
    s = load_spec(spec)
    assert len(s.points) == 2 and s.merged == 1

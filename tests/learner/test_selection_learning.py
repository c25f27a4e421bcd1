"""Learning with the selectors: CHER (both variants) and HEREBP solve FetchReach.

Like tests/learner/test_train.py::test_her_learns_fetchreach: 1 worker, 10 cycles, ≥ 0.9 test
success by epoch 5, seed 0. Seed 0 was the first seed tried for each method; observed
curves (test success by epoch, when written): cher 0.20 0.75 0.95 0.95 1.00,
cher@paper 0.35 0.55 0.85 0.85 1.00, herebp 0.30 0.35 0.75 1.00 1.00.
"""

from __future__ import annotations

import pytest

from cher_sweep import metrics as M
from cher_sweep.config import TrainConfig
from cher_sweep.learner.train import run_training


@pytest.mark.slow
@pytest.mark.parametrize("method,variant", [("cher", "authors"), ("cher", "paper"), ("herebp", None)],
                         ids=["cher_authors", "cher_paper", "herebp"])
def test_selector_learns_fetchreach(method, variant):
    d = {"env": "FetchReach-v4", "method": method, "epochs": 5, "cycles": 10, "workers": 1, "seed": 0}
    if variant:
        d["cher"] = {"variant": variant}
    h = run_training(TrainConfig.from_dict(d))
    assert len(h) == 5
    assert max(r[M.TEST_SUCCESS] for r in h) >= 0.9, [r[M.TEST_SUCCESS] for r in h]

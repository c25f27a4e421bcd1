"""Analysis statistics, exactly: batched vs per-replicate P(X > Y), its interval, ties, empty configurations.

Exact behaviour written to kill the mutants `make mutation` found surviving (issue 8 item 7):
plain-loop oracles and properties on data that tells variants apart."""

from __future__ import annotations

import math

import numpy as np
import pytest


def test_prob_improvement_batched_equals_the_per_replicate_loop():
    from analysis import stats

    x = np.array([[0.0, 0.5, 1.0], [1.0, 1.0, 1.0], [0.2, 0.2, 0.9]])  # replicates with different tie rates
    y = np.array([[0.5, 1.0], [1.0, 1.0], [0.1, 0.2]])
    want = [stats.prob_improvement(a, b) for a, b in zip(x, y)]
    np.testing.assert_allclose(stats._prob_improvement_batched(x, y), want)
    assert want == [pytest.approx((1 + 0.5 * 2) / 6), 0.5, pytest.approx((4 + 0.5 * 2) / 6)]


def test_a_configuration_without_a_common_epoch_gets_an_empty_row(tmp_path):
    from analysis import load_sweeps
    from analysis.curves import config_curves
    from analysis.synthetic import TrialSpec, make_sweep
    from analysis.tables import summarize

    sw = make_sweep(tmp_path, "gap", [TrialSpec(method="her", seeds=(s,)) for s in range(3)], epochs=2,
                    curve=lambda cfg, seed, epoch: 0.5)
    (f,) = [f for f in sw.glob("*/curves.csv") if ",her,,,,,,0," in f.read_text()]
    head, first, *rest = f.read_text().splitlines(keepends=True)
    f.write_text(head + "".join(rest))  # seed 0 never reported epoch 1 (an empty rate in a row is refused)
    s = summarize(config_curves(load_sweeps(sw).frame)).iloc[0]
    assert s["n_seeds"] == 3 and s["final_epoch"] == 0
    assert math.isnan(s["final_median"]) and math.isnan(s["auc_of_median"]) and math.isnan(s["best_median"])


def test_prob_improvement_ci_checks_tasks_and_honours_alpha():
    from analysis import stats

    x, y = [np.array([0.1, 0.5, 0.9, 0.3])], [np.array([0.2, 0.4, 0.6, 0.0])]
    with pytest.raises(ValueError, match="^xs and ys need the same, non-zero number of tasks$"):
        stats.prob_improvement_ci(x, y + y, np.random.default_rng(0))
    with pytest.raises(ValueError, match="non-zero number of tasks"):
        stats.prob_improvement_ci([], [], np.random.default_rng(0))
    p, lo95, hi95 = stats.prob_improvement_ci(x, y, np.random.default_rng(0), reps=500)
    p2, lo50, hi50 = stats.prob_improvement_ci(x, y, np.random.default_rng(0), reps=500, alpha=0.5)
    assert p == p2 == pytest.approx((1 + 3 + 4 + 2) / 16)
    assert lo95 < lo50 <= p <= hi50 < hi95  # same replicates, a narrower interval


def test_mann_whitney_on_identical_values_is_one():
    from analysis import stats

    assert stats.mann_whitney_p([0.5, 0.5, 0.5], [0.5, 0.5]) == 1.0
    assert stats.mann_whitney_p([0.0, 1.0], [0.0, 1.0]) == pytest.approx(1.0)

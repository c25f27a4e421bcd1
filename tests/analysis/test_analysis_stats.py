"""analysis.stats on hand-computed examples (no Ray, no torch)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats as sps
from analysis import render
from analysis import stats
import math


def test_median_iqr_five_seeds_per_epoch():
    x = np.array([[1, 2], [2, 4], [3, 6], [4, 8], [5, 10]], float)  # (runs=5, epochs=2)
    med, q25, q75 = stats.median_iqr(x)
    # Sorted a ≤ b ≤ c ≤ d ≤ e: median c, IQR [b, d] (linear interpolation, type 7).
    np.testing.assert_allclose(med, [3, 6])
    np.testing.assert_allclose(q25, [2, 4])
    np.testing.assert_allclose(q75, [4, 8])


def test_median_iqr_four_seeds_interpolates_and_ignores_nan():
    x = np.array([[0.0, 1.0], [1.0, np.nan], [2.0, 3.0], [10.0, np.nan]])
    med, q25, q75 = stats.median_iqr(x)
    # [0, 1, 2, 10]: positions 0.75 and 2.25 → 0.75 and 2 + 0.25·8 = 4; median (1 + 2)/2.
    assert (med[0], q25[0], q75[0]) == (1.5, 0.75, 4.0)
    # Second epoch, NaN dropped: [1, 3] → median 2, q25 1.5, q75 2.5.
    assert (med[1], q25[1], q75[1]) == (2.0, 1.5, 2.5)


def test_iqm_trims_a_quarter_each_side():
    assert stats.iqm([1, 2, 3, 4, 100]) == pytest.approx(3.0)  # int(0.25·5) = 1 cut each side
    assert stats.iqm(np.arange(1, 9)) == pytest.approx(4.5)  # 2 cut each side: mean(3, 4, 5, 6)
    np.testing.assert_allclose(stats.iqm(np.array([[1, 2, 3, 4, 100], [0, 0, 1, 1, 1]]), axis=1), [3.0, 2 / 3])


def test_auc_and_epochs_to_reach():
    assert stats.auc([0.0, 0.5, 1.0]) == pytest.approx(0.5)
    assert stats.auc([1.0] * 7) == 1.0
    c = [0.1, 0.6, 0.95, 0.9]
    assert stats.epochs_to_reach(c, 0.5) == 2
    assert stats.epochs_to_reach(c, 0.9) == 3
    assert stats.epochs_to_reach(c, 0.99) is None
    assert stats.epochs_to_reach(c, 0.5, epochs=np.array([5, 10, 15, 20])) == 10


def test_prob_improvement_counts_pairs_and_ties():
    # 1<2, 1<2, 2=2, 2=2, 3>2, 3>2 → (2 + ½·2) / 6
    assert stats.prob_improvement([1, 2, 3], [2, 2]) == pytest.approx(0.5)
    assert stats.prob_improvement([3, 4], [1, 2]) == 1.0
    assert stats.prob_improvement([1, 3], [2]) == 0.5
    assert stats.prob_improvement([0.9, 0.8, 1.0], [0.8, 0.7]) == pytest.approx((1 + 0.5) / 6 + 4 / 6)


def test_prob_improvement_is_mann_whitney_u_over_nm():
    rng = np.random.default_rng(3)
    x, y = rng.integers(0, 5, 7).astype(float), rng.integers(0, 5, 5).astype(float)
    u = sps.mannwhitneyu(x, y, alternative="two-sided").statistic
    assert stats.prob_improvement(x, y) == pytest.approx(u / (7 * 5))


def test_bootstrap_is_seeded_and_brackets_the_point():
    xs = [np.array([0.2, 0.4, 0.5, 0.7, 0.9])]
    a = stats.iqm_ci(xs, np.random.default_rng(1), reps=500)
    b = stats.iqm_ci(xs, np.random.default_rng(1), reps=500)
    assert a == b
    p, lo, hi = a
    assert p == pytest.approx((0.4 + 0.5 + 0.7) / 3)
    assert lo <= p <= hi and 0.2 <= lo and hi <= 0.9


def test_stratified_bootstrap_resamples_within_tasks():
    # Task A always 0, task B always 1: any within-task resample has IQM of [0]*5+[1]*5 = 0.5 exactly;
    # pooling across tasks would not.
    p, lo, hi = stats.iqm_ci([np.zeros(5), np.ones(5)], np.random.default_rng(0), reps=300)
    assert (p, lo, hi) == (0.5, 0.5, 0.5)


def test_compare_separates_five_clear_seeds():
    x, y = np.array([0.9, 0.92, 0.95, 0.97, 1.0]), np.array([0.1, 0.2, 0.3, 0.4, 0.5])
    c = stats.compare("CHER", "HER", [x], [y], np.random.default_rng(0), reps=500)
    assert c.p_improve == 1.0 and (c.lo, c.hi) == (1.0, 1.0)
    assert c.p_value == pytest.approx(2 / 252)  # exact two-sided: 2 of C(10, 5) orderings
    assert c.separated
    assert render.comparison_sentence(c, "FetchReach-v4").startswith("FetchReach-v4: CHER beats HER (5 vs 5 seeds)")


def test_compare_says_plainly_when_five_seeds_cannot_separate():
    x, y = np.array([0.5, 0.7, 0.8, 0.9, 1.0]), np.array([0.6, 0.65, 0.75, 0.85, 0.95])
    c = stats.compare("CHER", "HER", [x], [y], np.random.default_rng(0), reps=500)
    assert not c.separated
    assert c.lo < 0.5 < c.hi and c.p_value >= 0.05
    said = render.comparison_sentence(c)
    assert "5 vs 5 seeds cannot separate CHER from HER" in said and "CI includes 0.5" in said


def test_compare_identical_scores():
    c = stats.compare("CHER", "HER", [np.ones(5)], [np.ones(5)], np.random.default_rng(0), reps=100)
    assert (c.p_improve, c.lo, c.hi, c.p_value, c.separated) == (0.5, 0.5, 0.5, 1.0, False)


def test_aggregate_prob_improvement_is_mean_over_envs():
    xs = [np.array([1.0, 1.0]), np.array([0.0, 0.0])]
    ys = [np.array([0.0, 0.0]), np.array([0.0, 0.0])]
    p, lo, hi = stats.prob_improvement_ci(xs, ys, np.random.default_rng(0), reps=100)
    assert (p, lo, hi) == (0.75, 0.75, 0.75)  # env 1: 1.0, env 2: all ties 0.5


def test_noether_seeds_give_their_power_on_resampled_observed_values():
    """Fig. 2a's CHER vs HER per-run AUCs (reports/data): Noether's seeds per arm at the observed P(X > Y)
    and the Holm level 0.025 reject in about 80 % of simulated studies that resample those values, and
    today's 20 seeds in far fewer."""
    from pathlib import Path

    from analysis.load import load_sweeps
    from analysis.report import sweep_curves

    data = Path(__file__).resolve().parents[2] / "reports" / "data" / "fetchreach"
    res = load_sweeps([data])
    cs = {c.label: c for c in sweep_curves(res, res.sweeps[0])}
    x, y = cs["CHER"].auc_runs, cs["HER"].auc_runs
    p = stats.prob_improvement(x, y)
    n = int(stats.noether_seeds(p, 0.025))
    assert 55 <= n <= 85, (p, n)

    def power(k: int, sims: int = 1000) -> float:
        rng = np.random.default_rng(k)
        xs = rng.choice(x, size=(sims, k)) + rng.uniform(0, 1e-9, (sims, k))  # break exact ties, not order
        ys = rng.choice(y, size=(sims, k)) + rng.uniform(0, 1e-9, (sims, k))
        return float(np.mean(sps.mannwhitneyu(xs, ys, axis=1, method="asymptotic").pvalue < 0.025))

    assert 0.72 <= power(n) <= 0.88
    assert power(20) < 0.45


def test_equivalence_seeds_match_the_chance_a_ci_fits_inside_the_bands():
    """Two alike arms: the BCa CI of P(X > Y) lies inside (0.29, 0.71) about as often as the normal
    approximation behind ``equivalence_seeds`` says; at 10 seeds per arm it cannot."""
    n = int(stats.equivalence_seeds(0.5, 0.21))
    assert 35 <= n <= 45
    assert not stats.equivalence_possible(10, 10, 0.21) and stats.equivalence_possible(20, 20, 0.21)
    rng = np.random.default_rng(3)
    fits = []
    for i in range(40):
        a, b = rng.normal(size=n), rng.normal(size=n)
        s = stats.pair_statistics(a, b, np.random.default_rng(i), n_resamples=1000)
        fits.append(s.lo > 0.29 and s.hi < 0.71)
    assert 0.6 <= np.mean(fits) <= 0.97


def test_pair_statistics_is_scipys_bca_and_its_mc_error_is_small():
    rng = np.random.default_rng(0)
    x, y = rng.normal(0.5, 1, 15), rng.normal(0, 1, 15)
    s = stats.pair_statistics(x, y, np.random.default_rng(1))
    assert s.p_improve == pytest.approx(stats.prob_improvement(x, y))
    assert s.lo < s.p_improve < s.hi and s.p_method == "exact"
    assert s.p_value == pytest.approx(sps.mannwhitneyu(x, y, method="exact").pvalue)
    ends = [stats.pair_statistics(x, y, np.random.default_rng(k)) for k in range(2, 5)]
    # three bootstrap seeds: the ends move by about their Monte-Carlo error, not more
    assert max(abs(e.hi - s.hi) for e in ends) <= 4 * max(s.hi_mcse, 1 / (2 * 15 * 15))
    assert 0 < s.hi_mcse < 0.01
    assert stats.holm_levels([0.01, 0.04, 0.03]).tolist() == pytest.approx([0.05 / 3, 0.05, 0.025])


# ---- exact behaviour against plain-loop oracles, written to kill what `make mutation` left alive (-m exact) ----

@pytest.mark.exact
def test_prob_improvement_batched_equals_the_per_replicate_loop():
    from analysis import stats

    x = np.array([[0.0, 0.5, 1.0], [1.0, 1.0, 1.0], [0.2, 0.2, 0.9]])  # replicates with different tie rates
    y = np.array([[0.5, 1.0], [1.0, 1.0], [0.1, 0.2]])
    want = [stats.prob_improvement(a, b) for a, b in zip(x, y)]
    np.testing.assert_allclose(stats._p_improve_axis(x, y), want)
    assert want == [pytest.approx((1 + 0.5 * 2) / 6), 0.5, pytest.approx((4 + 0.5 * 2) / 6)]


@pytest.mark.exact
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


@pytest.mark.exact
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


@pytest.mark.exact
def test_mann_whitney_on_identical_values_is_one():
    from analysis import stats

    assert stats.mann_whitney_p([0.5, 0.5, 0.5], [0.5, 0.5]) == 1.0
    assert stats.mann_whitney_p([0.0, 1.0], [0.0, 1.0]) == pytest.approx(1.0)

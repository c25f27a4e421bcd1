"""analysis.sequential: O'Brien–Fleming-type boundaries against published values, the per-look statistics
against scipy and analysis.stats, Holm with α recycling, and the family-wise error under the null by
simulation on FetchReach's observed per-seed AUCs (no training)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats as sps

from analysis import sequential as S
from analysis import stats
from analysis.load import load_sweeps

ROOT = Path(__file__).resolve().parents[1]


# Lan–DeMets O'Brien–Fleming-type spending, equally spaced looks, two-sided α = 0.05 (α/2 per side):
# ldbounds' bounds(t, iuse = c(1, 1), alpha = c(0.025, 0.025)) and gsDesign's sfLDOF (test.type = 2),
# e.g. Jennison & Turnbull (2000) §7.2; rpact's "asOF" at one-sided 0.025 gives the same values.
PUBLISHED = {
    2: (2.9626, 1.9686),
    3: (3.7103, 2.5114, 1.9930),
    5: (4.8769, 3.3569, 2.6803, 2.2898, 2.0310),
}


@pytest.mark.parametrize("k", sorted(PUBLISHED))
def test_obf_boundaries_match_published_values(k):
    c = S.obf_boundaries(np.arange(1, k + 1) / k, 0.05)
    np.testing.assert_allclose(c, PUBLISHED[k], atol=2e-3)


def test_one_look_is_the_fixed_design_and_spending_ends_at_alpha():
    assert S.obf_boundaries([1.0], 0.05)[0] == pytest.approx(sps.norm.isf(0.025), abs=1e-9)
    assert S.obf_spending(np.array([1.0]), 0.01)[0] == pytest.approx(0.01)
    # unequal fractions (a look came out short): still α in all, and a smaller level gives wider bounds
    c05, c01 = S.obf_boundaries([0.3, 0.55, 1.0], 0.05), S.obf_boundaries([0.3, 0.55, 1.0], 0.01)
    assert (c01 > c05).all()


def test_boundaries_spend_what_they_promise_by_joint_normal():
    """P(cross by look k) under the canonical joint normal (corr √(t_i/t_j)), by scipy's multivariate
    normal CDF, equals the spending function at t_k."""
    t = np.array([0.25, 0.5, 1.0])
    c = S.obf_boundaries(t, 0.05)
    cov = np.sqrt(np.minimum.outer(t, t) / np.maximum.outer(t, t))
    for k in range(1, 4):
        inside = sps.multivariate_normal(np.zeros(k), cov[:k, :k]).cdf(c[:k], lower_limit=-c[:k])
        assert 1 - inside == pytest.approx(S.obf_spending(t[k - 1:k], 0.05)[0], abs=3e-4)


def test_bad_fractions_refused():
    with pytest.raises(ValueError, match="increase"):
        S.obf_boundaries([0.5, 0.5, 1.0], 0.05)
    with pytest.raises(ValueError, match="alpha"):
        S.obf_boundaries([1.0], 0.0)


def test_mann_whitney_z_with_ties_matches_scipy_asymptotic():
    rng = np.random.default_rng(3)
    for n, m in ((5, 5), (12, 9), (40, 33)):
        x, y = rng.integers(0, 6, n) / 5, rng.integers(0, 6, m) / 5  # many ties, as success rates have
        z = float(S.mann_whitney_z(x, y))
        p = sps.mannwhitneyu(x, y, method="asymptotic", use_continuity=False).pvalue
        assert 2 * sps.norm.sf(abs(z)) == pytest.approx(p, rel=1e-9)
    assert S.mann_whitney_z(np.ones(4), np.ones(4)) == 0.0
    batch = S.mann_whitney_z(rng.random((7, 6)), rng.random((7, 8)))
    assert batch.shape == (7,)


def test_prob_improvement_and_delong_se():
    rng = np.random.default_rng(4)
    x, y = rng.integers(0, 4, 15) / 3, rng.integers(0, 4, 11) / 3
    p, se = S.prob_improvement_se(x, y)
    assert float(p) == pytest.approx(stats.prob_improvement(x, y), abs=1e-12)
    # DeLong from its definition: the placements' variances
    h = (x[:, None] > y[None]) + 0.5 * (x[:, None] == y[None])
    want = math.sqrt(h.mean(1).var(ddof=1) / 15 + h.mean(0).var(ddof=1) / 11)
    assert float(se) == pytest.approx(max(want, math.sqrt(27 / (12 * 165))), rel=1e-9)
    # all tied: the null's se, never zero
    assert float(S.prob_improvement_se(np.ones(5), np.ones(5))[1]) == pytest.approx(math.sqrt(11 / 300))


def test_large_effect_ruled_out_follows_the_claims_rule():
    lo, hi = np.array([0.3, 0.3, 0.2]), np.array([0.7, 0.72, 0.6])
    assert S.large_effect_ruled_out(">", lo, hi).tolist() == [True, False, True]
    assert S.large_effect_ruled_out("≈", lo, hi).tolist() == [True, False, False]


def test_holm_recycles_alpha_to_earlier_looks():
    """Two hypotheses, two looks each. B at its last look sits between the α/2 and the α boundary: alone
    it is not rejected, but once A is, B's level doubles and the same look now crosses."""
    t = [[0.5, 1.0], [0.5, 1.0]]
    b = S.family_bounds(t, 0.05)
    zb = (b[1, 0, 1] + b[1, 1, 1]) / 2
    assert not S.holm_reject(np.array([[0.0, 0.0], [0.0, zb]]), b).any()
    assert S.holm_reject(np.array([[b[0, 0, 0] + 0.1, np.nan], [0.0, -zb]]), b).tolist() == [True, True]
    adj = S.holm_adjusted_p([[b[0, 0, 0] + 0.1], [0.0, zb]], t)
    assert adj[0] < 0.05 and adj[1] < 0.05  # rejected at 0.05 ⇔ adjusted p ≤ 0.05
    adj_alone = S.holm_adjusted_p([[0.0, 0.0], [0.0, zb]], t)
    assert adj_alone[1] > 0.05 and adj_alone[0] == 1.0


def _fetchreach_pool() -> np.ndarray:
    """The per-seed AUCs of CHER and HER in reports/data/fetchreach, pooled: (40,)."""
    df = load_sweeps([ROOT / "reports/data/fetchreach"]).frame
    d = df[df["method"].isin(["cher", "her"])].sort_values("epoch")
    return d.groupby(["trial_dir", "seed"])["test/success_rate"].mean().to_numpy()


@pytest.mark.parametrize("futility", [True, False])
def test_family_wise_error_under_the_null_stays_at_alpha(futility):
    """Both arms of every check drawn from one pool of observed per-seed values: the share of simulated
    plans with any separation stays ≤ α within Monte-Carlo error (3 standard errors), for a family
    like Fig. 3's (one check in 4 looks of 5, two checks in one look of 5) and one like Fig. 4's
    (two checks in 3 looks of 20)."""
    pool = _fetchreach_pool()
    assert pool.size == 40 and np.unique(pool).size < 40  # ties, as in the real data
    plans, alpha = 3000, 0.05
    rng = np.random.default_rng(20)
    for looks, expects in ((([5, 10, 15, 20], [5], [5]), (">", ">", "≈")),
                           (([20, 40, 60], [20, 40, 60]), (">", "≤"))):
        out = S.simulate_family(pool, looks, expects, alpha, plans, rng, futility=futility)
        fwer = out["rejected"].any(axis=1).mean()
        assert fwer <= alpha + 3 * math.sqrt(alpha * (1 - alpha) / plans), (looks, fwer)
        assert fwer > 0.005  # the test can fail: it does reject sometimes
        assert (out["runs"] <= np.array([lk[-1] for lk in looks])).all()


def test_power_at_a_real_effect_exceeds_the_null():
    """X drawn from the top half of the pool: the sequential design separates it far more often than α,
    and stops early in some plans."""
    pool = np.sort(_fetchreach_pool())
    out = S.simulate_family(pool, ([20, 40, 60],), (">",), 0.05, 1000, np.random.default_rng(5), effect=pool[20:])
    assert out["rejected"].mean() > 0.5
    assert (out["look"] < 3).any()


def test_sequential_imports_neither_torch_nor_ray():
    """Nor the learner or the sweep layer: analysis reads only cher_sweep's stdlib contract."""
    import subprocess
    import sys
    code = ("import sys, analysis.sequential; print(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('torch', 'ray') or m.startswith(('cher_sweep.learner', 'cher_sweep.sweep'))))")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120, check=False)
    assert r.returncode == 0 and r.stdout.strip() == "[]", r.stdout + r.stderr

"""analysis.sequential: O'Brien–Fleming-type boundaries against published values, the per-look statistics
against scipy and analysis.stats, Holm with α recycling, and the family-wise error under the null by
simulation on FetchReach's observed per-seed AUCs (no training)."""

from __future__ import annotations

import math
from pathlib import Path
import numpy as np
import pytest
from scipy import stats as sps
from analysis import verdicts as V
from analysis import sequential as S
from analysis import stats
from analysis.load import load_sweeps

ROOT = Path(__file__).resolve().parents[2]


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
    assert V.large_effect_ruled_out(">", lo, hi).tolist() == [True, False, True]
    assert V.large_effect_ruled_out("≈", lo, hi).tolist() == [True, False, False]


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


# ---- exact behaviour against plain-loop oracles, written to kill what `make mutation` left alive (-m exact) ----

# --------------------------------------------------------------------------------------
# oracles: one pair, one look, one plan at a time


def _u_and_ties(x, y):
    """U of X (ties ½) over every pair, and the pooled sample's tie sizes."""
    u = sum((a > b) + 0.5 * (a == b) for a in x for b in y)
    counts: dict[float, int] = {}
    for v in list(x) + list(y):
        counts[float(v)] = counts.get(float(v), 0) + 1
    return u, list(counts.values())


def mw_z_loop(x, y):
    n, m = len(x), len(y)
    u, sizes = _u_and_ties(x, y)
    N = n + m
    var = n * m / 12 * ((N + 1) - sum(t ** 3 - t for t in sizes) / (N * (N - 1)))
    return 0.0 if var <= 1e-12 else (u - n * m / 2) / math.sqrt(var)


def p_se_loop(x, y):
    """P(X > Y) + ½P(X = Y) and DeLong's se (placements' variances, ddof 1), floored at the null's."""
    n, m = len(x), len(y)
    h = [[(a > b) + 0.5 * (a == b) for b in y] for a in x]
    v10 = [sum(row) / m for row in h]
    v01 = [sum(h[i][j] for i in range(n)) / n for j in range(m)]

    def var(v):
        if len(v) < 2:
            return 0.0
        mu = sum(v) / len(v)
        return sum((a - mu) ** 2 for a in v) / (len(v) - 1)

    se = math.sqrt(var(v10) / n + var(v01) / m)
    return sum(v10) / n, max(se, math.sqrt((n + m + 1) / (12 * n * m)))


def ruled_out_loop(expect, lo, hi):
    return hi < V.LARGE if expect in (">", "≤") else (lo > 1 - V.LARGE and hi < V.LARGE)


def replay_plan(xs, ys, looks, expects, alpha, futility):
    """One simulated plan, look by look, with the scalar oracles above and ``holm_reject_one``:
    → (rejected (H,), runs (H,), look (H,), z at the stopping look (H,))."""
    H, K = len(looks), max(len(lk) for lk in looks)
    z: list[list[float]] = [[] for _ in range(H)]
    t: list[list[float]] = [[] for _ in range(H)]
    stop = [0] * H
    rej = np.zeros(H, bool)
    for k in range(K):
        for i, lk in enumerate(looks):
            if k < len(lk) and not stop[i]:
                z[i].append(mw_z_loop(xs[i, :lk[k]], ys[i, :lk[k]]))
                t[i].append(lk[k] / lk[-1])  # equal arms: (n·n/2n) / (N·N/2N)
        rej = S.holm_reject_one([np.array(zi) for zi in z], t, alpha)
        r = int(rej.sum())
        for i, lk in enumerate(looks):
            if k >= len(lk) or stop[i]:
                continue
            closing = bool(rej[i])
            if futility:
                p, se = p_se_loop(xs[i, :lk[k]], ys[i, :lk[k]])
                full = [lk[j] / lk[-1] for j in range(len(lk))]  # a stopped look's fractions as planned
                c = S.obf_boundaries(full, alpha / (H - min(r, H - 1)))[k]
                closing |= ruled_out_loop(expects[i], p - c * se, p + c * se)
            if closing or k == len(lk) - 1:
                stop[i] = k + 1
    runs = [looks[i][stop[i] - 1] for i in range(H)]
    return rej, runs, stop, [z[i][stop[i] - 1] for i in range(H)]


# --------------------------------------------------------------------------------------
# per-look statistics


@pytest.mark.exact
@pytest.mark.parametrize("n, m", [(1, 1), (1, 5), (2, 2), (2, 7), (6, 4), (13, 11)])
def test_statistics_match_the_pair_loops_small_samples_included(n, m):
    rng = np.random.default_rng(n * 100 + m)
    for vals in (rng.random, lambda k: rng.integers(0, 3, k) / 2):  # continuous, and many ties
        x, y = vals(n), vals(m)
        assert float(S.mann_whitney_z(x, y)) == pytest.approx(mw_z_loop(x, y), abs=1e-12)
        p, se = S.prob_improvement_se(x, y)
        want_p, want_se = p_se_loop(x, y)
        assert (float(p), float(se)) == pytest.approx((want_p, want_se), abs=1e-12)
    # one run each, apart: (U − ½)/σ with U = 1, σ² = 1·1/12·3
    assert float(S.mann_whitney_z([1.0], [0.0])) == pytest.approx(1.0)


@pytest.mark.exact
def test_delong_se_above_its_floor_matches_the_placements():
    """Bimodal X against a constant Y: the placements spread, so DeLong's se (not the floor) is the answer."""
    x, y = np.array([0, 0, 0, 1, 1, 1.0]), np.full(6, 0.5)
    p, se = S.prob_improvement_se(x, y)
    assert float(se) == pytest.approx(math.sqrt(0.3 / 6), abs=1e-12)
    assert math.sqrt(0.3 / 6) > math.sqrt(13 / 432)  # the floor, √((N + 1)/(12nm)), is below it
    assert float(p) == 0.5
    # and the other way round, with two Y runs: Y's placements carry the whole variance
    assert float(S.prob_improvement_se(np.full(6, 0.5), np.array([0.0, 1.0]))[1]) == pytest.approx(0.5, abs=1e-12)


@pytest.mark.exact
def test_statistics_batched_row_by_row():
    rng = np.random.default_rng(11)
    x, y = rng.integers(0, 4, (5, 7)) / 3, rng.integers(0, 4, (5, 9)) / 3
    z = S.mann_whitney_z(x, y)
    p, se = S.prob_improvement_se(x, y)
    assert z.shape == p.shape == se.shape == (5,)
    for b in range(5):
        assert z[b] == pytest.approx(mw_z_loop(x[b], y[b]), abs=1e-12)
        assert (p[b], se[b]) == pytest.approx(p_se_loop(x[b], y[b]), abs=1e-12)


@pytest.mark.exact
def test_information_fractions_and_their_cap():
    n, m = np.array([3, 5, 8, 12]), np.array([4, 5, 9, 14])
    want = [(a * b / (a + b)) / (10 * 10 / 20) for a, b in zip(n, m)]
    np.testing.assert_allclose(S.information_fractions(n, m, 10, 10), np.minimum(want, 1.0), rtol=1e-12)
    assert S.information_fractions(np.array([12]), np.array([14]), 10, 10).tolist() == [1.0]  # past the end
    assert S.information_fractions(np.array([0]), np.array([3]), 10, 10).tolist() == [0.0]


# --------------------------------------------------------------------------------------
# boundaries and stopping rules at their edges


@pytest.mark.exact
def test_spending_and_boundary_inputs_at_their_edges():
    assert S.obf_spending(np.array([0.0, 0.5]), 0.05)[0] == 0.0
    for bad in ([0.0, 1.0], [0.5, 1.5]):
        with pytest.raises(ValueError, match="increase within"):
            S.obf_boundaries(bad, 0.05)
    with pytest.raises(ValueError, match="alpha"):
        S.obf_boundaries([1.0], 1.0)


@pytest.mark.exact
def test_large_effect_ruled_out_is_strict_at_the_bands():
    lo, hi = np.array([1 - V.LARGE, 0.3, 0.3]), np.array([0.6, V.LARGE, 0.7])
    for expect in (">", "≤", "≈"):
        got = V.large_effect_ruled_out(expect, lo, hi).tolist()
        assert got == [ruled_out_loop(expect, a, b) for a, b in zip(lo, hi)], expect
    assert V.large_effect_ruled_out("≈", lo, hi).tolist() == [False, False, True]
    with pytest.raises(ValueError, match="expect must be one of"):
        V.large_effect_ruled_out("<", lo, hi)


# --------------------------------------------------------------------------------------
# Holm with α recycling


@pytest.mark.exact
def test_holm_rejects_at_the_boundary_itself_and_both_implementations_agree():
    t = [[0.25, 0.5, 1.0], [1.0], [0.5, 1.0]]
    b = S.family_bounds(t, 0.05)
    z = np.full((3, 3), np.nan)
    z[1, 0] = b[1, 0, 0]  # exactly on its α/3 boundary: |Z| ≥ c rejects
    assert S.holm_reject(z, b).tolist() == [False, True, False]
    assert S.holm_reject_one([np.array([np.nan] * 3), np.array([b[1, 0, 0]]), np.array([np.nan] * 2)], t, 0.05)[1]
    rng = np.random.default_rng(2)
    for _ in range(300):
        zs = [rng.normal(0, 2.2, len(ti)) for ti in t]
        padded = np.full((3, 3), np.nan)
        for i, zi in enumerate(zs):
            padded[i, :len(zi)] = zi
        assert S.holm_reject(padded, b).tolist() == S.holm_reject_one(zs, t, 0.05).tolist()


@pytest.mark.exact
def test_adjusted_p_is_the_fixed_designs_at_one_look_and_recycles_to_later_hypotheses():
    for zv in (1.2, 2.1, 2.9):
        want = 2 * sps.norm.sf(zv)
        assert S.holm_adjusted_p([[zv]], [[1.0]])[0] == pytest.approx(want, rel=0.011)
    # two one-look hypotheses: Holm's adjusted p's are 2·p_min and max(2·p_min, p_other)
    got = S.holm_adjusted_p([[1.0], [2.5]], [[1.0], [1.0]])
    p1, p2 = 2 * sps.norm.sf(1.0), 2 * sps.norm.sf(2.5)
    assert got[1] == pytest.approx(2 * p2, rel=0.011) and got[0] == pytest.approx(max(p1, 2 * p2), rel=0.011)
    # below the floor, and neither a floored nor an unrejected hypothesis ends the others' search
    got = S.holm_adjusted_p([[9.0], [2.5]], [[1.0], [1.0]])
    assert got[0] == 1e-4 and got[1] == pytest.approx(p2, rel=0.011)
    assert S.holm_adjusted_p([[0.0], [9.0]], [[1.0], [1.0]]).tolist() == [1.0, 1e-4]


# --------------------------------------------------------------------------------------
# a simulated plan, replayed


@pytest.mark.exact
@pytest.mark.parametrize("futility, cut", [(True, 8), (False, 8), (True, 20), (True, None)])
def test_simulated_plans_replay_look_by_look(futility, cut):
    """simulate_family's vectorised plans against the same draws replayed one plan at a time (its draw
    order: X for every plan, hypothesis and run, then Y). X from the pool's top values (a milder and a
    stronger effect), so plans separate, rule out and run to the end, some at their first looks; or,
    under the null, a long "≈" check whose repeated CI fits the bands before its last look."""
    pool = np.round(np.random.default_rng(0).beta(2, 5, 40), 2)
    effect = None if cut is None else np.sort(pool)[cut:]
    looks, expects = (([20, 40, 60], [10, 20]), ("≈", ">")) if cut is None else \
        (([10, 20, 30, 40], [5], [12, 24]), (">", "≈", "≤"))
    alpha, plans, nmax = 0.05, 40, max(lk[-1] for lk in looks)
    kwargs = {} if futility else {"futility": False}  # futility is on by default
    out = S.simulate_family(pool, looks, expects, alpha, plans, np.random.default_rng(9), effect=effect, **kwargs)
    rng = np.random.default_rng(9)
    xs = rng.choice(pool if effect is None else effect, size=(plans, len(looks), nmax))
    ys = rng.choice(pool, size=(plans, len(looks), nmax))
    seen = set()
    for q in range(plans):
        rej, runs, stop, z = replay_plan(xs[q], ys[q], looks, expects, alpha, futility)
        assert out["rejected"][q].tolist() == rej.tolist(), q
        assert out["runs"][q].tolist() == runs and out["look"][q].tolist() == stop, q
        np.testing.assert_allclose(out["z"][q], z, atol=1e-12)
        seen |= {(bool(r), s == len(lk)) for r, s, lk in zip(rej, stop, looks)}
    if cut is None:
        assert (out["look"][:, 0] < 3).any() and not out["rejected"][:, 0].all()  # "≈" ruled in early
        return
    assert (True, False) in seen and (False, True) in seen  # some stop early separated, some run to the end
    early = out["look"] < np.array([len(lk) for lk in looks])
    if futility and cut == 8:
        assert ((~out["rejected"]) & early).any()  # ruled out
    if cut == 20:
        assert (out["rejected"][:, 0] & (out["look"][:, 0] <= 2)).any()  # separated at look 2 of 4

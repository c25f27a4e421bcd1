"""Two arms on the same seeds, tested as the pairs they are.

Arms that share a seed share initial weights, env resets and test goals (``cher_sweep.learner.seeding``
keys every stream by the seed and the stream's name, never by the method), so their results move
together and the per-seed difference d = X − Y carries the comparison. This module holds the pure
functions on d; ``analysis.paired_look`` runs a plan's look with them.

* ``signed_rank_z``: Wilcoxon's signed-rank statistic standardised, zeros by Pratt (ranked with the
  others, then left out of the sum), ties corrected — scipy's asymptotic z, with its sign.
* ``signed_rank_p``: the two-sided p of ``scipy.stats.wilcoxon`` (zeros by Pratt): exact where n is small
  and untied, a full sign-flip enumeration where it is small and tied, the normal approximation above.
* ``hodges_lehmann``: the median of the Walsh averages (d_i + d_j)/2, i ≤ j, the signed-rank test's own
  estimate of the median difference, and ``hl_interval`` its CI by inverting the exact test
  (T⁺(d − δ) = #{Walsh averages > δ}).
* ``share_better``: the share of seeds at which X beats Y (a tie counts half).
* ``equivalence_test``: a "≈" check's two one-sided signed-rank tests against ±margin (TOST), as one z.
* ``friedman_test``: k ≥ 3 arms on the same seeds, the seeds as blocks (``scipy.stats.friedmanchisquare``),
  with Kendall's W and each arm's mean rank.
* ``signed_rank_min_p``, ``friedman_min_p``: the smallest p either test can give n seeds, whatever the data
  (a look whose boundary asks for less decides nothing).

Shapes: d is (n,) for one check, (..., n) where a function says it batches; a spread's values are (n, k),
one row per seed.
"""

from __future__ import annotations

import math
from functools import lru_cache
from statistics import NormalDist

import numpy as np
from scipy import stats as sps

# Differences of success rates lie in [−1, 1]: an interval the data cannot bound is this one.
DIFF_RANGE = (-1.0, 1.0)


def _ranks_abs(d: np.ndarray) -> np.ndarray:
    """Average ranks of |d| along the last axis (zeros included, as Pratt ranks them)."""
    return sps.rankdata(np.abs(d), method="average", axis=-1)


def _avg_ranks(a: np.ndarray) -> np.ndarray:
    """Average ranks of a 1-D a: (#{< a_i} + #{≤ a_i} + 1) / 2 — scipy's rankdata(method="average"),
    without its per-call overhead (a look ranks a dozen values a few dozen times)."""
    s = np.sort(a)
    return (np.searchsorted(s, a, "left") + np.searchsorted(s, a, "right") + 1) / 2.0


@lru_cache(maxsize=64)
def _pairs_of(n: int) -> tuple[np.ndarray, np.ndarray]:
    return np.triu_indices(n)


def signed_rank_z(d: np.ndarray) -> np.ndarray:
    """(T⁺ − E T⁺) / sd T⁺ of the signed-rank statistic, Pratt's zeros and the tie correction as
    ``scipy.stats.wilcoxon(d, zero_method="pratt", method="asymptotic", correction=False)`` computes
    them, but signed (> 0 when X tends to beat Y). (..., n) → (...); 0 where every d is 0."""
    d = np.asarray(d, float)
    n = d.shape[-1]
    r = _ranks_abs(d)
    t_plus = np.sum(np.where(d > 0, r, 0.0), axis=-1)
    n0 = np.sum(d == 0, axis=-1)
    mean = (n * (n + 1) - n0 * (n0 + 1)) / 4
    var = (n * (n + 1) * (2 * n + 1) - n0 * (n0 + 1) * (2 * n0 + 1)) / 24
    # ties among the non-zero |d|: each group of t equal values lowers the variance by (t³ − t)/48
    a = np.sort(np.where(d == 0, np.nan, np.abs(d)), axis=-1)
    var = var - _tie_term(a) / 48
    with np.errstate(invalid="ignore", divide="ignore"):
        z = (t_plus - mean) / np.sqrt(var)
    return np.where(var > 0, z, 0.0)


def _tie_term(a: np.ndarray) -> np.ndarray:
    """Σ (t³ − t) over groups of equal values of each sorted row of a (NaN: left out). (..., n) → (...)."""
    a = np.atleast_1d(a)
    flat = a.reshape(-1, a.shape[-1])
    out = np.zeros(len(flat))
    for j, row in enumerate(flat):  # per row of a (one per look): n ≤ a few dozen, so the loop is cheap
        row = row[~np.isnan(row)]
        if row.size:
            _, t = np.unique(row, return_counts=True)
            out[j] = float(np.sum(t.astype(float) ** 3 - t))
    return out.reshape(a.shape[:-1])


def signed_rank_p(d: np.ndarray) -> float:
    """Two-sided p of the signed-rank test on d (n,), zeros by Pratt: ``scipy.stats.wilcoxon``'s
    ``method="auto"`` (exact when untied; a sign-flip enumeration of all 2ⁿ when tied and n ≤ 13; the
    normal approximation above; scipy's own calls are left for n > 13, since they cost a millisecond or
    more). 1.0 when every d is 0."""
    d = np.asarray(d, float)
    if not np.any(d != 0):
        return 1.0
    a = np.abs(d)
    if np.all(a > 0) and len(np.unique(a)) == len(a):
        # untied, no zero: scipy's exact p, 2·min(P(T⁺ ≤ t), P(T⁺ ≥ t)), from the cached null (scipy's
        # own call costs ~1 ms, most of a simulated plan's time)
        t = int(round(float(np.sum(np.where(d > 0, _avg_ranks(a), 0.0)))))
        cdf = _null_cdf(len(d))
        return float(min(1.0, 2.0 * min(cdf[t], 1.0 - (cdf[t - 1] if t > 0 else 0.0))))
    if len(d) <= 13:  # tied or with zeros: scipy's sign-flip test, every one of the 2ⁿ flips
        r = _avg_ranks(a)[d != 0]
        flips = _flips(len(r)) @ r  # T⁺ of every assignment of signs to the non-zero d
        centre, obs = r.sum() / 2, float(np.sum(r[d[d != 0] > 0]))
        # the null is symmetric about its centre: twice the smaller tail is the share at least as far out
        return float(np.mean(np.abs(flips - centre) >= abs(obs - centre) - 1e-9))
    return float(sps.wilcoxon(d, zero_method="pratt", method="auto").pvalue)


@lru_cache(maxsize=16)
def _flips(m: int) -> np.ndarray:
    """Every 0/1 sign assignment of m values: (2ᵐ, m)."""
    return ((np.arange(2**m)[:, None] >> np.arange(m)) & 1).astype(float)


_NORMAL = NormalDist()


def z_of_p(p: float, sign: float) -> float:
    """The signed normal quantile of a two-sided p: the z a group-sequential boundary compares, taken from
    the exact p where there is one (|z| = Φ⁻¹(1 − p/2), computed as −Φ⁻¹(p/2), exact for a tiny p)."""
    if p >= 1.0 or sign == 0:
        return 0.0
    return math.copysign(-_NORMAL.inv_cdf(p / 2), sign)


def signed_rank_test(d: np.ndarray) -> tuple[float, float]:
    """(z, p) of the two-sided signed-rank test on d (n,): p is ``signed_rank_p``'s, z its signed normal
    quantile (``z_of_p``), > 0 when X tends to beat Y (T⁺ above its mean under Pratt's zeros)."""
    d = np.asarray(d, float)
    n, n0 = len(d), int(np.sum(d == 0))
    t_plus = float(np.sum(np.where(d > 0, _avg_ranks(np.abs(d)), 0.0)))
    p = signed_rank_p(d)
    return z_of_p(p, float(np.sign(t_plus - (n * (n + 1) - n0 * (n0 + 1)) / 4))), p


def walsh_averages(d: np.ndarray) -> np.ndarray:
    """(d_i + d_j)/2 for every i ≤ j, sorted. (n,) → (n(n + 1)/2,)."""
    d = np.asarray(d, float)
    i, j = _pairs_of(len(d))
    return np.sort((d[i] + d[j]) / 2)


def hodges_lehmann(d: np.ndarray) -> float:
    """The Hodges–Lehmann median difference: the median of the Walsh averages of d (n,)."""
    return float(np.median(walsh_averages(d)))


@lru_cache(maxsize=256)
def _null_cdf(n: int) -> np.ndarray:
    """P(T⁺ ≤ k), k = 0 … n(n + 1)/2, of the untied signed-rank statistic with n pairs: subset sums of
    1 … n counted by dynamic programming, over 2ⁿ."""
    counts = np.zeros(n * (n + 1) // 2 + 1)
    counts[0] = 1.0
    for r in range(1, n + 1):
        counts[r:] = counts[r:] + counts[:-r].copy()
    return np.cumsum(counts) / 2.0**n


def hl_interval(d: np.ndarray, conf: float) -> tuple[float, float]:
    """The CI of the median difference at confidence ``conf``: the Walsh averages W_(k) and W_(N + 1 − k),
    k the largest with P(T⁺ ≤ k − 1) ≤ (1 − conf)/2 under the exact untied null (covers at least
    ``conf``); [−1, 1] where no k ≥ 1 fits (too few pairs for this level). d: (n,)."""
    w = walsh_averages(d)
    alpha = 1.0 - conf
    cdf = _null_cdf(len(d))
    k = int(np.searchsorted(cdf, alpha / 2, side="right"))  # P(T⁺ ≤ k − 1) ≤ α/2 for k − 1 < this index
    if k < 1:
        return DIFF_RANGE
    lo, hi = float(w[k - 1]), float(w[len(w) - k])
    return max(lo, DIFF_RANGE[0]), min(hi, DIFF_RANGE[1])


def share_better(d: np.ndarray) -> np.ndarray:
    """The share of seeds at which X beats Y, a tie counting half. (..., n) → (...)."""
    d = np.asarray(d, float)
    return np.mean(d > 0, axis=-1) + 0.5 * np.mean(d == 0, axis=-1)


def conf_of_bound(c: float) -> float:
    """The two-sided confidence a critical value c stands for: 1 − 2(1 − Φ(c)) (a repeated CI at the
    boundary in force)."""
    return 1.0 - math.erfc(c / math.sqrt(2.0))  # 1 − 2(1 − Φ(c)) = 1 − erfc(c/√2)


def equivalence_test(d: np.ndarray, margin: float) -> tuple[float, float]:
    """(z, p) of a "≈" check: the two one-sided signed-rank tests of d (n,) against +margin (d − margin < 0)
    and −margin (d + margin > 0), read as one z = max(z(d − margin), −z(d + margin)): z ≤ −c when both
    cross (the median difference lies within ±margin: supported), z ≥ c when one side is beyond its margin
    (contradicted). p is the two-sided p of the side that gives z. Under either edge of the margin the side
    at that edge is the signed-rank test's own null, and the other lies a whole 2·margin away, so z's
    error is that test's (the intersection–union test: no α split is owed)."""
    z_hi, p_hi = signed_rank_test(np.asarray(d, float) - margin)
    z_lo, p_lo = signed_rank_test(np.asarray(d, float) + margin)
    return (z_hi, p_hi) if z_hi >= -z_lo else (-z_lo, p_lo)


def friedman_test(values: np.ndarray) -> tuple[float, float, np.ndarray]:
    """Friedman's test that k arms differ, seeds as blocks: values (n, k) → (Kendall's W, p, mean ranks (k,)).
    ``scipy.stats.friedmanchisquare``'s χ² (ranks within each seed, ties by average ranks, its tie
    correction) and its p from χ²(k − 1); W = χ² / (n (k − 1)) in [0, 1], the share of the rank variance
    between arms (0: no arm ranks apart, 1: the same order at every seed). p = 1 and W = 0 where every seed
    ties all its arms (scipy's χ² is 0/0 there)."""
    v = np.asarray(values, float)
    n, k = v.shape
    ranks = sps.rankdata(v, axis=1)
    mean_ranks = ranks.mean(axis=0)
    if np.all(v == v[:, :1]):
        return 0.0, 1.0, mean_ranks
    chi2, p = sps.friedmanchisquare(*v.T)
    return float(min(1.0, chi2 / (n * (k - 1)))), float(p), mean_ranks


def signed_rank_min_p(n: int) -> float:
    """The smallest two-sided p the signed-rank test gives n pairs (n ≥ 1): every difference of one sign
    and untied, T⁺ at an end of its exact null, 2 · 2⁻ⁿ (5 pairs: 0.0625; 10: 0.00195). Ties or zeros only
    raise it, and so does a margin: d − margin is tested the same way."""
    return min(1.0, 2.0 ** (1 - n))


def friedman_min_p(n: int, k: int) -> float:
    """The smallest p Friedman's test gives n seeds of k ≥ 3 arms: every seed ranking the arms alike and
    untied, χ² = n(k − 1) (its largest, Kendall's W = 1), against χ²(k − 1)."""
    return float(sps.chi2.sf(n * (k - 1), k - 1))


def spread_seeds_needed(values: np.ndarray, alpha: float, power: float = 0.8, n_sim: int = 400,
                        most: int = 200, seed: int = 0) -> float:
    """Seeds per arm a one-look Friedman test of these k arms needs to reach ``power`` at level ``alpha``,
    by simulation: the observed seeds (rows of values (n, k), a seed's arms kept together, so their
    correlation is kept) drawn again with replacement, N at a time, ``n_sim`` times; the smallest N ≤ ``most``
    whose share of draws with p ≤ alpha reaches ``power`` (bisection; each N's draws from a generator keyed by
    (seed, N), so the figure is reproducible), inf beyond ``most``. Where every observed seed ties all its
    arms, inf: the data show no spread to find."""
    v = np.asarray(values, float)
    if len(v) < 2 or np.all(v == v[:, :1]):
        return math.inf

    def reaches(n: int) -> bool:
        rng = np.random.default_rng([seed, n])
        hits = sum(friedman_test(v[rng.integers(0, len(v), n)])[1] <= alpha for _ in range(n_sim))
        return hits >= power * n_sim

    if not reaches(most):
        return math.inf
    lo, hi = 1, most  # reaches(hi); not reaches(lo) (one seed never separates)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if reaches(mid) else (mid, hi)
    return float(hi)

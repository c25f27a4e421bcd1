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

Shapes: d is (n,) for one check, (..., n) where a function says it batches.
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

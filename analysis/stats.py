"""Small pure statistics over arrays (in the style of rliable's ``metrics.py``).

Shapes are stated in each docstring: ``runs`` are seeds (one learning run each), ``epochs`` the
x-axis points, ``tasks`` envs. Every random draw takes an injected ``np.random.Generator``.

Percentiles use numpy's default linear interpolation (Hyndman–Fan type 7, the same as
``pandas.Series.quantile``): for 5 seeds sorted ``a ≤ b ≤ c ≤ d ≤ e`` the IQR is ``[b, d]``.
The IQM is the 25 %-trimmed mean (``scipy.stats.trim_mean``): for 5 seeds it drops
``int(0.25·5) = 1`` run at each end and averages the middle 3.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy import stats as sps

# Enough resamples that a CI end moves by about 0.001 between bootstrap seeds (its Monte-Carlo error,
# ``PairStats.lo_mcse``), where 2 000 moved Fig. 5's λ = 10 upper end across 0.71 one seed in five.
BOOT_RESAMPLES = 20_000
PERM_RESAMPLES = 100_000


# --------------------------------------------------------------------------------------
# curves over seeds


def median_iqr(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x: (runs, epochs), NaN where a run has no value → (median, q25, q75), each (epochs,), over runs."""
    x = np.asarray(x, float)
    if x.ndim == 1:
        x = x[:, None]
    if x.shape[1] == 0:  # no epoch every run reached: nanpercentile would give (0,), not (2, 0)
        return np.empty(0), np.empty(0), np.empty(0)
    with warnings.catch_warnings():  # an all-NaN epoch gives NaN, quietly
        warnings.simplefilter("ignore", RuntimeWarning)
        med = np.nanmedian(x, axis=0)
        q25, q75 = np.nanpercentile(x, [25, 75], axis=0)
    return med, q25, q75


def iqm(x: np.ndarray, axis: int | None = None) -> np.ndarray | float:
    """Interquartile mean: the mean of the middle 50 % of x along axis (None: all values, rliable-style
    over runs × tasks). x: any shape, no NaN."""
    return sps.trim_mean(np.asarray(x, float), 0.25, axis=axis)


def auc(curve: np.ndarray) -> float:
    """Normalised area under a curve, curve: (epochs,) with one value per epoch 1..E.

    Each epoch's value stands for that whole epoch (a step function), so the area is
    ``sum(curve) · 1 epoch`` and we divide by E epochs: the mean of the curve. A success-rate
    curve thus gives a number in [0, 1]: 1.0 means success 1.0 from the first epoch on.
    """
    c = np.asarray(curve, float)
    return float(np.mean(c)) if c.size else math.nan


def epochs_to_reach(curve: np.ndarray, threshold: float, epochs: np.ndarray | None = None) -> int | None:
    """First epoch (1-based unless ``epochs`` gives the labels) where curve ≥ threshold; None if never.
    curve: (epochs,)."""
    c = np.asarray(curve, float)
    idx = np.flatnonzero(c >= threshold)
    if not idx.size:
        return None
    return int(epochs[idx[0]]) if epochs is not None else int(idx[0] + 1)


# --------------------------------------------------------------------------------------
# bootstrap: percentile intervals from one resampler (``_resample``), stratified by task where there are
# several; the pairs' P(X > Y) takes scipy.stats.bootstrap's BCa instead (``pair_statistics``), where
# scipy does the job (its percentiles interpolate, which an interval reaching inf cannot take)


def _resample(x: np.ndarray, rng: np.random.Generator, reps: int) -> np.ndarray:
    """x: (runs,) → (reps, runs), runs drawn with replacement."""
    x = np.asarray(x, float)
    return x[rng.integers(0, x.size, size=(reps, x.size))]


def percentile_ci(samples: np.ndarray, alpha: float = 0.05, method: str = "linear") -> tuple[float, float]:
    """samples: (reps,) bootstrap replicates → the (α/2, 1 − α/2) percentile interval (``method``: numpy's;
    "lower" never interpolates, so replicates that are inf give an end that is inf, not NaN)."""
    lo, hi = np.percentile(np.asarray(samples, float), [100 * alpha / 2, 100 * (1 - alpha / 2)], method=method)
    return float(lo), float(hi)


def iqm_ci(scores: Sequence[np.ndarray], rng: np.random.Generator, reps: int = 2000,
           alpha: float = 0.05) -> tuple[float, float, float]:
    """IQM over all runs of all tasks with a stratified bootstrap CI (runs resampled within each task).

    scores: one (runs_t,) array per task (run counts may differ) → (iqm, lo, hi).
    """
    scores = [np.asarray(s, float) for s in scores]
    point = float(iqm(np.concatenate(scores)))
    boot = np.concatenate([_resample(s, rng, reps) for s in scores], axis=1)  # (reps, Σ runs_t)
    return (point, *percentile_ci(iqm(boot, axis=1), alpha))


def _pair_counts(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The one kernel of P(X > Y) and U: x (..., n), y (..., m) → (pairs with x > y, pairs with x = y),
    each (...)."""
    gt = (x[..., :, None] > y[..., None, :]).sum(axis=(-2, -1))
    eq = (x[..., :, None] == y[..., None, :]).sum(axis=(-2, -1))
    return gt, eq


def _p_improve_axis(x: np.ndarray, y: np.ndarray, axis: int = -1) -> np.ndarray:
    """P(X > Y) + ½P(X = Y) along ``axis``: x (..., n), y (..., m) → (...) (also scipy.stats.bootstrap's
    vectorised statistic)."""
    x, y = np.moveaxis(np.asarray(x, float), axis, -1), np.moveaxis(np.asarray(y, float), axis, -1)
    gt, eq = _pair_counts(x, y)
    nm = x.shape[-1] * y.shape[-1]
    return gt / nm + 0.5 * (eq / nm)


def prob_improvement(x: np.ndarray, y: np.ndarray) -> float:
    """P(X > Y) + ½ P(X = Y) over all pairs of a run of X and a run of Y (the Mann–Whitney U
    statistic of X divided by n·m). x: (n,), y: (m,)."""
    return float(_p_improve_axis(x, y))


def prob_improvement_ci(xs: Sequence[np.ndarray], ys: Sequence[np.ndarray], rng: np.random.Generator,
                        reps: int = 2000, alpha: float = 0.05) -> tuple[float, float, float]:
    """P(X improves on Y) averaged over tasks, with a stratified bootstrap CI.

    xs, ys: one (runs,) array per task for each method (same task order). The point estimate is
    the mean over tasks of ``prob_improvement``; each bootstrap replicate resamples X's and Y's runs
    independently within each task. One task gives the per-env value. → (p, lo, hi).
    """
    if len(xs) != len(ys) or not xs:
        raise ValueError("xs and ys need the same, non-zero number of tasks")
    point = float(np.mean([prob_improvement(x, y) for x, y in zip(xs, ys)]))
    boot = np.mean([_p_improve_axis(_resample(x, rng, reps), _resample(y, rng, reps))
                    for x, y in zip(xs, ys)], axis=0)
    return (point, *percentile_ci(boot, alpha))


def mann_whitney_p(x: np.ndarray, y: np.ndarray) -> float:
    """Two-sided Mann–Whitney U test p-value of x: (n,) vs y: (m,) (scipy; exact for small samples
    without ties). 1.0 when all values are equal (nothing to rank)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if np.ptp(np.concatenate([x, y])) == 0:
        return 1.0
    return float(sps.mannwhitneyu(x, y, alternative="two-sided").pvalue)


@dataclass(frozen=True)
class PairTest:
    """One test of X against Y: one of a Holm family (``decide``), or alone (``compare``: a family of one,
    where Holm leaves p as it is; over several tasks there is no p, and p_value = p_holm = None)."""

    x_name: str
    y_name: str
    n_x: int
    n_y: int
    p_improve: float
    lo: float
    hi: float
    p_value: float | None  # two-sided Mann–Whitney
    p_method: str  # how p_value was computed ("exact", …; ``COMPARE_P_METHOD``; "" without one)
    p_holm: float | None
    separated: bool
    lo_mcse: float = 0.0  # Monte-Carlo errors (``PairStats``); Holm's p carries p_mcse times its factor
    hi_mcse: float = 0.0
    p_holm_mcse: float = 0.0
    holm_level: float = math.nan  # the level Holm tests this p at in its family (``holm_levels``)
    family_size: int = 1
    tasks: int = 1  # the envs its runs span (``compare`` over several: no p)
    alpha: float = 0.05  # the level it was tested at (its CI is the 1 − α one)


# ``compare``'s p: scipy's mannwhitneyu as it chooses (exact without ties in small arms, else normal).
COMPARE_P_METHOD = "scipy auto"


def compare(x_name: str, y_name: str, xs: Sequence[np.ndarray], ys: Sequence[np.ndarray], rng: np.random.Generator,
            reps: int = 2000, alpha: float = 0.05) -> PairTest:
    """Can these seeds tell X from Y? xs, ys: one (runs,) array of final scores per task.

    Separated means both: the (1 − α) CI of P(X > Y) excludes 0.5, and (one task) the Mann–Whitney
    p < α (``render.comparison_sentence`` says it in words).
    """
    p, lo, hi = prob_improvement_ci(xs, ys, rng, reps, alpha)
    pval = mann_whitney_p(xs[0], ys[0]) if len(xs) == 1 else None
    n_x, n_y = sum(len(x) for x in xs), sum(len(y) for y in ys)
    ci_sep = lo > 0.5 or hi < 0.5
    separated = ci_sep and (pval is None or pval < alpha)
    return PairTest(x_name, y_name, n_x, n_y, p, lo, hi, pval, COMPARE_P_METHOD if pval is not None else "", pval,
                    separated, holm_level=alpha if pval is not None else math.nan, tasks=len(xs), alpha=alpha)


# --------------------------------------------------------------------------------------
# per-run statistics and decisions (pairwise families, Holm)


def final_score(runs: np.ndarray, k: int = 1) -> np.ndarray:
    """runs: (runs, epochs) → (runs,): the mean over each run's last k epochs ("final"; k = 1 is the last
    epoch). Fewer than k epochs: the mean of all of them."""
    r = np.asarray(runs, float)
    if r.ndim != 2 or not r.shape[1]:
        return np.full(len(r), np.nan)
    return r[:, -max(1, int(k)):].mean(axis=1)


def run_auc(runs: np.ndarray) -> np.ndarray:
    """runs: (runs, epochs) → (runs,): each run's normalised AUC, the mean of its curve (``auc``)."""
    r = np.asarray(runs, float)
    return r.mean(axis=1) if r.ndim == 2 and r.shape[1] else np.full(len(r), np.nan)


def run_epochs_to_reach(runs: np.ndarray, threshold: float, epochs: np.ndarray) -> np.ndarray:
    """runs: (runs, E), epochs: (E,) labels → (runs,) float: each run's first epoch ≥ threshold, inf if never."""
    r = np.asarray(runs, float)
    hit = r >= threshold
    first = np.argmax(hit, axis=1)
    out = np.asarray(epochs, float)[first] if r.shape[1] else np.full(len(r), np.inf)
    return np.where(hit.any(axis=1), out, np.inf)


def bootstrap_ci(x: np.ndarray, statistic, rng: np.random.Generator, reps: int = 2000,
                 alpha: float = 0.05) -> tuple[float, float, float]:
    """statistic(x) with a percentile bootstrap CI over runs. x: (runs,); statistic maps (reps, runs) →
    (reps,) along axis 1 (e.g. ``lambda a: np.mean(a, axis=1)``). inf values stay inf (a median of
    "never reached" is inf). → (point, lo, hi)."""
    x = np.asarray(x, float)
    point = float(statistic(x[None])[0])
    if x.size < 2:
        return point, math.nan, math.nan
    # scipy.stats.bootstrap interpolates its percentiles, which turns an interval reaching inf into NaN
    return (point, *percentile_ci(statistic(_resample(x, rng, reps)), alpha, method="lower"))


def _u_statistic(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """U of X (pairs with x > y, ties ½) for x (..., n), y (..., m) → (...)."""
    gt, eq = _pair_counts(x, y)
    return gt + 0.5 * eq


def mann_whitney_exact_p(x: np.ndarray, y: np.ndarray, rng: np.random.Generator | None = None,
                         max_exact: int = 200_000, reps: int = 20_000) -> tuple[float, str]:
    """Two-sided Mann–Whitney p for x: (n,) vs y: (m,), exact even with ties.

    Without ties: scipy's exact distribution of U. With ties (common: success rates of 0.0 or 1.0),
    the permutation distribution of U over all C(n+m, n) splits of the pooled values (every split
    when there are at most ``max_exact``; else ``reps`` random splits from ``rng``, with the +1
    correction). p = P(|U − nm/2| ≥ |u − nm/2|). Returns (p, method) with method
    "exact" | "permutation (exact)" | "permutation (Monte Carlo)"; all values equal → (1.0, "exact").
    """
    import itertools

    x, y = np.asarray(x, float), np.asarray(y, float)
    n, m = x.size, y.size
    pooled = np.concatenate([x, y])
    if np.ptp(pooled) == 0:
        return 1.0, "exact"
    if np.unique(pooled).size == pooled.size:
        return float(sps.mannwhitneyu(x, y, alternative="two-sided", method="exact").pvalue), "exact"
    obs = abs(float(_u_statistic(x, y)) - n * m / 2)
    # scipy.stats.permutation_test gives the same p (tests/analysis/test_analysis_decisions.py) at ~7× the
    # time on 10 vs 10 tied seeds (3.0 s against 0.45 s): the splits are enumerated here, in one batch
    if math.comb(n + m, n) <= max_exact:
        idx = np.array(list(itertools.combinations(range(n + m), n)))
        mask = np.zeros((len(idx), n + m), bool)
        mask[np.arange(len(idx))[:, None], idx] = True
        xs = pooled[None].repeat(len(idx), 0)[mask].reshape(-1, n)
        ys = pooled[None].repeat(len(idx), 0)[~mask].reshape(-1, m)
        u = _u_statistic(xs, ys)
        # ≥ with a tolerance: the half-counts make U a multiple of ½, exact in floating point
        return float(np.mean(np.abs(u - n * m / 2) >= obs - 1e-9)), "permutation (exact)"
    if rng is None:
        raise ValueError("mann_whitney_exact_p: a Monte Carlo permutation test needs rng")
    perm = np.argsort(rng.random((reps, n + m)), axis=1)
    sh = pooled[perm]
    u = _u_statistic(sh[:, :n], sh[:, n:])
    hits = int(np.sum(np.abs(u - n * m / 2) >= obs - 1e-9))
    return (hits + 1) / (reps + 1), "permutation (Monte Carlo)"


def holm(p: Sequence[float]) -> np.ndarray:
    """Holm–Bonferroni adjusted p-values of one family, in the input order (NaN stays NaN, not counted).

    Sorted ascending p_(1) ≤ … ≤ p_(k): adj_(i) = max_{j ≤ i} min(1, (k − j + 1)·p_(j)).
    """
    p = np.asarray(p, float)
    out = np.full(p.shape, np.nan)
    ok = np.flatnonzero(~np.isnan(p))
    k = ok.size
    if not k:
        return out
    order = ok[np.argsort(p[ok], kind="stable")]
    adj = np.minimum(1.0, (k - np.arange(k)) * p[order])
    out[order] = np.maximum.accumulate(adj)
    return out


def decide(pairs: Sequence[tuple[str, str, np.ndarray, np.ndarray]], rngs: Sequence[np.random.Generator],
           reps: int = BOOT_RESAMPLES, alpha: float = 0.05) -> list[PairTest]:
    """One family of pairwise comparisons, Holm-adjusted across it.

    pairs: (x_name, y_name, x (n,), y (m,)) per comparison, rngs: one generator per pair (the caller
    derives each from the pair's identity, so a pair gets the same numbers in every family listing it).
    Each pair gets ``pair_statistics``; the p-values are Holm-adjusted over the family. Separated means
    both: the CI excludes 0.5 and the Holm-adjusted p < α (``render.family_sentence`` says it in words).
    """
    if len(rngs) != len(pairs):
        raise ValueError(f"decide: {len(pairs)} pairs but {len(rngs)} generators")
    raw = [(xn, yn, pair_statistics(x, y, r, reps, alpha)) for (xn, yn, x, y), r in zip(pairs, rngs)]
    pv = [s.p_value for _, _, s in raw]
    adj, levels = holm(pv), holm_levels(pv, alpha)
    out = []
    for (xn, yn, s), pa, lev in zip(raw, adj, levels):
        ci_sep = s.lo > 0.5 or s.hi < 0.5
        sep = bool(ci_sep and pa < alpha)
        factor = alpha / lev if lev > 0 else 1.0  # Holm's multiplier k − r + 1 for this p
        out.append(PairTest(xn, yn, s.n_x, s.n_y, s.p_improve, s.lo, s.hi, s.p_value, s.p_method, float(pa), sep,
                            s.lo_mcse, s.hi_mcse, min(1.0, factor * s.p_mcse), float(lev), len(raw), alpha=alpha))
    return out


# --------------------------------------------------------------------------------------
# one pair: P(X > Y) with a BCa CI and its Monte-Carlo error, an exact / permutation p




def _quantile_mcse(dist: np.ndarray, end: float) -> float:
    """Monte-Carlo standard error of a CI end read off ``dist`` (B,) bootstrap replicates: the end sits at
    level a = F̂(end); a binomial ±1 SE on that level, sqrt(a(1 − a)/B), spans these quantiles of dist."""
    b = dist.size
    a = float(np.mean(dist <= end))
    s = math.sqrt(max(a * (1 - a), 1.0 / b) / b)
    q = np.quantile(dist, [max(a - s, 0.0), min(a + s, 1.0)])
    return float(q[1] - q[0]) / 2


@dataclass(frozen=True)
class PairStats:
    """What one pair of per-seed samples says (``pair_statistics``)."""

    n_x: int
    n_y: int
    p_improve: float  # P(X > Y) + ½P(X = Y)
    lo: float  # (1 − α) BCa bootstrap CI of p_improve
    hi: float
    lo_mcse: float  # Monte-Carlo standard error of lo and hi (bootstrap resampling)
    hi_mcse: float
    p_value: float  # two-sided Mann–Whitney
    p_method: str  # "exact" | "permutation (exact)" | "permutation (Monte Carlo)"
    p_mcse: float  # its Monte-Carlo standard error (0 when exact)


def pair_statistics(x: np.ndarray, y: np.ndarray, rng: np.random.Generator, n_resamples: int = BOOT_RESAMPLES,
                    alpha: float = 0.05) -> PairStats:
    """P(X > Y) of x: (n,) against y: (m,) per-seed values, its (1 − α) BCa CI (``scipy.stats.bootstrap``,
    X's and Y's seeds resampled independently) with the CI ends' Monte-Carlo error, and the two-sided
    exact / permutation Mann–Whitney p (``mann_whitney_exact_p``). Pure: every draw comes from ``rng``.

    With one seed in an arm the CI is [0, 1]. Where the bootstrap distribution is a single value (all of X
    above all of Y, or every value equal) the CI is that value, with no Monte-Carlo error.
    """
    x, y = np.asarray(x, float).ravel(), np.asarray(y, float).ravel()
    if not x.size or not y.size:
        raise ValueError(f"pair_statistics: needs seeds in both arms, got {x.size} and {y.size}")
    point = float(_p_improve_axis(x, y))
    if x.size < 2 or y.size < 2:  # one seed cannot be resampled: the CI is every value P can take
        pv, how = mann_whitney_exact_p(x, y, rng, reps=PERM_RESAMPLES)
        return PairStats(x.size, y.size, point, 0.0, 1.0, 0.0, 0.0, pv, how, 0.0)
    boot_rng, perm_rng = rng.spawn(2)
    with warnings.catch_warnings():  # a degenerate jackknife (no spread) is handled below
        warnings.simplefilter("ignore", RuntimeWarning)
        warnings.simplefilter("ignore", sps.DegenerateDataWarning)
        res = sps.bootstrap((x, y), _p_improve_axis, n_resamples=n_resamples, vectorized=True, paired=False,
                            confidence_level=1 - alpha, method="BCa", rng=boot_rng, batch=5000)
    dist = np.asarray(res.bootstrap_distribution, float)
    lo, hi = float(res.confidence_interval.low), float(res.confidence_interval.high)
    if np.ptp(dist) == 0 or not (math.isfinite(lo) and math.isfinite(hi)):
        # BCa's acceleration is 0/0 on a degenerate jackknife: the percentile interval then
        lo, hi = (float(v) for v in np.quantile(dist, [alpha / 2, 1 - alpha / 2]))
    pv, how = mann_whitney_exact_p(x, y, perm_rng, reps=PERM_RESAMPLES)
    p_se = math.sqrt(pv * (1 - pv) / PERM_RESAMPLES) if how == "permutation (Monte Carlo)" else 0.0
    return PairStats(x.size, y.size, point, lo, hi, _quantile_mcse(dist, lo), _quantile_mcse(dist, hi), pv, how,
                     p_se)


# --------------------------------------------------------------------------------------
# seeds: what an open question would need


def noether_seeds(p_improve: float, alpha: float, power: float = 0.8) -> float:
    """Seeds per arm for a two-sided Mann–Whitney test at level α to reject with probability ``power``
    when P(X > Y) = p_improve, equal arms (Noether 1987): n = (z_{1−α/2} + z_power)² / (6 (p − ½)²).
    inf at p = ½."""
    d = abs(float(p_improve) - 0.5)
    if d == 0:
        return math.inf
    z = sps.norm.ppf(1 - alpha / 2) + sps.norm.ppf(power)
    return float(math.ceil(z * z / (6 * d * d)))


def p_improve_se(n: int | np.ndarray) -> np.ndarray | float:
    """Standard error of P̂(X > Y) with n seeds per arm when X and Y are alike: sqrt((2n + 1) / (12 n²))."""
    n = np.asarray(n, float)
    return np.sqrt((2 * n + 1) / (12 * n * n))


def equivalence_seeds(p_improve: float, margin: float, alpha: float = 0.05, power: float = 0.8,
                      most: int = 10_000) -> float:
    """Seeds per arm for the (1 − α) CI of P(X > Y) to lie inside (½ − margin, ½ + margin) with probability
    ``power`` when the true value is p_improve (normal approximation, SE ``p_improve_se``); inf when
    |p − ½| ≥ margin (more seeds would show the effect, not its absence) or beyond ``most``."""
    d = float(p_improve) - 0.5
    if abs(d) >= margin:
        return math.inf
    n = np.arange(2, most + 1)
    se = p_improve_se(n)
    z = sps.norm.ppf(1 - alpha / 2)
    # P̂ ~ N(p, se): the CI [P̂ ∓ z·se] fits when P̂ is within margin − z·se of ½
    half = margin - z * se
    reach = np.where(half > 0, sps.norm.cdf((half - d) / se) - sps.norm.cdf((-half - d) / se), 0.0)
    ok = np.flatnonzero(reach >= power)
    return float(n[ok[0]]) if ok.size else math.inf


def equivalence_possible(n_x: int, n_y: int, margin: float, alpha: float = 0.05) -> bool:
    """Can a (1 − α) CI of P(X > Y) fit inside (½ − margin, ½ + margin) at all with these seeds (even at
    P̂ = ½, normal approximation)? At 10 vs 10 seeds it cannot for Vargha and Delaney's 0.21."""
    n = 2 * n_x * n_y / (n_x + n_y)  # the harmonic mean: unequal arms as equal ones
    return bool(sps.norm.ppf(1 - alpha / 2) * p_improve_se(n) < margin)


def holm_levels(p: Sequence[float], alpha: float = 0.05) -> np.ndarray:
    """The level Holm's step-down tests each p against, in the input order: α / (k − r + 1) for the one
    ranked r-th smallest of k (NaN stays NaN)."""
    p = np.asarray(p, float)
    out = np.full(p.shape, np.nan)
    ok = np.flatnonzero(~np.isnan(p))
    order = ok[np.argsort(p[ok], kind="stable")]
    out[order] = alpha / (ok.size - np.arange(ok.size))
    return out

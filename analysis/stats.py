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


# --------------------------------------------------------------------------------------
# curves over seeds


def median_iqr(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x: (runs, epochs), NaN where a run has no value → (median, q25, q75), each (epochs,), over runs."""
    x = np.asarray(x, float)
    if x.ndim == 1:
        x = x[:, None]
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
# bootstrap


def _resample(x: np.ndarray, rng: np.random.Generator, reps: int) -> np.ndarray:
    """x: (runs,) → (reps, runs), runs drawn with replacement."""
    x = np.asarray(x, float)
    return x[rng.integers(0, x.size, size=(reps, x.size))]


def percentile_ci(samples: np.ndarray, alpha: float = 0.05) -> tuple[float, float]:
    """samples: (reps,) bootstrap replicates → the (α/2, 1 − α/2) percentile interval."""
    lo, hi = np.percentile(np.asarray(samples, float), [100 * alpha / 2, 100 * (1 - alpha / 2)])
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


def prob_improvement(x: np.ndarray, y: np.ndarray) -> float:
    """P(X > Y) + ½ P(X = Y) over all pairs of a run of X and a run of Y (the Mann–Whitney U
    statistic of X divided by n·m). x: (n,), y: (m,)."""
    return float(_prob_improvement_batched(np.asarray(x, float)[None], np.asarray(y, float)[None])[0])


def _prob_improvement_batched(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """x: (reps, n), y: (reps, m) → (reps,)."""
    gt = (x[:, :, None] > y[:, None, :]).mean(axis=(1, 2))
    eq = (x[:, :, None] == y[:, None, :]).mean(axis=(1, 2))
    return gt + 0.5 * eq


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
    boot = np.mean([_prob_improvement_batched(_resample(x, rng, reps), _resample(y, rng, reps))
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
class Comparison:
    x_name: str
    y_name: str
    n_x: int
    n_y: int
    p_improve: float
    lo: float
    hi: float
    p_value: float | None  # Mann–Whitney (None for an aggregate over tasks)
    separated: bool
    statement: str


def compare(x_name: str, y_name: str, xs: Sequence[np.ndarray], ys: Sequence[np.ndarray], rng: np.random.Generator,
            where: str = "", reps: int = 2000, alpha: float = 0.05) -> Comparison:
    """Can these seeds tell X from Y? xs, ys: one (runs,) array of final scores per task.

    Separated means both: the (1 − α) CI of P(X > Y) excludes 0.5, and (one task) the Mann–Whitney
    p < α. Otherwise the statement says plainly that these seeds cannot separate the two.
    """
    p, lo, hi = prob_improvement_ci(xs, ys, rng, reps, alpha)
    pval = mann_whitney_p(xs[0], ys[0]) if len(xs) == 1 else None
    n_x, n_y = sum(len(x) for x in xs), sum(len(y) for y in ys)
    ci_sep = lo > 0.5 or hi < 0.5
    separated = ci_sep and (pval is None or pval < alpha)
    seeds = f"{len(xs[0])} vs {len(ys[0])} seeds" if len(xs) == 1 else f"{n_x} vs {n_y} runs over {len(xs)} envs"
    pv = f", Mann–Whitney p = {pval:.3f}" if pval is not None else ""
    where = f"{where}: " if where else ""
    nums = f"P({x_name} > {y_name}) = {p:.2f} [{lo:.2f}, {hi:.2f}]{pv}"
    if separated:
        better, worse = (x_name, y_name) if p > 0.5 else (y_name, x_name)
        st = f"{where}{better} beats {worse} ({seeds}): {nums}."
    else:
        why = []
        if not ci_sep:
            why.append(f"the {100 * (1 - alpha):.0f} % CI includes 0.5")
        if pval is not None and pval >= alpha:
            why.append(f"p ≥ {alpha:g}")
        st = f"{where}{seeds} cannot separate {x_name} from {y_name}: {nums} ({' and '.join(why)})."
    return Comparison(x_name, y_name, n_x, n_y, p, lo, hi, pval, separated, st)

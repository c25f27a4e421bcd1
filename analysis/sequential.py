"""Group-sequential tests of a claim's checks: seeds added in looks, each check stopped once decided.

Pure, vectorised functions (numpy / scipy only), and ``unpaired_look``, which applies them to one look of a
plan; ``analysis.decide`` runs the looks.

**Statistic.** Per check (X vs Y on one measure: per-run AUC or final success) at look k: the
standardised Mann–Whitney statistic of all runs so far, Z_k = (U − nm/2) / σ_U with the normal
approximation's tie correction (``mann_whitney_z``), and P(X > Y) + ½P(X = Y) = U/(nm)
(``analysis.stats.prob_improvement``'s kernel, batched) with DeLong's standard error.

**Boundary.** Two-sided Lan–DeMets O'Brien–Fleming-type α-spending, α/2 per side, each spending
α_side(t) = 2 − 2Φ(z_{1−α/4}/√t) at information fraction t = (nm/(n+m)) / (n_max m_max/(n_max+m_max)) (``obf_spending``). The
look-k critical value c_k solves P(|Z_j| < c_j for j < k, |Z_k| ≥ c_k) = α(t_k) − α(t_{k−1}) under
the canonical joint normal of the Z's (corr(Z_i, Z_j) = √(t_i/t_j)), by numerical integration of
the Brownian motion's density over the continuation region (Armitage–McPherson–Rowe recursion,
``obf_boundaries``), not by simulation. Why O'Brien–Fleming rather than Pocock: it spends almost
nothing at the first looks, so the last look's critical value stays close to the fixed design's
(K = 5 at α = 0.05: 4.88, 3.36, 2.68, 2.29, 2.03 against 1.96), and a plan that runs to the end loses little power, while a large
effect still stops early. Spending by information fraction lets a look come out smaller than
planned (a trial failed) without breaking the α bound.

**Family.** The checks × measures of one claim are one family at level α, combined by Holm with α
recycling for group-sequential tests (Maurer & Bretz 2013, "Multiple testing in group sequential
trials using graphical approaches", Stat. Biopharm. Res. 5:311; the Holm graph): each open
hypothesis starts at α/m with its own spending boundaries; when one is rejected its level passes
on, so each remaining one is tested at α/(m − r) after r rejections, with boundaries recomputed at
that level over *all* its looks so far (a past look may now cross). Maurer & Bretz prove this keeps
the family-wise error at α when every hypothesis uses the same spending function. Chosen over
Bonferroni because the plans mix a long check (CHER vs HER, four looks) with short ones (one look
of 5 seeds): once a short check is decided, the long one gets its α back. ``holm_adjusted_p``
inverts it: the smallest α at which the procedure rejects a hypothesis with the data so far.

**Stopping.** A check stops when decided: separated (|Z_k| ≥ c_k in either direction), or a large
effect ruled out (the repeated confidence interval P ± c_k·se at the level in force excludes
``verdicts.LARGE`` = 0.71, Vargha–Delaney's "large", on the side the check expects, as ``analysis.claims``
rules: ">" and "≤" when its upper end is below 0.71, "≈" when it lies within (0.29, 0.71)), or at
its last look. Ruling out is non-binding futility: it never changes an efficacy boundary, so the α
bound holds whether or not the plan stops there (``simulate_family`` checks it under the null).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, Literal, Mapping, Sequence

import numpy as np
from scipy import optimize, special
from scipy import stats as sps

from . import stats
from .looks import history
from .plan_file import PlanError, PlanFile
from .verdicts import large_effect_ruled_out

Expect = Literal[">", "≈", "≤"]
_GRID = 401  # Simpson nodes over the continuation region per look (odd): boundaries to ~1e-4


# --------------------------------------------------------------------------------------
# boundaries


def obf_spending(t: np.ndarray, alpha: float) -> np.ndarray:
    """Two-sided α spent by information fraction t: (K,) → (K,): α/2 per side, each side spending
    Lan–DeMets' O'Brien–Fleming-type function of its one-sided level, 2 − 2Φ(z_{1−α/4}/√t) (the
    convention of gsDesign's ``sfLDOF`` with test.type = 2 and of ldbounds with alpha = (α/2, α/2))."""
    t = np.asarray(t, float)
    return np.where(t > 0, 4 * sps.norm.sf(sps.norm.isf(alpha / 4) / np.sqrt(np.maximum(t, 1e-300))), 0.0)


def _continue_density(u: np.ndarray, w: np.ndarray, dt: float, s: np.ndarray) -> np.ndarray:
    """Density at s: (G,) of S_k given S_{k-1} ~ w on nodes u (w includes the quadrature weights)."""
    d = (s[:, None] - u[None]) / math.sqrt(dt)
    return (np.exp(-0.5 * d * d) / math.sqrt(2 * math.pi * dt)) @ w


@lru_cache(maxsize=4096)
def _obf_cached(t: tuple[float, ...], alpha: float) -> tuple[float, ...]:
    spend = np.diff(np.concatenate([[0.0], obf_spending(np.array(t), alpha)]))
    out: list[float] = []
    u = w = None  # quadrature nodes and weighted density of S on the previous continuation region
    prev_t = 0.0
    for k, (tk, a_k) in enumerate(zip(t, spend)):
        if a_k <= 1e-15:
            c = math.inf  # nothing left to spend here (or a repeated fraction)
        elif k == 0:
            c = float(sps.norm.isf(a_k / 2))
        else:
            sd = math.sqrt(tk - prev_t)

            def crossed(c: float, tk=tk, u=u, w=w, sd=sd, a_k=a_k) -> float:
                b = c * math.sqrt(tk)
                return float((special.ndtr((-b - u) / sd) + special.ndtr((u - b) / sd)) @ w) - a_k

            hi = 40.0
            c = float(optimize.brentq(crossed, 1e-6, hi, xtol=1e-10)) if crossed(1e-6) > 0 > crossed(hi) else math.inf
        out.append(c)
        b = (c if math.isfinite(c) else 12.0) * math.sqrt(tk)
        s = np.linspace(-b, b, _GRID)
        q = np.full(_GRID, 2.0)  # Simpson weights 1, 4, 2, 4, …, 4, 1 times h/3
        q[1::2], q[[0, -1]] = 4.0, 1.0
        q *= (s[1] - s[0]) / 3
        dens = sps.norm.pdf(s / math.sqrt(tk)) / math.sqrt(tk) if k == 0 else _continue_density(u, w, tk - prev_t, s)
        u, w, prev_t = s, dens * q, tk
    return tuple(out)


def obf_boundaries(t: Sequence[float], alpha: float) -> np.ndarray:
    """Two-sided critical values |Z_k| ≥ c_k of O'Brien–Fleming-type spending at fractions
    t: (K,) increasing in (0, 1] → (K,); inf where a look spends nothing. alpha: the level in force."""
    t = tuple(float(x) for x in t)
    if not t or any(b <= a for a, b in zip(t, t[1:])) or t[0] <= 0 or t[-1] > 1 + 1e-12:
        raise ValueError(f"information fractions must increase within (0, 1]: {t}")
    if not 0 < alpha < 1:
        raise ValueError(f"alpha must be in (0, 1): {alpha}")
    return np.array(_obf_cached(t, round(float(alpha), 15)))


def information_fractions(n_x: np.ndarray, n_y: np.ndarray, max_x: int, max_y: int) -> np.ndarray:
    """t_k = (n m / (n + m)) / (N M / (N + M)) for runs so far n_x, n_y: (K,) of a plan of at most
    max_x, max_y runs → (K,), capped at 1 (a look past the plan's end is its last)."""
    n_x, n_y = np.asarray(n_x, float), np.asarray(n_y, float)
    info = n_x * n_y / np.maximum(n_x + n_y, 1)
    return np.minimum(info / (max_x * max_y / (max_x + max_y)), 1.0)


# --------------------------------------------------------------------------------------
# per-look statistics


def _ranks(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Average ranks of x (..., n) and y (..., m) in the pooled sample, each within its own arm, and
    the pooled values' tied-group sizes: → (rank_xy (..., n+m), rank_x (..., n), rank_y (..., m), size (..., n+m))."""
    pooled = np.concatenate([x, y], axis=-1)
    lo = sps.rankdata(pooled, method="min", axis=-1)
    hi = sps.rankdata(pooled, method="max", axis=-1)
    return (lo + hi) / 2, sps.rankdata(x, axis=-1), sps.rankdata(y, axis=-1), hi - lo + 1


def mann_whitney_z(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Standardised Mann–Whitney U of X, (U − nm/2)/σ with σ² = nm/12·((N + 1) − Σ(t³ − t)/(N(N − 1))),
    N = n + m, t the sizes of tied groups; 0 where every value is equal. x (..., n), y (..., m) → (...)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    n, m = x.shape[-1], y.shape[-1]
    r, _, _, size = _ranks(x, y)
    u = r[..., :n].sum(axis=-1) - n * (n + 1) / 2
    # Σ (t³ − t) over tied groups = Σ over values of (its group's size)² − N: a group's t members add t² each.
    ties = (size.astype(float) ** 2).sum(axis=-1) - (n + m)
    var = n * m / 12 * ((n + m + 1) - ties / ((n + m) * (n + m - 1)))
    return np.where(var > 1e-12, (u - n * m / 2) / np.sqrt(np.maximum(var, 1e-12)), 0.0)


def prob_improvement_se(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """P(X > Y) + ½P(X = Y) (``analysis.stats.prob_improvement``, batched) and its standard error:
    DeLong's, floored at the null's √((N+1)/(12nm)) so that a few tied runs never give a zero-width
    interval. x (..., n), y (..., m) → ((...), (...))."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    n, m = x.shape[-1], y.shape[-1]
    r, rx, ry, _ = _ranks(x, y)
    # DeLong's placements: the share of Y below each x (ties ½) is its pooled rank less its rank in X, over m.
    v10 = (r[..., :n] - rx) / m
    v01 = 1 - (r[..., n:] - ry) / n
    p = v10.mean(axis=-1)
    var = (v10.var(axis=-1, ddof=1) / n if n > 1 else 0.0) + (v01.var(axis=-1, ddof=1) / m if m > 1 else 0.0)
    return p, np.maximum(np.sqrt(var), math.sqrt((n + m + 1) / (12 * n * m)))


# --------------------------------------------------------------------------------------
# the family: Holm with α recycling over group-sequential boundaries


def holm_reject(z: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """Which hypotheses Maurer–Bretz's group-sequential Holm rejects.

    z: (..., H, K) the looks' statistics (NaN: not taken); bounds: (H, H, K), bounds[i, r] the
    critical values of hypothesis i at level α/(H − r) (r others rejected already) → (..., H) bool.
    """
    z = np.abs(np.nan_to_num(np.asarray(z, float), nan=0.0))
    H = z.shape[-2]
    rej = np.zeros(z.shape[:-1], bool)
    idx = np.arange(H)
    for _ in range(H):
        r = rej.sum(axis=-1, keepdims=True)  # (..., 1)
        c = bounds[idx, np.minimum(r, H - 1)]  # (..., H, K)
        new = (z >= c).any(axis=-1) & ~rej
        if not new.any():
            break
        rej |= new
    return rej


def family_bounds(t: Sequence[Sequence[float]], alpha: float) -> np.ndarray:
    """bounds[i, r, k] for ``holm_reject``: hypothesis i's critical values at its fractions t[i]
    (padded with inf to the longest) at level α/(H − r). t: H sequences → (H, H, K)."""
    H, K = len(t), max(len(ti) for ti in t)
    out = np.full((H, H, K), np.inf)
    for i, ti in enumerate(t):
        for r in range(H):
            out[i, r, :len(ti)] = obf_boundaries(ti, alpha / (H - r))
    return out


def holm_reject_one(z: Sequence[np.ndarray], t: Sequence[Sequence[float]], alpha: float) -> np.ndarray:
    """``holm_reject`` for one plan, computing only the boundaries it needs. z, t: per hypothesis its
    statistics and fractions of the looks taken → (H,) bool."""
    return holm_levels(z, t, alpha)[0]


def holm_levels(z: Sequence[np.ndarray], t: Sequence[Sequence[float]], alpha: float) -> tuple[np.ndarray, np.ndarray]:
    """``holm_reject_one``'s rejections (H,) bool, and per hypothesis the level of its decision (H,): for a
    rejected one, the level of the Holm step that rejected it (α/H at the first); for the others, the level
    in force after every rejection, α over the hypotheses not rejected. A repeated CI printed at its
    hypothesis's level is the interval its decision was taken at."""
    H = len(z)
    rej = np.zeros(H, bool)
    level = np.full(H, np.nan)
    while not rej.all():
        step = alpha / (H - rej.sum())
        new = np.array([not rej[i] and bool((np.abs(np.nan_to_num(z[i])) >= obf_boundaries(t[i], step)).any())
                        for i in range(H)])
        if not new.any():
            break
        level[new] = step
        rej |= new
    level[~rej] = alpha / max(1, H - int(rej.sum()))
    return rej, level


def holm_adjusted_p(z: Sequence[Sequence[float]], t: Sequence[Sequence[float]], rtol: float = 0.01,
                    floor: float = 1e-4) -> np.ndarray:
    """Per hypothesis, the smallest family level α at which ``holm_reject`` rejects it with the looks
    so far (a repeated, multiplicity-adjusted p, to a relative ``rtol``; ``floor`` when it is rejected
    even there, 1 when not rejected at α = 0.999). z, t: per hypothesis its statistics and fractions of
    the looks taken → (H,)."""
    zz = [np.asarray(zi, float) for zi in z]
    out = np.ones(len(zz))
    for i in range(len(zz)):
        lo, hi = floor, 0.999
        if not holm_reject_one(zz, t, hi)[i]:
            continue
        if holm_reject_one(zz, t, lo)[i]:
            out[i] = lo
            continue
        while hi / lo > 1 + rtol:  # the procedure rejects more as α grows: bisect on the log scale
            mid = math.sqrt(lo * hi)
            if holm_reject_one(zz, t, mid)[i]:
                hi = mid
            else:
                lo = mid
        out[i] = hi
    return out


# --------------------------------------------------------------------------------------
# one look of a plan, and plans simulated


StopReason = Literal["separated", "large effect ruled out", "last look", "open"]


@dataclass(frozen=True)
class LookResult:
    """One hypothesis (check × measure) after a look."""

    n_x: int
    n_y: int
    t: float
    z: float
    bound: float  # the critical value at this look at the level in force
    level: float  # the family level share in force: α/(H − r)
    p_improve: float
    lo: float  # repeated confidence interval at the level in force
    hi: float
    rejected: bool
    stop: StopReason


def simulate_family(pool: np.ndarray, looks: Sequence[Sequence[int]], expects: Sequence[str], alpha: float,
                    plans: int, rng: np.random.Generator, effect: np.ndarray | None = None,
                    futility: bool = True) -> dict[str, np.ndarray]:
    """Simulated plans of one family: each hypothesis i draws its X and Y runs from ``pool`` (with
    replacement; X from ``effect`` instead when given, for power) and looks at the cumulative run
    counts ``looks[i]`` (per arm), stopping when separated, when a large effect is ruled out
    (``futility``) or at its last look; the plan's looks are simultaneous across hypotheses.

    pool, effect: (P,) observed per-seed values → {"rejected": (plans, H) bool, "runs": (plans, H) runs
    per arm used, "look": (plans, H) the look each stopped at (1-based), "z": (plans, H) its statistic there}.
    """
    pool = np.asarray(pool, float)
    H, K = len(looks), max(len(lk) for lk in looks)
    t = [information_fractions(np.array(lk), np.array(lk), lk[-1], lk[-1]) for lk in looks]
    bounds = family_bounds(t, alpha)
    nmax = max(lk[-1] for lk in looks)
    src = pool if effect is None else np.asarray(effect, float)
    xs = rng.choice(src, size=(plans, H, nmax))
    ys = rng.choice(pool, size=(plans, H, nmax))
    z = np.full((plans, H, K), np.nan)
    open_ = np.ones((plans, H), bool)
    stop_look = np.zeros((plans, H), int)
    rej = np.zeros((plans, H), bool)
    for k in range(K):
        for i, lk in enumerate(looks):
            if k >= len(lk):
                continue
            n = lk[k]
            zi = mann_whitney_z(xs[:, i, :n], ys[:, i, :n])
            z[:, i, k] = np.where(open_[:, i], zi, np.nan)
        rej = holm_reject(z, bounds)
        r = rej.sum(axis=-1)
        for i, lk in enumerate(looks):
            if k >= len(lk):
                continue
            closing = open_[:, i] & rej[:, i]
            if futility:
                p, se = prob_improvement_se(xs[:, i, :lk[k]], ys[:, i, :lk[k]])
                c = bounds[i, np.minimum(r, H - 1), k]
                closing |= open_[:, i] & large_effect_ruled_out(expects[i], p - c * se, p + c * se)
            if k == len(lk) - 1:
                closing |= open_[:, i]
            stop_look[closing, i] = k + 1
            open_[:, i] &= ~closing
    runs = np.stack([np.asarray(lk)[stop_look[:, i] - 1] for i, lk in enumerate(looks)], axis=-1)
    z_stop = np.take_along_axis(z, (stop_look - 1)[..., None], axis=-1)[..., 0]
    return {"rejected": rej, "runs": runs, "look": stop_look, "z": z_stop}


# --------------------------------------------------------------------------------------
# one look of a plan


def unpaired_look(plan: PlanFile, looks: Sequence[dict[str, Any]], k: int, per_check: Mapping[int, int],
              runs: Mapping[str, Mapping[int, Any]]) -> list[dict[str, Any]]:
    """Look ``k`` of an unpaired plan, after ``looks``: per hypothesis (``plan.hypotheses()``' order) its
    record, the open ones re-tested on the first ``per_check[i]`` seeds of each arm (``runs``: arm → seed →
    a run with ``auc`` and ``final``), α recycled to all through Holm, with its stop reason."""
    hyps = plan.hypotheses()
    z, t, stop = history(looks, len(hyps))
    prev = looks[-1]["hypotheses"] if looks else [None] * len(hyps)
    recs: list[dict[str, Any]] = []
    for h, (i, measure) in enumerate(hyps):
        ch = plan.checks[i]
        if i not in per_check or stop[h] != "open":
            recs.append({**(prev[h] or {}), "tested": False})
            continue
        n = per_check[i]
        seeds = plan.seeds[:n]
        xs = np.array([getattr(runs[ch.x][s], measure) for s in seeds if s in runs[ch.x]])
        ys = np.array([getattr(runs[ch.y][s], measure) for s in seeds if s in runs[ch.y]])
        tk = 1.0 if k == ch.max_looks else float(information_fractions(len(xs), len(ys), ch.max_seeds,
                                                                          ch.max_seeds))
        if t[h] and tk <= t[h][-1]:
            raise PlanError("(data)", f"{len(xs)} vs {len(ys)} runs", f"look {k} of {ch.label()} has no more "
                            "finished runs than the look before; see the trials' error.txt", plan.path)
        zk = float(mann_whitney_z(xs, ys))
        p, se = stats.prob_improvement(xs, ys), float(prob_improvement_se(xs, ys)[1])
        z[h].append(zk)
        t[h].append(tk)
        recs.append({"check": i, "x": ch.x, "y": ch.y, "expect": ch.expect, "measure": measure, "tested": True,
                     "look": k, "n_x": len(xs), "n_y": len(ys), "seeds": [s for s in seeds if s in runs[ch.x]
                                                                          and s in runs[ch.y]],
                     "t": tk, "z": zk, "p_improve": p, "se": se,
                     "median_x": float(np.median(xs)), "median_y": float(np.median(ys))})
    H = len(hyps)
    rej = holm_reject_one([np.array(zi) for zi in z], t, plan.alpha)
    adj = holm_adjusted_p(z, t)
    for h, rec in enumerate(recs):
        if not t[h]:
            rec.update({"stop": "open", "rejected": False, "p_adjusted": 1.0})
            continue
        ch = plan.checks[hyps[h][0]]
        # the level in force for h: α over the hypotheses not rejected, counting h itself
        level = plan.alpha / (H - int(rej.sum()) + int(rej[h]))
        rec["p_adjusted"], rec["rejected"] = float(adj[h]), bool(rej[h])
        if rec["tested"]:
            c = float(obf_boundaries(t[h], level)[-1])
            rec["bound"], rec["level"] = c, level
            rec["lo"] = max(0.0, rec["p_improve"] - c * rec["se"])  # the repeated CI at the level in force
            rec["hi"] = min(1.0, rec["p_improve"] + c * rec["se"])
        if rej[h]:
            if stop[h] != "separated":
                rec["stop"], rec["stop_look"] = "separated", k
        elif not rec["tested"]:
            pass  # stopped at an earlier look: its reason stands
        elif bool(large_effect_ruled_out(ch.expect, rec["lo"], rec["hi"])):
            rec["stop"], rec["stop_look"] = "large effect ruled out", k
        elif k >= ch.max_looks:
            rec["stop"], rec["stop_look"] = "last look", k
        else:
            rec["stop"] = "open"
    return recs

"""Effects in success-rate units: the two-sample Hodges–Lehmann shift and its CI for unpaired checks, and
how any CI of X − Y is written.

A paired plan records its effect (the Hodges–Lehmann median of X − Y per seed, ``analysis.paired``); an
unpaired plan records P(X > Y), which a reader can't put beside a success rate. ``shift`` gives the
unpaired counterpart: the median of every difference x_i − y_j (Hodges & Lehmann 1963), with its CI by
inverting the Mann–Whitney test at a given normal quantile (Moses 1965; Hollander & Wolfe §4.3), so at a
plan's O'Brien–Fleming boundary it is the repeated CI at the level that check was decided at.
"""

from __future__ import annotations

import math

import numpy as np


def shift(x: np.ndarray, y: np.ndarray, z: float) -> tuple[float, float, float]:
    """(estimate, lo, hi) of the shift of X over Y; x (m,), y (n,), z > 0 the normal quantile of the CI
    (1.96: 95 %). The ends are the C-th smallest and largest of the m·n differences, C = ⌊mn/2 − z·√(mn(m +
    n + 1)/12)⌋ (the normal approximation of the Mann–Whitney U, ties not corrected: slightly wide with
    ties); an end with C < 1 is ∓∞ (too few runs for that level)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    m, n = len(x), len(y)
    if m == 0 or n == 0:
        raise ValueError("shift needs at least one run per arm")
    d = np.sort((x[:, None] - y[None, :]).ravel())
    c = math.floor(m * n / 2 - z * math.sqrt(m * n * (m + n + 1) / 12))
    est = float(np.median(d))
    if c < 1:
        return est, -math.inf, math.inf
    return est, float(d[c - 1]), float(d[m * n - c])


def unbounded(lo: float, hi: float) -> bool:
    """A CI of X − Y that is every difference success rates can have, [−1, 1] or wider: at the level in force
    the exact test excludes no value with so few pairs (5 pairs at O'Brien–Fleming's strict first bound)."""
    return lo <= -1 and hi >= 1


def ci_text(lo: float, hi: float) -> str:
    """"[+0.030, +0.180]"; an unbounded CI: "[no CI yet: too few pairs]", since [-1.000, +1.000] reads as
    a measured interval."""
    return "[no CI yet: too few pairs]" if unbounded(lo, hi) else f"[{lo:+.3f}, {hi:+.3f}]"

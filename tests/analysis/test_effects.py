"""analysis.effects: shift against a plain loop and against the Mann–Whitney test it inverts; how a CI is written."""

from __future__ import annotations

import math

import numpy as np
import pytest

from analysis import effects as E


def _u_loop(x, y, delta) -> float:
    """Mann–Whitney U of x − delta over y, ties at ½, by a double loop."""
    u = 0.0
    for a in x:
        for b in y:
            u += 1.0 if a - delta > b else 0.5 if a - delta == b else 0.0
    return u


@pytest.mark.parametrize("m,n,z", [(10, 10, 1.96), (15, 12, 2.5), (60, 60, 1.99)])
def test_the_shift_ci_is_the_set_of_shifts_the_mann_whitney_test_accepts(m, n, z):
    rng = np.random.default_rng(m * 100 + n)
    x, y = rng.normal(0.3, 0.1, m), rng.normal(0.2, 0.1, n)
    est, lo, hi = E.shift(x, y, z)
    diffs = sorted(a - b for a in x for b in y)
    assert est == pytest.approx(float(np.median(diffs)))
    sigma = math.sqrt(m * n * (m + n + 1) / 12)
    accepted = lambda d: abs(_u_loop(x, y, d) - m * n / 2) <= z * sigma + 1  # noqa: E731 (U steps by 1 at an end)
    eps = 1e-9
    assert accepted(lo + eps) and accepted(hi - eps) and accepted(est)
    # one difference further out, the test rejects: the CI is as wide as the test allows and no wider
    k = diffs.index(lo)
    assert k == 0 or not accepted(diffs[k - 1] - eps)
    assert not accepted(diffs[diffs.index(hi) + 1] + eps) if diffs.index(hi) + 1 < len(diffs) else True
    assert lo < est < hi


def test_a_level_too_strict_for_the_runs_gives_an_unbounded_end():
    est, lo, hi = E.shift(np.array([0.5, 0.6]), np.array([0.1, 0.2]), 3.0)
    assert est == pytest.approx(0.4) and lo == -math.inf and hi == math.inf


def test_no_runs_is_an_error():
    with pytest.raises(ValueError):
        E.shift(np.array([]), np.array([0.1]), 1.96)


def test_a_ci_of_every_possible_difference_is_written_as_none_yet():
    """[-1.000, +1.000] (or the shift's ±∞ ends) reads as a measured interval; it is the exact test at a
    strict first-look level excluding nothing, so the tables say there is no CI yet."""
    assert E.ci_text(0.03, 0.18) == "[+0.030, +0.180]"
    assert E.ci_text(-1.0, 0.99) == "[-1.000, +0.990]"
    for lo, hi in ((-1.0, 1.0), (-math.inf, math.inf), (-1.2, 1.0)):
        assert E.unbounded(lo, hi) and E.ci_text(lo, hi) == "[no CI yet: too few pairs]"

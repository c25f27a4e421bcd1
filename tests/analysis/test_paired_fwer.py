"""The family-wise error of paired plans, simulated under the null with the plans' own test
(``analysis.paired_look.simulate``): 5,000 plans per null on the committed design of
reports/plans/handreach_ablations.yaml, every hypothesis of each claim's family counted (both measures,
every check; there is no futility stop to count). Slow: about a minute per null. The rates are printed:
``pytest tests/analysis/test_paired_fwer.py -s``."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from analysis import plan_runs as R
from analysis import plan_file as PF
from analysis import paired_look as PL
from analysis import plan_specs as PS

ROOT = Path(__file__).resolve().parents[2]
PLAN = PF.read_plan(ROOT / "reports/plans/handreach_ablations.yaml")
ARMS = [a.name for a in PLAN.arms]
N_PLANS = 5000
ALPHA = PLAN.alpha
# the bound a rate of at most α may show over N_PLANS plans: α and three Monte-Carlo standard errors
BOUND = ALPHA + 3 * math.sqrt(ALPHA * (1 - ALPHA) / N_PLANS)


def _false(outcome: str, expect: str) -> bool:
    """Whether an outcome is a false finding when every arm is the same configuration: a separation of a
    ">" or "≠" check either way, and a "≤" check contradicted (its "supported" is true there: 0 < margin)."""
    if expect == "≤":
        return outcome == "contradicted"
    return outcome in ("supported", "contradicted")


def _fwer(res) -> list[float]:
    fams, hyps = PLAN.families(), PLAN.hypotheses()
    out = []
    for f in range(len(PLAN.the_claims())):
        hs = [h for h in range(len(hyps)) if fams[h] == f]
        wrong = np.array([[_false(res["outcome"][j, h], PLAN.checks[hyps[h][0]].expect) for h in hs]
                          for j in range(len(res["outcome"]))])
        out.append(float(wrong.any(axis=1).mean()))
    return out


@pytest.mark.slow
def test_the_family_wise_error_under_a_continuous_correlated_null():
    """Five arms alike; within a seed they share a common part (ρ = 0.7 between arms, as the committed pairs
    correlate), and AUC and final success correlate too."""
    n = len(PLAN.seeds)

    def draw(rng):
        common = rng.normal(size=(2, n))
        out = {}
        for a in ARMS:
            own = rng.normal(size=(2, n))
            v = math.sqrt(0.7) * common + math.sqrt(0.3) * own
            out[a] = {"auc": 0.25 + 0.06 * v[0], "final": 0.35 + 0.12 * (0.6 * v[0] + 0.8 * v[1])}
        return out

    fwer = _fwer(PL.simulate(PLAN, draw, N_PLANS, seed=1))
    print(f"continuous correlated null, FWER per family: {fwer} (bound {BOUND:.4f})")  # shown with pytest -s
    assert all(f <= BOUND for f in fwer), (fwer, BOUND)
    assert max(fwer) > 0  # the simulation can fail: some plans do reject


@pytest.mark.slow
def test_the_family_wise_error_with_arm_labels_flipped_within_the_committed_pairs():
    """The committed Fig. 3 pairs (CHER and HER at seeds 0–14 on HandReach, ties and all): each simulated
    seed is a committed seed drawn again, and each arm takes its CHER or its HER run at random, so every arm
    is the same distribution at a seed, with the pairs' own correlation."""
    fig3 = PS.load_plan(ROOT / "reports/plans/fig3_handreach.yaml")
    runs = {a: R.arm_runs(fig3, fig3.arm(a), ROOT / "reports/data", 3) for a in ("cher", "her")}
    seeds = sorted(set(runs["cher"]) & set(runs["her"]))
    assert len(seeds) == 15
    vals = np.array([[[getattr(runs[a][s], m) for m in ("auc", "final")] for a in ("cher", "her")] for s in seeds])
    n = len(PLAN.seeds)

    def draw(rng):
        rows = vals[rng.integers(0, len(seeds), n)]  # (n, 2 arms, 2 measures)
        out = {}
        for a in ARMS:
            pick = rows[np.arange(n), rng.integers(0, 2, n)]  # (n, 2 measures)
            out[a] = {"auc": pick[:, 0], "final": pick[:, 1]}
        return out

    fwer = _fwer(PL.simulate(PLAN, draw, N_PLANS, seed=2))
    print(f"committed pairs, labels flipped, FWER per family: {fwer} (bound {BOUND:.4f})")
    assert all(f <= BOUND for f in fwer), (fwer, BOUND)


@pytest.mark.slow
def test_a_no_better_check_at_its_margin_is_supported_no_more_often_than_alpha():
    """λ0 = 10 better than the default by exactly its margin (the least favourable case for "≤", any larger
    effect is easier): the plan says "λ0 = 10 does not help" in at most α of the plans."""
    n = len(PLAN.seeds)
    le = next(c for c in PLAN.checks if c.expect == "≤")
    h_le = [h for h, (i, _) in enumerate(PLAN.hypotheses()) if PLAN.checks[i] is le]

    def draw(rng):
        common = rng.normal(size=(2, n))
        out = {}
        for a in ARMS:
            v = math.sqrt(0.7) * common + math.sqrt(0.3) * rng.normal(size=(2, n))
            out[a] = {"auc": 0.25 + 0.06 * v[0], "final": 0.35 + 0.12 * v[1]}
        for m in ("auc", "final"):
            out[le.x][m] = out[le.x][m] + le.margin_of(m)
        return out

    res = PL.simulate(PLAN, draw, N_PLANS, seed=3)
    supported = np.array([[res["outcome"][j, h] == "supported" for h in h_le] for j in range(N_PLANS)])
    print(f'"≤" at its margin: supported in {supported.any(axis=1).mean()} of the plans (bound {BOUND:.4f})')
    assert supported.any(axis=1).mean() <= BOUND, supported.mean(axis=0)

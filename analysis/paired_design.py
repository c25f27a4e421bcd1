"""What a paired plan's design can decide, and what it trains, whatever its data.

The tests are exact, so n pairs have a smallest p: 2 · 2⁻ⁿ for the signed-rank test, Friedman's with every
seed ranking the arms alike for a spread (``analysis.paired``). Holm's first rejection in a family of m
hypotheses is at α/m, so a look whose O'Brien–Fleming boundary at α/m asks for a smaller p decides
nothing (``deciding_looks``), and its arms train on to the next (``least_seeds``). ``analysis.decide``
prints both in ``--dry-run`` and refuses a plan with a claim no look can decide (``last_look_gap`` says
by how much).
"""

from __future__ import annotations

from . import paired as P
from . import sequential as Q
from .plan_file import PlanCheck, PlanFile


def best_p(ch: PlanCheck, n: int) -> float:
    """The smallest p a look of n pairs can give the check, whatever the data: ``paired.signed_rank_min_p``
    (every difference of one sign), a spread's ``paired.friedman_min_p`` (every seed ranking its arms alike)."""
    return P.friedman_min_p(n, len(ch.group)) if ch.spread else P.signed_rank_min_p(n)


def _design(ch: PlanCheck) -> list[tuple[int, float]]:
    """(pairs, information fraction) at each of the check's looks, as ``paired_look`` computes them."""
    n = [min(k * ch.seeds_per_look, ch.max_seeds) for k in range(1, ch.max_looks + 1)]
    return [(nk, 1.0 if k == ch.max_looks else nk / ch.max_seeds) for k, nk in enumerate(n, 1)]


def family_checks(plan: PlanFile, f: int) -> tuple[list[int], float]:
    """Claim f's checks (indices into plan.checks, in its rule's order) and the level its Holm procedure
    starts each hypothesis at: α over its checks × measures."""
    checks = [i for (i, _), g in zip(plan.hypotheses(), plan.families()) if g == f]
    return list(dict.fromkeys(checks)), plan.alpha / len(checks)


def deciding_looks(plan: PlanFile) -> list[tuple[int, int] | None]:
    """Per claim (``plan.the_claims()``' order): (look, pairs) of the first look at which a hypothesis of its
    family can be rejected were every pair to fall one way, or None where no look can. Holm's first
    rejection in a family of m hypotheses is at α/m (α recycles only from a rejection), so the first look
    whose ``best_p`` reaches its O'Brien–Fleming boundary at α/m, at the fractions ``paired_look`` uses, is
    the earliest any data can decide; a "≤" check's "x better" stop needs the same (its CI excludes 0 only
    where the test of d could reject). With five pairs the smallest p is 0.0625: no look 1 of five decides."""
    out: list[tuple[int, int] | None] = []
    for f in range(len(plan.the_claims())):
        checks, level = family_checks(plan, f)
        first: tuple[int, int] | None = None
        for i in checks:
            design = _design(plan.checks[i])
            for k, (n, _) in enumerate(design, 1):
                c = Q.obf_boundaries([t for _, t in design[:k]], level)[-1]
                if P.z_of_p(best_p(plan.checks[i], n), 1.0) >= c:
                    first = min(first or (k, n), (k, n))
                    break
        out.append(first)
    return out


def deciding_words(plan: PlanFile) -> str:
    """"Fig. 3: look 2 (10 pairs); Fig. 4: look 3 (15 pairs)": ``deciding_looks`` per claim, as the dry-run and
    decision.md say it (a plan ``analysis.decide.decidable`` accepts, so every claim has its look)."""
    return "; ".join(f"{c.figure}: look {k} ({n} pairs)" for c, (k, n) in zip(plan.the_claims(), deciding_looks(plan)))


def least_seeds(plan: PlanFile) -> dict[str, int]:
    """Per arm, the seeds it trains whatever the data: a check stops no sooner than the first deciding look
    of each family that tests it (``deciding_looks``), so its arms train at least that look's pairs (a
    check no family can decide, to its last). An arm's least is the most of its checks'."""
    first = deciding_looks(plan)
    fams = plan.families()
    out = dict.fromkeys([a.name for a in plan.arms], 0)
    for i, ch in enumerate(plan.checks):
        looks = [first[f][0] if first[f] else ch.max_looks for (j, _), f in zip(plan.hypotheses(), fams) if j == i]
        n = _design(ch)[min(max(looks), ch.max_looks) - 1][0]
        for a in ch.uses():
            out[a] = max(out[a], n)
    return out


def most_seeds(plan: PlanFile) -> dict[str, int]:
    """Per arm, the seeds it trains at most: the most pairs a check of it takes at its last look."""
    return {a.name: max(c.max_seeds for c in plan.checks if a.name in c.uses()) for a in plan.arms}


def floor_words(plan: PlanFile) -> str:
    """"whatever the data, the plan trains at least 70 runs of at most 75": ``least_seeds`` and ``most_seeds``
    summed over the arms."""
    return (f"whatever the data, the plan trains at least {sum(least_seeds(plan).values())} runs of at most "
            f"{sum(most_seeds(plan).values())}")


def last_look_gap(plan: PlanFile, f: int) -> tuple[int, float, float]:
    """For claim f's check with the most pairs: (its pairs, the smallest p they give, the p its last
    look's boundary asks for at α/m): what a plan ``deciding_looks`` finds undecidable lacks."""
    checks, level = family_checks(plan, f)
    ch = max((plan.checks[i] for i in checks), key=lambda c: c.max_seeds)
    c = Q.obf_boundaries([t for _, t in _design(ch)], level)[-1]
    return ch.max_seeds, best_p(ch, ch.max_seeds), 1.0 - P.conf_of_bound(c)

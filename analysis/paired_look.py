"""One look of a paired plan (``pairing: seed``): every open hypothesis re-tested on its complete seed pairs.

A hypothesis is a check × measure in one claim's family (``PlanFile.hypotheses`` / ``families``). At look k
a check with n pairs so far (the plan's first n seeds, trained for both arms) is tested on d = X − Y per
seed: the signed-rank z (``analysis.paired``; from the exact p where scipy has one), its information
fraction t = n / the check's most pairs (1 at its last look), against O'Brien–Fleming-type boundaries, with
Holm and α recycling within the family (``analysis.sequential``). A "≤" check's hypothesis tests
d − margin, and is rejected (supported) on the low side. A "≈" check's z is its two one-sided tests
against ±margin as one (``paired.equivalence_test``): rejected on the low side, both margins cleared
(supported); on the high side, beyond one (contradicted). The effect recorded is the Hodges–Lehmann
median of d with its repeated CI at the boundary in force, beside the share of seeds X beats Y.

A spread check (k ≥ 3 arms, the seeds as blocks) takes Friedman's p as its z (``paired.friedman_test``,
z = Φ⁻¹(1 − p/2), always ≥ 0), against the same boundaries; its effect is the range of its arms' medians
beside Kendall's W, with the best and worst arm by mean rank, and no CI.

Stops: "separated" (rejected; may come later through α recycled from the family), "x better" (a "≤"
check whose repeated CI of d lies above 0), "last look", else "open". No futility stop.
"""

from __future__ import annotations

from typing import Any, Collection, Mapping, Sequence

import numpy as np

from . import paired as P
from . import sequential as Q
from .looks import history, targets
from .paired_design import family_checks
from .plan_file import PlanCheck, PlanError, PlanFile, seed_ranges
from .verdicts import outcome


# a hypothesis no look has tested yet, as _decide_family records it
UNTESTED = {"stop": "open", "rejected": False, "p_adjusted": 1.0}


def look_claims(plan: PlanFile, per_check: Mapping[int, int]) -> dict[int, list[int]]:
    """Per claim (index into ``plan.the_claims()``) with a check that takes pairs at this look
    (``per_check``): those checks, of its ``family_checks``."""
    mine = {f: [i for i in family_checks(plan, f)[0] if i in per_check] for f in range(len(plan.the_claims()))}
    return {f: cs for f, cs in mine.items() if cs}


def claim_needs(plan: PlanFile, per_check: Mapping[int, int]) -> dict[int, dict[str, list[int]]]:
    """Per claim with a check at this look (``look_claims``): each arm its checks use, in the plan's arm
    order, with the seeds of the look's pairs those checks take of it."""
    out = {}
    for f, cs in look_claims(plan, per_check).items():
        need: dict[str, set[int]] = {}
        for i in cs:
            for a in plan.checks[i].uses():
                need.setdefault(a, set()).update(plan.seeds[:per_check[i]])
        out[f] = {a.name: sorted(need[a.name]) for a in plan.arms if a.name in need}
    return out


def claim_missing(plan: PlanFile, per_check: Mapping[int, int],
                  runs: Mapping[str, Mapping[int, Any]]) -> dict[int, dict[str, list[int]]]:
    """``claim_needs`` less what ``runs`` holds: per claim, each arm with the seeds it still lacks; an arm
    that lacks none is left out."""
    out = {}
    for f, need in claim_needs(plan, per_check).items():
        lack = {a: [s for s in seeds if s not in runs.get(a, {})] for a, seeds in need.items()}
        out[f] = {a: seeds for a, seeds in lack.items() if seeds}
    return out


def early_families(plan: PlanFile, per_check: Mapping[int, int], runs: Mapping[str, Mapping[int, Any]]) -> list[int]:
    """The claims (indices into ``plan.the_claims()``) that look's pairs ``per_check`` can test now: each
    of their open checks has its pairs finished for every arm it uses, and at least one check is open."""
    return [f for f, lack in claim_missing(plan, per_check, runs).items() if not lack]


def _pairs(plan: PlanFile, i: int, n: int, measure: str, runs: Mapping[str, Mapping[int, Any]],
           k: int) -> tuple[list[int], np.ndarray]:
    """The check's first n seeds and its arms' values at them: (n, arms) in ``PlanCheck.uses()``' order."""
    ch = plan.checks[i]
    seeds = list(plan.seeds[:n])
    lacking = {a: [s for s in seeds if s not in runs.get(a, {})] for a in ch.uses()}
    if lacking := {a: s for a, s in lacking.items() if s}:
        raise PlanError("(data)", "; ".join(f"{a} seeds {seed_ranges(s)}" for a, s in lacking.items()),
                        f"look {k} of {ch.label()} needs its {n} pairs complete: train them (a seed one arm lacks "
                        "is never dropped)", plan.path)
    return seeds, np.array([[getattr(runs[a][s], measure) for a in ch.uses()] for s in seeds], float)


def _spread_record(ch: PlanCheck, v: np.ndarray) -> dict[str, Any]:
    """A spread check's statistics on values (n, k): Friedman's p and z, Kendall's W, each arm's median and
    mean rank, and the range of the medians (best − worst, success-rate units) as the effect."""
    w, p, mean_ranks = P.friedman_test(v)
    med = np.median(v, axis=0)
    return {"arms": list(ch.group), "z": P.z_of_p(p, 1.0), "p_exact": p, "w": w,
            "medians": [float(x) for x in med], "mean_ranks": [float(r) for r in mean_ranks],
            "diff": float(med.max() - med.min()), "best": ch.group[int(np.argmax(mean_ranks))],
            "worst": ch.group[int(np.argmin(mean_ranks))]}


def paired_look(plan: PlanFile, looks: Sequence[dict[str, Any]], k: int, per_check: Mapping[int, int],
                runs: Mapping[str, Mapping[int, Any]], adjusted: bool = True,
                families: Collection[int] | None = None) -> list[dict[str, Any]]:
    """Look ``k``'s hypothesis records (``looks.json``'s ``hypotheses``, in ``plan.hypotheses()``' order).
    ``per_check``: the pairs each open check takes at this look; ``runs``: arm → seed → a run with the
    plan's measures as attributes (``analysis.plan_runs.RunValue``). Raises PlanError for a pair one arm
    lacks, or a look with no more pairs than the one before. ``adjusted=False`` leaves every adjusted p at
    1 (``simulate``: the decisions do not depend on it, and its bisection is most of a look's cost).
    ``families`` (indices into ``plan.the_claims()``): test only these claims' families, and carry every
    other hypothesis as it stood before the look (``early_families``: a claim whose arms have finished the
    look is tested before the rest; each family is its own Holm family at its own α, so its records are
    the ones the whole look gives it)."""
    hyps, fams = plan.hypotheses(), plan.families()
    figures = [f.figure for f in plan.the_claims()]
    H = len(hyps)
    z, t, stop = history(looks, H)
    prev = looks[-1]["hypotheses"] if looks else [None] * H
    recs: list[dict[str, Any]] = []
    diffs: dict[int, np.ndarray] = {}
    for h, ((i, m), f) in enumerate(zip(hyps, fams)):
        ch = plan.checks[i]
        if families is not None and f not in families:
            recs.append({**(prev[h] or UNTESTED), "tested": False})
            continue
        if i not in per_check or stop[h] != "open":
            recs.append({**(prev[h] or {}), "tested": False})
            continue
        n = per_check[i]
        seeds, v = _pairs(plan, i, n, m, runs, k)
        tk = 1.0 if k == ch.max_looks else n / ch.max_seeds
        if t[h] and tk <= t[h][-1]:
            raise PlanError("(data)", f"{n} pairs", f"look {k} of {ch.label()} has no more pairs than the look "
                            "before; see the trials' error.txt", plan.path)
        rec = {"check": i, "family": figures[f], "x": ch.x, "y": ch.y, "expect": ch.expect, "measure": m,
               "tested": True, "look": k, "n_pairs": n, "n_x": n, "n_y": n, "seeds": seeds, "t": tk}
        if ch.spread:
            rec.update(_spread_record(ch, v))
        else:
            d = v[:, 0] - v[:, 1]
            if ch.expect == "≈":
                zk, p = P.equivalence_test(d, ch.margin_of(m))
            else:
                zk, p = P.signed_rank_test(d - (ch.margin_of(m) if ch.expect == "≤" else 0.0))
            diffs[h] = d
            rec.update({"z": zk, "p_exact": p, "diff": P.hodges_lehmann(d), "p_improve": float(P.share_better(d)),
                        "median_x": float(np.median(v[:, 0])), "median_y": float(np.median(v[:, 1]))})
            if ch.margin:
                rec["margin"] = ch.margin_of(m)
        z[h].append(rec["z"])
        t[h].append(tk)
        recs.append(rec)
    for f in range(len(figures)) if families is None else sorted(families):
        _decide_family(plan, [h for h in range(H) if fams[h] == f], z, t, stop, recs, diffs, k, adjusted)
    return recs


def _decide_family(plan: PlanFile, hs: list[int], z: list[list[float]], t: list[list[float]], stop: list[str],
                   recs: list[dict[str, Any]], diffs: Mapping[int, np.ndarray], k: int, adjusted: bool) -> None:
    """Holm with α recycling over one family's hypotheses ``hs``, then each one's CI and stop reason."""
    live = [h for h in hs if t[h]]
    rej = dict.fromkeys(hs, False)
    adj = dict.fromkeys(hs, 1.0)
    levels = dict.fromkeys(hs, plan.alpha / len(hs))
    if live:
        # the hypotheses not tested yet hold their share of α: Holm over the whole family, untested ones at z = 0
        zs, ts = [np.array(z[h]) if t[h] else np.zeros(1) for h in hs], [t[h] if t[h] else [1.0] for h in hs]
        r, lv = Q.holm_levels(zs, ts, plan.alpha)
        a = Q.holm_adjusted_p(zs, ts) if adjusted else np.ones(len(hs))
        rej.update({h: bool(x) for h, x in zip(hs, r)})
        levels.update({h: float(x) for h, x in zip(hs, lv)})
        adj.update({h: float(x) for h, x in zip(hs, a)})
    for h in hs:
        rec = recs[h]
        if not t[h]:
            rec.update({"stop": "open", "rejected": False, "p_adjusted": 1.0})
            continue
        ch = plan.checks[plan.hypotheses()[h][0]]
        level = levels[h]  # the level its decision was taken at: its Holm step's if rejected, else the one in force
        rec["p_adjusted"], rec["rejected"] = adj[h], rej[h]
        if rec["tested"]:
            c = float(Q.obf_boundaries(t[h], level)[-1])
            rec["bound"], rec["level"] = c, level
            if h in diffs:  # a spread has no one difference: its effect is the range of its arms' medians
                rec["lo"], rec["hi"] = P.hl_interval(diffs[h], P.conf_of_bound(c))
        if rej[h]:
            if stop[h] != "separated":
                rec["stop"], rec["stop_look"] = "separated", k
        elif not rec["tested"]:
            pass  # stopped at an earlier look: its reason stands
        elif ch.expect == "≤" and rec["lo"] > 0:
            rec["stop"], rec["stop_look"] = "x better", k
        elif k >= ch.max_looks:
            rec["stop"], rec["stop_look"] = "last look", k
        else:
            rec["stop"] = "open"


# --------------------------------------------------------------------------------------
# plans simulated: the family-wise error and the seeds a design spends


class _Run:
    """A run's measures, as ``paired_look`` reads them (``auc``, ``final`` attributes)."""

    __slots__ = ("auc", "final")

    def __init__(self, auc: float, final: float):
        self.auc, self.final = auc, final


def simulate(plan: PlanFile, draw, n_plans: int, seed: int) -> dict[str, np.ndarray]:
    """``n_plans`` runs of ``plan`` through its looks with this module's own test, on values ``draw(rng)``
    gives: ``{arm: {measure: (len(plan.seeds),) array}}``, one value per seed of the seed list (seed s's
    value of an arm is the run that seed would train). Returns ``outcome`` (n_plans, H) of the words
    ``analysis.verdicts.outcome`` gives each hypothesis at the plan's end, ``looks`` (n_plans,) looks taken, and
    ``pairs`` (n_plans,) the most pairs any arm trained (seeds per arm)."""
    rng = np.random.default_rng(seed)
    H = len(plan.hypotheses())
    out = np.empty((n_plans, H), dtype=object)
    n_looks = np.zeros(n_plans, int)
    pairs = np.zeros(n_plans, int)
    for j in range(n_plans):
        values = draw(rng)
        runs = {a: {s: _Run(*(float(values[a][m][q]) if m in values[a] else np.nan for m in ("auc", "final")))
                    for q, s in enumerate(plan.seeds)} for a in values}
        looks: list[dict[str, Any]] = []
        while True:
            k, per_check, per_arm = targets(plan, looks)
            if not per_check:
                break
            looks.append({"look": k, "hypotheses": paired_look(plan, looks, k, per_check, runs, adjusted=False)})
            pairs[j] = max(pairs[j], max(per_arm.values()))
        n_looks[j] = len(looks)
        out[j] = [outcome(plan.checks[i].expect, rec) for (i, _), rec in zip(plan.hypotheses(), looks[-1]["hypotheses"])]
    return {"outcome": out, "looks": n_looks, "pairs": pairs}

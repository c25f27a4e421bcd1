"""A plan with its arms' specs loaded: ``analysis.plan_file`` reads and validates the file alone; here each
arm's spec is loaded (one configuration, one sweep name per arm) and the plan is refused where its specs
or its neighbours make it one no look may run: two arms of one configuration, a paired claim no look can
decide, runs of another plan's. Every mistake is one ``PlanError`` naming the file and the dotted key."""

from __future__ import annotations

import hashlib
from dataclasses import fields
from pathlib import Path

from cher_sweep.config import group_id, group_ids
from cher_sweep.layout import LOOKS_FILE
from cher_sweep.schema import ConfigError

from .paired_design import deciding_looks, family_checks, last_look_gap
from .plan_file import Arm, Plan, PlanError, PlanFile, read_plan, seed_ranges


def load_plan(path: str | Path) -> Plan:
    """``analysis.plan_file.read_plan``, and each arm's spec loaded: a spec of one configuration, one sweep
    name per arm. Every mistake is one ``PlanError`` naming the file and the dotted key."""
    # the sweep layer's spec reader only once specs are loaded: importing analysis (its tables, the claims)
    # stays on cher_sweep's contract (tests/analysis/test_analysis_load.py)
    from cher_sweep.sweep.spec import SpecError, load_spec  # noqa: PLC0415

    pf = read_plan(path)
    _own_runs(pf)
    arms, spec_names = [], {}
    for a in pf.arms:
        key = f"arms.{a.name}.spec"
        try:
            spec = load_spec(a.spec, scale=pf.scale)
        except (ConfigError, SpecError) as e:
            raise PlanError(key, a.spec, f"not a valid spec: {e}", pf.path) from None
        if spec.search is not None or len(spec.points) != 1:
            raise PlanError(key, a.spec, f"allowed: a spec of one configuration (this one has "
                            f"{'a search' if spec.search else f'{len(spec.points)}'}); write one per arm", pf.path)
        if spec.name in spec_names:
            raise PlanError(key, a.spec, f"its sweep name {spec.name!r} is arm {spec_names[spec.name]}'s too; "
                            "allowed: one sweep name per arm", pf.path)
        spec_names[spec.name] = a.name
        cfg = spec.train_config(spec.points[0], 0)
        arms.append(Arm(a.name, a.spec, a.existing, group_id(cfg), spec.name,
                        hashlib.sha256(Path(a.spec).read_bytes()).hexdigest(), group_ids(cfg)))
    return Plan(**{f.name: getattr(pf, f.name) for f in fields(pf)} | {"arms": tuple(arms)})


def distinct_arms(plan: Plan) -> None:
    """Refuse two arms of one configuration: one configuration is one set of runs, so a second arm of it
    would train every seed again and compare the configuration with itself. Checked after the pins of a
    recorded plan, whose own message says when an arm was edited into another's configuration."""
    for j, a in enumerate(plan.arms):
        if same := next((b for b in plan.arms[:j] if set(b.ids) & set(a.ids)), None):
            raise PlanError(f"arms.{a.name}.spec", a.spec, f"resolves to arm {same.name}'s configuration (group_id "
                            f"{a.group_id[:12]}…); allowed: one arm per configuration, named in every check that "
                            "compares it", plan.path)


def decidable(plan: PlanFile) -> None:
    """Refuse a paired plan with a claim that no look can decide, whatever its data
    (``paired_design.deciding_looks``): its exact tests' smallest p at its most pairs is above what its last
    boundary asks, so every seed it trains would end "cannot tell"."""
    if not plan.paired:
        return
    for f, (claim, first) in enumerate(zip(plan.the_claims(), deciding_looks(plan))):
        if first is None:
            n, p, bound = last_look_gap(plan, f)
            m = plan.families().count(f)
            raise PlanError(f"claims.{claim.figure}", f"{len(family_checks(plan, f)[0])} check(s), at most {n} pairs",
                            f"no look can decide it, whatever the data: {n} pairs give p ≥ {p:.2g}, and its last "
                            f"boundary asks for p ≤ {bound:.2g} (alpha {plan.alpha:g} over {m} hypotheses); allowed: "
                            "a check of it with more pairs (pairs_per_look × max_looks)", plan.path)


def _own_runs(pf: PlanFile) -> None:
    """Refuse runs a plan may not count: an ``existing`` source inside another plan's data (a folder holding
    a looks.json, or below one: that plan's looks, whose seeds it tested), and seeds of its list that a
    plan beside it (the other ``*.yaml`` of its folder) also lists: each plan's fresh seeds are its own,
    so no plan re-tests another's runs, whole or hand-picked."""
    for a in pf.arms:
        for j, src in enumerate(a.existing):
            folder = Path(src.data).resolve()
            if owner := next((p for p in (folder, *folder.parents) if (p / LOOKS_FILE).is_file()), None):
                raise PlanError(f"arms.{a.name}.existing[{j}].data", src.data, f"allowed: a sweep's export, not a "
                                f"plan's runs ({owner / LOOKS_FILE} records them): a plan counts its own looks "
                                "and sweeps' runs only", pf.path)
    here = Path(pf.path).resolve()
    mine = set(pf.seeds)
    for other in sorted(here.parent.glob("*.yaml")):
        if other.resolve() == here:
            continue
        try:
            theirs = read_plan(other)
        except PlanError:
            continue  # not a plan, or a broken one: its own run says so
        if theirs.name != pf.name and (shared := sorted(mine & set(theirs.seeds))):
            raise PlanError("seeds", seed_ranges(shared), f"allowed: seeds no other plan lists (plan {theirs.name}, "
                            f"{other}, lists these too): a plan's seeds are fresh", pf.path)

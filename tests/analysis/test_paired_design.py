"""What a paired plan's design can decide, whatever its data: the exact tests' smallest p against the looks'
boundaries (``paired.signed_rank_min_p``, ``paired.friedman_min_p``, ``paired_design.deciding_looks``), checked
against the looks themselves run on the most one-sided data there is."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
from scipy import stats as sps

from analysis import decide as D
from analysis import looks as L
from analysis import paired as P
from analysis import paired_design as PD
from analysis import paired_look as PL
from analysis import plan_file as PF
from analysis import plan_tables as T
from analysis import plan_specs as PS

from test_paired_kinds import PLAN as KINDS

ROOT = Path(__file__).resolve().parents[2]
HAND = ROOT / "reports/plans/handreach_ablations.yaml"


@pytest.mark.parametrize("n", range(1, 11))
def test_the_smallest_signed_rank_p_is_the_least_over_every_sign_pattern(n):
    """Plain loop: every assignment of signs to the ranks 1 … n, each through scipy's exact test."""
    ranks = np.arange(1, n + 1, dtype=float)
    least = min(sps.wilcoxon(ranks * np.array(signs), zero_method="pratt", method="exact").pvalue
                for signs in itertools.product((-1, 1), repeat=n))
    assert P.signed_rank_min_p(n) == pytest.approx(least, rel=1e-12)


@pytest.mark.parametrize("n, k", [(3, 3), (5, 3), (4, 5), (10, 5)])
def test_the_smallest_friedman_p_is_every_seed_ranking_the_arms_alike(n, k):
    alike = np.tile(np.arange(k, dtype=float), (n, 1))
    assert P.friedman_min_p(n, k) == pytest.approx(P.friedman_test(alike)[1], rel=1e-12)
    rng = np.random.default_rng([n, k])
    assert all(P.friedman_test(rng.permuted(alike, axis=1))[1] >= P.friedman_min_p(n, k) * (1 - 1e-12)
               for _ in range(50))


def _one_sided(plan: PF.PlanFile) -> dict[str, dict[int, PL._Run]]:
    """The most one-sided data: arm j sits 0.15·j above arm 0 at every seed, plus a slope in the seed that
    differs by arm, so every check's differences share one sign, clear every margin (< 0.15) and are untied."""
    q = np.arange(len(plan.seeds))
    return {a.name: {s: PL._Run(v, v) for s, v in zip(plan.seeds, 0.15 * j + 0.001 * (j + 1) * q)}
            for j, a in enumerate(plan.arms)}


def _first_decisions(plan: PF.PlanFile) -> list[tuple[int, int] | None]:
    """Per claim, (look, pairs) of the first look at which the looks stop a hypothesis of it by a decision
    (separated either way, or a "≤" check's x better), on ``_one_sided`` data."""
    runs, looks, first = _one_sided(plan), [], {}
    while True:
        k, per_check, _ = L.targets(plan, looks)
        if not per_check:
            return [first.get(c.figure) for c in plan.the_claims()]
        recs = PL.paired_look(plan, looks, k, per_check, runs, adjusted=False)
        looks.append({"look": k, "hypotheses": recs})
        for r in recs:
            if r["tested"] and r["stop"] in ("separated", "x better"):
                first.setdefault(r["family"], (k, r["n_pairs"]))


@pytest.mark.parametrize("text, want", [
    (HAND.read_text(), [(2, 10), (3, 15), (3, 15)]),
    # the same checks at twice the pairs a look: Fig. 3 (2 hypotheses) decides at look 2 still
    (HAND.read_text().replace("count: 15", "count: 30").replace("pairs_per_look: 5", "pairs_per_look: 10"),
     [(2, 20), (2, 20), (2, 20)]),
    (KINDS, None),
])
def test_the_first_deciding_look_is_where_the_most_one_sided_data_first_decide(tmp_path, text, want):
    p = tmp_path / "plan.yaml"
    p.write_text(text)
    plan = PF.read_plan(p)
    got = PD.deciding_looks(plan)
    assert got == _first_decisions(plan)
    if want is not None:
        assert got == want


def test_a_plan_no_look_can_decide_is_refused_before_anything_trains(tmp_path, capsys):
    """One look of five pairs: its smallest p, 0.0625, is above any boundary at alpha 0.05."""
    p = tmp_path / "plans" / "hand.yaml"
    p.parent.mkdir()
    p.write_text(HAND.read_text().replace("max_looks: 3", "max_looks: 1"))
    plan = PF.read_plan(p)
    assert PD.deciding_looks(plan) == [None, None, None]
    rc = D.main([str(p), "--data", str(tmp_path / "data"), "--storage", str(tmp_path / "storage"), "--dry-run"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "\n" not in err, err
    assert err.startswith(f"error: {p}: claims.Fig. 3: got '1 check(s), at most 5 pairs'; no look can decide it") and (
        "5 pairs give p ≥ 0.062" in err and "(alpha 0.05 over 2 hypotheses)" in err), err
    assert not (tmp_path / "storage").exists() and not (tmp_path / "data").exists()


def test_the_dry_run_says_when_each_claim_can_first_be_decided_and_what_the_plan_trains_at_least(capsys):
    assert D.main([str(HAND.relative_to(ROOT)), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert ("the first look any data could decide each claim at: Fig. 3: look 2 (10 pairs); "
            "Fig. 4: look 3 (15 pairs); Fig. 5: look 3 (15 pairs)") in out
    assert ("whatever the data, the plan trains at least 70 runs of at most 75: cher 15, her 10, fixed_0 15, "
            "lambda0_10 15, fixed_inf 15 seeds") in out


def test_the_decision_page_says_when_each_claim_can_first_be_decided():
    plan = PF.read_plan(HAND)
    md = T.decision_markdown(plan, {"plan": str(HAND), "plan_sha256": plan.sha256, "looks": []})
    assert ("Looks done: 0 of at most 3. The first look any data could decide each claim at (the exact tests' "
            "smallest p against its family's boundary at α over its hypotheses): Fig. 3: look 2 (10 pairs); "
            "Fig. 4: look 3 (15 pairs); Fig. 5: look 3 (15 pairs).") in md


def _seeds_trained(plan: PF.PlanFile) -> dict[str, int]:
    """Per arm, the seeds the looks train on ``_one_sided`` data, the data that stop every check soonest."""
    runs, looks, most = _one_sided(plan), [], {}
    while True:
        k, per_check, per_arm = L.targets(plan, looks)
        if not per_check:
            return most
        most.update({a: max(most.get(a, 0), n) for a, n in per_arm.items()})
        looks.append({"look": k, "hypotheses": PL.paired_look(plan, looks, k, per_check, runs, adjusted=False)})


@pytest.mark.parametrize("text, want", [
    (HAND.read_text(), {"cher": 15, "her": 10, "fixed_0": 15, "lambda0_10": 15, "fixed_inf": 15}),
    (HAND.read_text().replace("count: 15", "count: 30").replace("pairs_per_look: 5", "pairs_per_look: 10"),
     dict.fromkeys(["cher", "her", "fixed_0", "lambda0_10", "fixed_inf"], 20)),
    (KINDS, None),
])
def test_the_least_seeds_are_what_the_looks_train_on_the_most_one_sided_data(tmp_path, text, want):
    p = tmp_path / "plan.yaml"
    p.write_text(text)
    plan = PF.read_plan(p)
    assert PD.least_seeds(plan) == _seeds_trained(plan)
    if want is not None:
        assert PD.least_seeds(plan) == want



def test_an_open_plans_row_says_what_it_trains_whatever_the_data(tmp_path):
    plan = PF.read_plan(HAND)
    row = T.plans_markdown([L.plan_state(plan, [])], tmp_path).splitlines()[2]
    assert row.endswith("seeds 100–104; whatever the data, the plan trains at least 70 runs of at most 75 |"), row


@pytest.mark.parametrize("path", sorted((ROOT / "reports/plans").glob("*.yaml")), ids=lambda p: p.stem)
def test_every_committed_plan_can_decide_each_of_its_claims(path):
    plan = PF.read_plan(path)
    PS.decidable(plan)  # raises for a paired plan with a claim no look can decide
    assert not plan.paired or None not in PD.deciding_looks(plan)

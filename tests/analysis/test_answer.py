"""analysis.answer: the first screen's words, budgets and rows."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from analysis import answer as A
from analysis import looks as L
from analysis.plan_file import read_plan
from analysis.verdicts import FAILS, HOLDS, OPEN


@pytest.mark.parametrize("verdict,outcomes,pending,words", [
    (HOLDS, ["supported"], [], "**supported**"),
    (FAILS, ["supported", "no large gain"], [], "**a large gain ruled out** (a small one is not)"),
    (FAILS, ["no large gain", "contradicted"], [], "**contradicted**"),
    (FAILS, ["not supported"], [], "**contradicted**"),  # a "≈" pair separated
    (OPEN, ["cannot tell"], ["fig5_spread_fetchreach"], "cannot tell yet (`fig5_spread_fetchreach` takes seeds)"),
    (OPEN, ["cannot tell"], [], "cannot tell"),
])
def test_verdict_words_keep_contradicted_ruled_out_and_cannot_tell_apart(verdict, outcomes, pending, words):
    assert A.verdict_words(verdict, outcomes, pending) == words


def test_a_verdict_no_plan_decided_says_it_is_exploratory():
    assert A.verdict_words(FAILS, ["not supported"], ["b5_fetchreach"], exploratory=True) == \
        "**contradicted** (exploratory: the sweep's seeds; `b5_fetchreach` takes seeds)"
    assert A.verdict_words(HOLDS, ["supported"], [], exploratory=True) == "**supported** (exploratory: the sweep's seeds)"
    assert A.verdict_words(OPEN, ["cannot tell"], [], exploratory=True) == "cannot tell"


def test_the_papers_budget_scales_the_measured_one_by_the_presets():
    # FetchReach: 50 × 50 × 1 worker against 5 × 2 × 1; HandReach: 50 epochs against 10 (same cycles, workers)
    assert A.paper_steps("FetchReach-v4", 1000) == 250_000
    assert A.paper_steps("HandReach-v3", 1_000_000) == 5_000_000
    assert A.budget_cell("FetchReach-v4", 1000) == "1,000 env steps (0.4% of the paper's 250,000)"
    assert A.budget_cell("FetchReach-v4", None) == "—"


def test_the_short_answer_groups_claims_by_verdict():
    rows = [A.Row("Fig. 3: CHER > HER", "HandReach-v3", "", "**supported**", "", "", ""),
            A.Row("Fig. 4: λ0", "FetchReach-v4", "", "**contradicted**", "", "", ""),
            A.Row("B5: alike", "FetchReach-v4", "", "**contradicted**", "", "", ""),
            A.Row("Fig. 5: spread", "FetchReach-v4", "", "cannot tell yet (`p` takes seeds)", "", "", "")]
    assert A.short_answer(rows) == ("**In short:** supported: Fig. 3 (HandReach); contradicted: Fig. 4 (FetchReach), "
                                    "B5 (FetchReach); cannot tell yet: Fig. 5 (FetchReach).")
    md = A.markdown(rows).splitlines()
    assert md[0].startswith("**In short:**") and md[2].startswith("| claim | env, budget | verdict |")
    assert len(md) == 4 + len(rows)


def test_a_fresh_seed_row_keeps_its_tag_inside_the_parenthesis_of_the_short_answer():
    """"Fig. 4, fresh seeds (HandReach), Fig. 5, fresh seeds (HandReach)" read as four items; the tag goes
    beside the env, so the commas between labels are the list's own."""
    rows = [A.Row("Fig. 4, fresh seeds: λ0", "HandReach-v3", "", "open after look 1 (`p` takes seeds)", "", (), "",
                  tag="fresh seeds"),
            A.Row("Fig. 5, fresh seeds: fixed λ", "HandReach-v3", "", "open after look 1 (`p` takes seeds)", "", (), "",
                  tag="fresh seeds"),
            A.Row("Fig. 2a: CHER > HER", "FetchReach-v4", "", "cannot tell (exploratory)", "", (), "")]
    assert rows[0].name == "Fig. 4"
    assert A.short_answer(rows) == ("**In short:** open after look 1: Fig. 4 (HandReach, fresh seeds), "
                                    "Fig. 5 (HandReach, fresh seeds); cannot tell: Fig. 2a (FetchReach, exploratory).")


def _state(x: str, outcome: str, measure: str = "auc") -> "A.CheckState":
    from analysis.plan_file import PlanCheck
    return A.CheckState(PlanCheck(x, "authors", "≈", 20, 2, name=f"{x}_vs_authors"), measure, 2, "separated", 2,
                        outcome)


def test_a_plan_deciding_one_claim_check_through_several_says_which_went_which_way():
    by_check = {"paper ≈ authors": [_state("paper", "contradicted")],
                "rbf ≈ authors": [_state("rbf", "cannot tell")],
                "no_quirk ≈ authors": [_state("no_quirk", "supported")],
                "relabel_all ≈ authors": [_state("relabel_all", "contradicted")],
                # measures that disagree: listed under each
                "per_call ≈ authors": [_state("per_call", "supported"), _state("per_call", "cannot tell", "final")]}
    assert A.outcome_summary(by_check) == ("contradicted: paper, relabel_all; supported: no_quirk, per_call; "
                                           "cannot tell: rbf, per_call")


def test_a_look_under_way_counts_only_the_runs_it_adds(tmp_path):
    """The committed handreach_ablations runs of look 1 (seeds 100–104 of five arms), with look 1 recorded:
    look 2 adds seeds 105–109 of each arm, so its progress counts 25 runs, none committed, not the 50 runs
    it will test (look 1's 25 among them, which the old count reported as "25 of its 50"). Before look 1
    is recorded, look 1 is the one under way, and all 25 of its runs are committed."""
    root = Path(__file__).resolve().parents[2]
    plan = read_plan(root / "reports/plans/handreach_ablations.yaml")
    data = tmp_path / "data"  # look 1's runs only: later looks' commits leave this test as it is
    shutil.copytree(root / "reports/data/handreach_ablations/look1", data / "handreach_ablations/look1")
    look1 = json.loads((root / "reports/data/handreach_ablations/looks.json").read_text())["looks"][:1]
    assert A.look_progress(L.plan_state(plan, look1), data) == "look 2 under way: 0 of its 25 runs committed"
    assert A.look_progress(L.plan_state(plan, []), data) == "look 1 under way: 25 of its 25 runs committed"
    waits = A.claim_waits(L.plan_state(plan, look1), data)
    assert list(waits) == ["Fig. 3", "Fig. 4", "Fig. 5"]
    assert waits["Fig. 3"].startswith("tested at it once cher 105–109, her 105–109 are in (≈ ")
    assert waits["Fig. 4"].startswith("tested at it once cher 105–109, fixed_0 105–109, lambda0_10 105–109 are in")
    assert waits["Fig. 5"].startswith("tested at it once cher 105–109, fixed_0 105–109, fixed_inf 105–109 are in")
    assert A.claim_waits(L.plan_state(plan, []), data) == dict.fromkeys(
        ["Fig. 3", "Fig. 4", "Fig. 5"], "its runs for it are all committed: the next `decide` tests it")


def test_an_unbounded_paired_ci_is_said_not_printed_as_the_whole_range():
    """At look 1 of handreach_ablations (5 pairs, O'Brien–Fleming's strict first bound) every repeated CI
    is [−1, 1]: the README says there is no CI yet rather than print a range a reader takes for a bug."""
    early = [A.Effect("cher − her", "AUC", 0.049, -1.0, 1.0, "plan p, look 1"),
             A.Effect("cher − her", "final", 0.058, -1.0, 1.0, "plan p, look 1")]
    later = A.Effect("cher − fixed_0", "AUC", 0.098, 0.030, 0.180)
    assert A.effect_text([*early, later]) == ("cher − her: AUC +0.049, final +0.058 (no CI yet: too few pairs to "
                                              "bound it); cher − fixed_0: AUC +0.098 [+0.030, +0.180]")
    assert A.Effect("cher − her", "final", 0.2, -1.0, 0.4).text() == "final +0.200 [-1.000, +0.400]"


def test_an_unbounded_ci_is_a_point_alone_in_the_forest_plots(tmp_path):
    """Drawn from −1 to 1, look 1's CIs set the overview's axis for every claim and squeezed the decided
    effects (±0.3) into its middle; an unbounded one is its point alone, labelled "no CI yet"."""
    import matplotlib.image as mpimg

    from analysis import plots

    unbounded = A.Effect("cher − her", "AUC", 0.049, -1.0, 1.0, outcome="open")
    group, label, est, lo, hi, _, outcome = A.forest_line("Fig. 3", unbounded)
    assert label == "cher − her, AUC (no CI yet)" and est == 0.049 and np.isnan(lo) and np.isnan(hi)
    bounded = A.Effect("cher − fixed_0", "AUC", 0.098, 0.030, 0.180, outcome="supported")
    assert A.forest_line("Fig. 4", bounded) == ("Fig. 4", "cher − fixed_0, AUC", 0.098, 0.030, 0.180, False,
                                                "supported")
    out = plots.plot_effects([A.forest_line("Fig. 3", unbounded), A.forest_line("Fig. 4", bounded)],
                             tmp_path / "f.png")
    assert mpimg.imread(out).shape[0] > 0

"""Plan files as analysis.looks reads them: the paired format (pairing: seed, checks by name, claims with
rules) and the bounds every plan file is read under (bytes, YAML values and depth, seed count and range)."""

from __future__ import annotations

from pathlib import Path

import pytest

from analysis import plan_file as PF
from analysis import looks as L
from analysis.verdicts import FAILS, HOLDS, OPEN, Rule, evaluate

ROOT = Path(__file__).resolve().parents[2]
PAIRED = """name: p
pairing: seed
alpha: 0.05
measures: [auc, final]
seeds: {start: 100, count: 10}
arms:
  a: {spec: search_spaces/fetchreach_cher.yaml}
  b: {spec: search_spaces/fetchreach_her.yaml}
  c: {spec: search_spaces/fetchreach_cher_lambda0_10.yaml}
checks:
  a_vs_b: {x: a, y: b, expect: ">", pairs_per_look: 5, max_looks: 2}
  c_vs_a: {x: c, y: a, expect: "≤", margin: {auc: 0.05, final: 0.1}, pairs_per_look: 5, max_looks: 2}
claims:
  Fig. 3: {text: "a > b", rule: a_vs_b}
  Fig. 4: {text: "c no better", rule: {all: [a_vs_b, c_vs_a]}}
"""


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "p.yaml"
    p.write_text(text)
    return p


def test_the_committed_paired_plan_reads_one_family_per_claim():
    plan = PF.read_plan(ROOT / "reports/plans/handreach_ablations.yaml")
    assert plan.paired and [f.figure for f in plan.the_claims()] == ["Fig. 3", "Fig. 4", "Fig. 5"]
    assert plan.seeds == tuple(range(100, 115)) and {a.name for a in plan.arms} == {
        "cher", "her", "fixed_0", "lambda0_10", "fixed_inf"}
    hyps, fams = plan.hypotheses(), plan.families()
    assert len(hyps) == len(fams) == 2 * (1 + 2 + 3)
    # cher > fixed_0 is one check, tested in Fig. 4's family and in Fig. 5's
    i = next(j for j, c in enumerate(plan.checks) if c.name == "cher_vs_fixed_0")
    assert sorted({f for (c, _), f in zip(hyps, fams) if c == i}) == [1, 2]
    le = next(c for c in plan.checks if c.expect == "≤")
    assert le.margin_of("auc") == 0.05 and le.margin_of("final") == 0.10
    assert plan.the_claims()[2].rule == Rule("all", (4, Rule("any", (1, 3))))


def test_an_unpaired_plan_is_one_claim_and_one_family():
    plan = PF.read_plan(ROOT / "reports/plans/fig5_fetchreach.yaml")
    assert not plan.paired and plan.families() == [0, 0, 0, 0]
    assert plan.hypotheses() == [(0, "auc"), (0, "final"), (1, "auc"), (1, "final")]
    [claim] = plan.the_claims()
    assert claim.figure == "Fig. 5" and claim.rule == Rule("any", (0, 1))


def test_a_rule_is_three_valued_as_the_claims_table_combines():
    r = Rule("all", (0, Rule("any", (1, 2))))
    assert evaluate(r, {0: HOLDS, 1: FAILS, 2: HOLDS}) == HOLDS
    assert evaluate(r, {0: HOLDS, 1: FAILS, 2: FAILS}) == FAILS
    assert evaluate(r, {0: OPEN, 1: HOLDS, 2: FAILS}) == OPEN
    assert evaluate(r, {0: FAILS, 1: OPEN, 2: OPEN}) == FAILS


def test_a_spread_check_names_its_arms_and_an_equivalence_its_margin(tmp_path):
    text = PAIRED.replace('x: a, y: b, expect: ">"', 'arms: [a, b, c], expect: "spread"').replace(
        'expect: "≤"', 'expect: "≈"')
    plan = PF.read_plan(_write(tmp_path, text))
    spread, eq = plan.checks
    assert spread.spread and spread.uses() == ("a", "b", "c") and spread.label() == "spread over a, b, c"
    assert eq.expect == "≈" and eq.uses() == ("c", "a") and eq.margin_of("final") == 0.1
    assert plan.first_look() == {"a": (100, 101, 102, 103, 104), "b": (100, 101, 102, 103, 104),
                                 "c": (100, 101, 102, 103, 104)}


def test_a_plan_with_no_look_is_open_on_every_claim(tmp_path):
    state = L.plan_state(PF.read_plan(_write(tmp_path, PAIRED)), [])
    assert state.claim_verdicts() == [("Fig. 3", "open"), ("Fig. 4", "open")] and state.verdict() == "open"
    assert {c.family for c in state.checks} == {"Fig. 3", "Fig. 4"} and len(state.checks) == 6


@pytest.mark.parametrize("old, new, key, allowed", [
    ('margin: {auc: 0.05, final: 0.1}, ', "", "checks.c_vs_a.margin", "per measure"),
    ('margin: {auc: 0.05, final: 0.1}', "margin: {auc: 0.05}", "checks.c_vs_a.margin", "per measure"),
    ('margin: {auc: 0.05, final: 0.1}', "margin: {auc: 0.05, final: 1.5}", "checks.c_vs_a.margin", "(0, 1)"),
    ('expect: ">", pairs', 'expect: ">", margin: {auc: 0.1, final: 0.1}, pairs', "checks.a_vs_b.margin",
     'only on a "≤" or "≈" check'),
    ('expect: ">"', 'expect: "≥"', "checks.a_vs_b.expect", ">, ≤, ≈, ≠, spread"),
    ('expect: ">"', 'expect: "≈"', "checks.a_vs_b.margin", '"≈" is supported only within it'),
    ('x: a, y: b, expect: ">"', 'x: a, y: b, expect: "spread"', "checks.a_vs_b.x", "none on a spread check"),
    ('x: a, y: b, expect: ">"', 'arms: [a, b], expect: "spread"', "checks.a_vs_b.arms", "3 or more distinct arms"),
    ('x: a, y: b, expect: ">"', 'arms: [a, b, d], expect: "spread"', "checks.a_vs_b.arms[2]", "allowed: an arm"),
    ('x: a, y: b, expect: ">"', 'x: a, y: b, arms: [a, b, c], expect: ">"', "checks.a_vs_b.arms",
     "only on a spread check"),
    ('x: a, y: b, expect: ">"', 'x: a, expect: ">"', "checks.a_vs_b.y", "allowed: an arm"),
    ("rule: a_vs_b}", "rule: a_vs_c}", "claims.Fig. 3.rule", "did you mean"),
    ("rule: {all: [a_vs_b, c_vs_a]}", "rule: {every: [a_vs_b, c_vs_a]}", "claims.Fig. 4.rule", "{all: [...]}"),
    ("rule: {all: [a_vs_b, c_vs_a]}", "rule: a_vs_b", "checks.c_vs_a", "a claim's rule names"),
    ("pairing: seed", "pairing: none", "pairing", "allowed: seed"),
    ("pairs_per_look: 5, max_looks: 2}\n  c", "pairs_per_look: 6, max_looks: 2}\n  c", "checks.a_vs_b.max_looks",
     "≤ the 10 seeds"),
    ("claims:", "claim: Fig. 3\nclaims:", "claim", "unknown key (did you mean 'claims'?)"),
])
def test_a_paired_plan_mistake_is_one_line(tmp_path, old, new, key, allowed):
    assert old in PAIRED
    with pytest.raises(PF.PlanError) as e:
        PF.read_plan(_write(tmp_path, PAIRED.replace(old, new, 1)))
    msg = str(e.value)
    assert "\n" not in msg and f"{key}: got" in msg and allowed in msg, msg


@pytest.mark.parametrize("text, says", [
    # billion laughs: nine levels of ten aliases, 10^9 values once expanded
    ("a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join(['*' + chr(97 + i)] * 10)}]\n" for i in range(8))
     + "name: *i\n", "values with its YAML aliases expanded"),
    ("name: " + "[" * 20_000 + "]" * 20_000 + "\n", "levels"),
    (PAIRED.replace("count: 10", "count: 100000000"), "seeds.count: got 100000000; allowed: at most 10,000 seeds"),
    (PAIRED.replace("start: 100", f"start: {2**70}"), "seeds.start"),
    (PAIRED.replace("seeds: {start: 100, count: 10}", f"seeds: [1, {2**40}]"), "seeds: got"),
    ("name: p\n#" + "x" * (PF.MAX_PLAN_BYTES + 1) + "\n", f"at most {PF.MAX_PLAN_BYTES:,} bytes"),
])
def test_a_plan_file_is_bounded_before_it_is_built(tmp_path, text, says):
    with pytest.raises(PF.PlanError) as e:  # today's bomb grows to GBs: pytest's timeout ends such a run
        PF.read_plan(_write(tmp_path, text))
    assert says in str(e.value) and "\n" not in str(e.value), str(e.value)


@pytest.mark.parametrize("case, says", [
    ("missing", "no such file"),
    ("folder", "cannot read it: Is a directory"),
    ("bad-yaml", "not valid YAML (line 2)"),
    ("not-utf8", "not UTF-8 text"),
    ("too-big", f"too big; allowed: a plan file of at most {PF.MAX_PLAN_BYTES:,} bytes"),
])
def test_a_mistake_of_the_whole_file_names_the_file_once(tmp_path, case, says):
    """No key names a file that cannot be read, so the line is "<file>: <why>", the path said once."""
    p = tmp_path / "p.yaml"
    if case == "folder":
        p.mkdir()
    elif case == "bad-yaml":
        p.write_text("name: p\n`x\n")
    elif case == "not-utf8":
        p.write_bytes(b"name: \xff\xfe\n")
    elif case == "too-big":
        p.write_text("#" + "x" * PF.MAX_PLAN_BYTES + "\n")
    with pytest.raises(PF.PlanError) as e:
        PF.read_plan(p)
    assert str(e.value) == f"{p}: {says}"

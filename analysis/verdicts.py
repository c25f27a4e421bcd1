"""The rules of a verdict, in one place: the thresholds (α, Vargha–Delaney's "large"), every outcome's
words, a check's outcome as a truth value, and the three-valued logic that combines checks into a
claim's verdict. Read by ``analysis.claims`` (fixed-seed sweeps), ``analysis.sequential`` and
``analysis.looks`` (plans in looks), so a claim means the same wherever it is decided."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal, Mapping, Sequence

import numpy as np

# Vargha and Delaney's "large" effect on P(X > Y): a check whose CI stays below it (on the side it
# expects) rules a large effect out.
LARGE = 0.71
ALPHA = 0.05  # a claim's family-wise level, where a plan does not set its own

HOLDS, FAILS, OPEN = "supported", "not supported", "cannot tell at this budget"
# Outcomes that count against a claim: a separation the wrong way, a separation where "alike" was
# expected, or a ">" whose CI rules out a large gain.
FAILED = frozenset({"contradicted", "not supported", "no large gain"})


def truth(result: str) -> str:
    """A check's outcome (``analysis.claims.outcome``'s words) as HOLDS / FAILS / OPEN."""
    if result == "supported":
        return HOLDS
    return FAILS if result in FAILED else OPEN


NO_LARGE_GAIN = "no large gain"
# a claim's verdict against it, in words (``said``)
CONTRADICTED, LARGE_GAIN_RULED_OUT = "contradicted", "a large gain ruled out (a small one is not)"


def said(verdict: str, outcomes: Sequence[str]) -> str:
    """A claim's verdict in a reader's words, the same on the first screen, in the claims table and in a
    plan's decision.md: "supported"; for a verdict against the claim, "contradicted" where a part was
    separated the wrong way (or a "≈" pair separated), else "a large gain ruled out (a small one is not)"
    (only "no large gain" outcomes: the seeds rule out a large gain, not a small one, and nothing was
    contradicted); an open one as it is. ``outcomes``: the outcomes (``analysis.claims.outcome``'s words)
    the verdict was combined from."""
    if verdict != FAILS:
        return verdict
    failing = [o for o in outcomes if truth(o) == FAILS]
    return LARGE_GAIN_RULED_OUT if failing and all(o == NO_LARGE_GAIN for o in failing) else CONTRADICTED


def combine(op: str, values: Sequence[str]) -> str:
    """Three-valued AND / OR over HOLDS / FAILS / OPEN (Kleene): "all" holds when every value holds and fails
    when one fails; "any" holds when one holds and fails when every one fails; otherwise open."""
    if not values:
        return OPEN
    if op == "all":
        return HOLDS if all(v == HOLDS for v in values) else FAILS if FAILS in values else OPEN
    if op == "any":
        return HOLDS if HOLDS in values else FAILS if all(v == FAILS for v in values) else OPEN
    raise ValueError(op)


@dataclass(frozen=True)
class Rule:
    """How a claim's checks combine: ``op`` over parts, each the index of a check or a nested rule
    (three-valued, by ``combine``). ``analysis.claims`` states the paper's claims with it, and a plan
    file's ``claims:`` are read into it (``analysis.looks``), so both combine through ``evaluate``."""

    op: Literal["all", "any"]
    parts: tuple["int | Rule", ...]


def All(*parts: "int | Rule") -> Rule:
    return Rule("all", parts)


def Any_(*parts: "int | Rule") -> Rule:
    return Rule("any", parts)


def evaluate(rule: "Rule | int", per_check: Mapping[int, str]) -> str:
    """The rule's value from each check's HOLDS / FAILS / OPEN (a check on several measures or pairs
    holds only on all of them: the caller combines those with ``combine("all", …)`` first)."""
    if isinstance(rule, int):
        return per_check[rule]
    return combine(rule.op, [evaluate(p, per_check) for p in rule.parts])


def rule_checks(rule: "Rule | int") -> list[int]:
    """The check indices a rule names, in first-appearance order."""
    if isinstance(rule, int):
        return [rule]
    out: list[int] = []
    for p in rule.parts:
        out += [i for i in rule_checks(p) if i not in out]
    return out


def large_effect_ruled_out(expect: str, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Whether the interval [lo, hi] of P(X > Y) rules out a large effect on the side the check expects:
    ">"/"≤": hi < LARGE; "≈": within (1 − LARGE, LARGE). Vectorised over lo, hi."""
    if expect in (">", "≤"):
        return np.asarray(hi) < LARGE
    if expect == "≈":
        return (np.asarray(lo) > 1 - LARGE) & (np.asarray(hi) < LARGE)
    raise ValueError(f"expect must be one of >, ≈, ≤: {expect!r}")


def check_outcome(expect: str, separated: bool, better: bool, ruled_out: bool) -> str:
    """A check's outcome in words, from its test: ``separated`` (either way), ``better`` (X's side:
    P(X > Y) > ½), and whether its CI rules a large effect out (``large_effect_ruled_out``).

    ">": *supported* / *contradicted* when separated with X / Y better, else *no large gain* when a large
    gain is ruled out; "≈": *not supported* when separated, else *supported* when a large effect either
    way is ruled out; "≤": *contradicted* when separated with X better, else *supported* when X cannot be
    much better. Otherwise *cannot tell*."""
    if expect == ">":
        if separated:
            return "supported" if better else "contradicted"
        return NO_LARGE_GAIN if ruled_out else "cannot tell"
    if expect == "≈":
        if separated:
            return "not supported"
        return "supported" if ruled_out else "cannot tell"
    if expect == "≤":
        if separated:
            return "contradicted" if better else "supported"
        return "supported" if ruled_out else "cannot tell"
    raise ValueError(expect)


def outcome(expect: str, rec: dict[str, Any]) -> str:
    """A plan's hypothesis record's outcome (``check_outcome``, from its stop reason and the side P(X > Y)
    is on); "open" while it still takes seeds. A paired record (``diff``: the median X − Y) reads by
    ``paired_outcome``."""
    if "diff" in rec:
        return paired_outcome(expect, rec)
    better = rec.get("p_improve", 0.5) > 0.5
    if rec["stop"] in ("separated", "large effect ruled out"):
        return check_outcome(expect, rec["stop"] == "separated", better, rec["stop"] == "large effect ruled out")
    return "cannot tell" if rec["stop"] == "last look" else "open"


def paired_outcome(expect: str, rec: dict[str, Any]) -> str:
    """A paired record's outcome (the plan's words: ``reports/plans/handreach_ablations.yaml``).
    ">": supported / contradicted when separated with X / Y better; "≠" and "spread": supported when
    separated; "≤": supported when its margin test rejected on the low side (X − Y under the margin),
    contradicted when the repeated CI of X − Y lies above 0 ("x better") or its margin test rejected on the
    high side; "≈": supported when both one-sided tests cleared the margins (its z on the low side),
    contradicted when X − Y lies beyond one of them (the high side); otherwise "cannot tell" at the last
    look, "open" before it."""
    if rec["stop"] == "separated":
        if expect in ("≠", "spread"):
            return "supported"
        # the side is the test's own (z > 0: X beats Y; a "≤" check's z is of X − Y − margin, a "≈" one's
        # the worse of its two margin tests)
        if expect == ">":
            return "supported" if rec["z"] > 0 else "contradicted"
        return "supported" if rec["z"] < 0 else "contradicted"
    if rec["stop"] == "x better":
        return "contradicted"
    return "cannot tell" if rec["stop"] == "last look" else "open"

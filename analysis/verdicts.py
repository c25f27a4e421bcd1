"""A check's outcome as a truth value, and the three-valued logic that combines checks into a claim's
verdict. Read by ``analysis.claims`` (fixed-seed sweeps) and ``analysis.looks`` (plans in looks), so a
claim means the same wherever it is decided."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Mapping, Sequence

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


def said(verdict: str, outcomes: Sequence[str]) -> str:
    """A verdict as a reader should get it: a "not supported" that only "no large gain" outcomes make says
    so (the seeds rule out a large gain, not a small one; no check was contradicted). ``outcomes``: the
    outcomes (``analysis.claims.outcome``'s words) the verdict was combined from."""
    failing = [o for o in outcomes if truth(o) == FAILS]
    if verdict == FAILS and failing and all(o == NO_LARGE_GAIN for o in failing):
        return f"{FAILS}: a large gain is ruled out, a small one is not"
    return verdict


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

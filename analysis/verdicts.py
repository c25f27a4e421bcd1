"""A check's outcome as a truth value, and the three-valued logic that combines checks into a claim's
verdict. Read by ``analysis.claims`` (fixed-seed sweeps) and ``analysis.looks`` (plans in looks), so a
claim means the same wherever it is decided."""

from __future__ import annotations

from typing import Sequence

HOLDS, FAILS, OPEN = "supported", "not supported", "cannot tell at this budget"
# Outcomes that count against a claim: a separation the wrong way, a separation where "alike" was
# expected, or a ">" whose CI rules out a large gain.
FAILED = frozenset({"contradicted", "not supported", "no large gain"})


def truth(result: str) -> str:
    """A check's outcome (``analysis.claims.outcome``'s words) as HOLDS / FAILS / OPEN."""
    if result == "supported":
        return HOLDS
    return FAILS if result in FAILED else OPEN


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

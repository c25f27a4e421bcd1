"""analysis.verdicts: the thresholds, every outcome's words, and the three-valued logic of a claim."""

from __future__ import annotations

import numpy as np
import pytest

from analysis import verdicts as V


@pytest.mark.parametrize("expect, separated, better, ruled_out, words", [
    (">", True, True, False, "supported"),
    (">", True, False, False, "contradicted"),
    (">", False, True, True, "no large gain"),
    (">", False, True, False, "cannot tell"),
    ("≈", True, True, False, "not supported"),
    ("≈", False, False, True, "supported"),
    ("≈", False, False, False, "cannot tell"),
    ("≤", True, True, False, "contradicted"),
    ("≤", True, False, False, "supported"),
    ("≤", False, True, True, "supported"),
    ("≤", False, True, False, "cannot tell"),
])
def test_a_checks_outcome_in_words(expect, separated, better, ruled_out, words):
    assert V.check_outcome(expect, separated, better, ruled_out) == words


def test_an_unknown_expectation_is_a_bug_not_an_outcome():
    with pytest.raises(ValueError):
        V.check_outcome("<", False, False, False)


def test_large_is_vargha_delaneys_and_strict():
    lo, hi = np.array([0.2, 0.29, 0.3]), np.array([V.LARGE - 1e-9, V.LARGE, 0.7])
    assert V.large_effect_ruled_out(">", lo, hi).tolist() == [True, False, True]
    assert V.large_effect_ruled_out("≈", lo, hi).tolist() == [False, False, True]  # 0.29 = 1 − LARGE: not inside
    assert V.LARGE == 0.71 and V.ALPHA == 0.05


@pytest.mark.parametrize("rec, words", [
    ({"stop": "separated", "p_improve": 0.8}, "supported"),
    ({"stop": "separated", "p_improve": 0.2}, "contradicted"),
    ({"stop": "large effect ruled out", "p_improve": 0.55}, "no large gain"),
    ({"stop": "last look", "p_improve": 0.6}, "cannot tell"),
    ({"stop": "open"}, "open"),
])
def test_a_plans_record_reads_in_the_same_words_as_a_sweeps_check(rec, words):
    assert V.outcome(">", rec) == words


@pytest.mark.parametrize("expect, rec, words", [
    (">", {"stop": "separated", "z": 2.5, "diff": 0.1}, "supported"),
    (">", {"stop": "separated", "z": -2.5, "diff": -0.1}, "contradicted"),
    ("≤", {"stop": "separated", "z": -2.5, "diff": 0.0}, "supported"),
    ("≤", {"stop": "x better", "z": 0.5, "diff": 0.2}, "contradicted"),
    ("≠", {"stop": "separated", "z": -3.0, "diff": -0.2}, "supported"),
    ("≠", {"stop": "last look", "z": 0.1, "diff": 0.0}, "cannot tell"),
])
def test_a_paired_record_reads_by_the_side_of_its_test(expect, rec, words):
    assert V.outcome(expect, rec) == words


def test_three_valued_logic_combines_checks_as_kleene():
    H, F, U = V.HOLDS, V.FAILS, V.OPEN
    assert V.combine("all", [H, H]) == H and V.combine("all", [H, U]) == U and V.combine("all", [U, F]) == F
    assert V.combine("any", [F, H]) == H and V.combine("any", [F, U]) == U and V.combine("any", [F, F]) == F
    assert V.combine("all", []) == U
    rule = V.All(0, V.Any_(1, 2))
    assert V.rule_checks(rule) == [0, 1, 2]
    assert V.evaluate(rule, {0: H, 1: F, 2: H}) == H and V.evaluate(rule, {0: H, 1: F, 2: F}) == F


def test_a_verdict_against_a_claim_says_why_in_the_same_words_everywhere():
    """The first screen, the claims table and decision.md all word a verdict through ``said``: one made only
    of "no large gain" rules out a large gain, not a small one; any part separated the wrong way (or a "≈"
    pair separated, "not supported") contradicts the claim. They once said "contradicted" on the first
    screen and "not supported" below it, for the same claim."""
    assert V.said(V.FAILS, ["no large gain", "supported"]) == "a large gain ruled out (a small one is not)"
    assert V.said(V.FAILS, ["no large gain", "contradicted"]) == "contradicted"
    assert V.said(V.FAILS, ["not supported", "supported"]) == "contradicted"  # a "≈" pair separated
    assert V.said(V.HOLDS, ["supported"]) == "supported" and V.said(V.OPEN, ["cannot tell"]) == V.OPEN
    assert V.truth("no large gain") == V.FAILS and V.truth("cannot tell") == V.OPEN

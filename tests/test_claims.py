"""analysis.claims: the outcome and verdict rules on hand-made tests, and whole claims decided on
synthetic sweeps whose answer is known (CHER faster than HER, HEREBP like HER, DDPG flat)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from analysis import claims as C
from analysis.load import AnalysisError
from analysis.stats import PairTest
from analysis.synthetic import TrialSpec, make_sweep


def t(p: float, lo: float, hi: float, separated: bool) -> PairTest:
    return PairTest("X", "Y", 10, 10, p, lo, hi, 0.01 if separated else 0.5, "exact", 0.01 if separated else 0.5,
                    separated, "")


@pytest.mark.parametrize("expect, test, want", [
    (">", t(0.9, 0.75, 1.0, True), "supported"),
    (">", t(0.1, 0.0, 0.25, True), "contradicted"),
    (">", t(0.5, 0.3, 0.68, False), "not supported"),   # rules out a large gain
    (">", t(0.6, 0.3, 0.9, False), "cannot tell"),
    ("≈", t(0.5, 0.35, 0.65, False), "supported"),
    ("≈", t(0.5, 0.2, 0.8, False), "cannot tell"),
    ("≈", t(0.9, 0.75, 1.0, True), "not supported"),
    ("≤", t(0.9, 0.75, 1.0, True), "contradicted"),
    ("≤", t(0.3, 0.1, 0.5, False), "supported"),
    ("≤", t(0.6, 0.3, 0.9, False), "cannot tell"),
])
def test_outcome_rules(expect, test, want):
    assert C.outcome(expect, test) == want


def test_verdict_rules():
    assert C.verdict(["supported", "supported"], "all") == "supported"
    assert C.verdict(["supported", "cannot tell"], "all") == "cannot tell at this budget"
    assert C.verdict(["supported", "not supported"], "all") == "not supported"
    assert C.verdict(["cannot tell", "supported"], "any") == "supported"
    assert C.verdict(["supported", "contradicted"], "any") == "cannot tell at this budget"
    assert C.verdict(["not supported", "contradicted"], "any") == "not supported"
    assert C.verdict([], "all") == "cannot tell at this budget"


MID = {"cher": 3.0, "her": 5.0, "herebp": 5.0, "ddpg": math.inf}


def known(slow_cher: bool = False):
    def curve(cfg, seed, epoch):
        mid = MID[cfg["method"]] + (4.0 if slow_cher and cfg["method"] == "cher" else 0.0)
        rng = np.random.default_rng([seed, epoch, sorted(MID).index(cfg["method"])])
        v = 0.0 if math.isinf(mid) else 1 / (1 + math.exp(-(epoch - mid)))
        return float(np.clip(v + rng.normal(0, 0.03), 0, 1))
    return curve


def fig2a(tmp_path, slow_cher=False):
    # 40 seeds: "alike" needs the CI of P(X > Y) inside (0.29, 0.71), about ±0.18 wide at 20 seeds
    trials = [TrialSpec(method=m, seeds=(s,)) for m in MID for s in range(40)]
    make_sweep(tmp_path / "data", "fetchreach", trials, epochs=10, curve=known(slow_cher))
    return C.decide_all([tmp_path / "data"], reps=500)


def test_a_known_answer_is_found(tmp_path):
    by = {d.claim.figure: d for d in fig2a(tmp_path)}
    d = by["Fig. 2a"]
    assert d.verdict == "supported", C.markdown([d])
    assert {o.measure for o in d.outcomes} == {"AUC"}  # speed: both end at 1.0 here, so final cannot show it
    auc = {(o.x, o.y): o.result for o in d.outcomes if o.measure == "AUC"}
    assert auc == {("CHER", "HER"): "supported", ("HEREBP", "HER"): "supported", ("HER", "DDPG"): "supported"}
    # The sweeps that are not in the data are said to be so, with the claim's reason.
    assert by["Fig. 3"].verdict == "cannot tell at this budget" and by["Fig. 3"].why.startswith("not run: " + C.HAND)
    assert by["Fig. 4"].why == "not run: no data"


def test_a_wrong_claim_is_not_supported(tmp_path):
    d = fig2a(tmp_path, slow_cher=True)[0]
    auc = {(o.x, o.y): o.result for o in d.outcomes if o.measure == "AUC"}
    assert auc[("CHER", "HER")] == "contradicted" and d.verdict == "not supported"


def test_markdown_splices_between_the_markers_only(tmp_path):
    text = f"# head\n\n{C.BEGIN}\nold\n{C.END}\n\ntail\n"
    out = C.splice(text, "| new |\n")
    assert out == f"# head\n\n{C.BEGIN}\n| new |\n{C.END}\n\ntail\n"
    with pytest.raises(AnalysisError):
        C.splice("no markers", "x")


def test_a_pick_that_matches_nothing_is_a_clear_error(tmp_path):
    make_sweep(tmp_path / "data", "fetchreach", [TrialSpec(method="her", seeds=(s,)) for s in range(3)],
               epochs=4, curve=known())
    with pytest.raises(AnalysisError, match="a check picks 0 X and 1 Y"):
        C.decide_all([tmp_path / "data"], reps=100)

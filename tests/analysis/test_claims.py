"""analysis.claims: the outcome and verdict rules on hand-made tests, and whole claims decided on
synthetic sweeps whose answer is known (CHER faster than HER, HEREBP like HER, DDPG flat)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from analysis import claims as C
from analysis.load import AnalysisError, load_sweeps
from analysis.stats import PairTest
from analysis.synthetic import TrialSpec, make_sweep


def t(p: float, lo: float, hi: float, separated: bool) -> PairTest:
    return PairTest("X", "Y", 10, 10, p, lo, hi, 0.01 if separated else 0.5, "exact", 0.01 if separated else 0.5,
                    separated)


@pytest.mark.parametrize("expect, test, want", [
    (">", t(0.9, 0.75, 1.0, True), "supported"),
    (">", t(0.1, 0.0, 0.25, True), "contradicted"),
    (">", t(0.5, 0.3, 0.68, False), "no large gain"),   # rules out a large gain, not a small one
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


def test_an_outcome_within_its_monte_carlo_error_of_a_line_is_borderline():
    near = PairTest("X", "Y", 10, 10, 0.43, 0.19, 0.705, 0.5, "exact", 1.0, False, 0.0025, 0.0025, 0.0)
    assert C.outcome(">", near) == "borderline (no large gain / cannot tell)"
    clear = PairTest("X", "Y", 10, 10, 0.43, 0.19, 0.69, 0.5, "exact", 1.0, False, 0.0025, 0.0025, 0.0)
    assert C.outcome(">", clear) == "no large gain"
    # the Holm p's own Monte-Carlo error (a permutation p) counts too
    p_near = PairTest("X", "Y", 20, 20, 0.8, 0.6, 0.9, 0.02, "permutation (Monte Carlo)", 0.049, True,
                      0.001, 0.001, 0.001)
    assert C.outcome(">", p_near) == "borderline (supported / cannot tell)"


def test_three_valued_combination():
    H, F, U = C.HOLDS, C.FAILS, C.OPEN
    assert C.combine("all", [H, H]) == H and C.combine("all", [H, U]) == U and C.combine("all", [U, F]) == F
    assert C.combine("any", [U, H]) == H and C.combine("any", [F, U]) == U and C.combine("any", [F, F]) == F
    assert C.combine("all", []) == U


def test_fig5s_rule_is_the_spread_and_some_curriculum_check():
    fig5 = next(c for c in C.CLAIMS if c.figure == "Fig. 5")
    assert C.rule_text(fig5) == "all of (spread, any of (check 2 (>), check 3 (>), check 4 (>), check 5 (>), check 6 (>)))"

    def outs(spread: str, checks: list[str]):
        return [C.Outcome(fig5, "AUC", "", "", "spread", spread, "", 0)] + [
            C.Outcome(fig5, "AUC", "", "", ">", r, "", i + 1) for i, r in enumerate(checks)]

    # a spread alone no longer carries the claim (it did under "any")
    assert C.verdict(fig5, outs("supported", ["cannot tell"] * 5)) == C.OPEN
    assert C.verdict(fig5, outs("supported", ["cannot tell"] * 4 + ["supported"])) == C.HOLDS
    assert C.verdict(fig5, outs("cannot tell", ["no large gain", "contradicted"] * 2 + ["no large gain"])) == C.FAILS
    assert C.verdict(fig5, outs("supported", ["borderline (no large gain / cannot tell)"] + ["no large gain"] * 4)) == C.OPEN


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
    return C.decide_results(load_sweeps([tmp_path / "data"]), reps=1000)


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
        C.decide_results(load_sweeps([tmp_path / "data"]), reps=200)


def test_fig2a_cannot_tell_with_few_seeds(tmp_path):
    trials = [TrialSpec(method=m, seeds=(s,)) for m in MID for s in range(6)]
    make_sweep(tmp_path / "data", "fetchreach", trials, epochs=10, curve=known())
    d = C.decide_results(load_sweeps([tmp_path / "data"]), reps=1000)[0]
    auc = {(o.x, o.y): o for o in d.outcomes}
    assert auc[("HEREBP", "HER")].result == "cannot tell" and "too few for alike" in auc[("HEREBP", "HER")].needs
    assert d.verdict == C.OPEN


def fixed_lambda(tmp_path, mids: dict[str, float], seeds: int = 8, noise: float = 0.03):
    """Fig. 5's sweep: CHER at five fixed λ and the curriculum ("cur"), each learning with its midpoint epoch."""
    def curve(cfg, seed, epoch):
        ch = cfg["cher"]
        key = "cur" if ch["lambda_schedule"] != "fixed" else str(float(ch["fixed_lambda"]))
        mid = mids[key]
        rng = np.random.default_rng([seed, epoch, sorted(mids).index(key)])
        v = 0.0 if math.isinf(mid) else 1 / (1 + math.exp(-(epoch - mid)))
        return float(np.clip(v + rng.normal(0, noise), 0, 1))

    trials = [TrialSpec(method="cher", seeds=(s,), cher={"lambda_schedule": "fixed", "fixed_lambda": v})
              for v in (0.0, 0.1, 1.0, 10.0, math.inf) for s in range(seeds)]
    trials += [TrialSpec(method="cher", seeds=(s,), cher={"lambda_schedule": "per_call_epoch_reset"}) for s in range(seeds)]
    make_sweep(tmp_path / "data", "fetchreach_fixed_lambda", trials, epochs=10, curve=curve)
    fig5 = next(c for c in C.CLAIMS if c.figure == "Fig. 5")
    return C.decide_results(load_sweeps([tmp_path / "data"]), reps=1000, claims=(fig5,))[0]


FAST, SLOW = 3.0, 8.0


@pytest.mark.parametrize("mids, noise, want", [
    # the curriculum fast, λ = 0 never learns, the others in between: varies, and λ = 0 is worse
    ({"cur": FAST, "0.0": math.inf, "0.1": 6.0, "1.0": 4.0, "10.0": 5.0, "inf": 7.0}, 0.03, C.HOLDS),
    # every fixed λ beats the curriculum: no fixed λ is worse
    ({"cur": SLOW + 2, "0.0": FAST, "0.1": FAST, "1.0": FAST, "10.0": FAST, "inf": FAST}, 0.03, C.FAILS),
    # a spread, but the curriculum barely ahead of the slowest fixed λ in noisy seeds: open on "some is worse"
    ({"cur": SLOW - 1, "0.0": SLOW, "0.1": FAST, "1.0": FAST, "10.0": FAST, "inf": FAST}, 0.15, C.OPEN),
])
def test_fig5_on_synthetic_sweeps(tmp_path, mids, noise, want):
    d = fixed_lambda(tmp_path, mids, noise=noise)
    assert d.verdict == want, C.markdown([d])
    spread = [o.result for o in d.outcomes if o.expect == "spread"]
    if want == C.OPEN:
        assert "supported" in spread  # what "any" used to call supported on its own


def lambda0_sweep(tmp_path, mids: dict[float, float], seeds: int = 8, noise: float = 0.03):
    """Fig. 4's sweep: CHER at λ0 ∈ {0, 1, 10} (λ0 = 1 the default, the reference) and HER."""
    def curve(cfg, seed, epoch):
        mid = mids[float(cfg["lambda0"])] if cfg["method"] == "cher" else 5.0
        rng = np.random.default_rng([seed, epoch, int(10 * (cfg["lambda0"] or 0)) + (cfg["method"] == "cher")])
        return float(np.clip(1 / (1 + math.exp(-(epoch - mid))) + rng.normal(0, noise), 0, 1))

    trials = [TrialSpec(method="cher", seeds=(s,), cher={"lambda0": v}) for v in mids for s in range(seeds)]
    trials += [TrialSpec(method="her", seeds=(s,)) for s in range(seeds)]
    make_sweep(tmp_path / "data", "fetchreach_lambda0", trials, epochs=10, curve=curve)
    fig4 = next(c for c in C.CLAIMS if c.figure == "Fig. 4")
    return C.decide_results(load_sweeps([tmp_path / "data"]), reps=1000, claims=(fig4,))[0]


@pytest.mark.parametrize("mids, seeds, noise, want", [
    ({0.0: 8.0, 1.0: 3.0, 10.0: 6.0}, 8, 0.03, C.HOLDS),  # λ0 = 0 slow, λ0 = 10 no better than 1
    ({0.0: 3.0, 1.0: 6.0, 10.0: 6.0}, 8, 0.03, C.FAILS),  # λ0 = 0 beats the default
    ({0.0: 5.0, 1.0: 4.0, 10.0: 4.0}, 4, 0.2, C.OPEN),    # 4 noisy seeds: nothing told
])
def test_fig4_on_synthetic_sweeps(tmp_path, mids, seeds, noise, want):
    d = lambda0_sweep(tmp_path, mids, seeds, noise)
    assert d.verdict == want, C.markdown([d])
    if want == C.FAILS:
        assert "contradicted" in {o.result for o in d.outcomes if o.x == "CHER"}  # AUC; both end near 1.0

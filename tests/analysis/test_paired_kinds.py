"""The paired plan's "≈" check (two one-sided signed-rank tests against ±margin) and its spread check
(Friedman over k arms, the seeds as blocks): the kernels against plain-loop oracles and scipy, a look of a
plan through ``paired_look``, and, slow, their error under the null simulated with the plans' own test."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats as sps

from analysis import looks as L
from analysis import paired as P
from analysis import paired_look as PL
from analysis import plan_file as PF
from analysis import plan_tables as T

PLAN = """name: kinds
pairing: seed
alpha: 0.05
measures: [auc, final]
seeds: {start: 100, count: 30}
arms:
  a: {spec: search_spaces/fetchreach_cher.yaml}
  b: {spec: search_spaces/fetchreach_her.yaml}
  c: {spec: search_spaces/fetchreach_cher_lambda0_10.yaml}
  d: {spec: search_spaces/fetchreach_cher_fixed_0.yaml}
checks:
  spread: {arms: [b, c, d], expect: spread, pairs_per_look: 10, max_looks: 3}
  c_vs_a: {x: c, y: a, expect: "≈", margin: {auc: 0.05, final: 0.1}, pairs_per_look: 10, max_looks: 3}
claims:
  Fig. 5: {text: "b, c, d differ", rule: spread}
  B5: {text: "c is a, within the margin", rule: c_vs_a}
"""


def _plan(tmp_path: Path, text: str = PLAN) -> PF.PlanFile:
    p = tmp_path / "kinds.yaml"
    p.write_text(text)
    return PF.read_plan(p)


def _runs(values: dict[str, np.ndarray], seeds) -> dict[str, dict[int, PL._Run]]:
    """arm → (n, 2) auc/final values → the runs paired_look reads."""
    return {a: {s: PL._Run(*map(float, v[q])) for q, s in enumerate(seeds)} for a, v in values.items()}


def _looks(plan: PF.PlanFile, runs) -> list[dict]:
    """The plan's looks until every check has stopped (as ``analysis.decide`` takes them)."""
    looks: list[dict] = []
    while True:
        k, per_check, _ = L.targets(plan, looks)
        if not per_check:
            return looks
        looks.append({"look": k, "hypotheses": PL.paired_look(plan, looks, k, per_check, runs)})


# --------------------------------------------------------------------------------------
# kernels


def test_friedman_matches_scipy_and_kendalls_w_a_plain_loop():
    rng = np.random.default_rng(0)
    for n, k in ((5, 3), (8, 5), (12, 4)):
        v = np.round(rng.random((n, k)), 1)  # ties within seeds
        w, p, ranks = P.friedman_test(v)
        chi2, p_ref = sps.friedmanchisquare(*v.T)
        assert p == pytest.approx(p_ref) and w == pytest.approx(chi2 / (n * (k - 1)))
        # plain loop: average ranks within each seed, then each arm's mean
        want = np.zeros(k)
        for row in v:
            for j in range(k):
                want[j] += (np.sum(row < row[j]) + (np.sum(row == row[j]) + 1) / 2) / n
        assert np.allclose(ranks, want)
    assert P.friedman_test(np.tile(np.arange(4.0), (6, 1)))[0] == pytest.approx(1.0)  # one order at every seed
    assert P.friedman_test(np.ones((5, 3)))[:2] == (0.0, 1.0)


def test_the_equivalence_z_is_the_worse_of_its_two_one_sided_tests():
    rng = np.random.default_rng(1)
    for shift in (0.0, 0.03, 0.2, -0.2):
        d = rng.normal(shift, 0.02, 12)
        z, p = P.equivalence_test(d, 0.05)
        zs = [P.signed_rank_test(d - 0.05), P.signed_rank_test(d + 0.05)]
        # plain: each side's z pointing at "within" (negative is good), the worse (larger) of the two
        sides = [(zs[0][0], zs[0][1]), (-zs[1][0], zs[1][1])]
        assert (z, p) == max(sides, key=lambda s: s[0])
    z_in, _ = P.equivalence_test(rng.normal(0, 0.01, 12), 0.05)
    z_out, _ = P.equivalence_test(rng.normal(0.3, 0.01, 12), 0.05)
    assert z_in < -2 and z_out > 2


def test_the_seeds_a_spread_needs_shrink_as_it_grows_and_are_reproducible():
    rng = np.random.default_rng(2)
    base = rng.normal(size=(10, 1)) * 0.2 + rng.normal(size=(10, 4)) * 0.1
    small = base + np.array([0, 0.02, 0.04, 0.06])
    large = base + np.array([0, 0.1, 0.2, 0.3])
    n_small, n_large = P.spread_seeds_needed(small, 0.05), P.spread_seeds_needed(large, 0.05)
    assert n_large < n_small and n_large >= 2
    assert P.spread_seeds_needed(small, 0.05) == n_small
    assert P.spread_seeds_needed(np.ones((10, 4)), 0.05) == math.inf
    # by its definition: at n_large the draws reach 80 % power, one seed fewer they do not
    assert P.spread_seeds_needed(large, 0.05, most=int(n_large) - 1) == math.inf


# --------------------------------------------------------------------------------------
# a look of a plan


def test_a_spread_check_separates_arms_that_differ_and_records_its_effect(tmp_path):
    plan = _plan(tmp_path)
    rng = np.random.default_rng(3)
    n = len(plan.seeds)
    common = rng.normal(size=(n, 1)) * 0.05
    vals = {a: np.clip(0.3 + off + common + rng.normal(size=(n, 2)) * 0.02, 0, 1)
            for a, off in (("a", 0.0), ("b", 0.0), ("c", 0.1), ("d", 0.2))}
    looks = _looks(plan, _runs(vals, plan.seeds))
    i_spread = [h for h, (i, _) in enumerate(plan.hypotheses()) if plan.checks[i].spread]
    for h in i_spread:
        rec = looks[-1]["hypotheses"][h]
        assert rec["stop"] == "separated" and rec["best"] == "d" and rec["worst"] == "b"
        assert rec["diff"] == pytest.approx(max(rec["medians"]) - min(rec["medians"])) and 0 < rec["w"] <= 1
        assert "lo" not in rec and rec["z"] >= rec["bound"]
    state = L.plan_state(plan, looks)
    assert dict(state.claim_verdicts())["Fig. 5"] == "supported"
    assert [c.outcome for c in state.checks if c.check.spread] == ["supported", "supported"]
    md = T.decision_markdown(plan, {"looks": looks})
    assert "spread over b, c, d" in md and "best d, worst b" in md and "Friedman" in md


def test_an_equivalence_check_is_supported_within_its_margin_and_contradicted_beyond(tmp_path):
    plan = _plan(tmp_path)
    rng = np.random.default_rng(4)
    n = len(plan.seeds)
    common = rng.normal(size=(n, 2)) * 0.05
    base = {a: np.clip(0.3 + common + rng.normal(size=(n, 2)) * 0.05, 0, 1) for a in ("b", "d")}
    a = np.clip(0.3 + common + rng.normal(size=(n, 2)) * 0.002, 0, 1)
    h_eq = [h for h, (i, _) in enumerate(plan.hypotheses()) if plan.checks[i].expect == "≈"]
    for shift, want in ((0.0, "supported"), (0.3, "contradicted")):
        vals = {**base, "a": a, "c": np.clip(a + shift + rng.normal(size=(n, 2)) * 0.002, 0, 1)}
        looks = _looks(plan, _runs(vals, plan.seeds))
        outs = [L.plan_state(plan, looks).checks[h].outcome for h in h_eq]
        assert outs == [want, want], (shift, [looks[-1]["hypotheses"][h] for h in h_eq])
        for h in h_eq:
            rec = next(lk["hypotheses"][h] for lk in reversed(looks) if lk["hypotheses"][h]["tested"])
            if want == "supported":  # its repeated CI lies within ±margin
                assert -rec["margin"] < rec["lo"] <= rec["hi"] < rec["margin"]
            assert L._check_record(plan, rec["look"], h, rec) is None
    md = T.decision_markdown(plan, {"looks": looks})
    assert "c ≈ a (margin ±0.05)" in md and "two one-sided tests" in md


def test_a_spread_record_the_runner_could_not_write_is_refused(tmp_path):
    plan = _plan(tmp_path)
    rng = np.random.default_rng(5)
    n = len(plan.seeds)
    vals = {a: rng.random((n, 2)) for a in "abcd"}
    looks = _looks(plan, _runs(vals, plan.seeds))
    h = next(h for h, (i, _) in enumerate(plan.hypotheses()) if plan.checks[i].spread)
    rec = looks[0]["hypotheses"][h]
    assert len(looks) == 3 and L._check_record(plan, 1, h, rec) is None
    for key, bad, says in (("w", 7, "w = 7"), ("arms", ["b", "c"], "arms ="), ("best", "z", "best ="),
                           ("medians", [0.1, 0.2], "medians ="), ("diff", 0.9, "not the range")):
        assert says in (L._check_record(plan, 1, h, {**rec, key: bad}) or ""), key


# --------------------------------------------------------------------------------------
# the error under the null, simulated with the plans' own test (slow)

N_PLANS = 3000
ALPHA = 0.05
BOUND = ALPHA + 3 * math.sqrt(ALPHA * (1 - ALPHA) / N_PLANS)


@pytest.mark.slow
def test_a_spread_checks_family_wise_error_with_arms_alike(tmp_path):
    """Three arms alike at every seed (a common part, ρ = 0.7, and ties from rounding to a test episode's
    1/200): the spread is separated (on either measure) in at most α of the plans, all three looks."""
    plan = _plan(tmp_path)
    n = len(plan.seeds)

    def draw(rng):
        common = rng.normal(size=(2, n))
        out = {}
        for a in "abcd":
            v = math.sqrt(0.7) * common + math.sqrt(0.3) * rng.normal(size=(2, n))
            out[a] = {"auc": np.round(0.25 + 0.06 * v[0], 3), "final": np.round(0.35 + 0.12 * v[1] * 200) / 200}
        return out

    res = PL.simulate(plan, draw, N_PLANS, seed=7)
    hs = [h for h, (i, _) in enumerate(plan.hypotheses()) if plan.checks[i].spread]
    rate = float(np.mean([any(res["outcome"][j, h] == "supported" for h in hs) for j in range(N_PLANS)]))
    print(f"spread, arms alike: separated in {rate} of the plans (bound {BOUND:.4f})")
    assert rate <= BOUND and rate > 0


@pytest.mark.slow
def test_an_equivalence_check_at_its_margin_is_supported_no_more_often_than_alpha(tmp_path):
    """X − Y exactly at the margin (the least favourable case for "≈"; a larger difference is easier):
    the plan says "alike" in at most α of the plans, counting both measures."""
    plan = _plan(tmp_path)
    n = len(plan.seeds)
    eq = next(c for c in plan.checks if c.expect == "≈")

    def draw(rng):
        common = rng.normal(size=(2, n))
        out = {a: {"auc": 0.25 + 0.06 * (math.sqrt(0.7) * common[0] + math.sqrt(0.3) * rng.normal(size=n)),
                   "final": 0.35 + 0.12 * (math.sqrt(0.7) * common[1] + math.sqrt(0.3) * rng.normal(size=n))}
               for a in "abcd"}
        sign = 1 if rng.random() < 0.5 else -1  # either edge of the margin
        for m in ("auc", "final"):
            out[eq.x][m] = out[eq.y][m] + sign * eq.margin_of(m) + 0.02 * rng.normal(size=n)
        return out

    res = PL.simulate(plan, draw, N_PLANS, seed=8)
    hs = [h for h, (i, _) in enumerate(plan.hypotheses()) if plan.checks[i] is eq]
    rate = float(np.mean([any(res["outcome"][j, h] == "supported" for h in hs) for j in range(N_PLANS)]))
    print(f'"≈" at its margin: supported in {rate} of the plans (bound {BOUND:.4f})')
    assert rate <= BOUND

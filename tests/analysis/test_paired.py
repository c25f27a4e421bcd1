"""analysis.paired (the kernels on per-seed differences, against plain-loop oracles and scipy) and
analysis.paired_look (one look of a paired plan: families, Holm within each, stop reasons, records that
analysis.looks reads back and decision.md words)."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest
from scipy import stats as sps

from analysis import plan_runs as R
from analysis import plan_file as PF
from analysis import looks as L
from analysis import paired as P
from analysis import paired_look as PL
from analysis import plan_tables as T
from analysis import plan_specs as PS

from test_plan_files import PAIRED


# --------------------------------------------------------------------------------------
# kernels against plain loops


def _t_plus_loop(d) -> float:
    """T⁺ with Pratt's zeros: average ranks of |d| over all n, summed over the positive d."""
    a = [abs(v) for v in d]
    total = 0.0
    for i, v in enumerate(d):
        if v > 0:
            below = sum(1 for w in a if w < a[i])
            equal = sum(1 for w in a if w == a[i])
            total += below + (equal + 1) / 2
    return total


SAMPLES = [np.array(v) for v in (
    [0.1, -0.05, 0.2, 0.3, 0.0, 0.15, 0.05],        # a zero
    [0.1, 0.1, -0.1, 0.2, 0.2, 0.2, 0.0, 0.0, 0.3],  # ties and two zeros
    [0.02, 0.05, 0.07, 0.11, 0.13],                  # five, untied
    [-0.3, -0.1, 0.05, -0.2, -0.25, -0.15, 0.0, -0.05, -0.4, -0.35, 0.1, -0.12],
)]


@pytest.mark.parametrize("d", SAMPLES)
def test_signed_rank_z_is_scipys_with_its_sign(d):
    z = float(P.signed_rank_z(d))
    ref = sps.wilcoxon(d, zero_method="pratt", method="asymptotic", correction=False)
    assert abs(z) == pytest.approx(abs(ref.zstatistic), rel=1e-12)
    n, n0 = len(d), int(np.sum(d == 0))
    assert np.sign(z) == np.sign(_t_plus_loop(d) - (n * (n + 1) - n0 * (n0 + 1)) / 4)
    # batched: rows computed at once equal rows one by one
    rows = np.stack([d, -d, d * 2])
    assert np.allclose(P.signed_rank_z(rows), [z, -z, z])


@pytest.mark.parametrize("d", SAMPLES)
def test_signed_rank_p_is_the_exact_sign_flip_p_where_n_is_small(d):
    p = P.signed_rank_p(d)
    if len(d) <= 13:  # every sign flip of the non-zero d, T⁺ as far from its mean as observed or farther
        nz = d[d != 0]
        ranks = sps.rankdata(np.abs(d))[d != 0]
        obs = _t_plus_loop(d)
        mean = np.mean([sum(r for r, s in zip(ranks, signs) if s) for signs in
                        itertools.product((0, 1), repeat=len(nz))])
        count = sum(1 for signs in itertools.product((0, 1), repeat=len(nz))
                    if abs(sum(r for r, s in zip(ranks, signs) if s) - mean) >= abs(obs - mean) - 1e-9)
        assert p == pytest.approx(count / 2 ** len(nz), rel=1e-9)
    assert P.signed_rank_p(np.zeros(5)) == 1.0
    assert p == pytest.approx(sps.wilcoxon(d, zero_method="pratt", method="auto").pvalue, rel=1e-9)


@pytest.mark.parametrize("n", [2, 5, 9, 15, 30])
def test_the_untied_exact_p_is_scipys(n):
    rng = np.random.default_rng(n)
    for _ in range(20):
        d = rng.normal(rng.normal(0, 0.5), 1, n)
        assert P.signed_rank_p(d) == pytest.approx(sps.wilcoxon(d, method="exact").pvalue, rel=1e-9, abs=1e-15)


def test_hodges_lehmann_is_the_median_of_the_walsh_averages():
    rng = np.random.default_rng(3)
    for n in (1, 2, 5, 8):
        d = rng.normal(size=n)
        walsh = [(d[i] + d[j]) / 2 for i in range(n) for j in range(i, n)]
        assert P.hodges_lehmann(d) == pytest.approx(float(np.median(walsh)))
        assert np.allclose(P.walsh_averages(d), sorted(walsh))


@pytest.mark.parametrize("n", [1, 3, 6, 10])
def test_the_null_distribution_counts_every_subset(n):
    sums = [sum(c) for r in range(n + 1) for c in itertools.combinations(range(1, n + 1), r)]
    want = np.array([sum(1 for s in sums if s <= k) for k in range(n * (n + 1) // 2 + 1)]) / 2 ** n
    assert np.allclose(P._null_cdf(n), want)


@pytest.mark.parametrize("conf", [0.8, 0.95, 0.99])
def test_the_interval_inverts_the_exact_test(conf):
    """δ inside the CI: T⁺(d − δ) = #{Walsh averages > δ} is not in either tail of the untied null at
    level 1 − conf; just outside it is. Too few pairs for the level: the whole range of differences."""
    rng = np.random.default_rng(5)
    d = np.round(rng.normal(0.05, 0.1, 12), 4)
    lo, hi = P.hl_interval(d, conf)
    cdf = P._null_cdf(len(d))
    N = len(d) * (len(d) + 1) // 2
    walsh = [(d[i] + d[j]) / 2 for i in range(len(d)) for j in range(i, len(d))]

    def rejected(delta: float) -> bool:
        t = sum(1 for w in walsh if w > delta)
        tail = min(cdf[t], cdf[N - t])  # P(T⁺ ≤ t), and by symmetry P(T⁺ ≥ t)
        return bool(tail <= (1 - conf) / 2)

    eps = 1e-9
    assert lo < P.hodges_lehmann(d) < hi
    assert not rejected(lo + eps) and not rejected(hi - eps)
    assert rejected(lo - eps) and rejected(hi + eps)
    assert P.hl_interval(d[:5], 0.95) == P.DIFF_RANGE  # 2⁻⁵ > 0.025: five pairs bound nothing at 95 %


@pytest.mark.parametrize("d", SAMPLES)
def test_the_fast_ranks_are_scipys_average_ranks(d):
    assert np.array_equal(P._avg_ranks(np.abs(d)), sps.rankdata(np.abs(d), method="average"))


def test_share_better_counts_a_tie_half():
    assert float(P.share_better(np.array([0.1, -0.1, 0.0, 0.2]))) == pytest.approx(0.625)


# --------------------------------------------------------------------------------------
# a look of a paired plan


def _plan(tmp_path: Path) -> tuple[Path, PF.Plan]:
    p = tmp_path / "plans" / "p.yaml"
    p.parent.mkdir(exist_ok=True)
    p.write_text(PAIRED)
    return p, PS.load_plan(p)


def _runs(plan, a, b, c):
    mk = lambda v, s: R.RunValue(s, float(v), float(v), 30.0, "t")  # noqa: E731
    return {name: {s: mk(v, s) for v, s in zip(vals, plan.seeds)} for name, vals in (("a", a), ("b", b), ("c", c))}


def _looks(plan, runs, n):
    state = {"plan": plan.path, "plan_sha256": plan.sha256, "looks": []}
    for _ in range(n):
        k, per_check, _ = L.targets(plan, state["looks"])
        if not per_check:
            break
        recs = PL.paired_look(plan, state["looks"], k, per_check, runs)
        state["looks"].append({"look": k, "runs": {a: sorted(r) for a, r in runs.items()}, "hypotheses": recs})
    return state


def test_a_consistent_gain_separates_once_the_pairs_can_show_it(tmp_path):
    """Five pairs can never reject (the exact p is at least 2/32), ten all one way do; the "≤" check whose
    differences sit well inside the margin is supported, on both measures, in Fig. 4's family."""
    path, plan = _plan(tmp_path)
    rng = np.random.default_rng(0)
    base = rng.uniform(0.2, 0.6, 10)
    a, b = base + 0.1 + rng.normal(0, 0.01, 10), base
    c = a + rng.normal(0, 0.005, 10)
    runs = _runs(plan, a, b, c)
    one = _looks(plan, runs, 1)
    assert {r["stop"] for r in one["looks"][0]["hypotheses"]} == {"open"}
    assert all(r["p_exact"] >= 2 / 32 for r in one["looks"][0]["hypotheses"])
    state = _looks(plan, runs, 2)
    recs = state["looks"][1]["hypotheses"]
    fams = plan.families()
    assert [r["family"] for r in recs] == [plan.the_claims()[f].figure for f in fams]
    assert all(r["stop"] == "separated" and r["stop_look"] == 2 for r in recs), [r["stop"] for r in recs]
    st = L.plan_state(plan, state["looks"])
    assert [c.outcome for c in st.checks] == ["supported"] * 6
    assert st.claim_verdicts() == [("Fig. 3", "supported"), ("Fig. 4", "supported")]
    ab = recs[0]
    assert ab["n_pairs"] == 10 and ab["seeds"] == list(range(100, 110)) and ab["p_improve"] == 1.0
    assert ab["lo"] > 0 and ab["diff"] == pytest.approx(P.hodges_lehmann(a - b))
    # the records are ones analysis reads back, and decision.md words them per claim
    L.write_looks(plan, tmp_path / "data", state)
    [back] = L.load_plans(path.parent, [tmp_path / "data"])
    assert back.verdict() == "Fig. 3: supported; Fig. 4: supported"
    md = T.decision_markdown(plan, state)
    assert "## Fig. 4: c no better" in md and "| c ≤ a (margin 0.05) | auc | 2 | 10 (seeds 100–109) | separated" in md
    assert "**Fig. 3 (this plan's part of it): supported.**" in md and "the plan is done" in md
    rows = T.looks_markdown([back]).splitlines()[2:]
    assert rows[0].startswith("| Fig. 3 | p | a > b | AUC | 2 / 2 | 10 pairs (seeds 100–109) | separated at look 2 | "
                              "X − Y +0.")


def test_a_loss_is_contradicted_and_a_tie_cannot_tell(tmp_path):
    _, plan = _plan(tmp_path)
    rng = np.random.default_rng(1)
    base = rng.uniform(0.2, 0.6, 10)
    a = base
    b = base + 0.1 + rng.normal(0, 0.01, 10)  # b beats a everywhere
    c = a + 0.2 + rng.normal(0, 0.01, 10)    # c beats a by far more than the margin
    st = L.plan_state(plan, _looks(plan, _runs(plan, a, b, c), 2)["looks"])
    out = {(c.family, c.check.label(), c.measure): c.outcome for c in st.checks}
    assert out[("Fig. 3", "a > b", "auc")] == "contradicted"
    assert out[("Fig. 4", "c ≤ a", "auc")] == "contradicted"
    assert st.claim_verdicts() == [("Fig. 3", "not supported"), ("Fig. 4", "not supported")]
    swing = np.array([1, -1] * 5) * np.linspace(0.05, 0.3, 10)  # X − Y balanced around 0, wide
    tie = L.plan_state(plan, _looks(plan, _runs(plan, a, a + swing / 3, a + swing), 2)["looks"])
    assert {c.outcome for c in tie.checks} == {"cannot tell"} and {c.stop for c in tie.checks} == {"last look"}


def test_a_pair_one_arm_lacks_is_named_not_dropped(tmp_path):
    _, plan = _plan(tmp_path)
    runs = _runs(plan, np.full(10, 0.5), np.full(10, 0.4), np.full(10, 0.5))
    del runs["b"][102]
    k, per_check, _ = L.targets(plan, [])
    with pytest.raises(PF.PlanError) as e:
        PL.paired_look(plan, [], k, per_check, runs)
    assert "b seeds 102" in str(e.value) and "never dropped" in str(e.value)


@pytest.mark.parametrize("edit, says", [
    (("p_improve", 7), "p_improve = 7"),
    (("diff", 3.0), "diff = 3.0"),
    (("stop", "large effect ruled out"), "stop = 'large effect ruled out'"),
    (("family", "Fig. 4"), "family = 'Fig. 4'"),
    (("n_pairs", 40), "n_pairs = 40"),
])
def test_a_paired_record_decide_could_not_have_written_is_refused(tmp_path, edit, says):
    path, plan = _plan(tmp_path)
    rng = np.random.default_rng(2)
    base = rng.uniform(0.2, 0.6, 10)
    state = _looks(plan, _runs(plan, base + 0.1, base, base), 1)
    state["looks"][0]["hypotheses"][0][edit[0]] = edit[1]
    (tmp_path / "data" / "p").mkdir(parents=True)
    (tmp_path / "data" / "p" / "looks.json").write_text(json.dumps(state))
    with pytest.raises(L.AnalysisError) as e:
        L.load_plans(path.parent, [tmp_path / "data"])
    assert says in str(e.value) and "not a looks.json analysis.decide wrote" in str(e.value)


@pytest.mark.parametrize("d", SAMPLES)
def test_the_looks_z_is_the_exact_p_as_a_normal_quantile_with_the_tests_sign(d):
    z, p = P.signed_rank_test(d)
    assert p == P.signed_rank_p(d)
    assert abs(z) == pytest.approx(sps.norm.isf(p / 2), rel=1e-9) and np.sign(z) == np.sign(P.signed_rank_z(d))
    assert P.conf_of_bound(1.959963984540054) == pytest.approx(0.95, abs=1e-12)


def test_holm_levels_are_the_steps_that_rejected():
    """Four hypotheses, one look each at t = 1: z's that clear α/4, α/3 and α/2 in turn but not α. Each
    rejected one's level is its own Holm step's; the last one's is the level in force, α."""
    from analysis import sequential as Q

    c = {lv: float(Q.obf_boundaries([1.0], lv)[0]) for lv in (0.05 / 4, 0.05 / 3, 0.05 / 2, 0.05)}
    z = [np.array([c[0.05 / 4] + 0.01]), np.array([c[0.05 / 3] + 0.01]), np.array([c[0.05 / 2] + 0.01]),
         np.array([c[0.05] - 0.01])]
    t = [[1.0]] * 4
    rej, level = Q.holm_levels(z, t, 0.05)
    assert list(rej) == list(Q.holm_reject_one(z, t, 0.05)) == [True, True, True, False]
    assert np.allclose(level, [0.05 / 4, 0.05 / 3, 0.05 / 2, 0.05])


def test_a_paired_ci_is_printed_at_the_level_its_check_was_decided(tmp_path):
    """Fig. 3's family (a > b on both measures, alike here) rejects both at its first step, α/2; Fig. 4's
    family of four rejects a > b at its first step, α/4: each record's CI is the one at its own level."""
    from analysis import sequential as Q

    _, plan = _plan(tmp_path)
    rng = np.random.default_rng(0)
    base = rng.uniform(0.2, 0.6, 10)
    a = base + 0.1 + rng.normal(0, 0.01, 10)
    recs = _looks(plan, _runs(plan, a, base, a + rng.normal(0, 0.005, 10)), 2)["looks"][1]["hypotheses"]
    levels = {(r["family"], r["check"], r["measure"]): r["level"] for r in recs}
    assert levels[("Fig. 3", 0, "auc")] == levels[("Fig. 3", 0, "final")] == 0.025
    assert levels[("Fig. 4", 0, "auc")] == 0.0125
    for r in recs:
        if r["check"] == 0:
            c = float(Q.obf_boundaries([0.5, 1.0], r["level"])[-1])
            assert r["bound"] == c and (r["lo"], r["hi"]) == P.hl_interval(a - base, P.conf_of_bound(c))


def test_a_plan_states_next_look_is_the_one_its_records_give(tmp_path):
    """PlanState.targets (the README's "look k under way: …") works from the checks' states: the same look,
    pairs per check and per arm as looks.targets from the records, before any look, after one, and once done."""
    _, plan = _plan(tmp_path)
    rng = np.random.default_rng(0)
    base = rng.uniform(0.2, 0.6, 10)
    a, b = base + 0.1 + rng.normal(0, 0.01, 10), base
    runs = _runs(plan, a, b, a + rng.normal(0, 0.005, 10))
    for n in (0, 1, 2):
        looks = _looks(plan, runs, n)["looks"]
        assert L.plan_state(plan, looks).targets() == L.targets(plan, looks)
    assert L.plan_state(plan, looks).targets()[2] == {}  # every check stopped: no arm trains
    assert L.plan_state(plan, _looks(plan, runs, 1)["looks"]).targets()[2] == {"a": 10, "b": 10, "c": 10}


def test_a_claim_whose_arms_finished_the_look_is_tested_before_the_others(tmp_path):
    """Look 2 with c's pairs unfinished: Fig. 3 (a > b alone) can be tested, Fig. 4 (a > b and c ≤ a)
    cannot. Fig. 3's early records are the ones the whole look gives it (its own Holm family, its own
    runs), Fig. 4's stand as look 1 left them, and the plan's next look is still look 2 for every check."""
    path, plan = _plan(tmp_path)
    rng = np.random.default_rng(0)
    base = rng.uniform(0.2, 0.6, 10)
    a, b = base + 0.1 + rng.normal(0, 0.01, 10), base
    runs = _runs(plan, a, b, a + rng.normal(0, 0.005, 10))
    state = _looks(plan, runs, 1)
    k, per_check, _ = L.targets(plan, state["looks"])
    part = {**runs, "c": {s: r for s, r in runs["c"].items() if s < 105}}
    assert PL.early_families(plan, per_check, part) == [0]
    assert PL.early_families(plan, per_check, runs) == [0, 1]
    needs = PL.claim_needs(plan, per_check)
    assert {f: list(arms) for f, arms in needs.items()} == {0: ["a", "b"], 1: ["a", "b", "c"]}
    assert all(seeds == list(range(100, 110)) for arms in needs.values() for seeds in arms.values())
    assert PL.claim_missing(plan, per_check, part) == {0: {}, 1: {"c": list(range(105, 110))}}
    whole = PL.paired_look(plan, state["looks"], k, per_check, runs)
    early = PL.paired_look(plan, state["looks"], k, per_check, part, families=[0])
    fams = plan.families()
    for h, f in enumerate(fams):
        if f == 0:
            assert early[h] == whole[h] and early[h]["tested"] and early[h]["stop"] == "separated"
        else:
            assert early[h] == {**state["looks"][0]["hypotheses"][h], "tested": False}
    state["early"] = {"look": 2, "families": ["Fig. 3"], "runs": {a_: sorted(r) for a_, r in part.items()},
                      "hypotheses": early}
    L.write_looks(plan, tmp_path / "data", state)
    [st] = L.load_plans(path.parent, [tmp_path / "data"])
    assert st.looks == 1 and st.early == ("Fig. 3",)
    assert st.claim_verdicts() == [("Fig. 3", "supported"), ("Fig. 4", "open")]
    assert st.targets() == L.targets(plan, state["looks"])  # Fig. 3's stop at look 2 does not shrink look 2
    assert dict(st.counted) == {"a": 5, "b": 5, "c": 5}
    md = T.decision_markdown(plan, state)
    assert "Look 2 under way: Fig. 3 tested at it already" in md and "Fig. 4 wait for their arms' runs" in md
    assert "| a > b | auc | 2 | 10 (seeds 100–109) | separated at look 2 |" in md


@pytest.mark.parametrize("edit, says", [
    (lambda e: e.update(look=3), "early.look = 3; allowed: 2"),
    (lambda e: e.update(families=["Fig. 9"]), "early.families = ['Fig. 9']"),
    (lambda e: e.update(families=[["Fig. 3"]]), "early.families = [['Fig. 3']]"),
    (lambda e: e.update(families=["Fig. 3", "Fig. 3"]), "allowed: distinct claims of the plan"),
    (lambda e: e.update(families=["Fig. 4"]), "tested, yet its claim 'Fig. 3' is not among"),
])
def test_an_early_record_decide_could_not_have_written_is_refused(tmp_path, edit, says):
    path, plan = _plan(tmp_path)
    rng = np.random.default_rng(3)
    base = rng.uniform(0.2, 0.6, 10)
    runs = _runs(plan, base + 0.1, base, base)
    state = _looks(plan, runs, 1)
    k, per_check, _ = L.targets(plan, state["looks"])
    state["early"] = {"look": k, "families": ["Fig. 3"], "runs": {},
                      "hypotheses": PL.paired_look(plan, state["looks"], k, per_check, runs, families=[0])}
    edit(state["early"])
    (tmp_path / "data" / "p").mkdir(parents=True)
    (tmp_path / "data" / "p" / "looks.json").write_text(json.dumps(state))
    with pytest.raises(L.AnalysisError) as e:
        L.load_plans(path.parent, [tmp_path / "data"])
    assert says in str(e.value) and "not a looks.json analysis.decide wrote" in str(e.value), str(e.value)

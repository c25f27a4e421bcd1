"""Statistics that decide: per-run AUC / epochs to 0.9, pairwise families with Holm, exact
Mann–Whitney with ties, "nothing learned", references in ablations, failed seeds dropped, 2 × 2 panels."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy import stats as sps

from analysis import render
from analysis import load_sweeps, stats
from cher_sweep import metrics as M
from analysis.__main__ import main
from analysis.curves import config_curves
from analysis.plots import fig_ablation, fig_curves
from analysis.report import analyse
from analysis.synthetic import TrialSpec, make_sweep, paper_like
from analysis.tables import failed_runs, floor_lines, nothing_learned, pairwise, references, summarize

HAND = ("HandReach-v3", "HandManipulateBlockRotateXYZ-v1", "HandManipulateEggFull-v1", "HandManipulatePenRotate-v1")


# ---- pure functions against plain loops ------------------------------------------------

def _holm_loop(p):
    k = len(p)
    order = sorted(range(k), key=lambda i: p[i])
    out, running = [0.0] * k, 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (k - rank) * p[i]))
        out[i] = running
    return out


def test_holm_matches_the_textbook_loop():
    rng = np.random.default_rng(0)
    for _ in range(20):
        p = list(rng.random(rng.integers(1, 8)) ** 3)
        np.testing.assert_allclose(stats.holm(p), _holm_loop(p))
    assert list(stats.holm([0.01, 0.04, 0.03])) == pytest.approx([0.03, 0.06, 0.06])


def _perm_p_loop(x, y):
    pooled, n = list(x) + list(y), len(x)
    u_of = lambda a, b: sum((ai > bi) + 0.5 * (ai == bi) for ai in a for bi in b)  # noqa: E731
    obs = abs(u_of(x, y) - len(x) * len(y) / 2)
    hits = total = 0
    for comb in itertools.combinations(range(len(pooled)), n):
        a = [pooled[i] for i in comb]
        b = [pooled[i] for i in range(len(pooled)) if i not in comb]
        hits += abs(u_of(a, b) - len(x) * len(y) / 2) >= obs - 1e-9
        total += 1
    return hits / total


def test_mann_whitney_is_exact_without_ties_and_a_permutation_test_with_them():
    x, y = np.array([0.1, 0.25, 0.3, 0.42, 0.5]), np.array([0.6, 0.7, 0.35, 0.9, 1.0])
    p, how = stats.mann_whitney_exact_p(x, y)
    assert how == "exact" and p == pytest.approx(sps.mannwhitneyu(x, y, method="exact").pvalue)
    x, y = np.array([0.0, 0.0, 0.0, 0.1, 0.2]), np.array([0.0, 0.3, 0.5, 1.0, 1.0])
    p, how = stats.mann_whitney_exact_p(x, y)
    assert how == "permutation (exact)" and p == pytest.approx(_perm_p_loop(x, y))
    mc, how = stats.mann_whitney_exact_p(x, y, np.random.default_rng(0), max_exact=10)
    assert how == "permutation (Monte Carlo)" and mc == pytest.approx(p, abs=0.01)
    assert stats.mann_whitney_exact_p(np.zeros(5), np.zeros(5)) == (1.0, "exact")


def test_per_run_auc_epochs_to_reach_and_final_window():
    runs = np.array([[0.0, 0.5, 0.95, 1.0], [0.0, 0.2, 0.4, 0.6]])
    np.testing.assert_allclose(stats.run_auc(runs), [2.45 / 4, 1.2 / 4])
    np.testing.assert_array_equal(stats.run_epochs_to_reach(runs, 0.9, np.array([1, 2, 3, 4])), [3, np.inf])
    np.testing.assert_allclose(stats.final_score(runs, 1), [1.0, 0.6])
    np.testing.assert_allclose(stats.final_score(runs, 3), [2.45 / 3, 1.2 / 3])
    pt, lo, hi = stats.bootstrap_ci(np.array([1.0, 2, 3, 4, 5]), lambda a: a.mean(1), np.random.default_rng(0))
    assert pt == 3.0 and 1.0 <= lo < 3 < hi <= 5.0


def test_decide_holm_adjusts_the_family_and_says_when_seeds_cannot_separate():
    a, b = np.array([0.9, 0.95, 1.0, 0.92, 0.97]), np.array([0.1, 0.2, 0.15, 0.05, 0.12])
    c = np.array([0.11, 0.19, 0.16, 0.04, 0.13])
    tests = stats.decide([("A", "B", a, b), ("B", "C", b, c)], np.random.default_rng(0).spawn(2), reps=2000)
    assert tests[0].separated and "env: A beats B" in render.family_sentence(tests[0], "env")
    assert tests[0].p_holm == pytest.approx(min(1, 2 * tests[0].p_value)) or tests[0].p_holm >= tests[0].p_value
    assert not tests[1].separated and "5 vs 5 seeds cannot separate B from C" in render.family_sentence(tests[1])
    assert tests[1].p_holm == pytest.approx(1.0) or tests[1].p_holm >= tests[1].p_value


# ---- on written sweeps ----------------------------------------------------------------

def _flat_hand(cfg, seed, epoch):  # nothing learns on the hand env, FetchReach learns
    if cfg["env"].startswith("Hand"):
        return 0.01 * (seed % 2)
    return min(1.0, 0.1 * epoch + (0.3 if cfg["method"] == "cher" else 0.0) + 0.01 * seed)


def test_nothing_learned_is_one_line_and_nothing_is_ranked(tmp_path, capsys):
    sw = make_sweep(tmp_path / "r", "base", paper_like(("FetchReach-v4", "HandReach-v3"), ("her", "cher")),
                    epochs=5, curve=_flat_hand)
    curves = config_curves(load_sweeps(sw).frame)
    flat = nothing_learned(curves)
    assert [(env) for _, env, _ in flat] == ["HandReach-v3"]
    assert "cannot compare them" in flat[0][2]
    s = summarize(curves)
    assert not s[s["env"] == "HandReach-v3"]["best"].any() and s[s["env"] == "FetchReach-v4"]["best"].any()
    pw, lines = pairwise(curves, 0, reps=500)
    assert set(pw["env"]) == {"FetchReach-v4"} and lines[0] == flat[0][2]
    assert main([str(sw), "--out", str(tmp_path / "out"), "--tables-only"]) == 0
    out = capsys.readouterr().out
    assert out.count("this budget cannot compare them") >= 1
    hand_rows = [ln for ln in out.splitlines() if ln.startswith("| HandReach-v3 |")]
    assert hand_rows and not any("**" in ln for ln in hand_rows)


def _hand_at_floor(cfg, seed, epoch):  # the hand env scores its floor (0.10) plus a little; FetchReach learns
    if cfg["env"].startswith("Hand"):
        return 0.1 + 0.02 * (seed % 2)
    return min(1.0, 0.1 * epoch + 0.01 * seed)


def test_nothing_learned_counts_from_the_floor_of_goals_met_at_reset(tmp_path):
    sw = make_sweep(tmp_path / "r", "base", paper_like(("FetchReach-v4", "HandReach-v3"), ("her", "cher")),
                    epochs=5, curve=_hand_at_floor)
    df = load_sweeps(sw).frame
    assert nothing_learned(config_curves(df)) == []  # 0.10 is above 0.05 when the floor is unknown
    df[M.TEST_MET_AT_RESET] = np.where(df["env"] == "HandReach-v3", 0.1, 0.0)
    curves = config_curves(df)
    assert {c.env: c.floor for c in curves} == {"FetchReach-v4": 0.0, "HandReach-v3": pytest.approx(0.1)}
    flat = nothing_learned(curves)
    assert [env for _, env, _ in flat] == ["HandReach-v3"]
    assert "within 0.05 of the 0.10 that test goals met at reset give (highest median 0.10)" in flat[0][2]
    assert floor_lines(curves) == ["base: HandReach-v3: 0.10 of the test goals are met at reset (test/met_at_reset), "
                                   "so a policy that holds still scores about 0.10; read success against that floor"]
    fig = fig_curves(curves)
    drawn = {ax.get_title(): [ln.get_label() for ln in ax.get_lines()] for ax in fig.axes if ax.get_title()}
    assert "goals met at reset" in drawn["HandReach-v3"] and "goals met at reset" not in drawn["FetchReach-v4"]
    # A configuration that climbs well above the floor makes the env comparable again.
    df.loc[(df["env"] == "HandReach-v3") & (df["method"] == "cher"), M.TEST_SUCCESS] += 0.2 * df[M.EPOCH] / 5
    assert nothing_learned(config_curves(df)) == []


def test_every_method_against_her_on_final_and_auc_holm_per_family(tmp_path):
    sw = make_sweep(tmp_path / "r", "fetchreach", paper_like(), epochs=8)
    curves = config_curves(load_sweeps(sw).frame)
    pw, _ = pairwise(curves, 0, reps=500)
    for measure in ("final", "auc"):
        fam = pw[pw["measure"] == measure]
        assert len(fam) == 3 and set(fam["family_size"]) == {3}  # the baselines' reference is HER
        assert set(zip(fam["x"], fam["y"])) == {("DDPG", "HER"), ("HEREBP", "HER"), ("CHER", "HER")}
        np.testing.assert_allclose(fam["p_holm"], stats.holm(fam["mann_whitney_p"].to_numpy()))
    s = summarize(curves)
    her = next(c for c in curves if c.method == "her")
    row = s[s["method"] == "her"].iloc[0]
    assert row["run_auc_mean"] == pytest.approx(her.runs.mean())
    assert row["run_auc_lo"] <= row["run_auc_mean"] <= row["run_auc_hi"]


def test_fixed_lambda_ablation_compares_each_value_with_her_and_the_curriculum(tmp_path):
    trials = [TrialSpec(env="HandReach-v3", method="cher", seeds=(s,),
                        cher={"lambda_schedule": "fixed", "fixed_lambda": v}) for v in (0.0, 1.0, math.inf)
              for s in range(5)]
    trials += paper_like(("HandReach-v3",), ("her", "cher"))
    sw = make_sweep(tmp_path / "r", "fixed_lambda", trials, epochs=6)
    curves = config_curves(load_sweeps(sw).frame)
    refs, vals = references(curves)
    assert sorted(c.label for c in refs) == ["CHER (curriculum)", "HER"]  # no "fixed λ=—"
    assert len(vals) == 3
    pw, _ = pairwise(curves, 0, reps=500)
    fam = pw[pw["measure"] == "final"]
    assert len(fam) == 3 * 2 + 1 and fam["reference"].sum() == 6
    fig = fig_ablation(curves)
    labels = [ln.get_label() for ln in fig.axes[0].get_lines()]
    assert "HER" in labels and "CHER (curriculum)" in labels and len(labels) == 5


def test_a_permanently_failed_seed_is_dropped_with_a_warning(tmp_path):
    trials = paper_like(("FetchReach-v4",), ("her",), seeds=range(4))
    trials.append(TrialSpec(method="her", seeds=(4,), epochs_done=3))
    sw = make_sweep(tmp_path / "r", "fr", trials, epochs=8)
    res = load_sweeps(sw)
    # still running (no error): the configuration's final epoch is where the slowest seed is
    assert config_curves(res.frame)[0].epochs[-1] == 3
    failing = next(p for p in sw.iterdir() if p.is_dir() and "_4_" in p.name)
    (failing / "error.txt").write_text("TrainingError: epoch 4: non-finite critic loss")
    res = load_sweeps(sw)
    assert len(failed_runs(res.frame, res.sweeps[0].errored_trials)) == 1
    a = analyse(res, reps=100)[0]
    her = a.curves[0]
    assert her.epochs[-1] == 8 and len(her.runs) == 4
    assert any("dropped seed 4 of HER" in w and "epoch 3 of 8" in w for w in a.warnings)


def test_final_epochs_option_averages_the_last_k(tmp_path):
    sw = make_sweep(tmp_path / "r", "fr", paper_like(("FetchReach-v4",), ("her",)), epochs=6)
    res = load_sweeps(sw)
    one, three = (analyse(res, reps=100, final_epochs=k)[0] for k in (1, 3))
    runs = one.curves[0].runs
    assert one.summary["final_median"].iloc[0] == pytest.approx(np.median(runs[:, -1]))
    assert three.summary["final_median"].iloc[0] == pytest.approx(np.median(runs[:, -3:].mean(1)))
    assert main([str(sw), "--final-epochs", "0", "--tables-only"]) == 2


def test_four_hand_envs_are_two_by_two(tmp_path):
    sw = make_sweep(tmp_path / "r", "baselines", paper_like(HAND, ("her",), seeds=range(2)), epochs=3)
    fig = fig_curves(config_curves(load_sweeps(sw).frame))
    geo = {ax.get_subplotspec().get_geometry()[:2] for ax in fig.axes}
    assert geo == {(2, 2)} and len(fig.axes) == 4


@pytest.mark.exact
def test_the_exact_permutation_p_is_scipys_permutation_test():
    """Tied samples (success rates on a 0.1 grid): every split of the pooled values, as scipy counts them."""
    rng = np.random.default_rng(3)
    for n, m in ((5, 5), (6, 4), (7, 7)):
        x, y = np.round(rng.random(n), 1), np.round(rng.random(m), 1)
        want = sps.permutation_test((x, y), lambda a, b, axis: np.abs(stats._u_statistic(
            np.moveaxis(a, axis, -1), np.moveaxis(b, axis, -1)) - n * m / 2), permutation_type="independent",
            vectorized=True, alternative="greater", n_resamples=10**6).pvalue
        p, how = stats.mann_whitney_exact_p(x, y)
        assert how == "permutation (exact)" and p == pytest.approx(want, rel=1e-12)

"""analysis.pool (python -m analysis --pool NAME): several folders read as one sweep, each run once."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from analysis import AnalysisError, load_sweeps
from analysis.__main__ import main
from analysis.curves import config_curves
from analysis.pool import pool
from analysis.synthetic import TrialSpec, make_sweep, paper_like
from analysis.tables import summarize
from cher_sweep import metrics as M

ROOT = Path(__file__).resolve().parents[2]


def shifted(cfg, seed, epoch):
    """Another run of the same seed: 0.05·e + 0.01·s (folder B's copy, told apart from A's by its values)."""
    return 0.05 * epoch + 0.01 * seed


def test_seeds_of_one_configuration_in_two_folders_are_one_set(tmp_path):
    """Seeds 0–2 in one folder and 3–4 in another give the summary of one folder holding seeds 0–4."""
    a = make_sweep(tmp_path / "a", "look1", paper_like(methods=("her", "cher"), seeds=range(3)))
    b = make_sweep(tmp_path / "b", "look2", paper_like(methods=("her", "cher"), seeds=range(3, 5)))
    whole = make_sweep(tmp_path / "c", "whole", paper_like(methods=("her", "cher"), seeds=range(5)))
    pooled = pool(load_sweeps([a, b]), "both")
    assert [s.name for s in pooled.sweeps] == ["both"] and set(pooled.frame["sweep"]) == {"both"}
    got = summarize(config_curves(pooled.frame)).set_index("method")
    want = summarize(config_curves(load_sweeps(whole).frame)).set_index("method")
    assert (got["n_seeds"] == 5).all()
    for col in ("final_median", "final_q25", "final_q75", "auc_of_median"):
        assert got[col].to_dict() == pytest.approx(want[col].to_dict()), col
    assert pooled.warnings == []


def test_a_run_in_two_folders_counts_once_the_longest_copy(tmp_path):
    stopped = make_sweep(tmp_path / "a", "partial", [TrialSpec(method="her", seeds=(0, 1), epochs_done={0: 4})])
    full = make_sweep(tmp_path / "b", "look1", [TrialSpec(method="her", seeds=(0,))], curve=shifted)
    # The longer copy is kept whichever folder is named first.
    for order in ([stopped, full], [full, stopped]):
        res = pool(load_sweeps(order), "p")
        runs = res.frame.groupby("seed")["trial_dir"].unique()
        assert {s: list(t) for s, t in runs.items()} == {0: [str(next(full.glob("train_*")))],
                                                         1: [str(next(stopped.glob("train_*")))]}
        seed0 = res.frame[res.frame["seed"] == 0]
        assert list(seed0[M.EPOCH]) == list(range(1, 11))
        assert list(seed0[M.TEST_SUCCESS]) == pytest.approx([shifted({}, 0, e) for e in range(1, 11)])
        [w] = res.warnings  # the left-out stopped copy is neither "unfinished" nor a "missing" seed
        assert "her seed 0 is in 2 folders" in w and "(10 epochs)" in w and "(4 epochs)" in w


def test_equal_copies_the_folder_named_later_wins(tmp_path):
    a = make_sweep(tmp_path / "a", "old", [TrialSpec(method="her", seeds=(0,))])
    b = make_sweep(tmp_path / "b", "new", [TrialSpec(method="her", seeds=(0,))], curve=shifted)
    for order, want in (([a, b], b), ([b, a], a)):
        df = pool(load_sweeps(order), "p").frame
        assert set(df["trial_dir"]) == {str(next(want.glob("train_*")))}


def test_configurations_stay_apart(tmp_path):
    """Pooling joins seeds of one configuration only: CHER at λ0 = 2 is not CHER at λ0 = 1."""
    a = make_sweep(tmp_path / "a", "x", [TrialSpec(method="cher", seeds=(0, 1))])
    b = make_sweep(tmp_path / "b", "y", [TrialSpec(method="cher", seeds=(0, 1), cher={"lambda0": 2.0})])
    res = pool(load_sweeps([a, b]), "p")
    assert sorted(len(c.run_ids) for c in config_curves(res.frame)) == [2, 2]
    assert res.warnings == []


@pytest.mark.parametrize("name", ["../x", "a/b", "", ".", "-x"])
def test_a_bad_pool_name_is_one_line_and_writes_nothing(tmp_path, name):
    a = make_sweep(tmp_path / "a", "x", [TrialSpec(method="her", seeds=(0,))])
    with pytest.raises(AnalysisError, match=r"--pool: got"):
        pool(load_sweeps(a), name)
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "analysis", str(a), f"--pool={name}", "--out", str(out)],
                       cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and r.stderr.startswith("error: --pool: got")
    assert "Traceback" not in r.stderr and not out.exists()


def test_cli_writes_the_pooled_sweep_under_its_name(tmp_path):
    a = make_sweep(tmp_path / "a", "look1", paper_like(methods=("her", "cher"), seeds=range(3)))
    b = make_sweep(tmp_path / "b", "look2", paper_like(methods=("her", "cher"), seeds=range(3, 5)))
    out = tmp_path / "out"
    assert main([str(a), str(b), "--pool", "fig3", "--out", str(out), "--quiet", "--format", "csv"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["fig3"]
    main_csv = (out / "fig3" / "main.csv").read_text()
    assert (out / "fig3" / "curves.png").stat().st_size > 0 and main_csv.count("\n") >= 3


def recorded(plan: Path, n: int) -> None:
    """A looks.json in the shape analysis.decide writes, recording looks 1..n (their records aside)."""
    plan.mkdir(parents=True, exist_ok=True)
    (plan / "looks.json").write_text(json.dumps({"plan": "p.yaml", "plan_sha256": "0" * 64,
                                                 "looks": [{"look": k, "runs": {}, "hypotheses": []}
                                                           for k in range(1, n + 1)]}))


def test_pooling_a_plans_looks_warns_that_its_decision_is_the_plans(tmp_path):
    plan = tmp_path / "data" / "fig3_handreach"
    a = make_sweep(plan / "look1", "handreach_her", [TrialSpec(method="her", seeds=(0, 1))])
    b = make_sweep(plan / "look2", "handreach_her", [TrialSpec(method="her", seeds=(2, 3))])
    other = make_sweep(tmp_path / "data" / "handreach_calibration", "handreach_calibration",
                       [TrialSpec(method="her", seeds=(4,))])
    assert not [w for w in pool(load_sweeps([a, b, other]), "p").warnings if "plan" in w]  # no looks.json yet
    recorded(plan, 2)
    pooled = pool(load_sweeps([a, b, other]), "p")
    [w] = [w for w in pooled.warnings if "plan" in w]
    assert "pools the looks of plan fig3_handreach" in w and "decision.md" in w
    assert pooled.sweeps[0].decided_by == ("fig3_handreach",)
    assert not [w for w in pool(load_sweeps([other]), "p").warnings if "plan" in w]


def test_a_pool_of_a_plans_looks_makes_no_decisions_of_its_own(tmp_path):
    """The plan decides its pairs once; the pool's stats.md and pairwise.csv give no second verdict, while a pool
    of plain sweeps decides as any sweep does."""
    from analysis import report

    plan = tmp_path / "data" / "fig3_handreach"
    recorded(plan, 2)
    looks = [make_sweep(plan / f"look{k}", "arms", paper_like(methods=("her", "cher"), seeds=range(5 * k - 5, 5 * k)))
             for k in (1, 2)]
    plain = [make_sweep(tmp_path / f"plain{k}", "arms", paper_like(methods=("her", "cher"), seeds=range(5 * k - 5, 5 * k)))
             for k in (1, 2)]
    [of_plan] = report.analyse(pool(load_sweeps(looks), "p"), pair_reps=2000)
    [of_plain] = report.analyse(pool(load_sweeps(plain), "q"), pair_reps=2000)
    assert len(of_plain.pairwise) and of_plain.decisions
    assert not len(of_plan.pairwise) and not of_plan.decisions
    # none computed, yet comparisons.csv keeps its header, as a plain sweep's does
    assert not len(of_plan.comparisons) and list(of_plan.comparisons.columns) == list(of_plain.comparisons.columns)
    text = report.stats_text(of_plan)
    assert "No pairwise decisions here" in text and "plan `fig3_handreach`" in text and "Holm" not in text
    assert of_plan.summary["final_median"].tolist() == of_plain.summary["final_median"].tolist()


def test_a_look_not_recorded_yet_stays_out_of_the_pool_until_it_is(tmp_path):
    """A look under way has its finished trials committed one by one; the pool shows what the plan looked at."""
    plan = tmp_path / "data" / "fig3_handreach"
    looks = [make_sweep(plan / f"look{k}", "handreach_her", [TrialSpec(method="her", seeds=(2 * k - 2, 2 * k - 1))])
             for k in (1, 2, 3)]
    recorded(plan, 2)
    pooled = pool(load_sweeps(looks), "p")
    assert sorted(pooled.frame["seed"].unique()) == [0, 1, 2, 3]
    [w] = [w for w in pooled.warnings if "left out" in w]
    assert f"left out {looks[2]}" in w and "look 3 of plan fig3_handreach is not recorded yet" in w and "holds 2" in w
    recorded(plan, 3)
    pooled = pool(load_sweeps(looks), "p")
    assert sorted(pooled.frame["seed"].unique()) == [0, 1, 2, 3, 4, 5]
    assert not [w for w in pooled.warnings if "left out" in w]
    recorded(plan, 0)
    with pytest.raises(AnalysisError, match="every folder is a look its plan has not recorded yet"):
        pool(load_sweeps(looks), "p")


@pytest.mark.parametrize("text", ["{}", "[]", "not json", '{"looks": [{"look": 2}]}'])
def test_a_looks_json_that_decide_did_not_write_is_one_line(tmp_path, text):
    plan = tmp_path / "data" / "fig3_handreach"
    look = make_sweep(plan / "look1", "handreach_her", [TrialSpec(method="her", seeds=(0,))])
    (plan / "looks.json").write_text(text)
    with pytest.raises(AnalysisError, match=r"looks\.json: not a looks\.json analysis\.decide wrote") as e:
        pool(load_sweeps([look]), "p")
    assert "\n" not in str(e.value)

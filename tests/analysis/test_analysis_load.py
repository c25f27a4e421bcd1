"""analysis.load on synthetic Tune folders written to tmp_path (the layout of cher_sweep.run)."""

import math
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from analysis import AnalysisError, load_sweeps
from analysis.__main__ import main
from analysis.curves import config_curves
from analysis.load import load_snapshot, snapshot_files
from analysis.synthetic import TrialSpec, make_sweep, paper_like
from analysis.tables import summarize
from cher_sweep import metrics as M

ROOT = Path(__file__).resolve().parents[2]


def hand_curve(cfg, seed, epoch):
    """Seed s at epoch e: 0.1·(s + 1) + 0.01·e (HER); CHER +0.3."""
    return 0.1 * (seed + 1) + 0.01 * epoch + (0.3 if cfg["method"] == "cher" else 0.0)


def test_tidy_frame_columns_and_hand_computed_summary(tmp_path):
    sw = make_sweep(tmp_path, "fr", paper_like(methods=("her", "cher")), epochs=10, curve=hand_curve)
    res = load_sweeps(sw)
    df = res.frame
    assert len(df) == 2 * 5 * 10  # one row per (trial, seed, epoch)
    for c in ("sweep", "env", "method", "cher_variant", "lambda0", "eta", "fixed_lambda", "seed", "scale", "workers",
              M.EPOCH, M.ENV_STEPS, M.TEST_SUCCESS, M.TRAIN_SUCCESS, M.LAMBDA, "trial_dir"):
        assert c in df.columns, c
    her = df[df.method == "her"]
    assert her["cher_variant"].eq("").all() and her["lambda0"].isna().all() and her[M.LAMBDA].isna().all()
    assert df[df.method == "cher"]["lambda0"].eq(1.0).all()
    assert df[M.EPOCH].min() == 1 and df[M.EPOCH].max() == 10
    assert res.warnings == []

    s = summarize(config_curves(df)).set_index("method")
    # Final epoch 10: seeds give 0.2, 0.3, 0.4, 0.5, 0.6 → median 0.4, IQR [0.3, 0.5].
    assert s.loc["her", "final_median"] == pytest.approx(0.4)
    assert (s.loc["her", "final_q25"], s.loc["her", "final_q75"]) == pytest.approx((0.3, 0.5))
    # Median curve 0.3 + 0.01·e: best at epoch 10, AUC = mean over e = 1..10 = 0.355.
    assert s.loc["her", "best_median"] == pytest.approx(0.4) and s.loc["her", "best_epoch"] == 10
    assert s.loc["her", "auc_of_median"] == pytest.approx(0.355)
    assert pd.isna(s.loc["her", "epochs_to_0.5"])  # 0.3 + 0.01·e never reaches 0.5
    # CHER: 0.6 + 0.01·e reaches 0.5 at epoch 1, never 0.9 (max 0.7).
    assert s.loc["cher", "epochs_to_0.5"] == 1 and pd.isna(s.loc["cher", "epochs_to_0.9"])
    assert s.loc["cher", "best"] and not s.loc["her", "best"]
    assert (s["n_seeds"] == 5).all()


def test_seed_groups_one_trial_many_seeds(tmp_path):
    sw = make_sweep(tmp_path, "opt", [TrialSpec(method="cher", seeds=(0, 1, 2), cher={"lambda0": 0.3}),
                                       TrialSpec(method="cher", seeds=(0, 1, 2), cher={"lambda0": 2.0})], epochs=3)
    df = load_sweeps(sw).frame
    assert len(df) == 2 * 3 * 3
    cs = config_curves(df)
    assert [c.runs.shape for c in cs] == [(3, 3), (3, 3)]
    assert [c.label for c in cs] == ["CHER λ0=0.3", "CHER λ0=2"]


def test_half_finished_sweep_loads_with_its_warning(tmp_path):
    trials = paper_like(methods=("her", "cher"))
    trials[0].epochs_done = 4  # HER seed 0 stopped at epoch 4
    trials[7].epochs_done = 0  # a CHER trial that has not reported yet: curves.csv with the header only
    sw = make_sweep(tmp_path, "half", trials, epochs=10)
    (sw / "train_pending_99").mkdir()
    (sw / "train_pending_99" / "params.json").write_text("{}")
    res = load_sweeps(sw)
    text = " ".join(res.warnings)
    assert "1 of 9 runs (trial × seed) unfinished, at epoch 4–4 of 10" in text
    assert "have not reported an epoch" in text
    s = summarize(config_curves(res.frame)).set_index("method")
    assert s.loc["her", "final_epoch"] == 4 and "1/5 unfinished (epoch 4/10)" in s.loc["her", "note"]
    assert s.loc["cher", "n_seeds"] == 4 and "n<5" in s.loc["cher", "note"]


def test_running_sweep_partial_line_and_reappended_epoch(tmp_path):
    sw = make_sweep(tmp_path, "live", [TrialSpec(method="her", seeds=(0,))], epochs=5, curve=hand_curve)
    curves = next(sw.glob("train_*/curves.csv"))
    lines = curves.read_text().splitlines(keepends=True)
    redo = lines[-1].replace(",0.15,", ",0.99,")  # epoch 5 appended again after a restore: last wins
    assert redo != lines[-1]
    curves.write_text("".join(lines) + redo + lines[1][:17])  # then a line being written
    df = load_sweeps(sw).frame
    assert list(df[M.EPOCH]) == [1, 2, 3, 4, 5]
    assert df[M.TEST_SUCCESS].iloc[-1] == pytest.approx(0.99)


def test_fixed_lambda_inf_and_extra_varying_config_key(tmp_path):
    trials = [TrialSpec(method="cher", seeds=(s,), cher={"lambda_schedule": "fixed", "fixed_lambda": v})
              for v in (0.0, math.inf) for s in (0, 1)]
    trials += [TrialSpec(method="cher", seeds=(s,), extra={"cher": {"variant": "authors", "lambda0": 1.0, "eta": 1e-4,
                                                                    "lambda_schedule": "per_call_epoch_reset",
                                                                    "fixed_lambda": 1.0, "proximity": p}})
               for p in ("distance_penalty", "rbf_to_desired") for s in (0, 1)]
    res = load_sweeps(make_sweep(tmp_path, "fl", trials, epochs=2))
    fixed = res.frame["lambda_schedule"] == "fixed"
    assert set(res.frame.loc[fixed, "fixed_lambda"]) == {0.0, math.inf}
    assert res.frame.loc[~fixed, "fixed_lambda"].isna().all()  # empty unless the schedule is fixed
    assert res.extra_columns == ["cher.proximity"]
    labels = [c.label for c in config_curves(res.frame, config_columns=res.config_columns)]
    assert len(labels) == 4
    assert any("fixed λ=∞" in lab for lab in labels)
    assert any("proximity=rbf_to_desired" in lab for lab in labels)


def test_repeated_seed_in_one_configuration_counts_once(tmp_path):
    # A grid crossing method with cher.lambda0 trains HER once per λ0 value: same seeds, same run.
    trials = [TrialSpec(method="her", seeds=(s,), extra={"cher": {"lambda0": v}}) for v in (0.0, 1.0) for s in range(5)]
    res = load_sweeps(make_sweep(tmp_path, "grid", trials, epochs=2))
    assert res.extra_columns == []  # cher.* does not apply to HER
    (c,) = config_curves(res.frame, config_columns=res.config_columns)
    assert c.runs.shape == (5, 2) and c.n_repeated_seeds == 5
    from analysis.tables import seed_warnings
    assert "counted once" in " ".join(seed_warnings([c]))


def test_snapshots(tmp_path):
    sw = make_sweep(tmp_path, "snap", [TrialSpec(env="HandReach-v3", method="cher", seeds=(3,))], epochs=4,
                    snapshot_epochs=(1, 4))
    row = load_sweeps(sw).frame.iloc[0]
    files = snapshot_files(row["trial_dir"], 3)
    assert list(files) == [1, 4]
    s = load_snapshot(files[4])
    assert s["epoch"] == 4 and s["candidates"].shape == (128, 15) and s["selected"].dtype == bool
    assert s["desired"].shape == (128, 15) and s["selected"].sum() == 64


def test_storage_folder_expands_to_its_sweeps(tmp_path):
    make_sweep(tmp_path, "a", [TrialSpec()], epochs=2)
    make_sweep(tmp_path, "b", [TrialSpec(method="cher")], epochs=2)
    res = load_sweeps(tmp_path)
    assert [s.name for s in res.sweeps] == ["a", "b"] and set(res.frame["sweep"]) == {"a", "b"}


def test_detects_tune_folder_by_trial_dirs_alone(tmp_path):
    sw = make_sweep(tmp_path, "notune", [TrialSpec()], epochs=2, tune_files=False)
    assert not list(sw.glob("experiment_state-*.json"))
    assert len(load_sweeps(sw).frame) == 2


@pytest.mark.parametrize("case,msg", [
    ("missing", "no such folder"),
    ("empty", "empty folder"),
    ("not_tune", "not a Tune experiment folder"),
    ("file", "not a folder"),
    ("no_results", "no results yet"),
])
def test_bad_folder_is_one_line_and_exit_2(tmp_path, capsys, case, msg):
    p = tmp_path / case
    if case == "empty":
        p.mkdir()
    elif case == "not_tune":
        (p / "sub").mkdir(parents=True)
        (p / "notes.txt").write_text("hello")
    elif case == "file":
        p.write_text("x")
    elif case == "no_results":
        (p / "train_0").mkdir(parents=True)
        (p / "experiment_state-x.json").write_text("{}")
        (p / "train_0" / "params.json").write_text("{}")
    with pytest.raises(AnalysisError, match=msg):
        load_sweeps(p)
    assert main([str(p), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {p}: ") and msg in err[0]


def test_cli_subprocess_error_has_no_traceback(tmp_path):
    r = subprocess.run([sys.executable, "-m", "analysis", str(tmp_path / "nope")], cwd=ROOT, capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2
    assert r.stderr.strip() == f"error: {tmp_path / 'nope'}: no such folder"
    assert "Traceback" not in r.stderr


def test_analysis_never_imports_torch_or_ray(tmp_path):
    """Nor the learner or the sweep layer: only cher_sweep's stdlib contract (config, metrics, uri)."""
    code = ("import sys, analysis.load, analysis.stats, analysis.curves, analysis.tables, analysis.render, analysis.plots, "
            "analysis.report, analysis.claims, analysis.__main__; "
            "bad = [m for m in sys.modules if m.split('.')[0] in ('torch', 'ray') "
            "or m.startswith(('cher_sweep.learner', 'cher_sweep.sweep'))]; print(bad); sys.exit(1 if bad else 0)")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr


def test_core_seconds_are_cpu_time_where_recorded_else_wall_time():
    """load.core_s: a run's cost in core time; runs that predate cpu_time_s fall back to time_s, row by row."""
    from analysis.load import core_s

    df = pd.DataFrame({M.TIME_S: [10.0, 20.0, 30.0], M.CPU_TIME_S: [4.0, float("nan"), 9.0]})
    assert core_s(df).tolist() == [4.0, 20.0, 9.0]
    assert core_s(df.drop(columns=[M.CPU_TIME_S])).tolist() == [10.0, 20.0, 30.0]

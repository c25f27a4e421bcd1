"""python -m cher_sweep.reproduce: a run trained again gives its recorded curve, and a run that does not is
named with where it first differs."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from cher_sweep import metrics as M
from cher_sweep.config import TrainConfig
from cher_sweep.learner import reproduce as R
from cher_sweep.learner.train import machine, run_training

ROOT = Path(__file__).resolve().parents[2]


def _record(folder: Path, cfg: TrainConfig) -> Path:
    """A trial folder as the trainable writes one: provenance.json's train_configs and curves.csv."""
    folder.mkdir(parents=True)
    (folder / "provenance.json").write_text(M.to_json({"train_configs": {str(cfg.seed): cfg.to_dict()},
                                                       "diverged": []}))
    rows = [{M.SEED: cfg.seed, **h} for h in run_training(cfg)]
    with open(folder / "curves.csv", "w", newline="") as f:
        w = csv.DictWriter(f, list(rows[0]))
        w.writeheader()
        w.writerows({k: M.csv_cell(v) for k, v in r.items()} for r in rows)
    return folder


def _tiny(seed: int = 3) -> TrainConfig:
    return TrainConfig.from_dict({"env": "FetchReach-v4", "method": "cher", "scale": "smoke", "epochs": 3,
                                  "cycles": 2, "batches": 3, "test_rollouts": 1, "seed": seed})


def test_a_run_retrains_to_its_record_and_a_changed_cell_is_found(tmp_path, capsys):
    trial = _record(tmp_path / "sweep" / "t1", _tiny())
    assert R.main([str(trial)]) == 0
    assert capsys.readouterr().out.strip() == f"{trial} seed 3: the same curve"
    assert R.main([str(tmp_path / "sweep")]) == 0  # a folder of trials: each of them
    capsys.readouterr()
    rows = list(csv.DictReader((trial / "curves.csv").open()))
    was = rows[1][M.TEST_MEAN_Q]
    rows[1][M.TEST_MEAN_Q] = repr(float(was) + 1e-7)
    rows[2][M.TIME_S] = "999"  # a clock: differs between any two runs, never compared
    with open(trial / "curves.csv", "w", newline="") as f:
        w = csv.DictWriter(f, list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    (trial.parent / "sweep.json").write_text(json.dumps({"git_commit": "0123456789abcdef0123"}))
    assert R.main([str(trial)]) == 1
    out = capsys.readouterr().out.strip()
    assert out.startswith(f"{trial} seed 3: differs: epoch 2: {M.TEST_MEAN_Q} is {was}, recorded "
                          f"{rows[1][M.TEST_MEAN_Q]} (trained at git commit 0123456789ab; "), out
    assert out.endswith("its machine is not recorded (a run from before provenance.json recorded it))"), out


def test_a_run_still_training_is_compared_on_the_epochs_it_has(tmp_path, capsys):
    """A Tune trial folder mid-sweep records fewer epochs than its config: those are retrained and compared,
    and the line says so; a changed cell in them is still found."""
    trial = _record(tmp_path / "t", _tiny(seed=4))
    with open(trial / "curves.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    def write(rs):
        with open(trial / "curves.csv", "w", newline="") as f:
            w = csv.DictWriter(f, list(rows[0]))
            w.writeheader()
            w.writerows(rs)
    write(rows[:2])
    assert R.main([str(trial)]) == 0
    assert capsys.readouterr().out.strip() == f"{trial} seed 4: the same curve (epochs 1–2 of 3: all it has so far)"
    assert R.main([str(trial), "--epochs", "1"]) == 0  # asked for no more than it has: no note
    assert capsys.readouterr().out.strip() == f"{trial} seed 4: the same curve"
    write([{**rows[0], M.TEST_SUCCESS: "0.5"}, rows[1]])
    assert R.main([str(trial)]) == 1
    assert f"seed 4: differs: epoch 1: {M.TEST_SUCCESS} is " in capsys.readouterr().out


def test_a_differing_run_says_whether_its_cpu_was_of_this_kind():
    here = {"arch": "x86_64", "cpu": "AMD EPYC", "torch_kernels": "AVX2"}
    assert R.machine_words(None, here).startswith("its machine is not recorded")
    assert R.machine_words(dict(here), here) == "on a machine of this kind (AMD EPYC, torch kernels AVX2): the code differs"
    assert R.machine_words({**here, "cpu": "Intel Xeon", "torch_kernels": "AVX512"}, here) == (
        "trained on Intel Xeon, torch kernels AVX512; this is AMD EPYC, torch kernels AVX2: their floats may "
        "round differently")
    assert set(machine()) == set(here) and all(isinstance(v, str) for v in machine().values())


def test_the_first_epochs_alone_are_the_first_epochs_of_the_whole_run(tmp_path, capsys):
    """--epochs N compares a prefix: nothing in an epoch depends on how many epochs follow it."""
    trial = _record(tmp_path / "t", _tiny(seed=5))
    assert R.main([str(trial), "--epochs", "2"]) == 0
    assert capsys.readouterr().out.strip().endswith("seed 5: the same curve")
    assert R.main([str(trial), "--epochs", "7"]) == 0  # more than the run had: the run's own
    capsys.readouterr()


@pytest.mark.parametrize("case, says", [
    ("missing", "no such folder"),
    ("empty", "no provenance.json in it or in its subfolders"),
    ("bad-json", "cannot read its run (JSONDecodeError"),
    ("bad-config", "train_configs"),
    ("no-seed-column", "cannot read its run (KeyError: 'seed')"),
])
def test_a_folder_without_a_run_is_one_line_before_any_training(tmp_path, capsys, case, says):
    good = _record(tmp_path / "good", _tiny())
    d = tmp_path / "t"
    if case != "missing":
        d.mkdir()
    if case == "bad-json":
        (d / "provenance.json").write_text("{")
    elif case == "bad-config":
        (d / "provenance.json").write_text(json.dumps({"train_configs": {"0": {"epochs": -1}}}))
        (d / "curves.csv").write_text("seed,epoch\n")
    elif case == "no-seed-column":
        (d / "provenance.json").write_text((good / "provenance.json").read_text())
        (d / "curves.csv").write_text("epoch\n1\n")
    assert R.main([str(good), str(d)]) == 2
    out, err = capsys.readouterr()
    assert out == "", out  # the good run before it was not trained: every folder is read first
    [line] = err.strip().splitlines()
    assert line.startswith("error: ") and str(d) in line and says in line, line
    if case == "bad-config":
        assert "provenance.json: train_configs.0.epochs: got -1; allowed: " in line, line


def test_the_command_line_says_a_mistake_without_a_traceback(tmp_path):
    p = subprocess.run([sys.executable, "-m", "cher_sweep.reproduce", str(tmp_path / "nope")],
                       capture_output=True, text=True)
    assert p.returncode == 2 and p.stderr == f"error: {tmp_path / 'nope'}: no such folder\n", p.stderr


# One committed run per code path the plans' FetchReach arms train: CHER at the authors' defaults, HER, a
# fixed λ = ∞, and the paper variant (the equations as the paper writes them). A change to the learner that
# alters a curve fails here, before a plan in progress mixes runs of two codes in its pairs.
COMMITTED = [
    "tuned_fetchreach/look1/fetchreach_cher/cher_FetchReach_s7000_21d94_00000",
    "fig2a_fetchreach/look1/fetchreach_her/her_FetchReach_s1000_43a78_00000",
    "fig5_spread_fetchreach/look1/fetchreach_cher_fixed_inf/cher_FetchReach_s5000_d1c1d_00000",
    "b5_fetchreach/look1/fetchreach_b5_paper/cher_FetchReach_s6000_2bdb3_00000",
]


@pytest.mark.slow
@pytest.mark.parametrize("trial", COMMITTED)
def test_committed_plan_runs_retrain_to_their_recorded_curves(trial, capsys):
    path = ROOT / "reports" / "data" / trial
    assert R.main([str(path), "--epochs", "3"]) == 0, capsys.readouterr().out
    assert capsys.readouterr().out.strip().endswith("the same curve")


@pytest.mark.slow
def test_a_committed_handreach_run_of_the_plan_still_taking_seeds_retrains_to_its_first_epoch(capsys):
    """handreach_ablations pairs runs trained in several sessions: its look-1 CHER run, trained before the
    later looks' code, must still come out the same (one epoch, about 3.5 core-min)."""
    path = ROOT / "reports/data/handreach_ablations/look1/handreach_cher/cher_HandReach_s100_2718a_00000"
    assert R.main([str(path), "--epochs", "1"]) == 0, capsys.readouterr().out
    assert capsys.readouterr().out.strip().endswith("seed 100: the same curve")

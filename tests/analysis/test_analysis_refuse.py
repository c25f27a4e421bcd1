"""Impossible data is refused, never ranked: each case on a temporary copy of a few
committed FetchReach runs (reports/data/fetchreach), one error line naming the file, column, epoch and
value, exit status 2 from both CLIs."""

import csv
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from analysis import AnalysisError, load_sweeps
from analysis.__main__ import main as analysis_main
from analysis.claims import main as claims_main
from cher_sweep import metrics as M

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "reports" / "data" / "fetchreach"


@pytest.fixture
def sweep(tmp_path):
    """sweep.json and seeds 0-2 of each method: enough for the tables and the Fig. 2a claim."""
    out = tmp_path / "fetchreach"
    out.mkdir()
    shutil.copy(DATA / "sweep.json", out)
    for method in ("cher", "her", "herebp", "ddpg"):
        for s in range(3):
            (src,) = DATA.glob(f"{method}_FetchReach_s{s}_*")
            shutil.copytree(src, out / src.name)
    return out


def trials(sweep, method="cher"):
    return sorted(sweep.glob(f"{method}_FetchReach_s*"))


def edit_cell(trial, column, value, epoch=None):
    """Set ``column`` to ``value`` in the row of ``epoch`` (default: the last) of trial/curves.csv."""
    path = trial / "curves.csv"
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    head, body = rows[0], rows[1:]
    row = body[-1] if epoch is None else next(r for r in body if r[head.index(M.EPOCH)] == str(epoch))
    row[head.index(column)] = value
    with open(path, "w", newline="") as f:
        csv.writer(f, lineterminator="\n").writerows(rows)
    return path


def refused(sweep, capsys):
    """Both CLIs exit 2 with one line on stderr and write nothing else; returns that line."""
    assert analysis_main([str(sweep), "--out", str(sweep.parent / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert claims_main([str(sweep)]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == err, "the claims CLI says the same"
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert not (sweep.parent / "out").exists()
    return lines[0]


def test_the_untouched_copy_loads(sweep, capsys):
    res = load_sweeps(sweep)
    assert res.frame[["trial_dir", "seed"]].drop_duplicates().shape[0] == 12 and res.warnings == []
    assert claims_main([str(sweep)]) == 0


@pytest.mark.parametrize("value", ["7", "inf", "-5"])
def test_an_impossible_rate_in_every_cher_run_is_refused(sweep, capsys, value):
    for t in trials(sweep):
        edit_cell(t, M.TEST_SUCCESS, value)
    line = refused(sweep, capsys)
    first = trials(sweep)[0] / "curves.csv"
    assert line == (f"error: {first}: {M.TEST_SUCCESS} = {float(value):g} at epoch 5 (seed 0) is impossible; "
                    f"allowed: a rate in [0, 1]")


def test_nan_in_a_finished_runs_last_epoch_is_refused_not_read_as_unfinished(sweep, capsys):
    path = edit_cell(trials(sweep)[1], M.TEST_SUCCESS, "nan")
    line = refused(sweep, capsys)
    assert line == (f"error: {path}: {M.TEST_SUCCESS} is empty at epoch 5 (seed 1); every epoch of a run reports "
                    f"it (a rate in [0, 1])")


@pytest.mark.parametrize("column, value, allowed", [
    (M.ENV_STEPS, "-200", "a number ≥ 0"),
    (M.TRAIN_SUCCESS, "1.5", "a rate in [0, 1]"),
    (M.TIME_S, "-inf", "a number ≥ 0"),
    (M.TEST_MEAN_Q, "inf", "a number"),
    (M.EPOCH, "4.5", "an integer ≥ 1"),
    ("lambda0", "-1", "a number ≥ 0"),
])
def test_other_bounded_columns(sweep, capsys, column, value, allowed):
    path = edit_cell(trials(sweep)[0], column, value, epoch=4)
    line = refused(sweep, capsys)
    at = "epoch 4.5" if column == M.EPOCH else "epoch 4"
    assert line == f"error: {path}: {column} = {float(value):g} at {at} (seed 0) is impossible; allowed: {allowed}"


def test_an_epoch_past_the_plan_is_refused(sweep, capsys):
    path = edit_cell(trials(sweep, "her")[0], M.EPOCH, "6")
    assert refused(sweep, capsys) == f"error: {path}: epoch = 6 at epoch 6 (seed 0) is past epochs_planned = 5"


def test_a_non_numeric_cell_is_one_line_not_a_traceback(sweep, capsys):
    path = edit_cell(trials(sweep)[2], M.TEST_SUCCESS, "0.4O", epoch=3)
    assert refused(sweep, capsys) == f"error: {path}: {M.TEST_SUCCESS} = '0.4O' at epoch 3 (seed 2) is not a number"


def test_a_missing_provenance_json_is_refused(sweep, capsys):
    (trials(sweep)[0] / "provenance.json").unlink()
    line = refused(sweep, capsys)
    assert line.startswith(f"error: {trials(sweep)[0] / 'provenance.json'}: missing, but its curves.csv has 5 rows "
                           f"(seed 0); without it the trial's configuration is unknown")


@pytest.mark.parametrize("text, says", [('{"seeds": [0], "train_confi', "not valid JSON"),
                                        ("[]", "not a provenance record"),
                                        ('{"seeds": [0]}', "not a provenance record")])
def test_a_corrupt_provenance_json_is_refused(sweep, capsys, text, says):
    pj = trials(sweep)[1] / "provenance.json"
    pj.write_text(text)
    assert refused(sweep, capsys).startswith(f"error: {pj}: {says}")


def test_an_env_column_that_disagrees_with_provenance_is_refused(sweep, capsys):
    t = trials(sweep)[0]
    (t / "curves.csv").write_text((t / "curves.csv").read_text().replace("FetchReach-v4", "FetchReach-v3"))
    line = refused(sweep, capsys)
    assert line == (f"error: {t / 'curves.csv'}: env = FetchReach-v3 at epoch 1 (seed 0), but "
                    f"{t / 'provenance.json'} has env = FetchReach-v4")


def test_a_cher_setting_that_disagrees_with_provenance_is_refused(sweep):
    t = trials(sweep)[2]
    p = json.loads((t / "provenance.json").read_text())
    p["train_configs"]["2"]["cher"]["lambda0"] = 0.0
    (t / "provenance.json").write_text(json.dumps(p))
    with pytest.raises(AnalysisError, match=r"curves\.csv: lambda0 = 1 at epoch 1 \(seed 2\), but .*provenance\.json "
                                            r"has train_configs\.2\.cher\.lambda0 = 0$"):
        load_sweeps(sweep)


def test_a_seed_provenance_does_not_list_is_refused(sweep):
    t = trials(sweep, "her")[0]
    (t / "curves.csv").write_text((t / "curves.csv").read_text().replace(",0,laptop,", ",7,laptop,"))
    with pytest.raises(AnalysisError, match=r"curves\.csv: seed 7 at epoch 1 is not a seed of .*provenance\.json"):
        load_sweeps(sweep)


def test_the_claims_cli_in_its_own_process_prints_no_traceback(sweep):
    edit_cell(trials(sweep)[0], M.TEST_SUCCESS, "oops")
    p = subprocess.run([sys.executable, "-m", "analysis.claims", str(sweep)], cwd=ROOT, capture_output=True, text=True)
    assert p.returncode == 2 and p.stdout == ""
    assert p.stderr.count("\n") == 1 and "Traceback" not in p.stderr and "is not a number" in p.stderr


@pytest.mark.parametrize("readme, want", [
    ("missing.md", r"^error: --readme \S+missing\.md: No such file or directory; allowed: an existing file with the answer"),
    ("no_markers.md", r"^error: --readme \S+no_markers\.md: no <!-- answer:begin --> … <!-- answer:end --> markers to "
                      r"write between$")])
def test_a_readme_the_claims_cli_cannot_write_is_one_line_and_left_as_it_was(sweep, capsys, readme, want):
    """A --readme that is not there, or has no markers, is refused before the sweeps load (the broken cell
    below is not what it reports), in one line, and a README without markers is not written."""
    edit_cell(trials(sweep)[0], M.TEST_SUCCESS, "oops")
    path = sweep.parent / readme
    if readme == "no_markers.md":
        path.write_text("# my notes\n")
    assert claims_main([str(sweep), "--readme", str(path)]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and len(captured.err.splitlines()) == 1, captured.err
    assert re.match(want, captured.err.strip()), captured.err
    assert path.read_text() == "# my notes\n" if path.exists() else readme == "missing.md"
    assert not (sweep.parent / "claims").exists()

"""python -m analysis.export never deletes or writes into what it exports, and replaces an earlier
copy only once the new one is whole."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from analysis.export import main as export
from analysis.synthetic import make_sweep, paper_like

ROOT = Path(__file__).resolve().parents[2]


def sweep(root: Path, name: str = "X") -> Path:
    return make_sweep(root, name, paper_like(methods=("her", "cher"), seeds=range(2)), epochs=3)


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(f.relative_to(folder)): f.read_bytes() for f in sorted(folder.rglob("*")) if f.is_file()}


def test_the_reported_case_exporting_a_sweep_into_its_own_folder_keeps_it(tmp_path):
    src = sweep(tmp_path)
    before = snapshot(src)
    assert len(before) > 10
    r = subprocess.run([sys.executable, "-m", "analysis.export", str(src), "--to", str(tmp_path)],
                       cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    err = r.stderr.strip()
    assert "\n" not in err and err.startswith(f"error: --to {tmp_path}: ") and "is the sweep" in err, err
    assert snapshot(src) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["X"]  # no temporary folder left either


@pytest.mark.parametrize("case", ["to-the-source", "to-inside-the-source", "copy-holds-the-source",
                                  "through-a-symlink", "two-sweeps-one-name", "copy-is-another-source",
                                  "a-file", "under-a-file"])
def test_destinations_that_would_delete_or_write_into_a_source_are_refused(tmp_path, capsys, case):
    if case == "copy-holds-the-source":  # DIR/X/X exported to DIR: its copy DIR/X is the folder holding it
        sources = [sweep(tmp_path / "X")]
        to = tmp_path
    else:
        sources = [sweep(tmp_path / "a")]
        to = {"to-the-source": sources[0], "to-inside-the-source": sources[0] / "copies",
              "through-a-symlink": tmp_path / "link", "two-sweeps-one-name": tmp_path / "out",
              "copy-is-another-source": tmp_path / "b", "a-file": tmp_path / "f",
              "under-a-file": tmp_path / "f" / "sub"}[case]
        if case in ("a-file", "under-a-file"):  # was "[Errno 17] File exists", exit 1, after the checks
            (tmp_path / "f").write_text("mine")
        if case == "through-a-symlink":
            to.symlink_to(tmp_path / "a")
        if case in ("two-sweeps-one-name", "copy-is-another-source"):
            sources.append(sweep(tmp_path / "b"))
    before = {s: snapshot(s) for s in sources}
    assert export([*map(str, sources), "--to", str(to)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith(f"error: --to {to}: "), err
    assert {s: snapshot(s) for s in sources} == before
    assert not (tmp_path / "out").exists() and not (sources[0] / "copies").exists()
    if case in ("a-file", "under-a-file"):
        why = "not a folder" if case == "a-file" else f"{tmp_path / 'f'} is not a folder"
        assert err == f"error: --to {to}: {why}; allowed: a folder this user can create or write", err
        assert (tmp_path / "f").read_text() == "mine"


def test_a_failure_midway_leaves_the_earlier_copy_as_it_was(tmp_path, capsys):
    src = sweep(tmp_path / "runs")
    out = tmp_path / "data"
    assert export([str(src), "--to", str(out)]) == 0
    first = snapshot(out / "X")
    assert "sweep.json" in first and len(first) > 5
    trials = sorted(p for p in src.iterdir() if (p / "curves.csv").exists())
    # A stale trial of the earlier copy does not survive a successful export ...
    (out / "X" / "stale_trial").mkdir()
    (out / "X" / "stale_trial" / "curves.csv").write_text("epoch\n1\n")
    assert export([str(src), "--to", str(out)]) == 0
    assert snapshot(out / "X") == first
    # ... and an export that fails midway (a trial's error.txt that cannot be copied) changes nothing.
    (trials[-1] / "error.txt").mkdir()
    assert export([str(src), "--to", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith(f"error: exporting {src}: ") and "left as it was" in err, err
    assert snapshot(out / "X") == first
    assert sorted(p.name for p in out.iterdir()) == ["X"]


def test_finished_only_copies_the_trials_every_seed_of_which_reached_its_planned_epochs(tmp_path):
    from analysis.synthetic import TrialSpec

    src = make_sweep(tmp_path / "results", "X", [
        TrialSpec(method="her", seeds=(0,)),                                # finished
        TrialSpec(method="cher", seeds=(1,), epochs_done=2),                # at epoch 2 of 3
        TrialSpec(method="ddpg", seeds=(2, 3), epochs_done={2: 3, 3: 1}),   # one seed of two finished
        TrialSpec(method="herebp", seeds=(4,), epochs_done=0),              # listed, no epoch yet
    ], epochs=3)
    # A running trial's half-written last line is not an epoch.
    her = next(p for p in src.iterdir() if "method=her_" in p.name)
    with open(her / "curves.csv", "a") as f:
        f.write("X,abc")
    assert export([str(src), "--to", str(tmp_path / "a"), "--finished-only"]) == 0
    assert sorted(p.name for p in (tmp_path / "a" / "X").iterdir()) == sorted(["sweep.json", her.name])
    assert export([str(src), "--to", str(tmp_path / "b")]) == 0  # without it: every trial with a curves.csv
    assert len([p for p in (tmp_path / "b" / "X").iterdir() if p.is_dir()]) == 4


def test_merge_keeps_the_earlier_copys_trials_the_sweep_lacks(tmp_path):
    from analysis.synthetic import TrialSpec

    a = make_sweep(tmp_path / "one", "X", [TrialSpec(method="her", seeds=(0,)), TrialSpec(method="cher", seeds=(1,))])
    b = make_sweep(tmp_path / "two", "X", [TrialSpec(method="ddpg", seeds=(2,))], seed=1)
    out = tmp_path / "data"
    assert export([str(a), "--to", str(out)]) == 0
    before = snapshot(out / "X")
    assert export([str(b), "--to", str(out), "--merge"]) == 0
    trials = lambda d: sorted(p.name for p in d.iterdir() if p.is_dir())  # noqa: E731
    assert trials(out / "X") == sorted(trials(a) + trials(b))
    after = snapshot(out / "X")
    assert all(after[k] == v for k, v in before.items() if k != "sweep.json")  # a's trials kept as they were
    assert export([str(b), "--to", str(out)]) == 0  # without --merge the copy is b's alone
    assert trials(out / "X") == trials(b)


def _record(folder: Path, commit: str, created: str) -> None:
    r = json.loads((folder / "sweep.json").read_text())
    (folder / "sweep.json").write_text(json.dumps(dict(r, git_commit=commit, created=created)))


def test_a_merged_copy_records_every_part_its_trials_came_from(tmp_path):
    """The merged sweep.json keeps each part's commit, creation time and seeds, and the seeds' union; the
    part just exported is the top-level record; exporting the same part again adds nothing."""
    from analysis.synthetic import TrialSpec

    a = make_sweep(tmp_path / "one", "X", [TrialSpec(method="her", seeds=(100, 101))])
    b = make_sweep(tmp_path / "two", "X", [TrialSpec(method="her", seeds=(104,))], seed=1)
    _record(a, "a" * 40, "2026-12-21T23:56:34+0000")
    _record(b, "b" * 40, "2026-12-23T19:10:59+0000")
    out = tmp_path / "data"
    for _ in range(2):  # one part, merged again: its record as a plain export writes it
        assert export([str(a), "--to", str(out), "--merge"]) == 0
        assert json.loads((out / "X" / "sweep.json").read_text()) == json.loads((a / "sweep.json").read_text())
    for _ in range(2):
        assert export([str(b), "--to", str(out), "--merge"]) == 0
        r = json.loads((out / "X" / "sweep.json").read_text())
        assert [(p["git_commit"][0], p["created"][:10], p["seeds"]) for p in r["parts"]] == [
            ("a", "2026-12-21", [100, 101]), ("b", "2026-12-23", [104])]
        assert r["spec"]["seeds"] == [100, 101, 104] and r["git_commit"] == "b" * 40
    c = make_sweep(tmp_path / "three", "X", [TrialSpec(method="her", seeds=(105,))], seed=2)
    _record(c, "c" * 40, "2026-12-24T00:00:00+0000")
    assert export([str(c), "--to", str(out), "--merge"]) == 0
    r = json.loads((out / "X" / "sweep.json").read_text())
    assert [p["git_commit"][0] for p in r["parts"]] == ["a", "b", "c"] and r["spec"]["seeds"] == [100, 101, 104, 105]
    from analysis.load import load_sweeps
    from analysis.report import _commits
    a12, b12, c12 = "a" * 12, "b" * 12, "c" * 12
    assert _commits(load_sweeps(out / "X").sweeps[0].meta) == (
        f"; git commits {a12} (seeds 100, 101), {b12} (seeds 104), {c12} (seeds 105)")
    assert export([str(c), "--to", str(out)]) == 0  # replaced whole: c's record alone
    assert "parts" not in json.loads((out / "X" / "sweep.json").read_text())


@pytest.mark.parametrize("merge", [[], ["--merge"]])
def test_a_folder_that_is_no_earlier_export_is_never_replaced(tmp_path, capsys, merge):
    """The reported case: <to>/<sweep name> holding a note and a source tree is refused, with or without
    --merge, and left as it was; an earlier export (sweep.json, trial folders of export files) is replaced."""
    src = sweep(tmp_path / "runs", "fetchreach_lambda0")
    home = tmp_path / "H"
    (home / "fetchreach_lambda0" / "src").mkdir(parents=True)
    (home / "fetchreach_lambda0" / "NOTES.txt").write_text("x")
    (home / "fetchreach_lambda0" / "src" / "main.py").write_text("print(1)")
    before = snapshot(home)
    assert export([str(src), "--to", str(home), *merge]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "holds 'NOTES.txt', which an export does not write" in err, err
    assert snapshot(home) == before
    # a trial folder with a file an export does not write is no export's either
    (home / "fetchreach_lambda0" / "NOTES.txt").unlink()
    shutil.rmtree(home / "fetchreach_lambda0" / "src")
    assert export([str(src), "--to", str(home), *merge]) == 0
    trial = next(p for p in (home / "fetchreach_lambda0").iterdir() if p.is_dir())
    (trial / "notes.md").write_text("mine")
    assert export([str(src), "--to", str(home), *merge]) == 2
    assert (trial / "notes.md").read_text() == "mine"
    # another sweep's export under this name is not this sweep's
    (trial / "notes.md").unlink()
    (home / "fetchreach_lambda0" / "sweep.json").write_text('{"name": "other"}')
    assert export([str(src), "--to", str(home), *merge]) == 2
    assert "is sweep 'other''s" in capsys.readouterr().err


def test_a_link_in_the_source_is_left_out_not_followed(tmp_path, capsys):
    src = sweep(tmp_path / "runs")
    outside = tmp_path / "secret.txt"
    outside.write_text("host secret")
    trial = next(p for p in src.iterdir() if (p / "curves.csv").exists())
    (trial / "error.txt").symlink_to(outside)
    (src / "linked_trial").symlink_to(trial)
    assert export([str(src), "--to", str(tmp_path / "out")]) == 0
    err = capsys.readouterr().err
    assert f"not exported: {trial / 'error.txt'} is a symbolic link" in err and "linked_trial" in err
    copied = snapshot(tmp_path / "out" / "X")
    assert not any(v == b"host secret" for v in copied.values())
    assert not (tmp_path / "out" / "X" / "linked_trial").exists()


def test_finished_only_keeps_diverged_and_errored_trials_with_their_error(tmp_path):
    """A diverged seed (provenance.json's "diverged") and an errored trial (error.txt) are data: they are
    exported as they are, so the committed copy keeps what went wrong."""
    import json

    from analysis.synthetic import TrialSpec

    src = make_sweep(tmp_path / "results", "X", [
        TrialSpec(method="her", seeds=(0,)),
        TrialSpec(method="cher", seeds=(1,), epochs_done=1),   # diverged at epoch 1 of 3
        TrialSpec(method="ddpg", seeds=(2,), epochs_done=2),   # errored at epoch 2
        TrialSpec(method="herebp", seeds=(3,), epochs_done=2),  # still running
    ], epochs=3)
    by = {m: next(p for p in src.iterdir() if f"method={m}_" in p.name) for m in ("her", "cher", "ddpg", "herebp")}
    prov = json.loads((by["cher"] / "provenance.json").read_text())
    prov["diverged"] = [{"seed": 1, "epoch": 1, "reason": "non-finite critic loss"}]
    (by["cher"] / "provenance.json").write_text(json.dumps(prov))
    (by["ddpg"] / "error.txt").write_text("RuntimeError: boom")
    assert export([str(src), "--to", str(tmp_path / "a"), "--finished-only"]) == 0
    got = sorted(p.name for p in (tmp_path / "a" / "X").iterdir() if p.is_dir())
    assert got == sorted(by[m].name for m in ("her", "cher", "ddpg"))
    assert (tmp_path / "a" / "X" / by["ddpg"].name / "error.txt").read_text() == "RuntimeError: boom"


def test_a_sweep_with_no_finished_trial_writes_nothing(tmp_path, capsys):
    """A running sweep's first export, before any trial finished, writes no folder of a sweep.json alone (which
    no reader accepts) and leaves an earlier copy as it was."""
    from analysis.synthetic import TrialSpec

    src = make_sweep(tmp_path / "s", "X", [TrialSpec(method="her", seeds=(0,))], epochs=3)
    for t in src.iterdir():
        if t.is_dir():
            (t / "curves.csv").write_text((t / "curves.csv").read_text().splitlines()[0] + "\n")  # no epoch yet
    out = tmp_path / "data"
    assert export([str(src), "--to", str(out), "--finished-only"]) == 0
    assert "nothing to export" in capsys.readouterr().err and not (out / "X").exists()
    done = make_sweep(tmp_path / "d", "X", [TrialSpec(method="cher", seeds=(1,))], epochs=3)
    assert export([str(done), "--to", str(out)]) == 0
    before = snapshot(out / "X")
    assert export([str(src), "--to", str(out), "--finished-only"]) == 0  # without --merge it would replace it
    assert snapshot(out / "X") == before


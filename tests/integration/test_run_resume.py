"""The driver killed with SIGKILL mid-sweep, then `--resume`: every trial finishes, no epoch is
missing or duplicated, finished trials are not rerun. The killed driver's orphaned Ray processes
are recorded before the kill and ended by PID (never by name)."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from cher_sweep import metrics as M
from conftest import LOOPBACK, end_processes, listening, process_tree

pytestmark = [pytest.mark.ray, pytest.mark.timeout(400)]

ROOT = Path(__file__).resolve().parents[2]
SHORT, LONG = 2, 30  # epochs of the two trials


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env.update(RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER="0",
               # Snapshot the experiment every second (default ≥ 10 s), so the kill lands
               # between snapshots with a few epochs reported after the last one.
               TUNE_GLOBAL_CHECKPOINT_S="1", PYTHONUNBUFFERED="1")
    return env


def _driver(spec: Path, storage: Path, log: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "cher_sweep.run", str(spec), "--storage", str(storage),
                             "--num-cpus", "2", "--verbose", "1", *extra],
                            cwd=ROOT, env=_env(), start_new_session=True,
                            stdout=open(log, "w"), stderr=subprocess.STDOUT)


def _snapshot(exp: Path) -> dict[int, tuple[str, int]]:
    """{planned epochs: (status, last reported epoch)} from the newest experiment snapshot."""
    files = sorted(exp.glob("experiment_state-*.json"))
    if not files:
        return {}
    try:
        data = json.loads(files[-1].read_text())
    except (json.JSONDecodeError, OSError):
        return {}  # caught mid-write
    out = {}
    for t, r in data["trial_data"]:
        t, r = json.loads(t), json.loads(r)
        out[t["config"]["point"]["epochs"]] = (t["status"], int((r.get("last_result") or {}).get("epoch", 0)))
    return out


def _epochs(path: Path) -> list[int]:
    with open(path, newline="") as f:
        return [int(r["epoch"]) for r in csv.DictReader(f)]


def _end_driver(p: subprocess.Popen, recorded: dict[int, int]) -> None:
    """Kill the driver if it still runs, then every process of its tree (its Ray, trial workers)."""
    if p.poll() is None:
        recorded = recorded or process_tree(p.pid)
        p.kill()
        p.wait(timeout=30)
    end_processes(recorded)


def test_sigkill_then_resume(tmp_path):
    spec = tmp_path / "killme.yaml"
    spec.write_text(textwrap.dedent(f"""
        name: killme
        scale: smoke
        base: {{env: FetchReach-v4, method: her, cycles: 1, batches: 2, test_rollouts: 1}}
        grid:
          - {{epochs: [{SHORT}]}}
          - {{epochs: [{LONG}]}}
    """))
    storage = tmp_path / "results"
    exp = storage / "killme"
    recorded: dict[int, int] = {}
    p = _driver(spec, storage, tmp_path / "first.log")
    try:
        # Wait until the snapshot shows the short trial finished and the long one part-way.
        deadline = time.time() + 180
        while True:
            snap = _snapshot(exp)
            if snap.get(SHORT, ("",))[0] == "TERMINATED" and 2 <= snap.get(LONG, ("", 0))[1] < LONG - 8:
                break
            assert p.poll() is None, (tmp_path / "first.log").read_text()[-3000:]
            assert time.time() < deadline, f"sweep never reached the kill point: {snap}"
            time.sleep(0.2)
        time.sleep(1.5)  # a few more epochs after the snapshot
        recorded = process_tree(p.pid)
        addrs = listening(recorded)
        assert all(a.startswith(LOOPBACK) for a in addrs), addrs
        os.kill(p.pid, signal.SIGKILL)
        p.wait(timeout=30)
    finally:
        # The killed driver's Ray (agents, workers still training) must not run on beside the resume.
        _end_driver(p, recorded)

    short_dir = next(d for d in exp.iterdir() if d.is_dir() and json.loads(
        (d / "params.json").read_text())["point"]["epochs"] == SHORT)
    short_files = {f: (short_dir / f).read_bytes() for f in ("progress.csv", "curves.csv", "provenance.json")}
    assert _epochs(short_dir / "progress.csv") == list(range(1, SHORT + 1))

    p2 = _driver(spec, storage, tmp_path / "resume.log", "--resume", "--max-concurrent", "1")
    try:
        rc = p2.wait(timeout=300)
    finally:
        if p2.poll() is None:
            rec2 = process_tree(p2.pid)
            p2.kill()
            p2.wait(timeout=30)
            end_processes(rec2)
    log = (tmp_path / "resume.log").read_text()
    assert rc == 0, log[-3000:]
    # Tune keeps the trial limit the sweep started with; the driver says so instead of pretending.
    assert "trial limit and actor reuse; --max-concurrent ignored" in log

    dirs = [d for d in exp.iterdir() if d.is_dir() and (d / "params.json").exists()]
    assert len(dirs) == 2
    for d in dirs:
        planned = json.loads((d / "params.json").read_text())["point"]["epochs"]
        # curves.csv is authoritative and exact; Tune's own logs may repeat the epochs since the
        # restored checkpoint (read with the last row per epoch winning), but miss none.
        assert _epochs(d / "curves.csv") == list(range(1, planned + 1)), d.name
        assert sorted(set(_epochs(d / "progress.csv"))) == list(range(1, planned + 1)), d.name
        lines = [json.loads(x) for x in (d / "result.json").read_text().splitlines()]
        assert sorted({r["epoch"] for r in lines}) == list(range(1, planned + 1)), d.name
        # The interrupted trial went on from its checkpoint (at least epoch 2 was checkpointed before
        # the kill), not from scratch; the finished one was never restarted.
        restored = json.loads((d / "provenance.json").read_text())["restored"]
        if planned == LONG:
            assert restored is not None and restored["epoch"] >= 2, restored
        else:
            assert restored is None, restored
    # The same values as an uninterrupted run: each trial's curve equals its learner run alone, in
    # this process without Ray (wall-clock columns aside), not only its epoch numbers.
    from cher_sweep.sweep.spec import load_spec
    from cher_sweep.learner.train import Learner, train_epoch
    from cher_sweep.sweep.trainable import METRIC_COLUMNS

    clock = M.CLOCKS
    sweep = load_spec(spec)
    for d in dirs:
        params = json.loads((d / "params.json").read_text())
        learner = Learner(sweep.train_config(params["point"], params["seed"]))
        with open(d / "curves.csv", newline="") as f:
            got = list(csv.DictReader(f))
        for row in got:
            want = train_epoch(learner)
            for k in METRIC_COLUMNS:
                if k in clock or k not in want or row[k] == "":
                    continue
                assert float(row[k]) == float(want[k]), (d.name, row["epoch"], k, row[k], want[k])
    # Finished trials are not rerun: the trainable rewrites provenance.json whenever it starts.
    for f, content in short_files.items():
        assert (short_dir / f).read_bytes() == content, f
    assert _snapshot(exp) == {SHORT: ("TERMINATED", SHORT), LONG: ("TERMINATED", LONG)}


def test_ctrl_c_exits_130_with_the_resume_command(tmp_path):
    """SIGINT (Ctrl-C) mid-sweep: Tune stops gracefully and returns as if done; the driver exits 130
    (not 0) and prints the command that continues the sweep, which then has something to resume."""
    spec = tmp_path / "stopme.yaml"
    spec.write_text(textwrap.dedent(f"""
        name: stopme
        scale: smoke
        base: {{env: FetchReach-v4, method: her, cycles: 1, batches: 2, test_rollouts: 1}}
        grid: {{epochs: [{LONG}]}}
    """))
    storage = tmp_path / "results"
    log = tmp_path / "stop.log"
    p = _driver(spec, storage, log)
    recorded: dict[int, int] = {}
    try:
        deadline = time.time() + 180
        while not (snap := _snapshot(storage / "stopme")) or snap[LONG][1] < 1:
            assert p.poll() is None, log.read_text()[-3000:]
            assert time.time() < deadline, f"the trial never reported an epoch: {snap}"
            time.sleep(0.2)
        recorded = process_tree(p.pid)
        os.kill(p.pid, signal.SIGINT)
        rc = p.wait(timeout=120)
    finally:
        _end_driver(p, recorded)
    out = log.read_text()
    assert rc == 130, out[-3000:]
    assert f"continue with: python -m cher_sweep.run {spec} --resume --storage {storage}" in out, out[-3000:]
    # the project's own line only: not Tune's Tuner.restore(...) hint, nor its warnings for unstarted trials
    assert "Tuner.restore" not in out and "Could not fetch metrics" not in out, out[-3000:]
    status, epoch = _snapshot(storage / "stopme")[LONG]
    assert status != "TERMINATED" and 1 <= epoch < LONG, (status, epoch)

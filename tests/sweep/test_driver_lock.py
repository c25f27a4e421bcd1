"""One driver per sweep folder (cher_sweep.sweep.driver_lock): a second driver, plain, --resume or
--overwrite, is refused in one line naming the holder, before Ray starts and before anything is
deleted; on local storage by an OS lock held by another process, on S3 (moto's server on
loopback) by a lock object."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from cher_sweep.sweep import driver_lock as DL
from cher_sweep.sweep import run
from conftest import BUCKET  # the s3 fixture is conftest's too

ROOT = Path(__file__).resolve().parents[2]
SPEC = "name: t\nscale: smoke\nbase: {env: FetchReach-v4, epochs: 1}\n"
# A sweep's folder as a driver leaves it: ours, Tune's experiment files, a trial.
SWEEP_FILES = {"sweep.json": "{}", "tuner.pkl": "", "experiment_state-2026.json": "{}",
               "trial_1/params.json": "{}", "trial_1/curves.csv": "epoch\n1\n"}


def _hold(exp: Path) -> subprocess.Popen:
    """Another process taking exp's lock and keeping it until its stdin closes."""
    p = subprocess.Popen([sys.executable, "-c", "import sys; from cher_sweep.sweep.driver_lock import acquire; "
                          "lock = acquire(sys.argv[1]); print('held', flush=True); sys.stdin.read()", str(exp)],
                         cwd=ROOT, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "held"
    return p


def _ray_started() -> bool:
    return "ray" in sys.modules and sys.modules["ray"].is_initialized()


@pytest.fixture
def sweep_folder(tmp_path):
    spec = tmp_path / "t.yaml"
    spec.write_text(SPEC)
    exp = tmp_path / "results" / "t"
    for rel, text in SWEEP_FILES.items():
        (exp / rel).parent.mkdir(parents=True, exist_ok=True)
        (exp / rel).write_text(text)
    return spec, exp


def _contents(exp: Path) -> dict[str, str]:
    return {str(f.relative_to(exp)): f.read_text() for f in exp.rglob("*") if f.is_file() and f.name != DL.LOCK_FILE}


@pytest.mark.parametrize("mode", [[], ["--resume"], ["--overwrite"]], ids=["plain", "resume", "overwrite"])
def test_a_second_driver_is_refused_while_another_process_holds_the_folder(sweep_folder, capsys, mode):
    spec, exp = sweep_folder
    holder = _hold(exp)
    try:
        rc = run.main([str(spec), "--storage", str(exp.parent), *mode])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc == 2, err
        assert err[-1].startswith(f"error: {exp} is in use by another driver (host ")
        assert f"PID {holder.pid}," in err[-1], err
        assert _contents(exp) == SWEEP_FILES  # nothing deleted or written
        assert not _ray_started()
    finally:
        holder.stdin.close()
        holder.wait(timeout=30)
    # The OS dropped the lock with its holder: the folder can be locked again at once.
    with DL.acquire(str(exp)):
        pass


def test_the_lock_is_exclusive_and_released(tmp_path):
    exp = tmp_path / "t"
    lock = DL.acquire(str(exp))
    with pytest.raises(DL.LockHeld, match="in use by another driver"):  # flock: per open file, also in-process
        DL.acquire(str(exp))
    lock.release()
    DL.acquire(str(exp)).release()
    assert [p.name for p in exp.iterdir()] == [DL.LOCK_FILE]


def test_a_lock_object_on_s3_refuses_a_second_driver_and_names_itself_when_stale(tmp_path, s3, capsys):  # noqa: F811
    storage = f"s3://{BUCKET}/sweeps"
    exp = f"{storage}/t"
    spec = tmp_path / "t.yaml"
    spec.write_text(SPEC)
    with s3.open_output_stream(f"{BUCKET}/sweeps/t/sweep.json") as f:
        f.write(b"{}")
    lock = DL.acquire(exp)
    with pytest.raises(DL.LockHeld) as e:
        DL.acquire(exp)
    msg = str(e.value)
    assert "\n" not in msg and f"delete {exp}/{DL.LOCK_FILE} and run again" in msg, msg
    import os
    assert f"PID {os.getpid()}," in msg
    # The driver itself, with --overwrite: refused before it deletes anything.
    assert run.main([str(spec), "--storage", storage, "--overwrite"]) == 2
    assert capsys.readouterr().err.strip().startswith(f"error: {exp} is in use by another driver")
    assert s3.get_file_info(f"{BUCKET}/sweeps/t/sweep.json").size == 2
    lock.release()
    assert s3.get_file_info(f"{BUCKET}/sweeps/t/{DL.LOCK_FILE}").type.name == "NotFound"
    # A driver killed outright leaves its object behind: the next one is told which object to delete.
    with s3.open_output_stream(f"{BUCKET}/sweeps/t/{DL.LOCK_FILE}") as f:
        f.write(b'{"host": "gone", "pid": 4242, "since": "2026-12-17T16:00:00+0000", "token": "x"}')
    with pytest.raises(DL.LockHeld, match=f"host gone, PID 4242, .*delete {exp}/{DL.LOCK_FILE}"):
        DL.acquire(exp)
    s3.delete_file(f"{BUCKET}/sweeps/t/{DL.LOCK_FILE}")
    DL.acquire(exp).release()


@pytest.mark.parametrize("kind", ["symlink", "hardlink"])
def test_a_lock_that_is_a_link_is_refused_and_its_target_kept(tmp_path, capsys, kind):
    """The reported case: store/victim/.driver.lock → ~/precious. The run refuses in one line, before Ray,
    and the file the link names is not truncated."""
    from cher_sweep.sweep import run

    precious = tmp_path / "precious"
    precious.write_text("years of notes")
    lock = tmp_path / "store" / "victim" / ".driver.lock"
    lock.parent.mkdir(parents=True)
    (lock.symlink_to if kind == "symlink" else lock.hardlink_to)(precious)
    spec = tmp_path / "victim.yaml"
    spec.write_text("name: victim\nscale: smoke\nbase: {env: FetchReach-v4, method: her}\n")
    for flags in ([], ["--resume"], ["--overwrite"]):
        rc = run.main([str(spec), "--storage", str(tmp_path / "store"), *flags])
        err = capsys.readouterr().err.strip()
        assert rc == 2 and "\n" not in err, err
        if not flags or flags == ["--overwrite"]:
            assert ("a symbolic link" if kind == "symlink" else "a hard link") in err, err
        assert precious.read_text() == "years of notes"
    with pytest.raises(DL.LockRefused):
        DL.acquire(str(lock.parent))


@pytest.mark.slow
def test_overwrite_empties_a_sweep_only_once_ray_answers(tmp_path):
    """The reported case: --overwrite with --address 127.0.0.1:1 emptied the old sweep, then ray.init kept
    retrying. The old sweep stays whole while Ray does not answer; if the run gives up, it says so in one
    line, exit 2."""
    exp = tmp_path / "store" / "t"
    for name, text in SWEEP_FILES.items():
        (exp / name).parent.mkdir(parents=True, exist_ok=True)
        (exp / name).write_text(text)
    spec = tmp_path / "t.yaml"
    spec.write_text(SPEC)
    p = subprocess.Popen([sys.executable, "-m", "cher_sweep.run", str(spec), "--storage", str(tmp_path / "store"),
                          "--overwrite", "--address", "127.0.0.1:1"], cwd=ROOT, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    try:
        _, err = p.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        p.kill()
        _, err = p.communicate()
    else:
        lines = [ln for ln in err.strip().splitlines() if ln.startswith("error:")]
        assert p.returncode == 2 and len(lines) == 1 and "Ray did not answer" in lines[0], err
    assert all((exp / name).read_text() == text for name, text in SWEEP_FILES.items()), err

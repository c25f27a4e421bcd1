"""Shared fixtures: a 2-CPU local Ray on loopback for the `ray` tests; a moto S3 server on loopback
(``s3``); helpers for the processes those tests start (ended by PID, never by name); and the comparisons of learner histories and
states that the restore and determinism tests share (``untimed``, ``assert_same``)."""

from __future__ import annotations

import logging
import os
import signal
import socket
import subprocess
import time
from pathlib import Path

import numpy as np
import pyarrow.fs as pafs
import pytest
import torch

from cher_sweep import metrics as M

# Wall-clock metrics: they differ between any two runs, so equality checks leave them out.
TIMING = M.CLOCKS


def untimed(history):
    """Per-epoch metric dicts without the wall-clock ones."""
    return [{k: v for k, v in h.items() if k not in TIMING} for h in history]


def assert_same(a, b, where="state"):
    """Exact deep equality of learner states (dicts, lists, tensors and arrays bit for bit, NaN equal
    to NaN); dict keys that are wall-clock counters (TIMING) are skipped."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), f"{where}: keys {sorted(set(a) ^ set(b))}"
        for k in a:
            if k not in TIMING:
                assert_same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, (list, tuple)):
        assert isinstance(b, (list, tuple)) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{where}[{i}]")
    elif isinstance(a, torch.Tensor):
        assert isinstance(b, torch.Tensor) and torch.equal(a, b), where
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray) and a.dtype == b.dtype, where
        np.testing.assert_array_equal(a, b, err_msg=where)
    elif isinstance(a, float) and np.isnan(a):
        assert isinstance(b, float) and np.isnan(b), where
    else:
        assert a == b, f"{where}: {a!r} != {b!r}"


# Keep every Ray these tests start on 127.0.0.1 (by default it listens on all interfaces).
os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")


@pytest.fixture(scope="module")
def ray_start_2_cpus():
    """A local 2-CPU Ray for one test module (Tune's `ray_start_2_cpus` fixture, module-scoped:
    starting Ray costs ~3 s)."""
    import ray

    if ray.is_initialized():
        ray.shutdown()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


# --------------------------------------------------------------------------------------
# processes, by PID


def _stat(pid: int) -> tuple[int, int, int] | None:
    """(ppid, session id, start time) of a live process, from /proc; None if it is gone or a zombie."""
    try:
        raw = Path(f"/proc/{pid}/stat").read_text()
    except (FileNotFoundError, ProcessLookupError, PermissionError):
        return None
    fields = raw[raw.rindex(")") + 2:].split()  # after "pid (comm) ": state, ppid, pgrp, session, ...
    if fields[0] in ("Z", "X"):
        return None
    return int(fields[1]), int(fields[3]), int(fields[19])


def process_tree(root: int) -> dict[int, int]:
    """{pid: start time} of root, its descendants, and every process of root's session
    (root was started with start_new_session=True, so its session id is its PID). Record this
    *before* killing root: once it is dead its children are re-parented and the chain is lost."""
    procs = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            st = _stat(int(d.name))
            if st is not None:
                procs[int(d.name)] = st
    keep = {p for p, (_pp, sid, _t) in procs.items() if sid == root}
    keep.add(root)
    grew = True
    while grew:
        new = {p for p, (pp, _sid, _t) in procs.items() if pp in keep} - keep
        keep |= new
        grew = bool(new)
    return {p: procs[p][2] for p in keep if p in procs}


def end_processes(recorded: dict[int, int], grace_s: float = 5.0) -> list[int]:
    """SIGTERM, then SIGKILL, each recorded PID that is still the same process (same start
    time, so a reused PID is never hit). Returns the PIDs that had to be ended."""
    alive = [p for p, t in recorded.items() if (st := _stat(p)) is not None and st[2] == t]
    for p in alive:
        try:
            os.kill(p, signal.SIGTERM)
        except ProcessLookupError:
            pass
    deadline = time.time() + grace_s
    while time.time() < deadline and any((st := _stat(p)) is not None and st[2] == recorded[p] for p in alive):
        time.sleep(0.1)
    for p in alive:
        st = _stat(p)
        if st is not None and st[2] == recorded[p]:
            try:
                os.kill(p, signal.SIGKILL)
            except ProcessLookupError:
                pass
    return alive


# Local addresses a loopback-only Ray may listen on, as `ss` prints them.
LOOPBACK = ("127.0.0.1:", "[::ffff:127.0.0.1]:", "[::1]:")


def listening(pids) -> list[str]:
    """Local TCP addresses the given processes listen on, from `ss` ([] where ss is missing)."""
    try:
        out = subprocess.run(["ss", "-ltnpH"], capture_output=True, text=True, timeout=10).stdout
    except (OSError, subprocess.SubprocessError):
        return []
    return [line.split()[3] for line in out.splitlines() if any(f"pid={p}," in line for p in pids)]


# ---- a real S3 server on loopback (moto's), for storage URIs ------------------------------------

BUCKET = "cher-test"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def s3(monkeypatch):
    """A moto S3 server on 127.0.0.1 with one bucket; AWS_* variables point pyarrow (and child
    processes) at it. Yields the pyarrow filesystem."""
    moto_server = pytest.importorskip("moto.server")
    logging.getLogger("werkzeug").setLevel(logging.WARNING)  # one line per request otherwise
    port = free_port()
    server = moto_server.ThreadedMotoServer(ip_address="127.0.0.1", port=port, verbose=False)
    server.start()
    for k, v in {"AWS_ENDPOINT_URL": f"http://127.0.0.1:{port}", "AWS_ACCESS_KEY_ID": "testing",
                 "AWS_SECRET_ACCESS_KEY": "testing", "AWS_DEFAULT_REGION": "us-east-1",
                 "AWS_EC2_METADATA_DISABLED": "true"}.items():
        monkeypatch.setenv(k, v)
    fs = pafs.S3FileSystem(endpoint_override=f"127.0.0.1:{port}", scheme="http", access_key="testing",
                           secret_key="testing", region="us-east-1", allow_bucket_creation=True)
    fs.create_dir(BUCKET)
    yield fs
    server.stop()


def wait_for(check, what: str, timeout: float = 180.0, every: float = 0.2):
    """Poll ``check()`` until it returns a truthy value (returned), or fail naming ``what`` after
    ``timeout`` s: tests wait on data (a file's content), never on a fixed sleep, so a loaded machine
    only makes them slower. The timeout bounds a hang; it is no performance threshold."""
    deadline = time.monotonic() + timeout
    while not (got := check()):
        assert time.monotonic() < deadline, f"waited {timeout:.0f} s for {what}"
        time.sleep(every)
    return got

"""A real two-node Ray cluster on loopback with S3 storage: the smoke spec through
`python -m cher_sweep.run --address <head> --storage s3://…`, the second node killed mid-trial.

Both nodes come from Ray's own multi-node test utility (ray.cluster_utils.Cluster) with
RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0, so both run on 127.0.0.1 (`ray start --address` would
either refuse to join with that variable or move the traffic off loopback); the S3 server is
moto's, on 127.0.0.1. Each node has one CPU, so two trials run at once, one per node. Killing the
second node (SIGKILL, no graceful shutdown) fails the trial running there; Tune retries it on
the head from its last checkpoint, which it reads back from the bucket: state.pt and replay.json
from the checkpoint folder, the replay chunks from <trial>/replay/. Marked `cluster`; CI runs it
through `make test-heavy`.
"""

from __future__ import annotations

import csv
import io
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pyarrow.fs as pafs
import pytest

from conftest import LOOPBACK, end_processes, listening, process_tree
from conftest import BUCKET  # the s3 fixture is conftest's too

pytestmark = [pytest.mark.cluster, pytest.mark.timeout(480)]

ROOT = Path(__file__).resolve().parents[2]
PREFIX = f"{BUCKET}/sweeps"
EXP = f"{PREFIX}/smoke"
EPOCHS = 6


def files(fs: pafs.FileSystem, root: str) -> dict[str, int]:
    """{path relative to root: size} of every object under root."""
    infos = fs.get_file_info(pafs.FileSelector(root, recursive=True, allow_not_found=True))
    return {i.path[len(root) + 1:]: i.size for i in infos if i.type == pafs.FileType.File}


def resumable(paths) -> set[str]:
    """Trials that the driver holds a checkpoint of, and that are at least two epochs from their end.

    A function trainable blocks in ``tune.report`` until the driver has processed the result and
    saved its checkpoint (Tune's synchronous result reporting), so a file of checkpoint k + 1 in the
    bucket proves the driver registered checkpoint k. A whole checkpoint_000000 alone proves nothing:
    killed between its upload and the driver's bookkeeping, the trial starts again from scratch (seen
    in CI). Checkpoint k is epoch k + 1's; the last epoch's is checkpoint EPOCHS - 1.
    """
    latest: dict[str, int] = {}
    for p in paths:
        parts = p.split("/")
        if len(parts) > 2 and parts[1].startswith("checkpoint_"):
            latest[parts[0]] = max(latest.get(parts[0], -1), int(parts[1].removeprefix("checkpoint_")))
    return {t for t, k in latest.items() if 1 <= k <= EPOCHS - 3}


def read(fs: pafs.FileSystem, path: str) -> str:
    with fs.open_input_stream(path) as f:
        return f.read().decode()


def test_smoke_sweep_on_two_nodes_with_s3_survives_losing_a_node(tmp_path, s3, monkeypatch):  # noqa: F811
    assert os.environ.get("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER") == "0"
    # The cluster's own temp dir (short: it holds Unix sockets): its address file must not make
    # other Ray users on this machine, whose ray.init() reads /tmp/ray/ray_current_cluster, join it.
    ray_tmp = tempfile.mkdtemp(prefix="rc", dir="/tmp")
    monkeypatch.setenv("RAY_TMPDIR", ray_tmp)
    from ray._private import ray_constants
    from ray.cluster_utils import Cluster

    assert not ray_constants.ENABLE_RAY_CLUSTER, "ray was imported before the loopback variable was set"
    recorded: dict[int, int] = {}
    cluster = Cluster(initialize_head=True, enable_token_auth=False, head_node_args={
        "num_cpus": 1, "include_dashboard": False,
        # Notice the killed node within seconds (default: 30 s of missed health checks).
        "_system_config": {"health_check_period_ms": 1000, "health_check_failure_threshold": 3}})
    driver = None
    try:
        worker = cluster.add_node(num_cpus=1)
        assert cluster.address.startswith("127.0.0.1:"), cluster.address
        log = tmp_path / "driver.log"
        driver = subprocess.Popen(
            [sys.executable, "-m", "cher_sweep.run", "search_spaces/smoke.yaml", "--address", cluster.address,
             "--storage", f"s3://{PREFIX}", "--verbose", "1",
             # Six epochs of 8 cycles: a smoke epoch alone (~0.5 s) ends before a kill can land, and
             # the two running trials must both be between their second checkpoint and their last two
             # epochs at once (see resumable).
             "--set", f"epochs={EPOCHS}", "--set", "cycles=8"],
            cwd=ROOT, env={**os.environ, "PYTHONUNBUFFERED": "1"}, start_new_session=True,
            stdout=open(log, "w"), stderr=subprocess.STDOUT)

        # Kill the second node once two trials have a checkpoint the driver holds and two epochs still
        # to go: with one CPU per node they run one on each node, so the trial on the killed node has a
        # checkpoint to go on from, and can't finish (and a fresh trial start there) before the kill.
        deadline = time.time() + 240
        while len(resumable(files(s3, EXP))) < 2:
            assert driver.poll() is None, log.read_text()[-3000:]
            assert time.time() < deadline, "no two trials resumable at once\n" + log.read_text()[-3000:]
            time.sleep(0.2)
        recorded = {**process_tree(os.getpid()), **process_tree(driver.pid)}
        recorded.pop(os.getpid())
        addrs = listening([*recorded, os.getpid()])
        assert addrs and all(a.startswith(LOOPBACK) for a in addrs), addrs
        cluster.remove_node(worker, allow_graceful=False)

        rc = driver.wait(timeout=300)
        out = log.read_text()
        assert rc == 0, out[-4000:]
    finally:
        if driver is not None and driver.poll() is None:
            recorded.update(process_tree(driver.pid))
            driver.kill()
            driver.wait(timeout=30)
        recorded.update({p: t for p, t in process_tree(os.getpid()).items() if p != os.getpid()})
        cluster.shutdown()
        end_processes(recorded)  # anything of the cluster or the driver still alive, by PID
        shutil.rmtree(ray_tmp, ignore_errors=True)

    assert "results: s3://" in out and "## smoke" in out  # the closing table, read from the bucket
    everything = files(s3, EXP)
    trials = sorted({p.split("/")[0] for p in everything if p.endswith("/params.json")})
    assert len(trials) == 5, trials
    state = json.loads(read(s3, f"{EXP}/{max(p for p in everything if p.startswith('experiment_state-'))}"))
    statuses = {json.loads(t)["trial_id"]: (json.loads(t)["status"], json.loads(meta)["num_failures"])
                for t, meta in state["trial_data"]}
    assert all(s == "TERMINATED" for s, _ in statuses.values()), statuses
    # The kill hit a running trial, which went on from its checkpoint in the bucket.
    assert sum(n for _, n in statuses.values()) >= 1, statuses
    restored = {}
    for t in trials:
        planned = json.loads(read(s3, f"{EXP}/{t}/params.json"))
        rows = list(csv.DictReader(io.StringIO(read(s3, f"{EXP}/{t}/curves.csv"))))
        epochs = [int(r["epoch"]) for r in rows]
        assert epochs == list(range(1, EPOCHS + 1)), (t, epochs)  # no epoch missing or duplicated
        progress = [int(r["epoch"]) for r in csv.DictReader(io.StringIO(read(s3, f"{EXP}/{t}/progress.csv")))]
        assert progress == list(range(1, EPOCHS + 1)), (t, progress)
        prov = json.loads(read(s3, f"{EXP}/{t}/provenance.json"))
        assert prov["seeds"] == [0] and prov["versions"]["cher_sweep"] and planned["scale"] == "smoke"
        if prov["restored"] is not None:
            restored[t] = prov["restored"]
        # The replay lives in chunks beside the checkpoints; every kept checkpoint's chain is there.
        chunks = {p.rsplit("/", 1)[1] for p in everything if p.startswith(f"{t}/replay/")}
        manifests = [p for p in everything if p.startswith(f"{t}/checkpoint_") and p.endswith("/replay.json")]
        assert manifests and chunks, t
        for m in manifests:
            chain = json.loads(read(s3, f"{EXP}/{m}"))["learners"][0]["chain"]
            assert chain and set(chain) <= chunks, (m, chain, chunks)
    # The failed trial's last attempt went on from a checkpoint it read back from the bucket (recorded by
    # the trainable itself: Tune's "Restored ... from checkpoint" log line may reach the driver too late).
    assert restored and all(r["epoch"] >= 1 and r["checkpoint"].startswith("checkpoint_") for r in restored.values()), \
        restored

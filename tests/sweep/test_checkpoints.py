"""Incremental checkpoints (cher_sweep.sweep.checkpoints), without Ray: a chain of chunks restores bit for
bit, in the filling and the random-overwrite regime, across a compaction and after old checkpoint
folders are deleted the way Tune's num_to_keep deletes them; each save writes only what is new."""

from __future__ import annotations

import json
import pickle
import shutil

import numpy as np
import pyarrow.fs as pafs
import pytest
import torch

from cher_sweep.sweep import checkpoints as C
from cher_sweep import metrics as M
from cher_sweep.config import TrainConfig
from cher_sweep.learner.replay import ReplayBuffers
from cher_sweep.learner.train import Learner, run_training, train_epoch
from conftest import assert_same, untimed  # noqa: E402

DIMS = {"o": 2, "ag": 3, "g": 3, "u": 1}


def tiny(**kw) -> TrainConfig:
    d = {"env": "FetchReach-v4", "scale": "smoke", "epochs": 4, "cycles": 2, "batches": 1, "test_rollouts": 1,
         "workers": 2, "method": "her"}
    d.update(kw)
    return TrainConfig.from_dict(d)


def episode_bytes(buf: ReplayBuffers) -> int:
    return sum(int(np.prod(a.shape[2:])) * 4 for a in buf.data.values())


# --------------------------------------------------------------------------------------
# the replay helpers, against a plain loop


def test_written_since_matches_a_plain_loop():
    T, W = 4, 3
    buf = ReplayBuffers(W, capacity=5, T=T, dims=DIMS)
    rng = np.random.default_rng(0)
    last: dict[tuple[int, int], int] = {}  # (worker, slot) → the store call that wrote it last
    for call in range(1, 9):
        ep = {k: rng.random((W, 2, T + 1 if k in ("o", "ag") else T, d)).astype(np.float32) for k, d in DIMS.items()}
        slots = buf.store(ep, rng)
        for w in range(W):
            for s in slots[w]:
                last[(w, int(s))] = call
        for mark in range(call + 1):
            want = sorted((w, s) for (w, s), c in last.items() if c > mark)
            w_idx, s_idx = buf.written_since(mark)
            assert list(zip(w_idx.tolist(), s_idx.tolist())) == want
        assert buf.write_mark == call
    rows = buf.rows(*buf.written_since(0))
    for k in DIMS:
        assert np.array_equal(rows[k].reshape(W, 5, *rows[k].shape[1:]), buf.data[k][:, :5])
    buf.load_state_dict(buf.state_dict())
    assert buf.write_mark == 0 and buf.written_since(0)[0].size == 0


def test_chunk_round_trip_and_corruption(tmp_path):
    fs = pafs.LocalFileSystem()
    arrays = {"w": np.arange(3, dtype=np.int32), "o": np.random.default_rng(1).random((3, 5, 2)).astype(np.float32)}
    name, size = C.write_chunk(fs, str(tmp_path), "s0-e0001", arrays)
    assert size == (tmp_path / name).stat().st_size
    assert C.write_chunk(fs, str(tmp_path), "s0-e0001", arrays) == (name, 0)  # already there: not rewritten
    back = C.read_chunk(fs, str(tmp_path / name))
    for k, a in arrays.items():
        assert back[k].dtype == a.dtype and np.array_equal(back[k], a)
    (tmp_path / name).write_bytes((tmp_path / name).read_bytes()[:-4])
    with pytest.raises(C.CheckpointError, match="bytes"):
        C.read_chunk(fs, str(tmp_path / name))


# --------------------------------------------------------------------------------------
# a chain restores bit for bit


def _train_with_checkpoints(cfg, trial, epochs, keep=2, compact_ratio=4.0, restored=None, learner=None):
    """Train, one checkpoint folder per epoch under trial/, deleting all but the last `keep` the way
    Tune's CheckpointConfig(num_to_keep) does. Returns the learner and each save's stats."""
    fs = pafs.LocalFileSystem()
    learner = learner or Learner(cfg)
    ck = C.ReplayCheckpointer(fs, str(trial), compact_ratio=compact_ratio, restored=restored)
    stats, marks = [], []
    while learner.epoch < epochs:
        marks.append(learner.buffers.write_mark)
        train_epoch(learner)
        # Tune numbers checkpoints on from the last one, also after a restore from an older one.
        index = 1 + max((int(p.name.split("_")[1]) for p in trial.glob("checkpoint_*")), default=0)
        d = trial / f"checkpoint_{index:06d}"
        d.mkdir(parents=True)
        stats.append(ck.save(d, [learner], {"epoch": learner.epoch}))
        for old in sorted(trial.glob("checkpoint_*"))[:-keep]:
            shutil.rmtree(old)
    return learner, stats


@pytest.mark.parametrize("buffer_eps, ratio", [(10_000, 4.0), (6, 1.1)], ids=["filling", "overwrite+compaction"])
def test_restore_from_a_chain_equals_the_uninterrupted_run(tmp_path, buffer_eps, ratio):
    cfg = tiny(buffer_size=buffer_eps * 50)  # FetchReach: T = 50; 4 new episodes per worker and epoch
    full_state = {}
    full = run_training(cfg, report=lambda r, s: full_state.update(s=s()) if r[M.EPOCH] == cfg.epochs else None)

    trial = tmp_path / "trial"
    _, stats = _train_with_checkpoints(cfg, trial, 3, compact_ratio=ratio)
    if buffer_eps < 8:  # the buffer wrapped in epoch 2; the chain then held ≥ 4 + 3 > 1.1 × 6 episodes
        assert [s.snapshots for s in stats] == [1, 0, 1]
    kept = sorted(trial.glob("checkpoint_*"))
    assert [d.name for d in kept] == ["checkpoint_000002", "checkpoint_000003"]

    fs = pafs.LocalFileSystem()
    for epoch, d in zip((2, 3), kept):  # each kept checkpoint is whole, though older folders and chunks are gone
        assert C.load_checkpoint(d, fs, str(trial))["epoch"] == epoch
    st = C.load_checkpoint(kept[0], fs, str(trial))
    rest = run_training(cfg, restore=st["learners"][0])
    assert untimed(rest) == untimed(full[2:])

    # ... and so does a chain that continues after a restore (the trainable's retry path). Loaded
    # afresh: a restored learner trains on in the state's own tensors (torch's optimiser load keeps them).
    st = C.load_checkpoint(kept[0], fs, str(trial))
    learner = Learner(cfg)
    learner.load_state_dict(st["learners"][0])
    learner, _ = _train_with_checkpoints(cfg, trial, cfg.epochs, compact_ratio=ratio, restored=st, learner=learner)
    final = C.load_checkpoint(sorted(trial.glob("checkpoint_*"))[-1], fs, str(trial))
    assert_same(final["learners"][0], full_state["s"])
    assert_same(learner.state_dict(), full_state["s"])
    # Nothing but the kept checkpoints' chunks stays in storage.
    names = {n for d in trial.glob("checkpoint_*") for n in C.load_checkpoint(d, fs, str(trial))[C.MANIFEST_FILE]
             ["learners"][0]["chain"]}
    assert {p.name for p in (trial / C.CHUNK_DIR).iterdir()} == names


def test_each_save_writes_what_is_new(tmp_path):
    cfg = tiny(epochs=3)
    learner, stats = _train_with_checkpoints(cfg, tmp_path / "trial", 3)
    new = 2 * 2 * 2 * episode_bytes(learner.buffers)  # W × cycles × rollouts episodes per epoch
    for s in stats:
        assert s.snapshots == (s is stats[0])
        # the chunk: those episodes plus 8 bytes of (worker, slot) each and a header
        assert new <= s.chunk_bytes <= new + 8 * 8 + 1024
    assert all(s.state_bytes < 6_000_000 for s in stats)  # networks, optimisers (≈ 4.4 MB at W = 2): no replay


def test_a_whole_buffer_checkpoint_restores_and_starts_a_chain(tmp_path):
    """Checkpoints written before chunks (format 1: whole buffers in state.pt) still restore."""
    learner = Learner(tiny(epochs=1))
    train_epoch(learner)
    old = tmp_path / "trial" / "checkpoint_000000"
    old.mkdir(parents=True)
    torch.save({"format": 1, "epoch": 1, "learners": [learner.state_dict()]}, old / C.STATE_FILE)
    fs = pafs.LocalFileSystem()
    st = C.load_checkpoint(old, fs, str(tmp_path / "trial"))
    again = Learner(tiny(epochs=1))
    again.load_state_dict(st["learners"][0])
    new = tmp_path / "trial" / "checkpoint_000001"
    new.mkdir()
    stats = C.ReplayCheckpointer(fs, str(tmp_path / "trial"), restored=st).save(new, [again], {"epoch": 1})
    assert stats.snapshots == 1  # the restored buffers, written whole once
    back = C.load_checkpoint(new, fs, str(tmp_path / "trial"))
    assert_same(back["learners"][0]["buffers"], learner.state_dict()["buffers"])


# --------------------------------------------------------------------------------------
# loading runs no code


class _Payload:
    """Unpickled, it creates a file: what a crafted state.pt in a shared storage folder could do."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


def _crafted(path, marker, how: str) -> None:
    if how == "torch":
        torch.save({"format": 2, "learners": [{"x": _Payload(marker)}]}, path)
    elif how == "pickle":
        path.write_bytes(pickle.dumps({"learners": [_Payload(marker)]}))
    elif how == "int":  # the shape of the reported case: unpickles fine, then breaks the restore
        torch.save(7, path)
    else:
        path.write_bytes(b"not a checkpoint at all\n")


@pytest.mark.parametrize("how", ["torch", "pickle", "int", "garbage"])
def test_a_crafted_state_file_runs_nothing_and_names_the_file(tmp_path, how):
    marker = tmp_path / "payload_ran"
    d = tmp_path / "trial" / "checkpoint_000001"
    d.mkdir(parents=True)
    _crafted(d / C.STATE_FILE, marker, how)
    if how in ("torch", "pickle"):  # the payload is live: a plain unpickle would run it
        probe = tmp_path / "probe_ran"
        _crafted(tmp_path / "probe.pt", probe, how)
        if how == "torch":
            torch.load(tmp_path / "probe.pt", weights_only=False)
        else:
            pickle.loads((tmp_path / "probe.pt").read_bytes())
        assert probe.exists()
    with pytest.raises(C.CheckpointError) as e:
        C.load_checkpoint(d, pafs.LocalFileSystem(), str(tmp_path / "trial"))
    assert not marker.exists(), "loading a checkpoint ran code from it"
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(f"{d / C.STATE_FILE}: not a valid checkpoint: "), msg
    if how in ("torch", "pickle"):
        assert "nothing was run" in msg, msg
    if how == "torch":
        assert "it names io.open" in msg, msg


def test_a_manifest_naming_files_outside_the_replay_folder_is_refused(tmp_path):
    learner = Learner(tiny(epochs=1))
    train_epoch(learner)
    trial = tmp_path / "trial"
    d = trial / "checkpoint_000001"
    d.mkdir(parents=True)
    C.ReplayCheckpointer(pafs.LocalFileSystem(), str(trial)).save(d, [learner], {"epoch": 1})
    m = json.loads((d / C.MANIFEST_FILE).read_text())
    m["learners"][0]["chain"] = ["../../../elsewhere.chunk"]
    (d / C.MANIFEST_FILE).write_text(json.dumps(m))
    with pytest.raises(C.CheckpointError, match="plain file names"):
        C.load_checkpoint(d, pafs.LocalFileSystem(), str(trial))

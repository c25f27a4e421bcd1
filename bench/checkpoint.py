"""Bytes a checkpoint writes per epoch, and the restore time, for a paper-shaped hand trial.

A real paper-scale HandManipulatePenRotate learner (20 virtual workers; obs 61, goal 7, act 20,
T = 100; its networks, optimisers, normalisers and generators), whose replay buffers get each epoch
what a paper epoch stores (2 rollouts × 50 cycles per worker: 2,000 episodes, 76.5 MB) as synthetic
episodes through ReplayBuffers.store. One checkpoint per epoch through cher_sweep.sweep.checkpoints onto
the local disk, the folders Tune's num_to_keep=2 would delete deleted. Per epoch it prints the
bytes written (new chunks + the checkpoint folder), the new data, their ratio and what a
whole-buffer checkpoint would write (the live buffer + the same state, computed); then the time to
restore the last checkpoint (chunks read, buffers rebuilt, learner loaded; median of 3).

    .venv/bin/python bench/checkpoint.py [--epochs 6] [--capacity EPISODES]

The last line is `checkpoint_ratio <median over epochs>` (target ≤ 1.2). --capacity (episodes per
worker; paper: 10,000, never reached in 50 epochs) small enough to wrap shows the random-overwrite
regime, where a compaction (full snapshot) follows when a chain passes 4 × the buffer.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow.fs as pafs

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cher_sweep.sweep import checkpoints as C  # noqa: E402
from cher_sweep.config import TrainConfig  # noqa: E402
from cher_sweep.learner.train import Learner  # noqa: E402

ROLLOUTS, CYCLES = 2, 50


def folder_bytes(p: Path) -> int:
    return sum(f.stat().st_size for f in p.rglob("*") if f.is_file())


def synthetic_epoch(learner: Learner, rng: np.random.Generator) -> int:
    """Store one paper epoch of random episodes; returns their bytes."""
    buf = learner.buffers
    W, T = buf.W, buf.T
    new = 0
    for _ in range(CYCLES):
        ep = {k: rng.random((W, ROLLOUTS, T + 1 if k in ("o", "ag") else T, d), dtype=np.float32)
              for k, d in buf.dims.items()}
        buf.store(ep, rng)
        new += sum(a.nbytes for a in ep.values())
    learner.epoch += 1
    return new


def main() -> int:
    p = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.splitlines()[0])
    p.add_argument("--epochs", type=int, default=6)
    p.add_argument("--capacity", type=int, default=None, help="episodes per worker (default: the paper's 10,000)")
    a = p.parse_args()
    over = {"env": "HandManipulatePenRotate-v1", "scale": "paper", "method": "her", "seed": 0}
    if a.capacity:
        over["buffer_size"] = a.capacity * 100
    cfg = TrainConfig.from_dict(over)
    learner = Learner(cfg)
    buf = learner.buffers
    print(f"{cfg.env}: workers {buf.W}, T {buf.T}, dims {buf.dims}, capacity {buf.capacity} episodes per worker")
    rng = np.random.default_rng(0)
    fs = pafs.LocalFileSystem()
    root = Path(tempfile.mkdtemp(prefix="bench_checkpoint_"))
    trial = root / "trial"
    trial.mkdir()
    ck = C.ReplayCheckpointer(fs, str(trial))
    ratios = []
    try:
        print(f"{'epoch':>5} {'written MB':>11} {'new MB':>8} {'ratio':>6} {'whole-buffer MB':>16} {'save s':>7} {'snapshot':>8}")
        for e in range(1, a.epochs + 1):
            new = synthetic_epoch(learner, rng)
            chunks_before = {f.name for f in (trial / C.CHUNK_DIR).glob("*")} if (trial / C.CHUNK_DIR).exists() else set()
            d = trial / f"checkpoint_{e:06d}"
            d.mkdir()
            t0 = time.perf_counter()
            st = ck.save(d, [learner], {"epoch": e})
            save_s = time.perf_counter() - t0
            new_chunks = [f for f in (trial / C.CHUNK_DIR).glob("*") if f.name not in chunks_before]
            written = sum(f.stat().st_size for f in new_chunks) + folder_bytes(d)
            assert written == st.chunk_bytes + st.state_bytes, (written, st)
            whole = buf.n_stored * buf.W * sum(int(np.prod(x.shape[2:])) * 4 for x in buf.data.values()) + st.state_bytes
            ratios.append(written / new)
            print(f"{e:>5} {written / 1e6:>11.1f} {new / 1e6:>8.1f} {written / new:>6.3f} {whole / 1e6:>16.1f} "
                  f"{save_s:>7.2f} {'yes' if st.snapshots else '':>8}")
            for old in sorted(trial.glob("checkpoint_*"))[:-2]:
                shutil.rmtree(old)  # Tune's CheckpointConfig(num_to_keep=2)
        last = sorted(trial.glob("checkpoint_*"))[-1]
        n = buf.n_stored
        want = {k: v[:, :n].copy() for k, v in buf.data.items()}
        times = []
        for _ in range(3):
            t0 = time.perf_counter()
            state = C.load_checkpoint(last, fs, str(trial))
            learner.load_state_dict(state["learners"][0])  # replaces the buffers
            times.append(time.perf_counter() - t0)
            del state
            assert all(np.array_equal(learner.buffers.data[k][:, :n], want[k]) for k in want), "restore differs"
        chain = len(C.load_checkpoint(last, fs, str(trial))[C.MANIFEST_FILE]["learners"][0]["chain"])
        print(f"restore of epoch {a.epochs} ({chain} chunks, {n * buf.W} episodes, "
              f"{folder_bytes(trial) / 1e6:.0f} MB in storage): {statistics.median(times):.2f} s (median of 3)")
        print(f"checkpoint_ratio {statistics.median(ratios):.3f}")
    finally:
        shutil.rmtree(root, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())

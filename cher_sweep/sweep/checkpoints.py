"""Incremental checkpoints: each one writes the replay episodes written since the previous one.

A learner's state is small (networks, optimisers, normalisers, generators, counters) except its
replay buffers: ≈ 3.9 GB at the end of a paper-scale hand trial, of which 76 MB are new each epoch.
A checkpoint folder holds the small part and a manifest naming, per learner, the chain of replay
chunks that rebuilds the buffers when applied in order. The chunks live beside the checkpoint
folders, not in them, and are written through the storage filesystem itself (pyarrow.fs: a local
path or s3://, gs://, ...), from whichever node runs the trial. Tune deleting an old checkpoint
folder (``num_to_keep``) therefore never deletes a chunk that a newer checkpoint needs.

    <trial>/replay/s<seed>-e<epoch>-<digest>.chunk   content-addressed, written once, never rewritten
    <trial>/checkpoint_XXXXXX/state.pt               the caller's extra + learner states without buffers
    <trial>/checkpoint_XXXXXX/replay.json            per learner: n_stored, shapes, the chain of chunks

A chunk holds (worker, slot) pairs and those slots' episodes as they are at save time: the slots
written since the previous checkpoint. While the buffer fills, those are the new episodes; once it
is full and new episodes overwrite random slots (docs/algorithm.md A7), they are the slots overwritten,
each once. So applying a chain in order reproduces the buffers bit for bit in both regimes.

When a chain's chunks add up to more than ``compact_ratio`` × the live buffer (only possible in the
overwrite regime), the next checkpoint writes one full snapshot chunk and starts a new chain: there,
writes are amortised (1 + 1/(ratio − 1)) × the new data, and storage and restore reads stay under
``ratio`` × the buffer. Before each save, chunks that no checkpoint folder in the trial folder (nor
the new checkpoint) names are deleted: leftovers of a failed attempt, or chains a snapshot replaced.

Ray-free: ``run_training(restore=load_checkpoint(...)["learners"][0])`` continues a chain without Ray.
"""

from __future__ import annotations

import hashlib
import json
import pickle
import re
import struct
import warnings
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Protocol, Sequence

import numpy as np
import pyarrow.fs as pafs
import torch

from ..learner.replay import ReplayBuffers

CHUNK_DIR = "replay"
STATE_FILE = "state.pt"
MANIFEST_FILE = "replay.json"
MANIFEST_FORMAT = 1
_MAGIC = b"CHERCHK1"
_FIELDS = ("o", "ag", "g", "u")


class CheckpointError(RuntimeError):
    """A checkpoint cannot be read back (missing or corrupt chunk, unknown format, a state.pt that
    is no checkpoint). Retrying does not help: the trainable fails its trial without a retry."""


def _safe_globals() -> list:
    """What a state.pt holds besides tensors and plain Python values: numpy arrays (normalisers,
    generator key arrays, format-1 buffers). torch.load(weights_only=True) calls nothing else."""
    try:
        from numpy._core.multiarray import _reconstruct  # noqa: PLC0415  (numpy ≥ 2)
    except ImportError:  # pragma: no cover
        from numpy.core.multiarray import _reconstruct  # noqa: PLC0415
    # A dtype unpickles through its class (numpy.dtypes.Float32DType, ...): the numeric and bool ones.
    return [np.ndarray, np.dtype, _reconstruct, *{type(np.dtype(c)) for c in "?bBhHiIlLqQefdFD"}]


def _refusal(e: BaseException) -> str:
    """One line for why torch.load refused a file (its own message is a paragraph of advice to load
    it unsafely)."""
    text = str(e)
    m = re.search(r"Unsupported global: GLOBAL (\S+)", text)
    if m:
        return f"it names {m.group(1)}, which no checkpoint holds (refused, nothing was run)"
    if isinstance(e, pickle.UnpicklingError):
        return "its pickle holds something no checkpoint holds (refused, nothing was run)"
    first = next((line.strip() for line in text.splitlines() if line.strip()), type(e).__name__)
    return f"not a torch file ({first[:200]})"


def read_state(path: str | Path) -> dict[str, Any]:
    """A state.pt → its dict, executing nothing from the file (weights_only with numpy arrays
    allowed). Anything else raises CheckpointError, one line naming the file."""
    try:
        # torch warns about a foreign pickle protocol before it refuses the file; the refusal says enough.
        with torch.serialization.safe_globals(_safe_globals()), warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            state = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise CheckpointError(f"{path}: missing") from None
    except (pickle.UnpicklingError, RuntimeError, EOFError, ValueError, OSError, zipfile.BadZipFile,
            AttributeError, TypeError, KeyError, IndexError) as e:
        raise CheckpointError(f"{path}: not a valid checkpoint: {_refusal(e)}") from None
    if not isinstance(state, dict) or not isinstance(state.get("learners"), list) \
            or not all(isinstance(s, dict) for s in state["learners"]):
        raise CheckpointError(f"{path}: not a valid checkpoint: holds a {type(state).__name__}, "
                              "not a dict with a list of learner states")
    return state


class _Learner(Protocol):  # cher_sweep.learner.train.Learner, as far as checkpoints need it
    epoch: int
    buffers: ReplayBuffers

    @property
    def cfg(self) -> Any: ...

    def state_dict(self, buffers: bool = True) -> dict: ...


# --------------------------------------------------------------------------------------
# chunks: MAGIC, uint64 header length, JSON header (name, dtype, shape per array), raw arrays


def _encode(arrays: Mapping[str, np.ndarray]) -> tuple[bytes, list[np.ndarray]]:
    parts = [np.ascontiguousarray(a) for a in arrays.values()]
    header = json.dumps([{"name": k, "dtype": a.dtype.str, "shape": list(a.shape)}
                         for k, a in zip(arrays, parts)]).encode()
    return _MAGIC + struct.pack("<Q", len(header)) + header, parts


def _is_local(fs: pafs.FileSystem) -> bool:
    return fs.type_name == "local"


def write_chunk(fs: pafs.FileSystem, directory: str, stem: str, arrays: Mapping[str, np.ndarray]) -> tuple[str, int]:
    """Write arrays as <directory>/<stem>-<digest>.chunk unless that file is already there.
    Returns (file name, bytes). The name is the content's digest, so a file of that name is
    never rewritten, and a restore never reads a chunk some later attempt changed."""
    head, parts = _encode(arrays)
    h = hashlib.blake2b(head, digest_size=10)
    for a in parts:
        h.update(a.reshape(-1).view(np.uint8))
    name = f"{stem}-{h.hexdigest()}.chunk"
    size = len(head) + sum(a.nbytes for a in parts)
    path = f"{directory}/{name}"
    info = fs.get_file_info(path)
    if info.type == pafs.FileType.File and info.size == size:
        return name, 0
    fs.create_dir(directory, recursive=True)
    # An object store's PUT appears whole or not at all; a local file is written aside and
    # renamed, so a crash mid-write never leaves a truncated chunk under its final name.
    tmp = f"{path}.tmp" if _is_local(fs) else path
    with fs.open_output_stream(tmp) as f:
        f.write(head)
        for a in parts:
            f.write(a.reshape(-1).view(np.uint8))
    if tmp != path:
        fs.move(tmp, path)
    return name, size


def read_chunk(fs: pafs.FileSystem, path: str) -> dict[str, np.ndarray]:
    try:
        with fs.open_input_file(path) as f:
            buf = f.read_buffer()
    except (FileNotFoundError, OSError) as e:
        raise CheckpointError(f"replay chunk {path}: {e}") from None
    raw = memoryview(buf)
    if bytes(raw[:8]) != _MAGIC:
        raise CheckpointError(f"replay chunk {path}: not a chunk file")
    (n,) = struct.unpack("<Q", raw[8:16])
    offset = 16 + n
    specs = json.loads(bytes(raw[16:offset]))
    sizes = [int(np.prod(sp["shape"], dtype=np.int64)) * np.dtype(sp["dtype"]).itemsize for sp in specs]
    if offset + sum(sizes) != len(raw):
        raise CheckpointError(f"replay chunk {path}: {len(raw)} bytes, the header describes {offset + sum(sizes)}")
    out = {}
    for sp, size in zip(specs, sizes):
        out[sp["name"]] = np.frombuffer(buf, np.dtype(sp["dtype"]), size // np.dtype(sp["dtype"]).itemsize,
                                        offset).reshape(sp["shape"])
        offset += size
    return out


# --------------------------------------------------------------------------------------
# the writer


@dataclass
class _Chain:
    names: list[str] = field(default_factory=list)
    nbytes: int = 0
    mark: int = 0  # the buffers' write_mark at the last save


@dataclass(frozen=True)
class SaveStats:
    chunk_bytes: int   # replay bytes written to storage by this save
    state_bytes: int   # bytes of state.pt + replay.json (the checkpoint folder)
    snapshots: int     # learners whose chain restarted with a full snapshot


class ReplayCheckpointer:
    """Writes a trial's checkpoints: chunks to ``<trial_path>/replay/`` on ``fs``, the rest to the
    folder the caller hands to Tune (or keeps itself, without Ray).

    restored: what load_checkpoint returned, so new chunks extend the chain the learners were
    restored from (their buffers' write marks restart at 0 with load_state_dict)."""

    def __init__(self, fs: pafs.FileSystem, trial_path: str, compact_ratio: float = 4.0,
                 restored: Mapping | None = None):
        if not compact_ratio > 1:
            raise ValueError(f"compact_ratio: got {compact_ratio}; allowed: a number > 1")
        self.fs, self.trial = fs, trial_path.rstrip("/")
        self.chunk_dir = f"{self.trial}/{CHUNK_DIR}"
        self.compact_ratio = compact_ratio
        self._chains: list[_Chain] | None = None
        # Restored from a whole-buffer checkpoint (no manifest), the first save starts a chain.
        if restored is not None and MANIFEST_FILE in restored:
            self._chains = [_Chain(list(e["chain"]), int(e["chain_bytes"]), 0)
                            for e in restored[MANIFEST_FILE]["learners"]]

    def save(self, directory: str | Path, learners: Sequence[_Learner], extra: Mapping[str, Any]) -> SaveStats:
        """Write the chunks new since the last save, then ``directory``/state.pt and replay.json."""
        if self._chains is None:
            self._chains = [_Chain() for _ in learners]
        if len(self._chains) != len(learners):
            raise ValueError(f"{len(learners)} learners, the chain has {len(self._chains)}")
        written = snapshots = 0
        entries = []
        for learner, chain in zip(learners, self._chains):
            buf = learner.buffers
            live = buf.n_stored * buf.W * _episode_bytes(buf)
            # A first chain (a fresh trial, or buffers restored some other way) starts with every
            # stored slot; so does a chain grown past compact_ratio × the live buffer.
            if not chain.names or chain.nbytes > self.compact_ratio * live:
                w, slot = np.repeat(np.arange(buf.W), buf.n_stored), np.tile(np.arange(buf.n_stored), buf.W)
                chain.names, chain.nbytes = [], 0
                snapshots += bool(w.size)
            else:
                w, slot = buf.written_since(chain.mark)
            if w.size:
                name, size = write_chunk(self.fs, self.chunk_dir, f"s{learner.cfg.seed}-e{learner.epoch:04d}",
                                         {"w": w.astype(np.int32), "slot": slot.astype(np.int32), **buf.rows(w, slot)})
                written += size
                chain.names.append(name)
                chain.nbytes += w.size * _episode_bytes(buf)
            chain.mark = buf.write_mark
            entries.append({"seed": learner.cfg.seed, "n_stored": buf.n_stored, "workers": buf.W,
                            "shapes": {k: list(buf.data[k].shape[2:]) for k in _FIELDS},
                            "chain": list(chain.names), "chain_bytes": chain.nbytes})
        manifest = {"format": MANIFEST_FORMAT, "chunk_dir": CHUNK_DIR, "learners": entries}
        self._collect_garbage({n for e in entries for n in e["chain"]})
        d = Path(directory)
        torch.save({**extra, "learners": [lr.state_dict(buffers=False) for lr in learners]}, d / STATE_FILE)
        (d / MANIFEST_FILE).write_text(json.dumps(manifest, indent=1))
        return SaveStats(written, (d / STATE_FILE).stat().st_size + (d / MANIFEST_FILE).stat().st_size, snapshots)

    def _collect_garbage(self, keep: set[str]) -> None:
        """Delete chunks no checkpoint folder of the trial names (checked in storage, not from memory:
        Tune may restore any checkpoint it still holds)."""
        try:
            entries = self.fs.get_file_info(pafs.FileSelector(self.trial, allow_not_found=True))
        except OSError:
            return
        for info in entries:
            if info.type != pafs.FileType.Directory or info.base_name == CHUNK_DIR:
                continue
            try:
                with self.fs.open_input_stream(f"{info.path}/{MANIFEST_FILE}") as f:
                    m = json.loads(f.read().decode())
            except (FileNotFoundError, OSError, ValueError):
                continue  # not a checkpoint, or one without chunks
            keep |= {n for e in m.get("learners", []) for n in e.get("chain", [])}
        chunks = self.fs.get_file_info(pafs.FileSelector(self.chunk_dir, allow_not_found=True))
        for info in chunks:
            if info.type == pafs.FileType.File and info.base_name not in keep:
                try:
                    self.fs.delete_file(info.path)
                except OSError:
                    pass  # another attempt deleted it first


def _episode_bytes(buf: ReplayBuffers) -> int:
    return sum(int(np.prod(buf.data[k].shape[2:])) * buf.data[k].itemsize for k in _FIELDS)


# --------------------------------------------------------------------------------------
# the reader


def load_checkpoint(directory: str | Path, fs: pafs.FileSystem, trial_path: str) -> dict[str, Any]:
    """A checkpoint folder (downloaded) + its trial folder in storage → what save() was given as
    ``extra``, plus "learners": full learner states (buffers rebuilt from their chains, the
    state ``Learner.load_state_dict`` and ``run_training(restore=...)`` take) and "replay.json"."""
    d = Path(directory)
    state = read_state(d / STATE_FILE)
    if not (d / MANIFEST_FILE).exists():
        return state  # a whole-buffer checkpoint (cher_sweep ≤ format 1): its buffers are inside
    try:
        manifest = json.loads((d / MANIFEST_FILE).read_text())
    except (ValueError, OSError) as e:
        raise CheckpointError(f"{d / MANIFEST_FILE}: not a valid manifest: {str(e)[:200]}") from None
    if not isinstance(manifest, dict) or manifest.get("format") != MANIFEST_FORMAT:
        fmt = manifest.get("format") if isinstance(manifest, dict) else None
        raise CheckpointError(f"{d / MANIFEST_FILE}: format {fmt!r}, this code reads {MANIFEST_FORMAT}")
    if len(manifest.get("learners", [])) != len(state["learners"]):
        raise CheckpointError(f"{d / MANIFEST_FILE}: {len(manifest.get('learners', []))} learners, "
                              f"{d / STATE_FILE} holds {len(state['learners'])}")
    # A chunk name is a file name: one with a path in it would read outside the trial's replay folder.
    chunk_dir = f"{trial_path.rstrip('/')}/{manifest.get('chunk_dir')}"
    if manifest.get("chunk_dir") != CHUNK_DIR or any(
            not isinstance(n, str) or "/" in n or "\\" in n or n.startswith(".")
            for e in manifest["learners"] for n in e.get("chain", [])):
        raise CheckpointError(f"{d / MANIFEST_FILE}: not a valid manifest: chunk names must be plain file "
                              f"names in {CHUNK_DIR}/")
    for s, e in zip(state["learners"], manifest["learners"]):
        try:
            s["buffers"] = rebuild_buffers(fs, chunk_dir, e)
        except (KeyError, TypeError, ValueError, IndexError) as err:
            raise CheckpointError(f"{d / MANIFEST_FILE}: not a valid manifest: {type(err).__name__}: "
                                  f"{str(err)[:200]}") from None
    state[MANIFEST_FILE] = manifest
    return state


def rebuild_buffers(fs: pafs.FileSystem, chunk_dir: str, entry: Mapping[str, Any]) -> dict[str, Any]:
    """One learner's manifest entry → ReplayBuffers.state_dict(): n_stored, o, ag (W, n, T+1, d), g, u (W, n, T, d)."""
    W, n = int(entry["workers"]), int(entry["n_stored"])
    out: dict[str, Any] = {"n_stored": n}
    out.update({k: np.zeros((W, n, *entry["shapes"][k]), np.float32) for k in _FIELDS})
    for name in entry["chain"]:
        c = read_chunk(fs, f"{chunk_dir}/{name}")
        if c["slot"].size and int(c["slot"].max()) >= n:
            raise CheckpointError(f"replay chunk {chunk_dir}/{name}: slot {int(c['slot'].max())} ≥ n_stored {n}")
        for k in _FIELDS:
            out[k][c["w"], c["slot"]] = c[k]
    return out

"""One SeedSequence per run, spawned into named, independent streams.

Every random draw of a run comes from one of these. Names are fixed so adding a
stream later does not shift the others (each is keyed by a hash of its name).
"""

from __future__ import annotations

import zlib

import numpy as np

# Test envs reuse the "envs" seeds, as the reference evaluator did (docs/algorithm.md A10).
STREAMS = ("envs", "exploration", "sampling", "selection", "torch")


def stream_seed(seed: int, name: str) -> np.random.SeedSequence:
    if name not in STREAMS:
        raise KeyError(f"unknown random stream {name!r}; known: {STREAMS}")
    return np.random.SeedSequence([seed, zlib.crc32(name.encode())])


def generator(seed: int, name: str) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(stream_seed(seed, name)))


def int_seeds(seed: int, name: str, n: int) -> list[int]:
    """n independent 32-bit seeds (for env.reset(seed=...) and torch.Generator)."""
    return [int(x) for x in stream_seed(seed, name).generate_state(n, dtype=np.uint32)]

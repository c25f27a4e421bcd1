"""The selection seam: which relabelled candidates of each virtual worker train.

The learner's sampler (``replay.ReplayBuffers.sample``) does, per worker and call:

1. draw ``n_candidates(k)`` (episode, t) pairs — episodes via ``sample_episodes``
   (uniform unless a strategy weights them, e.g. HEREBP), t uniform;
2. relabel with the "future" strategy (docs/algorithm.md A8 steps 1–3);
3. hand the candidates to ``select`` → indices (W, k_out);
4. gather those rows and recompute their rewards.

Strategies own their state (λ, counters, energies); it goes into the learner's
checkpoint through ``state_dict``/``load_state_dict``. The generator passed to
``select`` is the run's "selection" stream; the one passed to ``sample_episodes``
is the "sampling" stream.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Candidates:
    """Relabelled candidate transitions, batched over W virtual workers and C candidates.

    g:          (W, C, dg)  the goal the transition would train on (relabelled or not)
    ag:         (W, C, dg)  achieved goal at the candidate's own step t (not t+1, B2)
    ag_next:    (W, C, dg)  achieved goal at t+1
    desired:    (W, C, dg)  the episode's original desired goal
    relabelled: (W, C) bool whether g was replaced by a future achieved goal
    episode:    (W, C) int  episode slot in that worker's buffer
    t:          (W, C) int  step in the episode
    """

    g: np.ndarray
    ag: np.ndarray
    ag_next: np.ndarray
    desired: np.ndarray
    relabelled: np.ndarray
    episode: np.ndarray
    t: np.ndarray


class Selector:
    """Uniform selection: the candidates are the batch. This is HER (and DDPG with future_p = 0)."""

    name = "her"
    # Whether the per-cycle normaliser update draws its samples through ``select`` (CHER, B2).
    selects_normalizer = False
    # Whether every training candidate is relabelled (CHER's paper variant, B5.7) instead of future_p of them.
    relabel_all = False

    def n_candidates(self, k: int) -> int:
        """How many candidates to draw per worker for a requested batch of k per worker."""
        return k

    def n_normalizer_candidates(self, k: int) -> int:
        """Candidates per worker for the normaliser update, where k = R·T would be plain HER."""
        return k

    def sample_episodes(self, rng: np.random.Generator, n_stored: int, workers: int, n: int) -> np.ndarray:
        """Episode slots (W, n) for the training sampler; uniform with replacement (A8 step 1)."""
        return rng.integers(0, n_stored, size=(workers, n))

    def select(self, cands: Candidates, rng: np.random.Generator, for_normalizer: bool = False) -> np.ndarray:
        """Indices (W, k_out) into the candidate axis."""
        w, c = cands.relabelled.shape
        return np.broadcast_to(np.arange(c), (w, c))

    # ---- hooks the learner calls --------------------------------------------------
    def on_store(self, slots: np.ndarray, ag: np.ndarray) -> None:
        """New episodes were written: slots (W, R) and their achieved goals (W, R, T+1, dg)."""

    def on_epoch_start(self, epoch: int) -> None:
        """Called before the first cycle of each epoch (1-based)."""

    def epoch_stats(self) -> dict[str, float]:
        """Selection statistics of the epoch just finished (metric names from ``metrics``); then reset."""
        return {}

    def snapshot(self) -> dict[str, np.ndarray] | None:
        """The last selection of worker 0: candidate goals (C, dg), selected mask (C,), desired (C, dg)."""
        return None

    def state_dict(self) -> dict[str, Any]:
        return {}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        pass

"""Running mean/std normaliser with clipping (docs/algorithm.md A5)."""

from __future__ import annotations

import numpy as np


class Normalizer:
    """float32 running totals; count starts at ``workers`` and sums at 0 (A5).

    baselines' MPI normaliser starts every worker's totals at count 1 and averages the
    per-worker increments, i.e. it works in per-worker units; pooled over N workers that
    is N zero-valued pseudo-samples, so the exact single-process equivalent starts at N.

    μ = sum/count, σ = sqrt(max(eps², sumsq/count − μ²)), normalise(x) = clip((x − μ)/σ, ±clip).
    """

    def __init__(self, size: int, eps: float = 0.01, clip: float = 5.0, workers: int = 1):
        self.size, self.eps, self.clip = size, eps, clip
        self.sum = np.zeros(size, np.float32)
        self.sumsq = np.zeros(size, np.float32)
        self.count = np.full(1, workers, np.float32)
        self.mean = np.zeros(size, np.float32)
        self.std = np.ones(size, np.float32)
        self._recompute()

    def update(self, x: np.ndarray) -> None:
        """Add samples x: (n, size). Pooled totals equal the MPI average of per-worker totals (A5)."""
        x = x.reshape(-1, self.size).astype(np.float32)
        self.sum += x.sum(axis=0)
        self.sumsq += np.square(x).sum(axis=0)
        self.count += x.shape[0]
        self._recompute()

    def _recompute(self) -> None:
        self.mean = self.sum / self.count
        self.std = np.sqrt(np.maximum(np.float32(self.eps) ** 2, self.sumsq / self.count - np.square(self.mean)))

    def normalize(self, x: np.ndarray) -> np.ndarray:
        """x: (..., size) → float32, same shape."""
        return np.clip((x - self.mean) / self.std, -self.clip, self.clip).astype(np.float32)

    def state_dict(self) -> dict:
        return {"sum": self.sum.copy(), "sumsq": self.sumsq.copy(), "count": self.count.copy()}

    def load_state_dict(self, s: dict) -> None:
        self.sum, self.sumsq, self.count = s["sum"].copy(), s["sumsq"].copy(), s["count"].copy()
        self._recompute()

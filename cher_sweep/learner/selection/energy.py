"""HEREBP: episodes drawn in proportion to trajectory energy (docs/algorithm.md C, "energy" mode).

Only the episode index changes (C1): P(i) ∝ score_i^(1/(τ+0.01)) with replacement over
the stored episodes; t stays uniform and relabelling is standard HER (A8). Energies are
computed once per episode when it is stored (C2) and kept per (worker, slot).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.stats import rankdata

from ...config import HerebpConfig
from .base import Selector

DT = 0.04  # C2 constants
GRAVITY = 9.81
MASS = 1.0
INERTIA = 1.0


def quat_to_euler(q: np.ndarray) -> np.ndarray:
    """(..., 4) quaternions (w, x, y, z) → (..., 3) Euler angles (roll, pitch, yaw) (C2)."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], -1)


def trajectory_energy(ag: np.ndarray, *, rotational: bool, w_potential: float = 1.0, w_linear: float = 1.0,
                      w_rotational: float = 1.0, clip_energy: float = 999.0, legacy_euler: bool = True) -> np.ndarray:
    """Energy e of each episode from its achieved goals (C2).

    ag: (..., T+1, dg). Returns (...,). Position p_t = ag_t[0:3]; U_t = g·m·(p_t,z − p_0,z),
    K_t = ½m‖Δp_t/dt‖², and for hand envs R_t = ½I‖Δφ_t/dt‖² with φ the Euler angles
    of ag_t[3:7], for t = 1..T. E_t = w_p U_t + w_l K_t + w_r R_t; ΔE_1 = E_1,
    ΔE_t = E_t − E_{t−1}; e = Σ_t clip(ΔE_t, 0, clip_energy).
    legacy_euler keeps the wrapped angles of the reference (a ±π jump is a spike of
    ≈ ½(2π/0.04)² ≈ 1.2·10⁴ before the clip); False unwraps them along time.
    """
    ag = np.asarray(ag, np.float64)
    p = ag[..., 0:3]
    U = GRAVITY * MASS * (p[..., 1:, 2] - p[..., :1, 2])
    K = 0.5 * MASS * np.square(np.diff(p, axis=-2) / DT).sum(-1)
    E = w_potential * U + w_linear * K
    if rotational:
        phi = quat_to_euler(ag[..., 3:7])
        if not legacy_euler:
            phi = np.unwrap(phi, axis=-2)
        E = E + w_rotational * 0.5 * INERTIA * np.square(np.diff(phi, axis=-2) / DT).sum(-1)
    dE = np.concatenate([E[..., :1], np.diff(E, axis=-1)], -1)
    return np.clip(dE, 0.0, clip_energy).sum(-1)


class HerebpSelector(Selector):
    """Energy-prioritised episode sampling behind the selection seam (C1–C3).

    ``select`` is the uniform base (the candidates are the batch) and the normaliser
    update uses plain uniform HER sampling (C1); only ``sample_episodes`` is weighted.
    Scores: the raw energy for rank_method 'none' (the default), else the 0-based rank
    of scipy ``rankdata(e, method)`` among the stored episodes, re-ranked after every
    store (C3). As in the reference, score-0 episodes are never drawn.
    """

    name = "herebp"

    def __init__(self, cfg: HerebpConfig, *, rotational: bool):
        self.cfg = cfg
        self.rotational = rotational
        self._energy = np.zeros((0, 0))  # (W, capacity), grown on demand
        self._n_seen = 0  # slots ever written (an upper bound on n_stored)
        self._cache: tuple[int, np.ndarray, np.ndarray] | None = None  # (n_stored, cdf, last positive)

    # ---- storage --------------------------------------------------------------------
    def on_store(self, slots: np.ndarray, ag: np.ndarray) -> None:
        c = self.cfg
        e = trajectory_energy(ag, rotational=self.rotational, w_potential=c.w_potential, w_linear=c.w_linear,
                              w_rotational=c.w_rotational, clip_energy=c.clip_energy,
                              legacy_euler=c.legacy_hand_energy)  # (W, R)
        W = slots.shape[0]
        need = int(slots.max()) + 1
        if self._energy.shape[0] != W or self._energy.shape[1] < need:
            grown = np.zeros((W, max(need, 2 * self._energy.shape[1])))
            grown[: self._energy.shape[0], : self._energy.shape[1]] = self._energy
            self._energy = grown
        self._energy[np.arange(W)[:, None], slots] = e  # overwritten slots get the new episode's energy
        self._n_seen = max(self._n_seen, need)
        self._cache = None

    def energies(self, n_stored: int) -> np.ndarray:
        """(W, n_stored) energies of the stored episodes."""
        return self._energy[:, :n_stored]

    def scores(self, n_stored: int) -> np.ndarray:
        """(W, n_stored) sampling weights score^(1/(τ+0.01)) (C1, C3), before normalisation."""
        e = self.energies(n_stored)
        if self.cfg.rank_method == "none":
            s = e
        else:
            s = rankdata(e, method=self.cfg.rank_method, axis=1) - 1.0
        return np.power(s, 1.0 / (self.cfg.temperature + 0.01))

    def _cdf(self, n_stored: int) -> tuple[np.ndarray, np.ndarray]:
        if self._cache is not None and self._cache[0] == n_stored:
            return self._cache[1], self._cache[2]
        s = self.scores(n_stored)
        tot = s.sum(1, keepdims=True)
        # Guard: the reference normalises by this sum, so a worker whose scores are all 0
        # (every stored episode has e = 0, or a single episode under a rank method) gets
        # 0/0 = NaN probabilities and the draw fails. Fall back to uniform over its stored
        # episodes instead.
        zero = ~(tot[:, 0] > 0)
        if zero.any():
            s = np.where(zero[:, None], 1.0, s)
            tot = s.sum(1, keepdims=True)
        cdf = np.cumsum(s, 1) / tot
        cdf[:, -1] = 1.0
        W = s.shape[0]
        # Last positive-weight slot per row: a uniform draw that rounds onto a row's end
        # lands there rather than on a zero-weight slot or the next worker's row.
        last_pos = n_stored - 1 - np.argmax((s > 0)[:, ::-1], axis=1)
        # Rows side by side: worker w's cdf shifted by w, one searchsorted for all rows.
        flat = (cdf + np.arange(W)[:, None]).ravel()
        self._cache = (n_stored, flat, last_pos)
        return flat, last_pos

    def sample_episodes(self, rng: np.random.Generator, n_stored: int, workers: int, n: int) -> np.ndarray:
        """Episode slots (W, n) with P(i) ∝ score_i^(1/(τ+0.01)), with replacement (C1)."""
        if self._energy.shape[0] != workers or n_stored > self._n_seen:
            raise ValueError(f"herebp: energies known for {self._n_seen} slots of {self._energy.shape[0]} workers, "
                             f"asked for {n_stored} of {workers}; on_store must see every stored episode")
        flat, last_pos = self._cdf(n_stored)
        off = np.arange(workers)[:, None]
        u = rng.random((workers, n)) + off
        # side='right': u lands in the slot i with cdf[i−1] ≤ u < cdf[i], never a 0-weight one.
        idx = np.searchsorted(flat, u.ravel(), side="right").reshape(workers, n) - off * n_stored
        return np.minimum(idx, last_pos[:, None])

    # ---- checkpoint -----------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        return {"energy": self._energy[:, : self._n_seen].copy(), "n_seen": self._n_seen}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self._energy = np.array(state["energy"], np.float64)
        self._n_seen = int(state["n_seen"])
        self._cache = None

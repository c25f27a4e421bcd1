"""Episode-major replay, one buffer per virtual worker, and HER "future" relabelling (A7, A8)."""

from __future__ import annotations

from typing import Callable

import numpy as np

from .selection.base import Candidates, Selector

RewardFn = Callable[[np.ndarray, np.ndarray], np.ndarray]

_FIELDS = ("o", "ag", "g", "u")


class ReplayBuffers:
    """W per-worker episode buffers held as one array with a leading worker axis.

    o, ag: (W, cap, T+1, d); g, u: (W, cap, T, d). Every worker stores the same number
    of episodes per cycle (R), so one ``n_stored`` serves all. Storage grows on demand
    up to ``capacity`` episodes per worker; once full, new episodes overwrite uniformly
    random slots, not FIFO (A7).
    """

    def __init__(self, workers: int, capacity: int, T: int, dims: dict[str, int]):
        self.W, self.capacity, self.T = workers, capacity, T
        self.dims = dims  # o, ag, g, u → feature size
        self.n_stored = 0
        self.data = {k: np.zeros((workers, 0, self._len(k), dims[k]), np.float32) for k in _FIELDS}
        # Which store() call last wrote each slot: incremental checkpoints save only what changed.
        # Not learner state (training never reads it), so state_dict leaves it out.
        self._stamp = np.zeros((workers, 0), np.int64)
        self._writes = 0

    def _len(self, k: str) -> int:
        return self.T + 1 if k in ("o", "ag") else self.T

    def _grow(self, need: int) -> None:
        have = self.data["o"].shape[1]
        if need <= have:
            return
        new = min(self.capacity, max(need, 2 * have, 64))
        for k, a in self.data.items():
            b = np.zeros((self.W, new) + a.shape[2:], np.float32)
            b[:, :have] = a
            self.data[k] = b
        stamp = np.zeros((self.W, new), np.int64)
        stamp[:, :have] = self._stamp[:, :have]
        self._stamp = stamp

    def store(self, ep: dict[str, np.ndarray], rng: np.random.Generator) -> np.ndarray:
        """Store R episodes per worker: ep[k] shaped (W, R, T(+1), d). Returns their slots (W, R)."""
        R = ep["o"].shape[1]
        n, cap = self.n_stored, self.capacity
        # baselines' _get_storage_idx: sequential while there is room, random slots after.
        if n + R <= cap:
            slots = np.broadcast_to(np.arange(n, n + R), (self.W, R)).copy()
        else:
            seq = np.arange(n, cap)
            rand = rng.integers(0, cap, size=(self.W, R - seq.size))
            slots = np.concatenate([np.broadcast_to(seq, (self.W, seq.size)), rand], axis=1)
        self._grow(min(cap, n + R))
        w = np.arange(self.W)[:, None]
        for k in _FIELDS:
            self.data[k][w, slots] = ep[k]
        self._writes += 1
        self._stamp[w, slots] = self._writes
        self.n_stored = min(cap, n + R)
        return slots

    def sample(self, k: int, selector: Selector, rng: np.random.Generator, sel_rng: np.random.Generator,
               future_p: float, reward_fn: RewardFn, from_slots: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """One batch: per worker, candidates → relabel → select → reward; concatenated (A8, A10).

        k: transitions per worker requested. from_slots (W, R) restricts the episodes to
        those (the normaliser update draws from the just-stored episodes only, A5).
        Returns o, o2, g, u, ag, ag2 shaped (W·k_out, d) and r (W·k_out,).
        """
        W, T = self.W, self.T
        normalizer = from_slots is not None
        C = selector.n_normalizer_candidates(k) if normalizer else selector.n_candidates(k)
        if normalizer:
            ep = np.take_along_axis(from_slots, rng.integers(0, from_slots.shape[1], size=(W, C)), axis=1)
        else:
            ep = selector.sample_episodes(rng, self.n_stored, W, C)
        t = rng.integers(0, T, size=(W, C))
        her = rng.random((W, C)) < future_p
        if selector.relabel_all and (not normalizer or selector.selects_normalizer):
            her[:] = True  # the same draws either way, so the rest of the stream does not shift
        # t_f uniform on {t+1, …, T}; t_f = t+1 makes g = ag' and so r = 0 (A8 step 3).
        t_f = t + 1 + (rng.random((W, C)) * (T - t)).astype(np.int64)
        # Gathers through flat row indices into (W·S·len, d) views of the episode arrays: the same
        # rows as indexing [w, ep, t] (S = allocated slots), with one index array instead of three.
        S = self.data["o"].shape[1]
        row = np.arange(W)[:, None] * S + ep  # (W, C) episode rows
        r1 = row * (T + 1)                    # their first step in o, ag (T+1 long)
        it, ig = r1 + t, row * T + t          # step t in o, ag and in g, u
        ag_v = self._rows("ag")
        ag, ag2 = ag_v[it], ag_v[it + 1]
        desired = self._rows("g")[ig]
        g = np.where(her[..., None], ag_v[r1 + t_f], desired)
        if type(selector).select is Selector.select:
            # Uniform selection keeps every candidate in order: the gathers below with idx = identity.
            i1 = it
            flat = lambda a: a.reshape(-1, a.shape[-1])  # noqa: E731
            out = {"g": flat(g), "ag": flat(ag), "ag2": flat(ag2)}
        else:
            cands = Candidates(g=g, ag=ag, ag_next=ag2, desired=desired, relabelled=her, episode=ep, t=t)
            idx = selector.select(cands, sel_rng, for_normalizer=normalizer)
            ep_s, t_s = np.take_along_axis(ep, idx, 1), np.take_along_axis(t, idx, 1)
            row_s = np.arange(W)[:, None] * S + ep_s
            i1, ig = row_s * (T + 1) + t_s, row_s * T + t_s
            take = lambda a: np.take_along_axis(a, idx[..., None], 1).reshape(-1, a.shape[-1])  # noqa: E731
            out = {"g": take(g), "ag": take(ag), "ag2": take(ag2)}
        i1, ig = i1.ravel(), ig.ravel()
        o_v = self._rows("o")
        out = {"o": o_v[i1], "o2": o_v[i1 + 1], "u": self._rows("u")[ig], **out}
        # Rewards only for what trains (B2 step 3); equal to recomputing all for HER.
        out["r"] = reward_fn(out["ag2"], out["g"])
        return out

    def sample_batches(self, n: int, k: int, selector: Selector, rng: np.random.Generator,
                       sel_rng: np.random.Generator, future_p: float, reward_fn: RewardFn) -> list[dict[str, np.ndarray]]:
        """n training batches: equal, bit for bit, to ``[self.sample(k, ...) for _ in range(n)]``.

        With uniform selection (HER, DDPG, HEREBP) only the draws go batch by batch, in the order
        sample() makes them (episodes, t, relabel coin, t_f), so the generator's stream is the same;
        the relabelling arithmetic and the gathers run once for all n batches (elementwise and pure
        copies, so the same values), and each batch's reward is computed on its own rows, as
        sample() does. A selector that selects goes through sample() n times.
        """
        if type(selector).select is not Selector.select:
            return [self.sample(k, selector, rng, sel_rng, future_p, reward_fn) for _ in range(n)]
        W, T = self.W, self.T
        C = selector.n_candidates(k)
        ep, t, coin, u_f = (np.empty((n, W, C), dt) for dt in (np.int64, np.int64, np.float64, np.float64))
        for b in range(n):
            ep[b] = selector.sample_episodes(rng, self.n_stored, W, C)
            t[b] = rng.integers(0, T, size=(W, C))
            coin[b] = rng.random((W, C))
            u_f[b] = rng.random((W, C))
        her = coin < future_p
        if selector.relabel_all:
            her[:] = True
        t_f = t + 1 + (u_f * (T - t)).astype(np.int64)
        S = self.data["o"].shape[1]
        row = np.arange(W)[:, None] * S + ep  # (n, W, C)
        r1 = row * (T + 1)
        it, ig = r1 + t, row * T + t
        ag_v = self._rows("ag")
        ag, ag2 = ag_v[it], ag_v[it + 1]
        g = np.where(her[..., None], ag_v[r1 + t_f], self._rows("g")[ig])
        o_v = self._rows("o")
        per = lambda a: a.reshape(n, W * C, a.shape[-1])  # noqa: E731  (batch b, its W·C rows, d)
        cols = {"o": per(o_v[it]), "o2": per(o_v[it + 1]), "u": per(self._rows("u")[ig]),
                "g": per(g), "ag": per(ag), "ag2": per(ag2)}
        out = []
        for b in range(n):
            batch = {key: a[b] for key, a in cols.items()}
            batch["r"] = reward_fn(batch["ag2"], batch["g"])
            out.append(batch)
        return out

    def _rows(self, k: str) -> np.ndarray:
        """data[k] as a (W·S·len, d) view: row (w·S + slot)·len + t is step t of that episode."""
        a = self.data[k]
        return a.reshape(-1, a.shape[-1])

    def state_dict(self) -> dict:
        n = self.n_stored
        return {"n_stored": n, **{k: v[:, :n].copy() for k, v in self.data.items()}}

    def load_state_dict(self, s: dict) -> None:
        n = int(s["n_stored"])
        self.data = {k: np.zeros((self.W, 0, self._len(k), self.dims[k]), np.float32) for k in _FIELDS}
        self._stamp = np.zeros((self.W, 0), np.int64)
        self._writes = 0
        self._grow(n)
        for k in _FIELDS:
            self.data[k][:, :n] = s[k]
        self.n_stored = n

    # ---- incremental state (cher_sweep.sweep.checkpoints) ----------------------------------
    @property
    def write_mark(self) -> int:
        """The number of store() calls so far (0 again after load_state_dict)."""
        return self._writes

    def written_since(self, mark: int) -> tuple[np.ndarray, np.ndarray]:
        """(worker, slot) index pairs, both (N,), of the slots some store() call after ``mark``
        wrote, worker-major; a slot overwritten twice appears once."""
        w, slot = np.nonzero(self._stamp[:, :self.n_stored] > mark)
        return w, slot

    def rows(self, w: np.ndarray, slot: np.ndarray) -> dict[str, np.ndarray]:
        """The stored episodes at (w, slot): o, ag (N, T+1, d); g, u (N, T, d)."""
        return {k: self.data[k][w, slot] for k in _FIELDS}

"""Replay and the HER sampler, exactly: stored state, slot order, the future step, the normaliser's sample size.

Exact behaviour written to kill the mutants `make mutation` found surviving (issue 8 item 7):
plain-loop oracles and properties on data that tells variants apart."""

from __future__ import annotations

import numpy as np

from cher_sweep.learner.replay import ReplayBuffers
from cher_sweep.learner.selection import Selector


# ---- replay state ------------------------------------------------------------------------

def test_replay_restore_keeps_float32_and_the_stored_episodes():
    T, dims = 5, {"o": 2, "ag": 3, "g": 3, "u": 1}
    rng = np.random.default_rng(0)
    buf = ReplayBuffers(2, capacity=10, T=T, dims=dims)
    ep = {k: rng.normal(size=(2, 2, T + 1 if k in ("o", "ag") else T, d)).astype(np.float32) for k, d in dims.items()}
    buf.store(ep, rng)
    other = ReplayBuffers(2, capacity=10, T=T, dims=dims)
    other.load_state_dict(buf.state_dict())
    assert other.n_stored == 2
    for k in dims:
        assert other.data[k].dtype == np.float32
        np.testing.assert_array_equal(other.data[k][:, :2], ep[k])
    b = other.sample(8, Selector(), np.random.default_rng(1), rng, 0.8, lambda a, g: -np.ones(a.shape[0], np.float32))
    assert all(v.dtype == np.float32 for v in b.values())


def test_store_fills_the_last_free_slots_in_order():
    T, dims = 3, {"o": 1, "ag": 1, "g": 1, "u": 1}
    buf = ReplayBuffers(2, capacity=4, T=T, dims=dims)
    rng = np.random.default_rng(0)
    ep = {k: np.zeros((2, 2, T + 1 if k in ("o", "ag") else T, 1), np.float32) for k in dims}
    assert buf.store(ep, rng).tolist() == [[0, 1]] * 2
    assert buf.store(ep, rng).tolist() == [[2, 3]] * 2  # n + R == capacity: still sequential
    assert buf.n_stored == 4


# ---- HER sampler: the future step and the normaliser's sample size -----------------------

def test_future_step_is_uniform_on_the_later_steps_for_every_candidate():
    T, dims = 8, {"o": 1, "ag": 1, "g": 1, "u": 1}
    buf = ReplayBuffers(1, capacity=4, T=T, dims=dims)
    ep = {k: np.zeros((1, 2, T + 1 if k in ("o", "ag") else T, 1), np.float32) for k in dims}
    ep["ag"][..., 0] = np.arange(T + 1)  # ag encodes its own step
    ep["g"][:] = -1.0
    rng = np.random.default_rng(0)
    buf.store(ep, rng)
    seen = {}

    class Spy(Selector):
        def select(self, cands, rng, for_normalizer=False):
            seen["c"] = cands
            return super().select(cands, rng, for_normalizer)

    buf.sample(40000, Spy(), rng, rng, 1.0, lambda a, g: np.zeros(a.shape[0], np.float32))
    c = seen["c"]
    t_f = c.g[0, :, 0].astype(int)
    for t in (0, 3):
        f = t_f[c.t[0] == t]
        counts = np.bincount(f - t - 1, minlength=T - t)
        assert len(counts) == T - t  # only {t+1..T}
        np.testing.assert_allclose(counts / counts.sum(), 1 / (T - t), atol=0.02)


def test_normaliser_sample_size_follows_the_selector():
    """B2: CHER authors send the normaliser 64 selected of 128; the paper variant (select_normalizer
    off) plain HER's R·T per worker."""
    from cher_sweep.config import TrainConfig
    from cher_sweep.learner.selection import CherSelector

    T, dims = 10, {"o": 2, "ag": 3, "g": 3, "u": 1}
    rng = np.random.default_rng(0)
    buf = ReplayBuffers(2, capacity=10, T=T, dims=dims)
    ep = {k: rng.normal(size=(2, 2, T + 1 if k in ("o", "ag") else T, d)).astype(np.float32) for k, d in dims.items()}
    slots = buf.store(ep, rng)
    r = lambda a, g: -np.ones(a.shape[0], np.float32)  # noqa: E731
    for variant, per_worker in (("authors", 64), ("paper", 2 * T)):
        cfg = TrainConfig.from_dict({"method": "cher", "cher": {"variant": variant}}).cher
        sel = CherSelector(cfg, rotation=False, stats_seed=np.random.SeedSequence(0))
        b = buf.sample(2 * T, sel, rng, np.random.default_rng(1), 0.8, r, from_slots=slots)
        assert len(b["o"]) == 2 * per_worker, variant
        assert len(buf.sample(2 * T, sel, rng, np.random.default_rng(1), 0.8, r)["o"]) == 2 * 64  # training: 64

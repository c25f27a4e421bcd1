

from __future__ import annotations

import numpy as np
import pytest
from cher_sweep.learner.replay import ReplayBuffers
from cher_sweep.learner.selection import Selector

T = 10
DIMS = {"o": 2, "ag": 3, "g": 3, "u": 1}


def episodes(W, R, start):
    """Episodes whose entries encode (worker, episode id, t) so gathers can be checked."""
    ep = {}
    w = np.arange(W)[:, None, None, None]
    e = (start + np.arange(R))[None, :, None, None]
    for k, d in DIMS.items():
        n = T + 1 if k in ("o", "ag") else T
        # the desired goal is constant over an episode; everything else encodes its step t
        t = np.arange(n)[None, None, :, None] * (k != "g")
        v = np.broadcast_to(10.0 * e + 0.01 * t + np.zeros(d), (W, R, n, d)).copy()
        v[..., 1:] = w  # feature 0 encodes (episode, t), the others the worker
        ep[k] = v.astype(np.float32)
    return ep


def dist_reward(ag, g):
    return -(np.linalg.norm(ag - g, axis=-1) > 1e-3).astype(np.float32)


def test_sequential_then_random_overwrite():
    buf = ReplayBuffers(3, capacity=5, T=T, dims=DIMS)
    rng = np.random.default_rng(0)
    s1 = buf.store(episodes(3, 2, 0), rng)
    s2 = buf.store(episodes(3, 2, 2), rng)
    assert s1.tolist() == [[0, 1]] * 3 and s2.tolist() == [[2, 3]] * 3
    s3 = buf.store(episodes(3, 2, 4), rng)  # one slot of room left, then a random one
    assert (s3[:, 0] == 4).all() and ((0 <= s3[:, 1]) & (s3[:, 1] < 5)).all()
    assert buf.n_stored == 5
    slots = np.concatenate([buf.store(episodes(3, 2, 10 + 2 * i), rng) for i in range(50)], axis=1)
    assert buf.n_stored == 5 and buf.data["o"].shape[1] == 5
    # random overwrite, not FIFO: all slots get hit, in no fixed order, differently per worker
    assert set(slots.ravel()) == set(range(5))
    assert not np.array_equal(slots[0], slots[1])
    # every stored episode is intact: worker w's slot holds worker w's data
    assert np.all(buf.data["o"][:, :, 0, 1] == np.arange(3)[:, None])


def test_future_relabelling():
    W, C = 2, 20000
    buf = ReplayBuffers(W, capacity=100, T=T, dims=DIMS)
    rng = np.random.default_rng(1)
    for i in range(5):
        buf.store(episodes(W, 2, 2 * i), rng)

    seen = {}

    class Spy(Selector):
        def select(self, cands, rng, for_normalizer=False):
            seen["c"] = cands
            return super().select(cands, rng, for_normalizer)

    b = buf.sample(C, Spy(), rng, np.random.default_rng(2), 0.8, dist_reward)
    c = seen["c"]
    # share relabelled ≈ future_p
    assert c.relabelled.mean() == pytest.approx(0.8, abs=0.01)
    # relabelled goals are achieved goals of the same episode at t_f ∈ {t+1..T}
    t_f = np.round((c.g[..., 0] % 10) * 100).astype(int)
    same_ep = np.floor(c.g[..., 0] / 10) == np.floor(buf.data["ag"][np.arange(W)[:, None], c.episode, 0, 0] / 10)
    rel = c.relabelled
    assert same_ep[rel].all()
    assert (t_f[rel] >= c.t[rel] + 1).all() and (t_f[rel] <= T).all()
    # every future step is reachable, including T and t+1
    assert (t_f[rel] == c.t[rel] + 1).any() and (t_f[rel] == T).any()
    # not relabelled keeps the desired goal
    np.testing.assert_array_equal(c.g[~rel], c.desired[~rel])
    # transition fields line up: o2 is o at t+1, ag is at t, reward recomputed from (ag', g)
    np.testing.assert_allclose(b["o2"][:, 0] - b["o"][:, 0], 0.01, atol=1e-3)
    np.testing.assert_array_equal(b["r"], dist_reward(b["ag2"], b["g"]))
    # t_f = t+1 gives g = ag' and so reward 0
    hit = (rel & (t_f == c.t + 1)).reshape(-1)
    assert (b["r"][hit] == 0).all()
    assert b["o"].shape == (W * C, 2) and b["r"].shape == (W * C,)


def test_ddpg_never_relabels():
    buf = ReplayBuffers(1, capacity=10, T=T, dims=DIMS)
    rng = np.random.default_rng(0)
    buf.store(episodes(1, 2, 0), rng)
    b = buf.sample(500, Selector(), rng, rng, 0.0, dist_reward)
    assert np.all(np.abs(b["g"][:, 0] % 10) < 1e-6)  # desired goals carry t = 0


def test_normalizer_sample_uses_only_new_episodes_of_each_worker():
    W = 3
    buf = ReplayBuffers(W, capacity=100, T=T, dims=DIMS)
    rng = np.random.default_rng(0)
    buf.store(episodes(W, 2, 0), rng)
    slots = buf.store(episodes(W, 2, 2), rng)
    b = buf.sample(2 * T, Selector(), rng, rng, 0.8, dist_reward, from_slots=slots)
    e = np.floor(b["o"][:, 0] / 10).reshape(W, -1)
    assert set(np.unique(e)) <= {2.0, 3.0}
    w = b["o"][:, 1].reshape(W, -1)
    assert np.all(w == np.arange(W)[:, None])


def test_state_roundtrip():
    buf = ReplayBuffers(2, capacity=10, T=T, dims=DIMS)
    rng = np.random.default_rng(0)
    for i in range(3):
        buf.store(episodes(2, 2, 2 * i), rng)
    other = ReplayBuffers(2, capacity=10, T=T, dims=DIMS)
    other.load_state_dict(buf.state_dict())
    a = buf.sample(64, Selector(), np.random.default_rng(5), rng, 0.8, dist_reward)
    b = other.sample(64, Selector(), np.random.default_rng(5), rng, 0.8, dist_reward)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])


# ---- exact behaviour against plain-loop oracles, written to kill what `make mutation` left alive (-m exact) ----

# ---- replay state ------------------------------------------------------------------------

@pytest.mark.exact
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


@pytest.mark.exact
def test_store_fills_the_last_free_slots_in_order():
    T, dims = 3, {"o": 1, "ag": 1, "g": 1, "u": 1}
    buf = ReplayBuffers(2, capacity=4, T=T, dims=dims)
    rng = np.random.default_rng(0)
    ep = {k: np.zeros((2, 2, T + 1 if k in ("o", "ag") else T, 1), np.float32) for k in dims}
    assert buf.store(ep, rng).tolist() == [[0, 1]] * 2
    assert buf.store(ep, rng).tolist() == [[2, 3]] * 2  # n + R == capacity: still sequential
    assert buf.n_stored == 4


# ---- HER sampler: the future step and the normaliser's sample size -----------------------

@pytest.mark.exact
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


@pytest.mark.exact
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


@pytest.mark.parametrize("future_p, capacity", [(0.8, 100), (0.0, 100), (0.8, 7)])
def test_a_cycles_batches_drawn_at_once_are_n_single_samples_bit_for_bit(future_p, capacity):
    """``sample_batches`` (one gather for a cycle's batches) against ``sample`` called n times, the plain-loop
    oracle: the same batches, and the generators left at the same point of their streams."""
    W = 2
    buf = ReplayBuffers(W, capacity=capacity, T=T, dims=DIMS)
    fill = np.random.default_rng(3)
    for i in range(6):
        buf.store(episodes(W, 2, 2 * i), fill)
    sel = Selector()
    a, a_sel = np.random.default_rng(11), np.random.default_rng(12)
    b, b_sel = np.random.default_rng(11), np.random.default_rng(12)
    want = [buf.sample(16, sel, a, a_sel, future_p, dist_reward) for _ in range(5)]
    got = buf.sample_batches(5, 16, sel, b, b_sel, future_p, dist_reward)
    assert len(got) == len(want)
    for g, w in zip(got, want):
        assert g.keys() == w.keys()
        for k in w:
            assert g[k].dtype == w[k].dtype and np.array_equal(g[k], w[k]), k
    assert a.bit_generator.state == b.bit_generator.state and a_sel.bit_generator.state == b_sel.bit_generator.state

"""What the selectors, the normaliser and the critic of the learner really receive.

The selectors are fed through ``ReplayBuffers.sample`` with data where every quantity they
could be handed differs: the relabelled goal, the achieved goal at t and at t+1, the desired
goal, the observation. Each check gathers the expected value independently from the stored
arrays by (worker, episode, t), so a sampler that reads ag at t+1 instead of t (or the desired
goal instead of the relabelled one) fails here.
"""

from __future__ import annotations

import numpy as np
import pytest

from cher_sweep import metrics as M
from cher_sweep.config import TrainConfig
from cher_sweep.learner.envs import make_env
from cher_sweep.learner.replay import ReplayBuffers
from cher_sweep.learner.selection import CherSelector, HerebpSelector, Selector
from cher_sweep.learner.selection import cher as ch
from cher_sweep.learner.selection.energy import trajectory_energy
from cher_sweep.learner.train import Learner

T = 6
DIMS = {"o": 4, "ag": 3, "g": 3, "u": 2}


def random_episodes(rng, W, R):
    """Continuous random data: o, ag, u, and a desired goal constant over each episode but
    unlike any achieved goal, so every field and every (episode, t) is distinguishable."""
    ep = {k: rng.normal(size=(W, R, T + 1 if k in ("o", "ag") else T, d)).astype(np.float32)
          for k, d in DIMS.items()}
    ep["g"] = np.repeat(rng.normal(5.0, 1.0, size=(W, R, 1, DIMS["g"])), T, axis=2).astype(np.float32)
    return ep


def filled(rng, W=2, episodes=8):
    buf = ReplayBuffers(W, capacity=100, T=T, dims=DIMS)
    for _ in range(episodes // 2):
        slots = buf.store(random_episodes(rng, W, 2), rng)
    return buf, slots


def reward(ag2, g):
    """A reward that depends on both arguments, so swapped or stale inputs show."""
    return -np.abs(ag2 - g).sum(-1).astype(np.float32)


def spy(cls):
    class Spy(cls):
        def select(self, cands, rng, for_normalizer=False):
            idx = super().select(cands, rng, for_normalizer)
            self.seen = (cands, np.array(idx))
            return idx
    return Spy


def check_candidates(buf, c, relabel_all=False):
    """Every field of Candidates against an independent gather from the buffer. With
    ``relabel_all`` (the paper variant's pool, Alg. 2) every candidate carries a hindsight goal."""
    d = buf.data
    w = np.arange(buf.W)[:, None]
    np.testing.assert_array_equal(c.ag, d["ag"][w, c.episode, c.t])  # the achieved goal at t, not t+1 (B2)
    np.testing.assert_array_equal(c.ag_next, d["ag"][w, c.episode, c.t + 1])
    np.testing.assert_array_equal(c.desired, d["g"][w, c.episode, c.t])
    np.testing.assert_array_equal(c.g[~c.relabelled], c.desired[~c.relabelled])
    # a relabelled goal is the achieved goal of the same episode at some t_f ∈ {t+1..T}
    ag_ep = d["ag"][w, c.episode]  # (W, C, T+1, dg)
    hit = (ag_ep == c.g[:, :, None, :]).all(-1)  # (W, C, T+1)
    steps = np.arange(T + 1)
    later = hit & (steps > c.t[..., None])
    assert later[c.relabelled].any(-1).all()
    assert not hit[~c.relabelled].any()  # the desired goal is none of the achieved ones
    assert c.relabelled.all() if relabel_all else (c.relabelled.any() and (~c.relabelled).any())


def check_batch(buf, c, idx, b):
    """The trained rows are the selected candidates' own transitions, rewarded on (ag', g)."""
    d = buf.data
    w = np.arange(buf.W)[:, None]
    ep, t = np.take_along_axis(c.episode, idx, 1), np.take_along_axis(c.t, idx, 1)
    pick = lambda a: np.take_along_axis(a, idx[..., None], 1).reshape(-1, a.shape[-1])  # noqa: E731
    np.testing.assert_array_equal(b["o"], d["o"][w, ep, t].reshape(-1, DIMS["o"]))
    np.testing.assert_array_equal(b["o2"], d["o"][w, ep, t + 1].reshape(-1, DIMS["o"]))
    np.testing.assert_array_equal(b["u"], d["u"][w, ep, t].reshape(-1, DIMS["u"]))
    np.testing.assert_array_equal(b["g"], pick(c.g))
    np.testing.assert_array_equal(b["ag"], pick(c.ag))
    np.testing.assert_array_equal(b["ag2"], pick(c.ag_next))
    np.testing.assert_array_equal(b["r"], reward(b["ag2"], b["g"]))


def test_her_selector_gets_the_named_quantities():
    rng = np.random.default_rng(0)
    buf, _ = filled(rng)
    sel = spy(Selector)()
    b = buf.sample(200, sel, rng, np.random.default_rng(1), 0.8, reward)
    c, idx = sel.seen
    check_candidates(buf, c)
    check_batch(buf, c, idx, b)
    assert b["o"].shape == (2 * 200, DIMS["o"])


@pytest.mark.parametrize("variant", ["authors", "paper"])
def test_cher_selects_on_relabelled_goal_ag_at_t_and_desired(variant):
    """CHER's choice equals cher_select on (g, ag_t, desired) gathered by hand; with ag_{t+1} or
    the desired goal in the wrong slot it would differ."""
    cfg = TrainConfig.from_dict({"method": "cher", "cher": {"variant": variant, "lambda_schedule": "fixed",
                                                            "fixed_lambda": 3.0}}).cher
    rng = np.random.default_rng(2)
    buf, _ = filled(rng, W=2, episodes=10)
    sel = spy(CherSelector)(cfg, rotation=False, stats_seed=np.random.SeedSequence(0))
    b = buf.sample(64, sel, rng, np.random.default_rng(7), 0.8, reward)
    c, idx = sel.seen
    assert c.g.shape[1] == cfg.candidates and idx.shape == (2, cfg.selected)
    assert cfg.relabel_all == (variant == "paper")
    check_candidates(buf, c, relabel_all=cfg.relabel_all)
    check_batch(buf, c, idx, b)

    d, w = buf.data, np.arange(2)[:, None]
    X = c.g.astype(np.float64)
    Y = d["ag"][w, c.episode, c.t].astype(np.float64)
    Y_next = d["ag"][w, c.episode, c.t + 1].astype(np.float64)
    D = d["g"][w, c.episode, c.t].astype(np.float64)
    kw = dict(k=cfg.selected, m=cfg.m, lam=3.0, graph_k=cfg.graph_k, self_similarity=cfg.self_similarity,
              proximity_mode=cfg.proximity, coverage_quirk=cfg.coverage_quirk,
              proximity_bandwidth=cfg.proximity_bandwidth)

    def expected(X, Y, D):
        u = ch.greedy_uniforms(np.random.default_rng(7), 2, cfg.candidates, cfg.selected, cfg.m)
        return ch.cher_select(X, Y, D, u, **kw)[0]

    np.testing.assert_array_equal(idx, expected(X, Y, D))
    # the test is sensitive to the wiring it guards
    wrong = Y_next if variant == "authors" else Y  # the paper's proximity reads the desired goal
    wrong_d = D if variant == "authors" else X
    assert not np.array_equal(idx, expected(X, wrong, wrong_d))


def test_cher_normaliser_samples_come_from_the_new_episodes_through_the_selector():
    cfg = TrainConfig.from_dict({"method": "cher"}).cher
    rng = np.random.default_rng(3)
    buf, slots = filled(rng, W=2, episodes=10)
    sel = spy(CherSelector)(cfg, rotation=False, stats_seed=np.random.SeedSequence(0))
    b = buf.sample(2 * T, sel, rng, np.random.default_rng(4), 0.8, reward, from_slots=slots)
    c, idx = sel.seen
    check_candidates(buf, c)
    check_batch(buf, c, idx, b)
    assert idx.shape == (2, cfg.selected)  # B2: the normaliser sees 64 selected, not R·T
    assert all(set(c.episode[w]) == set(slots[w]) for w in range(2))  # both new episodes, only they


def test_herebp_draws_episodes_by_the_energy_of_their_achieved_goals():
    """Only the episode with energy trains; t stays uniform and relabelling is HER's (C1)."""
    cfg = TrainConfig.from_dict({"method": "herebp"}).herebp
    sel = spy(HerebpSelector)(cfg, rotational=False)
    rng = np.random.default_rng(5)
    buf = ReplayBuffers(2, capacity=100, T=T, dims=DIMS)
    for i in range(3):
        ep = random_episodes(rng, 2, 2)
        ep["ag"][:] = ep["ag"][:, :, :1]  # still: zero energy (no motion, no height gain)
        if i == 1:
            ep["ag"][1, 0, 1:, 2] += 0.5  # worker 1, episode 2: lifted once, U > 0
        slots = buf.store(ep, rng)
        sel.on_store(slots, ep["ag"])
    e = sel.energies(buf.n_stored)
    np.testing.assert_allclose(e, trajectory_energy(buf.data["ag"][:, :buf.n_stored], rotational=False))
    assert (e[0] == 0).all() and (e[1] > 0).sum() == 1
    b = buf.sample(300, sel, rng, np.random.default_rng(6), 0.8, reward)
    c, idx = sel.seen
    check_candidates(buf, c)
    check_batch(buf, c, idx, b)
    assert (c.episode[1] == 2).all()  # the only positive-energy episode of worker 1
    assert len(set(c.episode[0])) == buf.n_stored  # worker 0: all zero, so the uniform fallback
    assert len(set(c.t[1])) == T


# --------------------------------------------------------------------------------------
# item 2: the reward the learner trains on


def smoke(env, **kw):
    d = {"env": env, "scale": "smoke", "epochs": 1, "cycles": 1, "batches": 4, "test_rollouts": 1}
    d.update(kw)
    return TrainConfig.from_dict(d)


def record_batches(learner):
    """Keep every batch the learner's update sees (an observer: the update still runs)."""
    seen = []
    update = learner.agent.update

    def observed(batch):
        seen.append({k: np.array(v) for k, v in batch.items()})
        return update(batch)

    learner.agent.update = observed
    return seen


def per_row(env, ag2, g):
    return np.array([env.compute_reward(ag2[i].astype(np.float64), g[i].astype(np.float64), None)
                     for i in range(len(g))], np.float32)


@pytest.mark.parametrize("env_id", ["FetchReach-v4", "HandReach-v3", "HandManipulateBlockRotateXYZ-v1",
                                    "HandManipulateEggFull-v1", "HandManipulatePenRotate-v1"])
def test_learner_trains_on_the_per_row_compute_reward(env_id):
    learner = Learner(smoke(env_id))
    seen = record_batches(learner)
    learner.run_epoch()
    assert len(seen) == 4
    oracle_env = make_env(env_id)
    for b in seen:
        np.testing.assert_array_equal(b["r"], per_row(oracle_env, b["ag2"], b["g"]))


def pen_goals_with_z_only_rotations(env, rng, n=32):
    """Goals, achieved goals equal to them up to a rotation about z (a Pen success), and a few
    far ones: where the upstream batched reward (row 2 overwritten) is wrong."""
    from gymnasium_robotics.utils import rotations

    env.reset(seed=0)
    g = np.repeat(env.goal[None], n, 0).astype(np.float64)
    e = rotations.quat2euler(g[:, 3:])
    e[:, 2] += rng.uniform(-2.5, 2.5, n)
    ag = g.copy()
    ag[:, 3:] = rotations.euler2quat(e)
    ag[n // 2:, 3:] = np.roll(ag[n // 2:, 3:], 1, axis=-1)  # far rotations: failures
    return ag, g


def test_pen_learner_scores_the_fixed_reward_unless_legacy_is_set():
    rng = np.random.default_rng(0)
    fixed = Learner(smoke("HandManipulatePenRotate-v1"))
    legacy = Learner(smoke("HandManipulatePenRotate-v1", legacy_pen_reward=True))
    env = make_env("HandManipulatePenRotate-v1")
    ag, g = pen_goals_with_z_only_rotations(env, rng)
    truth = per_row(env, ag, g)
    upstream = env.compute_reward(ag, g, None).astype(np.float32)
    assert not np.array_equal(truth, upstream)  # the data shows the bug
    np.testing.assert_array_equal(fixed.reward(ag, g), truth)
    np.testing.assert_array_equal(legacy.reward(ag, g), upstream)
    # …and the batches it trains on: legacy gets the upstream batched reward, row 2 included
    seen = record_batches(legacy)
    legacy.run_epoch()
    for b in seen:
        np.testing.assert_array_equal(b["r"], env.compute_reward(b["ag2"].astype(np.float64),
                                                                 b["g"].astype(np.float64), None))
    assert any(b["r"][2] == 0 for b in seen)  # upstream's row 2 is always "reached"


def test_learner_feeds_herebp_the_stored_achieved_goals():
    cfg = smoke("HandReach-v3", method="herebp", workers=2, cycles=2)
    learner = Learner(cfg)
    learner.run_epoch()
    n = learner.buffers.n_stored
    assert n == 2 * cfg.rollouts_per_worker
    want = trajectory_energy(learner.buffers.data["ag"][:, :n], rotational=True)  # hand branch (C4)
    np.testing.assert_allclose(learner.selector.energies(n), want)


def test_learner_cher_selection_stats_are_reported():
    cfg = smoke("FetchReach-v4", method="cher")
    # η per call follows from λ's growth per epoch over this budget's sampler calls (eta_form: per_epoch)
    # (B4: s = 0 … calls − 1 within an epoch), here 1 cycle × (1 + 4) calls
    eta = cfg.cher.eta
    assert (1 + eta) ** (cfg.cycles * (1 + cfg.batches) - 1) == pytest.approx(cfg.cher.lambda_growth_per_epoch)
    h = Learner(cfg).run_epoch()
    # the normaliser call (s = 0) advances s but is not counted; the 4 training calls run at s = 1..4 (B2, B4)
    assert h[M.LAMBDA] == pytest.approx(np.mean((1 + eta) ** np.arange(1, 5)), rel=1e-12)


# --------------------------------------------------------------------------------------
# A5: what the normaliser is fed, once per cycle

# Where the running count starts, in pooled units: docs/algorithm.md A5's exact single-process
# equivalent of N MPI workers starts at N.
def count_start(cfg):
    # A5: N per-worker totals start at count 1 and are averaged as MPI did, i.e. pooled from N
    return cfg.workers


@pytest.mark.parametrize("method, per_worker", [("her", 2 * 50), ("cher", 64)])
def test_learner_normaliser_gets_the_new_episodes_relabelled_samples(method, per_worker):
    cfg = smoke("FetchReach-v4", method=method, workers=2, cycles=2, batches=1)
    learner = Learner(cfg)
    sampled, fed = [], []
    sample, feed = learner.buffers.sample, learner.agent.update_normalizers

    def observed_sample(*a, **kw):
        out = sample(*a, **kw)
        if kw.get("from_slots") is not None:
            sampled.append({k: np.array(v) for k, v in out.items()})
        return out

    def observed_feed(o, g):
        fed.append((np.array(o), np.array(g)))
        return feed(o, g)

    learner.buffers.sample, learner.agent.update_normalizers = observed_sample, observed_feed
    learner.run_epoch()
    assert len(sampled) == len(fed) == cfg.cycles  # once per cycle, right after storing
    for s, (o, g) in zip(sampled, fed):
        np.testing.assert_array_equal(o, s["o"])
        np.testing.assert_array_equal(g, s["g"])  # the relabelled goal, not ag or the desired one
        assert len(o) == cfg.workers * per_worker  # R·T per worker (HER), 64 selected per worker (CHER, B2)
    n = sum(len(o) for o, _ in fed)
    o_all = np.clip(np.concatenate([o for o, _ in fed]).astype(np.float64), -200, 200)
    g_all = np.clip(np.concatenate([g for _, g in fed]).astype(np.float64), -200, 200)
    on, gn = learner.agent.o_norm, learner.agent.g_norm
    assert on.count[0] == gn.count[0] == count_start(cfg) + n
    for norm, x in ((on, o_all), (gn, g_all)):
        c = count_start(cfg) + n
        mean = x.sum(0) / c
        std = np.sqrt(np.maximum(0.01 ** 2, np.square(x).sum(0) / c - mean ** 2))
        np.testing.assert_allclose(norm.mean, mean, rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(norm.std, std, rtol=1e-4, atol=1e-6)

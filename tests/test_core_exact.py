"""Exact behaviour of small core functions, written to kill the mutants `make mutation` found
surviving (issue 8 item 7): plain-loop oracles and properties on data that tells variants apart."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cher_sweep.learner.ddpg import exploration_actions
from cher_sweep.learner.replay import ReplayBuffers
from cher_sweep.learner.selection import Selector
from cher_sweep.learner.selection import cher as ch


# ---- exploration (A6) -------------------------------------------------------------------

def loop_exploration(u, rng, noise_eps, random_eps, max_u):
    """A6 row by row, consuming the generator in the documented order (noise, coin, uniform)."""
    b, du = u.shape
    noise = rng.standard_normal((b, du))
    coin = rng.random(b)
    rand_u = rng.uniform(-max_u, max_u, size=(b, du))
    out = np.empty((b, du))
    for i in range(b):
        if coin[i] < random_eps:
            out[i] = rand_u[i]
        else:
            for j in range(du):
                out[i, j] = min(max(u[i, j] + noise_eps * max_u * noise[i, j], -max_u), max_u)
    return out.astype(np.float32)


@pytest.mark.parametrize("max_u", [1.0, 2.0])
def test_exploration_matches_the_row_loop(max_u):
    u = np.random.default_rng(0).uniform(-max_u, max_u, size=(500, 4)).astype(np.float32)
    got = exploration_actions(u, np.random.default_rng(1), 0.2, 0.3, max_u)
    want = loop_exploration(u, np.random.default_rng(1), 0.2, 0.3, max_u)
    np.testing.assert_array_equal(got, want)
    assert got.dtype == np.float32 and got.shape == u.shape


def test_exploration_noise_scale_clip_and_uniform_range():
    rng = np.random.default_rng(2)
    max_u = 2.0
    zero = np.zeros((20000, 3), np.float32)
    a = exploration_actions(zero, rng, 0.2, 0.0, max_u)
    assert a.std() == pytest.approx(0.2 * max_u, rel=0.03)  # std noise_eps·max_u (not /max_u)
    assert abs(a.mean()) < 0.01
    # big noise: clipped on both sides at ±max_u, and both bounds are reached
    a = exploration_actions(zero, rng, 10.0, 0.0, max_u)
    assert a.max() == max_u and a.min() == -max_u
    # random_eps = 1: Uniform(−max_u, max_u) for the whole action
    a = exploration_actions(zero + 0.5, rng, 0.0, 1.0, max_u)
    assert a.min() < -0.99 * max_u and a.max() > 0.99 * max_u and abs(a.mean()) < 0.03
    # random_eps = 0, noise 0: the greedy action unchanged
    g = np.random.default_rng(3).uniform(-1, 1, (50, 3)).astype(np.float32)
    np.testing.assert_array_equal(exploration_actions(g, rng, 0.0, 0.0, max_u), g)


# ---- CHER λ = ∞ and the kd-tree path ---------------------------------------------------

def test_top_k_ties_go_to_the_lower_index():
    signed = np.zeros((2, 128))
    signed[0, [5, 77]] = 1.0  # two clear winners, then 126 tied
    signed[1, 100:] = -1.0
    got = ch.top_k(signed, 10)
    assert got[0].tolist() == [5, 77, 0, 1, 2, 3, 4, 6, 7, 8]
    assert got[1].tolist() == list(range(10))


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_kdtree_duplicates_go_to_the_lowest_index_whatever_the_differing_axis(monkeypatch, axis):
    """Interleaved copies of two points that differ in one coordinate only: every node's 1-NN is
    its lowest-index other copy, on the tree path as on the dense scan."""
    rng = np.random.default_rng(axis)
    C = 60
    X = rng.normal(size=(2, C, 3))
    a, b = rng.normal(size=3), rng.normal(size=3)
    b[:] = a
    b[axis] += 0.5
    X[:, 0:30:2] = a  # copies of a at even slots, of b at odd ones, lots of exact ties
    X[:, 1:30:2] = b
    dense = ch.knn(X, 1)[0]
    monkeypatch.setattr(ch, "DENSE_MAX_CANDIDATES", 10)
    tree = ch.knn(X, 1)[0]
    np.testing.assert_array_equal(tree, dense)
    assert dense[0, 0, 0] == 2 and dense[0, 2, 0] == 0 and dense[0, 28, 0] == 0 and dense[0, 29, 0] == 1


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


# ---- HEREBP priorities (C3) ----------------------------------------------------------------

def lifted(heights, T=4):
    """ag (1, n, T+1, 3): episode i lifts the object by heights[i] at t = 1 and then holds it."""
    ag = np.zeros((1, len(heights), T + 1, 3))
    ag[0, :, 1:, 2] = np.asarray(heights)[:, None]
    return ag


@pytest.mark.parametrize("method, ranks", [("min", [0, 1, 1, 3]), ("dense", [0, 1, 1, 2]),
                                           ("average", [0, 1.5, 1.5, 3]), ("none", None)])
def test_herebp_scores_rank_ties_by_the_configured_method(method, ranks):
    from cher_sweep.config import HerebpConfig
    from cher_sweep.learner.selection import HerebpSelector
    from cher_sweep.learner.selection.energy import trajectory_energy

    sel = HerebpSelector(HerebpConfig(rank_method=method, temperature=0.49), rotational=False)
    ag = lifted([0.0, 0.1, 0.1, 0.2])
    sel.on_store(np.arange(4)[None], ag)
    e = trajectory_energy(ag, rotational=False)[0]
    assert e[0] == 0 and e[1] == e[2] < e[3]
    base = e if ranks is None else np.asarray(ranks, float)
    np.testing.assert_allclose(sel.scores(4)[0], base ** 2.0)  # exponent 1/(τ + 0.01) = 2


def test_herebp_refuses_to_sample_episodes_it_has_not_seen():
    from cher_sweep.config import HerebpConfig
    from cher_sweep.learner.selection import HerebpSelector

    sel = HerebpSelector(HerebpConfig(), rotational=False)
    sel.on_store(np.array([[0, 1]] * 3), np.concatenate([lifted([0.1, 0.2])] * 3))  # 3 workers, 2 slots
    rng = np.random.default_rng(0)
    assert sel.sample_episodes(rng, 2, 3, 5).shape == (3, 5)
    with pytest.raises(ValueError, match=r"energies known for 2 slots of 3 workers, asked for 3 of 3"):
        sel.sample_episodes(rng, 3, 3, 5)
    with pytest.raises(ValueError, match=r"energies known for 2 slots of 3 workers, asked for 2 of 4"):
        sel.sample_episodes(rng, 2, 4, 5)


# ---- DDPG update: what it reports (A3) ---------------------------------------------------

def test_ddpg_update_reports_the_losses_and_q_of_the_pre_update_nets():
    import copy

    import torch

    from cher_sweep.config import DDPGConfig
    from cher_sweep.learner.ddpg import DDPG, td_target

    rng = np.random.default_rng(4)
    a = DDPG(5, 3, 2, DDPGConfig(action_l2=0.5), gamma=0.9, gen=torch.Generator().manual_seed(0))
    a.update_normalizers(rng.normal(size=(50, 5)), rng.normal(size=(50, 3)))
    n = 16
    b = {"o": rng.normal(size=(n, 5)).astype(np.float32), "o2": rng.normal(size=(n, 5)).astype(np.float32),
         "g": rng.normal(size=(n, 3)).astype(np.float32), "u": rng.uniform(-1, 1, (n, 2)).astype(np.float32),
         "r": -rng.integers(0, 2, n).astype(np.float32)}
    ref = copy.deepcopy(a)
    out = a.update(b)
    assert set(out) == {"loss_q", "loss_pi", "q"}
    with torch.no_grad():
        x, x2 = ref._input(b["o"], b["g"]), ref._input(b["o2"], b["g"])
        q = ref.critic(x, torch.from_numpy(b["u"]))
        y = td_target(torch.from_numpy(b["r"])[:, None], ref.critic_targ(x2, ref.actor_targ(x2)), 0.9, 10.0, True)
        pi = ref.actor(x)
        loss_pi = -ref.critic(x, pi).mean() + 0.5 * pi.pow(2).mean()
    torch.testing.assert_close(out["q"], q)
    torch.testing.assert_close(out["loss_q"], (y - q).pow(2).mean())
    torch.testing.assert_close(out["loss_pi"], loss_pi)
    assert out["q"].shape == (n, 1) and not out["loss_q"].requires_grad


# ---- normaliser defaults (A1: norm_eps 0.01, norm_clip 5) -------------------------------

def test_normalizer_defaults_are_the_papers():
    from cher_sweep.learner.normalizer import Normalizer

    n = Normalizer(2)
    n.update(np.zeros((10, 2)))  # zero variance: σ is the eps floor
    np.testing.assert_allclose(n.std, 0.01, rtol=1e-6)
    assert n.normalize(np.array([[100.0, -100.0]])).tolist() == [[5.0, -5.0]]


def test_normalizer_keeps_float32_totals():
    """A5: float32 running totals (as the reference's); the state a checkpoint stores is float32 too."""
    from cher_sweep.learner.normalizer import Normalizer

    n = Normalizer(3)
    n.update(np.random.default_rng(0).normal(size=(40, 3)))  # float64 input
    for k, v in n.state_dict().items():
        assert v.dtype == np.float32, k
    assert n.mean.dtype == n.std.dtype == np.float32
    assert n.normalize(np.zeros((2, 3))).dtype == np.float32


# ---- HER sampler: the future step and the normaliser's sample size ------------------------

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


def test_rbf_with_zero_bandwidth_is_quiet_and_exact():
    """σ = 0 (every goal duplicated) is a normal case in training: the σ → 0⁺ limit, without warnings."""
    import warnings

    d = np.array([[0.0, 0.5, 0.0], [1.0, 0.0, 2.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = ch.rbf(d, np.array([0.0, 2.0]))
    np.testing.assert_array_equal(out[0], [1.0, 0.0, 1.0])
    np.testing.assert_allclose(out[1], np.exp(-np.square(d[1]) / 4.0))


# ---- analysis: batched statistics, empty configurations ----------------------------------

def test_prob_improvement_batched_equals_the_per_replicate_loop():
    from analysis import stats

    x = np.array([[0.0, 0.5, 1.0], [1.0, 1.0, 1.0], [0.2, 0.2, 0.9]])  # replicates with different tie rates
    y = np.array([[0.5, 1.0], [1.0, 1.0], [0.1, 0.2]])
    want = [stats.prob_improvement(a, b) for a, b in zip(x, y)]
    np.testing.assert_allclose(stats._prob_improvement_batched(x, y), want)
    assert want == [pytest.approx((1 + 0.5 * 2) / 6), 0.5, pytest.approx((4 + 0.5 * 2) / 6)]


def test_a_configuration_without_a_common_epoch_gets_an_empty_row(tmp_path):
    from analysis import load_sweeps
    from analysis.curves import config_curves
    from analysis.synthetic import TrialSpec, make_sweep
    from analysis.tables import summarize

    sw = make_sweep(tmp_path, "gap", [TrialSpec(method="her", seeds=(s,)) for s in range(3)], epochs=2,
                    curve=lambda cfg, seed, epoch: 0.5)
    (f,) = [f for f in sw.glob("*/curves.csv") if ",her,,,,,,0," in f.read_text()]
    head, first, *rest = f.read_text().splitlines(keepends=True)
    f.write_text(head + "".join(rest))  # seed 0 never reported epoch 1 (an empty rate in a row is refused)
    s = summarize(config_curves(load_sweeps(sw).frame)).iloc[0]
    assert s["n_seeds"] == 3 and s["final_epoch"] == 0
    assert math.isnan(s["final_median"]) and math.isnan(s["auc_of_median"]) and math.isnan(s["best_median"])


def test_prob_improvement_ci_checks_tasks_and_honours_alpha():
    from analysis import stats

    x, y = [np.array([0.1, 0.5, 0.9, 0.3])], [np.array([0.2, 0.4, 0.6, 0.0])]
    with pytest.raises(ValueError, match="^xs and ys need the same, non-zero number of tasks$"):
        stats.prob_improvement_ci(x, y + y, np.random.default_rng(0))
    with pytest.raises(ValueError, match="non-zero number of tasks"):
        stats.prob_improvement_ci([], [], np.random.default_rng(0))
    p, lo95, hi95 = stats.prob_improvement_ci(x, y, np.random.default_rng(0), reps=500)
    p2, lo50, hi50 = stats.prob_improvement_ci(x, y, np.random.default_rng(0), reps=500, alpha=0.5)
    assert p == p2 == pytest.approx((1 + 3 + 4 + 2) / 16)
    assert lo95 < lo50 <= p <= hi50 < hi95  # same replicates, a narrower interval


def test_herebp_energy_keeps_the_wrapped_euler_angles_by_default():
    from cher_sweep.learner.selection.energy import trajectory_energy

    ag = np.zeros((3, 7))
    ag[:, 3] = 1.0  # identity quaternions, then a yaw that crosses ±π between t = 1 and t = 2
    for t, yaw in ((1, 3.1), (2, -3.1)):
        ag[t, 3:7] = [np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)]
    default = trajectory_energy(ag, rotational=True, clip_energy=1e9)
    legacy = trajectory_energy(ag, rotational=True, clip_energy=1e9, legacy_euler=True)
    unwrapped = trajectory_energy(ag, rotational=True, clip_energy=1e9, legacy_euler=False)
    assert default == legacy > 2 * unwrapped  # the wrap spike (C2) dominates


def test_cher_refuses_fewer_candidates_than_it_selects():
    from cher_sweep.config import CherConfig
    from cher_sweep.learner.selection import Candidates, CherSelector

    sel = CherSelector(CherConfig(), rotation=False, stats_seed=np.random.SeedSequence(0))
    z = np.zeros((1, 10, 3))
    c = Candidates(g=z, ag=z, ag_next=z, desired=z, relabelled=np.zeros((1, 10), bool),
                   episode=np.zeros((1, 10), int), t=np.zeros((1, 10), int))
    with pytest.raises(ValueError, match="cher.selected = 64 but only 10 candidates were drawn"):
        sel.select(c, np.random.default_rng(0))


# ---- batch 4 of the mutation run ------------------------------------------------------------

def _ddpg(**kw):
    import torch

    from cher_sweep.config import DDPGConfig
    from cher_sweep.learner.ddpg import DDPG

    return DDPG(3, 2, 2, DDPGConfig(**kw), gamma=0.9, gen=torch.Generator().manual_seed(0))


def test_clip_obs_applies_on_both_sides_to_o_and_g_before_the_normalisers():
    a = _ddpg(clip_obs=1.0)
    o = np.array([[-3.0, 0.5, 3.0], [2.0, -2.0, 0.0]])
    g = np.array([[-4.0, 4.0], [0.25, -0.25]])
    a.update_normalizers(o, g)
    np.testing.assert_allclose(a.o_norm.sum, np.clip(o, -1, 1).sum(0))
    np.testing.assert_allclose(a.g_norm.sum, np.clip(g, -1, 1).sum(0))
    x = a._input(o, g).numpy()
    want = np.concatenate([a.o_norm.normalize(np.clip(o, -1, 1)), a.g_norm.normalize(np.clip(g, -1, 1))], -1)
    np.testing.assert_allclose(x, want)


def test_action_penalty_is_on_actions_divided_by_max_u():
    import copy

    import torch

    a = _ddpg(max_u=2.0, action_l2=3.0)
    rng = np.random.default_rng(0)
    b = {"o": rng.normal(size=(8, 3)).astype(np.float32), "o2": rng.normal(size=(8, 3)).astype(np.float32),
         "g": rng.normal(size=(8, 2)).astype(np.float32), "u": rng.uniform(-2, 2, (8, 2)).astype(np.float32),
         "r": -np.ones(8, np.float32)}
    ref = copy.deepcopy(a)
    out = a.update(b)
    with torch.no_grad():
        x = ref._input(b["o"], b["g"])
        pi = ref.actor(x)
        want = -ref.critic(x, pi).mean() + 3.0 * (pi / 2.0).pow(2).mean()
    torch.testing.assert_close(out["loss_pi"], want)


def test_mann_whitney_on_identical_values_is_one():
    from analysis import stats

    assert stats.mann_whitney_p([0.5, 0.5, 0.5], [0.5, 0.5]) == 1.0
    assert stats.mann_whitney_p([0.0, 1.0], [0.0, 1.0]) == pytest.approx(1.0)


def test_store_fills_the_last_free_slots_in_order():
    T, dims = 3, {"o": 1, "ag": 1, "g": 1, "u": 1}
    buf = ReplayBuffers(2, capacity=4, T=T, dims=dims)
    rng = np.random.default_rng(0)
    ep = {k: np.zeros((2, 2, T + 1 if k in ("o", "ag") else T, 1), np.float32) for k in dims}
    assert buf.store(ep, rng).tolist() == [[0, 1]] * 2
    assert buf.store(ep, rng).tolist() == [[2, 3]] * 2  # n + R == capacity: still sequential
    assert buf.n_stored == 4


def test_build_graph_defaults_are_the_authors_graph():
    X = np.random.default_rng(0).normal(size=(2, 20, 3))
    g, h = ch.build_graph(X), ch.build_graph(X, 1, False)
    np.testing.assert_array_equal(g.cover, h.cover)
    np.testing.assert_array_equal(g.sim, h.sim)
    assert g.cover.shape == (2, 20, 1)


def test_proximity_names_a_bad_mode():
    z = np.zeros((1, 4, 3))
    with pytest.raises(ValueError, match=r"^cher.proximity: got 'nope'; allowed: distance_penalty \| rbf_to_desired$"):
        ch.proximity(z, z, z, np.ones(1), "nope")


def test_cher_may_select_all_its_candidates():
    from cher_sweep.config import CherConfig
    from cher_sweep.learner.selection import Candidates, CherSelector

    sel = CherSelector(CherConfig(candidates=8, selected=8), rotation=False, stats_seed=np.random.SeedSequence(0))
    X = np.random.default_rng(1).normal(size=(1, 8, 3))
    c = Candidates(g=X, ag=X + 0.1, ag_next=X, desired=X, relabelled=np.ones((1, 8), bool),
                   episode=np.zeros((1, 8), int), t=np.zeros((1, 8), int))
    assert sorted(sel.select(c, np.random.default_rng(0))[0].tolist()) == list(range(8))


def test_energy_of_float32_goals_is_computed_in_float64():
    from cher_sweep.learner.selection.energy import trajectory_energy

    ag = np.random.default_rng(0).normal(scale=0.05, size=(3, 11, 7)).astype(np.float32)
    np.testing.assert_array_equal(trajectory_energy(ag, rotational=True),
                                  trajectory_energy(ag.astype(np.float64), rotational=True))

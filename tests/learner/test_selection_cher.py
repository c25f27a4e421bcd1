"""CHER selection: batched kernels vs. plain-loop oracles (docs/algorithm.md B3), properties, selector state."""

from __future__ import annotations

import itertools
import math
import pickle
import zlib
import numpy as np
import pytest
from cher_sweep import metrics as M
from cher_sweep.config import TrainConfig
from cher_sweep.learner.selection import Candidates, CherSelector, make_selector
from cher_sweep.learner.selection import cher as ch
from oracles.selection_loops import loop_fl, loop_graph, loop_positions, loop_select

AUTHORS = dict(graph_k=1, self_similarity=False, proximity="distance_penalty", coverage_quirk=True)
PAPER = dict(graph_k=5, self_similarity=True, proximity="rbf_to_desired", coverage_quirk=False)
VARIANTS = {
    "authors": AUTHORS,
    "authors_clean": {**AUTHORS, "coverage_quirk": False},
    "authors_self": {**AUTHORS, "self_similarity": True},
    "authors_k3": {**AUTHORS, "graph_k": 3},
    "authors_rbf": {**AUTHORS, "proximity": "rbf_to_desired"},
    "paper": PAPER,
    "paper_quirk": {**PAPER, "coverage_quirk": True},
    "paper_k1": {**PAPER, "graph_k": 1},
    "paper_penalty": {**PAPER, "proximity": "distance_penalty"},
}


def _sets(rng, W=3, C=24, d=3):
    X = rng.normal(size=(W, C, d))
    Y = X + 0.3 * rng.normal(size=(W, C, d))
    D = rng.normal(size=(W, C, d))
    return X, Y, D


def _kernel(X, Y, D, u, *, k, m, lam, v):
    kw = dict(v)
    kw["proximity_mode"] = kw.pop("proximity")
    return ch.cher_select(X, Y, D, u, k=k, m=m, lam=lam, **kw)[0]


def _oracle(X, Y, D, u, *, k, m, lam, v):
    return np.array([loop_select(X[w], Y[w], D[w], u[:, w], k=k, m=m, lam=lam, **v) for w in range(X.shape[0])])


# ---- kernel ≡ oracle ---------------------------------------------------------------------

def test_draw_positions_match_loop_and_are_distinct():
    rng = np.random.default_rng(0)
    C, m = 9, 4
    u = rng.random((5, 3, m))
    pos = ch.draw_positions(u, C)
    for i in range(5):
        for w in range(3):
            assert list(pos[i, w]) == loop_positions(u[i, w], C - i)
            assert len(set(pos[i, w])) == m and pos[i, w].max() < C - i
    # each position equally likely for the first draw of a big batch
    u = rng.random((1, 20000, 3))
    counts = np.bincount(ch.draw_positions(u, 5).ravel(), minlength=5)
    assert np.allclose(counts / counts.sum(), 0.2, atol=0.01)


@pytest.mark.parametrize("name", sorted(VARIANTS))
@pytest.mark.parametrize("m", [3, 24])
def test_kernel_matches_oracle(name, m):
    # str hashes change between processes (PYTHONHASHSEED): seed from the names' bytes instead
    rng = np.random.default_rng(zlib.crc32(f"{name}/{m}".encode()))
    X, Y, D = _sets(rng)
    k = 12
    u = ch.greedy_uniforms(rng, 3, 24, k, m)
    for lam in (0.7, 3.0):
        got = _kernel(X, Y, D, u, k=k, m=m, lam=lam, v=VARIANTS[name])
        want = _oracle(X, Y, D, u, k=k, m=m, lam=lam, v=VARIANTS[name])
        np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("v", [AUTHORS, PAPER], ids=["authors", "paper"])
def test_exact_greedy_is_deterministic_and_matches_oracle(v):
    rng = np.random.default_rng(1)
    X, Y, D = _sets(rng, C=20)
    u = ch.greedy_uniforms(rng, 3, 20, 10, 20)
    assert u.shape[0] == 0  # m = |B|: no random draws at all
    got = _kernel(X, Y, D, u, k=10, m=20, lam=1.0, v=v)
    np.testing.assert_array_equal(got, _oracle(X, Y, D, u, k=10, m=20, lam=1.0, v=v))
    np.testing.assert_array_equal(got, _kernel(X, Y, D, u, k=10, m=20, lam=1.0, v=v))


def test_duplicates_and_zero_sigma_match_oracle():
    """Candidates drawn with replacement repeat; exact-duplicate ties go to the lower index."""
    rng = np.random.default_rng(2)
    X, Y, D = _sets(rng, C=24)
    X[:, 12:] = X[:, rng.integers(0, 12, 12)]  # half the goals repeat earlier ones
    X[:, 5] = X[:, 3]
    u = ch.greedy_uniforms(rng, 3, 24, 12, 3)
    for v in (AUTHORS, {**AUTHORS, "coverage_quirk": False}):
        np.testing.assert_array_equal(_kernel(X, Y, D, u, k=12, m=3, lam=0.5, v=v),
                                      _oracle(X, Y, D, u, k=12, m=3, lam=0.5, v=v))
    # Every goal duplicated → σ = 0 (the reference divides by 0): sim = [d = 0], no NaN.
    Z = np.repeat(X[:, :12], 2, axis=1)
    g = ch.build_graph(Z, 1, False)
    assert (g.sigma == 0).all() and np.isfinite(g.sim).all() and (g.sim == 1).all()
    got = _kernel(Z, Y, D, u, k=12, m=3, lam=0.5, v=AUTHORS)
    np.testing.assert_array_equal(got, _oracle(Z, Y, D, u, k=12, m=3, lam=0.5, v=AUTHORS))


def test_kdtree_path_agrees_with_dense_path(monkeypatch):
    rng = np.random.default_rng(3)
    X = rng.normal(size=(2, 60, 4))
    X[:, 40:] = X[:, :20]  # duplicates exercise the self/tie handling of the tree path
    dense = ch.knn(X, 1), ch.knn(X, 3)
    monkeypatch.setattr(ch, "DENSE_MAX_CANDIDATES", 10)
    tree = ch.knn(X, 1), ch.knn(X, 3)
    np.testing.assert_array_equal(tree[0][0], dense[0][0])
    np.testing.assert_allclose(tree[1][1], dense[1][1])  # same distances; ties may pick other twins


def test_dense_knn_matches_loop_order_with_ties():
    """The dense scan orders neighbours by (distance, index) exactly, K > 1 ties included."""
    rng = np.random.default_rng(10)
    X = np.round(rng.normal(size=(3, 40, 3)))  # integer points: many exactly equal distances
    X[:, 30:] = X[:, :10]
    for K in (1, 3, 6):
        idx, dist = ch.knn(X, K)
        for w in range(3):
            cover, _, _ = loop_graph(X[w].tolist(), K, False)
            assert idx[w].tolist() == cover


def test_facility_location_matches_loop():
    rng = np.random.default_rng(4)
    X, _, _ = _sets(rng, C=16)
    for K, selfsim in ((1, False), (4, True)):
        g = ch.build_graph(X, K, selfsim)
        mask = rng.random((3, 16)) < 0.4
        fl = ch.facility_location(g, mask)
        for w in range(3):
            cover, sims, _ = loop_graph(X[w].tolist(), K, selfsim)
            assert fl[w] == pytest.approx(loop_fl(np.flatnonzero(mask[w]).tolist(), cover, sims))


# ---- properties --------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["authors", "paper", "paper_quirk"])
def test_no_duplicate_indices(name):
    rng = np.random.default_rng(5)
    X, Y, D = _sets(rng, W=4, C=128)
    u = ch.greedy_uniforms(rng, 4, 128, 64, 3)
    idx = _kernel(X, Y, D, u, k=64, m=3, lam=1.0, v=VARIANTS[name])
    assert idx.shape == (4, 64)
    assert all(len(set(r)) == 64 for r in idx) and idx.min() >= 0 and idx.max() < 128


def test_lambda_inf_is_top_k_by_proximity():
    rng = np.random.default_rng(6)
    X, Y, D = _sets(rng, C=30)
    idx = _kernel(X, Y, D, None, k=10, m=3, lam=math.inf, v=AUTHORS)
    dist = np.linalg.norm(X - Y, axis=-1)
    np.testing.assert_array_equal(idx, np.argsort(dist, 1, kind="stable")[:, :10])
    idx = _kernel(X, Y, D, None, k=10, m=3, lam=math.inf, v=PAPER)
    near = np.argsort(np.linalg.norm(X - D, axis=-1), 1, kind="stable")[:, :10]  # max RBF = min distance
    np.testing.assert_array_equal(idx, near)
    # ties (duplicated distances) are broken by the lower index
    Xi = np.round(X * 4)  # small integers: x + 1 is exact, so every distance is exactly 1
    Y2 = Xi.copy()
    Y2[..., 0] += 1.0
    idx = _kernel(Xi, Y2, D, None, k=10, m=3, lam=math.inf, v=AUTHORS)
    np.testing.assert_array_equal(idx, np.broadcast_to(np.arange(10), (3, 10)))


@pytest.mark.parametrize("v", [AUTHORS, PAPER], ids=["authors", "paper"])
def test_lambda_zero_is_pure_diversity(v):
    rng = np.random.default_rng(7)
    X, Y, D = _sets(rng, C=24)
    u = ch.greedy_uniforms(rng, 3, 24, 12, 3)
    got = _kernel(X, Y, D, u, k=12, m=3, lam=0.0, v=v)
    np.testing.assert_array_equal(got, _oracle(X, Y, D, u, k=12, m=3, lam=0.0, v=v))
    # proximity inputs are irrelevant at λ = 0
    np.testing.assert_array_equal(got, _kernel(X, rng.normal(size=Y.shape), rng.normal(size=D.shape), u,
                                               k=12, m=3, lam=0.0, v=v))


def test_paper_greedy_reaches_one_minus_one_over_e_of_optimum():
    """Eq. 3 with the paper's graph is monotone submodular: exact greedy ≥ (1 − 1/e)·OPT."""
    rng = np.random.default_rng(8)
    C, k = 8, 3
    worst = 1.0
    for trial in range(30):
        X, Y, D = _sets(rng, W=1, C=C, d=2)
        lam = float(rng.choice([0.0, 0.3, 2.0]))
        K = int(rng.integers(1, 4))
        v = dict(PAPER, graph_k=K)
        u = ch.greedy_uniforms(rng, 1, C, k, C)
        got = _kernel(X, Y, D, u, k=k, m=C, lam=lam, v=v)[0]
        g = ch.build_graph(X, K, True)
        prox = ch.proximity(X, Y, D, g.sigma, "rbf_to_desired")[0][0]

        def F(A):
            mask = np.zeros((1, C), bool)
            mask[0, list(A)] = True
            return lam * prox[list(A)].sum() + ch.facility_location(g, mask)[0]

        opt = max(F(A) for A in itertools.combinations(range(C), k))
        worst = min(worst, F(got) / opt)
    assert worst >= 1 - 1 / math.e


# ---- the selector ------------------------------------------------------------------------

def _cfg(**cher):
    return TrainConfig.from_dict({"method": "cher", "cher": cher})


def _cands(rng, W=2, C=128, dg=3, T=50):
    g = rng.normal(size=(W, C, dg)).astype(np.float32)
    ag = (g + 0.2 * rng.normal(size=g.shape)).astype(np.float32)
    des = rng.normal(size=(W, C, dg)).astype(np.float32)
    return Candidates(g=g, ag=ag, ag_next=ag, desired=des, relabelled=rng.random((W, C)) < 0.8,
                      episode=rng.integers(0, 5, (W, C)), t=rng.integers(0, T, (W, C)))


def test_selector_sizes_and_normaliser():
    sel = make_selector(_cfg(), 50)
    assert isinstance(sel, CherSelector)
    assert sel.n_candidates(7) == 128 and sel.n_normalizer_candidates(100) == 128 and sel.selects_normalizer
    rng = np.random.default_rng(0)
    assert sel.select(_cands(rng), rng).shape == (2, 64)
    assert sel.select(_cands(rng), rng, for_normalizer=True).shape == (2, 64)
    paper = make_selector(_cfg(variant="paper"), 50)
    assert not paper.selects_normalizer and paper.n_normalizer_candidates(100) == 100
    assert paper.cfg.graph_k == 7
    lam0 = paper.lam
    c = _cands(rng, C=100)
    np.testing.assert_array_equal(paper.select(c, rng, for_normalizer=True), np.broadcast_to(np.arange(100), (2, 100)))
    assert paper.lam == lam0 and paper._s == 0  # plain HER normaliser samples leave s alone


def test_selection_uses_only_the_passed_generator():
    """Same draws as the bare kernel: the statistics' generator never touches the selection stream."""
    sel = make_selector(_cfg(), 50)
    c = _cands(np.random.default_rng(1))
    got = sel.select(c, np.random.default_rng(5))
    rng = np.random.default_rng(5)
    u = ch.greedy_uniforms(rng, 2, 128, 64, 3)
    want = ch.cher_select(c.g.astype(float), c.ag.astype(float), c.desired.astype(float), u, k=64, m=3, lam=1.0)[0]
    np.testing.assert_array_equal(got, want)


def test_lambda_per_call_with_epoch_reset_counts_normaliser_calls():
    sel = make_selector(_cfg(lambda0=2.0, eta_form="per_call", eta=0.5), 50)
    rng = np.random.default_rng(0)
    c = _cands(rng)
    sel.on_epoch_start(1)
    seen = []
    for call in range(5):
        seen.append(sel.lam)
        sel.select(c, rng, for_normalizer=(call % 3 == 0))
    assert seen == [2.0 * 1.5 ** s for s in range(5)]
    stats = sel.epoch_stats()  # training calls only: s = 1, 2, 4
    assert stats[M.LAMBDA] == pytest.approx(2.0 * (1.5 + 1.5 ** 2 + 1.5 ** 4) / 3)
    sel.on_store(np.zeros((2, 2), int), None)
    sel.on_epoch_start(2)
    assert sel.lam == 2.0
    per_call = make_selector(_cfg(lambda0=2.0, eta_form="per_call", eta=0.5, lambda_schedule="per_call"), 50)
    per_call.select(c, rng)
    per_call.on_epoch_start(2)
    assert per_call.lam == 3.0


def test_lambda_per_episode_over_the_whole_run():
    sel = make_selector(_cfg(variant="paper", lambda0=2.0, eta_form="per_call", eta=0.5), 50)
    assert sel.cfg.lambda_schedule == "per_episode"
    rng = np.random.default_rng(0)
    c = _cands(rng)
    slots = np.zeros((2, 2), int)  # R = 2 episodes per worker per store
    assert sel.lam == 2.0
    sel.on_epoch_start(1)
    sel.on_store(slots, None)
    assert sel.lam == 2.0  # the first cycle trains with λ0 (Alg. 2: λ rises after an episode's training)
    sel.select(c, rng)
    sel.select(c, rng)
    assert sel.lam == 2.0  # select calls do not move it
    sel.on_store(slots, None)
    assert sel.lam == pytest.approx(2.0 * 1.5 ** 2)
    sel.on_epoch_start(2)  # no reset
    sel.on_store(slots, None)
    assert sel.lam == pytest.approx(2.0 * 1.5 ** 4)


def test_fixed_lambda_and_inf():
    rng = np.random.default_rng(0)
    c = _cands(rng)
    sel = make_selector(_cfg(lambda_schedule="fixed", fixed_lambda=0.25), 50)
    sel.select(c, rng)
    assert sel.lam == 0.25
    inf = make_selector(_cfg(lambda_schedule="fixed", fixed_lambda="inf"), 50)
    idx = inf.select(c, rng)
    dist = np.linalg.norm(c.g.astype(float) - c.ag.astype(float), axis=-1)
    np.testing.assert_array_equal(idx, np.argsort(dist, 1, kind="stable")[:, :64])
    assert inf.epoch_stats()[M.LAMBDA] == math.inf


@pytest.mark.parametrize("env,rot", [("HandManipulatePenRotate-v1", True), ("HandManipulateBlockRotateXYZ-v1", True),
                                     ("HandManipulateEggFull-v1", False), ("FetchReach-v4", False)])
def test_rotation_slice_for_pen_and_block(env, rot):
    sel = make_selector(TrainConfig.from_dict({"env": env, "method": "cher", "cher": {"lambda0": 1.0}}), 100)
    assert sel.rotation is rot
    if env.startswith("Fetch"):
        return
    rng = np.random.default_rng(0)
    c = _cands(rng, dg=7, T=100)
    moved = Candidates(**{**c.__dict__, "g": c.g.copy(), "ag": c.ag.copy()})
    moved.g[..., :3] += rng.normal(size=moved.g[..., :3].shape).astype(np.float32)
    moved.ag[..., :3] += rng.normal(size=moved.ag[..., :3].shape).astype(np.float32)
    a = sel.select(c, np.random.default_rng(9))
    b = sel.select(moved, np.random.default_rng(9))
    assert np.array_equal(a, b) is rot  # positions are ignored exactly when sliced to [3:7]


def test_forced_slices():
    assert make_selector(_cfg(goal_slice="rotation"), 50).rotation
    env = {"env": "HandManipulatePenRotate-v1", "method": "cher", "cher": {"goal_slice": "full"}}
    assert not make_selector(TrainConfig.from_dict(env), 100).rotation


def test_epoch_stats_and_snapshot():
    sel = make_selector(_cfg(), 50)
    assert sel.snapshot() is None
    rng = np.random.default_rng(0)
    for _ in range(12):
        c = _cands(rng)
        idx = sel.select(c, rng)
    sel.select(_cands(rng), rng, for_normalizer=True)  # not the snapshot, not in the stats
    snap = sel.snapshot()
    assert snap["candidates"].dtype == np.float32 and snap["candidates"].shape == (128, 3)
    assert snap["selected"].dtype == bool and snap["selected"].sum() == 64
    np.testing.assert_array_equal(np.flatnonzero(snap["selected"]), np.sort(idx[0]))
    np.testing.assert_array_equal(snap["desired"], c.desired[0])
    st = sel.epoch_stats()
    assert set(st) == {M.LAMBDA, M.PROX_SELECTED, M.PROX_ALL, M.FL_SELECTED, M.FL_RANDOM}
    assert all(np.isfinite(v) for v in st.values())
    assert st[M.PROX_SELECTED] < st[M.PROX_ALL]  # the −λ‖g − ag‖ term prefers close relabels
    assert st[M.FL_SELECTED] > st[M.FL_RANDOM]  # the greedy beats a random subset on F_div
    assert all(math.isnan(v) for v in sel.epoch_stats().values())  # reset


def test_state_dict_round_trip_continues_bit_for_bit():
    cfg = _cfg(variant="paper")
    a = make_selector(cfg, 50)
    rng = np.random.default_rng(3)
    data = [_cands(np.random.default_rng(i)) for i in range(25)]
    for c in data[:13]:
        a.on_store(np.zeros((2, 2), int), None)
        a.select(c, rng)
    b = make_selector(cfg, 50)
    b.load_state_dict(pickle.loads(pickle.dumps(a.state_dict())))
    rng_b = np.random.Generator(np.random.PCG64())
    rng_b.bit_generator.state = rng.bit_generator.state
    for c in data[13:]:
        a.on_store(np.zeros((2, 2), int), None)
        b.on_store(np.zeros((2, 2), int), None)
        np.testing.assert_array_equal(a.select(c, rng), b.select(c, rng_b))
    assert a.epoch_stats() == b.epoch_stats()
    sa, sb = a.snapshot(), b.snapshot()
    assert all(np.array_equal(sa[k], sb[k]) for k in sa)


# ---- exact behaviour against plain-loop oracles, written to kill what `make mutation` left alive (-m exact) ----

# ---- λ = ∞ and the kd-tree path ----------------------------------------------------------

@pytest.mark.exact
def test_top_k_ties_go_to_the_lower_index():
    signed = np.zeros((2, 128))
    signed[0, [5, 77]] = 1.0  # two clear winners, then 126 tied
    signed[1, 100:] = -1.0
    got = ch.top_k(signed, 10)
    assert got[0].tolist() == [5, 77, 0, 1, 2, 3, 4, 6, 7, 8]
    assert got[1].tolist() == list(range(10))


@pytest.mark.exact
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


# ---- kernels -----------------------------------------------------------------------------

@pytest.mark.exact
def test_rbf_with_zero_bandwidth_is_quiet_and_exact():
    """σ = 0 (every goal duplicated) is a normal case in training: the σ → 0⁺ limit, without warnings."""
    import warnings

    d = np.array([[0.0, 0.5, 0.0], [1.0, 0.0, 2.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = ch.rbf(d, np.array([0.0, 2.0]))
    np.testing.assert_array_equal(out[0], [1.0, 0.0, 1.0])
    np.testing.assert_allclose(out[1], np.exp(-np.square(d[1]) / 4.0))


@pytest.mark.exact
def test_build_graph_defaults_are_the_authors_graph():
    X = np.random.default_rng(0).normal(size=(2, 20, 3))
    g, h = ch.build_graph(X), ch.build_graph(X, 1, False)
    np.testing.assert_array_equal(g.cover, h.cover)
    np.testing.assert_array_equal(g.sim, h.sim)
    assert g.cover.shape == (2, 20, 1)


@pytest.mark.exact
def test_proximity_names_a_bad_mode():
    z = np.zeros((1, 4, 3))
    with pytest.raises(ValueError, match=r"^cher.proximity: got 'nope'; allowed: distance_penalty \| rbf_to_desired$"):
        ch.proximity(z, z, z, np.ones(1), "nope")


# ---- the selector ------------------------------------------------------------------------

@pytest.mark.exact
def test_cher_refuses_fewer_candidates_than_it_selects():
    from cher_sweep.config import CherConfig
    from cher_sweep.learner.selection import Candidates, CherSelector

    sel = CherSelector(CherConfig(), rotation=False, stats_seed=np.random.SeedSequence(0))
    z = np.zeros((1, 10, 3))
    c = Candidates(g=z, ag=z, ag_next=z, desired=z, relabelled=np.zeros((1, 10), bool),
                   episode=np.zeros((1, 10), int), t=np.zeros((1, 10), int))
    with pytest.raises(ValueError, match="cher.selected = 64 but only 10 candidates were drawn"):
        sel.select(c, np.random.default_rng(0))


@pytest.mark.exact
def test_cher_may_select_all_its_candidates():
    from cher_sweep.config import CherConfig
    from cher_sweep.learner.selection import Candidates, CherSelector

    sel = CherSelector(CherConfig(candidates=8, selected=8), rotation=False, stats_seed=np.random.SeedSequence(0))
    X = np.random.default_rng(1).normal(size=(1, 8, 3))
    c = Candidates(g=X, ag=X + 0.1, ag_next=X, desired=X, relabelled=np.ones((1, 8), bool),
                   episode=np.zeros((1, 8), int), t=np.zeros((1, 8), int))
    assert sorted(sel.select(c, np.random.default_rng(0))[0].tolist()) == list(range(8))

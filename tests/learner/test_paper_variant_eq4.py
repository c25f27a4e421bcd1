"""CHER's paper variant, Eq. 4 (docs/algorithm.md B5.1, B5.7): relabel the whole pool, and a bandwidth that fits
goal-to-desired distances, so λ no longer buys unrelabelled transitions.

The measurement of the issue, on real FetchReach data: fill a learner's replay with real episodes, then
draw real candidate pools through the learner's sampler at fixed λ and count, among the selected, the
share that kept their desired goal (not relabelled).
"""

from __future__ import annotations

import numpy as np
import pytest

from cher_sweep.config import TrainConfig
from cher_sweep.learner.selection import cher as ch
from cher_sweep.learner.selection import make_selector
from cher_sweep.learner.train import Learner, train_epoch

LAMBDAS = (0.0, 1.0, 10.0, np.inf)


@pytest.fixture(scope="module")
def fetch_learner():
    cfg = TrainConfig.from_dict({"env": "FetchReach-v4", "method": "her", "scale": "smoke", "epochs": 1,
                                 "cycles": 10, "batches": 1, "seed": 3})
    learner = Learner(cfg)
    train_epoch(learner)  # 20 real episodes in the buffer
    return learner


def _selection_stats(learner, cher: dict, lam: float, calls: int = 40):
    """(unrelabelled share of the selected, mean ‖g − desired‖ of the selected) over real sampler calls."""
    cfg = TrainConfig.from_dict({"env": "FetchReach-v4", "method": "cher", "scale": "smoke",
                                 "cher": {**cher, "lambda_schedule": "fixed", "fixed_lambda": float(lam)}})
    sel = make_selector(cfg, learner.T)
    seen = []
    select = sel.select

    def recording(cands, rng, for_normalizer=False):
        idx = select(cands, rng, for_normalizer)
        w = np.arange(idx.shape[0])[:, None]
        dist = np.linalg.norm(cands.g - cands.desired, axis=-1)
        seen.append((cands.relabelled[w, idx].mean(), dist[w, idx].mean(), cands.relabelled.mean()))
        return idx

    sel.select = recording
    rng, sel_rng = np.random.default_rng(0), np.random.default_rng(1)
    for _ in range(calls):
        learner.buffers.sample(64, sel, rng, sel_rng, learner.cfg.future_p, learner.reward)
    kept, dist, pool = np.array(seen).mean(0)
    return 1.0 - kept, dist, 1.0 - pool


def test_authors_pool_with_eq4_prefers_unrelabelled_transitions(fetch_learner):
    """The problem, reproduced: Eq. 4 on the authors' pool (20 % keep g = desired, σ of the graph)."""
    shares = [_selection_stats(fetch_learner, {"proximity": "rbf_to_desired"}, lam)[0] for lam in LAMBDAS]
    assert shares[0] == pytest.approx(0.2, abs=0.06)
    assert shares[-1] > shares[0] + 0.1  # λ buys transitions that were never relabelled


def test_paper_variant_relabels_every_candidate_and_lambda_buys_proximity_instead(fetch_learner):
    out = [_selection_stats(fetch_learner, {"variant": "paper"}, lam) for lam in LAMBDAS]
    shares, dists, pool = zip(*out)
    assert max(pool) == 0.0 and max(shares) == 0.0  # nothing rises from 0.2 toward 0.4: every goal is a hindsight one
    # and the proximity term does something: the selected goals come closer to the desired ones as λ grows
    assert dists[-1] < dists[1] < dists[0]


def test_paper_variant_defaults():
    c = TrainConfig.from_dict({"method": "cher", "cher": {"variant": "paper"}}).cher
    assert (c.relabel_all, c.proximity, c.proximity_bandwidth) == (True, "rbf_to_desired", "to_desired")
    a = TrainConfig.from_dict({"method": "cher"}).cher
    assert (a.relabel_all, a.proximity_bandwidth) == (False, "graph")


def test_to_desired_bandwidth_is_the_mean_goal_to_desired_distance():
    rng = np.random.default_rng(0)
    X, D = rng.normal(size=(2, 30, 3)), rng.normal(size=(2, 30, 3))
    raw, signed = ch.proximity(X, X, D, np.array([1e-3, 1e-3]), "rbf_to_desired", "to_desired")
    for w in range(2):  # plain-loop oracle
        d = [float(np.sqrt(sum((X[w, j, k] - D[w, j, k]) ** 2 for k in range(3)))) for j in range(30)]
        s = sum(d) / len(d)
        np.testing.assert_allclose(raw[w], [np.exp(-(x / s) ** 2) for x in d], rtol=1e-12)
    np.testing.assert_array_equal(raw, signed)
    tiny, _ = ch.proximity(X, X, D, np.array([1e-3, 1e-3]), "rbf_to_desired", "graph")
    assert tiny.max() < 1e-6  # the graph's σ: sim ≈ 0 for every X ≠ D

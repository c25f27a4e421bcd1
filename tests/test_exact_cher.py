"""CHER selection, exactly: ties (λ = ∞ and the kd-tree path), σ = 0, the graph's defaults, refusals.

Exact behaviour written to kill the mutants `make mutation` found surviving (issue 8 item 7):
plain-loop oracles and properties on data that tells variants apart."""

from __future__ import annotations

import numpy as np
import pytest

from cher_sweep.learner.selection import cher as ch


# ---- λ = ∞ and the kd-tree path ----------------------------------------------------------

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


# ---- kernels -----------------------------------------------------------------------------

def test_rbf_with_zero_bandwidth_is_quiet_and_exact():
    """σ = 0 (every goal duplicated) is a normal case in training: the σ → 0⁺ limit, without warnings."""
    import warnings

    d = np.array([[0.0, 0.5, 0.0], [1.0, 0.0, 2.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = ch.rbf(d, np.array([0.0, 2.0]))
    np.testing.assert_array_equal(out[0], [1.0, 0.0, 1.0])
    np.testing.assert_allclose(out[1], np.exp(-np.square(d[1]) / 4.0))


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


# ---- the selector ------------------------------------------------------------------------

def test_cher_refuses_fewer_candidates_than_it_selects():
    from cher_sweep.config import CherConfig
    from cher_sweep.learner.selection import Candidates, CherSelector

    sel = CherSelector(CherConfig(), rotation=False, stats_seed=np.random.SeedSequence(0))
    z = np.zeros((1, 10, 3))
    c = Candidates(g=z, ag=z, ag_next=z, desired=z, relabelled=np.zeros((1, 10), bool),
                   episode=np.zeros((1, 10), int), t=np.zeros((1, 10), int))
    with pytest.raises(ValueError, match="cher.selected = 64 but only 10 candidates were drawn"):
        sel.select(c, np.random.default_rng(0))


def test_cher_may_select_all_its_candidates():
    from cher_sweep.config import CherConfig
    from cher_sweep.learner.selection import Candidates, CherSelector

    sel = CherSelector(CherConfig(candidates=8, selected=8), rotation=False, stats_seed=np.random.SeedSequence(0))
    X = np.random.default_rng(1).normal(size=(1, 8, 3))
    c = Candidates(g=X, ag=X + 0.1, ag_next=X, desired=X, relabelled=np.ones((1, 8), bool),
                   episode=np.zeros((1, 8), int), t=np.zeros((1, 8), int))
    assert sorted(sel.select(c, np.random.default_rng(0))[0].tolist()) == list(range(8))

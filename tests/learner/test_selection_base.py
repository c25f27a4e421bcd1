"""The base selector is HER's uniform selection: the candidates are the batch, episodes drawn uniformly."""

from __future__ import annotations

import numpy as np

from cher_sweep.learner.selection.base import Candidates, Selector


def _cands(w: int, c: int) -> Candidates:
    z = np.zeros((w, c, 3))
    return Candidates(z, z, z, z, np.zeros((w, c), bool), np.zeros((w, c), int), np.zeros((w, c), int))


def test_her_selects_every_candidate_in_order():
    s = Selector()
    assert s.n_candidates(64) == 64 and s.n_normalizer_candidates(100) == 100
    idx = s.select(_cands(2, 5), np.random.default_rng(0))
    assert idx.shape == (2, 5) and (idx == np.arange(5)).all()


def test_episodes_are_uniform_with_replacement_from_the_runs_generator():
    s = Selector()
    a = s.sample_episodes(np.random.default_rng(7), 10, 2, 5000)
    b = s.sample_episodes(np.random.default_rng(7), 10, 2, 5000)
    assert a.shape == (2, 5000) and (a == b).all()
    assert a.min() == 0 and a.max() == 9
    counts = np.bincount(a.ravel(), minlength=10)
    assert counts.min() > 0.8 * 1000 and counts.max() < 1.2 * 1000  # 10,000 draws over 10 slots


def test_her_has_no_state_and_no_statistics():
    s = Selector()
    assert s.name == "her" and not s.selects_normalizer and not s.relabel_all
    assert s.epoch_stats() == {} and s.snapshot() is None and s.state_dict() == {}
    s.load_state_dict({})

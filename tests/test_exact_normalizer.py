"""The normaliser, exactly: the paper's defaults (A1: norm_eps 0.01, norm_clip 5) and float32 totals (A5).

Exact behaviour written to kill the mutants `make mutation` found surviving (issue 8 item 7):
plain-loop oracles and properties on data that tells variants apart."""

from __future__ import annotations

import numpy as np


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



from __future__ import annotations

import numpy as np
from cher_sweep.learner.normalizer import Normalizer
import pytest


def test_matches_plain_running_statistics():
    rng = np.random.default_rng(0)
    n = Normalizer(3, eps=0.01, clip=5.0)
    chunks = [rng.normal(2.0, 3.0, size=(50, 3)) for _ in range(4)]
    for c in chunks:
        n.update(c)
    x = np.concatenate(chunks)
    count = 1 + len(x)  # count starts at 1, sums at 0 (A5)
    mean = x.sum(0) / count
    std = np.sqrt(np.maximum(0.01**2, (x**2).sum(0) / count - mean**2))
    np.testing.assert_allclose(n.mean, mean, rtol=1e-5)
    np.testing.assert_allclose(n.std, std, rtol=1e-4)
    y = np.array([[100.0, -100.0, 2.0]])
    out = n.normalize(y)
    assert out[0, 0] == 5.0 and out[0, 1] == -5.0
    np.testing.assert_allclose(out[0, 2], (2.0 - mean[2]) / std[2], rtol=1e-4)


def test_std_floor_and_state_roundtrip():
    n = Normalizer(2, eps=0.01)
    n.update(np.ones((10, 2)))
    assert np.all(n.std >= 0.01 - 1e-7)
    m = Normalizer(2, eps=0.01)
    m.load_state_dict(n.state_dict())
    np.testing.assert_array_equal(m.mean, n.mean)
    np.testing.assert_array_equal(m.std, n.std)


# ---- exact behaviour against plain-loop oracles, written to kill what `make mutation` left alive (-m exact) ----

@pytest.mark.exact
def test_normalizer_defaults_are_the_papers():
    from cher_sweep.learner.normalizer import Normalizer

    n = Normalizer(2)
    n.update(np.zeros((10, 2)))  # zero variance: σ is the eps floor
    np.testing.assert_allclose(n.std, 0.01, rtol=1e-6)
    assert n.normalize(np.array([[100.0, -100.0]])).tolist() == [[5.0, -5.0]]


@pytest.mark.exact
def test_normalizer_keeps_float32_totals():
    """A5: float32 running totals (as the reference's); the state a checkpoint stores is float32 too."""
    from cher_sweep.learner.normalizer import Normalizer

    n = Normalizer(3)
    n.update(np.random.default_rng(0).normal(size=(40, 3)))  # float64 input
    for k, v in n.state_dict().items():
        assert v.dtype == np.float32, k
    assert n.mean.dtype == n.std.dtype == np.float32
    assert n.normalize(np.zeros((2, 3))).dtype == np.float32

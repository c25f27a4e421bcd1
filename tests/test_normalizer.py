import numpy as np

from cher_sweep.learner.normalizer import Normalizer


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

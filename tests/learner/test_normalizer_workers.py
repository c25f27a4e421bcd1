"""The pooled normaliser of an N-worker run equals baselines' MPI normaliser (docs/algorithm.md A5)."""

import numpy as np
import pytest

from cher_sweep.learner.normalizer import Normalizer


def mpi_normaliser_stats(groups_per_cycle: list[list[np.ndarray]], eps: float = 0.01):
    """baselines' Normalizer under MPI, as a plain loop: per-worker totals start at count 1 and
    sums 0; each cycle every worker sums its own samples, the (sum, sumsq, count) increments
    are averaged over the N workers (MPI allreduce / N) and added to the totals. float64."""
    n_workers = len(groups_per_cycle[0])
    d = groups_per_cycle[0][0].shape[1]
    tot_sum, tot_sumsq, tot_count = np.zeros(d), np.zeros(d), 1.0
    for groups in groups_per_cycle:
        assert len(groups) == n_workers
        loc = [(x.sum(0), (x**2).sum(0), float(len(x))) for x in groups]
        tot_sum = tot_sum + sum(s for s, _, _ in loc) / n_workers
        tot_sumsq = tot_sumsq + sum(q for _, q, _ in loc) / n_workers
        tot_count = tot_count + sum(c for _, _, c in loc) / n_workers
    mean = tot_sum / tot_count
    std = np.sqrt(np.maximum(eps**2, tot_sumsq / tot_count - mean**2))
    return mean, std


@pytest.mark.parametrize("workers", [1, 2, 20])
def test_pooled_count_starting_at_workers_equals_mpi_average(workers):
    rng = np.random.default_rng(workers)
    cycles = [[rng.normal(4.0, 1.0, size=(100, 3)) for _ in range(workers)] for _ in range(3)]
    ours = Normalizer(3, eps=0.01, workers=workers)
    for c, groups in enumerate(cycles):
        ours.update(np.concatenate(groups))
        mean, std = mpi_normaliser_stats(cycles[:c + 1])
        np.testing.assert_allclose(ours.mean, mean, rtol=1e-5)
        np.testing.assert_allclose(ours.std, std, rtol=1e-4)


def test_one_pseudo_count_would_be_wrong_at_20_workers():
    """The difference the fix removes: |μ|/σ = 4, N = 20, one cycle of R·T = 100 samples per worker."""
    rng = np.random.default_rng(0)
    groups = [rng.normal(4.0, 1.0, size=(100, 1)) for _ in range(20)]
    _, std = mpi_normaliser_stats([groups])
    old = Normalizer(1, eps=0.01, workers=1)
    old.update(np.concatenate(groups))
    assert abs(old.std[0] / std[0] - 1) > 0.05  # ≈ 6.6 % (docs/algorithm.md A5)


def test_learner_normalisers_start_at_the_worker_count():
    from cher_sweep.config import TrainConfig
    from cher_sweep.learner.train import Learner
    L = Learner(TrainConfig.from_dict({"env": "FetchReach-v4", "scale": "smoke", "workers": 3}))
    assert L.agent.o_norm.count[0] == 3 and L.agent.g_norm.count[0] == 3

"""HEREBP, exactly: priorities and their ranks (C3), refusals, the trajectory energy's angles and precision (C2).

Exact behaviour written to kill the mutants `make mutation` found surviving (issue 8 item 7):
plain-loop oracles and properties on data that tells variants apart."""

from __future__ import annotations

import numpy as np
import pytest


# ---- priorities (C3) ---------------------------------------------------------------------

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


# ---- trajectory energy (C2) --------------------------------------------------------------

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


def test_energy_of_float32_goals_is_computed_in_float64():
    from cher_sweep.learner.selection.energy import trajectory_energy

    ag = np.random.default_rng(0).normal(scale=0.05, size=(3, 11, 7)).astype(np.float32)
    np.testing.assert_array_equal(trajectory_energy(ag, rotational=True),
                                  trajectory_energy(ag.astype(np.float64), rotational=True))

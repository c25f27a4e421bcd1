"""HEREBP: trajectory energy vs. a per-step oracle (docs/algorithm.md C2), energy-proportional sampling (C1, C3)."""

from __future__ import annotations

import math
import pickle
import numpy as np
import pytest
from scipy.stats import chisquare
from cher_sweep.config import TrainConfig
from cher_sweep.learner.selection import HerebpSelector, Selector, make_selector
from cher_sweep.learner.selection.energy import trajectory_energy
from oracles.selection_loops import loop_energy


def _quat(roll, pitch, yaw):
    """(w, x, y, z) of intrinsic roll–pitch–yaw, inverse of the C2 conversion."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return np.stack([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy], -1)


def _hand_traj(rng, T=20, yaw0=0.0, yaw_rate=0.05):
    pos = np.cumsum(0.01 * rng.normal(size=(T + 1, 3)), 0) + [1.0, 0.9, 0.2]
    t = np.arange(T + 1)
    q = _quat(0.1 * np.sin(t / 3), 0.05 * t / T, yaw0 + yaw_rate * t)
    return np.concatenate([pos, q], -1)


@pytest.mark.parametrize("legacy", [True, False])
@pytest.mark.parametrize("clip", [999.0, 0.5])
def test_energy_matches_oracle(legacy, clip):
    rng = np.random.default_rng(0)
    fetch = np.cumsum(0.02 * rng.normal(size=(4, 16, 3)), 1)
    got = trajectory_energy(fetch, rotational=False, clip_energy=clip, w_potential=0.7, w_linear=1.3)
    want = [loop_energy(e, rotational=False, clip_energy=clip, w_potential=0.7, w_linear=1.3) for e in fetch]
    np.testing.assert_allclose(got, want, rtol=1e-12)
    hand = np.stack([_hand_traj(rng, yaw0=3.0, yaw_rate=0.1) for _ in range(3)])
    got = trajectory_energy(hand, rotational=True, clip_energy=clip, w_rotational=0.5, legacy_euler=legacy)
    want = [loop_energy(e, rotational=True, clip_energy=clip, w_rotational=0.5, legacy_euler=legacy) for e in hand]
    np.testing.assert_allclose(got, want, rtol=1e-12)


def test_euler_wrap_spike_legacy_vs_unwrapped():
    rng = np.random.default_rng(1)
    traj = _hand_traj(rng, T=20, yaw0=math.pi - 0.3, yaw_rate=0.05)  # yaw crosses +π once
    traj[:, :3] = traj[0, :3]  # no translation: rotation energy only
    big = 1e9
    legacy = trajectory_energy(traj, rotational=True, clip_energy=big, legacy_euler=True)
    clean = trajectory_energy(traj, rotational=True, clip_energy=big, legacy_euler=False)
    spike = 0.5 * (2 * math.pi / 0.04) ** 2  # ≈ 1.2·10⁴ for one wrapped step (C2)
    assert legacy > 0.9 * spike and clean < 10
    assert legacy == pytest.approx(loop_energy(traj, rotational=True, clip_energy=big, legacy_euler=True))
    assert clean == pytest.approx(loop_energy(traj, rotational=True, clip_energy=big, legacy_euler=False))
    # the default clip (999) caps the spike's step
    assert trajectory_energy(traj, rotational=True, legacy_euler=True) <= 999 + clean + 1e-9


def _cfg(env="FetchReach-v4", **herebp):
    return TrainConfig.from_dict({"env": env, "method": "herebp", "herebp": herebp})


def test_make_selector_rotational_term_for_hand_only():
    assert not make_selector(_cfg(), 50).rotational
    assert make_selector(_cfg("HandReach-v3"), 50).rotational
    assert make_selector(_cfg("HandManipulateEggFull-v1"), 100).rotational
    sel = make_selector(_cfg(), 50)
    assert isinstance(sel, HerebpSelector) and not sel.selects_normalizer
    assert sel.n_candidates(64) == 64 and sel.n_normalizer_candidates(100) == 100


def _filled(sel, rng, W=2, n_calls=10, R=2, T=10, scale=None):
    for i in range(n_calls):
        slots = np.arange(i * R, (i + 1) * R)[None].repeat(W, 0)
        ag = np.cumsum((scale if scale is not None else 0.05) * rng.normal(size=(W, R, T + 1, 3)), 2)
        sel.on_store(slots, ag)
    return n_calls * R


def test_sampling_frequencies_proportional_to_energy():
    sel = make_selector(_cfg(), 10)
    rng = np.random.default_rng(2)
    n = _filled(sel, rng)
    e = sel.energies(n)
    assert (e > 0).all()
    draws = sel.sample_episodes(np.random.default_rng(3), n, 2, 200_000)
    assert draws.shape == (2, 200_000)
    for w in range(2):
        counts = np.bincount(draws[w], minlength=n)
        p = e[w] ** (1 / 1.01)
        assert chisquare(counts, counts.sum() * p / p.sum()).pvalue > 1e-3


def test_zero_energy_never_sampled_and_all_zero_guard():
    sel = make_selector(_cfg(), 10)
    rng = np.random.default_rng(4)
    ag = np.cumsum(0.05 * rng.normal(size=(2, 4, 11, 3)), 2)
    ag[0, 1] = 0.0  # a motionless episode: e = 0
    ag[1] = 0.0  # worker 1: every episode motionless
    sel.on_store(np.arange(4)[None].repeat(2, 0), ag)
    assert sel.energies(4)[0, 1] == 0 and (sel.energies(4)[1] == 0).all()
    d = sel.sample_episodes(np.random.default_rng(5), 4, 2, 40_000)
    assert 1 not in d[0]
    counts = np.bincount(d[1], minlength=4)  # guarded: uniform rather than NaN probabilities
    assert chisquare(counts).pvalue > 1e-3


@pytest.mark.parametrize("method", ["min", "dense", "average"])
def test_rank_methods_use_zero_based_ranks(method):
    sel = make_selector(_cfg(rank_method=method, temperature=0.0), 10)
    rng = np.random.default_rng(6)
    n = _filled(sel, rng, n_calls=3)
    e = sel.energies(n)
    order = np.argsort(np.argsort(e, 1), 1).astype(float)  # distinct energies: every method agrees
    np.testing.assert_allclose(sel.scores(n), order ** (1 / 0.01))
    d = sel.sample_episodes(np.random.default_rng(7), n, 2, 5000)
    assert not np.isin(np.argmin(e, 1)[:, None], d).any(axis=None)  # rank 0 is never drawn (C3)


def test_overwritten_slots_and_growing_capacity():
    sel = make_selector(_cfg(), 10)
    rng = np.random.default_rng(8)
    ag = np.cumsum(0.05 * rng.normal(size=(2, 2, 11, 3)), 2)
    sel.on_store(np.array([[0, 1], [0, 1]]), ag)
    sel.on_store(np.array([[2, 3], [2, 3]]), ag * 2)
    ag3 = np.cumsum(0.3 * rng.normal(size=(2, 2, 11, 3)), 2)
    sel.on_store(np.array([[1, 40], [3, 2]]), ag3)  # random overwrite; a slot beyond the capacity
    e = sel.energies(41)
    want = trajectory_energy(ag3, rotational=False)
    assert e[0, 1] == want[0, 0] and e[0, 40] == want[0, 1] and e[1, 3] == want[1, 0] and e[1, 2] == want[1, 1]
    assert e[0, 0] == trajectory_energy(ag, rotational=False)[0, 0]


def test_state_dict_round_trip_continues_bit_for_bit():
    a = make_selector(_cfg("HandReach-v3"), 10)
    rng = np.random.default_rng(9)
    ag = rng.normal(size=(2, 6, 11, 15)) * 0.05
    a.on_store(np.arange(6)[None].repeat(2, 0), ag)
    b = make_selector(_cfg("HandReach-v3"), 10)
    b.load_state_dict(pickle.loads(pickle.dumps(a.state_dict())))
    np.testing.assert_array_equal(a.sample_episodes(np.random.default_rng(1), 6, 2, 500),
                                  b.sample_episodes(np.random.default_rng(1), 6, 2, 500))
    more = rng.normal(size=(2, 2, 11, 15)) * 0.05
    a.on_store(np.array([[6, 7]] * 2), more)
    b.on_store(np.array([[6, 7]] * 2), more)
    np.testing.assert_array_equal(a.sample_episodes(np.random.default_rng(2), 8, 2, 500),
                                  b.sample_episodes(np.random.default_rng(2), 8, 2, 500))


def test_her_and_ddpg_are_uniform():
    for method in ("her", "ddpg"):
        sel = make_selector(TrainConfig.from_dict({"method": method}), 50)
        assert type(sel) is Selector


# ---- exact behaviour against plain-loop oracles, written to kill what `make mutation` left alive (-m exact) ----

# ---- priorities (C3) ---------------------------------------------------------------------

def lifted(heights, T=4):
    """ag (1, n, T+1, 3): episode i lifts the object by heights[i] at t = 1 and then holds it."""
    ag = np.zeros((1, len(heights), T + 1, 3))
    ag[0, :, 1:, 2] = np.asarray(heights)[:, None]
    return ag


@pytest.mark.exact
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


@pytest.mark.exact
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

@pytest.mark.exact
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


@pytest.mark.exact
def test_energy_of_float32_goals_is_computed_in_float64():
    from cher_sweep.learner.selection.energy import trajectory_energy

    ag = np.random.default_rng(0).normal(scale=0.05, size=(3, 11, 7)).astype(np.float32)
    np.testing.assert_array_equal(trajectory_energy(ag, rotational=True),
                                  trajectory_energy(ag.astype(np.float64), rotational=True))

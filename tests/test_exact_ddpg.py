"""DDPG, exactly: exploration actions (A6) against a row loop, what an update reports (A3), its inputs and penalty.

Exact behaviour written to kill the mutants `make mutation` found surviving (issue 8 item 7):
plain-loop oracles and properties on data that tells variants apart."""

from __future__ import annotations

import numpy as np
import pytest

from cher_sweep.learner.ddpg import exploration_actions


# ---- exploration (A6) --------------------------------------------------------------------

def loop_exploration(u, rng, noise_eps, random_eps, max_u):
    """A6 row by row, consuming the generator in the documented order (noise, coin, uniform)."""
    b, du = u.shape
    noise = rng.standard_normal((b, du))
    coin = rng.random(b)
    rand_u = rng.uniform(-max_u, max_u, size=(b, du))
    out = np.empty((b, du))
    for i in range(b):
        if coin[i] < random_eps:
            out[i] = rand_u[i]
        else:
            for j in range(du):
                out[i, j] = min(max(u[i, j] + noise_eps * max_u * noise[i, j], -max_u), max_u)
    return out.astype(np.float32)


@pytest.mark.parametrize("max_u", [1.0, 2.0])
def test_exploration_matches_the_row_loop(max_u):
    u = np.random.default_rng(0).uniform(-max_u, max_u, size=(500, 4)).astype(np.float32)
    got = exploration_actions(u, np.random.default_rng(1), 0.2, 0.3, max_u)
    want = loop_exploration(u, np.random.default_rng(1), 0.2, 0.3, max_u)
    np.testing.assert_array_equal(got, want)
    assert got.dtype == np.float32 and got.shape == u.shape


def test_exploration_noise_scale_clip_and_uniform_range():
    rng = np.random.default_rng(2)
    max_u = 2.0
    zero = np.zeros((20000, 3), np.float32)
    a = exploration_actions(zero, rng, 0.2, 0.0, max_u)
    assert a.std() == pytest.approx(0.2 * max_u, rel=0.03)  # std noise_eps·max_u (not /max_u)
    assert abs(a.mean()) < 0.01
    # big noise: clipped on both sides at ±max_u, and both bounds are reached
    a = exploration_actions(zero, rng, 10.0, 0.0, max_u)
    assert a.max() == max_u and a.min() == -max_u
    # random_eps = 1: Uniform(−max_u, max_u) for the whole action
    a = exploration_actions(zero + 0.5, rng, 0.0, 1.0, max_u)
    assert a.min() < -0.99 * max_u and a.max() > 0.99 * max_u and abs(a.mean()) < 0.03
    # random_eps = 0, noise 0: the greedy action unchanged
    g = np.random.default_rng(3).uniform(-1, 1, (50, 3)).astype(np.float32)
    np.testing.assert_array_equal(exploration_actions(g, rng, 0.0, 0.0, max_u), g)


# ---- the update: what it reports (A3) ----------------------------------------------------

def test_ddpg_update_reports_the_losses_and_q_of_the_pre_update_nets():
    import copy

    import torch

    from cher_sweep.config import DDPGConfig
    from cher_sweep.learner.ddpg import DDPG, td_target

    rng = np.random.default_rng(4)
    a = DDPG(5, 3, 2, DDPGConfig(action_l2=0.5), gamma=0.9, gen=torch.Generator().manual_seed(0))
    a.update_normalizers(rng.normal(size=(50, 5)), rng.normal(size=(50, 3)))
    n = 16
    b = {"o": rng.normal(size=(n, 5)).astype(np.float32), "o2": rng.normal(size=(n, 5)).astype(np.float32),
         "g": rng.normal(size=(n, 3)).astype(np.float32), "u": rng.uniform(-1, 1, (n, 2)).astype(np.float32),
         "r": -rng.integers(0, 2, n).astype(np.float32)}
    ref = copy.deepcopy(a)
    out = a.update(b)
    assert set(out) == {"loss_q", "loss_pi", "q"}
    with torch.no_grad():
        x, x2 = ref._input(b["o"], b["g"]), ref._input(b["o2"], b["g"])
        q = ref.critic(x, torch.from_numpy(b["u"]))
        y = td_target(torch.from_numpy(b["r"])[:, None], ref.critic_targ(x2, ref.actor_targ(x2)), 0.9, 10.0, True)
        pi = ref.actor(x)
        loss_pi = -ref.critic(x, pi).mean() + 0.5 * pi.pow(2).mean()
    torch.testing.assert_close(out["q"], q)
    torch.testing.assert_close(out["loss_q"], (y - q).pow(2).mean())
    torch.testing.assert_close(out["loss_pi"], loss_pi)
    assert out["q"].shape == (n, 1) and not out["loss_q"].requires_grad


# ---- inputs and the action penalty -------------------------------------------------------

def _ddpg(**kw):
    import torch

    from cher_sweep.config import DDPGConfig
    from cher_sweep.learner.ddpg import DDPG

    return DDPG(3, 2, 2, DDPGConfig(**kw), gamma=0.9, gen=torch.Generator().manual_seed(0))


def test_clip_obs_applies_on_both_sides_to_o_and_g_before_the_normalisers():
    a = _ddpg(clip_obs=1.0)
    o = np.array([[-3.0, 0.5, 3.0], [2.0, -2.0, 0.0]])
    g = np.array([[-4.0, 4.0], [0.25, -0.25]])
    a.update_normalizers(o, g)
    np.testing.assert_allclose(a.o_norm.sum, np.clip(o, -1, 1).sum(0))
    np.testing.assert_allclose(a.g_norm.sum, np.clip(g, -1, 1).sum(0))
    x = a._input(o, g).numpy()
    want = np.concatenate([a.o_norm.normalize(np.clip(o, -1, 1)), a.g_norm.normalize(np.clip(g, -1, 1))], -1)
    np.testing.assert_allclose(x, want)


def test_action_penalty_is_on_actions_divided_by_max_u():
    import copy

    import torch

    a = _ddpg(max_u=2.0, action_l2=3.0)
    rng = np.random.default_rng(0)
    b = {"o": rng.normal(size=(8, 3)).astype(np.float32), "o2": rng.normal(size=(8, 3)).astype(np.float32),
         "g": rng.normal(size=(8, 2)).astype(np.float32), "u": rng.uniform(-2, 2, (8, 2)).astype(np.float32),
         "r": -np.ones(8, np.float32)}
    ref = copy.deepcopy(a)
    out = a.update(b)
    with torch.no_grad():
        x = ref._input(b["o"], b["g"])
        pi = ref.actor(x)
        want = -ref.critic(x, pi).mean() + 3.0 * (pi / 2.0).pow(2).mean()
    torch.testing.assert_close(out["loss_pi"], want)

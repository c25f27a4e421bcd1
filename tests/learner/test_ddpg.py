

from __future__ import annotations

import copy
import numpy as np
import pytest
import torch
from cher_sweep.config import DDPGConfig
from cher_sweep.learner.ddpg import DDPG, exploration_actions, td_target


def make(seed=0, **kw):
    return DDPG(5, 3, 2, DDPGConfig(**kw), gamma=0.98, gen=torch.Generator().manual_seed(seed))


def batch(rng, n=32):
    return {"o": rng.normal(size=(n, 5)).astype(np.float32), "o2": rng.normal(size=(n, 5)).astype(np.float32),
            "g": rng.normal(size=(n, 3)).astype(np.float32), "u": rng.uniform(-1, 1, (n, 2)).astype(np.float32),
            "r": -rng.integers(0, 2, n).astype(np.float32)}


def test_td_target_clipped_to_minus_horizon_and_zero():
    r = torch.tensor([[0.0], [-1.0], [-1.0], [0.0]])
    q = torch.tensor([[5.0], [-10.0], [-1000.0], [-3.0]])
    y = td_target(r, q, 0.98, 50.0, clip_pos=True)
    assert y[:, 0].tolist() == pytest.approx([0.0, -1 - 9.8, -50.0, -2.94])
    y = td_target(r, q, 0.98, 50.0, clip_pos=False)
    assert y[0, 0] == pytest.approx(4.9)


def test_init_is_xavier_with_zero_bias_and_targets_equal():
    a = make()
    for m in a.actor.net:
        if isinstance(m, torch.nn.Linear):
            assert torch.all(m.bias == 0)
            bound = np.sqrt(6 / (m.in_features + m.out_features))
            assert m.weight.abs().max() <= bound
    for p, q in zip(a.critic.parameters(), a.critic_targ.parameters()):
        assert torch.equal(p, q)
    assert len([m for m in a.actor.net if isinstance(m, torch.nn.Linear)]) == 4


def test_both_gradients_taken_before_either_step():
    """Oracle: grads of both losses at the same parameters, then plain Adam steps."""
    rng = np.random.default_rng(1)
    a = make()
    a.update_normalizers(rng.normal(size=(100, 5)), rng.normal(size=(100, 3)))
    b = batch(rng)
    ref = copy.deepcopy(a)
    a.update(b)
    # the oracle: critic loss and actor loss at the pre-update parameters
    x = ref._input(b["o"], b["g"])
    x2 = ref._input(b["o2"], b["g"])
    u = torch.from_numpy(b["u"])
    r = torch.from_numpy(b["r"])[:, None]
    y = td_target(r, ref.critic_targ(x2, ref.actor_targ(x2)).detach(), 0.98, 50.0, True)
    lq = (y - ref.critic(x, u)).pow(2).mean()
    pi = ref.actor(x)
    lpi = -ref.critic(x, pi).mean() + 1.0 * pi.pow(2).mean()
    gq = torch.autograd.grad(lq, list(ref.critic.parameters()))
    gpi = torch.autograd.grad(lpi, list(ref.actor.parameters()))
    opt_q = torch.optim.Adam(ref.critic.parameters(), lr=1e-3)
    opt_pi = torch.optim.Adam(ref.actor.parameters(), lr=1e-3)
    for p, g in zip(ref.critic.parameters(), gq):
        p.grad = g
    for p, g in zip(ref.actor.parameters(), gpi):
        p.grad = g
    opt_q.step()
    opt_pi.step()
    for p, q in zip(list(a.critic.parameters()) + list(a.actor.parameters()),
                    list(ref.critic.parameters()) + list(ref.actor.parameters())):
        torch.testing.assert_close(p, q, rtol=1e-5, atol=1e-6)


def test_polyak_moves_targets_five_percent():
    a = make()
    with torch.no_grad():
        for p in a.actor.parameters():
            p.add_(1.0)
    before = [p.clone() for p in a.actor_targ.parameters()]
    a.polyak_update()
    for p, pt, b in zip(a.actor.parameters(), a.actor_targ.parameters(), before):
        torch.testing.assert_close(pt, 0.95 * b + 0.05 * p)


def test_exploration_noise_and_random_actions():
    rng = np.random.default_rng(0)
    u = np.zeros((20000, 4), np.float32)
    out = exploration_actions(u, rng, noise_eps=0.2, random_eps=0.3, max_u=1.0)
    assert np.all(np.abs(out) <= 1.0)
    # a random action is uniform on [-1, 1]: |u| > 0.8 happens with prob 0.2 per dim; noise (σ 0.2) rarely gets there
    wide = (np.abs(out) > 0.8).any(axis=1).mean()
    expected = 0.3 * (1 - 0.8**4) + 0.7 * (1 - (1 - 2 * 3.17e-5) ** 4)
    assert wide == pytest.approx(expected, abs=0.02)
    greedy = exploration_actions(u, np.random.default_rng(0), noise_eps=0.0, random_eps=0.0, max_u=1.0)
    assert np.all(greedy == 0)


def test_state_roundtrip_gives_the_same_update():
    rng = np.random.default_rng(2)
    a, b = make(seed=0), make(seed=1)
    bt = batch(rng)
    a.update(bt)
    b.load_state_dict(copy.deepcopy(a.state_dict()))
    ra, rb = a.update(bt), b.update(bt)
    assert torch.equal(ra["loss_q"], rb["loss_q"])


# ---- exact behaviour against plain-loop oracles, written to kill what `make mutation` left alive (-m exact) ----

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


@pytest.mark.exact
@pytest.mark.parametrize("max_u", [1.0, 2.0])
def test_exploration_matches_the_row_loop(max_u):
    u = np.random.default_rng(0).uniform(-max_u, max_u, size=(500, 4)).astype(np.float32)
    got = exploration_actions(u, np.random.default_rng(1), 0.2, 0.3, max_u)
    want = loop_exploration(u, np.random.default_rng(1), 0.2, 0.3, max_u)
    np.testing.assert_array_equal(got, want)
    assert got.dtype == np.float32 and got.shape == u.shape


@pytest.mark.exact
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

@pytest.mark.exact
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


@pytest.mark.exact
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


@pytest.mark.exact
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


@pytest.mark.exact
def test_the_combined_float32_input_path_equals_normalising_o_and_g_apart():
    """``_input``'s one-array path (float32 o and g: how the learner acts) against the per-half oracle,
    bit for bit, after the normalisers have moved off their start and with values past clip_obs."""
    agent = make(clip_obs=2.0)
    rng = np.random.default_rng(5)
    agent.update_normalizers(rng.normal(1.0, 3.0, (200, 5)).astype(np.float32),
                             rng.normal(-0.5, 2.0, (200, 3)).astype(np.float32))
    o = rng.normal(0.0, 4.0, (7, 5)).astype(np.float32)
    g = rng.normal(0.0, 4.0, (7, 3)).astype(np.float32)
    got = agent._input(o, g).numpy()
    c = agent.cfg.clip_obs
    want = np.concatenate([agent.o_norm.normalize(np.clip(o, -c, c)), agent.g_norm.normalize(np.clip(g, -c, c))],
                          axis=-1)
    assert got.dtype == want.dtype == np.float32 and np.array_equal(got, want)
    # the float64 path (the other branch) gives the same values
    assert np.allclose(agent._input(o.astype(np.float64), g.astype(np.float64)).numpy(), want)

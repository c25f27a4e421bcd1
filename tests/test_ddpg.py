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

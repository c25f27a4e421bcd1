"""The actor and critic (docs/algorithm.md A2): layer sizes, TF1's initialisation, the action bound, and the
fast forward pass against nn.Module's own."""

from __future__ import annotations

import torch
from torch import nn

from cher_sweep.learner.networks import Actor, Critic, mlp, mlp_forward


def _gen(seed: int = 0) -> torch.Generator:
    return torch.Generator().manual_seed(seed)


def test_an_mlp_is_layers_of_relu_with_xavier_weights_and_zero_biases():
    net = mlp(7, 16, 3, 4, _gen())
    linear = [m for m in net if isinstance(m, nn.Linear)]
    assert [(m.in_features, m.out_features) for m in linear] == [(7, 16), (16, 16), (16, 16), (16, 4)]
    assert sum(isinstance(m, nn.ReLU) for m in net) == 3 and not isinstance(net[-1], nn.ReLU)
    for m in linear:
        bound = (6 / (m.in_features + m.out_features)) ** 0.5  # Xavier-uniform's range
        assert m.weight.abs().max() <= bound and m.weight.abs().max() > 0.5 * bound
        assert torch.count_nonzero(m.bias) == 0


def test_the_same_generator_seed_gives_the_same_weights():
    a, b, c = mlp(5, 8, 2, 3, _gen(1)), mlp(5, 8, 2, 3, _gen(1)), mlp(5, 8, 2, 3, _gen(2))
    assert all(torch.equal(p, q) for p, q in zip(a.parameters(), b.parameters()))
    assert not torch.equal(a[0].weight, c[0].weight)


def test_the_fast_forward_is_the_modules_own_bit_for_bit():
    net = mlp(6, 32, 3, 2, _gen(3))
    x = torch.randn(64, 6, generator=_gen(4))
    assert torch.equal(mlp_forward(net, x), net(x))


def test_the_actor_is_bounded_by_max_u_and_the_critic_sees_scaled_actions():
    actor = Actor(5, 2, 16, 2, 0.5, _gen(5))
    og = 100 * torch.randn(256, 5, generator=_gen(6))  # large inputs saturate tanh
    u = actor(og)
    assert u.shape == (256, 2) and u.abs().max() <= 0.5 and u.abs().max() > 0.45
    critic = Critic(5, 2, 16, 2, 0.5, _gen(7))
    q = critic(og[:8], u[:8])
    assert q.shape == (8, 1)
    assert torch.equal(q, mlp_forward(critic.net, torch.cat([og[:8], u[:8] / 0.5], dim=-1)))

"""Actor and critic (docs/algorithm.md A2): separate 3×256 ReLU MLPs, Xavier-uniform weights, zero biases."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


def mlp(n_in: int, hidden: int, layers: int, n_out: int, gen: torch.Generator) -> nn.Sequential:
    mods: list[nn.Module] = []
    d = n_in
    for _ in range(layers):
        mods += [nn.Linear(d, hidden), nn.ReLU()]
        d = hidden
    mods.append(nn.Linear(d, n_out))
    net = nn.Sequential(*mods)
    for m in net:
        if isinstance(m, nn.Linear):
            # TF1 dense defaults, drawn from the run's torch generator.
            nn.init.xavier_uniform_(m.weight, generator=gen)
            nn.init.zeros_(m.bias)
    return net


def mlp_forward(net: nn.Sequential, x: torch.Tensor) -> torch.Tensor:
    """``net(x)`` by the layers' own functions, skipping nn.Module.__call__ per layer.

    The same ops on the same tensors (Linear.forward is F.linear, ReLU's is relu), so the same
    bits; at the batch sizes we act with, the per-module dispatch costs as much as the maths.
    """
    for m in net:
        x = F.linear(x, m.weight, m.bias) if isinstance(m, nn.Linear) else torch.relu(x)
    return x


class Actor(nn.Module):
    """π: [ô‖ĝ] (B, do+dg) → max_u·tanh(·) (B, du)."""

    def __init__(self, n_in: int, n_act: int, hidden: int, layers: int, max_u: float, gen: torch.Generator):
        super().__init__()
        self.max_u = max_u
        self.net = mlp(n_in, hidden, layers, n_act, gen)

    def forward(self, og: torch.Tensor) -> torch.Tensor:
        return self.max_u * torch.tanh(mlp_forward(self.net, og))


class Critic(nn.Module):
    """Q: [ô‖ĝ‖a/max_u] (B, do+dg+du) → (B, 1), no output activation."""

    def __init__(self, n_in: int, n_act: int, hidden: int, layers: int, max_u: float, gen: torch.Generator):
        super().__init__()
        self.max_u = max_u
        self.net = mlp(n_in + n_act, hidden, layers, 1, gen)

    def forward(self, og: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        return mlp_forward(self.net, torch.cat([og, u / self.max_u], dim=-1))

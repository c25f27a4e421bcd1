"""The DDPG learner of baselines' HER (docs/algorithm.md A2–A4): act, update, polyak, state."""

from __future__ import annotations

import copy
from typing import Mapping

import numpy as np
import torch

from ..config import DDPGConfig
from .networks import Actor, Critic
from .normalizer import Normalizer


class NonFiniteError(RuntimeError):
    """A NaN/inf appeared in a loss or an observation; the message names the quantity."""


def td_target(r: torch.Tensor, q_next: torch.Tensor, gamma: float, clip_return: float, clip_pos: bool) -> torch.Tensor:
    """y = clip(r + γ·Q_targ(o', g, π_targ(o', g)), −clip_return, 0 or +∞)  (A3).

    r, q_next: (B, 1). No done mask: episodes only time out.
    """
    hi = 0.0 if clip_pos else float("inf")
    return torch.clamp(r + gamma * q_next, -clip_return, hi)


def exploration_actions(u: np.ndarray, rng: np.random.Generator, noise_eps: float, random_eps: float,
                        max_u: float) -> np.ndarray:
    """Behaviour actions from greedy ones u: (B, du) (A6).

    Gaussian noise of std noise_eps·max_u, clip to ±max_u, then with probability
    random_eps per env the whole action is replaced by Uniform(±max_u). All three
    draws happen every call so the stream's position never depends on the outcome.
    """
    b, du = u.shape
    noise = rng.standard_normal((b, du))
    coin = rng.random(b)
    rand_u = rng.uniform(-max_u, max_u, size=(b, du))
    u = np.clip(u + noise_eps * max_u * noise, -max_u, max_u)
    return np.where((coin < random_eps)[:, None], rand_u, u).astype(np.float32)


def adam_step(opt: torch.optim.Adam) -> None:
    """``opt.step()`` for a fused Adam with one param group, minus torch.optim's per-call Python.

    The same two kernels torch.optim's fused path launches (step += 1, then _fused_adam_) on
    the same state tensors, so the same bits and the same state_dict; torch.optim's wrapper
    (grad-mode switch, profiler range, regrouping by device) costs ~0.2 ms per call here.
    The first call goes through opt.step(), which creates the state.
    """
    (group,) = opt.param_groups
    params = [p for p in group["params"] if p.grad is not None]
    state = opt.state
    if len(state) < len(params) or not group["fused"] or group["amsgrad"] or group["maximize"]:
        opt.step()
        return
    st = [state[p] for p in params]
    steps = [s["step"] for s in st]
    beta1, beta2 = group["betas"]
    torch._foreach_add_(steps, 1)
    torch._fused_adam_(params, [p.grad for p in params], [s["exp_avg"] for s in st], [s["exp_avg_sq"] for s in st],
                       [], steps, amsgrad=False, lr=group["lr"], beta1=beta1, beta2=beta2,
                       weight_decay=group["weight_decay"], eps=group["eps"], maximize=False,
                       grad_scale=None, found_inf=None)


class DDPG:
    def __init__(self, obs_dim: int, goal_dim: int, act_dim: int, cfg: DDPGConfig, gamma: float,
                 gen: torch.Generator, device: str = "cpu", workers: int = 1):
        self.cfg, self.gamma, self.device = cfg, gamma, torch.device(device)
        self._on_cpu = self.device.type == "cpu"
        self._stats_cat: tuple | None = None  # _input_stats' cache
        self.max_u = cfg.max_u
        self.clip_return = 1.0 / (1.0 - gamma) if cfg.clip_return else float("inf")
        # workers: the virtual MPI workers whose pooled statistics the normalisers hold (A5).
        self.o_norm = Normalizer(obs_dim, cfg.norm_eps, cfg.norm_clip, workers)
        self.g_norm = Normalizer(goal_dim, cfg.norm_eps, cfg.norm_clip, workers)
        n_in = obs_dim + goal_dim
        self.actor = Actor(n_in, act_dim, cfg.hidden, cfg.layers, cfg.max_u, gen).to(self.device)
        self.critic = Critic(n_in, act_dim, cfg.hidden, cfg.layers, cfg.max_u, gen).to(self.device)
        self.actor_targ = copy.deepcopy(self.actor)
        self.critic_targ = copy.deepcopy(self.critic)
        for p in (*self.actor_targ.parameters(), *self.critic_targ.parameters()):
            p.requires_grad_(False)
        self.pi_opt = torch.optim.Adam(self.actor.parameters(), lr=cfg.pi_lr, betas=(0.9, 0.999), eps=1e-8, fused=True)
        self.q_opt = torch.optim.Adam(self.critic.parameters(), lr=cfg.q_lr, betas=(0.9, 0.999), eps=1e-8, fused=True)
        # The parameter lists, walked once: Module.parameters() re-walks the module tree on every call
        # (4 calls an update, ~5 % of a batch-64 update here). load_state_dict copies into these same
        # tensors, so the tuples stay valid across a restore.
        self._q_params, self._pi_params = tuple(self.critic.parameters()), tuple(self.actor.parameters())
        self._polyak_pairs = tuple(zip((*self._pi_params, *self._q_params),
                                       (*self.actor_targ.parameters(), *self.critic_targ.parameters())))

    # ---- inputs ------------------------------------------------------------------
    def _input(self, o: np.ndarray, g: np.ndarray) -> torch.Tensor:
        """Raw o (B, do), g (B, dg) → clip ±clip_obs → normalise → (B, do+dg) tensor (A2)."""
        c = self.cfg.clip_obs
        on, gn = self.o_norm, self.g_norm
        if o.dtype == np.float32 and g.dtype == np.float32 and on.clip == gn.clip:
            # Both halves at once: each step is elementwise and in float32 either way, so concatenating
            # first gives the same bits as normalising o and g apart (5 array operations instead of 11;
            # acting does this once per env step).
            mean, std = self._input_stats()
            x = np.concatenate([o, g], axis=-1)
            np.clip(x, -c, c, out=x)
            np.subtract(x, mean, out=x)
            np.divide(x, std, out=x)
            np.clip(x, -on.clip, on.clip, out=x)
        else:
            x = np.concatenate([on.normalize(np.clip(o, -c, c)), gn.normalize(np.clip(g, -c, c))], axis=-1)
        t = torch.from_numpy(x)
        return t if self._on_cpu else t.to(self.device)

    def _input_stats(self) -> tuple[np.ndarray, np.ndarray]:
        """[μ_o‖μ_g] and [σ_o‖σ_g], rebuilt whenever a normaliser has recomputed its arrays (it assigns new ones)."""
        on, gn = self.o_norm, self.g_norm
        key = (on.mean, on.std, gn.mean, gn.std)
        c = self._stats_cat
        if c is None or any(a is not b for a, b in zip(c[0], key)):
            c = self._stats_cat = (key, np.concatenate([on.mean, gn.mean]), np.concatenate([on.std, gn.std]))
        return c[1], c[2]

    def update_normalizers(self, o: np.ndarray, g: np.ndarray) -> None:
        """o (n, do) and relabelled g (n, dg), clipped like the network inputs (A5)."""
        c = self.cfg.clip_obs
        self.o_norm.update(np.clip(o, -c, c))
        self.g_norm.update(np.clip(g, -c, c))

    # ---- acting ------------------------------------------------------------------
    def act(self, o: np.ndarray, g: np.ndarray, with_q: bool = False, target: bool = False):
        """Greedy actions (B, du); with_q also returns Q(o, g, π(o, g)) (B,).

        target picks the Polyak-averaged nets (baselines' test_with_polyak); training always acts with the main ones.
        Runs under inference_mode (the same kernels as no_grad, less dispatch per op; called every env step)
        and calls the nets' forward directly (no hooks are registered).
        """
        with torch.inference_mode():
            x = self._input(o, g)
            actor, critic = (self.actor_targ, self.critic_targ) if target else (self.actor, self.critic)
            u = actor.forward(x)
            if with_q:
                return u.cpu().numpy(), critic.forward(x, u)[:, 0].cpu().numpy()
            return u.cpu().numpy()

    # ---- learning ----------------------------------------------------------------
    def update(self, batch: Mapping[str, np.ndarray]) -> dict[str, torch.Tensor]:
        """One actor+critic Adam step on a batch of transitions (A3).

        batch: o (B, do), o2 (B, do), g (B, dg), u (B, du), r (B,). Both gradients are taken
        at the same pre-update parameters, then both optimisers step, as the TF graph did.
        Returns detached loss/Q tensors (no host sync here; the caller reduces per cycle).
        """
        x = self._input(batch["o"], batch["g"])
        x2 = self._input(batch["o2"], batch["g"])
        u = torch.from_numpy(batch["u"]).to(self.device)
        r = torch.from_numpy(batch["r"]).to(self.device)[:, None]
        with torch.no_grad():
            q_next = self.critic_targ(x2, self.actor_targ(x2))
            y = td_target(r, q_next, self.gamma, self.clip_return, self.cfg.clip_pos_returns)
        q = self.critic(x, u)
        loss_q = (y - q).pow(2).mean()
        pi = self.actor(x)
        loss_pi = -self.critic(x, pi).mean() + self.cfg.action_l2 * (pi / self.max_u).pow(2).mean()
        # L_π's gradient goes to the actor only, L_Q's to the critic only (A3).
        g_q = torch.autograd.grad(loss_q, self._q_params)
        g_pi = torch.autograd.grad(loss_pi, self._pi_params)
        for p, gr in zip(self._q_params, g_q):
            p.grad = gr
        for p, gr in zip(self._pi_params, g_pi):
            p.grad = gr
        adam_step(self.q_opt)
        adam_step(self.pi_opt)
        return {"loss_q": loss_q.detach(), "loss_pi": loss_pi.detach(), "q": q.detach()}

    @torch.no_grad()
    def polyak_update(self) -> None:
        """θ' ← polyak·θ' + (1 − polyak)·θ, once per cycle (A4)."""
        k = self.cfg.polyak
        for p, pt in self._polyak_pairs:
            pt.mul_(k).add_(p, alpha=1.0 - k)

    # ---- state -------------------------------------------------------------------
    def state_dict(self) -> dict:
        return {
            "actor": self.actor.state_dict(), "critic": self.critic.state_dict(),
            "actor_targ": self.actor_targ.state_dict(), "critic_targ": self.critic_targ.state_dict(),
            "pi_opt": self.pi_opt.state_dict(), "q_opt": self.q_opt.state_dict(),
            "o_norm": self.o_norm.state_dict(), "g_norm": self.g_norm.state_dict(),
        }

    def load_state_dict(self, s: dict) -> None:
        for k in ("actor", "critic", "actor_targ", "critic_targ", "pi_opt", "q_opt"):
            getattr(self, k).load_state_dict(s[k])
        self.o_norm.load_state_dict(s["o_norm"])
        self.g_norm.load_state_dict(s["g_norm"])

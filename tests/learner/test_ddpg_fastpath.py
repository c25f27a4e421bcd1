"""The learner's fast paths (functional MLP forward, direct fused Adam) equal torch's own calls bit for bit."""

import numpy as np
import torch

from cher_sweep.config import DDPGConfig
from cher_sweep.learner.ddpg import DDPG, td_target


def reference_update(agent: DDPG, batch) -> None:
    """DDPG.update as plain torch: nn.Module.__call__ on every layer and optimizer.step()."""
    x, x2 = agent._input(batch["o"], batch["g"]), agent._input(batch["o2"], batch["g"])
    u = torch.from_numpy(batch["u"])
    r = torch.from_numpy(batch["r"])[:, None]
    critic = lambda net, og, a: net.net(torch.cat([og, a / net.max_u], -1))  # noqa: E731
    actor = lambda net, og: net.max_u * torch.tanh(net.net(og))  # noqa: E731
    with torch.no_grad():
        y = td_target(r, critic(agent.critic_targ, x2, actor(agent.actor_targ, x2)), agent.gamma,
                      agent.clip_return, agent.cfg.clip_pos_returns)
    loss_q = (y - critic(agent.critic, x, u)).pow(2).mean()
    pi = actor(agent.actor, x)
    loss_pi = -critic(agent.critic, x, pi).mean() + agent.cfg.action_l2 * (pi / agent.max_u).pow(2).mean()
    g_q = torch.autograd.grad(loss_q, list(agent.critic.parameters()))
    g_pi = torch.autograd.grad(loss_pi, list(agent.actor.parameters()))
    for p, gr in zip(agent.critic.parameters(), g_q):
        p.grad = gr
    for p, gr in zip(agent.actor.parameters(), g_pi):
        p.grad = gr
    agent.q_opt.step()
    agent.pi_opt.step()


def test_update_and_act_bit_identical_to_plain_torch():
    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    fast, ref = (DDPG(10, 3, 4, DDPGConfig(), 0.98, torch.Generator().manual_seed(0)) for _ in range(2))
    for _ in range(6):  # the first step creates Adam's state through opt.step(); later ones take the fast path
        batch = {"o": rng.normal(size=(64, 10)).astype(np.float32), "o2": rng.normal(size=(64, 10)).astype(np.float32),
                 "g": rng.normal(size=(64, 3)).astype(np.float32), "u": rng.uniform(-1, 1, (64, 4)).astype(np.float32),
                 "r": -(rng.random(64) < 0.5).astype(np.float32)}
        fast.update(batch)
        reference_update(ref, batch)
        for a, b in zip(fast.state_dict().values(), ref.state_dict().values()):
            if isinstance(a, dict) and "state" in a:  # optimiser state
                for pa, pb in zip(a["state"].values(), b["state"].values()):
                    for k in pa:
                        assert torch.equal(pa[k], pb[k]), k
        for m in ("actor", "critic"):
            for p, q in zip(getattr(fast, m).parameters(), getattr(ref, m).parameters()):
                assert torch.equal(p, q)
    o, g = rng.normal(size=(2, 10)).astype(np.float32), rng.normal(size=(2, 3)).astype(np.float32)
    with torch.no_grad():
        x = ref._input(o, g)
        u_ref = (ref.actor.max_u * torch.tanh(ref.actor.net(x))).numpy()
    np.testing.assert_array_equal(fast.act(o, g), u_ref)

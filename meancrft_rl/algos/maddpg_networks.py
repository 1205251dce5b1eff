"""MADDPG's networks: the deterministic per-agent actor and the centralised critics that give
every agent its own ``Q_i(x, a_1..a_N)``."""

from __future__ import annotations

import torch
from torch import nn
from torchrl.modules import MLP, MultiAgentMLP

__all__ = ["Actor", "AgentCentricCritic", "CentralisedCritic", "PerAgentCritic", "CRITICS"]


class CentralisedCritic(nn.Module):
    """``Q_i(x, a_1..a_N)`` for every agent i: one trunk over all observations and actions
    (flattened over the agents), one output per agent; returns ``[..., n_agents, 1]``.

    With ``own_action_grad`` and actions that require a gradient (the actor loss), output i is
    computed from a joint action where only ``a_i`` carries the gradient, so agent i's actor is
    trained on ``grad_{a_i} Q_i`` alone (paper eq. 3). The values are unchanged.
    """

    def __init__(self, n_agents: int, observation_dim: int, action_dim: int, hidden, activation: type[nn.Module],
                 own_action_grad: bool = True):
        super().__init__()
        self.n_agents = n_agents
        self.own_action_grad = own_action_grad
        self.net = MLP(in_features=n_agents * (observation_dim + action_dim), out_features=n_agents,
                       num_cells=list(hidden), activation_class=activation)

    def forward(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        n = self.n_agents
        obs = observation.flatten(-2)
        if self.own_action_grad and n > 1 and action.requires_grad:
            own = torch.eye(n, dtype=torch.bool, device=action.device).unsqueeze(-1)  # [copy, agent, 1]
            joint = torch.where(own, action.unsqueeze(-3), action.detach().unsqueeze(-3))  # [..., copy, agent, A]
            x = torch.cat([obs.unsqueeze(-2).expand(*obs.shape[:-1], n, obs.shape[-1]), joint.flatten(-2)], -1)
            q = self.net(x).diagonal(dim1=-2, dim2=-1)  # copy i, head i
        else:
            q = self.net(torch.cat([obs, action.flatten(-2)], -1))
        return q.unsqueeze(-1)


class AgentCentricCritic(nn.Module):
    """``Q_i`` for every agent i from one network shared by the agents: its input is agent i's
    observation and action first, then the other agents' in cyclic order (i+1, ..., i-1); one
    output. Returns ``[..., n_agents, 1]``.

    With ``own_action_grad`` and actions that require a gradient, ``Q_i`` sees only ``a_i`` with
    its gradient (paper eq. 3). Cyclically relabelling the agents relabels the values the same way.
    """

    def __init__(self, n_agents: int, observation_dim: int, action_dim: int, hidden, activation: type[nn.Module],
                 own_action_grad: bool = True):
        super().__init__()
        self.own_action_grad = own_action_grad
        self.register_buffer("order", (torch.arange(n_agents)[:, None] + torch.arange(n_agents)) % n_agents,
                             persistent=False)  # row i: i, i+1, ..., i-1
        self.net = MLP(in_features=n_agents * (observation_dim + action_dim), out_features=1,
                       num_cells=list(hidden), activation_class=activation)

    def forward(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        obs = observation[..., self.order, :]  # [..., agent i, i's view of the agents, D]
        joint = action[..., self.order, :]
        if self.own_action_grad and action.requires_grad:
            joint = torch.cat([joint[..., :1, :], joint[..., 1:, :].detach()], -2)
        return self.net(torch.cat([obs.flatten(-2), joint.flatten(-2)], -1))


class PerAgentCritic(nn.Module):
    """``Q_i(x, a_1..a_N)`` for every agent i from a network of its own (paper Algorithm 3: an
    actor and a critic per agent): network i reads every agent's observation and action
    (flattened over the agents, observations first) and gives ``Q_i``. Returns
    ``[..., n_agents, 1]``.

    The networks are TorchRL's ``MultiAgentMLP(share_params=False)``, one parameter set per agent,
    run together (``vmap``). It is built ``centralized=False`` over the joint input, which gives
    the networks of ``centralized=True`` but lets network i read an input of its own: with
    ``own_action_grad`` and actions that require a gradient, network i reads a joint action where
    only ``a_i`` carries the gradient (paper eq. 3), in the same single pass. The values are
    unchanged.
    """

    def __init__(self, n_agents: int, observation_dim: int, action_dim: int, hidden, activation: type[nn.Module],
                 own_action_grad: bool = True):
        super().__init__()
        self.n_agents = n_agents
        self.own_action_grad = own_action_grad
        self.net = MultiAgentMLP(n_agents * (observation_dim + action_dim), 1, n_agents, centralized=False,
                                 share_params=False, depth=len(hidden), num_cells=list(hidden),
                                 activation_class=activation)

    def forward(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        n = self.n_agents
        obs = observation.flatten(-2).unsqueeze(-2).expand(*observation.shape[:-2], n, -1)  # [..., net, n * D]
        if self.own_action_grad and n > 1 and action.requires_grad:
            own = torch.eye(n, dtype=torch.bool, device=action.device).unsqueeze(-1)  # [net, agent, 1]
            joint = torch.where(own, action.unsqueeze(-3), action.detach().unsqueeze(-3)).flatten(-2)  # [..., net, n * A]
        else:
            joint = action.flatten(-2).unsqueeze(-2).expand(*action.shape[:-2], n, -1)
        return self.net(torch.cat([obs, joint], -1))


CRITICS = {"multi_head": CentralisedCritic, "agent_centric": AgentCentricCritic, "per_agent": PerAgentCritic}


class Actor(nn.Module):
    """Per-agent (or shared) MLP; with ``agent_id`` a one-hot agent index joins the input."""

    def __init__(self, n_agents: int, observation_dim: int, action_dim: int, hidden, activation, share: bool,
                 agent_id: bool):
        super().__init__()
        self.n_agents = n_agents
        self.agent_id = share and agent_id
        self.mlp = MultiAgentMLP(observation_dim + (n_agents if self.agent_id else 0), action_dim, n_agents,
                                 centralized=False, share_params=share, depth=len(hidden), num_cells=list(hidden),
                                 activation_class=activation)

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        if self.agent_id:
            eye = torch.eye(self.n_agents, dtype=observation.dtype, device=observation.device)
            observation = torch.cat([observation, eye.expand(*observation.shape[:-1], self.n_agents)], -1)
        return self.mlp(observation)

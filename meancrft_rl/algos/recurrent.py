"""GRU networks for recurrent MAPPO (the paper's pseudo-code) on TorchRL's
:class:`~torchrl.modules.GRUModule`: a GRU policy shared by a group's agents and a centralised
GRU critic, whose hidden states travel in the tensordict.

Each network is ``hidden[:-1]`` MLP layers, a GRUModule of ``hidden[-1]`` units and a linear
head. GRUModule follows TorchRL's recurrent protocol: during collection it takes one step,
zeroing the hidden state where ``"is_init"`` (TorchRL's :class:`~torchrl.envs.InitTracker`)
marks an episode's first step, and writes the next hidden state under ``"next"``; under
:func:`~torchrl.modules.set_recurrent_mode` it unrolls each sequence (the tensordict's last
dim) from the hidden state stored at its first step, restarting wherever ``"is_init"`` is set
(from the stored state there, which the env's :class:`~torchrl.envs.TensorDictPrimer` zeroed
on reset).
"""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictSequential
from torch import nn
from torchrl.data import Unbounded
from torchrl.envs import Compose, InitTracker, TensorDictPrimer
from torchrl.modules import GRUModule
from torchrl.modules.distributions import NormalParamExtractor

IS_INIT = "is_init"


def hidden_keys(group: str) -> tuple[str, str]:
    """Root keys of the actor's ``[B, n_agents, 1, H]`` and the critic's ``[B, 1, H]`` hidden
    states (the 1 is GRUModule's layer dim)."""
    return f"{group}_actor_hidden", f"{group}_critic_hidden"


class MultiAgentGRUModule(GRUModule):
    """A GRUModule shared by the agents of a group, each agent with its own hidden state.

    GRUModule takes the batch dims of the tensordict it is given as independent sequences, the
    last one being time in recurrent mode. A group's input ``[*B, (T,) n_agents, F]`` has the
    agents after the root's dims ``[*B, (T)]``, and ``"is_init"`` ``[*B, (T,) 1]`` is the team's;
    so GRUModule runs here on a tensordict of batch ``[*B, n_agents, (T)]``, with ``"is_init"``
    expanded over the agents. The hidden state is ``[*B, n_agents, num_layers, H]``.

    Without ``"is_init"`` (an env without the recurrent transform) no episode starts: the
    hidden state, when missing from the tensordict, starts at zero (GRUModule's default).
    """

    def __init__(self, n_agents: int, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.n_agents = n_agents

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        value_key, hidden_key, init_key = self.in_keys
        value = tensordict.get(value_key)
        agents_shape = value.shape[:-1]
        is_init = tensordict.get(init_key, None)
        if is_init is None:
            is_init = torch.zeros(*agents_shape[:-1], 1, dtype=torch.bool, device=value.device)
        agents = TensorDict({value_key: value, init_key: is_init.unsqueeze(-2).expand(*agents_shape, 1)},
                            batch_size=agents_shape)
        hidden = tensordict.get(hidden_key, None)
        if hidden is not None:
            agents.set(hidden_key, hidden)
        if self.recurrent_mode:  # GRUModule unrolls the last dim: time, not the agents
            agents = agents.transpose(-1, -2)
        agents = super().forward(agents)
        if self.recurrent_mode:
            agents = agents.transpose(-1, -2)
        for key in self.out_keys:
            tensordict.set(key, agents.get(key))
        return tensordict

    def make_tensordict_primer(self) -> TensorDictPrimer:
        """GRUModule's primer with the agent dim (the primer expands a spec to the env's batch
        dims only)."""
        shape = (self.n_agents, self.gru.num_layers, self.gru.hidden_size)
        return TensorDictPrimer({self.in_keys[1]: Unbounded(shape=shape)}, expand_specs=True)


class _Values(nn.Module):
    """Linear head to one value per agent (``per_agent``) or one team value, as ``[*, n_agents, 1]``."""

    def __init__(self, in_dim: int, n_agents: int, per_agent: bool):
        super().__init__()
        self.n_agents = n_agents
        self.linear = nn.Linear(in_dim, n_agents if per_agent else 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        value = self.linear(x).unsqueeze(-1)
        return value.expand(*value.shape[:-2], self.n_agents, 1)


def _mlp(in_dim: int, hidden: tuple[int, ...], activation: type) -> tuple[nn.Sequential, int]:
    """Linear layers of sizes ``hidden``, each followed by ``activation``, and the output width."""
    layers = []
    for size in hidden:
        layers += [nn.Linear(in_dim, size), activation()]
        in_dim = size
    return nn.Sequential(*layers), in_dim


def recurrent_actor(group: str, n_agents: int, obs_dim: int, act_dim: int, hidden: tuple[int, ...],
                    activation: type) -> TensorDictSequential:
    """``(group, "observation")`` -> ``(group, "loc")``, ``(group, "scale")`` (TanhNormal's) and the
    next hidden state, with one GRU shared by the agents."""
    features, out = (group, "actor_features"), (group, "actor_gru")
    actor_hidden = hidden_keys(group)[0]
    encoder, width = _mlp(obs_dim, hidden[:-1], activation)
    return TensorDictSequential(
        TensorDictModule(encoder, in_keys=[(group, "observation")], out_keys=[features]),
        MultiAgentGRUModule(n_agents, width, hidden[-1], in_keys=[features, actor_hidden, IS_INIT],
                            out_keys=[out, ("next", actor_hidden)]),
        TensorDictModule(nn.Sequential(nn.Linear(hidden[-1], 2 * act_dim), NormalParamExtractor()), in_keys=[out],
                         out_keys=[(group, "loc"), (group, "scale")]))


def recurrent_critic(group: str, n_agents: int, obs_dim: int, hidden: tuple[int, ...], activation: type,
                     per_agent: bool, value_key) -> TensorDictSequential:
    """Centralised: all agents' observations -> ``value_key`` ``[*, n_agents, 1]`` and the next
    hidden state."""
    features, out = f"{group}_critic_features", f"{group}_critic_gru"
    critic_hidden = hidden_keys(group)[1]
    encoder, width = _mlp(n_agents * obs_dim, hidden[:-1], activation)
    return TensorDictSequential(
        TensorDictModule(nn.Sequential(nn.Flatten(-2), encoder), in_keys=[(group, "observation")], out_keys=[features]),
        GRUModule(width, hidden[-1], in_keys=[features, critic_hidden, IS_INIT],
                  out_keys=[out, ("next", critic_hidden)]),
        TensorDictModule(_Values(hidden[-1], n_agents, per_agent), in_keys=[out], out_keys=[value_key]))


def recurrent_env_transform(*networks: nn.Module) -> Compose:
    """What an environment needs for rollouts of the networks: ``"is_init"`` and the primers of
    their GRUs, which declare the hidden states (so the collector carries them from step to
    step) and zero them on reset."""
    primers = [m.make_tensordict_primer() for net in networks for m in net.modules() if isinstance(m, GRUModule)]
    for primer in primers:
        primer.reset_key = "_reset"  # the env also has one reset key per group
    return Compose(InitTracker(), *primers)

"""GRU networks for recurrent MAPPO (the paper's pseudo-code): a shared per-agent GRU policy
and a centralised GRU critic whose hidden states travel in the tensordict.

Collection takes one step at a time: each network reads the observation, ``"is_init"`` (set
by TorchRL's :class:`~torchrl.envs.InitTracker` on an episode's first step) and its hidden
state, and writes the next hidden state under ``"next"``; the env's
:class:`~torchrl.envs.TensorDictPrimer` declares the hidden keys so that the collector carries
them to the following step and zeroes them on reset. Inside TorchRL's
:func:`~torchrl.modules.set_recurrent_mode` the same networks unroll sequences ``[S, T]`` from
the hidden state stored at each sequence's first step (what the collector saw), zeroing it
wherever an episode starts.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import nn
from torchrl.data import Unbounded
from torchrl.envs import Compose, InitTracker, TensorDictPrimer
from torchrl.modules import recurrent_mode
from torchrl.modules.distributions import NormalParamExtractor

IS_INIT = "is_init"


def hidden_keys(group: str) -> tuple[str, str]:
    """Root keys of the actor's ``[B, n_agents, H]`` and the critic's ``[B, H]`` hidden states."""
    return f"{group}_actor_hidden", f"{group}_critic_hidden"


class GRUNet(nn.Module):
    """``hidden[:-1]`` MLP layers, a GRU cell of ``hidden[-1]`` units and a linear head."""

    def __init__(self, in_dim: int, hidden: tuple[int, ...], out_dim: int, activation: type):
        super().__init__()
        layers, width = [], in_dim
        for size in hidden[:-1]:
            layers += [nn.Linear(width, size), activation()]
            width = size
        self.encoder = nn.Sequential(*layers)
        self.cell = nn.GRUCell(width, hidden[-1])
        self.head = nn.Linear(hidden[-1], out_dim)
        self.hidden_size = hidden[-1]

    def forward(self, x: torch.Tensor, is_init: torch.Tensor, h: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """One step (``x [*, F]``, ``is_init`` broadcastable to ``h [*, H]``), or in recurrent
        mode an unroll over dim 1 of ``x [S, T, *, F]`` from ``h[:, 0]``. Returns (output, next hidden)."""
        if not recurrent_mode():
            return self._step(x, is_init, h)
        h_t, outputs, hiddens = h[:, 0], [], []
        for t in range(x.shape[1]):
            out, h_t = self._step(x[:, t], is_init[:, t], h_t)
            outputs.append(out)
            hiddens.append(h_t)
        return torch.stack(outputs, 1), torch.stack(hiddens, 1)

    def _step(self, x, is_init, h):
        h = torch.where(is_init, torch.zeros_like(h), h)
        lead = x.shape[:-1]
        h_next = self.cell(self.encoder(x).reshape(-1, self.cell.input_size), h.reshape(-1, self.hidden_size))
        h_next = h_next.reshape(*lead, self.hidden_size)
        return self.head(h_next), h_next


class RecurrentActor(nn.Module):
    """Per-agent GRU policy with shared parameters: ``obs [*, n, F]`` -> ``loc, scale [*, n, A]``."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: tuple[int, ...], activation: type):
        super().__init__()
        self.net = GRUNet(obs_dim, hidden, 2 * act_dim, activation)
        self.params = NormalParamExtractor()  # the same loc/scale split as the MLP policy

    def forward(self, observation, is_init, h):
        out, h_next = self.net(observation, is_init.unsqueeze(-2), h)
        loc, scale = self.params(out)
        return loc, scale, h_next


class RecurrentCritic(nn.Module):
    """Centralised GRU critic over every agent's observation: ``obs [*, n, F]`` -> values
    ``[*, n, 1]`` (one per agent with ``per_agent``, else one team value broadcast)."""

    def __init__(self, n_agents: int, obs_dim: int, hidden: tuple[int, ...], activation: type, per_agent: bool):
        super().__init__()
        self.n_agents = n_agents
        self.net = GRUNet(n_agents * obs_dim, hidden, n_agents if per_agent else 1, activation)

    def forward(self, observation, is_init, h):
        value, h_next = self.net(observation.flatten(-2, -1), is_init, h)
        return value.unsqueeze(-1).expand(*value.shape[:-1], self.n_agents, 1), h_next


def recurrent_env_transform(group: str, n_agents: int, actor_hidden: int, critic_hidden: int) -> Compose:
    """What an environment needs for a recurrent policy: ``"is_init"`` and zeroed hidden states."""
    actor_key, critic_key = hidden_keys(group)
    primer = TensorDictPrimer({actor_key: Unbounded(shape=(n_agents, actor_hidden)),
                               critic_key: Unbounded(shape=(critic_hidden,))}, reset_key="_reset", expand_specs=True)
    return Compose(InitTracker(), primer)


class WithInitialState(TensorDictModuleBase):
    """Runs a recurrent policy on a tensordict from an environment without the recurrent
    transform (e.g. ``predict`` on an env's first output): missing hidden states start at zero
    and a missing ``"is_init"`` is True exactly where the hidden state was missing."""

    def __init__(self, policy: TensorDictModuleBase, defaults: dict[str, tuple[int, ...]]):
        super().__init__()
        self.policy = policy
        self.defaults = defaults
        self.in_keys = [k for k in policy.in_keys if k != IS_INIT and k not in defaults]
        self.out_keys = list(policy.out_keys)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        batch = tensordict.batch_size
        missing = [k for k in self.defaults if k not in tensordict.keys()]
        for key in missing:
            tensordict.set(key, torch.zeros(*batch, *self.defaults[key], device=tensordict.device))
        if IS_INIT not in tensordict.keys():
            tensordict.set(IS_INIT, torch.full((*batch, 1), bool(missing), dtype=torch.bool, device=tensordict.device))
        return self.policy(tensordict)

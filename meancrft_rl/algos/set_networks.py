"""Networks invariant to the order and number of entities and of agents (deep sets).

An observation is read through its layout (``[{"name", "slots", "fields"}, ...]``, what
:func:`~meancrft_rl.algos.checkpoint.layout_blocks` records): a block whose fields include
``present`` is a *set* of entities (targets, obstacles, terrain, other vehicles), every other
block is a fixed feature (own position, velocity, assigned target, status). Each set block's
present entities go through one small MLP shared by them and are pooled (mean and max), so
permuting the slots changes nothing and a block may have any number of slots. The pooled sets
and the fixed features then go through an MLP. With ``entity_context`` each entity's MLP also
reads the agent's fixed features (where it is, how it moves, its assigned target, its status), so
that an entity is encoded relative to what the agent is doing: an obstacle in the way of the
target apart from one behind it, before the pooling mixes them.

The policy applies this encoder to each agent separately (shared parameters), so it acts for
any number of agents. The critic pools the agents' encodings too (mean), so the centralised
value also takes any number of agents. :meth:`SetEncoder.use_layout` points a trained encoder
at a layout with other slot counts (the same blocks and fields): one network for every count.
"""

from __future__ import annotations

from typing import Sequence

import torch
from torch import nn

Layout = list  # [{"name": str, "slots": int, "fields": [str, ...]}, ...]


def _mlp(width: int, hidden: Sequence[int], activation: type, out: int = 0) -> tuple[nn.Sequential, int]:
    layers = []
    for h in hidden:
        layers += [nn.Linear(width, h), activation()]
        width = h
    if out:
        layers.append(nn.Linear(width, out))
        width = out
    return nn.Sequential(*layers), width


def is_set(block: dict) -> bool:
    return "present" in block["fields"]


class SetEncoder(nn.Module):
    """``[..., obs_dim] -> [..., hidden[-1]]``: per-entity MLPs (two layers of ``entity_width``;
    with ``entity_context`` they also read the fixed features) pooled per set block, then an MLP
    of ``hidden``."""

    def __init__(self, layout: Layout, hidden: Sequence[int], activation: type, entity_width: int,
                 entity_context: bool = False):
        super().__init__()
        if not layout:
            raise ValueError("a set network needs the observation layout of its group (an env that describes it)")
        self.signature = [(b["name"], tuple(b["fields"]), is_set(b)) for b in layout]
        width = entity_width
        fixed = sum(len(b["fields"]) for b in layout if not is_set(b))
        self.entity_context = entity_context
        context = fixed if entity_context else 0
        self.entity = nn.ModuleDict({b["name"]: _mlp(len(b["fields"]) + context, (width, width), activation)[0]
                                     for b in layout if is_set(b)})
        self.trunk, self.out_dim = _mlp(fixed + 2 * width * len(self.entity), hidden, activation)
        self.use_layout(layout)

    def use_layout(self, layout: Layout) -> None:
        """Read observations of ``layout`` from now on: the same blocks and fields as the one the
        encoder was built for, any number of slots in its set blocks."""
        signature = [(b["name"], tuple(b["fields"]), is_set(b)) for b in layout]
        fixed_slots = [b for b in layout if not is_set(b) and b["slots"] != 1]
        if signature != self.signature or fixed_slots:
            raise ValueError(f"a set network reads the blocks {[(n, list(f)) for n, f, _ in self.signature]} with any "
                             f"number of entities; this layout has {[(b['name'], b['slots'], list(b['fields'])) for b in layout]}")
        fixed, sets, start = [], [], 0
        for b in layout:
            size = b["slots"] * len(b["fields"])
            if is_set(b):
                sets.append((b["name"], start, b["slots"], len(b["fields"]), b["fields"].index("present")))
            else:
                fixed.extend(range(start, start + size))
            start += size
        self.layout, self.observation_dim, self._sets = [dict(b) for b in layout], start, sets
        # A plain attribute, not a buffer: TorchRL's losses keep a copy of their modules' buffers
        # (TensorDict.from_module) and would go on indexing with the layout they were built on.
        self._fixed = torch.tensor(fixed, dtype=torch.long)

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        if observation.shape[-1] != self.observation_dim:
            raise ValueError(f"the set network reads observations of size {self.observation_dim} (its layout); got "
                             f"{observation.shape[-1]}: point it at the env's layout with use_layout")
        if self._fixed.device != observation.device:
            self._fixed = self._fixed.to(observation.device)
        rows = observation.reshape(-1, self.observation_dim)
        fixed = rows.index_select(-1, self._fixed)
        parts = [fixed]
        for name, start, slots, n_fields, present in self._sets:
            entities = rows[:, start:start + slots * n_fields].unflatten(-1, (slots, n_fields))
            parts += self._pool(name, entities, present, fixed if self.entity_context else None)
        return self.trunk(torch.cat(parts, -1)).reshape(*observation.shape[:-1], -1)

    def _pool(self, name: str, entities: torch.Tensor, present: int, context=None) -> list[torch.Tensor]:
        """Mean and max of the encodings of the present entities of each row (zeros for none):
        ``[rows, slots, fields] -> 2 x [rows, width]``; ``context [rows, fixed]`` (or None) goes
        beside each entity of its row. Only the present entities go through the entity MLP
        (packed), a half or less of the slots at the paper's maxima; pooling them by row index
        gives the values of the dense masked pooling."""
        width = self.entity[name][-2].out_features
        if entities.shape[1] == 0:  # a block with no slots: its MLP takes no part (no gradient, no optimiser step)
            return [entities.new_zeros(entities.shape[0], width)] * 2
        is_present = entities[..., present] > 0.5
        row = is_present.nonzero()[:, 0]  # the row of each present entity, in the order of entities[is_present]
        inputs = entities[is_present]
        if context is not None:
            inputs = torch.cat([inputs, context[row]], -1)
        h = self.entity[name](inputs)
        count = is_present.sum(-1, keepdim=True)
        mean = h.new_zeros(entities.shape[0], width).index_add(0, row, h) / count.clamp(min=1)
        top = h.new_full((entities.shape[0], width), -torch.inf).scatter_reduce(
            0, row[:, None].expand(-1, width), h, "amax", include_self=True)
        return [mean, torch.where(count > 0, top, 0.0)]


class SetPolicy(nn.Module):
    """``[..., n_agents, obs_dim] -> [..., n_agents, out]``, one network for every agent."""

    def __init__(self, layout: Layout, out: int, hidden: Sequence[int], activation: type, entity_width: int,
                 entity_context: bool = False):
        super().__init__()
        self.encoder = SetEncoder(layout, hidden, activation, entity_width, entity_context)
        self.head = nn.Linear(self.encoder.out_dim, out)  # last: the final-layer init applies here

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        return self.head(self.encoder(observation))


class SetCritic(nn.Module):
    """A centralised value over any number of agents: each agent's encoding beside the mean of
    all of theirs (``per_agent``), or the mean alone, one value for the team (``shared``);
    ``[..., n_agents, obs_dim] -> [..., n_agents, 1]``."""

    def __init__(self, layout: Layout, hidden: Sequence[int], activation: type, entity_width: int, per_agent: bool,
                 entity_context: bool = False):
        super().__init__()
        self.encoder = SetEncoder(layout, hidden, activation, entity_width, entity_context)
        self.per_agent = per_agent
        width = self.encoder.out_dim
        self.head = nn.Sequential(nn.Linear(2 * width if per_agent else width, width), activation(), nn.Linear(width, 1))

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        own = self.encoder(observation)
        team = own.mean(-2, keepdim=True)
        if self.per_agent:
            return self.head(torch.cat([own, team.expand_as(own)], -1))
        return self.head(team).expand(*own.shape[:-1], 1)


class SetQCritic(nn.Module):
    """MADDPG's ``Q_i(x, a_1..a_N)`` over any number of agents: agent i's observation and action
    encoded beside the mean encoding of every agent's, one network shared by the agents;
    ``(observation [..., n, obs_dim], action [..., n, A]) -> [..., n, 1]``.

    With ``own_action_grad`` and actions that require a gradient (the actor loss), ``Q_i`` sees
    only ``a_i`` with its gradient (paper eq. 3); the values are unchanged.
    """

    def __init__(self, layout: Layout, action_dim: int, hidden: Sequence[int], activation: type, entity_width: int,
                 own_action_grad: bool = True, entity_context: bool = False):
        super().__init__()
        self.encoder = SetEncoder(layout, hidden, activation, entity_width, entity_context)
        width = self.encoder.out_dim
        self.own_action_grad = own_action_grad
        self.joint = nn.Sequential(nn.Linear(width + action_dim, width), activation())
        self.head = nn.Sequential(nn.Linear(2 * width, width), activation(), nn.Linear(width, 1))

    def forward(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        seen = self.encoder(observation)
        own = self.joint(torch.cat([seen, action], -1))
        n = own.shape[-2]
        if self.own_action_grad and action.requires_grad:
            # Agent i's team mean holds its own encoding with the gradient, the others' without it.
            held = self.joint(torch.cat([seen, action.detach()], -1))
            team = (held.sum(-2, keepdim=True) - held + own) / n
        else:
            team = own.mean(-2, keepdim=True).expand_as(own)
        return self.head(torch.cat([own, team], -1))

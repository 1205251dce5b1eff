"""Imitation of a teacher as a loss term any algorithm adds to its own (DAgger-style on the
learner's own training states, as TD3+BC adds behaviour cloning to TD3)."""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import nn


class ImitationLoss(nn.Module):
    """``weight * mean ||a - a_teacher(o)||^2`` over the frames and agents of ``acted``: the
    learner's differentiable actions ``(group, "action")`` for the observations ``(group,
    "observation")``, the squared distance summed over the action dimensions. The teacher (a
    frozen TensorDict module writing ``(group, "action")``) acts deterministically, without
    gradients; it is not part of the model's parameters or checkpoints."""

    def __init__(self, teacher: TensorDictModuleBase, group: str):
        super().__init__()
        self._teacher = (teacher,)  # not a submodule: its parameters are not the learner's
        self.group = group

    def forward(self, acted: TensorDictBase, weight: float) -> TensorDict:
        """``{"loss_imitation": scalar}``; an empty result when ``weight`` is 0."""
        if weight == 0.0:
            return TensorDict({}, batch_size=[])
        observation, action = acted.get((self.group, "observation")), acted.get((self.group, "action"))
        query = TensorDict({self.group: TensorDict({"observation": observation}, batch_size=observation.shape[:-1])},
                           batch_size=observation.shape[:-2], device=observation.device)
        with torch.no_grad():
            target = self._teacher[0](query).get((self.group, "action")).to(action.dtype)
        return TensorDict({"loss_imitation": weight * (action - target).pow(2).sum(-1).mean()}, batch_size=[])

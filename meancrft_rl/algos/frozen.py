"""The fixed policies that act for the groups a model does not train (``other_policies``) and
for its imitation teacher."""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.envs.utils import ExplorationType, set_exploration_type


class FrozenPolicy(TensorDictModuleBase):
    """A fixed policy for another group: deterministic, no gradients, whatever exploration mode
    the collector sets."""

    def __init__(self, policy: TensorDictModuleBase):
        super().__init__()
        self.policy = policy
        self.in_keys = list(policy.in_keys)
        self.out_keys = list(policy.out_keys)

    @torch.no_grad()
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            return self.policy(tensordict)


def frozen(policy) -> TensorDictModuleBase:
    """``policy`` (a trained model or a TensorDict module) as a :class:`FrozenPolicy`."""
    if hasattr(policy, "deterministic_policy"):  # a trained model (MultiAgentAlgorithm)
        return FrozenPolicy(policy.deterministic_policy())
    if isinstance(policy, TensorDictModuleBase):
        return FrozenPolicy(policy)
    raise TypeError(f"other_policies values must be trained models or TensorDict modules, got {type(policy).__name__}")

"""A scripted navigation controller: head for the assigned target, steer around obstacles and
other vehicles with a potential field, fly back to the nearest UGV when returning.

It reads only the agent's own observation (through its :class:`ObservationLayout`), so it is a
decentralised policy that plugs in wherever a trained one does: :func:`scripted_actions` on
numpy arrays, :class:`ScriptedPolicy` as a TorchRL policy module writing ``(group, "action")``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from ..world.observation import ObservationLayout


@dataclass(frozen=True)
class PotentialField:
    """Gains of the potential field; distances in metres."""

    influence: float = 3.0
    """Obstacles and vehicles closer than this (gap to contact) repel."""
    repulsion: float = 2.0
    tangential: float = 1.5
    """Sideways push around an obstacle in the way, so the vehicle slides past instead of stopping."""


def scripted_actions(observation: np.ndarray, layout: ObservationLayout,
                     field: PotentialField = PotentialField()) -> np.ndarray:
    """Actions ``[..., 2]`` in the unit disk for observations ``[..., obs_dim]`` of ``layout``
    (its blocks' scales turn the clearances back into metres)."""
    parts = layout.split(np.asarray(observation, dtype=np.float64))
    target = parts["assigned_target"][..., 0, :]
    goal = target[..., :2] * target[..., 3:4]
    if "status" in parts:
        returning = parts["status"][..., 0, 0:1] > 0.5
        flying = parts["status"][..., 0, 2:3] > 0.5
        ugv = parts["nearest_ugv"][..., 0, :]
        goal = np.where(returning, ugv[..., :2] * ugv[..., 3:4], goal)
        goal = np.where(flying | (target[..., 3:4] > 0.5), goal, 0.0)
    else:
        flying = np.ones(goal.shape[:-1] + (1,), dtype=bool)

    push = np.zeros_like(goal)
    for name in ("obstacles", "terrain", "others"):
        if name == "terrain" and "status" in parts:
            continue  # UAVs fly over rough terrain
        block = parts[name]
        if block.shape[-2] == 0:
            continue
        direction, gap_m, present = block[..., :2], block[..., 2] * layout[name].scale, block[..., 3]
        weight = present * np.clip((field.influence - gap_m) / field.influence, 0.0, 1.0)
        away = -direction
        # Slide around: the perpendicular of "away" that points more toward the goal.
        side = np.stack([-away[..., 1], away[..., 0]], axis=-1)
        sign = np.sign((side * goal[..., None, :]).sum(-1, keepdims=True) + 1e-9)
        ahead = np.clip((direction * goal[..., None, :]).sum(-1, keepdims=True), 0.0, 1.0)
        push += (weight[..., None] * (field.repulsion * away + field.tangential * ahead * sign * side)).sum(-2)
    action = goal + push
    norm = np.linalg.norm(action, axis=-1, keepdims=True)
    # Full speed while there is somewhere to go: a push that partly cancels the goal steers, it
    # does not slow the vehicle down (time is battery for a UAV).
    has_goal = np.linalg.norm(goal, axis=-1, keepdims=True) > 0.5
    scale = np.where(has_goal, 1.0 / np.maximum(norm, 1e-6), 1.0 / np.maximum(norm, 1.0))
    return np.where(flying, action * scale, 0.0)


class ScriptedPolicy(TensorDictModuleBase):
    """TorchRL-style policy: reads ``(group, "observation")``, writes ``(group, "action")``.

    >>> env = UGVEnv(num_envs=64)
    >>> rollout = env.rollout(100, ScriptedPolicy(env, "ugv"))
    """

    def __init__(self, env, group: str, field: PotentialField = PotentialField()):
        super().__init__()
        if group not in env.groups:
            raise ValueError(f"unknown group {group!r}; the environment's groups are {list(env.groups)}")
        self.group = group
        self.layout = env.observation_layout(group)
        self.field = field
        self.in_keys = [(group, "observation")]
        self.out_keys = [(group, "action")]

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        observation = tensordict.get((self.group, "observation")).detach().cpu().numpy()
        action = scripted_actions(observation, self.layout, self.field)
        tensordict.set((self.group, "action"), torch.as_tensor(action, dtype=torch.float32, device=tensordict.device))
        return tensordict

"""The task base: what every task shares (world, step limit, episode info) and the hooks a task
defines, one per concern, in the manner of VMAS's ``BaseScenario``.

A task is numpy only and batched; the TorchRL environments and the PettingZoo adapter are
thin boundaries over it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import Optional

import numpy as np

from .. import observation as obs
from ...validation import check_number
from ..config import RewardConfig, ScenarioConfig, count_range
from ..scenario import generate
from ..simulator import StepOutcome, World
from ..state import CARRIED, COLLISION_KINDS, WorldState

INFO_KEYS = (
    "targets_reached", "targets_total", *(f"collisions_{k}" for k in COLLISION_KINDS),
    "collisions_agent_agent", "collisions_agent_obstacle", "uavs_lost", "uavs_landed", "steps", "success",
)
"""Per-env episode information (shape ``[B]``) reported after every reset and step."""


@dataclass
class TaskStep:
    observation: dict[str, np.ndarray]  # group -> [B, n, obs_dim] float32
    reward: dict[str, np.ndarray]  # group -> [B, n] float32
    terminated: np.ndarray  # [B] bool
    truncated: np.ndarray  # [B] bool
    info: dict[str, np.ndarray]


class Task:
    """Shared plumbing: the world, step limit, episode info. Subclasses define groups and rewards.

    The hooks a task defines, one per concern:

    - the world: built by the subclass and handed to ``__init__`` (:func:`training_world` for a
      one-zone arena); :meth:`reset` draws new episodes (override to draw them another way);
    - :meth:`_advance`: how the groups' actions drive :meth:`World.step`;
    - ``_observe_<group>()``: each group's observation (:meth:`_observe_vehicle` assembles one);
    - :meth:`_reward`: each group's reward from the step's :class:`StepOutcome`;
    - :meth:`_terminated` and :meth:`_success`: when an episode ends, and whether it succeeded;
    - :meth:`info`: the episode information, :data:`INFO_KEYS` and more (extend to add entries).
    """

    groups: tuple[str, ...] = ()

    def __init__(self, world: World, reward: RewardConfig, max_steps: int):
        check_number("max_steps", max_steps, integer=True, positive=True)
        if not isinstance(reward, RewardConfig):
            raise ValueError(f"reward must be a RewardConfig, got {reward!r}")
        self.world = world
        self.physics = world.physics
        self.reward_config = reward.validate()
        self.max_steps = int(max_steps)
        self.layouts: dict[str, obs.ObservationLayout] = {}

    # -- sizes --------------------------------------------------------------------------------
    @property
    def num_envs(self) -> int:
        return self.world.batch_size

    def n_agents(self, group: str) -> int:
        return {"ugv": self.state.n_ugvs, "uav": self.state.n_uavs}[group]

    @property
    def state(self) -> WorldState:
        return self.world.state

    def seed(self, seed: int) -> None:
        self.world.seed(seed)

    @property
    def progress_margin(self) -> Optional[float]:
        """Margin of the discs the progress term goes around (``World.step``); ``None``: straight."""
        cfg = self.reward_config
        return cfg.obstacle_danger_width if cfg.progress_around_obstacles else None

    # -- episode ------------------------------------------------------------------------------
    def reset(self, rows: Optional[np.ndarray] = None) -> dict[str, np.ndarray]:
        self.world.reset(rows)
        return self.observe()

    def step(self, actions: dict[str, np.ndarray], with_reward: bool = True) -> TaskStep:
        """One step of every env; ``with_reward=False`` skips the rewards (an evaluation needs none)."""
        unknown = set(actions) - set(self.groups)
        if unknown:
            raise ValueError(f"actions for unknown group(s) {sorted(unknown)}; this task's groups are {list(self.groups)}")
        outcome = self._advance(actions)
        terminated = self._terminated()
        truncated = ((self.state.steps >= self.max_steps) | self._hopeless()) & ~terminated
        reward = self._reward(outcome) if with_reward else {}
        return TaskStep(self.observe(), reward, terminated, truncated, self.info())

    # -- hooks ----------------------------------------------------------------------------------
    def _advance(self, actions: dict[str, np.ndarray]) -> StepOutcome:
        return self.world.step(actions.get("ugv"), actions.get("uav"), self.progress_margin)

    def _reward(self, outcome: StepOutcome) -> dict[str, np.ndarray]:
        raise NotImplementedError

    def _terminated(self) -> np.ndarray:
        raise NotImplementedError

    def _success(self) -> np.ndarray:
        raise NotImplementedError

    def _hopeless(self) -> np.ndarray:
        """``[B]`` episodes that can no longer progress, truncated before the step limit (none here)."""
        return np.zeros(self.state.batch_size, dtype=bool)

    def observe(self) -> dict[str, np.ndarray]:
        return {g: getattr(self, f"_observe_{g}")() for g in self.groups}

    def info(self) -> dict[str, np.ndarray]:
        s = self.state
        c = s.collisions
        kind = {k: c[:, i] for i, k in enumerate(COLLISION_KINDS)}
        # The aggregates count the learning groups only (UAVEnv's UGVs replay recorded paths).
        learners = {k: v if k.split("_")[0] in self.groups else 0 * v for k, v in kind.items()}
        reached = (s.ground_reached & s.ground_valid).sum(1) + (s.aerial_reached & s.aerial_valid).sum(1)
        info = {
            "targets_reached": reached,
            "targets_total": s.ground_valid.sum(1) + s.aerial_valid.sum(1),
            **{f"collisions_{k}": v for k, v in kind.items()},
            "collisions_agent_agent": learners["ugv_ugv"] + learners["uav_uav"],
            "collisions_agent_obstacle": learners["ugv_obstacle"] + learners["ugv_terrain"] + learners["uav_obstacle"],
            "uavs_lost": s.uavs_lost.copy(),
            "uavs_landed": (s.uav_status == CARRIED).sum(1),
            "steps": s.steps.copy(),
            "success": self._success(),
            "ugv_position": s.ugv_pos.astype(np.float32),
            "uav_position": s.uav_pos.astype(np.float32),
            "uav_battery": s.uav_battery.astype(np.float32),
            "uav_status": s.uav_status.astype(np.int64),
        }
        return info

    def zones(self, env_index: int = 0) -> tuple[np.ndarray, float]:
        """Zone centres ``[Z, 2]`` and radius of env ``env_index``, for pictures: a training arena
        is one zone of ``zone_radius`` around the origin."""
        return np.zeros((1, 2)), float(self.scenario.zone_radius)

    def _observe_vehicle(self, kind: str, target_visible: np.ndarray, goal: Optional[tuple] = None,
                         goal_listed: Optional[np.ndarray] = None, others_observed: Optional[np.ndarray] = None
                         ) -> np.ndarray:
        """One group's observation in the layout of :attr:`layouts` (lists cut to its slot counts,
        nearest first). ``target_visible`` (``[B, M]`` or ``[B, n, M]``) selects the targets an
        agent sees; ``goal`` (``(offset [B, n, 2], dist [B, n], has [B, n])``) replaces the
        assigned target (the mission's travel waypoints), listed among the targets where
        ``goal_listed [B, n]`` is set; ``others_observed [B, n, n]`` the other vehicles each sees
        (default: all)."""
        return obs.vehicle_observation(self.world, kind, self.layouts[kind], target_visible, goal, goal_listed,
                                       others_observed)


def training_world(scenario: ScenarioConfig, num_envs: int, seed: int) -> World:
    """A one-zone arena: the square of half-side ``scenario.arena`` around the scenario's disc."""
    return World(scenario.physics, scenario.arena, partial(generate, scenario), num_envs, seed)


def min_count(name: str, spec, minimum: int, task: str) -> None:
    """Refuse a count ``spec`` (int or range) that may fall below what ``task`` needs."""
    lo, _ = count_range(name, spec, 0, 10**6)
    if lo < minimum:
        raise ValueError(f"{task} needs {name} >= {minimum}, got {spec!r}")

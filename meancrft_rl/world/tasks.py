"""Training tasks over the world: what each group observes, its reward and when an episode ends.

A task is numpy only and batched; the TorchRL environments and the PettingZoo adapter are
thin boundaries over it. ``UGVTask`` is the paper's UGV training environment, ``UAVTask``
the UAV one (UGVs replay recorded trajectories and are not learners).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from functools import partial
from typing import Optional

import numpy as np

from . import observation as obs
from . import rewards
from .config import RewardConfig, ScenarioConfig, check_number, count_range, is_real
from .geometry import norm
from .scenario import generate, uniform_in_disk
from .simulator import StepOutcome, World, distance_to
from .state import CARRIED, COLLISION_KINDS, FLYING, LOST, WorldState

log = logging.getLogger(__name__)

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
    """Shared plumbing: the world, step limit, episode info. Subclasses define groups and rewards."""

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
        truncated = (self.state.steps >= self.max_steps) & ~terminated
        reward = self._reward(outcome) if with_reward else {}
        return TaskStep(self.observe(), reward, terminated, truncated, self.info())

    def _advance(self, actions: dict[str, np.ndarray]) -> StepOutcome:
        return self.world.step(actions.get("ugv"), actions.get("uav"), self.progress_margin)

    def _reward(self, outcome: StepOutcome) -> dict[str, np.ndarray]:
        raise NotImplementedError

    def _terminated(self) -> np.ndarray:
        raise NotImplementedError

    def observe(self) -> dict[str, np.ndarray]:
        return {g: getattr(self, f"_observe_{g}")() for g in self.groups}

    def _success(self) -> np.ndarray:
        raise NotImplementedError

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

    # -- observation pieces shared by both kinds ----------------------------------------------
    def _observe_vehicle(self, kind: str, target_visible: np.ndarray, goal: Optional[tuple] = None,
                         goal_listed: Optional[np.ndarray] = None, others_observed: Optional[np.ndarray] = None
                         ) -> np.ndarray:
        """One group's observation in the layout of :attr:`layouts` (lists cut to its slot counts,
        nearest first). ``target_visible`` (``[B, M]`` or ``[B, n, M]``) selects the targets an
        agent sees; ``goal`` (``(offset [B, n, 2], dist [B, n], has [B, n])``) replaces the
        assigned target (the mission's travel waypoints), listed among the targets where
        ``goal_listed [B, n]`` is set; ``others_observed [B, n, n]`` the other vehicles each sees
        (default: all)."""
        return vehicle_observation(self.world, kind, self.layouts[kind], target_visible, goal, goal_listed,
                                   others_observed)

    def _static_distances(self, kind: str) -> np.ndarray:
        """``[B, n, O + K]`` distances to obstacles then terrain, ``inf`` for absent discs."""
        return static_distances(self.world, kind)


GROUP_TARGETS = {"ugv": "ground", "uav": "aerial"}


def vehicle_observation(world: World, kind: str, layout: obs.ObservationLayout, target_visible: np.ndarray,
                        goal: Optional[tuple] = None, goal_listed: Optional[np.ndarray] = None,
                        others_observed: Optional[np.ndarray] = None) -> np.ndarray:
    """``[B, n, layout.dim]`` observations of the vehicles of ``kind`` ("ugv" or "uav").

    ``goal`` (``(offset [B, n, 2], dist [B, n], has [B, n])``) replaces the assigned target;
    where ``goal_listed [B, n]`` is set, the goal also joins the agent's target list as an
    unreached target, so a waypoint looks like the assigned targets of training, which are
    always among the unreached targets listed. ``others_observed [B, n, n]`` leaves other
    vehicles out of an agent's ``others`` block (default: it sees them all)."""
    s, p, rel = world.state, world.physics, world.relations
    target_kind = GROUP_TARGETS[kind]
    radius = getattr(p, f"{kind}_radius")
    sensing, clearance = p.sensing_range, p.clearance_range
    touch_target = radius + p.target_radius
    to_targets = rel(kind, target_kind)
    active = np.ones(s.ugv_target.shape, bool) if kind == "ugv" else s.uav_status == FLYING
    writer = obs.ObservationWriter(layout, *active.shape)
    writer.write_vector("self_position", getattr(s, f"{kind}_pos") - getattr(s, f"{kind}_anchor"), sensing)
    writer.write_vector("self_velocity", getattr(s, f"{kind}_vel"), getattr(p, f"{kind}_max_speed"))
    if goal is None:
        writer.write_assigned("assigned_target", *to_targets, getattr(s, f"{kind}_target"), touch_target, sensing)
    else:
        writer.write_goal("assigned_target", *goal, touch_target, sensing)
    offset, dist = to_targets
    visible, reached = target_visible, getattr(s, f"{target_kind}_reached")
    if goal_listed is not None:  # the goal as one more, unreached target in front of the others
        visible = np.broadcast_to(visible if visible.ndim == 3 else visible[:, None, :], dist.shape)
        reached = np.broadcast_to(reached[:, None, :], dist.shape)
        offset = np.concatenate([goal[0][:, :, None], offset], axis=2)
        dist = np.concatenate([goal[1][..., None], dist], axis=2)
        visible = np.concatenate([goal_listed[..., None], visible], axis=2)
        reached = np.concatenate([np.zeros_like(goal_listed)[..., None], reached], axis=2)
    writer.write_targets("targets", offset, dist, visible, reached, touch_target, sensing)
    writer.write_entities("obstacles", *rel(kind, "obstacle"), s.obstacle_valid[:, None, :], radius + p.obstacle_radius,
                          clearance)
    writer.write_entities("terrain", *rel(kind, "terrain"), s.terrain_valid[:, None, :], radius + p.terrain_radius,
                          clearance)
    writer.write_others("others", *rel(kind, kind), active, 2 * radius, clearance, others_observed)
    if kind == "uav":
        write_uav_status(world, writer)
    return writer.out


def write_uav_status(world: World, writer: obs.ObservationWriter) -> None:
    """The UAV-only blocks: nearest UGV with room to land on, and (returning, battery, flying)."""
    s, p = world.state, world.physics
    land_index, land_dist = world.landing_ugv()
    has_ugv = np.isfinite(land_dist)
    offset = np.take_along_axis(world.relations("uav", "ugv")[0], land_index[..., None, None], axis=2)
    writer.write_goal("nearest_ugv", offset[:, :, 0], land_dist, has_ugv, p.landing_distance, p.sensing_range)
    status = writer.view("status")[:, :, 0]
    status[..., 0], status[..., 1], status[..., 2] = s.uav_returning, s.uav_battery / p.uav_battery, s.uav_status == FLYING


def static_distances(world: World, kind: str) -> np.ndarray:
    """``[B, n, O + K]`` distances to obstacles then terrain, ``inf`` for absent discs."""
    s, rel = world.state, world.relations
    return np.concatenate([np.where(s.obstacle_valid[:, None, :], rel.dist(kind, "obstacle"), np.inf),
                           np.where(s.terrain_valid[:, None, :], rel.dist(kind, "terrain"), np.inf)], axis=2)


def ugv_reward(world: World, outcome: StepOutcome, cfg: RewardConfig, unreached: Optional[np.ndarray] = None) -> np.ndarray:
    """r1 + r2 + r3 (+ progress) per UGV ``[B, G]``; ``unreached`` (default: every unreached
    ground target) are the targets of r1."""
    s, p, rel = world.state, world.physics, world.relations
    everyone = np.ones(s.ugv_target.shape, bool)
    touch_static = np.concatenate([
        np.full(s.obstacle_pos.shape[1], p.ugv_radius + p.obstacle_radius),
        np.full(s.terrain_pos.shape[1], p.ugv_radius + p.terrain_radius)])
    static_contact = np.concatenate([s.contact_ugv_obstacle, s.contact_ugv_terrain], axis=2)
    if unreached is None:
        unreached = s.ground_valid & ~s.ground_reached
    reward = (
        rewards.target_distance_term(rel.dist("ugv", "ground"), unreached, cfg.distance_coef)
        + rewards.vehicle_danger_term(rel.dist("ugv", "ugv"), s.contact_ugv_ugv, everyone, 2 * p.ugv_radius, cfg)
        + rewards.obstacle_danger_term(static_distances(world, "ugv"), static_contact, everyone, touch_static, cfg)
        + rewards.progress_term(outcome.ugv_progress, cfg.progress_coef)
    )
    return reward.astype(np.float32)


def uav_reward(world: World, outcome: StepOutcome, cfg: RewardConfig) -> np.ndarray:
    """r4 + r5 + r6 + r7 (+ progress, - the lost penalty) per UAV ``[B, A]``."""
    s, p, rel = world.state, world.physics, world.relations
    flying = s.uav_status == FLYING
    has_target = s.uav_target >= 0
    target_dist = distance_to(s.uav_pos, s.aerial_pos, s.uav_target)
    obstacle_dist = np.where(s.obstacle_valid[:, None, :], rel.dist("uav", "obstacle"), np.inf)
    reward = (
        rewards.assigned_target_term(target_dist, has_target, cfg.distance_coef)
        + rewards.vehicle_danger_term(rel.dist("uav", "uav"), s.contact_uav_uav, flying, 2 * p.uav_radius, cfg)
        + rewards.obstacle_danger_term(obstacle_dist, s.contact_uav_obstacle, flying, p.uav_radius + p.obstacle_radius, cfg)
        + rewards.return_term(has_target, s.uav_returning & flying, world.landing_ugv()[1], cfg)
        + rewards.progress_term(outcome.uav_progress, cfg.progress_coef)
        - cfg.lost_penalty * outcome.newly_lost
    )
    return reward.astype(np.float32)


def _min_count(name: str, spec, minimum: int, task: str) -> None:
    lo, _ = count_range(name, spec, 0, 10**6)
    if lo < minimum:
        raise ValueError(f"{task} needs {name} >= {minimum}, got {spec!r}")


class UGVTask(Task):
    """UGVs reach ground targets among obstacles and rough terrain (reward r1 + r2 + r3)."""

    groups = ("ugv",)

    def __init__(self, scenario: ScenarioConfig, reward: RewardConfig, num_envs: int = 1, max_steps: int = 100, seed: int = 0):
        self.scenario = scenario.validate()  # first: the checks below compare its values
        _min_count("n_ground_targets", scenario.n_ground_targets, 1, "UGVTask")
        if scenario.n_uavs:
            raise ValueError(f"UGVTask has no UAVs, got n_uavs={scenario.n_uavs}")
        super().__init__(_training_world(scenario, num_envs, seed), reward, max_steps)
        self.layouts["ugv"] = self.observation_layout(scenario)

    @staticmethod
    def observation_layout(scenario: ScenarioConfig) -> obs.ObservationLayout:
        """The UGV observation layout of a scenario (list sizes = its maximum counts)."""
        return obs.vehicle_layout(scenario.max_ground_targets, scenario.max_obstacles, scenario.max_terrain,
                                  scenario.n_ugvs - 1, aerial=False)

    def _observe_ugv(self) -> np.ndarray:
        return self._observe_vehicle("ugv", self.state.ground_valid)

    def _reward(self, outcome: StepOutcome) -> dict[str, np.ndarray]:
        return {"ugv": ugv_reward(self.world, outcome, self.reward_config)}

    def _terminated(self) -> np.ndarray:
        s = self.state
        return (s.ground_reached | ~s.ground_valid).all(axis=1)

    def _success(self) -> np.ndarray:
        s = self.state
        ugv_collisions = s.collisions[:, [COLLISION_KINDS.index(k) for k in ("ugv_ugv", "ugv_obstacle", "ugv_terrain")]]
        return self._terminated() & (ugv_collisions.sum(1) == 0)


class UAVTask(Task):
    """UAVs take off from moving UGVs, reach aerial targets and land again (reward r4 + r5 + r6 + r7).

    UGVs follow ``ugv_demos`` (``[episodes, T, n_ugvs, 2]`` positions recorded in a ``UGVTask``
    arena of the same zone radius), one demo episode drawn per env episode, or a scripted
    straight-line path when no demos are given.

    Each UAV starts with a target within ``target_reach`` (a gap in metres; default
    ``World.launch_reach``, the round trip the battery allows) of its take-off point: the
    mission launches a UAV only to such a target, so this is the flight the policy will fly
    there. ``target_reach=math.inf`` puts targets anywhere in the zone, where some round trips
    exceed the battery and no policy can succeed.
    """

    groups = ("uav",)

    def __init__(self, scenario: ScenarioConfig, reward: RewardConfig, num_envs: int = 1, max_steps: int = 100, seed: int = 0,
                 ugv_demos: Optional[np.ndarray] = None, start_radius: Optional[float] = None,
                 target_reach: Optional[float] = None):
        self.scenario = scenario.validate()  # first: the checks below compare its values
        _min_count("n_aerial_targets", scenario.n_aerial_targets, 1, "UAVTask")
        if scenario.n_uavs < 1:
            raise ValueError(f"UAVTask needs n_uavs >= 1, got {scenario.n_uavs}")
        if target_reach is not None and not (is_real(target_reach) and target_reach > 0):
            raise ValueError(f"target_reach must be > 0 metres (math.inf: anywhere in the zone), got {target_reach!r}")
        self.start_radius = 0.3 * scenario.zone_radius if start_radius is None else start_radius
        self.demos = None if ugv_demos is None else check_demos(ugv_demos, scenario)
        if self.demos is None:
            log.info("UAVTask: no UGV demos given; UGVs drive a scripted straight-line path")
        super().__init__(_training_world(scenario, num_envs, seed), reward, max_steps)
        self.target_reach = self.world.launch_reach if target_reach is None else float(target_reach)
        self.routes = np.zeros((num_envs, self.max_steps + 1, scenario.n_ugvs, 2))
        self.cursor = np.zeros((num_envs, scenario.n_ugvs), dtype=np.int64)
        self.layouts["uav"] = self.observation_layout(scenario)
        self.reset()

    @staticmethod
    def observation_layout(scenario: ScenarioConfig) -> obs.ObservationLayout:
        """The UAV observation layout of a scenario."""
        return obs.vehicle_layout(scenario.max_aerial_targets, scenario.max_obstacles, scenario.max_terrain,
                                  scenario.n_uavs - 1, aerial=True)

    def reset(self, rows: Optional[np.ndarray] = None) -> dict[str, np.ndarray]:
        if rows is None:
            rows = np.ones(self.num_envs, dtype=bool)
        n = int(rows.sum())
        if n:
            reach = None if np.isinf(self.target_reach) else self.target_reach
            rng = self.world.rng
            if self.demos is not None:
                routes = self._demo_routes(n)
                fresh = generate(self.scenario, rng, n, ugv_start=routes[:, 0], aerial_reach=reach)
            else:
                fresh = generate(self.scenario, rng, n, start_radius=self.start_radius, aerial_reach=reach)
                routes = self._scripted_routes(fresh.ugv_pos)
            self.world.reset(rows, fresh)
            self.routes[rows] = routes
            self.cursor[rows] = 0
        return self.observe()

    def _demo_routes(self, n: int) -> np.ndarray:
        """``[n, max_steps + 1, G, 2]`` recorded demo episodes, the last position held at the end."""
        T = self.max_steps + 1
        episodes = self.demos[self.world.rng.integers(len(self.demos), size=n)]
        if episodes.shape[1] >= T:
            return episodes[:, :T].copy()
        pad = np.repeat(episodes[:, -1:], T - episodes.shape[1], axis=1)
        return np.concatenate([episodes, pad], axis=1)

    def _scripted_routes(self, start: np.ndarray) -> np.ndarray:
        """Straight at full speed toward a random waypoint in the inner half of the zone, then wait."""
        T = self.max_steps + 1
        goal = uniform_in_disk(self.world.rng, start.shape[:2], 0.5 * self.scenario.zone_radius)
        offset = goal - start
        length = norm(offset)
        travelled = np.minimum(np.arange(T)[None, :, None] * self.physics.ugv_max_speed * self.physics.dt, length[:, None, :])
        direction = offset / np.maximum(length, 1e-9)[..., None]
        return start[:, None] + travelled[..., None] * direction[:, None]

    def _advance(self, actions: dict[str, np.ndarray]) -> StepOutcome:
        s, p = self.state, self.physics
        moving = ~s.ugv_paused
        self.cursor = np.minimum(self.cursor + moving, self.max_steps)
        waypoint = np.take_along_axis(self.routes, self.cursor[:, None, :, None].repeat(2, axis=3), axis=1)[:, 0]
        ugv_action = (waypoint - s.ugv_pos) / (p.ugv_max_speed * p.dt)
        return self.world.step(ugv_action, actions.get("uav"), self.progress_margin)

    def _observe_uav(self) -> np.ndarray:
        return self._observe_vehicle("uav", self.state.aerial_valid)

    def _reward(self, outcome: StepOutcome) -> dict[str, np.ndarray]:
        return {"uav": uav_reward(self.world, outcome, self.reward_config)}

    def _terminated(self) -> np.ndarray:
        s = self.state
        airborne = (s.uav_status == FLYING).any(axis=1)
        all_reached = (s.aerial_reached | ~s.aerial_valid).all(axis=1)
        all_lost = (s.uav_status == LOST).all(axis=1)
        return ~airborne & (all_reached | all_lost)

    def _success(self) -> np.ndarray:
        s = self.state
        uav_collisions = s.collisions[:, [COLLISION_KINDS.index(k) for k in ("uav_uav", "uav_obstacle")]]
        landed = (s.uav_status == CARRIED).all(axis=1)
        return (s.aerial_reached | ~s.aerial_valid).all(axis=1) & landed & (uav_collisions.sum(1) == 0)


def _training_world(scenario: ScenarioConfig, num_envs: int, seed: int) -> World:
    """A one-zone arena: the square of half-side ``zone_radius`` around the scenario's disc."""
    return World(scenario.physics, scenario.zone_radius, partial(generate, scenario), num_envs, seed)


def check_demos(demos: np.ndarray, scenario: ScenarioConfig) -> np.ndarray:
    """Validate recorded UGV trajectories ``[episodes, T, n_ugvs, 2]`` against a scenario."""
    demos = np.asarray(demos, dtype=np.float64)
    if demos.ndim != 4 or demos.shape[-1] != 2 or demos.shape[0] < 1 or demos.shape[1] < 1:
        raise ValueError(f"ugv_demos must have shape [episodes, T, n_ugvs, 2], got {demos.shape}")
    if demos.shape[2] != scenario.n_ugvs:
        raise ValueError(f"ugv_demos hold {demos.shape[2]} UGVs but the scenario has n_ugvs={scenario.n_ugvs}")
    if not np.isfinite(demos).all():
        raise ValueError("ugv_demos contain NaN or infinite positions")
    if np.abs(demos).max() > scenario.zone_radius + 1e-6:
        raise ValueError(
            f"ugv_demos leave the arena: max |coordinate| {np.abs(demos).max():.2f} > zone_radius {scenario.zone_radius}")
    return demos

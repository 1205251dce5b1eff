"""``UAVTask``: the paper's UAV training environment (UGVs replay recorded trajectories and are
not learners), and the checks of those recorded trajectories."""

from __future__ import annotations

import logging
from typing import Optional

import numpy as np

from .. import observation as obs
from ...validation import is_real
from ..config import RewardConfig, ScenarioConfig
from ..geometry import norm
from ..rewards import uav_reward
from ..scenario import generate, uniform_in_disk
from ..simulator import StepOutcome
from ..state import CARRIED, COLLISION_KINDS, FLYING, LOST
from .base import Task, min_count, training_world

log = logging.getLogger(__name__)


class UAVTask(Task):
    """UAVs take off from moving UGVs, reach aerial targets and land again (reward r4 + r5 + r6 + r7).

    UGVs follow ``ugv_demos`` (``[episodes, T, n_ugvs, 2]`` positions recorded in a ``UGVTask``
    arena of the same zone radius), one demo episode drawn per env episode, or a scripted
    straight-line path when no demos are given. Obstacles and terrain keep clear of the routes
    (``scenario.generate``): driven into one, a UGV would be pinned against it.

    Without demos, the UGVs start within ``start_radius`` of the zone's centre: by default 0.3
    ``zone_radius``, or anywhere in the arena when ``arena_radius`` gives room beyond the zone
    (a small zone cannot hold several UAV-carrying UGVs; the recorded demos start there too).

    Each UAV starts with a target within ``target_reach`` (a gap in metres; default
    ``World.launch_reach``, the round trip the battery allows) of its take-off point: the
    mission launches a UAV only to such a target, so this is the flight the policy will fly
    there. With more targets than UAVs (some fly again, to targets the world assigns in its own
    order), every target lies within ``target_reach`` of the end of its UGV's route instead,
    where the UGV waits: a target in reach of the start alone can be out of reach once the UGV
    has moved on, and no policy could complete that episode. ``target_reach=math.inf`` puts
    targets anywhere in the zone, where some round trips exceed the battery and no policy can
    succeed.
    """

    groups = ("uav",)

    def __init__(self, scenario: ScenarioConfig, reward: RewardConfig, num_envs: int = 1, max_steps: int = 100, seed: int = 0,
                 ugv_demos: Optional[np.ndarray] = None, start_radius: Optional[float] = None,
                 target_reach: Optional[float] = None):
        self.scenario = scenario.validate()  # first: the checks below compare its values
        min_count("n_aerial_targets", scenario.n_aerial_targets, 1, "UAVTask")
        if scenario.n_uavs < 1:
            raise ValueError(f"UAVTask needs n_uavs >= 1, got {scenario.n_uavs}")
        if target_reach is not None and not (is_real(target_reach) and target_reach > 0):
            raise ValueError(f"target_reach must be > 0 metres (math.inf: anywhere in the zone), got {target_reach!r}")
        if start_radius is None and scenario.arena == scenario.zone_radius:
            start_radius = 0.3 * scenario.zone_radius
        self.start_radius = start_radius  # None: anywhere in the arena beyond the zone, as UGVTask's starts
        self.demos = None if ugv_demos is None else check_demos(ugv_demos, scenario)
        if self.demos is None:
            log.info("UAVTask: no UGV demos given; UGVs drive a scripted straight-line path")
        super().__init__(training_world(scenario, num_envs, seed), reward, max_steps)
        self.target_reach = self.world.launch_reach if target_reach is None else float(target_reach)
        self.routes = np.zeros((num_envs, self.max_steps + 1, scenario.n_ugvs, 2))
        self.cursor = np.zeros((num_envs, scenario.n_ugvs), dtype=np.int64)
        self.layouts["uav"] = self.observation_layout(scenario)
        self.reset()

    @staticmethod
    def observation_layout(scenario: ScenarioConfig) -> obs.ObservationLayout:
        """The UAV observation layout of a scenario (list sizes = its maximum counts, scales its physics')."""
        return obs.vehicle_layout(scenario.max_aerial_targets, scenario.max_obstacles, scenario.max_terrain,
                                  scenario.n_uavs - 1, aerial=True, physics=scenario.physics)

    # -- the world: episodes and the UGVs' routes ---------------------------------------------
    def reset(self, rows: Optional[np.ndarray] = None) -> dict[str, np.ndarray]:
        if rows is None:
            rows = np.ones(self.num_envs, dtype=bool)
        n = int(rows.sum())
        if n:
            reach = None if np.isinf(self.target_reach) else self.target_reach
            rng = self.world.rng
            if self.demos is not None:
                routes = self._demo_routes(n)
                fresh = generate(self.scenario, rng, n, ugv_route=routes, aerial_reach=reach)
            else:
                goal = uniform_in_disk(rng, (n, self.scenario.n_ugvs), 0.5 * self.scenario.zone_radius)
                fresh = generate(self.scenario, rng, n, start_radius=self.start_radius, aerial_reach=reach,
                                 ugv_end=goal)
                routes = self._scripted_routes(fresh.ugv_pos, goal)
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

    def _scripted_routes(self, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """Straight at full speed from ``start`` toward ``goal`` (a random waypoint in the inner
        half of the zone), then wait."""
        T = self.max_steps + 1
        offset = goal - start
        length = norm(offset)
        travelled = np.minimum(np.arange(T)[None, :, None] * self.physics.ugv_max_speed * self.physics.dt, length[:, None, :])
        direction = offset / np.maximum(length, 1e-9)[..., None]
        return start[:, None] + travelled[..., None] * direction[:, None]

    def _advance(self, actions: dict[str, np.ndarray]) -> StepOutcome:
        """The UGVs drive to their route's next waypoint (held while they pause for a landing)."""
        s, p = self.state, self.physics
        moving = ~s.ugv_paused
        self.cursor = np.minimum(self.cursor + moving, self.max_steps)
        waypoint = np.take_along_axis(self.routes, self.cursor[:, None, :, None].repeat(2, axis=3), axis=1)[:, 0]
        ugv_action = (waypoint - s.ugv_pos) / (p.ugv_max_speed * p.dt)
        return self.world.step(ugv_action, actions.get("uav"), self.progress_margin)

    # -- observation, reward, ending ------------------------------------------------------------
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


def check_demos(demos: np.ndarray, scenario: ScenarioConfig) -> np.ndarray:
    """Validate recorded UGV trajectories ``[episodes, T, n_ugvs, 2]`` against a scenario."""
    demos = np.asarray(demos, dtype=np.float64)
    if demos.ndim != 4 or demos.shape[-1] != 2 or demos.shape[0] < 1 or demos.shape[1] < 1:
        raise ValueError(f"ugv_demos must have shape [episodes, T, n_ugvs, 2], got {demos.shape}")
    if demos.shape[2] != scenario.n_ugvs:
        raise ValueError(f"ugv_demos hold {demos.shape[2]} UGVs but the scenario has n_ugvs={scenario.n_ugvs}")
    if not np.isfinite(demos).all():
        raise ValueError("ugv_demos contain NaN or infinite positions")
    if np.abs(demos).max() > scenario.arena + 1e-6:
        raise ValueError(
            f"ugv_demos leave the arena: max |coordinate| {np.abs(demos).max():.2f} > its radius {scenario.arena}")
    return demos

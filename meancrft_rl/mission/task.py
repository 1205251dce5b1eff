"""``MissionTask``: the combined environment (paper section 5) as a numpy task over one world.

Both groups act (``"ugv"``, ``"uav"``) through the observation layouts they were trained with,
so trained policies plug in unchanged: lists are cut to the trained slot counts (nearest
first), positions are relative to the coalition's zone centre, and a UGV heading for a waypoint
(its zone's staging point, or toward the target of a UAV it carries) sees it as its assigned
target and as the first unreached target of its list, as its training targets always were. The orchestration lives in
:class:`~meancrft_rl.mission.orchestrator.Orchestrator`.
"""

from __future__ import annotations

from typing import Optional, Union

import numpy as np

from ..world import CARRIED, FLYING, RewardConfig, StepOutcome, Task, World
from ..world.observation import ObservationLayout, vehicle_layout, vehicle_observation
from ..world.rewards import uav_reward, ugv_reward
from ..world.simulator import check_action
from .config import MethodConfig, MissionConfig, method as resolve_method
from .orchestrator import GOAL_NONE, GOAL_WAYPOINT, STALL_METRES, Orchestrator
from .scenario import generate_mission

DEFAULT_LAYOUTS = {
    "ugv": vehicle_layout(n_targets=2, n_obstacles=3, n_terrain=1, n_others=1, aerial=False),
    "uav": vehicle_layout(n_targets=4, n_obstacles=2, n_terrain=0, n_others=3, aerial=True),
}
"""The layouts of ``UGVEnv()`` and ``UAVEnv()`` on their defaults (the fast preset)."""


class MissionTask(Task):
    """Zone-by-zone missions of UGV-UAV coalitions, batched over ``num_envs`` episodes.

    Parameters
    ----------
    config: world, zone radius, ``K``, step limit.
    method: a name of :data:`~meancrft_rl.mission.config.METHODS` or a :class:`MethodConfig`.
    layouts: the observation layout per group of the trained policies
        (``env.observation_layout(group)`` of their training envs); default :data:`DEFAULT_LAYOUTS`.
    """

    groups = ("ugv", "uav")

    def __init__(self, config: MissionConfig = MissionConfig(), method: Union[str, MethodConfig] = "meancrft",
                 num_envs: int = 1, seed: int = 0, reward: Optional[RewardConfig] = None,
                 layouts: Optional[dict[str, ObservationLayout]] = None):
        if not isinstance(config, MissionConfig):
            raise ValueError(f"config must be a MissionConfig, got {config!r}")
        self.config = config.validate()
        self.method = resolve_method(method)
        scenario = config.scenario
        n_ugvs = scenario.n_ugvs if self.method.n_ugvs is None else min(self.method.n_ugvs, scenario.n_ugvs)
        n_uavs = scenario.n_uavs if self.method.n_uavs is None else min(self.method.n_uavs, scenario.n_uavs)
        if n_uavs < 1:
            raise ValueError("a mission needs at least one UAV (scenario.n_uavs >= 1)")

        def draw(rng: np.random.Generator, n: int):
            # Every method draws the full fleet's episode, so methods compare on the same maps.
            return generate_mission(scenario, rng, n).with_vehicles(n_ugvs, n_uavs)

        super().__init__(World(scenario.physics, scenario.half_size, draw, num_envs, seed), reward or RewardConfig(),
                         config.max_steps)
        self.layouts = dict(DEFAULT_LAYOUTS if layouts is None else layouts)
        missing = set(self.groups) - set(self.layouts)
        if missing:
            raise ValueError(f"layouts must give a layout for each group; missing {sorted(missing)}")
        k = self.method.coalitions_per_zone if self.method.coalitions_per_zone is not None else config.coalitions_per_zone
        self.orchestrator = Orchestrator(self.world, self.method, config.zone_radius, k)
        self.orchestrator.reset(np.ones(num_envs, dtype=bool))
        # The last progress of each env (stall_limit): where its UGVs stood, when, and how many targets were reached.
        s = self.state
        self._progress_pos, self._progress_step, self._reached = s.ugv_pos.copy(), s.steps.copy(), self._targets_reached()

    def reset(self, rows: Optional[np.ndarray] = None) -> dict[str, np.ndarray]:
        if rows is None:
            rows = np.ones(self.num_envs, dtype=bool)
        self.world.reset(rows)
        self.orchestrator.reset(rows)
        s = self.state
        self._progress_pos[rows], self._progress_step[rows] = s.ugv_pos[rows], s.steps[rows]
        self._reached[rows] = self._targets_reached()[rows]
        return self.observe()

    def keep(self, rows: np.ndarray) -> None:
        """Drop the envs not selected by ``rows`` from the batch (finished evaluation episodes)."""
        self.world.keep(rows)
        self.orchestrator.keep(rows)
        self._progress_pos, self._progress_step, self._reached = (
            self._progress_pos[rows], self._progress_step[rows], self._reached[rows])

    def _advance(self, actions: dict[str, np.ndarray]) -> StepOutcome:
        s = self.state
        ugv_action = check_action("ugv", actions.get("ugv"), (s.batch_size, s.n_ugvs, 2))
        ugv_action = np.where(self.orchestrator.ugv_hold[..., None], 0.0, ugv_action)
        outcome = self.world.step(ugv_action, actions.get("uav"), self.progress_margin)
        self.orchestrator.update()
        reached = self._targets_reached()
        moved = (np.linalg.norm(s.ugv_pos - self._progress_pos, axis=-1) >= STALL_METRES).any(axis=1)
        progressed = moved | (reached > self._reached)
        self._progress_pos[progressed], self._progress_step[progressed] = s.ugv_pos[progressed], s.steps[progressed]
        self._reached = reached
        return outcome

    def _targets_reached(self) -> np.ndarray:
        s = self.state
        return (s.ground_reached & s.ground_valid).sum(axis=1) + (s.aerial_reached & s.aerial_valid).sum(axis=1)

    def _hopeless(self) -> np.ndarray:
        """Episodes without progress for ``stall_limit`` steps (:attr:`MissionConfig.stall_limit`)."""
        limit = self.config.stall_limit
        if limit is None:
            return super()._hopeless()
        return self.state.steps - self._progress_step >= limit

    # ----------------------------------------------------------------------- observations
    def _zone_targets(self, target_zone: np.ndarray, valid: np.ndarray, agent_zone: np.ndarray) -> np.ndarray:
        """``[B, n, M]``: the targets of each agent's current zone."""
        return valid[:, None, :] & (target_zone[:, None, :] == agent_zone[:, :, None]) & (agent_zone[:, :, None] >= 0)

    def _observe_ugv(self) -> np.ndarray:
        s, o = self.state, self.orchestrator
        offset, dist = self.world.relations("ugv", "ground")
        held = np.maximum(s.ugv_target, 0)
        if offset.shape[2]:
            target_offset = np.take_along_axis(offset, held[..., None, None], axis=2)[:, :, 0]
            target_dist = np.take_along_axis(dist, held[..., None], axis=2)[..., 0]
        else:
            target_offset, target_dist = np.zeros(held.shape + (2,)), np.zeros(held.shape)
        way_offset, way_dist = o.waypoint_offset()
        waypoint = o.ugv_goal_kind == GOAL_WAYPOINT
        goal = (np.where(waypoint[..., None], way_offset, target_offset), np.where(waypoint, way_dist, target_dist),
                o.ugv_goal_kind != GOAL_NONE)
        visible = self._zone_targets(o.ground_zone, s.ground_valid, o.ugv_zone)
        return self._observe_vehicle("ugv", visible, goal=goal, goal_listed=waypoint,
                                     others_observed=self._others_observed("ugv", o.ugv_group))

    def _observe_uav(self) -> np.ndarray:
        """Observations of the UAVs, computed only in envs where one flies or is about to take
        off (zeros elsewhere: a carried UAV's action is ignored); travel is most of a mission."""
        s, o = self.state, self.orchestrator
        visible = self._zone_targets(o.aerial_zone, s.aerial_valid, o.uav_zone)
        active = ((s.uav_status == FLYING) | (s.uav_target >= 0)).any(axis=1)
        if active.all():
            return self._observe_vehicle("uav", visible, others_observed=self._others_observed("uav", o.uav_group))
        out = np.zeros((s.batch_size, s.n_uavs, self.layouts["uav"].dim), dtype=np.float32)
        if active.any():
            world = self.world.view(active)
            out[active] = vehicle_observation(world, "uav", self.layouts["uav"], visible[active],
                                              others_observed=self._others_observed("uav", o.uav_group[active], world))
        return out

    def _others_observed(self, kind: str, group: np.ndarray, world: Optional[World] = None) -> Optional[np.ndarray]:
        """``[B, n, n]``: a vehicle observes the others of its coalition group, and anyone else
        within sensing range (``None`` with one group: everyone). In training every vehicle
        shares one zone; a vehicle of another group in a far zone, listed at a fixed bearing
        step after step, is a state the policies never met, and learned UGVs froze when it lay
        in the direction of their goal."""
        if self.orchestrator.n_groups == 1:
            return None
        world = self.world if world is None else world
        same_group = group[:, :, None] == group[:, None, :]
        return same_group | (world.relations(kind, kind)[1] <= self.physics.sensing_range)

    # ---------------------------------------------------------------- rewards and endings
    def _reward(self, outcome: StepOutcome) -> dict[str, np.ndarray]:
        s = self.state
        in_service = s.ground_valid & ~s.ground_reached & (s.ground_team >= 0)
        return {"ugv": ugv_reward(self.world, outcome, self.reward_config, unreached=in_service),
                "uav": uav_reward(self.world, outcome, self.reward_config)}

    def _terminated(self) -> np.ndarray:
        return self.orchestrator.all_done

    def _success(self) -> np.ndarray:
        """Task completion (paper section 5): every target reached and every UAV landed."""
        s = self.state
        reached = (s.ground_reached | ~s.ground_valid).all(axis=1) & (s.aerial_reached | ~s.aerial_valid).all(axis=1)
        return reached & (s.uav_status == CARRIED).all(axis=1)

    def zones(self, env_index: int = 0) -> tuple[np.ndarray, float]:
        o = self.orchestrator
        return o.zone_centre[env_index, :o.zone_count[env_index]].copy(), self.config.zone_radius

    def info(self) -> dict[str, np.ndarray]:
        o, s = self.orchestrator, self.state
        info = super().info()
        info.update({
            "ugv_phase": o.ugv_phase.astype(np.int64),
            "ugv_zone": o.ugv_zone.astype(np.int64),
            "ugv_target": s.ugv_target.astype(np.int64),
            "uav_target": s.uav_target.astype(np.int64),
            "zones_total": o.zone_count.copy(),
            "zones_clear": o.zones_clear,
        })
        return info

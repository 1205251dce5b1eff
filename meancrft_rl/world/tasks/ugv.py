"""``UGVTask``: the paper's UGV training environment."""

from __future__ import annotations

import numpy as np

from .. import observation as obs
from ..config import RewardConfig, ScenarioConfig
from ..rewards import ugv_reward
from ..simulator import StepOutcome
from ..state import COLLISION_KINDS
from .base import Task, min_count, training_world


class UGVTask(Task):
    """UGVs reach ground targets among obstacles and rough terrain (reward r1 + r2 + r3)."""

    groups = ("ugv",)

    def __init__(self, scenario: ScenarioConfig, reward: RewardConfig, num_envs: int = 1, max_steps: int = 100, seed: int = 0):
        self.scenario = scenario.validate()  # first: the checks below compare its values
        min_count("n_ground_targets", scenario.n_ground_targets, 1, "UGVTask")
        if scenario.n_uavs:
            raise ValueError(f"UGVTask has no UAVs, got n_uavs={scenario.n_uavs}")
        super().__init__(training_world(scenario, num_envs, seed), reward, max_steps)
        self.layouts["ugv"] = self.observation_layout(scenario)

    @staticmethod
    def observation_layout(scenario: ScenarioConfig) -> obs.ObservationLayout:
        """The UGV observation layout of a scenario (list sizes = its maximum counts, scales its physics')."""
        return obs.vehicle_layout(scenario.max_ground_targets, scenario.max_obstacles, scenario.max_terrain,
                                  scenario.n_ugvs - 1, aerial=False, physics=scenario.physics)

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

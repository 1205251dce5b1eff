"""``UAVEnv``: the paper's UAV training environment as a TorchRL ``EnvBase``."""

from __future__ import annotations

from os import PathLike
from typing import Optional, Union

import numpy as np

from ..world import PhysicsConfig, RewardConfig, ScenarioConfig, UAVTask
from ..world.config import CountSpec
from .base import MultiGroupEnv
from .demos import load_demos


class UAVEnv(MultiGroupEnv):
    """UAVs take off from UGVs, reach one aerial target each (reassigned as targets are
    reached) and land back on the nearest UGV with room.

    Group ``"uav"``; the UGVs are not learners: they replay ``ugv_demos`` (an array
    ``[episodes, T, n_ugvs, 2]`` or the path of a ``.npz`` written by
    :func:`~meancrft_rl.envs.demos.record_ugv_demos`), or drive a scripted path when none are
    given. Reward per UAV r4 + r5 + r6 + r7 (+ progress shaping). Terminated when every
    target is reached and no UAV is airborne; truncated at ``max_steps``.

    ``target_reach`` (metres, edge to edge; default the battery's round trip,
    ``World.launch_reach``) bounds how far from its take-off point each UAV's first target
    lies (with more targets than UAVs: every target, from the end of its UGV's route);
    ``math.inf`` draws targets anywhere in the zone, some beyond the battery's reach.
    ``arena_radius``: room beyond the zone for the vehicles and obstacles, as in ``UGVEnv``.
    """

    def __init__(
        self,
        num_envs: int = 1,
        n_ugvs: int = 2,
        n_uavs: int = 4,
        n_targets: CountSpec = 4,
        n_obstacles: CountSpec = 2,
        n_terrain: CountSpec = 0,
        zone_radius: float = 25.0,
        max_steps: int = 100,
        seed: int = 0,
        ugv_demos: Union[None, np.ndarray, str, PathLike] = None,
        target_reach: Optional[float] = None,
        physics: Optional[PhysicsConfig] = None,
        reward: Optional[RewardConfig] = None,
        device: str = "cpu",
        arena_radius: Optional[float] = None,
    ):
        scenario = self.scenario(n_ugvs, n_uavs, n_targets, n_obstacles, n_terrain, zone_radius, physics, arena_radius)
        if isinstance(ugv_demos, (str, PathLike)):
            ugv_demos = load_demos(ugv_demos)
        task = UAVTask(scenario, reward or RewardConfig(), num_envs=num_envs, max_steps=max_steps, seed=seed, ugv_demos=ugv_demos,
                       target_reach=target_reach)
        super().__init__(task, device)

    @staticmethod
    def scenario(n_ugvs: int = 2, n_uavs: int = 4, n_targets: CountSpec = 4, n_obstacles: CountSpec = 2,
                 n_terrain: CountSpec = 0, zone_radius: float = 25.0, physics: Optional[PhysicsConfig] = None,
                 arena_radius: Optional[float] = None, **_) -> ScenarioConfig:
        """The scenario of ``UAVEnv(**kwargs)`` (other keywords are ignored)."""
        return ScenarioConfig(n_ugvs=n_ugvs, n_uavs=n_uavs, n_ground_targets=0, n_aerial_targets=n_targets,
                              n_obstacles=n_obstacles, n_terrain=n_terrain, zone_radius=zone_radius,
                              arena_radius=arena_radius, physics=physics or PhysicsConfig())

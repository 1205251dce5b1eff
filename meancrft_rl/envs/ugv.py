"""``UGVEnv``: the paper's UGV training environment as a TorchRL ``EnvBase``."""

from __future__ import annotations

from typing import Optional

from ..world import PhysicsConfig, RewardConfig, ScenarioConfig, UGVTask
from ..world.config import CountSpec
from .base import MultiGroupEnv


class UGVEnv(MultiGroupEnv):
    """UGVs drive to ground targets among obstacles and rough terrain in a one-zone arena.

    Group ``"ugv"``. Reward per UGV r1 + r2 + r3 (+ progress shaping unless ``reward=RewardConfig.paper()``).
    Terminated when every ground target is reached; truncated at ``max_steps``.

    Parameters
    ----------
    num_envs: parallel environments (the batch size).
    n_ugvs: UGVs (the learners).
    n_targets: ground targets, an int or an inclusive ``(min, max)`` range sampled per episode.
    n_obstacles, n_terrain: obstacles and rough-terrain patches, int or range.
    zone_radius: radius of the zone (the arena), metres.
    arena_radius: room beyond the zone, metres: vehicles start and obstacles lie within it, targets in the zone (``None``: the zone).
    max_steps: step limit of an episode.
    seed: seed of the scenario generator, an integer >= 0 (also settable with ``set_seed``; ``set_seed(None)`` seeds 0).
    physics, reward: world constants and reward coefficients.
    """

    def __init__(
        self,
        num_envs: int = 1,
        n_ugvs: int = 2,
        n_targets: CountSpec = 2,
        n_obstacles: CountSpec = 3,
        n_terrain: CountSpec = 1,
        zone_radius: float = 25.0,
        max_steps: int = 100,
        seed: int = 0,
        physics: Optional[PhysicsConfig] = None,
        reward: Optional[RewardConfig] = None,
        device: str = "cpu",
        arena_radius: Optional[float] = None,
    ):
        scenario = self.scenario(n_ugvs, n_targets, n_obstacles, n_terrain, zone_radius, physics, arena_radius)
        super().__init__(UGVTask(scenario, reward or RewardConfig(), num_envs=num_envs, max_steps=max_steps, seed=seed), device)

    @staticmethod
    def scenario(n_ugvs: int = 2, n_targets: CountSpec = 2, n_obstacles: CountSpec = 3, n_terrain: CountSpec = 1,
                 zone_radius: float = 25.0, physics: Optional[PhysicsConfig] = None, arena_radius: Optional[float] = None,
                 **_) -> ScenarioConfig:
        """The scenario of ``UGVEnv(**kwargs)`` (other keywords are ignored), e.g. for its observation
        layout without building an env: ``UGVTask.observation_layout(UGVEnv.scenario(**kwargs))``."""
        return ScenarioConfig(n_ugvs=n_ugvs, n_uavs=0, n_ground_targets=n_targets, n_aerial_targets=0,
                              n_obstacles=n_obstacles, n_terrain=n_terrain, zone_radius=zone_radius,
                              arena_radius=arena_radius, physics=physics or PhysicsConfig())

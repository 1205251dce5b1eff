"""Every bad input gets a ValueError that names the problem."""

import pytest

from meancrft_rl.envs import UAVEnv, UGVEnv
from meancrft_rl.world import PhysicsConfig, RewardConfig


@pytest.mark.parametrize("kwargs, message", [
    (dict(n_ugvs=0), r"n_ugvs must lie in \[1, 16\]"),
    (dict(n_ugvs=17), r"n_ugvs must lie in \[1, 16\]"),
    (dict(n_targets=0), "needs n_ground_targets >= 1"),
    (dict(n_targets=21), r"n_ground_targets must lie in \[0, 20\]"),
    (dict(n_targets=(5, 2)), "min 5 is larger than max 2"),
    (dict(n_targets=(1, 2, 3)), r"must be an int or a \(min, max\) pair"),
    (dict(n_obstacles=7), r"n_obstacles must lie in \[0, 6\]"),
    (dict(n_obstacles=2.5), "must hold integers"),
    (dict(zone_radius=-5.0), "zone_radius must be a positive finite number"),
    (dict(zone_radius=float("nan")), "zone_radius must be a positive finite number"),
    (dict(zone_radius=5.0), "zone_radius=5.0 is too small"),
    (dict(num_envs=0), "num_envs"),
    (dict(max_steps=0), "max_steps must be a positive integer"),
    (dict(physics=PhysicsConfig(ugv_radius=-1.0)), "PhysicsConfig.ugv_radius must be a positive finite number"),
    (dict(physics=PhysicsConfig(dt=0.0)), "PhysicsConfig.dt must be a positive finite number"),
    (dict(physics=PhysicsConfig(ugv_capacity=0)), "ugv_capacity must be an integer >= 1"),
    (dict(physics=PhysicsConfig(battery_margin=48.0)), "battery_margin=48.0 leaves no flight"),
    (dict(reward=RewardConfig(distance_coef=-1.0)), "RewardConfig.distance_coef must be a finite number >= 0"),
    (dict(reward=RewardConfig(vehicle_danger_width=0.0)), "vehicle_danger_width must be positive"),
])
def test_ugv_env_bad_input(kwargs, message):
    with pytest.raises(ValueError, match=message):
        UGVEnv(**kwargs)


@pytest.mark.parametrize("kwargs, message", [
    (dict(n_ugvs=2, n_uavs=9), r"n_uavs=9 is more than the UGVs can carry: 2 UGVs x capacity 4 = 8"),
    (dict(n_ugvs=1, n_uavs=3, physics=PhysicsConfig(ugv_capacity=2)), "more than the UGVs can carry"),
    (dict(n_uavs=0), "needs n_uavs >= 1"),
    (dict(n_uavs=17, n_ugvs=16), r"n_uavs must lie in \[0, 16\]"),
    (dict(n_targets=0), "needs n_aerial_targets >= 1"),
])
def test_uav_env_bad_input(kwargs, message):
    with pytest.raises(ValueError, match=message):
        UAVEnv(**kwargs)

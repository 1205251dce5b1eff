"""Every bad input gets a ValueError that names the problem."""

import numpy as np
import pytest
import torch

from meancrft_rl.envs import MissionEnv, UAVEnv, UGVEnv
from meancrft_rl.envs.pettingzoo import ugv_parallel_env
from meancrft_rl.world import PhysicsConfig, RewardConfig, ScenarioConfig, UGVTask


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


@pytest.mark.parametrize("config, kwargs, message", [
    (PhysicsConfig, dict(ugv_radius=-1.0), "PhysicsConfig.ugv_radius must be a positive finite number"),
    (PhysicsConfig, dict(dt=0.0), "PhysicsConfig.dt must be a positive finite number"),
    (PhysicsConfig, dict(dt=0), "PhysicsConfig.dt"),  # an int: dt=0 gave NaN observations after one step
    (PhysicsConfig, dict(dt=-1), "PhysicsConfig.dt"),
    (PhysicsConfig, dict(dt=True), "PhysicsConfig.dt"),
    (PhysicsConfig, dict(dt="1"), "PhysicsConfig.dt"),
    (PhysicsConfig, dict(ugv_max_speed=0), "PhysicsConfig.ugv_max_speed"),
    (PhysicsConfig, dict(sensing_range=0), "PhysicsConfig.sensing_range"),
    (PhysicsConfig, dict(clearance_range=0), "PhysicsConfig.clearance_range"),
    (PhysicsConfig, dict(ugv_radius=0), "PhysicsConfig.ugv_radius"),
    (PhysicsConfig, dict(obstacle_radius=-3), "PhysicsConfig.obstacle_radius"),
    (PhysicsConfig, dict(ugv_capacity=0), "ugv_capacity must be an integer >= 1"),
    (PhysicsConfig, dict(ugv_capacity=True), "PhysicsConfig.ugv_capacity"),
    (PhysicsConfig, dict(battery_margin=48.0), "battery_margin=48.0 leaves no flight"),
    (RewardConfig, dict(distance_coef=-1.0), "RewardConfig.distance_coef must be a finite number >= 0"),
    (RewardConfig, dict(distance_coef="x"), "RewardConfig.distance_coef"),
    (RewardConfig, dict(collision_penalty=True), "RewardConfig.collision_penalty"),
    (RewardConfig, dict(vehicle_danger_width=0.0), "RewardConfig.vehicle_danger_width must be a positive"),
])
def test_config_refuses_bad_values_when_built(config, kwargs, message):
    with pytest.raises(ValueError, match=message):
        config(**kwargs)


@pytest.mark.parametrize("build, message", [
    (lambda: UAVEnv(n_uavs=None), "n_uavs must be an integer"),
    (lambda: UAVEnv(n_ugvs=(1, 2)), "n_ugvs must be an integer"),  # a group's size is fixed
    (lambda: UAVEnv(zone_radius="25"), "zone_radius must be a positive finite number"),
    (lambda: UAVEnv(target_reach="x"), "target_reach must be > 0"),
    (lambda: UAVEnv(num_envs=True), "num_envs"),
    (lambda: UGVEnv(max_steps=True), "max_steps must be a positive integer"),
    (lambda: UGVEnv(physics="fast"), "physics must be a PhysicsConfig"),
    (lambda: UGVEnv(reward=dict(distance_coef=0.1)), "reward must be a RewardConfig"),
    (lambda: UGVEnv(seed=-1), "seed must be an integer >= 0"),
    (lambda: UAVEnv(seed=2.5), "seed must be an integer >= 0"),
    (lambda: UGVEnv(seed=None), "seed must be an integer >= 0"),
    (lambda: MissionEnv(seed=-1), "seed must be an integer >= 0"),
    (lambda: MissionEnv(config="small"), "config must be a MissionConfig"),
    (lambda: UGVEnv().set_seed(2.5), "seed must be an integer >= 0"),
    (lambda: ugv_parallel_env().reset(seed=-1), "seed must be an integer >= 0"),
])
def test_arguments_of_the_wrong_type_are_refused(build, message):
    with pytest.raises(ValueError, match=message):
        build()


def test_step_needs_exactly_the_env_groups_actions():
    env = UGVEnv(num_envs=2)
    with pytest.raises(ValueError, match=r"\('ugv', 'action'\)"):
        env.step(env.reset())
    td = env.reset()
    td["ugv", "action"] = torch.zeros(2, 2, 2)
    td["uav", "action"] = torch.zeros(2, 2, 2)
    with pytest.raises(ValueError, match=r"\('uav', 'action'\)"):
        env.step(td)


def _ugv_alone(physics):
    """One UGV, nothing to run into."""
    scenario = ScenarioConfig(n_ugvs=1, n_ground_targets=1, n_obstacles=0, n_terrain=0, physics=physics)
    return UGVTask(scenario, RewardConfig(), num_envs=1, seed=3)


def test_huge_actions_move_as_full_speed():
    physics = PhysicsConfig(ugv_max_speed=1.5, dt=0.5)
    unit, huge = _ugv_alone(physics), _ugv_alone(physics)
    start = unit.state.ugv_pos.copy()
    toward_centre = -np.sign(start)  # never into a wall
    unit.step({"ugv": toward_centre})
    huge.step({"ugv": 1e200 * toward_centre})
    np.testing.assert_array_equal(huge.state.ugv_pos, unit.state.ugv_pos)
    np.testing.assert_allclose(np.linalg.norm(huge.state.ugv_pos - start), 1.5 * 0.5)


def test_huge_actions_through_pettingzoo_move_as_full_speed():
    unit, huge = (ugv_parallel_env(n_ugvs=1, n_obstacles=0, n_terrain=0) for _ in range(2))
    info = unit.reset(seed=5)[1]["ugv_0"]
    huge.reset(seed=5)
    start = np.array([info["x"], info["y"]])
    moved = [env.step({"ugv_0": scale * -np.sign(start)})[4]["ugv_0"] for env, scale in ((unit, 1.0), (huge, 1e200))]
    assert moved[0]["x"] == moved[1]["x"] and moved[0]["y"] == moved[1]["y"]
    assert np.hypot(moved[1]["x"] - start[0], moved[1]["y"] - start[1]) == pytest.approx(1.0)  # max speed 1, dt 1

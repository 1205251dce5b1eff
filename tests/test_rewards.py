"""The paper's reward terms against hand-computed numbers (coefficients of RewardConfig())."""

import math

import numpy as np
import pytest

from meancrft_rl.world import RewardConfig, ScenarioConfig, UAVTask, UGVTask
from meancrft_rl.world import rewards

from conftest import scene, world_from

CFG = RewardConfig()  # T1 = 0.05, T2 = T3 = 1, sigma_V = sigma_O = 2, collision penalty 5, r_T = 0.1


def test_danger_penalty_fake_real_and_clear():
    dist = np.array([5.0, 4.0, 3.0, 2.0, 1.0])
    contact = np.array([False, False, False, True, True])
    got = rewards.danger_penalty(dist, contact, delta=2.0, sigma=2.0, coef=1.0, collision_penalty=5.0)
    # d >= delta + sigma: 0; fake: -(4 - 3) = -1; real: -(1 * 2 + 5) = -7.
    np.testing.assert_allclose(got, [0.0, 0.0, -1.0, -7.0, -7.0])


def test_target_distance_term_sums_closest_agent_distance_over_unreached():
    agents = np.array([[[0.0, 0.0], [10.0, 0.0]]])
    targets = np.array([[[3.0, 4.0], [10.0, 6.0], [100.0, 100.0]]])
    unreached = np.array([[True, True, False]])
    # closest distances 5 (agent 0) and 6 (agent 1); the reached target does not count.
    dist = np.linalg.norm(targets[:, None] - agents[:, :, None], axis=-1)
    np.testing.assert_allclose(rewards.target_distance_term(dist, unreached, 0.05), [[-0.55, -0.55]])


def test_vehicle_danger_term_pairs():
    pos = np.array([[0.0, 0.0], [3.0, 0.0], [10.0, 0.0]])
    dist = np.linalg.norm(pos[:, None] - pos[None], axis=-1)[None]
    contact = np.zeros((1, 3, 3), bool)
    got = rewards.vehicle_danger_term(dist, contact, np.ones((1, 3), bool), 2.0, CFG)
    np.testing.assert_allclose(got, [[-1.0, -1.0, 0.0]])
    # An inactive vehicle (a carried UAV) neither pays nor causes a penalty.
    got = rewards.vehicle_danger_term(dist, contact, np.array([[True, False, True]]), 2.0, CFG)
    np.testing.assert_allclose(got, [[0.0, 0.0, 0.0]])


def test_obstacle_danger_term_ignores_absent_discs():
    dist = np.array([[[np.inf, 5.0, 7.0]]])
    contact = np.zeros((1, 1, 3), bool)
    np.testing.assert_allclose(rewards.obstacle_danger_term(dist, contact, np.ones((1, 1), bool), 4.0, CFG), [[-1.0]])


def test_return_term_constant_then_distance_to_ugv():
    has_target = np.array([True, False, False])
    returning = np.array([False, True, False])
    landing = np.array([7.0, 10.0, np.inf])
    np.testing.assert_allclose(rewards.return_term(has_target, returning, landing, CFG), [-0.1, -0.5, 0.0])


def test_assigned_target_term_is_zero_without_target():
    np.testing.assert_allclose(
        rewards.assigned_target_term(np.array([4.0, 9.0]), np.array([True, False]), 0.05), [-0.2, 0.0])


def _ugv_task(state, **reward):
    task = UGVTask(ScenarioConfig(n_ugvs=state.n_ugvs, n_ground_targets=state.ground_pos.shape[1],
                                  n_obstacles=state.obstacle_pos.shape[1], n_terrain=state.terrain_pos.shape[1]),
                   RewardConfig(**reward), num_envs=1)
    task.world = world_from(state)
    return task


def test_ugv_fake_collision_scene():
    # Two UGVs 3.5 m apart (touching at 2 m, danger zone to 4 m), one target 10 m north of UGV 0.
    task = _ugv_task(scene(n_ugvs=2, ground=[[0, 10]], obstacles=[[30, 30]], ugv_pos=[[0, 0], [3.5, 0]]))
    out = task.step({"ugv": np.zeros((1, 2, 2))})
    # r1 = -0.05 * 10 = -0.5 for both; r2 = -(4 - 3.5) = -0.5 each; no movement, no progress.
    np.testing.assert_allclose(out.reward["ugv"], [[-1.0, -1.0]], atol=1e-6)
    assert out.info["collisions_ugv_ugv"][0] == 0


def test_ugv_real_collision_scene_counts_one_event_while_contact_lasts():
    task = _ugv_task(scene(n_ugvs=2, ground=[[0, 10]], obstacles=[[30, 30]], ugv_pos=[[0, 0], [2.5, 0]]))
    action = np.array([[[1.0, 0.0], [0.0, 0.0]]])
    out = task.step({"ugv": action})
    # UGV 0 proposes (1, 0): 1.5 m from UGV 1 < 2 m, a real collision; separation leaves them 2 m apart.
    np.testing.assert_allclose(task.state.ugv_pos[0], [[0.75, 0.0], [2.75, 0.0]])
    r1 = -0.05 * np.hypot(0.75, 10.0)
    progress = (10.0 - 3.0) - (np.hypot(0.75, 10.0) - 3.0)  # UGV 0 holds the target: gap 7 m before
    np.testing.assert_allclose(out.reward["ugv"], [[-7.0 + r1 + progress, -7.0 + r1]], atol=1e-5)
    assert out.info["collisions_ugv_ugv"][0] == 1
    out = task.step({"ugv": action})
    assert out.info["collisions_ugv_ugv"][0] == 1, "a lasting contact is one event"


def test_ugv_obstacle_push_out_and_event():
    task = _ugv_task(scene(n_ugvs=1, ground=[[0, 10]], obstacles=[[4.5, 0]], ugv_pos=[[0, 0]]))
    out = task.step({"ugv": np.array([[[1.0, 0.0]]])})
    # Proposed (1, 0) is 3.5 m from the obstacle centre (touch at 1 + 3 = 4): pushed back to (0.5, 0).
    np.testing.assert_allclose(task.state.ugv_pos[0, 0], [0.5, 0.0], atol=1e-12)
    assert out.info["collisions_ugv_obstacle"][0] == 1
    r1 = -0.05 * np.hypot(0.5, 10)
    progress = 7.0 - (np.hypot(0.5, 10) - 3.0)
    np.testing.assert_allclose(out.reward["ugv"], [[-7.0 + r1 + progress]], atol=1e-5)


def test_ugv_reaching_the_last_target_terminates_with_success():
    task = _ugv_task(scene(n_ugvs=1, ground=[[3.5, 0]], obstacles=[[30, 30]], ugv_pos=[[0, 0]]))
    out = task.step({"ugv": np.array([[[1.0, 0.0]]])})
    # Touching at 1 + 2 = 3 m: reached at 2.5 m; r1 = 0 afterwards; progress 0.5 m of gap.
    np.testing.assert_allclose(out.reward["ugv"], [[0.5]], atol=1e-6)
    assert out.terminated[0] and out.info["success"][0] and out.info["targets_reached"][0] == 1


def test_paper_preset_has_no_progress_term():
    task = _ugv_task(scene(n_ugvs=1, ground=[[3.5, 0]], obstacles=[[30, 30]], ugv_pos=[[0, 0]]), progress_coef=0.0)
    out = task.step({"ugv": np.array([[[1.0, 0.0]]])})
    np.testing.assert_allclose(out.reward["ugv"], [[0.0]], atol=1e-6)


def test_progress_around_obstacles_pays_for_going_around_one_in_the_way():
    # Obstacle (radius 3) halfway to a target 20 m north; grown by the UGV radius and the danger
    # width 2 it is a disc of radius 6 centred 10 m away. The UGV steps 1 m east, sideways.
    state = lambda: scene(n_ugvs=1, ground=[[0, 20]], obstacles=[[0, 10]], ugv_pos=[[0, 0]])
    east = {"ugv": np.array([[[1.0, 0.0]]])}
    r = 6.0

    def around(x):  # from (x, 0) to (0, 20) past the disc: two tangents and the arc between them
        d_start, d_end = math.hypot(x, 10.0), 10.0
        between = math.acos(-10.0 / d_start)  # angle at the centre between (x, -10) and (0, 10)
        arc = between - math.acos(r / d_start) - math.acos(r / d_end)
        return math.sqrt(d_start**2 - r**2) + math.sqrt(d_end**2 - r**2) + r * arc

    r1 = -0.05 * math.hypot(1.0, 20.0)
    straight = _ugv_task(state())
    np.testing.assert_allclose(straight.step(east).reward["ugv"], [[r1 + 20.0 - math.hypot(1.0, 20.0)]], atol=1e-5)
    detour = _ugv_task(state(), progress_around_obstacles=True)
    progress = around(0.0) - around(1.0)
    assert progress > 0.3  # sideways is progress around the obstacle, not a loss of 0.025 m
    np.testing.assert_allclose(detour.step(east).reward["ugv"], [[r1 + progress]], atol=1e-5)


def test_progress_around_obstacles_must_be_a_bool():
    with pytest.raises(ValueError, match="progress_around_obstacles"):
        RewardConfig(progress_around_obstacles=1.5).validate()


def _uav_task(state):
    task = UAVTask(ScenarioConfig(n_ugvs=state.n_ugvs, n_uavs=state.n_uavs, n_ground_targets=0,
                                  n_aerial_targets=state.aerial_pos.shape[1], n_obstacles=state.obstacle_pos.shape[1],
                                  n_terrain=0), RewardConfig(), num_envs=1)
    task.world = world_from(state)
    task.routes[:] = state.ugv_pos[:, None]  # UGVs stand still
    return task


def test_uav_reaches_target_returns_and_lands():
    task = _uav_task(scene(n_ugvs=1, n_uavs=1, aerial=[[5.5, 0]], obstacles=[[-30, -30]], ugv_pos=[[0, 0]]))
    assert task.state.uav_target[0, 0] == 0
    out = task.step({"uav": np.array([[[1.0, 0.0]]])})
    # Take-off onto the pad at (2, 0) (pad radius = landing distance 2), then to (3, 0):
    # 2.5 m from the target (touch 3): reached. Returning now: r4 = 0, r7 = -0.05 * 3 = -0.15,
    # progress = target gap 0.5 -> 0.
    np.testing.assert_allclose(task.state.uav_pos[0, 0], [3.0, 0.0])
    assert task.state.uav_returning[0, 0] and task.state.uav_target[0, 0] == -1
    np.testing.assert_allclose(out.reward["uav"], [[-0.15 + 0.5]], atol=1e-6)
    assert task.state.uav_battery[0, 0] == 49.0
    assert not out.terminated[0]
    out = task.step({"uav": np.array([[[-1.0, 0.0]]])})
    # Back at (2, 0): within landing distance, lands; progress = landing gap 1 -> 0; r7 = 0 once carried.
    np.testing.assert_allclose(out.reward["uav"], [[1.0]], atol=1e-6)
    assert out.terminated[0] and out.info["success"][0] and out.info["uavs_landed"][0] == 1
    assert task.state.uav_battery[0, 0] == 50.0, "a carried UAV recharges to full"


def test_uav_lost_when_battery_empties_in_the_air():
    task = _uav_task(scene(n_ugvs=1, n_uavs=1, aerial=[[40, 0]], obstacles=[[-30, -30]], ugv_pos=[[0, 0]], battery=2.0))
    task.step({"uav": np.array([[[1.0, 0.0]]])})
    assert task.state.uav_status[0, 0] == 1  # flying, 1 m left
    out = task.step({"uav": np.array([[[1.0, 0.0]]])})
    assert task.state.uav_status[0, 0] == 2 and out.info["uavs_lost"][0] == 1
    assert out.reward["uav"][0, 0] < -CFG.lost_penalty + 1.0
    assert out.terminated[0], "every UAV lost: nothing left to do"

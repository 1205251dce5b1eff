"""The paper's reward terms against hand-computed numbers (coefficients of RewardConfig())."""

import math

import numpy as np
import pytest

from meancrft_rl.world import FLYING, LOST, NO_TEAM, RewardConfig, ScenarioConfig, UAVTask, UGVTask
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


def _uav_task(state, **reward):
    task = UAVTask(ScenarioConfig(n_ugvs=state.n_ugvs, n_uavs=state.n_uavs, n_ground_targets=0,
                                  n_aerial_targets=state.aerial_pos.shape[1], n_obstacles=state.obstacle_pos.shape[1],
                                  n_terrain=0), RewardConfig(**reward), num_envs=1)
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


def test_progress_around_obstacles_pays_a_returning_uav_for_going_around_one_in_the_way():
    # The UGV at (0, 0), a UAV 20 m north of it on its way back (its target reached), an obstacle
    # halfway: grown by the UAV radius and the danger width 2, a disc of radius 6 centred 10 m away
    # (the UGV test's geometry above, upside down). The UAV hovers a step (it starts returning),
    # then steps 1 m east, sideways.
    r = 6.0

    def around(x):  # from (x, 20) to (0, 0) past the disc
        d_start, d_end = math.hypot(x, 10.0), 10.0
        arc = math.acos(-10.0 / d_start) - math.acos(r / d_start) - math.acos(r / d_end)
        return math.sqrt(d_start**2 - r**2) + math.sqrt(d_end**2 - r**2) + r * arc

    def east_reward(**reward):
        state = scene(n_ugvs=1, n_uavs=1, aerial=[[30, 30]], obstacles=[[0, 10]], ugv_pos=[[0, 0]])
        task = _uav_task(state, **reward)
        s = task.state
        s.uav_status[:], s.uav_carrier[:], s.uav_pos[0, 0] = FLYING, -1, [0.0, 20.0]
        s.aerial_reached[:], s.uav_target[:] = True, -1
        task.world.refresh()
        task.step({"uav": np.zeros((1, 1, 2))})
        assert s.uav_returning[0, 0]
        return task.step({"uav": np.array([[[1.0, 0.0]]])}).reward["uav"]

    r6 = -0.05 * math.hypot(1.0, 20.0)  # minus T1 times the straight distance to the UGV
    np.testing.assert_allclose(east_reward(), [[r6 + 20.0 - math.hypot(1.0, 20.0)]], atol=1e-5)
    progress = around(0.0) - around(1.0)  # the landing gap is the way around less the landing distance
    assert progress > 0.3
    np.testing.assert_allclose(east_reward(progress_around_obstacles=True), [[r6 + progress]], atol=1e-5)


def test_uav_lost_when_battery_empties_in_the_air():
    task = _uav_task(scene(n_ugvs=1, n_uavs=1, aerial=[[40, 0]], obstacles=[[-30, -30]], ugv_pos=[[0, 0]], battery=2.0))
    task.step({"uav": np.array([[[1.0, 0.0]]])})
    assert task.state.uav_status[0, 0] == 1  # flying, 1 m left
    out = task.step({"uav": np.array([[[1.0, 0.0]]])})
    assert task.state.uav_status[0, 0] == 2 and out.info["uavs_lost"][0] == 1
    assert out.reward["uav"][0, 0] < -CFG.lost_penalty + 1.0
    assert out.terminated[0], "every UAV lost: nothing left to do"


# -- r4: "assigned" (the default) and "closest" (the paper's) ---------------------------------------------------

def _two_uav_world(**reward):
    """UAV 0 at (0, 0), UAV 1 at (20, 0), both flying; targets 0 at (3, 4) and 1 at (0, -6), both
    closest to UAV 0 (5 and 6 m), assigned by hand to UAV 0 and UAV 1 (hypot(20, 6) m away)."""
    world = world_from(scene(n_ugvs=1, n_uavs=2, aerial=[[3, 4], [0, -6]], obstacles=[[-40, -40]], ugv_pos=[[0, 30]]))
    s = world.state
    s.uav_status[:] = FLYING
    s.uav_pos[0] = [[0.0, 0.0], [20.0, 0.0]]
    s.uav_target[0] = [0, 1]
    world.refresh()
    return world


def test_r4_closest_differs_from_assigned_on_a_two_uav_layout():
    world = _two_uav_world()
    assigned = rewards.uav_target_term(world, RewardConfig())
    np.testing.assert_allclose(assigned, [[-0.05 * 5.0, -0.05 * math.hypot(20.0, 6.0)]], rtol=1e-6)
    closest = rewards.uav_target_term(world, RewardConfig(uav_target_term="closest"))
    np.testing.assert_allclose(closest, [[-0.05 * 11.0, -0.05 * 11.0]], rtol=1e-6)  # 5 + 6, both from UAV 0, shared


def test_r4_closest_is_zero_for_a_uav_that_reached_its_target_and_ignores_returning_and_lost_uavs():
    world = _two_uav_world()
    s = world.state
    s.aerial_reached[0, 0] = True  # UAV 0 reached target 0 and flies back
    s.uav_target[0, 0] = -1
    s.uav_returning[0, 0] = True
    closest = rewards.uav_target_term(world, RewardConfig(uav_target_term="closest"))
    # UAV 0: zero. UAV 1: target 1 only, and UAV 0 (returning, 6 m from it) no longer counts.
    np.testing.assert_allclose(closest, [[0.0, -0.05 * math.hypot(20.0, 6.0)]], rtol=1e-6)
    s.uav_returning[0, 0] = False
    s.uav_status[0, 0] = LOST  # a lost UAV near a target does not make that target count as covered
    np.testing.assert_allclose(rewards.uav_target_term(world, RewardConfig(uav_target_term="closest")), closest, rtol=1e-6)
    s.uav_status[0, 0] = FLYING
    s.uav_pos[0, 0] = [0.0, -4.0]  # seeking again (no target of its own): covers target 1 for UAV 1
    world.refresh()
    np.testing.assert_allclose(rewards.uav_target_term(world, RewardConfig(uav_target_term="closest")), [[0.0, -0.1]], rtol=1e-6)


def test_r4_closest_counts_only_the_targets_and_uavs_of_a_team():
    world = _two_uav_world()
    s = world.state
    s.aerial_team[0] = [0, 1]
    s.uav_team[0] = [0, 1]
    closest = rewards.uav_target_term(world, RewardConfig(uav_target_term="closest"))
    # Team 0: target 0 from UAV 0 (5 m). Team 1: target 1 from UAV 1, UAV 0 being of the other team.
    np.testing.assert_allclose(closest, [[-0.05 * 5.0, -0.05 * math.hypot(20.0, 6.0)]], rtol=1e-6)
    s.aerial_team[0, 1] = NO_TEAM  # a target in no team's zone counts for nobody
    np.testing.assert_allclose(rewards.uav_target_term(world, RewardConfig(uav_target_term="closest")), [[-0.25, 0.0]], rtol=1e-6)


def test_closest_target_term_without_agents_or_targets_is_zero():
    got = rewards.closest_target_term(np.zeros((2, 3, 0)), np.zeros((2, 0), bool), np.zeros((2, 0), int),
                                      np.ones((2, 3), bool), np.zeros((2, 3), int), np.ones((2, 3), bool), 0.05)
    np.testing.assert_array_equal(got, np.zeros((2, 3)))


def test_uav_reward_uses_the_chosen_r4():
    # Take-off onto the pad at (2, 0), then to (3, 0); targets 20 m and 30 m east of the UGV.
    state = scene(n_ugvs=1, n_uavs=1, aerial=[[20, 0], [0, 30]], obstacles=[[-30, -30]], ugv_pos=[[0, 0]])
    got = {}
    for term in ("assigned", "closest"):
        task = UAVTask(ScenarioConfig(n_ugvs=1, n_uavs=1, n_ground_targets=0, n_aerial_targets=2, n_obstacles=1, n_terrain=0),
                       RewardConfig.paper(uav_target_term=term), num_envs=1)
        task.world = world_from(state)
        task.routes[:] = state.ugv_pos[:, None]
        assert task.state.uav_target[0, 0] == 0
        got[term] = task.step({"uav": np.array([[[1.0, 0.0]]])}).reward["uav"][0, 0]
    r7 = -0.1
    np.testing.assert_allclose(got["assigned"], -0.05 * 17.0 + r7, atol=1e-6)
    np.testing.assert_allclose(got["closest"], -0.05 * (17.0 + math.hypot(3.0, 30.0)) + r7, atol=1e-6)


def test_paper_preset_keeps_only_the_papers_terms():
    paper = RewardConfig.paper()
    assert (paper.progress_coef, paper.lost_penalty, paper.collision_penalty, paper.uav_target_term) == (0.0, 0.0, 0.0, "closest")
    default = RewardConfig()
    for name in ("distance_coef", "vehicle_danger_coef", "vehicle_danger_width", "obstacle_danger_coef",
                 "obstacle_danger_width", "unreached_penalty", "progress_around_obstacles"):
        assert getattr(paper, name) == getattr(default, name)
    # A real collision pays the maximum danger penalty coef * sigma and nothing more.
    dist = np.array([[[0.0, 1.5], [1.5, 0.0]]])
    contact = np.array([[[False, True], [True, False]]])
    np.testing.assert_allclose(rewards.vehicle_danger_term(dist, contact, np.ones((1, 2), bool), 2.0, paper), [[-2.0, -2.0]])
    changed = RewardConfig.paper(progress_coef=0.5, uav_target_term="assigned")
    assert (changed.progress_coef, changed.uav_target_term, changed.lost_penalty) == (0.5, "assigned", 0.0)
    with pytest.raises(TypeError):
        RewardConfig.paper(no_such_field=1.0)


@pytest.mark.parametrize("value", ["nearest", "", None, 1.0])
def test_uav_target_term_must_be_a_known_form(value):
    with pytest.raises(ValueError, match=r"RewardConfig.uav_target_term must be one of \['assigned', 'closest'\]"):
        RewardConfig(uav_target_term=value)
    with pytest.raises(ValueError, match="uav_target_term"):
        RewardConfig.paper(uav_target_term=value)

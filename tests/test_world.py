"""World rules: invariants under random play (hypothesis), determinism, and hand-built scenes."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from meancrft_rl.world import CARRIED, FLYING, LOST, PhysicsConfig, RewardConfig, ScenarioConfig, UAVTask, UGVTask
from meancrft_rl.world.geometry import pairwise
from meancrft_rl.world.state import count_per_ugv

from conftest import scene, world_from

P = PhysicsConfig()


def _check_invariants(task, prev_collisions, prev_reached):
    s, p = task.state, task.physics
    for name in ("ugv_pos", "uav_pos", "uav_battery", "ugv_vel", "uav_vel"):
        assert np.isfinite(getattr(s, name)).all(), name
    half = task.scenario.zone_radius
    assert (np.abs(s.ugv_pos) <= half - p.ugv_radius + 1e-9).all()
    # No vehicle ends a step inside an obstacle; no UGV inside rough terrain.
    _, d = pairwise(s.ugv_pos, s.obstacle_pos)
    assert (np.where(s.obstacle_valid[:, None], d, np.inf) >= p.ugv_radius + p.obstacle_radius - 1e-6).all()
    _, d = pairwise(s.ugv_pos, s.terrain_pos)
    assert (np.where(s.terrain_valid[:, None], d, np.inf) >= p.ugv_radius + p.terrain_radius - 1e-6).all()
    _, d = pairwise(s.uav_pos, s.obstacle_pos)
    flying = s.uav_status == FLYING
    assert (np.where(flying[..., None] & s.obstacle_valid[:, None], d, np.inf) >= p.uav_radius + p.obstacle_radius - 1e-6).all()
    assert ((s.uav_battery >= 0) & (s.uav_battery <= p.uav_battery)).all()
    carried = s.uav_status == CARRIED
    ride = np.take_along_axis(s.ugv_pos, np.maximum(s.uav_carrier, 0)[..., None], axis=1)
    np.testing.assert_allclose(np.where(carried[..., None], s.uav_pos - ride, 0.0), 0.0)
    assert (s.ugv_load <= p.ugv_capacity).all()
    assert (s.collisions >= prev_collisions).all(), "collision counts never decrease within an episode"
    assert (s.ground_reached >= prev_reached).all(), "a reached target stays reached"
    # Assignments are distinct targets per env.
    for target in (s.ugv_target, s.uav_target):
        for row in target:
            held = row[row >= 0]
            assert len(held) == len(set(held))


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n_ugvs=st.integers(1, 4), n_obstacles=st.integers(0, 6))
def test_invariants_hold_under_random_actions_ugv(seed, n_ugvs, n_obstacles):
    task = UGVTask(ScenarioConfig(n_ugvs=n_ugvs, n_ground_targets=(1, 5), n_obstacles=n_obstacles, n_terrain=(0, 3)),
                   RewardConfig(), num_envs=8, max_steps=30, seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(30):
        prev_c, prev_r = task.state.collisions.copy(), task.state.ground_reached.copy()
        out = task.step({"ugv": rng.uniform(-1, 1, (8, n_ugvs, 2)) * 3})  # also beyond [-1, 1]: clipped
        assert np.isfinite(out.reward["ugv"]).all()
        _check_invariants(task, prev_c, prev_r)


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n_uavs=st.integers(2, 8))
def test_invariants_hold_under_random_actions_uav(seed, n_uavs):
    task = UAVTask(ScenarioConfig(n_ugvs=2, n_uavs=n_uavs, n_ground_targets=0, n_aerial_targets=(1, 6), n_obstacles=(1, 4)),
                   RewardConfig(), num_envs=8, max_steps=60, seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(60):
        prev_c, prev_r = task.state.collisions.copy(), task.state.ground_reached.copy()
        out = task.step({"uav": rng.uniform(-1, 1, (8, n_uavs, 2))})
        assert np.isfinite(out.reward["uav"]).all()
        _check_invariants(task, prev_c, prev_r)


def _play(task, steps, seed):
    rng = np.random.default_rng(seed)
    group = task.groups[0]
    n = task.n_agents(group)
    trace = []
    for _ in range(steps):
        out = task.step({group: rng.uniform(-1, 1, (task.num_envs, n, 2))})
        ended = out.terminated | out.truncated
        trace.append((out.observation[group].copy(), out.reward[group].copy(), ended.copy()))
        if ended.any():
            task.reset(ended)
    return trace


@pytest.mark.parametrize("make", [
    lambda seed: UGVTask(ScenarioConfig(n_ugvs=3, n_ground_targets=(1, 4)), RewardConfig(), num_envs=16, max_steps=25, seed=seed),
    lambda seed: UAVTask(ScenarioConfig(n_ugvs=2, n_uavs=4, n_ground_targets=0, n_aerial_targets=(2, 4)), RewardConfig(),
                         num_envs=16, max_steps=25, seed=seed),
])
def test_same_seed_same_trajectory_over_many_steps_and_partial_resets(make):
    a, b, c = _play(make(3), 150, 0), _play(make(3), 150, 0), _play(make(4), 150, 0)
    for (oa, ra, da), (ob, rb, db) in zip(a, b):
        np.testing.assert_array_equal(oa, ob)
        np.testing.assert_array_equal(ra, rb)
        np.testing.assert_array_equal(da, db)
    assert any(not np.array_equal(x[0], y[0]) for x, y in zip(a, c)), "another seed gives other episodes"
    assert any(d.any() for _, _, d in a), "episodes ended and were reset during the run"


def test_partial_reset_leaves_other_envs_untouched():
    task = UGVTask(ScenarioConfig(n_ugvs=2), RewardConfig(), num_envs=4, seed=0)
    task.step({"ugv": np.ones((4, 2, 2))})
    before = task.state.copy()
    rows = np.array([True, False, True, False])
    task.reset(rows)
    np.testing.assert_array_equal(task.state.ugv_pos[~rows], before.ugv_pos[~rows])
    np.testing.assert_array_equal(task.state.steps, [0, 1, 0, 1])
    assert not np.array_equal(task.state.ground_pos[rows], before.ground_pos[rows])


def test_nan_action_is_rejected_and_never_enters_the_state():
    task = UGVTask(ScenarioConfig(n_ugvs=2), RewardConfig(), num_envs=2, seed=0)
    before = task.state.copy()
    bad = np.zeros((2, 2, 2))
    bad[1, 0, 1] = np.nan
    with pytest.raises(ValueError, match="NaN or infinite"):
        task.step({"ugv": bad})
    bad[1, 0, 1] = np.inf
    with pytest.raises(ValueError, match="NaN or infinite"):
        task.step({"ugv": bad})
    np.testing.assert_array_equal(task.state.ugv_pos, before.ugv_pos)
    assert task.state.steps.tolist() == [0, 0]


def test_wrong_action_shape_is_rejected():
    task = UGVTask(ScenarioConfig(n_ugvs=2), RewardConfig(), num_envs=2, seed=0)
    with pytest.raises(ValueError, match=r"ugv action must have shape \(2, 2, 2\)"):
        task.step({"ugv": np.zeros((2, 3, 2))})
    with pytest.raises(ValueError, match="unknown group"):
        task.step({"uav": np.zeros((2, 3, 2))})


def test_diagonal_moves_are_not_faster():
    world = world_from(scene(n_ugvs=1, ugv_pos=[[0, 0]]))
    world.step(np.array([[[1.0, 1.0]]]))
    np.testing.assert_allclose(np.linalg.norm(world.state.ugv_pos[0, 0]), 1.0)


def test_walls_stop_vehicles():
    world = world_from(scene(n_ugvs=1, ugv_pos=[[48.5, 0]]), half_size=50.0)
    world.step(np.array([[[1.0, 0.0]]]))
    np.testing.assert_allclose(world.state.ugv_pos[0, 0], [49.0, 0.0])


def test_uavs_fly_over_rough_terrain_but_ugvs_do_not():
    s = scene(n_ugvs=1, n_uavs=1, aerial=[[20, 0]], terrain=[[4.5, 0]], ugv_pos=[[-10, 0]])
    s.uav_status[0, 0] = FLYING
    s.uav_pos[0, 0] = [0.5, 0]
    s.ugv_pos[0, 0] = [0.0, 0]
    world = world_from(s)
    world.step(np.array([[[1.0, 0.0]]]), np.array([[[1.0, 0.0]]]))
    np.testing.assert_allclose(world.state.ugv_pos[0, 0], [0.5, 0.0])  # pushed back onto the patch's edge
    np.testing.assert_allclose(world.state.uav_pos[0, 0], [1.5, 0.0])  # flew on
    assert world.state.collisions[0].tolist() == [0, 0, 1, 0, 0]


def test_ground_targets_need_ugvs_and_aerial_targets_need_uavs():
    s = scene(n_ugvs=1, n_uavs=1, ground=[[0, 2.5]], aerial=[[0, -2.5]], ugv_pos=[[0, 0]])
    s.uav_status[0, 0] = FLYING
    s.uav_pos[0, 0] = [0, 2.0]  # a UAV on the ground target
    s.ugv_pos[0, 0] = [0, -2.0]  # a UGV on the aerial target
    world = world_from(s)
    world.step()
    assert not world.state.ground_reached.any() and not world.state.aerial_reached.any()


def test_critical_battery_makes_a_uav_drop_its_target_and_return():
    s = scene(n_ugvs=1, n_uavs=1, aerial=[[30, 0]], ugv_pos=[[0, 0]], battery=50.0)
    world = world_from(s)
    world.state.uav_status[0, 0] = FLYING
    world.state.uav_pos[0, 0] = [10.0, 0.0]
    world.state.uav_battery[0, 0] = 14.0  # 10 m from its UGV: 14 - 1 < 10 - 2 + 5 after the next step
    world.reassign(np.ones(1, bool))
    assert world.state.uav_target[0, 0] == 0
    world.step(None, np.array([[[1.0, 0.0]]]))
    assert world.state.uav_returning[0, 0]
    assert world.state.uav_target[0, 0] == -1, "the target is released for others"


def test_landing_pause_and_capacity():
    physics = PhysicsConfig(ugv_capacity=1)
    s = scene(n_ugvs=1, n_uavs=2, ugv_pos=[[0, 0]])
    s.uav_carrier[0] = [0, -1]
    s.uav_status[0] = [CARRIED, FLYING]
    s.uav_pos[0, 1] = [10.0, 0.0]
    s.uav_returning[0, 1] = True
    s.uav_deployable[0, 0] = False  # UAV 0 stays aboard
    world = world_from(s, physics)
    world.step(np.array([[[1.0, 0.0]]]), np.zeros((1, 2, 2)))
    # The UGV is full (capacity 1): no landing spot, so it does not wait either.
    assert not world.state.ugv_paused[0, 0]
    assert world.state.uav_status[0, 1] == FLYING
    world.state.uav_status[0, 0] = LOST  # the carried one is gone: room again
    world.state.uav_carrier[0, 0] = -1
    world.step(np.array([[[1.0, 0.0]]]), np.zeros((1, 2, 2)))
    assert world.state.ugv_paused[0, 0], "a UGV waits while a UAV returns to land on it"
    x = world.state.ugv_pos[0, 0, 0]
    world.step(np.array([[[1.0, 0.0]]]), np.zeros((1, 2, 2)))
    assert world.state.ugv_pos[0, 0, 0] == x, "paused: zero velocity"
    for _ in range(10):
        world.step(np.array([[[1.0, 0.0]]]), np.array([[[0.0, 0.0], [-1.0, 0.0]]]))
    assert world.state.uav_status[0, 1] == CARRIED and not world.state.ugv_paused[0, 0]
    world.step(np.array([[[1.0, 0.0]]]), np.zeros((1, 2, 2)))
    assert world.state.ugv_pos[0, 0, 0] > x, "resumes after the landing"


def test_assignment_is_the_minimum_total_distance_and_follows_reached_targets():
    # Distances: UGV 0 -> targets 0, 1: 6, 8 m; UGV 1 -> 4, 18 m. Nearest-first for UGV 0 would
    # cost 6 + 18 = 24 m; the optimum crosses over: 8 + 4 = 12 m.
    s = scene(n_ugvs=2, ground=[[6, 0], [-8, 0], [30, 30]], ugv_pos=[[0, 0], [10, 0]])
    world = world_from(s)
    assert world.state.ugv_target[0].tolist() == [1, 0]
    world.state.ugv_pos[0, 1] = [6.0, 2.5]  # touching target 0 (touch at 3 m)
    world.step()
    assert world.state.ground_reached[0].tolist() == [True, False, False]
    # Reassigned over the free targets 1 and 2: 8 + 36.2 m beats 42.4 + 14.2 m.
    assert world.state.ugv_target[0].tolist() == [1, 2]


def test_uavs_landing_together_do_not_collide_but_flying_ones_do():
    s = scene(n_ugvs=1, n_uavs=3, ugv_pos=[[0, 0]])
    s.uav_status[0] = FLYING
    s.uav_carrier[0] = -1
    s.uav_pos[0] = [[2.5, 0.5], [2.5, -1.0], [20.0, 0.0]]
    s.uav_returning[0] = True
    world = world_from(s)
    world.step(None, np.array([[[-1.0, 0.0], [-1.0, 0.0], [0.0, 0.0]]]))
    # Both end 1.5 m apart (< 2 m) within landing distance: they land on their pads, no event.
    assert world.state.uav_status[0].tolist() == [CARRIED, CARRIED, FLYING]
    assert world.state.collisions[0].tolist() == [0, 0, 0, 0, 0]
    s = scene(n_ugvs=1, n_uavs=2, ugv_pos=[[0, 0]])
    s.uav_status[0] = FLYING
    s.uav_carrier[0] = -1
    s.uav_pos[0] = [[20.0, 0.5], [20.0, -1.0]]
    world = world_from(s)
    world.step(None, np.zeros((1, 2, 2)))
    assert world.state.collisions[0].tolist() == [0, 0, 0, 1, 0], "two flying UAVs 1.5 m apart collide"


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n_ugvs=st.integers(1, 3), uavs_per_ugv=st.integers(1, 4),
       n_targets=st.integers(1, 10), use_demos=st.booleans())
def test_uav_targets_start_within_the_battery_round_trip(seed, n_ugvs, uavs_per_ugv, n_targets, use_demos):
    n_uavs = n_ugvs * uavs_per_ugv
    scenario = ScenarioConfig(n_ugvs=n_ugvs, n_uavs=n_uavs, n_ground_targets=0, n_aerial_targets=n_targets, n_obstacles=2)
    rng = np.random.default_rng(seed)
    demos = rng.uniform(-20, 20, size=(3, 4, n_ugvs, 2)) if use_demos else None
    task = UAVTask(scenario, RewardConfig(), num_envs=16, seed=seed, ugv_demos=demos)
    s, p = task.state, task.physics
    assert task.target_reach == task.world.launch_reach == 0.5 * (50 - 5 - 2) - 2
    # Target j belongs to UAV j mod n_uavs: within reach of its take-off point, or, when some
    # UAV flies again (more targets than UAVs), of the end of its UGV's route.
    carrier = np.arange(n_targets) % n_uavs % n_ugvs
    launch = (task.routes[:, -1] if n_targets > n_uavs else s.ugv_pos)[:, carrier]
    gap = np.linalg.norm(s.aerial_pos - launch, axis=-1) - p.uav_radius - p.target_radius
    inside = np.linalg.norm(s.aerial_pos, axis=-1) <= scenario.zone_radius - p.target_radius + 1e-9
    assert inside.all()
    assert (gap[s.aerial_valid] <= task.target_reach + 1e-9).all()


def test_infinite_target_reach_draws_targets_anywhere_in_the_zone():
    scenario = ScenarioConfig(n_ugvs=2, n_uavs=4, n_ground_targets=0, n_aerial_targets=4, n_obstacles=0)
    wide = UAVTask(scenario, RewardConfig(), num_envs=400, seed=0, target_reach=np.inf)
    s, p = wide.state, wide.physics
    gap = np.linalg.norm(s.aerial_pos - s.uav_pos, axis=-1) - p.uav_radius - p.target_radius
    assert gap.max() > wide.world.launch_reach + 5  # beyond what the battery brings back
    with pytest.raises(ValueError, match="target_reach must be > 0"):
        UAVTask(scenario, RewardConfig(), target_reach=-1.0)


def test_given_ugv_routes_are_checked():
    from meancrft_rl.world.scenario import generate

    scenario = ScenarioConfig(n_ugvs=2, n_uavs=2, n_ground_targets=0, n_aerial_targets=2)
    with pytest.raises(ValueError, match=r"ugv_route must have shape \(4, steps, 2, 2\), got \(4, 5, 3, 2\)"):
        generate(scenario, np.random.default_rng(0), 4, ugv_route=np.zeros((4, 5, 3, 2)))
    with pytest.raises(ValueError, match="not both"):
        generate(scenario, np.random.default_rng(0), 4, ugv_route=np.zeros((4, 5, 2, 2)), ugv_end=np.zeros((4, 2, 2)))


def test_count_per_ugv_counts_the_selected_uavs_of_each_ugv():
    which = np.array([[True, True, False, True], [True, False, True, True]])
    ugv = np.array([[0, 1, 1, 1], [-1, 0, 2, 2]])  # -1: no UGV
    np.testing.assert_array_equal(count_per_ugv(which, ugv, 3), [[1, 2, 0], [0, 0, 2]])


@pytest.mark.parametrize("around, battery, returns", [(False, 25.0, False), (True, 25.0, True), (True, 26.0, False)])
def test_the_return_rule_can_measure_the_way_home_around_the_obstacles(around, battery, returns):
    # UGV at 0, UAV at 20 m flying on toward its target at 30 m, an obstacle halfway.
    s = scene(n_ugvs=1, n_uavs=1, aerial=[[30, 0]], obstacles=[[10, 0]], ugv_pos=[[0, 0]])
    world = world_from(s, PhysicsConfig(return_around_obstacles=around))
    world.state.uav_status[0, 0] = FLYING
    world.state.uav_pos[0, 0] = [20.0, 0.0]
    world.state.uav_battery[0, 0] = battery + 1.0
    world.reassign(np.ones(1, bool))
    world.step(None, np.array([[[1.0, 0.0]]]))
    # At 21 m with `battery` left. Straight: returns below 21 - 2 + 5 = 24. Around the 4 m disc
    # (obstacle 3 m + UAV 1 m) at 10 m: tangents sqrt(11^2 - 16) + sqrt(10^2 - 16) = 19.412, arc
    # 4 (pi - acos(4/11) - acos(4/10)) = 3.135, so it returns below 22.547 - 2 + 5 = 25.547.
    assert world.state.uav_battery[0, 0] == battery
    assert world.state.uav_returning[0, 0] == returns


def test_the_return_rule_switch_must_be_a_bool():
    with pytest.raises(ValueError, match="PhysicsConfig.return_around_obstacles must be True or False, got 'no'"):
        PhysicsConfig(return_around_obstacles="no")

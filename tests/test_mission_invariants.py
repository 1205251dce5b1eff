"""The mission orchestrator's invariants under scripted control (hypothesis), and what the
vehicles observe inside a mission: the same observations as in training."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from meancrft_rl.mission import METHODS, MissionConfig, MissionTask
from meancrft_rl.mission.config import method as resolve_method
from meancrft_rl.mission.evaluate import make_controllers
from meancrft_rl.mission.orchestrator import CLEAR, NO_ZONE, STALL_STEPS, TAKEN
from meancrft_rl.mission.scenario import MissionScenarioConfig
from meancrft_rl.world import CARRIED, FLYING, LOST

from conftest import BEFORE_TAKEOVER, SEVERAL_ZONES, several_zone_task


# ------------------------------------------------------------------ orchestrator invariants
def _check_orchestrator(task):
    s, o = task.state, task.orchestrator
    for b in range(s.batch_size):
        for i, t in enumerate(s.ugv_target[b]):
            if t >= 0:
                assert o.ground_zone[b, t] == o.ugv_zone[b, i], f"env {b}: UGV {i} holds target {t} of another zone"
                assert not s.ground_reached[b, t]
        for a, t in enumerate(s.uav_target[b]):
            if t >= 0:
                assert o.aerial_zone[b, t] == o.group_zone[b, o.uav_group[b, a]], f"env {b}: UAV {a} outside its zone"
                assert s.uav_status[b, a] != LOST and not s.uav_returning[b, a]
        held = o.group_zone[b][o.group_zone[b] != NO_ZONE]
        assert len(set(held.tolist())) == len(held), f"env {b}: two groups hold one zone {o.group_zone[b]}"
        assert (o.zone_status[b, held] == TAKEN).all()
        taken = np.flatnonzero(o.zone_status[b] == TAKEN)
        assert set(taken.tolist()) == set(held.tolist()), "a taken zone is held by some group"
        for z in np.flatnonzero(o.zone_status[b, :o.zone_count[b]] == CLEAR):
            assert not (s.ground_valid[b] & ~s.ground_reached[b] & (o.ground_zone[b] == z)).any()
            assert not (s.aerial_valid[b] & ~s.aerial_reached[b] & (o.aerial_zone[b] == z)).any()


INVARIANT_WORLD = MissionScenarioConfig(world_size=160.0, n_ugvs=3, n_uavs=5, n_targets=(3, 6), n_clusters=(1, 3),
                                        cluster_radius=8.0, obstacles_per_cluster=(0, 1), terrain_per_cluster=(0, 1))


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), k=st.sampled_from([1, 2, None]), name=st.sampled_from(sorted(METHODS)))
def test_orchestrator_invariants_under_scripted_control(seed, k, name):
    task = MissionTask(MissionConfig(INVARIANT_WORLD, zone_radius=12.0, coalitions_per_zone=k, max_steps=200), name,
                       num_envs=4, seed=seed)
    controllers = make_controllers("scripted", task)
    observation = task.observe()
    _check_orchestrator(task)
    clear_before = task.orchestrator.zones_clear.copy()
    for _ in range(80):
        step = task.step({g: controllers[g](observation[g]) for g in task.groups})
        observation = step.observation
        _check_orchestrator(task)
        assert (task.orchestrator.zones_clear >= clear_before).all(), "a clear zone stays clear"
        clear_before = task.orchestrator.zones_clear.copy()


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), k=st.sampled_from([1, None]))
def test_orchestrator_invariants_hold_while_stalled_groups_hand_over_their_zones(seed, k):
    # UGVs that never move stall every STALL_STEPS steps: zones keep changing hands.
    method = resolve_method("meancrft_plus")
    task = MissionTask(MissionConfig(INVARIANT_WORLD, zone_radius=12.0, coalitions_per_zone=k, max_steps=400), method,
                       num_envs=4, seed=seed)
    uav = make_controllers("scripted", task)["uav"]
    observation, o = task.observe(), task.orchestrator
    handed_or_put_back = 0
    for _ in range(3 * STALL_STEPS + 10):
        rank, held = o.zone_rank.copy(), o.group_zone.copy()
        step = task.step({"ugv": np.zeros((4, task.state.n_ugvs, 2)), "uav": uav(observation["uav"])})
        observation = step.observation
        _check_orchestrator(task)
        put_back = (o.zone_rank > rank).sum()
        # A zone held before by one group and now by another was handed over.
        same_zone = (o.group_zone[:, :, None] == held[:, None, :]) & (o.group_zone != NO_ZONE)[:, :, None]
        handed = (same_zone & ~np.eye(o.n_groups, dtype=bool)).sum()
        handed_or_put_back += int(put_back + handed)
    assert handed_or_put_back > 0


# ------------------------------------------------------------------ what the vehicles observe
def test_world_and_mission_orchestration_do_not_import_torch():
    import subprocess
    import sys

    code = ("import sys, meancrft_rl.world, meancrft_rl.mission.scenario, meancrft_rl.mission; "
            "assert 'torch' not in sys.modules, sorted(m for m in sys.modules if m.startswith('torch'))[:3]")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_uav_observations_computed_on_the_active_envs_only_equal_the_full_computation():
    from meancrft_rl.world.observation import vehicle_observation

    task = MissionTask(MissionConfig(SEVERAL_ZONES, zone_radius=12.0), BEFORE_TAKEOVER, num_envs=12, seed=2)
    controllers = make_controllers("scripted", task)
    observation = task.observe()
    checked = 0
    for _ in range(60):
        observation = task.step({g: controllers[g](observation[g]) for g in task.groups}).observation
        s, o = task.state, task.orchestrator
        active = ((s.uav_status == FLYING) | (s.uav_target >= 0)).any(axis=1)
        visible = task._zone_targets(o.aerial_zone, s.aerial_valid, task.orchestrator.uav_zone)
        full = vehicle_observation(task.world, "uav", task.layouts["uav"], visible)
        np.testing.assert_array_equal(observation["uav"][active], full[active])
        assert (observation["uav"][~active] == 0).all()
        checked += int(active.any() and not active.all())
    assert checked > 0, "some steps had both active and inactive envs"


@pytest.mark.parametrize("reach, expected", [(None, 19.5), (12.0, 12.0), (30.0, 19.5)])
def test_launch_reach_of_a_method_is_capped_by_the_battery(reach, expected):
    from dataclasses import replace

    task = MissionTask(MissionConfig(SEVERAL_ZONES, zone_radius=12.0), replace(resolve_method(BEFORE_TAKEOVER), launch_reach=reach),
                       num_envs=1, seed=0)
    s, p = task.state, task.physics
    s.uav_target[0, 0] = 0
    s.uav_status[0, 0] = CARRIED
    touch = p.uav_radius + p.target_radius
    for gap, ok in ((expected - 0.1, True), (expected + 0.1, False)):
        s.uav_pos[0, 0] = s.aerial_pos[0, 0] - [gap + touch, 0.0]
        assert task.world.targets_in_reach(task.method.launch_reach)[0][0, 0] == ok, (gap, ok)


def test_a_ugv_heading_for_a_waypoint_sees_it_as_its_first_unreached_target():
    """In training the assigned target is always among the unreached targets listed; a travelling
    UGV's waypoint must look the same, or the learned policy stalls."""
    from meancrft_rl.mission.orchestrator import GOAL_WAYPOINT
    from meancrft_rl.world.observation import vehicle_observation

    task = several_zone_task(k=None)
    s, o, p = task.state, task.orchestrator, task.physics
    assert (o.ugv_goal_kind[0] == GOAL_WAYPOINT).all(), "every UGV travels to the first zone"
    s.ugv_pos[0, 0] = o.ugv_waypoint[0, 0] - [10.0, 0.0]  # 10 m west of its waypoint
    task.world.refresh()
    layout = task.layouts["ugv"]
    observation = task.observe()["ugv"]
    goal = observation[0, 0, layout["assigned_target"].slice]
    first = observation[0, 0, layout["targets"].slice][:5]
    gap = (10.0 - p.ugv_radius - p.target_radius) / p.sensing_range
    np.testing.assert_allclose(goal, [1.0, 0.0, gap, 1.0], atol=1e-6)
    np.testing.assert_allclose(first, [1.0, 0.0, gap, 0.0, 1.0], atol=1e-6)  # (direction, gap, reached, present)
    # The rest of the list: the zone's own targets as without the waypoint, shifted one slot.
    visible = task._zone_targets(o.ground_zone, s.ground_valid, o.ugv_zone)
    plain = vehicle_observation(task.world, "ugv", layout, visible)[0, 0, layout["targets"].slice]
    np.testing.assert_array_equal(observation[0, 0, layout["targets"].slice][5:], plain[:-5])


def test_a_ugv_heading_for_its_target_sees_the_targets_as_in_training():
    from meancrft_rl.mission.orchestrator import GOAL_TARGET
    from meancrft_rl.world.observation import vehicle_observation

    task = MissionTask(MissionConfig(SEVERAL_ZONES, zone_radius=12.0), BEFORE_TAKEOVER, num_envs=8, seed=0)
    controllers = make_controllers("scripted", task)
    observation, checked = task.observe(), 0
    for _ in range(300):
        s, o = task.state, task.orchestrator
        heading = o.ugv_goal_kind == GOAL_TARGET
        visible = task._zone_targets(o.ground_zone, s.ground_valid, o.ugv_zone)
        plain = vehicle_observation(task.world, "ugv", task.layouts["ugv"], visible)
        np.testing.assert_allclose(observation["ugv"][heading], plain[heading], atol=1e-6)
        checked += int(heading.sum())
        observation = task.step({g: controllers[g](observation[g]) for g in task.groups}).observation
    assert checked > 100, "UGVs headed for their targets on many steps"


@pytest.mark.parametrize("k, gap_x, seen", [
    (1, 100.0, False),  # another group's UGV in a far zone: not observed
    (1, 12.0, True),    # ... within sensing range (20 m): observed
    (None, 100.0, True),  # one group: its UGVs always observe each other, as in training
])
def test_a_vehicle_observes_its_own_group_and_anyone_within_sensing_range(k, gap_x, seen):
    task = several_zone_task(k)
    s, p = task.state, task.physics
    s.ugv_pos[0, 1] = s.ugv_pos[0, 0] + [gap_x, 0.0]
    task.world.refresh()
    others = task.observe()["ugv"][0, 0, task.layouts["ugv"]["others"].slice]
    gap = min((gap_x - 2 * p.ugv_radius) / p.clearance_range, 1.0)
    expected = [1.0, 0.0, gap, 1.0] if seen else [0.0, 0.0, 1.0, 0.0]  # (direction, gap, present)
    np.testing.assert_allclose(others, expected, atol=1e-6)


def test_the_mission_encodes_with_the_scales_of_its_layouts_not_its_world():
    from meancrft_rl.mission.task import DEFAULT_LAYOUTS
    from meancrft_rl.world import PhysicsConfig
    from meancrft_rl.world.observation import vehicle_layout

    finer = {"ugv": vehicle_layout(2, 3, 1, 1, aerial=False, physics=PhysicsConfig(clearance_range=2.5)),
             "uav": DEFAULT_LAYOUTS["uav"]}
    task = MissionTask(MissionConfig(SEVERAL_ZONES, zone_radius=12.0, coalitions_per_zone=None), BEFORE_TAKEOVER,
                       num_envs=1, seed=0, layouts=finer)
    assert task.physics.clearance_range == 5.0  # the mission world keeps the default
    s, p = task.state, task.physics
    s.ugv_pos[0, 1] = s.ugv_pos[0, 0] + [3.0, 0.0]
    task.world.refresh()
    others = task.observe()["ugv"][0, 0, finer["ugv"]["others"].slice]
    np.testing.assert_allclose(others, [1.0, 0.0, (3.0 - 2 * p.ugv_radius) / 2.5, 1.0], atol=1e-6)

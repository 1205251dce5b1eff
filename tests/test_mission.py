"""The mission (paper section 5): scripted missions that complete, the orchestrator's rules
(zone clearing, coalition groups and their stretches of the tour, stalls, the landing pause);
test_mission_losses.py has the rules for UAVs in trouble (critical battery, lost UAVs),
test_mission_invariants.py the orchestrator's invariants and what the vehicles observe,
test_mission_evaluation.py the metrics and the configs."""

import numpy as np
import pytest

from meancrft_rl.mission import MethodConfig, MissionConfig, MissionTask
from meancrft_rl.mission.config import method as resolve_method
from meancrft_rl.mission.evaluate import make_controllers, rollout
from meancrft_rl.metrics import accuracy, completion_rate
from meancrft_rl.mission.orchestrator import (CLEAR, DONE, GOAL_NONE, GOAL_TARGET, NO_ZONE, OPEN, STALL_STEPS, TAKEN,
                                             TRAVEL)
from meancrft_rl.world import CARRIED, FLYING, PhysicsConfig

from conftest import BEFORE_TAKEOVER, ONE_ZONE, SEVERAL_ZONES, scene, several_zone_task, world_from
from mission_scenes import fly, hand_mission, settle



def _run_scripted(config, method=BEFORE_TAKEOVER, num_envs=8, seed=0):
    task = MissionTask(config, method, num_envs=num_envs, seed=seed)
    zones = task.info()["zones_total"].copy()
    np.testing.assert_array_equal(zones, task.orchestrator.zone_count)
    records = rollout(task, make_controllers("scripted", task))
    return zones, records


def _rollout_counts(records, num_envs):
    assert len(records) == num_envs, "one record per env, every episode ran to its end"
    return completion_rate(records), accuracy(records)


# ------------------------------------------------------------------ 1. missions that complete
# The margins below were checked by running: the one-zone world completed every episode on
# 40 seeds x 16 envs (K=1 and K=None); the several-zone world completed every episode on 40
# seeds x 16 envs with K=None and 638 of 640 with K=1 (seed 6: a UGV wedged between a parked
# UGV and an obstacle by the potential field; seed 10: the target swap documented in
# test_mission_losses.py, test_a_landing_uav_does_not_make_an_airborne_one_give_up_its_target_forever).
# The seeds used here complete every episode, so the tests ask for 1.0.

def test_one_zone_scripted_mission_completes():
    config = MissionConfig(ONE_ZONE, zone_radius=25.0, max_steps=400)
    zones, records = _run_scripted(config, num_envs=12, seed=0)
    assert zones.tolist() == [1] * 12, "one cluster of radius 8 m is one zone of radius 25 m"
    assert _rollout_counts(records, 12) == (1.0, 1.0)
    assert (records.targets_reached == 4).all() and (records.uavs_lost == 0).all()
    # Every episode ended by termination (all zones clear), well before the step limit.
    assert (records.steps < 400).all()


@pytest.mark.parametrize("k", [1, None], ids=["K=1", "K=all"])
def test_several_zone_scripted_mission_completes(k):
    config = MissionConfig(SEVERAL_ZONES, zone_radius=12.0, coalitions_per_zone=k, max_steps=600)
    zones, records = _run_scripted(config, num_envs=8, seed=0)
    assert (zones >= 2).all(), zones
    assert zones.max() == 3
    assert _rollout_counts(records, 8) == (1.0, 1.0)
    assert (records.targets_reached == records.targets_total).all() and (records.targets_total == 6).all()
    assert (records.uavs_lost == 0).all() and (records.steps < 600).all()


def test_k1_splits_the_fleet_into_groups_that_work_different_zones():
    task = MissionTask(MissionConfig(SEVERAL_ZONES, zone_radius=12.0, coalitions_per_zone=1), BEFORE_TAKEOVER, num_envs=8, seed=0)
    o = task.orchestrator
    assert o.n_groups == 2
    assert o.ugv_group[0].tolist() == [0, 1]
    several = o.zone_count >= 2
    assert several.all()
    # Two groups at the start: each took a zone of its own, and they are different zones.
    assert (o.group_zone[:, 0] != o.group_zone[:, 1]).all() and (o.group_zone >= 0).all()
    assert (o.ugv_phase == TRAVEL).all()
    everyone = MissionTask(MissionConfig(SEVERAL_ZONES, zone_radius=12.0, coalitions_per_zone=None), BEFORE_TAKEOVER, num_envs=8, seed=0)
    assert everyone.orchestrator.n_groups == 1
    # One group: both UGVs head for the same zone.
    assert (everyone.orchestrator.ugv_zone[:, 0] == everyone.orchestrator.ugv_zone[:, 1]).all()


@pytest.mark.parametrize("name", ["meancrft", "iadrl"])
def test_other_zoned_methods_complete_the_several_zone_missions(name):
    config = MissionConfig(SEVERAL_ZONES, zone_radius=12.0, max_steps=1500)
    zones, records = _run_scripted(config, name, num_envs=8, seed=0)
    if name == "iadrl":
        assert (zones == 6).all(), "every target is its own zone"
    assert _rollout_counts(records, 8) == (1.0, 1.0)



# ------------------------------------------------------------------- 2. the zone-clear rule
def _reach_zone(task, zone):
    o, s = task.orchestrator, task.state
    s.ground_reached[0] |= s.ground_valid[0] & (o.ground_zone[0] == zone)
    s.aerial_reached[0] |= s.aerial_valid[0] & (o.aerial_zone[0] == zone)


def _carry(task, a, carrier):
    s = task.state
    s.uav_status[0, a] = CARRIED
    s.uav_carrier[0, a] = carrier
    s.uav_pos[0, a] = s.ugv_pos[0, carrier]
    s.uav_returning[0, a] = False
    s.uav_landing[0, a] = -1
    task.world.refresh()


def test_zone_is_not_clear_while_a_uav_of_its_group_is_airborne():
    task = several_zone_task(None)
    o, s = task.orchestrator, task.state
    # One group (K=None) owning every zone: it serves them in index order, zone 0 first.
    assert o.group_zone[0].tolist() == [0]
    assert o.zone_status[0, :3].tolist() == [TAKEN, OPEN, OPEN]
    # Every target of every zone reached, but UAV 0 (carried by UGV 0, group 0) in the air.
    for z in range(3):
        _reach_zone(task, z)
    s.uav_pos[0, 0] = s.ugv_pos[0, 0] + [5.0, 0.0]
    fly(s, 0, s.uav_pos[0, 0].copy(), battery=40.0, returning=True)
    task.world.refresh()
    for _ in range(3):  # however often the orchestrator looks, an airborne UAV keeps the zone open
        o.update()
        assert o.zone_status[0, :3].tolist() == [TAKEN, OPEN, OPEN]
        assert o.group_zone[0].tolist() == [0] and not o.all_done[0]
    assert task.info()["zones_clear"].tolist() == [0]
    # It lands: zone 0 is clear and the group takes the next zone and travels there.
    _carry(task, 0, 0)
    o.update()
    assert o.zone_status[0, :3].tolist() == [CLEAR, TAKEN, OPEN]
    assert o.group_zone[0].tolist() == [1]
    assert o.ugv_phase[0].tolist() == [TRAVEL, TRAVEL], "arrival is reset for the new zone"
    assert o.ugv_zone[0].tolist() == [1, 1]
    # Zones 1 and 2 have nothing left either: one zone per update, then the group is done.
    o.update()
    assert o.zone_status[0, :3].tolist() == [CLEAR, CLEAR, TAKEN] and o.group_zone[0].tolist() == [2]
    o.update()
    assert o.zone_status[0, :3].tolist() == [CLEAR, CLEAR, CLEAR] and o.group_zone[0].tolist() == [NO_ZONE]
    assert o.ugv_phase[0].tolist() == [DONE, DONE] and o.all_done[0]
    info = task.info()
    assert info["zones_clear"].tolist() == [3] and info["zones_total"].tolist() == [3]
    assert info["ugv_zone"].tolist() == [[-1, -1]]


def test_only_the_groups_own_airborne_uavs_keep_its_zone_open():
    task = several_zone_task(1)
    o, s = task.orchestrator, task.state
    # The tour is cut into one stretch per group: zones 0 and 1 for group 0, zone 2 for group 1
    # (test_tour_is_cut_where_the_longest_job_is_shortest pins the rule); each starts with its first.
    assert o.zone_owner[0, :3].tolist() == [0, 0, 1]
    assert o.group_zone[0].tolist() == [0, 2]
    assert o.zone_status[0, :3].tolist() == [TAKEN, OPEN, TAKEN]
    # UAVs ride round-robin: UAVs 0, 2 on UGV 0 (group 0), UAVs 1, 3 on UGV 1 (group 1).
    assert o.uav_group[0].tolist() == [0, 1, 0, 1]
    _reach_zone(task, 0)
    # UAV 1 (group 1) is airborne: it does not hold group 0's zone.
    fly(s, 1, s.ugv_pos[0, 1] + [4.0, 0.0], battery=40.0, returning=True, landing=1)
    task.world.refresh()
    o.update()
    assert o.zone_status[0, :3].tolist() == [CLEAR, TAKEN, TAKEN], "zone 0 clear though a UAV of group 1 flies"
    assert o.group_zone[0].tolist() == [1, 2], "group 0 goes on with its own next zone"
    assert o.ugv_phase[0].tolist() == [TRAVEL, TRAVEL]
    # Group 1's zone reached too, but its UAV still flies: not clear until it lands.
    _reach_zone(task, 2)
    o.update()
    assert o.zone_status[0, :3].tolist() == [CLEAR, TAKEN, TAKEN] and o.group_zone[0].tolist() == [1, 2]
    _carry(task, 1, 1)
    o.update()
    assert o.zone_status[0, :3].tolist() == [CLEAR, TAKEN, CLEAR]
    assert o.group_zone[0].tolist() == [1, NO_ZONE], "no open zone left for group 1: done"
    assert o.ugv_phase[0].tolist() == [TRAVEL, DONE]
    assert task.info()["zones_clear"].tolist() == [2]


@pytest.mark.parametrize("groups, owners, ranks", [
    (1, [0, 0, 0, 0], [0, 1, 2, 3]),
    (2, [0, 0, 1, 1], [0, 1, 0, 1]),  # two groups: one stretch each, the second entered at its nearer end
])
def test_tour_is_cut_where_the_longest_job_is_shortest(groups, owners, ranks):
    task = MissionTask(MissionConfig(SEVERAL_ZONES, zone_radius=12.0, coalitions_per_zone=None if groups == 1 else 1), BEFORE_TAKEOVER,
                       num_envs=1, seed=0)
    o = task.orchestrator
    # Depot at the origin; service order 100 -> 110 -> -100 -> -120 along x (legs 10, 210, 20).
    o.zone_centre[0, :4] = [[100.0, 0.0], [110.0, 0.0], [-100.0, 0.0], [-120.0, 0.0]]
    o.zone_count[0] = 4
    o._split_tour(0, np.zeros(2))
    # Jobs (travel + 2R per zone of 24 m): {0,1}: 100 + 10 + 48 = 158; {2,3}: 100 + 20 + 48 = 168;
    # any other cut leaves a job of at least 110 + 210 + ... > 168, and one group alone: 388 + 96.
    assert o.zone_owner[0, :4].tolist() == owners
    assert o.zone_rank[0, :4].tolist() == ranks


@pytest.mark.parametrize("last_zone_x, helps", [(60.0, True), (-170.0, False)])
def test_a_group_done_with_its_stretch_takes_another_groups_last_zone_only_when_it_gets_there_first(last_zone_x, helps):
    task = MissionTask(MissionConfig(SEVERAL_ZONES, zone_radius=12.0, coalitions_per_zone=1), BEFORE_TAKEOVER, num_envs=1, seed=0)
    o, s = task.orchestrator, task.state
    # Group 0 (UGV 0 at x = 100) has cleared its only zone 0. Group 1 (UGV 1 at x = -90) holds
    # zone 1 at x = -100 and still has zones 2 (x = -150) then 3 (x = last_zone_x) to serve.
    o.zone_centre[0, :4] = [[100.0, 0.0], [-100.0, 0.0], [-150.0, 0.0], [last_zone_x, 0.0]]
    o.zone_count[0] = 4
    o.zone_owner[0, :4] = [0, 1, 1, 1]
    o.zone_rank[0, :4] = [0, 0, 1, 2]
    o.zone_status[0, :4] = [CLEAR, TAKEN, OPEN, OPEN]
    o.group_zone[0] = [NO_ZONE, 1]
    s.ugv_pos[0] = [[100.0, 0.0], [-90.0, 0.0]]
    eta, last = o._eta_to_last_zone(1, o.zone_status == OPEN)
    # Group 1 reaches zone 3 after 10 m to zone 1, 50 m to zone 2 and the leg to zone 3, plus
    # 2R = 24 for each of zones 1 and 2 worked on the way.
    leg = abs(last_zone_x + 150.0)
    np.testing.assert_allclose(eta, [10.0 + 50.0 + leg + 48.0])
    assert last.tolist() == [3]
    # Group 0 is 40 m from zone 3 at x = 60 (group 1: 318): it takes it. At x = -170 it is 270 m
    # away (group 1: 128): it is done, and group 1 keeps its whole stretch.
    o._take_next_zone(0, np.ones(1, dtype=bool))
    assert o.group_zone[0].tolist() == ([3, 1] if helps else [NO_ZONE, 1])
    assert o.zone_status[0, 3] == (TAKEN if helps else OPEN)
    # Group 1, with zone 2 still its own, is never sent to help.
    o._take_next_zone(1, np.ones(1, dtype=bool))
    assert o.group_zone[0, 1] == 2


def _stall_scene(group_zone, status):
    """Two groups of one coalition (K = 1) on the SEVERAL_ZONES world with stall takeover on; group
    1 owns zones 1 and 2 (ranks 0, 1) and heads for a target in zone 1 without having moved for
    STALL_STEPS steps."""
    method = resolve_method("meancrft_plus")
    task = MissionTask(MissionConfig(SEVERAL_ZONES, zone_radius=12.0, coalitions_per_zone=1), method, num_envs=1, seed=0)
    o, s = task.orchestrator, task.state
    o.zone_centre[0, :3] = [[100.0, 0.0], [-100.0, 0.0], [-150.0, 0.0]]
    o.zone_count[0] = 3
    o.zone_owner[0, :3], o.zone_rank[0, :3] = [0, 1, 1], [0, 0, 1]
    o.zone_status[0, :3] = status
    o.zone_status[0, 3:] = CLEAR
    o.group_zone[0] = group_zone
    s.ugv_pos[0] = [[100.0, 0.0], [-100.0, 5.0]]
    o.ugv_goal_kind[0] = [GOAL_NONE if group_zone[0] == NO_ZONE else GOAL_TARGET, GOAL_TARGET]
    o.ugv_mark[0], o.ugv_mark_step[0] = s.ugv_pos[0], [0, 0]
    s.steps[0] = STALL_STEPS - 1
    return o, s


def test_a_stalled_group_hands_its_zone_to_a_done_group_and_goes_on_to_its_next_zone():
    o, s = _stall_scene([NO_ZONE, 1], [CLEAR, TAKEN, OPEN])
    o._take_over_stalled_zones()
    assert o.group_zone[0].tolist() == [NO_ZONE, 1], "99 steps without moving is not a stall yet"
    s.ugv_pos[0, 1] += [1.5, 0.0]  # 1.5 m is still less than STALL_METRES
    s.steps[0] = STALL_STEPS
    o._take_over_stalled_zones()
    # Group 0 (done) takes zone 1 and must travel there; group 1 goes on to zone 2.
    assert o.group_zone[0].tolist() == [1, 2]
    assert o.zone_status[0, :3].tolist() == [CLEAR, TAKEN, TAKEN]
    assert not o.ugv_arrived[0].any()
    assert o.ugv_mark_step[0, 1] == STALL_STEPS, "the stall clock restarts with the new goal"


def test_a_stalled_group_with_nobody_free_puts_its_zone_back_at_the_end_of_its_stretch():
    o, s = _stall_scene([0, 1], [TAKEN, TAKEN, OPEN])
    o.ugv_goal_kind[0, 0] = GOAL_TARGET
    o.ugv_mark[0, 0] = s.ugv_pos[0, 0] - [3.0, 0.0]  # group 0 is moving: not stalled
    s.steps[0] = STALL_STEPS
    o._take_over_stalled_zones()
    assert o.group_zone[0].tolist() == [0, 2]
    assert o.zone_status[0, 1] == OPEN and o.zone_rank[0, 1] == 2, "zone 1 comes after zone 2 now"


def test_stall_takeover_is_off_by_default_and_checked():
    assert not resolve_method("meancrft").stall_takeover
    with pytest.raises(ValueError, match="stall_takeover"):
        MethodConfig("meancrft", stall_takeover=1).validate()


# ------------------------------------------------------------------- 3. the landing pause
def test_ugv_pauses_while_a_uav_returning_to_it_is_within_approach_distance():
    physics = PhysicsConfig(approach_distance=10.0)
    s = scene(n_ugvs=2, n_uavs=1, ugv_pos=[[6.0, -6.0], [0.0, 0.0]])
    s.uav_status[0, 0] = FLYING
    s.uav_carrier[0, 0] = -1
    s.uav_pos[0, 0] = [11.5, 0.0]
    s.uav_returning[0, 0] = True
    s.uav_landing[0, 0] = 1  # its place is on UGV 1
    world = world_from(s, physics)
    north = np.array([[[0.0, 1.0], [0.0, 1.0]]])
    west = np.array([[[-1.0, 0.0]]])
    world.step(north, west)
    # UAV (10.5, 0), UGV 1 (0, 1): sqrt(10.5^2 + 1) = 10.55 m > 10 m: no pause yet.
    np.testing.assert_allclose(world.state.uav_pos[0, 0], [10.5, 0.0])
    assert world.state.ugv_paused[0].tolist() == [False, False]
    world.step(north, west)
    # UAV (9.5, 0), UGV 1 (0, 2): sqrt(9.5^2 + 4) = 9.71 m <= 10 m: UGV 1 pauses. UGV 0 at
    # (6, -4) is nearer (5.32 m) but the UAV lands on UGV 1, so UGV 0 goes on.
    np.testing.assert_allclose(world.state.ugv_pos[0], [[6.0, -4.0], [0.0, 2.0]])
    assert world.state.ugv_paused[0].tolist() == [False, True]
    steps = 0
    while world.state.uav_status[0, 0] == FLYING:
        to_ugv = world.state.ugv_pos[0, 1] - world.state.uav_pos[0, 0]
        world.step(north, (to_ugv / np.linalg.norm(to_ugv))[None, None])
        steps += 1
        if world.state.uav_status[0, 0] == FLYING:
            assert world.state.ugv_paused[0].tolist() == [False, True]
        np.testing.assert_allclose(world.state.ugv_pos[0, 1], [0.0, 2.0])  # action (0, 1) ignored
        np.testing.assert_allclose(world.state.ugv_vel[0, 1], [0.0, 0.0])
        np.testing.assert_allclose(world.state.ugv_vel[0, 0], [0.0, 1.0])
        assert steps < 20
    # 9.71 m to go, 1 m per step, landing within 2 m: the 8th step (1.71 m) lands it.
    assert steps == 8
    assert world.state.uav_carrier[0, 0] == 1 and world.state.ugv_load[0].tolist() == [0, 1]
    assert world.state.ugv_paused[0].tolist() == [False, False], "landed: the pause ends in the same step"
    world.step(north, np.zeros((1, 1, 2)))
    np.testing.assert_allclose(world.state.ugv_pos[0, 1], [0.0, 3.0])
    np.testing.assert_allclose(world.state.uav_pos[0, 0], [0.0, 3.0])  # rides along


def test_mission_ugv_on_its_way_to_a_ground_target_pauses_for_its_landing_uav():
    # One ground and one aerial target; the UGV holds the ground target (so the orchestrator
    # does not hold it still: its goal is that target), the aerial one is reached.
    task, P, u = hand_mission(n_uavs=1, aerial_fraction=0.5)
    s, o = task.state, task.orchestrator
    assert (s.ground_valid.sum(), s.aerial_valid.sum()) == (1, 1)
    s.ground_pos[0, 0] = P - 10.0 * u
    s.aerial_reached[0] = True
    fly(s, 0, P + 5.0 * u, battery=30.0, returning=True)
    settle(task)
    assert s.ugv_target[0].tolist() == [0] and not o.ugv_hold[0, 0]
    west, hover, home = (-u)[None, None], np.zeros((1, 1, 2)), (-u)[None, None]
    assert not s.ugv_paused[0, 0]
    task.step({"ugv": west, "uav": hover})
    # The UGV moved 1 m before the UAV's approach was seen; now it is 6 m off: paused.
    np.testing.assert_allclose(s.ugv_pos[0, 0], P - u)
    assert s.ugv_paused[0, 0]
    steps = 0
    while s.uav_status[0, 0] == FLYING:
        task.step({"ugv": west, "uav": home})
        steps += 1
        np.testing.assert_allclose(s.ugv_pos[0, 0], P - u)  # its action is ignored
        np.testing.assert_allclose(s.ugv_vel[0, 0], [0.0, 0.0])
        assert s.ugv_paused[0, 0] == (s.uav_status[0, 0] == FLYING)
        assert steps < 20
    assert steps == 4, "6 m to go, 1 m per step, lands within 2 m"
    assert s.uav_carrier[0, 0] == 0
    # It moves again, reaches the ground target (touching at 3 m, from 7 m out) and the mission ends.
    out = task.step({"ugv": west, "uav": hover})
    np.testing.assert_allclose(s.ugv_pos[0, 0], P - 2.0 * u)
    for _ in range(5):
        out = task.step({"ugv": west, "uav": hover})
    np.testing.assert_allclose(s.ugv_pos[0, 0], P - 7.0 * u)
    assert s.ground_reached[0, 0] and out.terminated[0] and out.info["success"][0]

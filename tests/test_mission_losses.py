"""The mission's rules for UAVs in trouble: a critical battery returns and lands, an empty one in the
air loses the UAV (and the episode is incomplete), and the zone of lost UAVs is abandoned."""

import numpy as np
import pytest

from meancrft_rl.mission.evaluate import make_controllers, rollout
from meancrft_rl.metrics import mission_metrics
from meancrft_rl.mission.orchestrator import CLEAR, TAKEN, WORK
from meancrft_rl.world import CARRIED, FLYING, LOST

from conftest import several_zone_task
from mission_scenes import fly, hand_mission, settle


# ------------------------------------------------------------- 4. critical battery returns
@pytest.mark.parametrize("battery, returns", [(12.0, True), (13.0, False)])
def test_critical_battery_in_a_mission_returns_and_lands(battery, returns):
    task, P, u = hand_mission(n_uavs=1)
    s, p = task.state, task.physics
    s.aerial_pos[0] = [P + 30.0 * u, P + 40.0 * u]
    s.aerial_reached[0] = [False, True]
    fly(s, 0, P + 8.0 * u, battery=battery, returning=False)
    settle(task)
    assert s.uav_target[0].tolist() == [0]
    zeros = np.zeros((1, 1, 2))
    task.step({"ugv": zeros, "uav": u[None, None]})
    # 9 m from its UGV after the step: critical below 9 - landing 2 + margin 5 = 12 m.
    np.testing.assert_allclose(s.uav_pos[0, 0], P + 9.0 * u)
    assert s.uav_battery[0, 0] == battery - p.uav_max_speed * p.dt
    assert s.uav_returning[0, 0] == returns
    if not returns:
        assert s.uav_target[0, 0] == 0, "11 m of battery left is not below 12 m: it goes on"
        task.step({"ugv": zeros, "uav": u[None, None]})
        # 10 m away with 11 m left: 11 < 10 - 2 + 5 = 13, now it returns.
        assert s.uav_returning[0, 0] and s.uav_battery[0, 0] == 11.0
        distance = 10.0
    else:
        distance = 9.0
    assert s.uav_target[0, 0] == -1, "the target is released"
    assert s.aerial_team[0, 0] == 0 and not s.aerial_reached[0, 0], "still a target of the zone"
    assert s.uav_landing[0, 0] == 0
    # Back at 1 m per step; it lands at 2 m: distance - 2 steps with 11 m of battery.
    steps = 0
    while s.uav_status[0, 0] == FLYING:
        task.step({"ugv": zeros, "uav": -u[None, None]})
        steps += 1
        assert steps < 20
    assert steps == distance - p.landing_distance
    assert s.uav_status[0, 0] == CARRIED and s.uav_carrier[0, 0] == 0
    assert s.uav_battery[0, 0] == p.uav_battery, "recharged on landing"
    assert s.uavs_lost[0] == 0
    # Landed with its zone's target unreached: the target is the UAV's again, and 30 m is out
    # of launch reach (27 m gap > 19.5 m), so the UGV carries it closer instead of launching.
    assert s.uav_target[0].tolist() == [0] and not s.uav_deployable[0, 0]
    assert task.world.launch_reach == 0.5 * (50.0 - 5.0 - 2.0) - 2.0


# --------------------------------------------------------------- 5. UAVs lost in the air
def _lost_scene():
    task, P, u = hand_mission(n_uavs=2, max_steps=50)
    s = task.state
    s.aerial_reached[0] = True  # every target of the mission reached
    fly(s, 0, P + 10.0 * u, battery=1.0, returning=True)  # 10 m out, 1 m of battery
    fly(s, 1, P + 2.5 * u, battery=1.0, returning=True)  # 2.5 m out: lands as the battery empties
    settle(task)
    return task, P, u


def test_uav_with_an_empty_battery_in_the_air_is_lost_and_the_mission_fails():
    task, P, u = _lost_scene()
    s = task.state
    out = task.step({"ugv": np.zeros((1, 1, 2)), "uav": np.stack([-u, -u])[None]})
    assert s.uav_status[0].tolist() == [LOST, CARRIED], "the landing this step comes before the loss"
    np.testing.assert_allclose(s.uav_battery[0], [0.0, 50.0])
    np.testing.assert_allclose(s.uav_pos[0, 0], P + 9.0 * u)
    assert s.uavs_lost.tolist() == [1] and out.info["uavs_lost"].tolist() == [1]
    assert not s.uav_returning[0, 0] and s.uav_landing[0, 0] == -1
    # Nothing left to do and nothing airborne: the zone is clear and the episode ends, but a
    # UAV is missing, so the task is not completed.
    assert task.orchestrator.zone_status[0, 0] == CLEAR
    assert out.terminated.tolist() == [True] and out.truncated.tolist() == [False]
    assert out.info["targets_reached"].tolist() == out.info["targets_total"].tolist() == [2]
    assert out.info["success"].tolist() == [False]
    assert out.info["uavs_landed"].tolist() == [1]
    task.step({"ugv": np.zeros((1, 1, 2)), "uav": np.zeros((1, 2, 2))})
    assert s.uav_status[0, 0] == LOST and s.uavs_lost[0] == 1, "lost stays lost, counted once"


def test_rollout_records_a_lost_uav_as_an_incomplete_episode():
    task, _, _ = _lost_scene()
    records = rollout(task, make_controllers("scripted", task))
    assert records.completed.tolist() == [False]
    assert records.uavs_lost.tolist() == [1] and records.steps.tolist() == [1]
    m = mission_metrics(records, max_steps=50)
    assert m["completion_rate"] == 0.0 and m["accuracy"] == 1.0 and m["uavs_lost"] == 1.0
    assert m["steps_per_episode"] is None and m["completion_time"] == 50.0


# ---------------------------------------------------------------- a bug the tests revealed
def test_a_landing_uav_does_not_make_an_airborne_one_give_up_its_target_forever():
    """Seed 10, env 7 of the several-zone world with K=1, rebuilt by hand: a UGV stands still
    9.6 m from the last aerial target of its zone with two UAVs. UAV 0 flies to the target;
    UAV 1 returns and is about to land.

    When UAV 1 lands, the change of free UAVs triggers a new minimum-distance assignment, which
    gives the target to the carried UAV 1 (9.6 m away at the UGV's centre) over the airborne
    UAV 0 (about 10-11 m away, pushed aside by UAV 1). UAV 0, holding nothing, returns; UAV 1 takes
    off from its launch pad 2 m farther out (11.55 m); UAV 0 lands and takes the target back;
    and so on: the UAVs swap the target every few steps, never reach it, and the mission runs to
    its step limit with full batteries. A nearby target and a stationary UGV must be served.
    """
    task, P, _ = hand_mission(n_uavs=2, max_steps=300)
    s = task.state
    s.aerial_pos[0] = [P + [-9.31, 2.34], P + [0.0, 30.0]]
    s.aerial_reached[0] = [False, True]
    fly(s, 0, P + [1.59, -1.33], battery=45.0, returning=False)
    fly(s, 1, P + [0.78, 1.96], battery=45.0, returning=True)
    s.uav_vel[0] = [[-0.53, -0.85], [-0.86, 0.5]]
    settle(task)
    assert s.uav_target[0].tolist() == [0, -1]
    assert task.orchestrator.ugv_phase[0].tolist() == [WORK] and task.orchestrator.ugv_hold[0, 0]
    controllers = make_controllers("scripted", task)
    observation = task.observe()
    for _ in range(100):
        step = task.step({g: controllers[g](observation[g]) for g in task.groups})
        observation = step.observation
        if step.terminated[0]:
            break
    assert s.aerial_reached[0, 0], (f"after {int(s.steps[0])} steps the target 9.6 m from the UGV is still "
                                    f"unreached: UAV targets {s.uav_target[0].tolist()}, batteries "
                                    f"{s.uav_battery[0].tolist()}")
    assert step.terminated[0] and step.info["success"][0]


def test_a_zone_whose_uavs_are_all_lost_is_abandoned_and_the_mission_goes_on():
    from meancrft_rl.mission.orchestrator import ABANDONED

    task = several_zone_task(None)
    o, s = task.orchestrator, task.state
    assert o.group_zone[0].tolist() == [0]
    s.ground_reached[0] |= s.ground_valid[0] & (o.ground_zone[0] == 0)  # only aerial targets of zone 0 left
    assert (s.aerial_valid[0] & (o.aerial_zone[0] == 0)).any()
    s.uav_status[0, :3] = LOST
    o.update()
    assert o.zone_status[0, 0] == TAKEN, "one UAV of the group is still there: keep the zone"
    s.uav_status[0, 3] = LOST
    o.update()
    assert o.zone_status[0, 0] == ABANDONED and o.group_zone[0].tolist() == [1]
    assert not o.all_done[0] and task.info()["zones_clear"].tolist() == [0]

"""The named methods: ``meancrft`` is the paper's, ``meancrft_plus`` is it plus the named
:data:`~meancrft_rl.mission.config.SWITCHES`, and each switch changes what it says and nothing else."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from meancrft_rl.mission import METHODS, MissionConfig, MissionTask
from meancrft_rl.mission.config import MEANCRFT_LAUNCH_REACH, SWITCHES, MethodConfig, method, with_switches
from meancrft_rl.mission.evaluate import make_controllers, rollout
from meancrft_rl.mission.orchestrator import NO_ZONE
from meancrft_rl.world import CARRIED, FLYING
from meancrft_rl.metrics import completion_rate

from conftest import SEVERAL_ZONES


def _differences(a: MethodConfig, b: MethodConfig) -> dict:
    return {f.name: getattr(b, f.name) for f in dataclasses.fields(a) if getattr(a, f.name) != getattr(b, f.name)}


def test_meancrft_is_the_papers_method():
    m = METHODS["meancrft"]
    assert (m.zoning, m.zone_order, m.next_zone) == ("meanshift", "density", "queue")  # Alg. 1 + 2, densest first
    assert m.carry_to_reach is False  # UAVs deployed when the coalition reaches the zone
    assert m.coalitions_per_zone is None  # K from the mission: all coalitions in one zone by default
    assert not m.stall_takeover
    assert m == MethodConfig(), "the MethodConfig defaults are the paper's method"


def test_meancrft_plus_is_meancrft_with_every_switch():
    plus = METHODS["meancrft_plus"]
    expected = {}
    for s in SWITCHES:
        expected.update(s.changes)
    assert _differences(METHODS["meancrft"], plus) == {"name": "meancrft_plus", **expected}
    assert plus.zoning == "cover" and plus.zone_order == "tour" and plus.next_zone == "split"
    assert plus.carry_to_reach and plus.launch_reach == MEANCRFT_LAUNCH_REACH and plus.stall_takeover


@pytest.mark.parametrize("switch", SWITCHES, ids=lambda s: s.name)
def test_each_switch_changes_only_its_fields(switch):
    on = with_switches([switch.name])
    assert on.name == f"meancrft+{switch.name}"
    assert _differences(METHODS["meancrft"], on) == {"name": on.name, **switch.changes}
    assert method(on.name) == on
    assert switch.meaning and len(switch.meaning.splitlines()) == 1


def test_switch_names_compose_in_order():
    m = method("meancrft+zoning+zone_order")
    assert m.name == "meancrft+zoning+zone_order" and m.zoning == "cover" and m.zone_order == "tour"
    assert m.next_zone == "queue" and not m.carry_to_reach
    names = [s.name for s in SWITCHES]
    assert dataclasses.replace(method("meancrft+" + "+".join(names)), name="meancrft_plus") == METHODS["meancrft_plus"]


@pytest.mark.parametrize("name, message", [
    ("meancrft+warp", "unknown switch 'warp' of meancrft_plus; choose from"),
    ("meancrft_k1", "unknown method 'meancrft_k1'"),
])
def test_unknown_names_are_refused(name, message):
    with pytest.raises(ValueError, match=message):
        method(name)


def test_baselines_keep_their_definitions():
    iadrl, none = METHODS["iadrl"], METHODS["no_zones"]
    assert (iadrl.zoning, iadrl.next_zone, iadrl.n_ugvs, iadrl.n_uavs, iadrl.carry_to_reach) == (
        "per_target", "nearest", 1, 1, True)
    assert none.zoning == "single" and not none.carry_to_reach


# ------------------------------------------------------------------------------ behaviour
def _task(name, k=None, seed=0, num_envs=8):
    return MissionTask(MissionConfig(SEVERAL_ZONES, zone_radius=12.0, coalitions_per_zone=k, max_steps=1500), name,
                       num_envs=num_envs, seed=seed)


def test_the_paper_queue_serves_zones_in_service_order():
    task = _task("meancrft", k=1)
    o = task.orchestrator
    # Two groups (K = 1) take the first two zones of the densest-first order, then the next ones in turn.
    np.testing.assert_array_equal(np.sort(o.group_zone, axis=1), np.broadcast_to([0, 1], o.group_zone.shape))
    split = _task("meancrft+split", k=1).orchestrator
    assert (np.sort(split.group_zone, axis=1) != [0, 1]).any(), "the split gives the groups stretches, not a queue"


def test_the_paper_deploys_uavs_at_the_zone_and_plus_carries_them_to_reach():
    close = dataclasses.replace(with_switches(["carry_to_reach"]), launch_reach=4.0)
    task, reach = _task("meancrft", seed=1), _task(close, seed=1)
    for t in (task, reach):
        controllers = make_controllers("scripted", t)
        observation = t.observe()
        launched_far = False
        for _ in range(400):
            s = t.state
            carried, target = s.uav_status == CARRIED, s.uav_target >= 0
            gap = np.linalg.norm(s.uav_pos - np.take_along_axis(s.aerial_pos, np.maximum(s.uav_target, 0)[..., None], 1),
                                 axis=-1)
            launched_far |= bool((carried & target & s.uav_deployable & (gap > 8.0)).any())
            observation = t.step({g: controllers[g](observation[g]) for g in t.groups}).observation
        t.launched_far = launched_far
    assert task.launched_far, "deployed at the zone: UAVs take off farther than 8 m from their targets (the launch pad sits up to 2 m off the UGV)"
    assert not reach.launched_far, "carried to 4 m: none takes off farther than 8 m"


def test_no_zones_is_one_zone_at_the_targets_centroid_that_the_coalitions_travel_to():
    task = _task("no_zones", seed=2)
    s, o = task.state, task.orchestrator
    assert (o.zone_count == 1).all()
    for b in range(s.batch_size):
        targets = np.concatenate([s.ground_pos[b, s.ground_valid[b]], s.aerial_pos[b, s.aerial_valid[b]]])
        np.testing.assert_allclose(o.zone_centre[b, 0], targets.mean(axis=0))
    far = np.linalg.norm(s.ugv_pos - o.zone_stage[:, :1], axis=-1) > METHODS["no_zones"].arrival_distance
    assert far.any() and not o.ugv_arrived[far].any(), "the coalitions start by travelling to the zone"
    assert (o.ugv_zone == 0).all() and (o.ugv_zone != NO_ZONE).all()
    assert not (s.uav_status == FLYING).any(), "no UAV takes off at the depot"


@pytest.mark.parametrize("name", ["meancrft", "meancrft_plus", "no_zones"])
def test_scripted_missions_of_each_method_run_to_an_end(name):
    task = _task(name, seed=0)
    records = rollout(task, make_controllers("scripted", task))
    assert len(records) == 8
    assert 0.0 <= completion_rate(records) <= 1.0


def test_the_paper_page_lists_every_switch_with_its_meaning():
    from pathlib import Path

    page = (Path(__file__).resolve().parents[1] / "docs" / "paper.md").read_text()
    for s in SWITCHES:
        assert f"| mission | `{s.name}` |" in page and s.meaning in page, s.name


# ------------------------------------------------------------------------- hopeless episodes
def _frozen_rollout(stall_limit, max_steps=600):
    config = MissionConfig(SEVERAL_ZONES, zone_radius=12.0, max_steps=max_steps, stall_limit=stall_limit)
    task = MissionTask(config, "meancrft_plus", num_envs=4, seed=0)
    scripted = make_controllers("scripted", task)
    frozen = {"ugv": lambda o: np.zeros(o.shape[:2] + (2,)), "uav": scripted["uav"]}
    return rollout(task, frozen)


def test_an_episode_without_progress_ends_at_the_stall_limit_as_an_incomplete_one():
    stuck = _frozen_rollout(stall_limit=50)
    assert not stuck.completed.any(), "UGVs that never move complete nothing"
    assert (stuck.steps < 600).all() and (stuck.steps >= 50).all()
    waited = _frozen_rollout(stall_limit=None)
    assert (waited.steps == 600).all(), "without a stall limit they wait for the step limit"
    np.testing.assert_array_equal(stuck.targets_reached, waited.targets_reached)  # nothing was left to gain


def test_the_stall_limit_leaves_missions_that_progress_unchanged():
    def records(limit):
        config = MissionConfig(SEVERAL_ZONES, zone_radius=12.0, max_steps=1500, stall_limit=limit)
        task = MissionTask(config, "meancrft_plus", num_envs=8, seed=3)
        return rollout(task, make_controllers("scripted", task))

    a, b = records(1000), records(None)
    for name in ("completed", "steps", "targets_reached", "uavs_lost"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_a_bad_stall_limit_is_named():
    with pytest.raises(ValueError, match="stall_limit"):
        MissionTask(MissionConfig(SEVERAL_ZONES, stall_limit=0))

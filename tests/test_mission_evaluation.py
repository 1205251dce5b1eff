"""The mission's measurements and inputs: the metrics on hand-built records, determinism of an
evaluation (in one process or several), every method's config, bad input named, and the
TorchRL boundary (MissionEnv's specs)."""

import re

import numpy as np
import pytest
from torchrl.envs.utils import check_env_specs

from meancrft_rl.envs.mission import MissionEnv
from meancrft_rl.metrics import (METRIC_KEYS, EpisodeRecords, accuracy, collisions_per_1k, completion_rate,
                                 completion_time, mission_metrics, steps_per_episode, uavs_lost)
from meancrft_rl.mission import METHODS, MethodConfig, MissionConfig, MissionTask
from meancrft_rl.mission.config import method as resolve_method
from meancrft_rl.mission.evaluate import evaluate_methods, make_controllers
from meancrft_rl.mission.orchestrator import DONE, TRAVEL, WORK
from meancrft_rl.mission.scenario import MissionScenarioConfig

from conftest import BEFORE_TAKEOVER, ONE_ZONE, SEVERAL_ZONES


# ------------------------------------------------------------------- 6. metrics by hand
def _records():
    return EpisodeRecords(
        completed=np.array([True, False, True, False]),
        targets_reached=np.array([4, 2, 5, 0]),
        targets_total=np.array([4, 4, 5, 3]),
        collisions_agent_agent=np.array([1, 0, 2, 0]),
        collisions_agent_obstacle=np.array([0, 3, 1, 1]),
        steps=np.array([100, 300, 200, 300]),
        uavs_lost=np.array([0, 2, 0, 1]),
    )


def test_each_metric_against_hand_computed_values():
    r = _records()
    assert len(r) == 4
    assert completion_rate(r) == 0.5
    # 3 agent-agent and 5 agent-obstacle events in 4 episodes: 750 and 1250 per 1,000.
    assert collisions_per_1k(r) == {"agent_agent": 750.0, "agent_obstacle": 1250.0, "total": 2000.0}
    assert steps_per_episode(r) == 150.0  # (100 + 200) / 2: completed episodes only
    assert accuracy(r) == pytest.approx((1.0 + 0.5 + 1.0 + 0.0) / 4)  # 0.625
    assert completion_time(r, max_steps=500) == (100 + 500 + 200 + 500) / 4  # 325
    assert uavs_lost(r) == 0.75
    m = mission_metrics(r, max_steps=500)
    assert tuple(m) == METRIC_KEYS and set(m) == set(METRIC_KEYS)
    assert m == {"completion_rate": 0.5, "collisions_per_1k": {"agent_agent": 750.0, "agent_obstacle": 1250.0,
                                                               "total": 2000.0},
                 "steps_per_episode": 150.0, "steps_per_episode_std": pytest.approx(50 * 2 ** 0.5),  # sd of 100, 200
                 "accuracy": pytest.approx(0.625), "completion_time": 325.0,
                 "uavs_lost": 0.75, "episodes": 4}


def test_metrics_when_no_episode_completed():
    r = _records()
    r.completed = np.zeros(4, dtype=bool)
    assert completion_rate(r) == 0.0
    assert steps_per_episode(r) is None
    assert completion_time(r, max_steps=400) == 400.0
    assert accuracy(r) == pytest.approx(0.625), "accuracy does not depend on completion"
    assert mission_metrics(r, 400)["steps_per_episode"] is None and mission_metrics(r, 400)["steps_per_episode_std"] is None
    r.completed = np.array([True, False, False, False])   # one completed episode: a mean, no spread
    assert mission_metrics(r, 400)["steps_per_episode"] == 100.0 and mission_metrics(r, 400)["steps_per_episode_std"] is None


def test_records_from_info_and_bad_records():
    info = {"success": np.array([1, 0]), "targets_reached": np.array([3, 1]), "targets_total": np.array([3, 4]),
            "collisions_agent_agent": np.array([0, 1]), "collisions_agent_obstacle": np.array([2, 0]),
            "steps": np.array([10, 20]), "uavs_lost": np.array([0, 1]), "ignored": np.array([9, 9])}
    r = EpisodeRecords.from_info(info)
    assert r.completed.dtype == bool and r.completed.tolist() == [True, False]
    assert accuracy(r) == pytest.approx((1.0 + 0.25) / 2)
    with pytest.raises(ValueError, match=r"same length, got lengths \[2, 3\]"):
        EpisodeRecords(np.ones(2, bool), *[np.zeros(2)] * 5, np.zeros(3))
    empty = EpisodeRecords(*[np.zeros(0)] * 7)
    with pytest.raises(ValueError, match="no episodes"):
        mission_metrics(empty, 10)


# ------------------------------------------------------------------------- 7. determinism
def test_evaluation_is_deterministic_for_a_fixed_seed():
    config = MissionConfig(SEVERAL_ZONES, zone_radius=12.0, max_steps=600)
    a = evaluate_methods(config, [BEFORE_TAKEOVER, "iadrl"], "scripted", episodes=8, seed=3)
    b = evaluate_methods(config, [BEFORE_TAKEOVER, "iadrl"], "scripted", episodes=8, seed=3)
    assert a == b
    assert list(a) == [BEFORE_TAKEOVER, "iadrl"]
    for metrics in a.values():
        assert tuple(metrics) == METRIC_KEYS and metrics["episodes"] == 8
    c = evaluate_methods(config, [BEFORE_TAKEOVER, "iadrl"], "scripted", episodes=8, seed=4)
    assert any(a[m][k] != c[m][k] for m in a for k in METRIC_KEYS), "another seed gives other episodes"


def test_processes_side_by_side_give_the_metrics_of_one():
    """Each process draws every episode and flies its share; nothing is drawn once an episode runs."""
    config = MissionConfig(SEVERAL_ZONES, zone_radius=12.0, max_steps=300)
    one = evaluate_methods(config, [BEFORE_TAKEOVER, "no_zones"], "scripted", episodes=7, seed=3)
    for jobs in (2, 3):
        assert evaluate_methods(config, [BEFORE_TAKEOVER, "no_zones"], "scripted", episodes=7, seed=3, jobs=jobs) == one
    with pytest.raises(ValueError, match="jobs must be a positive integer, got 0"):
        evaluate_methods(config, ["iadrl"], "scripted", episodes=2, jobs=0)


def test_episode_records_concatenate_in_order():
    parts = [EpisodeRecords(np.array([True]), *[np.array([4])] * 6), EpisodeRecords(np.array([False, True]), *[np.array([5, 6])] * 6)]
    joined = EpisodeRecords.concatenate(parts)
    assert joined.completed.tolist() == [True, False, True] and joined.steps.tolist() == [4, 5, 6] and len(joined) == 3


# --------------------------------------------------------------- 8. configs and bad input
SMALL = MissionConfig(ONE_ZONE, zone_radius=25.0, max_steps=100)


@pytest.mark.parametrize("name", list(METHODS))
def test_every_method_validates_and_builds_a_task(name):
    config = METHODS[name]
    assert config.name == name
    assert config.validate() is config and resolve_method(name) is config
    task = MissionTask(SMALL, name, num_envs=3, seed=1)
    assert task.method is config
    assert task.state.n_ugvs == (ONE_ZONE.n_ugvs if config.n_ugvs is None else config.n_ugvs)
    assert task.state.n_uavs == (ONE_ZONE.n_uavs if config.n_uavs is None else config.n_uavs)
    obs = task.observe()
    assert obs["ugv"].shape == (3, task.state.n_ugvs, task.layouts["ugv"].dim)
    assert obs["uav"].shape == (3, task.state.n_uavs, task.layouts["uav"].dim)
    phases = task.info()["ugv_phase"]
    assert phases.shape == (3, task.state.n_ugvs)
    # Zoned methods start by travelling (a group left without a zone is done at once: meancrft_k1's
    # second group on this one-zone map); no_zones works where the vehicles stand.
    if config.zoning == "none":
        assert (phases == WORK).all()
    else:
        assert ((phases == TRAVEL) | (phases == DONE)).all() and (phases[:, 0] == TRAVEL).all()


def test_iadrl_uses_one_ugv_and_one_uav_on_the_same_map():
    config = MissionConfig(SEVERAL_ZONES, zone_radius=12.0)
    full = MissionTask(config, BEFORE_TAKEOVER, num_envs=4, seed=5)
    iadrl = MissionTask(config, "iadrl", num_envs=4, seed=5)
    assert (full.state.n_ugvs, full.state.n_uavs) == (2, 4)
    assert (iadrl.state.n_ugvs, iadrl.state.n_uavs) == (1, 1)
    for name in ("ground_pos", "ground_valid", "aerial_pos", "aerial_valid", "obstacle_pos", "obstacle_valid"):
        np.testing.assert_array_equal(getattr(iadrl.state, name), getattr(full.state, name), err_msg=name)
    np.testing.assert_array_equal(iadrl.state.ugv_pos[:, 0], full.state.ugv_pos[:, 0])
    assert iadrl.state.uav_carrier.tolist() == [[0]] * 4
    # Per-target zones: six targets, six zones.
    assert iadrl.orchestrator.zone_count.tolist() == [6] * 4


@pytest.mark.parametrize("build, message", [
    (lambda: MissionTask(SMALL, "qmix"), "unknown method 'qmix'"),
    (lambda: MissionTask(SMALL, MethodConfig("grid", zoning="grid")), "zoning must be one of .*, got 'grid'"),
    (lambda: MissionTask(SMALL, MethodConfig(next_zone="random")), "next_zone must be one of .*, got 'random'"),
    (lambda: MissionTask(SMALL, MethodConfig(n_ugvs=0)), "n_ugvs must be an integer >= 1, got 0"),
    (lambda: MissionTask(SMALL, MethodConfig(coalitions_per_zone=True)), "coalitions_per_zone must be an integer >= 1, got True"),
    (lambda: MissionTask(MissionConfig(ONE_ZONE, zone_radius=-5.0)), "zone_radius must be a positive finite number"),
    (lambda: MissionTask(MissionConfig(ONE_ZONE, zone_radius=float("nan"))), "zone_radius must be a positive finite"),
    (lambda: MissionTask(MissionConfig(ONE_ZONE, coalitions_per_zone=0)),
     re.escape("coalitions_per_zone (K) must be an integer >= 1, got 0")),
    (lambda: MissionTask(MissionConfig(ONE_ZONE, max_steps=0)), "max_steps must be a positive integer"),
    (lambda: MissionTask(MissionConfig(ONE_ZONE, max_steps=True)), "max_steps must be a positive integer, got True"),
    (lambda: MissionTask(MissionConfig(ONE_ZONE, zone_radius=True)), "zone_radius must be a positive finite number, got True"),
    (lambda: MissionTask(MissionConfig(MissionScenarioConfig(n_ugvs=1, n_uavs=5))),
     "n_uavs=5 is more than the UGVs can carry: 1 UGVs x capacity 4 = 4"),
    (lambda: MissionScenarioConfig(n_ugvs=2, n_uavs=9).validate(), "n_uavs=9 is more than the UGVs can carry"),
    (lambda: MissionTask(SMALL, num_envs=0), "num_envs"),
    (lambda: evaluate_methods(SMALL, ["meancrft"], "scripted", episodes=0), "episodes must be a positive integer"),
    (lambda: evaluate_methods(SMALL, [], "scripted", episodes=1), "no methods to evaluate"),
    (lambda: make_controllers("random", MissionTask(SMALL)), "unknown controller 'random'"),
])
def test_bad_mission_input_names_the_problem(build, message):
    with pytest.raises(ValueError, match=message):
        build()


@pytest.mark.parametrize("group", ["ugv", "uav"])
def test_nan_actions_are_rejected_and_never_enter_the_state(group):
    task = MissionTask(SMALL, num_envs=2, seed=0)
    before = task.state.copy()
    actions = {g: np.zeros((2, task.n_agents(g), 2)) for g in task.groups}
    actions[group][1, 0, 0] = np.nan
    with pytest.raises(ValueError, match=f"{group} action contains NaN or infinite values"):
        task.step(actions)
    np.testing.assert_array_equal(task.state.ugv_pos, before.ugv_pos)
    np.testing.assert_array_equal(task.state.uav_pos, before.uav_pos)
    assert task.state.steps.tolist() == [0, 0]
    with pytest.raises(ValueError, match=r"ugv action must have shape \(2, 2, 2\)"):
        task.step({"ugv": np.zeros((2, 3, 2)), "uav": np.zeros((2, 4, 2))})


# --------------------------------------------------------------------------- 9. MissionEnv
@pytest.mark.parametrize("name", list(METHODS))
def test_mission_env_specs(name):
    env = MissionEnv(SMALL, name, num_envs=2, seed=0)
    check_env_specs(env)
    td = env.reset()
    n_ugvs = 1 if name == "iadrl" else 2
    assert td["info", "ugv_phase"].shape == (2, n_ugvs)
    assert td["info", "ugv_zone"].shape == (2, n_ugvs)
    assert td["info", "zones_total"].shape[0] == 2
    assert td["ugv", "observation"].shape[:2] == (2, n_ugvs)
    assert env.group_map["uav"] == [f"uav_{i}" for i in range(1 if name == "iadrl" else 4)]

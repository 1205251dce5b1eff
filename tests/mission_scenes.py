"""Hand-built scenes inside a mission: one UGV, aerial targets only, one zone, nothing in the way
(test_mission.py and test_mission_losses.py edit them by hand)."""

import numpy as np

from meancrft_rl.mission import MissionConfig, MissionTask
from meancrft_rl.mission.scenario import MissionScenarioConfig
from meancrft_rl.world import FLYING

from conftest import BEFORE_TAKEOVER

# Hand-built scenes inside a mission: one UGV, aerial targets only, one zone, nothing in the way.
HAND = dict(world_size=120.0, n_ugvs=1, n_targets=2, aerial_fraction=1.0, n_clusters=1, cluster_radius=8.0,
            obstacles_per_cluster=0, terrain_per_cluster=0)


def hand_mission(n_uavs, max_steps=300, seed=0, aerial_fraction=1.0):
    """A one-UGV mission of one zone; the UGV is put on the whole-metre point P next to the
    zone's staging point (so it has arrived). Returns the task, P and ``u``, the x axis toward
    the world's centre (offsets along ``u`` stay inside the world, and whole-metre positions
    moved by whole-metre steps keep the hand-computed distances exact)."""
    scenario = MissionScenarioConfig(n_uavs=n_uavs, **{**HAND, "aerial_fraction": aerial_fraction})
    task = MissionTask(MissionConfig(scenario, max_steps=max_steps), BEFORE_TAKEOVER, num_envs=1, seed=seed)
    o = task.orchestrator
    assert o.zone_count.tolist() == [1]
    P = np.round(o.zone_stage[0, 0])
    assert np.linalg.norm(P - o.zone_stage[0, 0]) < o.method.arrival_distance
    task.state.ugv_pos[0, 0] = P
    u = np.array([-1.0 if P[0] > 0 else 1.0, 0.0])
    return task, P, u


def fly(s, a, pos, battery, returning, landing=0):
    s.uav_status[0, a] = FLYING
    s.uav_carrier[0, a] = -1
    s.uav_landing[0, a] = landing
    s.uav_pos[0, a] = pos
    s.uav_battery[0, a] = battery
    s.uav_returning[0, a] = returning


def settle(task):
    """After editing the state by hand: geometry, assignment and orchestration again."""
    task.world.refresh()
    task.world.reassign(np.ones(task.num_envs, dtype=bool))
    task.orchestrator.update()

"""Mission controllers: the stall recovery's rule on hand-built observations, its state across
finished episodes leaving the batch, and missions that only the recovery completes."""

import numpy as np
import pytest

from meancrft_rl.mission import MissionConfig, MissionTask
from meancrft_rl.mission.controllers import StallRecovery
from meancrft_rl.mission.evaluate import make_controllers, rollout
from meancrft_rl.metrics import completion_rate
from meancrft_rl.world import ScenarioConfig, UGVTask
from meancrft_rl.mission.scenario import MissionScenarioConfig

LAYOUT = UGVTask.observation_layout(ScenarioConfig(n_ugvs=2, n_ground_targets=2, n_obstacles=1, n_terrain=1))
PRIMARY, FALLBACK = np.array([0.5, 0.0]), np.array([0.0, -1.0])


def _recovery(**kwargs) -> StallRecovery:
    return StallRecovery(lambda o: np.broadcast_to(PRIMARY, o.shape[:2] + (2,)).copy(),
                         lambda o: np.broadcast_to(FALLBACK, o.shape[:2] + (2,)).copy(), LAYOUT,
                         max_speed=1.0, dt=1.0, **kwargs)


def _observation(velocity, has_goal) -> np.ndarray:
    """``[1, n, dim]`` observations: agent ``i`` moved ``velocity[i]`` (m/s) and holds a goal when ``has_goal[i]``."""
    o = np.zeros((1, len(velocity), LAYOUT.dim), np.float32)
    o[0, :, LAYOUT.slice("self_velocity")] = velocity
    goal = LAYOUT["assigned_target"]
    o[0, :, goal.start + goal.fields.index("has_target")] = has_goal
    return o


def _drivers(actions) -> list[str]:
    return ["fallback" if np.allclose(a, FALLBACK) else "primary" for a in actions]


def test_a_stalled_agent_with_a_goal_is_driven_by_the_fallback_for_hold_steps():
    recovery = _recovery(window=4, metres=2.0, hold=3)
    # Agent 0 creeps (0.3 m/s: 1.2 m over 4 steps, below 2 m) toward its goal; agent 1 creeps
    # without a goal; agent 2 moves 0.6 m/s (2.4 m over 4 steps).
    o = _observation([[0.3, 0.0], [0.3, 0.0], [0.6, 0.0]], [1, 0, 1])
    history = [_drivers(recovery(o)[0]) for _ in range(12)]
    agent = list(zip(*history))
    # An observation shows the previous step's move: judged on the 5th (4 moves), 3 fallback
    # steps, then judged again on 4 moves of the primary's own.
    assert agent[0] == ("primary",) * 4 + ("fallback",) * 3 + ("primary",) * 4 + ("fallback",)
    assert agent[1] == ("primary",) * 12
    assert agent[2] == ("primary",) * 12


def test_moves_are_read_in_metres_from_the_velocity_scale():
    # At 2 m/s top speed, 0.3 of it for 4 steps is 2.4 m: not a stall.
    recovery = StallRecovery(lambda o: np.zeros(o.shape[:2] + (2,)), lambda o: np.ones(o.shape[:2] + (2,)), LAYOUT,
                             max_speed=2.0, dt=1.0, window=4, metres=2.0, hold=3)
    o = _observation([[0.3, 0.0]], [1])
    assert all(np.allclose(recovery(o), 0.0) for _ in range(8))


def test_back_and_forth_is_a_stall():
    recovery = _recovery(window=4, metres=2.0, hold=2)
    forward, back = _observation([[1.0, 0.0]], [1]), _observation([[-1.0, 0.0]], [1])
    drivers = [_drivers(recovery(o)[0])[0] for o in (forward, back, forward, back, forward, back)]
    assert drivers == ["primary"] * 4 + ["fallback"] * 2


def test_keep_follows_the_envs_left_in_the_batch():
    recovery = _recovery(window=3, metres=2.0, hold=5)
    stalled, moving = _observation([[0.0, 0.0]], [1]), _observation([[1.0, 0.0]], [1])
    both = np.concatenate([moving, stalled])  # env 0 moves, env 1 stalls
    for _ in range(4):
        actions = recovery(both)
    assert _drivers(actions[:, 0]) == ["primary", "fallback"]
    recovery.keep(np.array([False, True]))  # env 0's episode ended
    assert _drivers(recovery(stalled)[:, 0]) == ["fallback"]


@pytest.mark.parametrize("kwargs, message", [
    (dict(window=0), "StallRecovery.window must be an integer >= 1"),
    (dict(hold=1.5), "StallRecovery.hold must be an integer >= 1"),
    (dict(metres=-1.0), "StallRecovery.metres must be > 0"),
])
def test_bad_recovery_settings_name_the_problem(kwargs, message):
    with pytest.raises(ValueError, match=message):
        _recovery(**kwargs)


SMALL_MISSION = MissionConfig(MissionScenarioConfig(world_size=120.0, n_ugvs=2, n_uavs=4, n_targets=4, n_clusters=1,
                                                   cluster_radius=8.0, obstacles_per_cluster=(0, 1), terrain_per_cluster=0),
                              max_steps=600)


def _small_missions(num_envs: int, faulty: dict, recover):
    """Records of ``num_envs`` small missions driven by the scripted controller, except that
    ``faulty`` maps a group to ``(task, scripted controllers) -> controller`` replacing it
    (``meancrft_plus`` without the stall takeover, which would hand a frozen coalition's zone on)."""
    task = MissionTask(SMALL_MISSION, "meancrft+zoning+zone_order+split+carry_to_reach", num_envs=num_envs, seed=0)
    scripted = make_controllers("scripted", task)
    controllers = {g: faulty[g](task, scripted) if g in faulty else scripted[g] for g in task.groups}
    return rollout(task, make_controllers(controllers, task, recover))


def test_a_ugv_controller_that_never_moves_completes_only_with_the_recovery():
    frozen = {"ugv": lambda task, scripted: lambda o: np.zeros(o.shape[:2] + (2,))}

    def completion(recover):
        return completion_rate(_small_missions(6, frozen, recover))

    assert completion(()) == 0.0
    assert completion(("ugv",)) == 1.0
    with pytest.raises(ValueError, match=r"recover names groups the mission does not have: \['tank'\]"):
        make_controllers("scripted", MissionTask(SMALL_MISSION), ("tank",))


def test_uavs_that_hover_short_of_their_goal_are_landed_by_the_recovery():
    # The learned UAVs' failure: hovering a few metres from the UGV they should land on until the
    # battery is empty. This UAV controller stops wherever its goal is near (a target or a UGV).
    def hovering(task, scripted):
        goal = task.layouts["uav"]["assigned_target"]
        gap = goal.start + goal.fields.index("gap")
        return lambda o: np.where((o[..., gap] < 0.1)[..., None], 0.0, scripted["uav"](o))

    def outcome(recover):
        records = _small_missions(12, {"uav": hovering}, recover)
        return completion_rate(records), int(records.uavs_lost.sum())

    completion, lost = outcome(())
    assert completion == 0.0 and lost > 0
    assert outcome(("uav",)) == (1.0, 0)
    assert outcome(("ugv", "uav")) == (1.0, 0)


def test_a_model_runs_only_in_envs_where_its_group_is_observed():
    """The mission leaves a group's observations at zero where it does not act (carried UAVs):
    those envs get zero actions without a forward pass, the others the model's own actions."""
    from meancrft_rl.algos import MAPPO
    from meancrft_rl.envs import UGVEnv
    from meancrft_rl.mission.controllers import ModelController

    class Counting:
        def __init__(self, model):
            self.model, self.rows = model, []
            self.spec, self.group, self.config, self.device = model.spec, model.group, model.config, model.device

        def predict(self, batch, deterministic=True):
            self.rows.append(len(batch))
            return self.model.predict(batch, deterministic=deterministic)

    model = MAPPO(UGVEnv(num_envs=2, n_ugvs=2), "ugv", verbose=0)
    counting = Counting(model)
    observation = np.random.default_rng(0).normal(size=(5, 3, model.spec.observation_dim)).astype(np.float32)
    observation[[1, 3]] = 0.0
    action = ModelController(counting)(observation)
    assert counting.rows == [3 * 2]  # 3 acting envs, 2 blocks of the model's 2 agents each for 3 mission agents
    assert (action[[1, 3]] == 0).all()
    np.testing.assert_allclose(action[[0, 2, 4]], ModelController(model)(observation[[0, 2, 4]]), atol=1e-6)
    assert not np.allclose(action[[0, 2, 4]], 0)


def test_a_fixed_slot_model_refuses_a_mission_layout_of_other_scales():
    from meancrft_rl.algos import MAPPO
    from meancrft_rl.envs import UGVEnv
    from meancrft_rl.mission.controllers import ModelController
    from meancrft_rl.world import PhysicsConfig

    model = MAPPO(UGVEnv(num_envs=2), "ugv", verbose=0)
    ModelController(model, UGVEnv(num_envs=2).observation_layout("ugv"))  # its own layout: accepted
    finer = UGVEnv(num_envs=2, physics=PhysicsConfig(clearance_range=3.0)).observation_layout("ugv")
    with pytest.raises(ValueError, match=r"cannot act in this mission: .*5 m per unit.*3 m per unit"):
        ModelController(model, finer)

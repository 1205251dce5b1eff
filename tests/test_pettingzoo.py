"""PettingZoo adapter: API compliance, names, spaces, errors, episode end, determinism."""

import numpy as np
import pytest
import torch

torch.set_num_threads(1)

from pettingzoo.test import parallel_api_test  # noqa: E402

from meancrft_rl.envs import UAVEnv, UGVEnv  # noqa: E402
from meancrft_rl.envs.pettingzoo import MeancrftParallelEnv, uav_parallel_env, ugv_parallel_env  # noqa: E402
from meancrft_rl.policies.scripted import scripted_actions  # noqa: E402
from meancrft_rl.world import INFO_KEYS, RewardConfig, ScenarioConfig, UGVTask  # noqa: E402


@pytest.mark.parametrize("make, kwargs", [
    (ugv_parallel_env, dict(max_steps=30)),
    (ugv_parallel_env, dict(n_ugvs=3, n_targets=(1, 3), n_obstacles=(0, 3), n_terrain=0, max_steps=25, seed=4)),
    (uav_parallel_env, dict(n_ugvs=1, n_uavs=2, n_targets=2, max_steps=30)),
    (uav_parallel_env, dict(n_ugvs=2, n_uavs=5, n_targets=(2, 5), n_obstacles=(0, 3), max_steps=25, seed=2)),
])
def test_parallel_api(make, kwargs):
    env = make(**kwargs)
    parallel_api_test(env, num_cycles=kwargs["max_steps"] + 5)


def test_agent_names_and_spaces():
    ugv = ugv_parallel_env(n_ugvs=3)
    uav = uav_parallel_env(n_ugvs=2, n_uavs=4)
    assert ugv.possible_agents == ["ugv_0", "ugv_1", "ugv_2"]
    assert uav.possible_agents == ["uav_0", "uav_1", "uav_2", "uav_3"]
    assert ugv.agents == [] and uav.agents == []  # until reset
    for env, group in ((ugv, "ugv"), (uav, "uav")):
        observations, infos = env.reset(seed=1)
        assert env.agents == env.possible_agents
        dim = env.task.layouts[group].dim
        for agent in env.agents:
            space = env.observation_space(agent)
            assert space is env.observation_space(agent)
            assert space.shape == (dim,) and space.dtype == np.float32
            assert space.contains(observations[agent])
            action_space = env.action_space(agent)
            assert action_space is env.action_space(agent)
            assert action_space.shape == (2,) and action_space.dtype == np.float32
            assert (action_space.low == -1).all() and (action_space.high == 1).all()
        assert env.state().shape == env.state_space.shape == (dim * len(env.possible_agents),)


def test_observations_lie_in_their_box_under_random_play():
    """Pushes make the displacement exceed max speed; the observation still stays in [-1, 1]."""
    env = uav_parallel_env(n_ugvs=2, n_uavs=4, max_steps=40)
    rng = np.random.default_rng(0)
    observations, _ = env.reset(seed=0)
    for _ in range(40):
        for agent, obs in observations.items():
            assert env.observation_space(agent).contains(obs)
        observations, *_ = env.step({a: rng.uniform(-1, 1, 2) for a in env.agents})


def test_infos_are_python_scalars():
    env = uav_parallel_env(n_ugvs=1, n_uavs=2, max_steps=10)
    _, infos = env.reset(seed=0)
    _, _, _, _, infos = env.step({a: np.zeros(2) for a in env.agents})
    for agent, info in infos.items():
        assert set(INFO_KEYS) <= set(info) and {"x", "y", "battery", "status"} <= set(info)
        for key, value in info.items():
            assert type(value) in (int, float, bool), (agent, key, type(value))
        assert info["targets_total"] == env.task.info()["targets_total"][0]
    ugv_infos = ugv_parallel_env().reset(seed=0)[1]
    assert "battery" not in ugv_infos["ugv_0"] and {"x", "y"} <= set(ugv_infos["ugv_0"])


def test_action_errors_name_the_agent():
    env = ugv_parallel_env(n_ugvs=2)
    with pytest.raises(RuntimeError, match="reset"):
        env.step({"ugv_0": np.zeros(2), "ugv_1": np.zeros(2)})
    env.reset(seed=0)
    with pytest.raises(ValueError, match="ugv_1"):
        env.step({"ugv_0": np.zeros(2)})
    with pytest.raises(ValueError, match="ugv_0.*shape"):
        env.step({"ugv_0": np.zeros(3), "ugv_1": np.zeros(2)})
    with pytest.raises(ValueError, match="ugv_1.*NaN"):
        env.step({"ugv_0": np.zeros(2), "ugv_1": np.array([np.nan, 0.0])})
    with pytest.raises(ValueError, match="ugv_7"):
        env.step({"ugv_0": np.zeros(2), "ugv_1": np.zeros(2), "ugv_7": np.zeros(2)})
    # Nothing bad reached the state: the env still steps.
    obs, *_ = env.step({"ugv_0": np.zeros(2), "ugv_1": np.ones(2)})
    assert all(np.isfinite(o).all() for o in obs.values())


def test_construction_errors():
    with pytest.raises(ValueError, match="num_envs"):
        MeancrftParallelEnv(UGVEnv(num_envs=2).task)
    with pytest.raises(ValueError, match="num_envs"):
        ugv_parallel_env(num_envs=4)
    with pytest.raises(TypeError, match="Task"):
        MeancrftParallelEnv(object())
    with pytest.raises(ValueError, match="render_mode"):
        ugv_parallel_env(render_mode="human")
    # A TorchRL env or a bare task both work.
    assert MeancrftParallelEnv(UAVEnv(num_envs=1, n_uavs=2)).possible_agents == ["uav_0", "uav_1"]
    task = UGVTask(ScenarioConfig(n_ugvs=1, n_ground_targets=1), RewardConfig(), num_envs=1)
    assert MeancrftParallelEnv(task).possible_agents == ["ugv_0"]


def test_truncation_empties_agents():
    env = uav_parallel_env(n_ugvs=1, n_uavs=2, max_steps=5)
    env.reset(seed=0)
    for t in range(5):
        assert env.agents == ["uav_0", "uav_1"]
        _, _, terminations, truncations, _ = env.step({a: np.zeros(2) for a in env.agents})
    assert all(truncations.values()) and not any(terminations.values())
    assert env.agents == []
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})
    env.reset()
    assert env.agents == ["uav_0", "uav_1"]


def test_termination_empties_agents():
    env = ugv_parallel_env(n_ugvs=2, n_targets=1, n_obstacles=1, n_terrain=0, max_steps=200)
    layout = env.task.layouts["ugv"]
    observations, _ = env.reset(seed=3)
    for _ in range(200):
        actions = {a: scripted_actions(o, layout) for a, o in observations.items()}
        observations, _, terminations, truncations, infos = env.step(actions)
        if not env.agents:
            break
    assert all(terminations.values()) and not any(truncations.values())
    assert infos["ugv_0"]["targets_reached"] == infos["ugv_0"]["targets_total"] == 1
    assert env.agents == []


def _rollout(env, seed, steps):
    rng = np.random.default_rng(123)
    out = []
    observations, _ = env.reset(seed=seed)
    out.append(("reset", observations))
    for _ in range(steps):
        if not env.agents:
            observations, _ = env.reset()
            out.append(("reset", observations))
        actions = {a: rng.uniform(-1.2, 1.2, 2).astype(np.float32) for a in env.agents}
        observations, rewards, terminations, truncations, infos = env.step(actions)
        out.append((observations, rewards, terminations, truncations, {a: infos[a] for a in infos}))
    return out


@pytest.mark.parametrize("make, kwargs", [
    (uav_parallel_env, dict(n_ugvs=2, n_uavs=4, n_targets=(2, 4), n_obstacles=(1, 3), max_steps=40)),
    (ugv_parallel_env, dict(n_ugvs=3, n_targets=(1, 4), n_obstacles=(1, 4), n_terrain=(0, 2), max_steps=40)),
])
def test_seeded_determinism(make, kwargs):
    """Same reset seed and action sequence -> identical episodes over 250 steps with resets,
    whatever the constructor seed."""
    a = _rollout(make(seed=0, **kwargs), seed=11, steps=250)
    b = _rollout(make(seed=99, **kwargs), seed=11, steps=250)
    assert sum(1 for x in a if x[0] == "reset") >= 3
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert len(x) == len(y)
        for dx, dy in zip(x, y):
            if isinstance(dx, str):
                assert dx == dy
                continue
            assert dx.keys() == dy.keys()
            for agent in dx:
                np.testing.assert_array_equal(dx[agent], dy[agent])
    c = _rollout(make(seed=0, **kwargs), seed=12, steps=5)
    assert not np.array_equal(c[0][1][next(iter(c[0][1]))], a[0][1][next(iter(a[0][1]))])


def test_render_rgb_array():
    assert ugv_parallel_env().render() is None
    env = uav_parallel_env(n_ugvs=1, n_uavs=2, max_steps=10, render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    assert first.dtype == np.uint8 and first.ndim == 3 and first.shape[2] == 3 and first.shape[0] > 100
    env.step({a: np.array([1.0, 0.0]) for a in env.agents})
    env.step({a: np.array([1.0, 0.0]) for a in env.agents})
    second = env.render()
    assert second.shape == first.shape and (second != first).any()
    env.close()


def test_torchrl_pettingzoo_wrapper():
    """SPEC 5: algorithms train on any PettingZoo ParallelEnv through TorchRL's wrapper; ours too."""
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper
    from torchrl.envs.utils import check_env_specs

    env = PettingZooWrapper(uav_parallel_env(n_ugvs=1, n_uavs=2, max_steps=8), use_mask=False)
    check_env_specs(env)
    rollout = env.rollout(20, break_when_any_done=True)
    assert rollout["uav", "observation"].shape[-2:] == (2, env.observation_spec["uav", "observation"].shape[-1])
    assert rollout["next", "done"][-1].all()


@pytest.mark.parametrize("method", ["meancrft", "iadrl"])
def test_mission_parallel_env(method):
    from meancrft_rl.envs.pettingzoo import mission_parallel_env
    from meancrft_rl.mission import MissionConfig

    env = mission_parallel_env(config=MissionConfig(max_steps=40), method=method, render_mode="rgb_array")
    n_ugvs, n_uavs = (1, 1) if method == "iadrl" else (2, 8)
    assert env.possible_agents == [f"ugv_{i}" for i in range(n_ugvs)] + [f"uav_{i}" for i in range(n_uavs)]
    parallel_api_test(env, num_cycles=45)
    env.reset(seed=0)
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8

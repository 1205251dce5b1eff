"""TorchRL boundary: specs, resets, seeding, observation layout, demos."""

import logging

import numpy as np
import pytest
import torch
from torchrl.envs.utils import check_env_specs

from meancrft_rl.envs import UAVEnv, UGVEnv, load_demos, record_ugv_demos
from meancrft_rl.policies import ScriptedPolicy


@pytest.mark.parametrize("kwargs", [
    dict(n_ugvs=1, n_targets=1, n_obstacles=1),
    dict(n_ugvs=4, n_targets=20, n_obstacles=6, n_terrain=3),
    dict(n_ugvs=3, n_targets=(1, 20), n_obstacles=(1, 6), n_terrain=(0, 2)),
])
def test_ugv_env_specs(kwargs):
    env = UGVEnv(num_envs=3, **kwargs)
    check_env_specs(env)
    td = env.reset()
    assert td["ugv", "observation"].shape == (3, kwargs["n_ugvs"], env.observation_layout("ugv").dim)
    assert env.full_action_spec["ugv", "action"].shape == (3, kwargs["n_ugvs"], 2)
    assert env.group_map["ugv"] == [f"ugv_{i}" for i in range(kwargs["n_ugvs"])]


@pytest.mark.parametrize("kwargs", [
    dict(n_ugvs=1, n_uavs=2, n_targets=1, n_obstacles=1),
    dict(n_ugvs=4, n_uavs=16, n_targets=20, n_obstacles=6),
    dict(n_ugvs=2, n_uavs=8, n_targets=(1, 10), n_obstacles=(1, 6)),
])
def test_uav_env_specs(kwargs):
    env = UAVEnv(num_envs=3, **kwargs)
    check_env_specs(env)
    assert env.reset()["uav", "observation"].shape == (3, kwargs["n_uavs"], env.observation_layout("uav").dim)


def test_done_keys_at_root_and_per_group():
    env = UGVEnv(num_envs=2, n_ugvs=3)
    keys = set(env.done_keys)
    assert {"done", "terminated", "truncated", ("ugv", "done"), ("ugv", "terminated"), ("ugv", "truncated")} <= keys
    assert env.full_reward_spec["ugv", "reward"].shape == (2, 3, 1)


def test_rollout_resets_finished_envs_only():
    env = UGVEnv(num_envs=4, max_steps=10, seed=0)
    td = env.rollout(25, break_when_any_done=False)
    steps = td["next", "info", "steps"][..., 0]
    done = td["next", "done"][..., 0]
    assert (steps[:, 0] == 1).all() and steps.max() == 10
    # A finished env starts again from step 1; the others keep counting.
    expected = torch.where(done[:, :-1], 1, steps[:, :-1] + 1)
    assert torch.equal(steps[:, 1:], expected)
    # Truncated exactly at the step limit, unless the episode terminated there.
    truncated, terminated = td["next", "truncated"][..., 0], td["next", "terminated"][..., 0]
    assert torch.equal(truncated, (steps == 10) & ~terminated)
    assert truncated.any(), "some episodes hit the limit with random actions"


def test_set_seed_makes_rollouts_repeatable():
    a, b = UGVEnv(num_envs=4), UGVEnv(num_envs=4)
    a.set_seed(7), b.set_seed(7)
    policy_a, policy_b = ScriptedPolicy(a, "ugv"), ScriptedPolicy(b, "ugv")
    ra = a.rollout(60, policy_a, break_when_any_done=False)
    rb = b.rollout(60, policy_b, break_when_any_done=False)
    assert torch.equal(ra["next", "ugv", "observation"], rb["next", "ugv", "observation"])
    assert torch.equal(ra["next", "ugv", "reward"], rb["next", "ugv", "reward"])


def test_observation_layout_covers_the_vector_and_stays_bounded():
    env = UAVEnv(num_envs=16, n_uavs=4, n_targets=4, n_obstacles=2, seed=0)
    layout = env.observation_layout("uav")
    names = [b.name for b in layout.blocks]
    assert names[:3] == ["self_position", "self_velocity", "assigned_target"]
    assert layout.blocks[-1].stop == layout.dim == env.full_observation_spec["uav", "observation"].shape[-1]
    td = env.rollout(40, ScriptedPolicy(env, "uav"), break_when_any_done=False)
    obs = td["next", "uav", "observation"]
    assert obs.abs().max() <= 1.0 + 1e-6, "every entry is scaled and clipped"
    parts = layout.split(obs.numpy())
    assert set(np.unique(parts["assigned_target"][..., 3])) <= {0.0, 1.0}
    assert (parts["status"][..., 1] >= 0).all()


def test_far_targets_give_unit_directions():
    env = UGVEnv(num_envs=1, zone_radius=200.0, n_targets=1, seed=1)
    obs = env.reset()["ugv", "observation"][0].numpy()
    layout = env.observation_layout("ugv")
    target = obs[:, layout.slice("targets")]  # one target: the first slot
    task = env.task
    dist = np.linalg.norm(task.state.ground_pos[0, 0] - task.state.ugv_pos[0], axis=-1)
    far = dist > 3 + task.physics.sensing_range
    assert far.any()
    np.testing.assert_allclose(np.linalg.norm(target[far, :2], axis=-1), 1.0, atol=1e-6)
    np.testing.assert_allclose(target[far, 2], 1.0)


def test_info_entries_need_no_private_access():
    env = UGVEnv(num_envs=8, seed=0)
    td = env.rollout(100, ScriptedPolicy(env, "ugv"), break_when_any_done=True)
    info = td["next", "info"][:, -1]
    assert info["targets_total"].eq(2).all()
    assert {"success", "collisions_ugv_obstacle", "uavs_lost", "steps", "ugv_position"} <= set(info.keys())


def test_demos_round_trip_and_replay(tmp_path):
    ugv_env = UGVEnv(num_envs=4, n_ugvs=2, max_steps=80, seed=0)
    path = tmp_path / "demos.npz"
    demos = record_ugv_demos(ugv_env, ScriptedPolicy(ugv_env, "ugv"), episodes=6, path=path)
    assert demos.shape == (6, 81, 2, 2)
    np.testing.assert_array_equal(load_demos(path), demos)
    # After its episode ends a UGV holds its last position.
    assert np.allclose(demos[:, -1], demos[:, -2])
    env = UAVEnv(num_envs=2, n_ugvs=2, ugv_demos=path, max_steps=30, seed=0)
    start = env.reset()["info", "ugv_position"].numpy()
    assert any(np.allclose(start[b], d[0], atol=1e-5) for b in range(2) for d in demos)


def test_demos_are_checked(tmp_path):
    with pytest.raises(ValueError, match="hold 3 UGVs but the scenario has n_ugvs=2"):
        UAVEnv(n_ugvs=2, ugv_demos=np.zeros((1, 5, 3, 2)))
    with pytest.raises(ValueError, match=r"shape \[episodes, T, n_ugvs, 2\]"):
        UAVEnv(n_ugvs=2, ugv_demos=np.zeros((5, 2, 2)))
    with pytest.raises(ValueError, match="NaN"):
        UAVEnv(n_ugvs=1, n_uavs=2, ugv_demos=np.full((1, 5, 1, 2), np.nan))
    with pytest.raises(ValueError, match="leave the arena"):
        UAVEnv(n_ugvs=1, n_uavs=2, ugv_demos=np.full((1, 5, 1, 2), 100.0))
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(ValueError, match="not a UGV demo file"):
        UAVEnv(n_ugvs=1, n_uavs=2, ugv_demos=tmp_path / "other.npz")


def test_scripted_path_is_announced_once(caplog):
    with caplog.at_level(logging.INFO, logger="meancrft_rl"):
        env = UAVEnv(num_envs=2)
        env.rollout(5)
    assert sum("scripted" in r.message for r in caplog.records) == 1


def test_env_rejects_nan_actions():
    env = UGVEnv(num_envs=2)
    td = env.reset()
    td["ugv", "action"] = torch.full((2, 2, 2), float("nan"))
    with pytest.raises(ValueError, match="NaN or infinite"):
        env.step(td)


@pytest.mark.parametrize("env_cls, group, kwargs", [
    (UGVEnv, "ugv", {}), (UGVEnv, "ugv", dict(n_ugvs=3, n_targets=(1, 6), n_obstacles=(1, 6), n_terrain=(0, 2))),
    (UAVEnv, "uav", {}), (UAVEnv, "uav", dict(n_uavs=8, n_targets=(2, 10), n_obstacles=(1, 6))),
])
def test_layout_of_a_scenario_without_building_the_env(env_cls, group, kwargs):
    from meancrft_rl.world import UAVTask, UGVTask

    task_cls = {"ugv": UGVTask, "uav": UAVTask}[group]
    layout = task_cls.observation_layout(env_cls.scenario(**kwargs, num_envs=3, max_steps=7))
    assert layout == env_cls(num_envs=2, **kwargs).observation_layout(group)


@pytest.mark.parametrize("chosen, seen", [(None, "1"), ("0", "0"), ("1", "1")])
def test_import_asks_pytorch_for_huge_pages_unless_the_user_chose(chosen, seen):
    """Rollouts stack hundreds of MB per call; PyTorch backs them with 2 MB pages only when
    THP_MEM_ALLOC_ENABLE is set before its first allocation, so importing the package sets it,
    and a value the user set wins."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "THP_MEM_ALLOC_ENABLE"}
    if chosen is not None:
        env["THP_MEM_ALLOC_ENABLE"] = chosen
    code = "import os, torch, meancrft_rl; print(os.environ['THP_MEM_ALLOC_ENABLE'])"
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert done.stdout.strip() == seen

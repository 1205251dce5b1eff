"""Episode collection, the rollout job and atomic writes."""

import json
import os

import numpy as np
import torch
import pytest

from hydra import compose, initialize_config_dir

from meancrft_rl.cli import rollout, schema
from meancrft_rl.envs import UGVEnv
from meancrft_rl.evaluation import collect_episodes
from meancrft_rl.metrics import task_metrics
from meancrft_rl.io import atomic_path, atomic_write_text
from meancrft_rl.policies import ScriptedPolicy


def test_collect_episodes_counts_each_episode_once_in_rounds():
    env = UGVEnv(num_envs=8, max_steps=40, seed=0)
    episodes = collect_episodes(env, ScriptedPolicy(env, "ugv"), n_episodes=12)
    assert all(len(v) == 12 for v in episodes.values())
    assert (episodes["steps"] >= 1).all() and (episodes["steps"] <= 40).all()
    assert episodes["success"].dtype == bool


def test_scripted_controller_beats_random_actions():
    env = UGVEnv(num_envs=64, seed=1)
    scripted_episodes, random_episodes = collect_episodes(env, ScriptedPolicy(env, "ugv"), 64), collect_episodes(env, None, 64)
    scripted, random = task_metrics(scripted_episodes), task_metrics(random_episodes)
    assert scripted["success_rate"] >= 0.9 > random["success_rate"] + 0.5
    assert scripted_episodes["return_ugv"].mean() > random_episodes["return_ugv"].mean()


def test_summary_numbers_from_a_hand_built_record():
    episodes = {
        "steps": np.array([10, 30]), "success": np.array([True, False]),
        "collisions_agent_agent": np.array([0, 1]), "collisions_agent_obstacle": np.array([2, 0]),
        "targets_reached": np.array([2, 1]), "targets_total": np.array([2, 2]), "uavs_lost": np.array([0, 1]),
        "return_ugv": np.array([-1.0, -3.0]),
    }
    s = task_metrics(episodes)
    assert s["episodes"] == 2 and s["success_rate"] == 0.5 and s["mean_steps"] == 20.0
    assert s["collisions_per_1k"] == {"agent_agent": 500.0, "agent_obstacle": 1000.0, "total": 1500.0}
    assert s["accuracy"] == 0.75 and s["uavs_lost"] == 0.5  # mean of 2/2 and 1/2; 1 UAV lost in 2 episodes


def test_collect_episodes_rejects_bad_counts():
    with pytest.raises(ValueError, match="n_episodes must be a positive integer"):
        collect_episodes(UGVEnv(), None, 0)


def test_rollout_job_writes_its_files(tmp_path):
    schema.register()
    with initialize_config_dir(config_dir=str(schema.CONF), version_base="1.3"):
        cfg = compose(config_name="rollout", overrides=["episodes=8"])
    summaries = rollout.run(cfg, tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary == summaries and set(summary) == {"ugv_env", "uav_env"} and summary["ugv_env"]["episodes"] == 8
    for name in ("ugv_state.png", "ugv_episode.gif", "uav_state.png", "uav_episode.gif"):
        assert (tmp_path / name).stat().st_size > 1000
    assert "| ugv_env |" in rollout.table(summaries) and "success_rate" in rollout.table(summaries)
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".")], "no temporary files left behind"


def test_atomic_write_keeps_the_old_file_when_interrupted(tmp_path):
    path = tmp_path / "metrics.json"
    atomic_write_text(path, "old")
    with pytest.raises(RuntimeError):
        with atomic_path(path) as tmp:
            tmp.write_text("half-writ")
            raise RuntimeError("interrupted")
    assert path.read_text() == "old"
    assert os.listdir(tmp_path) == ["metrics.json"]
    assert oct(path.stat().st_mode & 0o777) != oct(0o600), "files get ordinary permissions"


# ------------------------------------------------------------ domain-free evaluation and stats
class StandStill:
    """Not an algorithm: any object with ``predict(tensordict, deterministic)`` can be evaluated."""

    def __init__(self, group):
        self.group, self.calls = group, 0

    def predict(self, td, deterministic=True):
        self.calls += 1
        td.set((self.group, "action"), torch.zeros(td[self.group, "observation"].shape[:-1] + (2,)))
        return td


def test_evaluate_policy_needs_only_predict_and_reports_every_info_entry():
    from meancrft_rl.algos import evaluate_policy
    from meancrft_rl.evaluation import collect_episodes

    def env():
        return UGVEnv(num_envs=4, n_ugvs=2, n_targets=1, n_obstacles=1, max_steps=6, seed=5)

    policy = StandStill("ugv")
    result, episodes = evaluate_policy(policy, env(), 8, return_episodes=True)
    assert policy.calls == 2 * 6  # two rounds of 4 envs, 6 steps each (nobody moves, nobody arrives)
    expected = collect_episodes(env(), lambda td: StandStill("ugv").predict(td), 8)
    assert set(episodes) == set(expected) and all(np.array_equal(episodes[k], expected[k]) for k in expected)
    assert result["success_rate"] == 0.0 and result["episodes"] == 8
    assert result["ugv"]["mean_reward"] == pytest.approx(float(expected["return_ugv"].mean()))
    scalar_info = {k for k in expected if not k.startswith("return_") and k != "success"}
    assert set(result["info"]) == scalar_info and {"targets_total", "steps"} <= scalar_info
    assert result["info"]["steps"] == 6.0


def test_episode_stats_average_every_scalar_info_entry_over_the_episodes_that_ended():
    from meancrft_rl.algos.episode_stats import EpisodeStats

    env = UGVEnv(num_envs=3, n_ugvs=1, n_targets=1, n_obstacles=0, max_steps=4, seed=2)
    batch = env.rollout(8, break_when_any_done=False)  # [3, 8]: every env ends at steps 4 and 8
    stats = EpisodeStats("ugv").update(batch)
    done = batch["next", "done"].squeeze(-1)
    assert stats["episodes"] == int(done.sum()) == 6
    for key, value in batch["next", "info"].items():
        if value.shape == done.shape + (1,):
            assert stats[key] == pytest.approx(float(value.squeeze(-1)[done].float().mean())), key
    assert stats["steps"] == 4.0 and "targets_total" in stats  # not only a fixed list of names


def test_the_group_may_be_left_out_when_the_env_has_only_one():
    from meancrft_rl.algos import MAPPO

    from meancrft_rl.envs import MissionEnv, UAVEnv

    assert MAPPO(UGVEnv(num_envs=2), verbose=0).group == "ugv" and MAPPO(UAVEnv(num_envs=2), verbose=0).group == "uav"
    with pytest.raises(ValueError, match=r"name the group to train: the environment's groups are \['ugv', 'uav'\]"):
        MAPPO(MissionEnv(num_envs=2), verbose=0)

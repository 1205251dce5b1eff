"""Episode collection, the rollout job and atomic writes."""

import json
import os

import numpy as np
import pytest

from meancrft_rl.cli.rollout import main as rollout_main
from meancrft_rl.envs import UGVEnv
from meancrft_rl.evaluation import collect_episodes, summarise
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
    scripted = summarise(collect_episodes(env, ScriptedPolicy(env, "ugv"), 64))
    random = summarise(collect_episodes(env, None, 64))
    assert scripted["success_rate"] >= 0.9 > random["success_rate"] + 0.5
    assert scripted["mean_return_ugv"] > random["mean_return_ugv"]


def test_summary_numbers_from_a_hand_built_record():
    episodes = {
        "steps": np.array([10, 30]), "success": np.array([True, False]),
        "collisions_agent_agent": np.array([0, 1]), "collisions_agent_obstacle": np.array([2, 0]),
        "targets_reached": np.array([2, 1]), "targets_total": np.array([2, 2]), "uavs_lost": np.array([0, 1]),
        "return_ugv": np.array([-1.0, -3.0]),
    }
    s = summarise(episodes)
    assert s["success_rate"] == 0.5 and s["mean_steps"] == 20.0
    assert s["collisions_per_1k"] == 1500.0 and s["agent_agent_per_1k"] == 500.0
    assert s["targets_reached_rate"] == 0.75 and s["uavs_lost_per_episode"] == 0.5 and s["mean_return_ugv"] == -2.0


def test_collect_episodes_rejects_bad_counts():
    with pytest.raises(ValueError, match="n_episodes must be a positive integer"):
        collect_episodes(UGVEnv(), None, 0)


def test_rollout_job_writes_its_files(tmp_path, capsys):
    rollout_main(["--episodes", "8", "--out", str(tmp_path)])
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert set(summary) == {"ugv_env", "uav_env"} and summary["ugv_env"]["episodes"] == 8
    for name in ("ugv_state.png", "ugv_episode.gif", "uav_state.png", "uav_episode.gif"):
        assert (tmp_path / name).stat().st_size > 1000
    assert "success_rate" in capsys.readouterr().out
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

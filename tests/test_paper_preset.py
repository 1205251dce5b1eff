"""``preset=paper`` composes the paper's whole system (the algorithm tables are pinned in
tests/test_config.py): its worlds, its rewards, its method and its evaluation size."""

from pathlib import Path
from types import SimpleNamespace

import pytest
from hydra import compose, initialize_config_dir
from hydra.utils import instantiate

from meancrft_rl.cli import evaluate, schema
from meancrft_rl.mission import METHODS
from meancrft_rl.world import RewardConfig

CONF = str(Path(__file__).resolve().parents[1] / "conf")
schema.register()


def _compose(name, *overrides):
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        return compose(config_name=name, overrides=list(overrides))


@pytest.mark.parametrize("name", ["config", "evaluate"])
def test_the_paper_world_and_evaluation(name):
    cfg = _compose(name, "preset=paper")
    mission = evaluate.mission_config(cfg)
    s = mission.scenario
    assert (s.world_size, s.target_placement, s.n_ugvs, s.n_uavs, mission.zone_radius) == (2000.0, "uniform", 2, 8, 25.0)
    assert tuple(s.obstacles_per_cluster) == (1, 6) and s.physics.uav_battery == 50.0 and s.physics.ugv_max_speed == 1.0
    assert cfg.mission.episodes == 1000
    assert list(cfg.mission.methods)[0] == "meancrft" and METHODS["meancrft"].zoning == "meanshift"
    assert (cfg.env.ugv.zone_radius, cfg.env.ugv.n_obstacles) == (25.0, [1, 6])


@pytest.mark.parametrize("group", ["ugv", "uav"])
def test_the_paper_rewards_are_r1_to_r7_alone(group):
    reward = instantiate(_compose("config", "preset=paper").env[group].reward)
    assert reward == RewardConfig.paper()
    assert (reward.progress_coef, reward.lost_penalty, reward.collision_penalty, reward.uav_target_term) == (
        0.0, 0.0, 0.0, "closest")


def test_without_the_preset_nothing_of_it_applies():
    cfg = _compose("config")
    assert instantiate(cfg.env.uav.reward) != RewardConfig.paper()
    assert evaluate.mission_config(cfg).scenario.target_placement == "clustered"
    assert cfg.mission.episodes == 200


def test_a_command_line_key_still_wins_over_the_preset():
    cfg = _compose("evaluate", "preset=paper", "mission.episodes=7", "env.mission.target_placement=clustered")
    assert cfg.mission.episodes == 7 and cfg.env.mission.target_placement == "clustered"


@pytest.mark.parametrize("algo, check", [
    ("maddpg", lambda h: h.critic == "per_agent" and tuple(h.hidden) == (64, 64) and h.actor_lr == 0.01),
    ("mappo", lambda h: h.recurrent and h.sequence_length == 10 and h.epochs == 10 and h.lr == 7e-4),
])
def test_the_paper_algorithms(algo, check):
    cfg = _compose("config", "preset=paper", f"algo={algo}")
    for group in ("ugv", "uav"):
        assert check(SimpleNamespace(**schema.group_hyperparameters(cfg.algo, group)))


def test_preset_paper_refuses_an_algo_option_it_has_no_settings_for(tmp_path):
    from meancrft_rl.cli import train

    cfg = _compose("config", "preset=paper", "algo=mappo_imitation")
    assert cfg.algo.preset == "learn" and cfg.preset == "paper"
    with pytest.raises(ValueError, match="preset=paper has no mappo settings of its own"):
        train.run(cfg, tmp_path)
    assert _compose("config", "preset=paper", "algo=maddpg").algo.preset == "paper"

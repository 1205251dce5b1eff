"""Hydra composition of every config group, typed errors, and a tiny end-to-end train.py run."""

import dataclasses
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.errors import ConfigCompositionException


from meancrft_rl.algos import MADDPGConfig, MAPPOConfig, algorithm_class
from meancrft_rl.cli import schema

CONF = str(Path(__file__).resolve().parents[1] / "conf")
schema.register()


def _compose(*overrides):
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides))


@pytest.mark.parametrize("algo", sorted(p.stem for p in (Path(CONF) / "algo").glob("*.yaml")))
@pytest.mark.parametrize("group", ["ugv", "uav", "all"])
@pytest.mark.parametrize("env", ["fast", "paper"])
@pytest.mark.parametrize("logger", ["csv", "wandb"])
def test_every_group_composes(algo, group, env, logger):
    cfg = _compose(f"algo={algo}", f"group={group}", f"env={env}", f"logger={logger}")
    assert cfg.algo.name == algo.split("_")[0]
    assert list(cfg.group.stages) == {"ugv": ["ugv"], "uav": ["uav"], "all": ["ugv", "uav", "mission"]}[group]
    assert cfg.env.ugv.n_ugvs == cfg.env.uav.n_ugvs
    assert cfg.algo.hyperparameters.gamma == 0.99
    assert cfg.env.mission.world_size == {"fast": 300.0, "paper": 2000.0}[env]
    assert (cfg.coalition.n_ugvs, cfg.coalition.n_uavs, cfg.coalition.zone_radius) == (2, 8, 25.0)


def _stage_config(algo_cfg, group):
    """The algorithm config one stage trains with, as a dict (hidden as a tuple)."""
    config_cls = algorithm_class(algo_cfg.name).Config
    return dataclasses.asdict(config_cls(**schema.group_hyperparameters(algo_cfg, group)))


@pytest.mark.parametrize("algo, storage", [("maddpg", {"replay_observation_dtype": "float16"}), ("mappo", {})])
def test_preset_paper_gives_every_stage_the_papers_hyperparameters(algo, storage):
    cfg = _compose(f"algo={algo}", "preset=paper").algo
    paper = dataclasses.asdict(algorithm_class(algo).Config.paper())
    for group in ("ugv", "uav"):  # storage only: the float16 observations of the 10^6-transition buffer
        assert _stage_config(cfg, group) == {**paper, **storage}, group


FAST_MAPPO = {"frames_per_batch": 16384}  # 1,024 envs x 16 steps
LONG_CHANGES = {"maddpg": {"uav": {"batch_size": 512}}, "mappo": {"uav": {"critic": "per_agent"}}}


@pytest.mark.parametrize("algo, on_purpose", [
    ("maddpg", LONG_CHANGES["maddpg"]),
    ("mappo", {"ugv": FAST_MAPPO, "uav": {**FAST_MAPPO, "critic": "per_agent", "lr_end": 0.0002, "lr_frames": 4500000}})])
def test_the_learn_settings_are_the_defaults_but_for_their_stage_changes(algo, on_purpose):
    for overrides in ([], ["preset=learn"]):
        cfg = _compose(f"algo={algo}", *overrides).algo
        defaults = dataclasses.asdict(algorithm_class(algo).Config())
        for group in ("ugv", "uav"):
            assert _stage_config(cfg, group) == {**defaults, **on_purpose.get(group, {})}, group


@pytest.mark.parametrize("algo", ["maddpg", "mappo"])
def test_preset_long_gives_the_settings_before_the_fast_default_run(algo):
    cfg = _compose(f"algo={algo}", "preset=long")
    defaults = dataclasses.asdict(algorithm_class(algo).Config())
    for group in ("ugv", "uav"):
        assert _stage_config(cfg.algo, group) == {**defaults, **LONG_CHANGES[algo].get(group, {})}, group
    assert (cfg.env.ugv.num_envs, cfg.env.uav.num_envs, cfg.collector.asynchronous) == (256, 256, False)
    budgets = {"maddpg": (3_000_000, {}), "mappo": (3_000_000, {"uav": 6_000_000})}[algo]
    assert (cfg.algo.total_timesteps, dict(cfg.algo.group_total_timesteps)) == budgets
    assert list(cfg.mission.controllers) == ["learned", "recovering", "scripted"]


def test_only_the_projects_settings_collect_asynchronously():
    assert [_compose(*preset).collector.asynchronous for preset in ([], ["preset=paper"], ["preset=long"])] == \
        [True, False, False]  # the paper's MAPPO is on-policy
    assert _compose("preset=paper", "collector.asynchronous=true").collector.asynchronous is True


def test_the_papers_values_are_not_the_defaults():
    maddpg, paper = MADDPGConfig(), MADDPGConfig.paper()
    assert (maddpg.actor_lr, maddpg.critic_lr, maddpg.critic, maddpg.hidden, maddpg.actor_param_penalty) == \
        (0.001, 0.001, "agent_centric", (128, 128), 0.001)
    assert (paper.actor_lr, paper.critic_lr, paper.gamma, paper.tau, paper.batch_size, paper.buffer_size, paper.hidden,
            paper.critic, paper.actor_param_penalty) == (0.01, 0.01, 0.99, 0.01, 1024, 10**6, (64, 64), "per_agent", 0.001)
    mappo, paper = MAPPOConfig(), MAPPOConfig.paper()
    assert (mappo.lr, mappo.epochs, mappo.recurrent) == (0.001, 4, False)
    assert (paper.lr, paper.gamma, paper.gae_lambda, paper.epochs, paper.max_grad_norm, paper.activation,
            paper.policy_final_gain, paper.recurrent, paper.sequence_length) == (7e-4, 0.99, 0.95, 10, 10.0, "tanh", 0.01,
                                                                                  True, 10)
    assert paper.hidden == (64, 64, 64) and paper.minibatch_size == paper.frames_per_batch == 256 * 30
    assert MAPPOConfig.paper(epochs=5) == dataclasses.replace(paper, epochs=5)
    assert MADDPGConfig.paper(hidden=[32]).hidden == (32,)


def test_misspelt_key_fails_naming_it():
    with pytest.raises(ConfigCompositionException, match="totl_timesteps"):
        _compose("totl_timesteps=5")
    with pytest.raises(ConfigCompositionException, match="actor_lrr"):
        _compose("algo=maddpg", "algo.hyperparameters.actor_lrr=0.1")


def test_wrong_type_fails_naming_the_key():
    with pytest.raises(ConfigCompositionException, match="seed"):
        _compose("seed=abc")
    with pytest.raises(ConfigCompositionException, match="num_envs"):
        _compose("env.ugv.num_envs=many")


def test_unknown_group_option_fails():
    with pytest.raises(ConfigCompositionException, match="algo"):
        _compose("algo=sac")


def test_group_hyperparameters_change_one_stage_and_are_checked():
    cfg = _compose("algo=mappo", "+algo.group_hyperparameters.ugv.recurrent=true")
    uav, ugv = schema.group_hyperparameters(cfg.algo, "uav"), schema.group_hyperparameters(cfg.algo, "ugv")
    assert uav["critic"] == "per_agent" and not uav["recurrent"] and uav["lr"] == 0.001
    assert ugv["critic"] == "shared" and ugv["recurrent"] and ugv["lr"] == 0.001
    maddpg = _compose("algo=maddpg").algo
    uav, ugv = schema.group_hyperparameters(maddpg, "uav"), schema.group_hyperparameters(maddpg, "ugv")
    assert uav["critic"] == ugv["critic"] == "agent_centric" and uav["hidden"] == ugv["hidden"] == [128, 128]
    assert uav["batch_size"] == 512 and ugv["batch_size"] == 1024 and uav["actor_lr"] == ugv["actor_lr"] == 0.001
    bad = _compose("algo=mappo", "+algo.group_hyperparameters.uav.critc=shared")
    with pytest.raises(ValueError, match=r"group_hyperparameters.uav: unknown hyperparameter\(s\) \['critc'\]"):
        schema.group_hyperparameters(bad.algo, "ugv")


@pytest.mark.parametrize("algo, ugv_changes", [("mappo_imitation", {"imitation_coef": 1.0}),
                                               ("maddpg_imitation", {"imitation_coef": 10.0, "imitation_coef_end": 10.0})])
def test_imitation_presets_change_the_ugv_stage_only(algo, ugv_changes):
    chosen, base = _compose(f"algo={algo}").algo, _compose(f"algo={algo.split('_')[0]}").algo
    assert schema.group_hyperparameters(chosen, "ugv") == dict(schema.group_hyperparameters(base, "ugv"), **ugv_changes)
    assert schema.group_hyperparameters(chosen, "uav") == schema.group_hyperparameters(base, "uav")


def test_reward_coefficients_are_config_values_per_group():
    from hydra.utils import instantiate

    from meancrft_rl.world import RewardConfig

    cfg = _compose("env.ugv.reward.lost_penalty=3")
    assert cfg.env.uav.reward.collision_penalty == 20.0 and cfg.env.ugv.reward.collision_penalty == 20.0
    assert instantiate(cfg.env.ugv.reward).lost_penalty == 3.0  # a _target_ config of RewardConfig
    assert instantiate(cfg.env.uav.reward) == RewardConfig(collision_penalty=20.0)  # per group
    assert cfg.env.uav.target_reach is None
    with pytest.raises(ConfigCompositionException, match="colision_penalty"):
        _compose("env.uav.reward.colision_penalty=1")
    with pytest.raises(ConfigCompositionException, match="collision_penalty"):
        _compose("env.uav.reward.collision_penalty=lots")


def test_stage_budgets_per_group_and_the_top_level_override():
    cfg = _compose("algo=mappo")
    assert (schema.stage_timesteps(cfg, "ugv"), schema.stage_timesteps(cfg, "uav")) == (1_500_000, 4_500_000)
    cfg = _compose("algo=maddpg")
    assert schema.stage_timesteps(cfg, "ugv") == schema.stage_timesteps(cfg, "uav") == 3_000_000
    cfg = _compose("algo=mappo", "total_timesteps=2048")
    assert schema.stage_timesteps(cfg, "ugv") == schema.stage_timesteps(cfg, "uav") == 2048
    assert schema.overridden_stage_budgets(cfg, ["ugv", "uav"]) == ["algo.group_total_timesteps.uav=4500000"]
    assert schema.overridden_stage_budgets(cfg, ["ugv"]) == []
    cfg = _compose("algo=maddpg", "algo.total_timesteps=1000000", "+algo.group_total_timesteps.uav=1500000")
    assert (schema.stage_timesteps(cfg, "ugv"), schema.stage_timesteps(cfg, "uav")) == (1_000_000, 1_500_000)
    assert schema.overridden_stage_budgets(cfg, ["ugv", "uav"]) == []
    with pytest.raises(ValueError, match=r"unknown stage\(s\) \['uvg'\]"):
        schema.stage_timesteps(_compose("algo=mappo", "+algo.group_total_timesteps.uvg=5"), "ugv")

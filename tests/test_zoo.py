"""Pretrained models: every shipped entry loads and reproduces its recorded evaluation; entries are
made from train.py runs; evaluate.py flies them with no training."""

import json
import shlex
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from meancrft_rl import zoo
from meancrft_rl.cli import evaluate, schema
from meancrft_rl.cli.wandb_run import flat_config

from test_evaluate_cli import QUICK, _cfg, trained_run  # noqa: F401 (a fixture)

ROOT = Path(__file__).resolve().parents[1]
schema.register()


@pytest.mark.parametrize("name", zoo.names())
def test_every_shipped_model_reproduces_its_recorded_evaluation(name):
    models = zoo.load(name)
    assert {m.group for m in models.values()} == {"ugv", "uav"}
    assert zoo.reference_evaluation(models) == zoo.meta(name)["reference"]["metrics"]
    assert zoo.meta(name)["command"].startswith("python train.py")


@pytest.mark.parametrize("name", zoo.names())
def test_every_shipped_command_still_composes_the_training_config_of_its_models(name):
    # The mission stage, the console, resume= and the preset's name do not change the models;
    # keys added to the configs since the entry was made have no recorded value to compare.
    stored = flat_config(OmegaConf.load(zoo.path(name) / "config.yaml"))
    overrides = shlex.split(zoo.meta(name)["command"])[2:]
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        composed = flat_config(compose(config_name="config", overrides=overrides))
    ignored = ("hydra.", "mission.", "progress_bar", "resume", "preset", "algo.preset")
    differences = {key: (composed[key], value) for key, value in stored.items()
                   if not key.startswith(ignored) and key in composed and composed[key] != value}
    assert not differences, f"{name}: (composed, recorded) {differences}"


def test_a_run_becomes_an_entry_that_evaluate_flies_without_training(trained_run, tmp_path, monkeypatch):
    monkeypatch.setattr(zoo, "ROOT", tmp_path / "zoo")
    (tmp_path / "zoo").mkdir()
    folder = zoo.package(trained_run, "tiny", command="python train.py group=uav total_timesteps=512")
    assert zoo.names() == ["tiny"] and sorted(p.name for p in folder.iterdir()) == sorted([*zoo.FILES, "meta.json"])
    assert zoo.reference_evaluation(zoo.load("tiny")) == json.loads((folder / "meta.json").read_text())["reference"]["metrics"]
    results = evaluate.run(_cfg("evaluate", "pretrained=tiny", *QUICK, "mission.controllers=[learned]"), tmp_path / "eval")
    assert set(results) == {f"{m}/mappo" for m in ("meancrft", "meancrft_plus", "iadrl", "no_zones")}


def test_shipped_models_know_the_default_scales_they_were_trained_at():
    from meancrft_rl.envs import UAVEnv
    from meancrft_rl.world import PhysicsConfig

    model = zoo.load("mappo_paper_scale")["uav"]
    scales = {b["name"]: b["scale"] for b in model.observation_layout}
    assert (scales["obstacles"], scales["targets"], scales["status"]) == (5.0, 20.0, None)
    model.set_env(UAVEnv(num_envs=2))
    with pytest.raises(ValueError, match="5 m per unit.*3 m per unit"):
        model.set_env(UAVEnv(num_envs=2, physics=PhysicsConfig(clearance_range=3.0)))


def test_unknown_names_and_half_runs_are_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="no pretrained model 'nope'"):
        zoo.load("nope")
    with pytest.raises(ValueError, match="is not a finished train.py run"):
        zoo.package(tmp_path, "empty", command="python train.py")
    with pytest.raises(ValueError, match="not both"):
        evaluate.run(_cfg("evaluate", "pretrained=x", f"run={tmp_path}", *QUICK), tmp_path / "eval")

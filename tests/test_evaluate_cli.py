"""evaluate.py and the experiment sweeps: models of a run, scripted controllers, bad input,
and a joblib multirun with 2 jobs producing its figure and CSV."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

from meancrft_rl.cli import evaluate, schema, train
from meancrft_rl.metrics import METRIC_KEYS
from meancrft_rl.mission import report
from conftest import offline_wandb_record

ROOT = Path(__file__).resolve().parents[1]
schema.register()
QUICK = ["mission.episodes=4", "env.mission.max_steps=120", "mission.media=false", "progress_bar=false"]


def _cfg(name, *overrides):
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        return compose(config_name=name, overrides=list(overrides))


@pytest.fixture(scope="module")
def trained_run(tmp_path_factory):
    """A group=ugv,uav run on a tiny budget (its models are untrained, which is all these tests need)."""
    out = tmp_path_factory.mktemp("run")
    cfg = _cfg("config", "group=uav", "total_timesteps=512", "env.ugv.num_envs=16", "env.uav.num_envs=16",
               "env.eval_num_envs=8", "eval_episodes=8", "demo_episodes=8", "progress_bar=false",
               "env.ugv.max_steps=20", "env.uav.max_steps=20", "algo.hyperparameters.frames_per_batch=256",
               "algo.hyperparameters.minibatch_size=128", "algo.hyperparameters.epochs=1", "collector.asynchronous=false")
    train.run(cfg, out)
    return out


def test_evaluate_a_run_directory(trained_run, tmp_path):
    results = evaluate.run(_cfg("evaluate", f"run={trained_run}", *QUICK), tmp_path)
    assert set(results) == {f"{m}/{c}" for m in ("meancrft", "meancrft_plus", "iadrl", "no_zones")
                            for c in ("mappo", "mappo+recovery", "scripted")}
    assert all(set(m) == set(METRIC_KEYS) and m["episodes"] == 4 for m in results.values())
    assert json.loads((tmp_path / "metrics.json").read_text()) == results
    rows = list(csv.DictReader((tmp_path / "metrics.csv").open()))
    assert {(r["method"], r["controller"]) for r in rows} == {tuple(k.split("/")) for k in results}
    assert (tmp_path / "report.md").exists() and (tmp_path / "config.yaml").exists()


def test_models_without_their_run_are_checked_against_the_env_layouts(trained_run, tmp_path):
    models = [f"ugv_model={trained_run / 'ugv_model.pt'}", f"uav_model={trained_run / 'uav_model.pt'}"]
    assert evaluate.run(_cfg("evaluate", *models, *QUICK), tmp_path / "same")  # the layouts it was trained on
    # Two obstacles and two terrain patches give as many columns as three and one, but other meanings.
    with pytest.raises(ValueError, match=r"ugv model was trained on another observation layout .*'obstacles' \(3 x"):
        evaluate.run(_cfg("evaluate", *models, *QUICK, "env.ugv.n_obstacles=2", "env.ugv.n_terrain=2"), tmp_path / "other")


def test_the_recovering_controller_runs_without_the_learned_one(trained_run, tmp_path):
    results = evaluate.run(_cfg("evaluate", f"run={trained_run}", "mission.controllers=[recovering]",
                                "mission.recovered_groups=[uav]", "mission.methods=[meancrft]", *QUICK), tmp_path)
    assert set(results) == {"meancrft/mappo+recovery"}
    assert all(set(m) == set(METRIC_KEYS) and m["episodes"] == 4 for m in results.values())


@pytest.mark.parametrize("groups, message", [
    ("[]", "controller 'recovering' needs mission.recovered_groups"),
    ("[ugv,tank]", r"recover names groups the mission does not have: \['tank'\]"),
])
def test_bad_recovered_groups_are_a_clear_error(trained_run, tmp_path, groups, message):
    with pytest.raises(ValueError, match=message):
        evaluate.run(_cfg("evaluate", f"run={trained_run}", "mission.controllers=[recovering]",
                          f"mission.recovered_groups={groups}", "mission.methods=[meancrft]", *QUICK), tmp_path)


def test_scripted_only_needs_no_models_and_is_deterministic(tmp_path):
    cfg = _cfg("evaluate", "mission.controllers=[scripted]", "mission.methods=[meancrft,iadrl]", *QUICK)
    a = evaluate.run(cfg, tmp_path / "a")
    b = evaluate.run(cfg, tmp_path / "b")
    assert a == b and set(a) == {"meancrft/scripted", "iadrl/scripted"}


def test_media_are_written(tmp_path):
    evaluate.run(_cfg("evaluate", "mission.controllers=[scripted]", "mission.methods=[meancrft]", "mission.episodes=2",
                      "env.mission.max_steps=60", "progress_bar=false"), tmp_path)
    assert (tmp_path / "zones.png").stat().st_size > 0 and (tmp_path / "mission.gif").stat().st_size > 0
    assert "![mission](mission.gif)" in (tmp_path / "report.md").read_text()


@pytest.mark.parametrize("overrides, message", [
    (["mission.methods=[meancrft,nonsense]"], "unknown method 'nonsense'"),
    (["mission.controllers=[learned]"], "pass run="),
    (["mission.controllers=[recovering]"], "pass run="),
    (["mission.controllers=[telepathy]"], "unknown controller 'telepathy'"),
    (["run=/nonexistent/run"], "not a train.py run directory"),
    (["coalition.zone_radius=-5", "mission.controllers=[scripted]"], "zone_radius must be a positive"),
    (["mission.launch_reach=-3", "mission.controllers=[scripted]"], "launch_reach must be a positive finite number, got -3"),
    (["coalition.n_uavs=12", "coalition.n_ugvs=2", "mission.controllers=[scripted]"], "more than the UGVs can carry"),
])
def test_bad_input_is_a_clear_error(tmp_path, overrides, message):
    with pytest.raises(ValueError, match=message):
        evaluate.run(_cfg("evaluate", *QUICK, *overrides), tmp_path)


@pytest.mark.parametrize("experiment, key, values", [
    ("targets", "env.mission.n_targets", "4,6,8,10,12"),
    ("radius", "coalition.zone_radius", "10,15,20,25"),
    ("mixes", "coalition", "mix_1_1,mix_2_6,mix_2_8,mix_3_6,mix_3_8,mix_4_8"),
])
def test_experiment_presets_compose(experiment, key, values):
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose(config_name="evaluate", overrides=[f"+experiment={experiment}"], return_hydra_config=True)
    assert cfg.hydra.sweeper.params[key] == values
    assert cfg.hydra.callbacks.experiment_figure.name == experiment
    assert cfg.env.mission.world_size == 2000.0  # the paper preset
    assert list(cfg.mission.methods) == ["meancrft", "meancrft_plus", "iadrl", "no_zones"]
    assert cfg.hydra.launcher._target_.endswith("JoblibLauncher") and cfg.hydra.launcher.n_jobs == -1  # one job per core


@pytest.mark.parametrize("launcher, target", [("basic", "BasicLauncher"), ("submitit_local", "LocalLauncher")])
def test_an_experiment_takes_another_launcher(launcher, target):
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose(config_name="evaluate", overrides=["+experiment=targets", f"hydra/launcher={launcher}"],
                      return_hydra_config=True)
    assert cfg.hydra.launcher._target_.endswith(target)


@pytest.mark.parametrize("mix, ugvs, uavs", [("mix_1_1", 1, 1), ("mix_3_6", 3, 6), ("mix_4_8", 4, 8)])
def test_vehicle_mixes(mix, ugvs, uavs):
    cfg = _cfg("evaluate", f"coalition={mix}")
    assert (cfg.coalition.n_ugvs, cfg.coalition.n_uavs, cfg.coalition.zone_radius) == (ugvs, uavs, 25.0)


def test_radius_sweep_with_two_joblib_jobs(tmp_path):
    sweep = tmp_path / "sweep"
    cmd = [sys.executable, "evaluate.py", "+experiment=radius", "env=fast", "mission.controllers=[scripted]",
           "mission.episodes=3", "env.mission.max_steps=100", "mission.media=false", "progress_bar=false",
           "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", f"hydra.sweep.dir={sweep}"]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "Joblib.Parallel(n_jobs=2" in done.stdout + done.stderr
    rows = list(csv.DictReader((sweep / "radius.csv").open()))
    assert sorted({float(r["x"]) for r in rows}) == [10.0, 15.0, 20.0, 25.0]
    assert {r["method"] for r in rows} == {f"{m}/scripted" for m in ("meancrft", "meancrft_plus", "iadrl", "no_zones")}
    assert all(r["episodes"] == "3" for r in rows)
    assert (sweep / "radius.png").stat().st_size > 0


def test_gif_frames_carry_the_coalitions_phases():
    from meancrft_rl.viz import EpisodeRecorder
    from meancrft_rl.mission import MissionConfig, MissionTask

    task = MissionTask(MissionConfig(coalitions_per_zone=1), num_envs=1, seed=0)
    assert report.phase_caption(task) == "meancrft  UGV 0: travel Z0 · UGV 1: travel Z1"
    recorder = EpisodeRecorder(task, zones=None)
    recorder.record(report.phase_caption(task))
    recorder.record()
    assert recorder.captions == ["meancrft  UGV 0: travel Z0 · UGV 1: travel Z1", None] and len(recorder) == 2


def test_mission_metrics_go_to_wandb_offline(tmp_path):
    evaluate.run(_cfg("evaluate", "mission.controllers=[scripted]", "mission.methods=[iadrl]", "logger=wandb",
                      "logger.mode=offline", *QUICK), tmp_path)
    data = offline_wandb_record(tmp_path)
    assert b"mission/iadrl/scripted/completion_rate" in data and b"collisions_per_1k_total" in data


def test_battery_margin_sets_the_return_trigger_and_the_launch_reach():
    from meancrft_rl.mission import MissionTask
    from meancrft_rl.mission.config import METHODS

    assert evaluate.mission_config(_cfg("evaluate")).scenario.physics.battery_margin == 5.0
    config = evaluate.mission_config(_cfg("evaluate", "mission.battery_margin=10"))
    assert config.scenario.physics.battery_margin == 10.0
    task = MissionTask(config, METHODS["meancrft"], num_envs=1, seed=0)
    assert task.world.launch_reach == 0.5 * (50.0 - 10.0 - 2.0) - 2.0
    with pytest.raises(ValueError, match="battery_margin=49.0 leaves no flight"):
        MissionTask(evaluate.mission_config(_cfg("evaluate", "mission.battery_margin=49")), METHODS["meancrft"],
                    num_envs=1, seed=0)


def test_launch_reach_override_reaches_the_meancrft_methods_that_carry_to_reach():
    cfg = _cfg("evaluate", "mission.launch_reach=9", "mission.methods=[meancrft,meancrft_plus,meancrft+carry_to_reach,iadrl]")
    resolved = {m.name: m for m in evaluate.methods(cfg)}
    assert resolved["meancrft_plus"].launch_reach == 9.0 and resolved["meancrft+carry_to_reach"].launch_reach == 9.0
    assert resolved["meancrft"].launch_reach is None, "the paper's MEANCRFT deploys at the zone: no reach"
    assert resolved["iadrl"].launch_reach is None


def test_methods_with_switches_resolve_from_the_command_line():
    resolved = evaluate.methods(_cfg("evaluate", "mission.methods=[meancrft+zoning+stall_takeover]"))
    assert [m.name for m in resolved] == ["meancrft+zoning+stall_takeover"]
    assert resolved[0].zoning == "cover" and resolved[0].stall_takeover and resolved[0].zone_order == "density"
    with pytest.raises(ValueError, match="unknown switch 'zonning'"):
        evaluate.methods(_cfg("evaluate", "mission.methods=[meancrft+zonning]"))


def test_a_launcher_without_its_plugin_says_what_to_install(monkeypatch):
    import importlib.util

    from meancrft_rl.cli import schema

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "hydra_plugins.hydra_ray_launcher" else real(name, *a))
    with pytest.raises(SystemExit, match=r"hydra/launcher=ray needs the hydra-ray-launcher plugin.*meancrft_rl\[cluster\]"):
        schema.require_launcher(["+experiment=targets", "hydra/launcher=ray"])
    schema.require_launcher(["hydra/launcher=submitit_local", "seed=1"])  # the dev extra installs submitit
    schema.require_launcher(["hydra/launcher=basic"])  # Hydra's own

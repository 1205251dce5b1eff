"""train.py end to end on a tiny budget: files of a run, determinism, Ctrl-C and resume."""

import csv
import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir

from meancrft_rl.algos import MAPPO
from meancrft_rl import pipeline
from meancrft_rl.cli import schema, train
from meancrft_rl.cli.schema import algorithm_class
from meancrft_rl.pipeline import final_evaluation, resume_model
from meancrft_rl.metrics import METRIC_KEYS
from conftest import offline_wandb_record

ROOT = Path(__file__).resolve().parents[1]
schema.register()
SMALL_RUN = ["total_timesteps=1024", "env.ugv.num_envs=32", "env.uav.num_envs=32", "env.eval_num_envs=16",
             "eval_episodes=16", "demo_episodes=16", "eval_freq=512", "progress_bar=false", "env.ugv.max_steps=30",
             "env.uav.max_steps=30", "mission.episodes=6", "env.mission.max_steps=90", "collector.asynchronous=false"]
SMALL_MAPPO = ["algo=mappo", "algo.hyperparameters.frames_per_batch=512", "algo.hyperparameters.minibatch_size=256",
               "algo.hyperparameters.epochs=1"]
TINY = SMALL_RUN + SMALL_MAPPO


def _cfg(*overrides, base=TINY):
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        return compose(config_name="config", overrides=[*base, *overrides])


def test_group_all_writes_every_file_of_a_run(tmp_path):
    results = train.run(_cfg("group=all"), tmp_path)
    for name in ("config.yaml", "results.json", "metrics_ugv.csv", "metrics_uav.csv", "ugv_model.pt", "uav_model.pt",
                 "ugv_demos.npz", "training_curve_ugv.png", "training_curve_uav.png", "metrics.json", "metrics.csv",
                 "report.md", "zones.png", "mission.gif"):
        assert (tmp_path / name).exists(), name
    assert set(results) == {"ugv", "uav", "mission"} and 0.0 <= results["uav"]["success_rate"] <= 1.0
    # The mission stage: every method with the trained models and with the scripted controller.
    assert set(results["mission"]) == {f"{m}/{c}" for m in ("meancrft", "meancrft_plus", "iadrl", "no_zones")
                                       for c in ("mappo", "scripted")}
    assert all(set(m) == set(METRIC_KEYS) and m["episodes"] == 6 for m in results["mission"].values())
    assert json.loads((tmp_path / "metrics.json").read_text()) == results["mission"]
    report = (tmp_path / "report.md").read_text()
    assert "| meancrft/mappo |" in report and "training_curve_uav.png" in report and "mission.gif" in report
    assert json.loads((tmp_path / "results.json").read_text()) == results
    # Where the wall time went: each part within its whole, every stage within the run.
    seconds = json.loads((tmp_path / "timings.json").read_text())
    assert set(seconds) == {"ugv", "uav_demos", "uav", "mission", "total"}
    for group in ("ugv", "uav"):
        part = seconds[group]
        assert set(part) == {"training", "collection", "updates", "evaluation", "final_evaluation"}
        assert min(part.values()) >= 0 and part["collection"] > 0 and part["updates"] > 0
        assert part["collection"] + part["updates"] + part["evaluation"] <= part["training"] + 0.3  # rounded to 0.1 s
    stages = sum(seconds[g]["training"] + seconds[g]["final_evaluation"] for g in ("ugv", "uav"))
    assert stages + seconds["uav_demos"] + seconds["mission"] <= seconds["total"] + 0.5
    assert np.load(tmp_path / "ugv_demos.npz")["ugv_positions"].shape == (16, 31, 2, 2)
    # The preset's per-group change: a per-agent critic for the UAV stage only.
    ugv, uav = MAPPO.load(tmp_path / "ugv_model.pt"), MAPPO.load(tmp_path / "uav_model.pt")
    assert (ugv.config.critic, uav.config.critic) == ("shared", "per_agent")


def test_the_saved_model_is_the_one_evaluated_and_reported(tmp_path, monkeypatch):
    class FirstIsBest(pipeline.EvalCallback):  # the first periodic evaluation stays the best one
        def _evaluate(self):
            first = not self.evaluations
            super()._evaluate()
            if first:
                self.best_success_rate = float("inf")

    monkeypatch.setattr(pipeline, "EvalCallback", FirstIsBest)
    cfg = _cfg("group=ugv", "eval_freq=256")
    results = train.run(cfg, tmp_path)
    assert (tmp_path / "ugv" / "best_model.pt").exists()
    # The report is the saved final model on the final evaluation's own episodes, so it can be
    # redone (``load`` without ``env``: with one, the model would reseed it with its own seed).
    stage = train.Stage(cfg, tmp_path, "ugv", [])
    final, best = MAPPO.load(tmp_path / "ugv_model.pt"), MAPPO.load(tmp_path / "ugv" / "best_model.pt")
    assert final_evaluation(final, stage.final_evaluation_env(), cfg.eval_episodes) == results["ugv"]
    assert final_evaluation(best, stage.final_evaluation_env(), cfg.eval_episodes) != results["ugv"]


def test_same_seed_same_numbers(tmp_path):
    a = train.run(_cfg("group=ugv", "seed=3"), tmp_path / "a")
    b = train.run(_cfg("group=ugv", "seed=3"), tmp_path / "b")
    assert a == b
    pa, pb = MAPPO.load(tmp_path / "a" / "ugv_model.pt"), MAPPO.load(tmp_path / "b" / "ugv_model.pt")
    for (name, x), (_, y) in zip(pa.get_parameters().items(), pb.get_parameters().items()):
        if name.startswith("module/"):
            assert all(torch.equal(x[k], y[k]) for k in x), name


def test_group_uav_without_ugv_model_trains_one_first(tmp_path, caplog):
    train.run(_cfg("group=uav"), tmp_path)
    assert "training a UGV model first" in caplog.text
    assert "total_timesteps=1024 overrides algo.group_total_timesteps.uav=4500000" in caplog.text
    assert (tmp_path / "ugv_model.pt").exists() and (tmp_path / "uav_model.pt").exists()


def test_group_uav_with_ugv_model_uses_it(tmp_path):
    train.run(_cfg("group=ugv"), tmp_path / "stage1")
    train.run(_cfg("group=uav", f"ugv_model={tmp_path / 'stage1' / 'ugv_model.pt'}"), tmp_path / "stage2")
    assert not (tmp_path / "stage2" / "ugv_model.pt").exists() and (tmp_path / "stage2" / "uav_model.pt").exists()


def test_mismatched_ugv_counts_fail_early(tmp_path):
    with pytest.raises(ValueError, match="must match"):
        train.run(_cfg("env.uav.n_ugvs=3"), tmp_path)


def test_resume_continues_from_a_checkpoint(tmp_path):
    train.run(_cfg("group=ugv", "total_timesteps=512"), tmp_path / "first")
    resumed = tmp_path / "second"
    train.run(_cfg("group=ugv", "total_timesteps=1536", f"resume={tmp_path / 'first' / 'ugv_model.pt'}"), resumed)
    assert MAPPO.load(resumed / "ugv_model.pt").num_timesteps == 1536


def test_an_imitating_stage_learns_from_the_scripted_controller_also_when_resumed(tmp_path):
    imitate = ["group=ugv", "algo.hyperparameters.imitation_coef=1.0", "algo.hyperparameters.imitation_frames=100000"]
    train.run(_cfg(*imitate, "total_timesteps=512"), tmp_path / "first")
    train.run(_cfg(*imitate, "total_timesteps=1536", f"resume={tmp_path / 'first' / 'ugv_model.pt'}"), tmp_path / "second")
    for run, iterations in (("first", 1), ("second", 2)):
        with open(tmp_path / run / "metrics_ugv.csv") as f:
            rows = list(csv.DictReader(f))
        assert len(rows) == iterations and all(float(r["loss_imitation"]) > 0 for r in rows)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupt_saves_a_checkpoint(tmp_path, sig):
    cmd = [sys.executable, "train.py", *TINY, "group=ugv", "total_timesteps=10000000", f"hydra.run.dir={tmp_path}"]
    # A background shell starts children with SIGINT ignored; train.py must handle Ctrl-C anyway.
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    try:
        deadline = time.time() + 120
        while not (tmp_path / "metrics_ugv.csv").exists() and time.time() < deadline:
            time.sleep(0.2)
        proc.send_signal(sig)
        out, _ = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert (tmp_path / "ugv_interrupted.pt").exists(), out
    assert "resume=" in out and proc.returncode == 130 and "Traceback" not in out
    assert MAPPO.load(tmp_path / "ugv_interrupted.pt").num_timesteps > 0


def test_ugv_model_of_another_algorithm_is_loaded_with_its_own_class(tmp_path):
    train.run(_cfg("group=ugv"), tmp_path / "mappo")  # TINY trains MAPPO
    train.run(_cfg("group=uav", "algo=maddpg", "algo.hyperparameters.frames_per_batch=512",
                   "algo.hyperparameters.warmup_frames=0", "algo.hyperparameters.batch_size=256",
                   "algo.hyperparameters.gradient_steps=2", f"ugv_model={tmp_path / 'mappo' / 'ugv_model.pt'}",
                   base=SMALL_RUN), tmp_path / "maddpg")
    assert (tmp_path / "maddpg" / "uav_model.pt").exists()


def test_missing_ugv_model_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        train.run(_cfg("group=uav", f"ugv_model={tmp_path / 'nope.pt'}"), tmp_path)


def test_wandb_offline_run_gets_the_resolved_config(tmp_path):
    train.run(_cfg("group=ugv", "logger=wandb", "logger.mode=offline"), tmp_path)
    data = offline_wandb_record(tmp_path)  # the offline record holds the config and the logged rows
    assert b"total_timesteps" in data and b"mappo" in data and b"ugv/fps" in data


def test_env_physics_is_the_world_of_both_stages_and_of_the_mission(tmp_path):
    from meancrft_rl.cli.evaluate import mission_config, training_layouts

    cfg = _cfg("env.physics.clearance_range=3", "env.physics.uav_battery=60", "mission.battery_margin=7")
    for group in ("ugv", "uav"):
        env = train.Stage(cfg, tmp_path, group, []).make_env(0)
        assert env.task.physics.clearance_range == 3.0 and env.task.physics.uav_battery == 60.0
        assert env.observation_layout(group)["obstacles"].scale == 3.0
        assert training_layouts(cfg.env)[group]["others"].scale == 3.0
    physics = mission_config(cfg).scenario.physics
    assert (physics.clearance_range, physics.uav_battery, physics.battery_margin) == (3.0, 60.0, 7.0)
    with pytest.raises(ValueError, match="PhysicsConfig.clearance_range"):
        train.Stage(_cfg("env.physics.clearance_range=0"), tmp_path, "ugv", []).make_env(0)


def test_stage_envs_get_their_groups_reward(tmp_path):
    cfg = _cfg("env.ugv.reward.collision_penalty=7")
    assert train.Stage(cfg, tmp_path, "ugv", []).make_env(0).task.reward_config.collision_penalty == 7.0
    assert train.Stage(cfg, tmp_path, "uav", []).make_env(0).task.reward_config.collision_penalty == 20.0


# ----------------------------------------------------------------------------- budgets and counts
@pytest.mark.parametrize("override, name", [("total_timesteps=-5", "total_timesteps=-5"),
                                            ("total_timesteps=0", "total_timesteps=0"),
                                            ("+algo.group_total_timesteps.ugv=0", "algo.group_total_timesteps.ugv=0")])  # with total_timesteps=null
def test_a_budget_that_is_not_positive_is_refused_before_any_work(tmp_path, override, name):
    with pytest.raises(ValueError, match=name):
        train.run(_cfg("group=ugv", override, *(["total_timesteps=null"] if "group_total" in override else [])), tmp_path)
    assert not (tmp_path / "ugv_model.pt").exists()


def test_train_py_exits_non_zero_on_a_zero_budget(tmp_path):
    proc = subprocess.run([sys.executable, "train.py", *TINY, "group=ugv", "total_timesteps=0", f"hydra.run.dir={tmp_path}"],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0 and "total_timesteps=0" in proc.stderr + proc.stdout
    assert not (tmp_path / "ugv_model.pt").exists()


def test_group_ugv_does_not_need_the_uav_env_to_agree(tmp_path):
    train.run(_cfg("group=ugv", "env.uav.n_ugvs=3"), tmp_path)
    assert (tmp_path / "ugv_model.pt").exists()


# ------------------------------------------------------------------------------------- resume
class StopAfter(train.Interrupt):
    """Ctrl-C as the CLI sees it, once the model has collected more than ``batches`` batches."""

    def __init__(self, batches, frames_per_batch=512):
        super().__init__()
        self.frames = batches * frames_per_batch

    def should_stop(self, model):
        if model.num_timesteps > self.frames:
            self.signal = "SIGINT"
        return super().should_stop(model)


def _metrics(path):
    with open(path) as f:
        return [int(row["frames"]) for row in csv.DictReader(f)]


def test_resume_continues_in_the_checkpoints_run_folder():
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        fresh = compose(config_name="config", overrides=TINY, return_hydra_config=True)
        assert fresh.hydra.run.dir.startswith("runs/")
        run = ROOT / "runs" / "resume-folder-test"
        run.mkdir(parents=True, exist_ok=True)
        try:
            (run / "config.yaml").write_text("{}")
            for checkpoint in (run / "ugv_interrupted.pt", run / "ugv" / "checkpoint_512.pt"):
                cfg = compose(config_name="config", overrides=[*TINY, f"resume={checkpoint}"], return_hydra_config=True)
                assert cfg.hydra.run.dir == str(run.resolve())
            elsewhere = compose(config_name="config", overrides=[*TINY, "resume=/tmp/model.pt"], return_hydra_config=True)
            assert elsewhere.hydra.run.dir.startswith("runs/")  # not a run folder: a new one
        finally:
            for p in sorted(run.rglob("*"), reverse=True):
                p.unlink() if p.is_file() else p.rmdir()
            run.rmdir()


@pytest.mark.parametrize("algo", ["mappo", "maddpg"])
def test_an_interrupted_stage_resumes_in_place_with_its_metrics_appended(tmp_path, algo):
    overrides = ["group=ugv", "total_timesteps=2048"]
    if algo == "maddpg":
        overrides = [*overrides, "algo=maddpg", "algo.hyperparameters.frames_per_batch=512",
                     "algo.hyperparameters.warmup_frames=512", "algo.hyperparameters.batch_size=128",
                     "algo.hyperparameters.gradient_steps=1", "algo.hyperparameters.buffer_size=4096"]
    cfg = _cfg(*overrides, base=TINY if algo == "mappo" else SMALL_RUN)
    with pytest.raises(KeyboardInterrupt):
        train._run(cfg, tmp_path, StopAfter(batches=2))
    checkpoint = tmp_path / "ugv_interrupted.pt"
    assert _metrics(tmp_path / "metrics_ugv.csv") == [512, 1024]
    model = train.load_model(checkpoint)
    assert model.num_timesteps == 1024  # the third batch was dropped untrained
    if algo == "maddpg":
        assert (tmp_path / "ugv_interrupted_replay_buffer.pt").is_file()

    cfg = _cfg(*overrides, f"resume={checkpoint}", base=TINY if algo == "mappo" else SMALL_RUN)
    train.run(cfg, tmp_path)
    assert _metrics(tmp_path / "metrics_ugv.csv") == [512, 1024, 1536, 2048]  # one continuous curve
    final = train.load_model(tmp_path / "ugv_model.pt")
    assert final.num_timesteps == 2048


def test_resume_restores_the_replay_buffer_saved_beside_the_checkpoint(tmp_path):
    cfg = _cfg("group=ugv", "total_timesteps=4096", "algo=maddpg", "algo.hyperparameters.frames_per_batch=512",
               "algo.hyperparameters.warmup_frames=4096", base=SMALL_RUN)
    with pytest.raises(KeyboardInterrupt):
        train._run(cfg, tmp_path, StopAfter(batches=2))
    stage = train.Stage(cfg, tmp_path, "ugv", [])
    resumed = resume_model(stage.algo, str(tmp_path / "ugv_interrupted.pt"), stage.make_env(cfg.seed))
    assert len(resumed.replay_buffer) == 1024


def test_a_finished_stage_releases_its_replay_buffer(tmp_path):
    cfg = _cfg("group=ugv", "algo=maddpg", "algo.hyperparameters.frames_per_batch=512",
               "algo.hyperparameters.warmup_frames=0", "algo.hyperparameters.batch_size=128", base=SMALL_RUN)
    model = train.Stage(cfg, tmp_path, "ugv", []).run().model
    assert model.num_timesteps == 1024 and len(model.replay_buffer) == 0


def test_the_paper_presets_replay_buffer_of_8_uavs_fits_in_3_gb():
    cfg = _cfg("algo=maddpg", "preset=paper", base=[])
    assert cfg.env.uav.n_uavs == 8 and cfg.algo.hyperparameters.buffer_size == 10**6
    env = train.Stage(cfg, ROOT, "uav", []).make_env(0, num_envs=cfg.env.uav.num_envs)
    model = train.algorithm_class("maddpg")(env, "uav", verbose=0, **train.group_hyperparameters(cfg.algo, "uav"))
    assert model.replay_buffer_nbytes() <= 3 * 10**9


# ------------------------------------------------------------------------------------ loggers
def _steps(scalar_csv):
    """The steps of one of TorchRL's CSVLogger files (``step,value`` lines)."""
    return [int(line.split(",")[0]) for line in scalar_csv.read_text().splitlines()]


def test_periodic_and_final_evaluations_go_to_the_csv_logger_and_wandb(tmp_path):
    results = train.run(_cfg("group=ugv", "logger=wandb", "logger.mode=offline"), tmp_path)  # 1024 frames, eval_freq=512
    scalars = tmp_path / "csv" / "scalars" / "ugv"  # TorchRL's CSVLogger: a file per scalar, frames as the step
    assert _steps(scalars / "fps.csv") == [512, 1024]
    assert _steps(scalars / "eval" / "success_rate.csv") == [512, 1024]
    assert _steps(scalars / "eval" / "ugv" / "mean_reward.csv") == [512, 1024]
    assert (scalars / "final" / "success_rate.csv").read_text() == f"1024,{float(results['ugv']['success_rate'])}\n"
    assert _steps(scalars / "final" / "mean_steps.csv") == [1024]
    data = offline_wandb_record(tmp_path)
    assert b"ugv/eval/success_rate" in data and b"ugv/eval/ugv/mean_reward" in data
    assert b"ugv/final/success_rate" in data and b"ugv/final/mean_steps" in data and b"ugv/step" in data


def test_logger_tensorboard_writes_event_files_in_the_run_folder(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    results = train.run(_cfg("group=ugv", "logger=tensorboard"), tmp_path)
    events = EventAccumulator(str(tmp_path / "tensorboard"))
    events.Reload()
    assert [e.step for e in events.Scalars("ugv/fps")] == [512, 1024]
    assert [e.step for e in events.Scalars("ugv/eval/success_rate")] == [512, 1024]
    final = [(e.step, e.value) for e in events.Scalars("ugv/final/success_rate")]
    assert final == [(1024, pytest.approx(results["ugv"]["success_rate"]))]
    assert not (tmp_path / "wandb").exists()


def test_periodic_evaluations_reach_train_log_and_print_above_the_progress_bar(tmp_path):
    proc = subprocess.run([sys.executable, "train.py", *TINY, "group=ugv", "progress_bar=true", f"hydra.run.dir={tmp_path}"],
                          cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout
    log = (tmp_path / "train.log").read_text()
    assert "eval at 512 frames (ugv)" in log and "eval at 1024 frames (ugv)" in log
    # The bar (on stderr) is cleared before each log line (on stdout), which starts a line of its own.
    console = [part for part in re.split(r"[\r\n]", proc.stdout) if "eval at" in part]
    assert len(console) == 2 and all(part.startswith("[") for part in console), console


def test_the_learner_device_is_a_config_key(tmp_path):
    cfg = _cfg("group=ugv", "device=cpu")
    model = train.Stage(cfg, tmp_path, "ugv", []).run().model
    assert model.device == torch.device("cpu") and next(model.actor.parameters()).device.type == "cpu"
    for device, message in (("quantum", "device='quantum' is not a torch device"), ("cuda:3", "asks for CUDA")):
        if device.startswith("cuda") and torch.cuda.is_available():
            continue
        with pytest.raises(ValueError, match=message):
            train.Stage(_cfg("group=ugv", f"device={device}"), tmp_path / device, "ugv", []).run()


@pytest.mark.parametrize("collector", [["collector.workers=2"], ["collector.asynchronous=true"]])
def test_the_collector_is_a_config_group(collector, tmp_path):
    cfg = _cfg("group=ugv", *collector, "env.ugv.num_envs=16")
    stage = train.Stage(cfg, tmp_path, "ugv", []).run()
    model, result = stage.model, stage.result
    assert (model.collector_workers, model.async_collection) == (cfg.collector.workers, cfg.collector.asynchronous)
    assert model.num_timesteps == 1024 and result["episodes"] == 16
    with pytest.raises(ValueError, match="collector_workers must be an integer >= 1"):
        train.Stage(_cfg("group=ugv", "collector.workers=0"), tmp_path / "zero", "ugv", []).run()


@pytest.mark.parametrize("algo, small", [
    ("mappo", ["algo.hyperparameters.frames_per_batch=320", "algo.hyperparameters.minibatch_size=320",
               "algo.hyperparameters.epochs=1"]),
    ("maddpg", ["algo.hyperparameters.warmup_frames=256", "algo.hyperparameters.batch_size=64",
                "algo.hyperparameters.buffer_size=4096", "algo.hyperparameters.frames_per_batch=256"]),
])
def test_preset_paper_runs_end_to_end_for_both_algorithms(tmp_path, algo, small):
    cfg = _cfg("preset=paper", f"algo={algo}", "group=all", "mission.media=false", "mission.controllers=[learned]",
               "mission.episodes=2", "env.mission.max_steps=60", *small, base=SMALL_RUN)
    results = train.run(cfg, tmp_path)
    assert set(results["mission"]) == {f"{m}/{algo}" for m in ("meancrft", "meancrft_plus", "iadrl", "no_zones")}
    model = train.algorithm_class(algo).load(tmp_path / "uav_model.pt")
    assert (model.config.recurrent if algo == "mappo" else model.config.critic == "per_agent")
    assert "| meancrft/" in (tmp_path / "report.md").read_text()


def test_env_variants_train_one_set_model_across_vehicle_counts_in_both_stages(tmp_path, monkeypatch):
    """env.variants: each stage trains in turn in env.<group> with the variant's keys changed,
    the UAV stage on demos recorded for each variant's UGVs, and evaluates in env.<group>."""
    switches = []
    learn = MAPPO.learn
    monkeypatch.setattr(MAPPO, "learn", lambda self, *a, **k: switches.append((self.group, self.spec.n_agents,
                                                                               self.async_collection))
                        or learn(self, *a, **k))
    cfg = _cfg("group=uav", "algo.hyperparameters.network=set", "collector.asynchronous=true",
               "env.variant_batches=1", "total_timesteps=2048", "env.ugv.max_steps=16", "env.uav.max_steps=16",
               "env.variants.ugv=[{n_ugvs:1},{n_ugvs:3}]",
               "env.variants.uav=[{n_ugvs:1,n_uavs:2},{n_ugvs:3,n_uavs:6,zone_radius:30.0}]")
    results = train.run(cfg, tmp_path)
    # 512-frame batches of 16 steps (whole episodes), collected in this process: a worker would start anew at each switch
    assert switches == [("ugv", 1, False), ("ugv", 3, False)] * 2 + [("uav", 2, False), ("uav", 6, False)] * 2
    assert np.load(tmp_path / "ugv_demos_variant0.npz")["ugv_positions"].shape[2] == 1
    assert np.load(tmp_path / "ugv_demos_variant1.npz")["ugv_positions"].shape[2] == 3
    for group, agents in (("ugv", 2), ("uav", 4)):  # saved with, and evaluated in, env.<group>'s counts
        assert MAPPO.load(tmp_path / f"{group}_model.pt").spec.n_agents == agents
        assert 0.0 <= results[group]["success_rate"] <= 1.0


def test_env_variant_lead_frames_train_in_the_first_variant_alone_first(tmp_path, monkeypatch):
    switches = []
    learn = MAPPO.learn
    monkeypatch.setattr(MAPPO, "learn", lambda self, frames, **k: switches.append((self.spec.n_agents, frames))
                        or learn(self, frames, **k))
    cfg = _cfg("group=ugv", "algo.hyperparameters.network=set", "env.variant_batches=1", "total_timesteps=2048",
               "env.ugv.max_steps=16", "env.variants.ugv=[{n_ugvs:3},{n_ugvs:1}]", "env.variant_lead_frames.ugv=1024")
    train.run(cfg, tmp_path)
    assert switches == [(3, 1024), (3, 512), (1, 512)]  # 512-frame batches: the lead, then one batch each


@pytest.mark.parametrize("override, message", [
    ("env.variants.ugv=[{n_ugv:1}]", r"env.variants.ugv changes \['n_ugv'\], which are not env.ugv keys"),
    ("env.variant_lead_frames.ugv=1024", r"env.variant_lead_frames.ugv=1024 leads with the first of env.variants.ugv, "
                                         "which has none"),
    ("env.variant_lead_frames.ugv=-1", "env.variant_lead_frames.ugv must be a non-negative frame count, got -1"),
    ("+env.variant_lead_frames.mission=1", "env.variant_lead_frames has group 'mission'"),
    ("env.variants.ugv=[{num_envs:4}]", r"changes \['num_envs'\]"),
    ("env.variant_batches=0", "env.variant_batches must be a positive integer, got 0"),
])
def test_bad_env_variants_are_named(tmp_path, override, message):
    with pytest.raises(ValueError, match=message):
        train.run(_cfg("group=ugv", override), tmp_path)


def test_a_lead_that_is_no_whole_number_of_batches_is_named(tmp_path):
    cfg = _cfg("group=ugv", "algo.hyperparameters.network=set", "env.variants.ugv=[{n_ugvs:1}]",
               "env.variant_lead_frames.ugv=1000")
    with pytest.raises(ValueError, match=r"env.variant_lead_frames.ugv=1000 must be a multiple of the stage's "
                                         r"frames_per_batch \(512\)"):
        train.run(cfg, tmp_path)


def test_variants_in_other_counts_need_a_set_network(tmp_path):
    with pytest.raises(ValueError, match="fixed-slot networks"):
        train.run(_cfg("group=ugv", "env.variants.ugv=[{n_ugvs:1}]"), tmp_path)


def test_env_paper_counts_builds_every_variant_of_the_papers_counts_and_radii(tmp_path):
    cfg = _cfg("env=paper_counts", "env.ugv.num_envs=4", "env.uav.num_envs=4", base=[])
    cells = set()
    for group in ("ugv", "uav"):
        for env in train.Stage(cfg, tmp_path, group).variant_envs():
            s = env.task.scenario
            cells.add((group, s.n_ugvs, s.n_uavs if group == "uav" else 0, s.zone_radius, s.arena))
    assert cells == {("ugv", n, 0, r, a) for n in (1, 2, 4) for r, a in ((25.0, 25.0), (10.0, 20.0))} | {
        ("uav", g, u, r, a) for g, u in ((1, 2), (2, 8), (4, 16)) for r, a in ((25.0, 25.0), (10.0, 20.0))}


def test_env_paper_counts_curriculum_leads_with_four_uavs_then_the_cells_in_32_step_episodes(tmp_path):
    cfg = _cfg("env=paper_counts_curriculum", "algo=maddpg", "env.uav.num_envs=4", base=[])
    envs = train.Stage(cfg, tmp_path, "uav").variant_envs()
    cells = [(e.task.scenario.n_ugvs, e.task.scenario.n_uavs, e.task.scenario.zone_radius) for e in envs]
    assert cells == [(2, 4, 25.0)] + [(g, u, r) for r in (25.0, 10.0) for g, u in ((1, 2), (2, 8), (4, 16))]
    assert {e.task.max_steps for e in envs} == {32} and cfg.env.uav.max_steps == 150   # the evaluations keep 150
    for algo in ("maddpg", "mappo"):   # the lead is a whole number of either algorithm's UAV batches
        algo_cfg = _cfg("env=paper_counts_curriculum", f"algo={algo}", base=[]).algo
        config = algorithm_class(algo_cfg.name).Config(**train.group_hyperparameters(algo_cfg, "uav"))
        assert cfg.env.variant_lead_frames.uav % config.frames_per_batch == 0

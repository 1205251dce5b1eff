"""Logging on TorchRL's loggers: the metrics table is appended to, every scalar reaches every
logger with frames as the step, and a run's wandb runs are one per stage, grouped by sweep."""

import csv
from pathlib import Path

from hydra import compose, initialize_config_dir
from torchrl.record.loggers import CSVLogger

from meancrft_rl.algos import MetricsLogger
from meancrft_rl.cli import schema
from meancrft_rl.cli.wandb_run import RunLoggers

ROOT = Path(__file__).resolve().parents[1]
schema.register()


class FakeModel:
    """What MetricsLogger reads of a model, stepped by hand: one batch of 512 frames per iteration."""

    def __init__(self, num_timesteps=0):
        self.num_timesteps, self.num_updates, self.fps, self.last_batch_stats = num_timesteps, 0, 1000.0, {}


def _iterate(metrics, model, losses=None, stats=None):
    model.num_timesteps += 512
    if losses is not None:
        model.num_updates += 1
        metrics.on_update(losses)
    model.last_batch_stats = stats or {}
    metrics.on_iteration_end()


def _rows(path_or_file):
    f = open(path_or_file, newline="") if isinstance(path_or_file, Path) else path_or_file
    with f:
        return list(csv.DictReader(f))


def test_the_metrics_table_is_appended_to_not_rewritten(tmp_path):
    path = tmp_path / "metrics.csv"
    model, metrics = FakeModel(), MetricsLogger(path)
    metrics.init_callback(model)
    _iterate(metrics, model, {"loss": 1.0}, {"episode_return": -3.0})
    first = open(path, newline="")  # the file as it is after the first row: a rewrite would replace it
    for _ in range(3):
        _iterate(metrics, model, {"loss": 0.5}, {"episode_return": -2.0})
    assert [int(r["frames"]) for r in _rows(first)] == [512, 1024, 1536, 2048]  # the same file, grown
    assert _rows(path) == _rows(tmp_path / "metrics.csv") and len(metrics.rows) == 4


def test_a_column_that_appears_later_rewrites_the_table_once(tmp_path):
    # MADDPG before and after its warm-up: no losses, then losses.
    path = tmp_path / "metrics.csv"
    model, metrics = FakeModel(), MetricsLogger(path)
    metrics.init_callback(model)
    _iterate(metrics, model)
    _iterate(metrics, model)
    before = open(path, newline="")
    _iterate(metrics, model, {"loss_actor": 0.1, "loss_critic": 2.0})
    after = open(path, newline="")
    _iterate(metrics, model, {"loss_actor": 0.2, "loss_critic": 1.0})
    assert [int(r["frames"]) for r in _rows(before)] == [512, 1024]  # replaced by the grown table
    rows = _rows(after)  # appended to since
    assert [int(r["frames"]) for r in rows] == [512, 1024, 1536, 2048]
    assert list(rows[0]) == ["frames", "updates", "fps", "loss_actor", "loss_critic"]
    assert [r["loss_critic"] for r in rows] == ["", "", "2.0", "1.0"]


def test_a_resumed_table_keeps_the_rows_up_to_the_checkpoint_and_appends(tmp_path):
    path = tmp_path / "metrics.csv"
    model, metrics = FakeModel(), MetricsLogger(path)
    metrics.init_callback(model)
    for _ in range(4):
        _iterate(metrics, model, {"loss": 1.0})
    # Resumed from the checkpoint at 2048 frames: the table continues as it is, appended to.
    model = FakeModel(2048)
    resumed = MetricsLogger(path, append=True)
    resumed.init_callback(model)
    kept = open(path, newline="")
    _iterate(resumed, model, {"loss": 1.0})
    assert [int(r["frames"]) for r in _rows(kept)] == [512, 1024, 1536, 2048, 2560]
    # Resumed from 1024 frames: the later rows go (one rewrite), the new ones follow.
    model = FakeModel(1024)
    earlier = MetricsLogger(path, append=True)
    earlier.init_callback(model)
    _iterate(earlier, model, {"loss": 1.0})
    assert [int(r["frames"]) for r in _rows(path)] == [512, 1024, 1536]
    assert [r["frames"] for r in earlier.rows] == [512, 1024, 1536]


def test_a_row_cut_short_is_dropped_when_resuming(tmp_path):
    path = tmp_path / "metrics.csv"
    path.write_text("frames,updates,loss\n512,1,0.5\n1024,2,0.4\n1536,3,0.")  # killed mid-line
    model = FakeModel(1536)
    metrics = MetricsLogger(path, append=True)
    metrics.init_callback(model)
    _iterate(metrics, model, {"loss": 0.3})
    assert [(r["frames"], r["loss"]) for r in _rows(path)] == [("512", "0.5"), ("1024", "0.4"), ("2048", "0.3")]


def test_every_row_goes_to_every_torchrl_logger_with_frames_as_the_step(tmp_path):
    class Recording:
        def __init__(self):
            self.calls = []

        def log_metrics(self, metrics, step=None):
            self.calls.append((step, dict(metrics)))

    csv_logger, recording = CSVLogger("csv", log_dir=str(tmp_path)), Recording()
    model = FakeModel()
    metrics = MetricsLogger(tmp_path / "metrics.csv", loggers=[csv_logger, recording], prefix="ugv/")
    metrics.init_callback(model)
    _iterate(metrics, model)
    _iterate(metrics, model, {"loss": 0.5}, {"episode_return": -2.0})
    assert [step for step, _ in recording.calls] == [512, 1024]
    assert recording.calls[1][1] == {"ugv/updates": 1, "ugv/fps": 1000.0, "ugv/episode_return": -2.0, "ugv/loss": 0.5}
    scalars = tmp_path / "csv" / "scalars" / "ugv"
    assert (scalars / "fps.csv").read_text() == "512,1000.0\n1024,1000.0\n"
    assert (scalars / "loss.csv").read_text() == "1024,0.5\n"


def _cfg(*overrides, hydra_config=False):
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides), return_hydra_config=hydra_config)


def test_a_sweeps_wandb_runs_are_one_per_stage_grouped_by_the_sweep(tmp_path):
    from hydra.core.hydra_config import HydraConfig

    hydra_cfg = _cfg("logger=wandb", "hydra.sweep.dir=runs/multirun/sweep-day/sweep-time", hydra_config=True)
    hydra_cfg.hydra.mode = "MULTIRUN"
    HydraConfig.instance().set_config(hydra_cfg)
    loggers = RunLoggers(_cfg("logger=wandb", "logger.mode=offline", "seed=7"), tmp_path)
    try:
        ugv = loggers.stage("ugv")[-1].experiment
        assert (ugv.group, ugv.job_type, ugv.config["seed"], ugv.config["logger"]["mode"]) == \
            ("sweep-day/sweep-time", "ugv", 7, "offline")
        uav = loggers.stage("uav")[-1].experiment
        assert (uav.group, uav.job_type) == ("sweep-day/sweep-time", "uav") and uav.id != ugv.id
    finally:
        loggers.close()
        HydraConfig.instance().cfg = None
    assert loggers.wandb is None and (tmp_path / "csv" / "texts" / "hparams0.txt").is_file()

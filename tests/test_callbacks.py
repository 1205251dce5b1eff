"""Callbacks: counters, early stop, evaluation with best model, checkpoints, metrics CSV."""

import csv

import pytest

from meancrft_rl.algos import (MAPPO, BaseCallback, CallbackList, CheckpointCallback, EvalCallback, LambdaCallback,
                               MetricsLogger, StopTrainingOnSuccessRate)
from meancrft_rl.envs import UGVEnv

SMALL = dict(frames_per_batch=512, minibatch_size=256, epochs=2)


def _model(seed=0):
    return MAPPO(UGVEnv(num_envs=16, n_ugvs=1, n_targets=1, n_obstacles=0, max_steps=40, seed=seed), "ugv", seed=seed, **SMALL)


class Counting(BaseCallback):
    def __init__(self):
        super().__init__()
        self.events = []

    def _on_training_start(self, total_timesteps):
        self.events.append(("start", total_timesteps))

    def _on_batch(self, batch):
        self.events.append(("batch", self.num_timesteps))

    def _on_update(self, losses):
        assert "loss" in losses

    def _on_training_end(self):
        self.events.append(("end", self.num_timesteps))


def test_callback_counters_and_order():
    model = _model()
    cb = Counting()
    model.learn(2048, callback=cb)
    # 2048 frames in batches of 512: 4 batches; 2 epochs x (512 / 256) minibatches = 4 updates per batch.
    assert cb.n_batches == 4 and cb.n_updates == 16 and model.num_updates == 16
    assert cb.events[0] == ("start", 2048) and cb.events[-1] == ("end", 2048)
    assert [e[1] for e in cb.events if e[0] == "batch"] == [512, 1024, 1536, 2048]


def test_returning_false_stops_training():
    model = _model()
    model.learn(10_000, callback=LambdaCallback(on_batch=lambda m, batch: m.num_timesteps < 1024))
    # Stopped before training on the second batch: it is dropped, and counts for nothing.
    assert model.num_timesteps == 512 and model.num_updates == 4
    model = _model()
    model.learn(10_000, callback=LambdaCallback(on_update=lambda m, losses: m.num_updates < 3))
    assert model.num_updates == 3 and model.num_timesteps == 512


def test_eval_callback_saves_best_and_stops_on_success(tmp_path):
    model = _model()
    stop = StopTrainingOnSuccessRate(threshold=0.0, verbose=0)  # any evaluation reaches 0: stop at the first
    evaluation = EvalCallback(UGVEnv(num_envs=8, n_ugvs=1, n_targets=1, n_obstacles=0, max_steps=40, seed=99),
                              n_eval_episodes=8, eval_freq=1024, best_model_save_path=tmp_path,
                              callback_after_eval=stop, verbose=0)
    model.learn(8192, callback=CallbackList([evaluation]))
    assert model.num_timesteps == 1024 and len(evaluation.evaluations) == 1
    assert (tmp_path / "best_model.pt").exists()
    best = MAPPO.load(tmp_path / "best_model.pt")
    assert best.num_timesteps == 1024


def test_eval_callback_evaluates_the_final_model_once_when_asked(tmp_path):
    def evaluation(eval_freq, **kwargs):
        return EvalCallback(UGVEnv(num_envs=8, n_ugvs=1, n_targets=1, n_obstacles=0, max_steps=40, seed=99),
                            n_eval_episodes=8, eval_freq=eval_freq, verbose=0, **kwargs)

    at_end = evaluation(10**6, eval_at_end=True, best_model_save_path=tmp_path)
    _model().learn(1024, callback=at_end)
    assert [frames for frames, _ in at_end.evaluations] == [1024]
    assert MAPPO.load(tmp_path / "best_model.pt").num_timesteps == 1024
    just_evaluated = evaluation(1024, eval_at_end=True)  # the periodic evaluation already saw the final model
    _model().learn(1024, callback=just_evaluated)
    assert [frames for frames, _ in just_evaluated.evaluations] == [1024]
    default = evaluation(10**6)
    _model().learn(1024, callback=default)
    assert default.evaluations == []


def test_checkpoint_callback_and_metrics_csv(tmp_path):
    model = _model()
    metrics = MetricsLogger(tmp_path / "metrics.csv")
    model.learn(2048, callback=[CheckpointCallback(1024, tmp_path, name_prefix="ckpt"), metrics])
    assert sorted(p.name for p in tmp_path.glob("ckpt_*.pt")) == ["ckpt_1024.pt", "ckpt_2048.pt"]
    rows = list(csv.DictReader((tmp_path / "metrics.csv").open()))
    assert [int(r["frames"]) for r in rows] == [512, 1024, 1536, 2048]
    assert {"fps", "reward_mean", "loss"} <= set(rows[0])


def test_callback_arguments_are_checked():
    with pytest.raises(ValueError, match="threshold"):
        StopTrainingOnSuccessRate(1.5)
    with pytest.raises(ValueError, match="eval_freq"):
        EvalCallback(UGVEnv(), eval_freq=0)
    with pytest.raises(TypeError, match="callback"):
        _model().learn(512, callback=lambda: None)
    with pytest.raises(ValueError, match="callback_after_eval"):
        _model().learn(512, callback=StopTrainingOnSuccessRate(0.5))


def test_evaluations_go_to_the_loggers_and_the_log(tmp_path, caplog):
    import logging

    from torchrl.record.loggers import CSVLogger

    evaluation = EvalCallback(UGVEnv(num_envs=8, n_ugvs=1, n_targets=1, n_obstacles=0, max_steps=40, seed=99),
                              n_eval_episodes=8, eval_freq=512, loggers=[CSVLogger("csv", log_dir=str(tmp_path))],
                              prefix="ugv/")
    with caplog.at_level(logging.INFO, logger="meancrft_rl"):
        _model().learn(1024, callback=evaluation)
    scalars = tmp_path / "csv" / "scalars" / "ugv" / "eval"
    lines = (scalars / "success_rate.csv").read_text().splitlines()
    assert [int(line.split(",")[0]) for line in lines] == [512, 1024]  # frames as the step
    assert [float(line.split(",")[1]) for line in lines] == [r["success_rate"] for _, r in evaluation.evaluations]
    assert (scalars / "ugv" / "mean_reward.csv").is_file() and (scalars / "episodes.csv").read_text() == "512,8.0\n1024,8.0\n"
    assert "eval at 512 frames (ugv)" in caplog.text and "eval at 1024 frames (ugv)" in caplog.text


def test_console_logging_goes_through_tqdm_while_the_progress_bar_is_up():
    import logging
    import sys

    root = logging.getLogger()
    console = logging.StreamHandler(sys.stderr)
    root.addHandler(console)
    seen = []
    try:
        _model().learn(1024, progress_bar=True,
                       callback=LambdaCallback(on_batch=lambda m, b: seen.append([type(h).__name__ for h in root.handlers])))
        assert seen and all("_TqdmLoggingHandler" in names and "StreamHandler" not in names for names in seen)
        assert console in root.handlers and not any(type(h).__name__ == "_TqdmLoggingHandler" for h in root.handlers)
    finally:
        root.removeHandler(console)

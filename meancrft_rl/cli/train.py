"""``python train.py``: the two-stage pipeline of the paper, one stage per agent group.

Stage ``ugv``: train the UGVs in ``UGVEnv``. Stage ``uav``: record UGV demo trajectories with
the trained (or given) UGV model, then train the UAVs in ``UAVEnv`` on them. Every run writes
to its Hydra output folder (``runs/<date>/<time>/``): the resolved config, checkpoints, the
demo file, metrics as CSV, and a training-curve PNG per group.
"""

from __future__ import annotations

import json
import logging
import signal
import sys
import threading
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Optional

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from ..algos import (CheckpointCallback, EvalCallback, LambdaCallback, MetricsLogger, algorithm_class, evaluate_policy,
                     load_model)
from ..envs import record_ugv_demos
from ..io import atomic_write_text
from ..metrics import task_metrics
from ..viz import training_curves
from ..policies import ScriptedPolicy
from .evaluate import evaluate_mission
from . import schema
from .schema import group_hyperparameters, stage_timesteps
from .wandb_run import start_wandb

log = logging.getLogger("meancrft_rl.train")

TRAINING_STAGES = ("ugv", "uav")


class Interrupt:
    """Set by SIGINT (Ctrl-C, even when inherited as ignored from a background shell) or SIGTERM
    (a cluster's pre-emption). Training stops at the next batch or update boundary and saves a
    checkpoint; a second signal aborts at once."""

    def __init__(self):
        self.signal: Optional[str] = None

    def handle(self, signum, frame) -> None:
        if self.signal is not None:
            raise KeyboardInterrupt(signal.Signals(signum).name)
        self.signal = signal.Signals(signum).name
        log.warning("%s: stopping after the current update and saving a checkpoint (again to abort)", self.signal)

    def callback(self) -> LambdaCallback:
        return LambdaCallback(on_batch=lambda model, batch: self.signal is None,
                              on_update=lambda model, losses: self.signal is None)

    @contextmanager
    def installed(self):
        if threading.current_thread() is not threading.main_thread():
            yield self
            return
        previous = {sig: signal.signal(sig, self.handle) for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            yield self
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)


def imitation_teacher(env, group: str, hyperparameters: dict) -> Optional[ScriptedPolicy]:
    """The teacher of a stage whose hyperparameters imitate one (``imitation_coef > 0``): the
    library's scripted controller for the group; ``None`` otherwise."""
    return ScriptedPolicy(env, group) if hyperparameters.get("imitation_coef", 0) > 0 else None


class Stage:
    """Trains one group: environment, model, callbacks, checkpoints, curves."""

    def __init__(self, cfg: DictConfig, out: Path, group: str, sinks, interrupt: Optional[Interrupt] = None):
        self.cfg, self.out, self.group, self.sinks = cfg, out, group, sinks
        self.interrupt = interrupt or Interrupt()
        self.algo = algorithm_class(cfg.algo.name)

    def make_env(self, seed: int, num_envs: Optional[int] = None, **extra):
        """The stage's environment (``env.<group>``, built by ``hydra.utils.instantiate``)."""
        if num_envs is not None:
            extra["num_envs"] = num_envs
        return instantiate(self.cfg.env[self.group], seed=seed, **extra, _convert_="all")

    def final_evaluation_env(self, **extra):
        """The env of the stage's reported evaluation (``eval_episodes`` episodes)."""
        return self.make_env(self.cfg.seed + 40_000, num_envs=min(self.cfg.env.eval_num_envs, self.cfg.eval_episodes),
                             **extra)

    def run(self, resume: Optional[str] = None, **env_extra):
        cfg = self.cfg
        env = self.make_env(cfg.seed, **env_extra)
        eval_env = self.make_env(cfg.seed + 10_000, num_envs=min(cfg.env.eval_num_envs, cfg.eval_episodes), **env_extra)
        hyper = group_hyperparameters(cfg.algo, self.group)
        teacher = imitation_teacher(env, self.group, hyper)
        if resume:
            model = self._resumed(resume, env, teacher)
        else:
            model = self.algo(env, self.group, seed=cfg.seed, teacher=teacher, **hyper)
        budget = stage_timesteps(cfg, self.group)
        remaining = max(budget - model.num_timesteps, 0)
        metrics = MetricsLogger(self.out / f"metrics_{self.group}.csv", sinks=self.sinks, prefix=f"{self.group}/",
                                append=bool(resume))
        evaluation = EvalCallback(eval_env, n_eval_episodes=min(cfg.eval_episodes, 100), eval_freq=cfg.eval_freq,
                                  best_model_save_path=self.out / self.group, verbose=1)
        checkpoints = CheckpointCallback(max(cfg.eval_freq, model.frames_per_batch), self.out / self.group, name_prefix="checkpoint")
        if remaining and self.interrupt.signal is None:
            model.learn(remaining, callback=[metrics, evaluation, checkpoints, self.interrupt.callback()],
                        progress_bar=cfg.progress_bar)
        interrupted = self.interrupt.signal is not None
        path = model.save(self.out / f"{self.group}_{'interrupted' if interrupted else 'model'}.pt")
        training_curves(self.out / f"training_curve_{self.group}.png", {cfg.algo.name: metrics.rows},
                        {cfg.algo.name: evaluation.evaluations}, title=f"{cfg.algo.name.upper()} {self.group.upper()} training")
        if interrupted:
            if hasattr(model, "save_replay_buffer"):  # what an exact resume needs besides the model
                model.save_replay_buffer(replay_buffer_path(path))
            log.warning("interrupted: saved %s; continue with resume=%s", path, path)
            raise KeyboardInterrupt
        model.release_training_memory()  # the final model only predicts from here on
        # The saved final model is the one evaluated, reported, replayed for the UAV stage's demos
        # and flown in the mission; the periodic evaluations' best stays in <group>/best_model.pt.
        # Its episodes have a seed of their own: the number depends on the model alone, not on how
        # many periodic evaluations drew from the other env.
        result = final_evaluation(model, self.final_evaluation_env(**env_extra), cfg.eval_episodes)
        log.info("%s %s: %s", cfg.algo.name, self.group, json.dumps(result))
        return model, result, path

    def _resumed(self, checkpoint: str, env, teacher):
        model = self.algo.load(checkpoint, env=env, teacher=teacher)
        buffer = replay_buffer_path(checkpoint)
        if hasattr(model, "load_replay_buffer"):
            if buffer.is_file():
                model.load_replay_buffer(buffer)
            else:
                log.warning("no replay buffer beside %s (%s): the resumed %s stage starts with an empty one, so it "
                            "does not continue exactly", checkpoint, buffer.name, self.group)
        log.info("resuming %s from %s at %d frames", self.group, checkpoint, model.num_timesteps)
        return model


def final_evaluation(model, env, episodes: int) -> dict[str, Any]:
    """A stage's reported evaluation: :func:`evaluate_policy` plus the task metrics of its episodes."""
    summary, arrays = evaluate_policy(model, env, episodes, return_episodes=True)
    return {**summary, **task_metrics(arrays)}


def replay_buffer_path(checkpoint) -> Path:
    """Where the CLI keeps the replay buffer that goes with a checkpoint: ``<stem>_replay_buffer.pt`` beside it."""
    checkpoint = Path(checkpoint)
    return checkpoint.with_name(f"{checkpoint.stem}_replay_buffer.pt")


def run_folder(checkpoint: Optional[str], default: str) -> str:
    """The run folder a ``resume=`` continues in: the one holding the checkpoint's ``config.yaml``
    (``<run>/ugv_interrupted.pt``, ``<run>/ugv/checkpoint_N.pt``); ``default`` without ``resume``
    or for a checkpoint outside a run folder."""
    if not checkpoint:
        return default
    parent = Path(checkpoint).resolve().parent
    for folder in (parent, parent.parent):
        if (folder / "config.yaml").is_file():
            return str(folder)
    return default


def run(cfg: DictConfig, out: Path) -> dict[str, Any]:
    """Run the configured stages; returns the final evaluation per stage."""
    with Interrupt().installed() as interrupt:
        return _run(cfg, out, interrupt)


def _run(cfg: DictConfig, out: Path, interrupt: Interrupt) -> dict[str, Any]:
    torch.set_num_threads(int(cfg.threads))
    algorithm_class(cfg.algo.name)  # fail on an unknown algorithm, hyperparameter or budget before any work
    stages = list(cfg.group.stages)
    if "uav" in stages and "ugv" not in stages and cfg.ugv_model is None:
        log.warning("group=uav without ugv_model=<checkpoint>: training a UGV model first")
        stages = ["ugv", *stages]
    for group in (g for g in stages if g in TRAINING_STAGES):
        group_hyperparameters(cfg.algo, group)
        stage_timesteps(cfg, group)
    if {"ugv", "uav"} <= set(stages) and cfg.env.ugv.n_ugvs != cfg.env.uav.n_ugvs:
        raise ValueError(f"env.ugv.n_ugvs={cfg.env.ugv.n_ugvs} and env.uav.n_ugvs={cfg.env.uav.n_ugvs} must match: "
                         "the UAV stage replays the UGV model's trajectories")
    resume_group = _checkpoint_group(cfg.resume) if cfg.resume else None
    # Resumed in its own run folder, a run keeps the stages it finished before the resumed one.
    finished = _finished_stages(out, stages[:stages.index(resume_group)]) if resume_group in stages else {}
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "config.yaml", OmegaConf.to_yaml(cfg, resolve=True))
    sinks, wandb_run = start_wandb(cfg, out)
    results: dict[str, Any] = {}
    ugv_checkpoint: Optional[str] = cfg.ugv_model
    try:
        models = {}
        for group in stages:
            if group == "mission":
                results["mission"] = evaluate_mission(cfg, out, models, cfg.env, cfg.algo.name, sinks)
            elif group in finished:
                models[group], results[group] = finished[group]
                log.info("%s stage finished before the resume: keeping %s", group, out / f"{group}_model.pt")
            else:
                stage = Stage(cfg, out, group, sinks, interrupt)
                resume = cfg.resume if resume_group == group else None
                extra = {"ugv_demos": _record_demos(cfg, out, ugv_checkpoint)} if group == "uav" else {}
                models[group], results[group], _ = stage.run(resume, **extra)
            if group == "ugv":
                ugv_checkpoint = str(out / "ugv_model.pt")
            atomic_write_text(out / "results.json", json.dumps(results, indent=2))
    finally:
        if wandb_run is not None:
            wandb_run.finish()
    return results


def _finished_stages(out: Path, groups: list[str]) -> dict[str, tuple]:
    """``{group: (model, result)}`` of the training stages a run folder already finished."""
    path = out / "results.json"
    previous = json.loads(path.read_text()) if path.is_file() else {}
    return {g: (load_model(out / f"{g}_model.pt"), previous[g]) for g in groups
            if g in previous and (out / f"{g}_model.pt").is_file()}


def _record_demos(cfg: DictConfig, out: Path, ugv_checkpoint: str):
    if not Path(ugv_checkpoint).is_file():
        raise ValueError(f"ugv_model={ugv_checkpoint} does not exist")
    env = Stage(cfg, out, "ugv", []).make_env(cfg.seed + 20_000)
    ugv_model = load_model(ugv_checkpoint, env=env)  # whichever algorithm trained it
    if ugv_model.group != "ugv":
        raise ValueError(f"ugv_model={ugv_checkpoint} is a model of group {ugv_model.group!r}, not 'ugv'")
    path = out / "ugv_demos.npz"
    demos = record_ugv_demos(env, ugv_model.deterministic_policy(), cfg.demo_episodes, path)
    log.info("recorded %d UGV demo episodes to %s", len(demos), path)
    return demos


def _checkpoint_group(path: str) -> str:
    return load_model(path).group


def main() -> None:
    """``meancrft-train`` / ``python train.py``: Hydra composes the config, :func:`run` trains."""
    schema.register()
    _hydra_main()


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def _hydra_main(cfg: DictConfig) -> None:
    try:
        run(cfg, Path(HydraConfig.get().runtime.output_dir))
    except KeyboardInterrupt:
        sys.exit(130)  # the checkpoint is saved and the resume= override logged

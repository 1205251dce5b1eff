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
import threading
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Optional

import torch
from omegaconf import DictConfig, OmegaConf

from ..algos import (MADDPG, MAPPO, CheckpointCallback, EvalCallback, LambdaCallback, MetricsLogger, evaluate_policy,
                     load_model)
from ..envs import UAVEnv, UGVEnv, record_ugv_demos
from ..io import atomic_write_text
from ..plots import training_curves
from ..policies import ScriptedPolicy
from ..world import RewardConfig
from .evaluate import evaluate_mission
from .schema import group_hyperparameters, kwargs_of, stage_timesteps
from .wandb_run import start_wandb

log = logging.getLogger("meancrft_rl.train")

ALGORITHMS = {"maddpg": MADDPG, "mappo": MAPPO}
ENVS = {"ugv": UGVEnv, "uav": UAVEnv}


def algorithm_class(name: str):
    if name not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {name!r}; choose one of {sorted(ALGORITHMS)}")
    return ALGORITHMS[name]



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
        kwargs = kwargs_of(self.cfg.env[self.group])
        kwargs["reward"] = RewardConfig(**kwargs["reward"])
        if num_envs is not None:
            kwargs["num_envs"] = num_envs
        return ENVS[self.group](seed=seed, **kwargs, **extra)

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
            model = self.algo.load(resume, env=env, teacher=teacher)
            log.info("resuming %s from %s at %d frames", self.group, resume, model.num_timesteps)
        else:
            model = self.algo(env, self.group, seed=cfg.seed, teacher=teacher, **hyper)
        budget = stage_timesteps(cfg, self.group)
        remaining = max(int(budget) - model.num_timesteps, 0)
        metrics = MetricsLogger(self.out / f"metrics_{self.group}.csv", sinks=self.sinks, prefix=f"{self.group}/")
        evaluation = EvalCallback(eval_env, n_eval_episodes=min(cfg.eval_episodes, 100), eval_freq=cfg.eval_freq,
                                  best_model_save_path=self.out / self.group, verbose=1)
        checkpoints = CheckpointCallback(max(cfg.eval_freq, model.frames_per_batch), self.out / self.group, name_prefix="checkpoint")
        if remaining and self.interrupt.signal is None:
            model.learn(remaining, callback=[metrics, evaluation, checkpoints, self.interrupt.callback()],
                        progress_bar=cfg.progress_bar)
        interrupted = self.interrupt.signal is not None
        path = model.save(self.out / f"{self.group}_{'interrupted' if interrupted else 'model'}.pt")
        training_curves(self.out / f"training_curve_{self.group}.png", {cfg.algo.name: metrics.rows},
                        title=f"{cfg.algo.name.upper()} {self.group.upper()} training")
        if interrupted:
            log.warning("interrupted: saved %s; continue with resume=%s", path, path)
            raise KeyboardInterrupt
        # The saved final model is the one evaluated, reported, replayed for the UAV stage's demos
        # and flown in the mission; the periodic evaluations' best stays in <group>/best_model.pt.
        # Its episodes have a seed of their own: the number depends on the model alone, not on how
        # many periodic evaluations drew from the other env.
        result = evaluate_policy(model, self.final_evaluation_env(**env_extra), cfg.eval_episodes)
        log.info("%s %s: %s", cfg.algo.name, self.group, json.dumps(result))
        return model, result, path


def run(cfg: DictConfig, out: Path) -> dict[str, Any]:
    """Run the configured stages; returns the final evaluation per stage."""
    with Interrupt().installed() as interrupt:
        return _run(cfg, out, interrupt)


def _run(cfg: DictConfig, out: Path, interrupt: Interrupt) -> dict[str, Any]:
    torch.set_num_threads(int(cfg.threads))
    algorithm_class(cfg.algo.name)  # fail on an unknown algorithm or hyperparameter before any work
    group_hyperparameters(cfg.algo, "ugv")
    stage_timesteps(cfg, "ugv")
    if cfg.env.ugv.n_ugvs != cfg.env.uav.n_ugvs:
        raise ValueError(f"env.ugv.n_ugvs={cfg.env.ugv.n_ugvs} and env.uav.n_ugvs={cfg.env.uav.n_ugvs} must match: "
                         "the UAV stage replays the UGV model's trajectories")
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "config.yaml", OmegaConf.to_yaml(cfg, resolve=True))
    sinks, wandb_run = start_wandb(cfg, out)
    results: dict[str, Any] = {}
    ugv_checkpoint: Optional[str] = cfg.ugv_model
    resume_group = _checkpoint_group(cfg.resume) if cfg.resume else None
    try:
        stages = list(cfg.group.stages)
        if "uav" in stages and "ugv" not in stages and ugv_checkpoint is None:
            log.warning("group=uav without ugv_model=<checkpoint>: training a UGV model first")
            stages = ["ugv", *stages]
        models = {}
        for group in stages:
            if group == "mission":
                results["mission"] = evaluate_mission(cfg, out, models, cfg.env, cfg.algo.name, sinks)
                continue
            stage = Stage(cfg, out, group, sinks, interrupt)
            resume = cfg.resume if resume_group == group else None
            if group == "ugv":
                models["ugv"], results["ugv"], path = stage.run(resume)
                ugv_checkpoint = str(path)
            else:
                demos = _record_demos(cfg, out, ugv_checkpoint)
                models["uav"], results["uav"], _ = stage.run(resume, ugv_demos=demos)
            atomic_write_text(out / "results.json", json.dumps(results, indent=2))
        atomic_write_text(out / "results.json", json.dumps(results, indent=2))
    finally:
        if wandb_run is not None:
            wandb_run.finish()
    return results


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

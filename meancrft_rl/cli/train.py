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
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Optional, Sequence

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from ..algos import algorithm_class, load_model, whole_episode_batches
from ..envs import record_ugv_demos
from ..io import atomic_write_text
from ..pipeline import StageSettings, imitation_teacher, resume_model, train_group
from .evaluate import evaluate_mission
from . import schema
from .schema import group_hyperparameters, overridden_stage_budgets, physics_config, stage_timesteps
from .wandb_run import RunLoggers

log = logging.getLogger("meancrft_rl.train")

TRAINING_STAGES = ("ugv", "uav")
MAX_VARIANTS = 9
"""Training envs per stage in ``env.variants``: their seeds stay clear of the evaluation and demo envs'."""


class Interrupt:
    """Set by SIGINT (Ctrl-C, even when inherited as ignored from a background shell) or SIGTERM
    (a cluster's pre-emption). Training stops at the next batch or update boundary and saves a
    checkpoint (``train_group``'s ``stop``); a second signal aborts at once."""

    def __init__(self):
        self.signal: Optional[str] = None

    def handle(self, signum, frame) -> None:
        if self.signal is not None:
            raise KeyboardInterrupt(signal.Signals(signum).name)
        self.signal = signal.Signals(signum).name
        log.warning("%s: stopping after the current update and saving a checkpoint (again to abort)", self.signal)

    def should_stop(self, model) -> bool:
        return self.signal is not None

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


class Stage:
    """One group's stage as the config describes it: its environments, model and settings,
    trained by :func:`meancrft_rl.pipeline.train_group`."""

    def __init__(self, cfg: DictConfig, out: Path, group: str, loggers=(), interrupt: Optional[Interrupt] = None):
        """``loggers``: the TorchRL loggers the stage's metrics and evaluations go to."""
        self.cfg, self.out, self.group, self.loggers = cfg, out, group, list(loggers)
        self.interrupt = interrupt or Interrupt()
        self.algo = algorithm_class(cfg.algo.name)

    def make_env(self, seed: int, num_envs: Optional[int] = None, **extra):
        """The stage's environment (``env.<group>`` in the world of ``env.physics``, built by
        ``hydra.utils.instantiate``)."""
        if num_envs is not None:
            extra["num_envs"] = num_envs
        # Partial, so that the PhysicsConfig reaches the env as it is (instantiate would turn it into a dict).
        make = instantiate(self.cfg.env[self.group], seed=seed, **extra, _partial_=True, _convert_="all")
        return make(physics=physics_config(self.cfg.env))

    def variant_envs(self, variant_extras: Sequence[dict] = ()) -> list:
        """The stage's training envs of ``env.variants.<group>`` (``[]``: its env alone), each with
        its entry of ``variant_extras`` (e.g. the demos recorded for its counts)."""
        variants = [OmegaConf.to_container(v, resolve=True) for v in self.cfg.env.variants.get(self.group, [])]
        extras = list(variant_extras) or [{}] * len(variants)
        return [self.make_env(self.cfg.seed + 1_000 * (i + 1), **{**v, **extras[i]}) for i, v in enumerate(variants)]

    def evaluation_env(self, seed_offset: int, **extra):
        return self.make_env(self.cfg.seed + seed_offset, num_envs=min(self.cfg.env.eval_num_envs, self.cfg.eval_episodes),
                             **extra)

    def final_evaluation_env(self, **extra):
        """The env of the stage's reported evaluation. Its episodes have a seed of their own: the
        number depends on the model alone, not on how many periodic evaluations drew before."""
        return self.evaluation_env(40_000, **extra)

    def run(self, resume: Optional[str] = None, variant_extras: Sequence[dict] = (), **env_extra):
        cfg = self.cfg
        env = self.make_env(cfg.seed, **env_extra)
        variant_envs = self.variant_envs(variant_extras)
        hyper = group_hyperparameters(cfg.algo, self.group)
        teacher = imitation_teacher(env, self.group, hyper)
        # A stage that switches envs (env.variants) builds a collector per switch: an asynchronous
        # one would start its worker processes anew each time.
        asynchronous = bool(cfg.collector.asynchronous) and not variant_envs
        if cfg.collector.asynchronous and variant_envs:
            log.info("%s stage: collecting synchronously, as it switches envs (env.variants)", self.group)
        collection = dict(collector_workers=cfg.collector.workers, async_collection=asynchronous)
        if resume:
            model = resume_model(self.algo, resume, env, teacher, device=cfg.device, **collection)
        else:
            model = self.algo(env, self.group, seed=cfg.seed, teacher=teacher, device=cfg.device, **collection, **hyper)
        lead_frames = int(cfg.env.variant_lead_frames.get(self.group, 0))
        if lead_frames % model.frames_per_batch:
            raise ValueError(f"env.variant_lead_frames.{self.group}={lead_frames} must be a multiple of the stage's "
                             f"frames_per_batch ({model.frames_per_batch})")
        batches = whole_episode_batches(model, variant_envs, cfg.env.variant_batches)
        if variant_envs and batches > cfg.env.variant_batches:
            log.info("%s stage: %d batches per variant instead of env.variant_batches=%d, so that its episodes run "
                     "to their step limit", self.group, batches, cfg.env.variant_batches)
        settings = StageSettings(stage_timesteps(cfg, self.group), cfg.eval_freq, cfg.eval_episodes, cfg.algo.name,
                                 cfg.progress_bar, switch_every=batches * model.frames_per_batch,
                                 lead_frames=lead_frames)
        stage = train_group(model, self.out, settings, self.evaluation_env(10_000, **env_extra),
                            self.final_evaluation_env(**env_extra), resumed=bool(resume), loggers=self.loggers,
                            stop=self.interrupt.should_stop, envs=variant_envs)
        if stage.interrupted:
            log.warning("interrupted: saved %s; continue with resume=%s", stage.path, stage.path)
            raise KeyboardInterrupt
        return stage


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
    if cfg.algo.preset != cfg.preset:
        raise ValueError(f"preset={cfg.preset} has no {cfg.algo.name} settings of its own for this algo option "
                         f"(conf/algo_preset/ has {cfg.algo.name}_{cfg.preset}.yaml only for algo={cfg.algo.name}); "
                         f"the imitation options are not part of the paper")
    stages = list(cfg.group.stages)
    if "uav" in stages and "ugv" not in stages and cfg.ugv_model is None:
        log.warning("group=uav without ugv_model=<checkpoint>: training a UGV model first")
        stages = ["ugv", *stages]
    training = [g for g in stages if g in TRAINING_STAGES]
    for group in training:
        group_hyperparameters(cfg.algo, group)
        stage_timesteps(cfg, group)
    for budget in overridden_stage_budgets(cfg, training):
        log.warning("total_timesteps=%d overrides %s; algo.total_timesteps= changes the stages without a budget "
                    "of their own and keeps it", cfg.total_timesteps, budget)
    check_variants(cfg.env)
    if {"ugv", "uav"} <= set(stages) and cfg.env.ugv.n_ugvs != cfg.env.uav.n_ugvs:
        raise ValueError(f"env.ugv.n_ugvs={cfg.env.ugv.n_ugvs} and env.uav.n_ugvs={cfg.env.uav.n_ugvs} must match: "
                         "the UAV stage replays the UGV model's trajectories")
    resume_group = _checkpoint_group(cfg.resume) if cfg.resume else None
    # Resumed in its own run folder, a run keeps the stages it finished before the resumed one.
    finished = _finished_stages(out, stages[:stages.index(resume_group)]) if resume_group in stages else {}
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "config.yaml", OmegaConf.to_yaml(cfg, resolve=True))
    loggers = RunLoggers(cfg, out)
    results: dict[str, Any] = {}
    seconds: dict[str, Any] = {}  # wall time of each stage and of its parts: timings.json
    ugv_checkpoint: Optional[str] = cfg.ugv_model
    started = time.perf_counter()
    try:
        models = {}
        for group in stages:
            stage_started = time.perf_counter()
            if group == "mission":
                sinks = [loggers.sink(loggers.stage(group))]
                results["mission"] = evaluate_mission(cfg, out, models, cfg.env, cfg.algo.name, sinks)
                seconds["mission"] = round(time.perf_counter() - stage_started, 3)
            elif group in finished:
                models[group], results[group] = finished[group]
                log.info("%s stage finished before the resume: keeping %s", group, out / f"{group}_model.pt")
            else:
                stage = Stage(cfg, out, group, loggers.stage(group), interrupt)
                resume = cfg.resume if resume_group == group else None
                extra, variant_extras = {}, []
                if group == "uav":
                    extra = {"ugv_demos": _record_demos(cfg, out, ugv_checkpoint)}
                    variant_extras = [{"ugv_demos": _record_demos(cfg, out, ugv_checkpoint, dict(variant), i)}
                                      for i, variant in enumerate(cfg.env.variants.uav)]
                    seconds["uav_demos"] = round(time.perf_counter() - stage_started, 3)
                trained = stage.run(resume, variant_extras, **extra)
                models[group], results[group] = trained.model, trained.result
                seconds[group] = {k: round(v, 3) for k, v in trained.seconds.items()}
            if group == "ugv":
                ugv_checkpoint = str(out / "ugv_model.pt")
            atomic_write_text(out / "results.json", json.dumps(results, indent=2))
            atomic_write_text(out / "timings.json",
                              json.dumps({**seconds, "total": round(time.perf_counter() - started, 3)}, indent=2))
    finally:
        loggers.close()
    return results


def check_variants(env: DictConfig) -> None:
    """``env.variants``: lists of changes to ``env.<group>`` keys, for the training groups."""
    if not (isinstance(env.variant_batches, int) and env.variant_batches >= 1):
        raise ValueError(f"env.variant_batches must be a positive integer, got {env.variant_batches!r}")
    for group, frames in env.variant_lead_frames.items():
        if group not in TRAINING_STAGES:
            raise ValueError(f"env.variant_lead_frames has group {group!r}; its groups are {list(TRAINING_STAGES)}")
        if not (isinstance(frames, int) and not isinstance(frames, bool) and frames >= 0):
            raise ValueError(f"env.variant_lead_frames.{group} must be a non-negative frame count, got {frames!r}")
        if frames and not env.variants.get(group):
            raise ValueError(f"env.variant_lead_frames.{group}={frames} leads with the first of env.variants.{group}, "
                             "which has none")
    for group, variants in env.variants.items():
        if group not in TRAINING_STAGES:
            raise ValueError(f"env.variants has group {group!r}; its groups are {list(TRAINING_STAGES)}")
        if len(variants) > MAX_VARIANTS:  # seeds + 1000 (i + 1) below the evaluations' +10_000, demos' below +30_000
            raise ValueError(f"env.variants.{group} has {len(variants)} variants; at most {MAX_VARIANTS}")
        for variant in variants:
            unknown = sorted(set(variant) - set(env[group]) | set(variant) & {"_target_", "num_envs", "seed"})
            if unknown:
                raise ValueError(f"env.variants.{group} changes {unknown}, which are not env.{group} keys a variant "
                                 f"can change; those are {sorted(set(env[group]) - {'_target_', 'num_envs'})}")


def _finished_stages(out: Path, groups: list[str]) -> dict[str, tuple]:
    """``{group: (model, result)}`` of the training stages a run folder already finished."""
    path = out / "results.json"
    previous = json.loads(path.read_text()) if path.is_file() else {}
    return {g: (load_model(out / f"{g}_model.pt"), previous[g]) for g in groups
            if g in previous and (out / f"{g}_model.pt").is_file()}


def _record_demos(cfg: DictConfig, out: Path, ugv_checkpoint: str, variant: Optional[dict] = None,
                  index: Optional[int] = None):
    """The UGV model's demos in ``env.ugv`` (with a UAV variant's UGV count, zone and obstacles, for it)."""
    if not Path(ugv_checkpoint).is_file():
        raise ValueError(f"ugv_model={ugv_checkpoint} does not exist")
    arena = {k: variant[k] for k in ("n_ugvs", "zone_radius", "arena_radius", "n_obstacles") if k in variant} if variant else {}
    env = Stage(cfg, out, "ugv", []).make_env(cfg.seed + 20_000 + (0 if index is None else 1_000 * (index + 1)), **arena)
    ugv_model = load_model(ugv_checkpoint, env=env)  # whichever algorithm trained it
    if ugv_model.group != "ugv":
        raise ValueError(f"ugv_model={ugv_checkpoint} is a model of group {ugv_model.group!r}, not 'ugv'")
    path = out / ("ugv_demos.npz" if index is None else f"ugv_demos_variant{index}.npz")
    demos = record_ugv_demos(env, ugv_model.deterministic_policy(), cfg.demo_episodes, path)
    log.info("recorded %d UGV demo episodes to %s", len(demos), path)
    return demos


def _checkpoint_group(path: str) -> str:
    return load_model(path).group


def main() -> None:
    """``meancrft-train`` / ``python train.py``: Hydra composes the config, :func:`run` trains."""
    schema.register()
    schema.require_launcher(sys.argv[1:])
    _hydra_main()


@hydra.main(version_base="1.3", config_path="../conf", config_name="config")
def _hydra_main(cfg: DictConfig) -> None:
    try:
        run(cfg, Path(HydraConfig.get().runtime.output_dir))
    except KeyboardInterrupt:
        sys.exit(130)  # the checkpoint is saved and the resume= override logged

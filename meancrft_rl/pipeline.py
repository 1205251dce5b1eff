"""The paper's two-stage training as library functions: train one group (model, callbacks,
checkpoints, curves, the reported evaluation), resume one exactly, and the names of the files
a stage writes. ``train.py`` (``meancrft_rl.cli.train``) composes a config and calls them; any
script can call them with environments of its own.
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Optional, Sequence

from .algos import CheckpointCallback, EvalCallback, LambdaCallback, MetricsLogger, evaluate_policy, learn_across
from .algos.callbacks import log_scalars
from .metrics import task_metrics
from .policies import ScriptedPolicy
from .viz import training_curves

log = logging.getLogger("meancrft_rl.pipeline")


@dataclass(frozen=True)
class StageSettings:
    """How long and how watched a stage trains."""

    total_timesteps: int
    """Env frames the stage's model has trained on at the end (a resumed model counts its own)."""
    eval_freq: int
    """Frames between periodic evaluations and checkpoints."""
    eval_episodes: int
    """Episodes of the reported final evaluation (periodic ones use at most 100)."""
    label: str = "model"
    """The name of the curves' series and title, e.g. the algorithm's."""
    progress_bar: bool = False
    switch_every: Optional[int] = None
    """With ``train_group``'s ``envs``: frames in each of them before the next (``learn_across``)."""
    lead_frames: int = 0
    """With ``train_group``'s ``envs``: the first frames in ``envs[0]`` alone (``learn_across``)."""


@dataclass
class StageResult:
    model: Any
    path: Path
    """The saved model: ``<group>_model.pt``, or ``<group>_interrupted.pt`` when stopped."""
    result: Optional[dict] = None
    """The final evaluation (``None`` when interrupted)."""
    seconds: dict = field(default_factory=dict)
    """Wall time of the stage: ``training`` (of it ``collection``, ``updates``, ``evaluation``: the
    periodic ones), ``final_evaluation``."""

    @property
    def interrupted(self) -> bool:
        return self.result is None


def imitation_teacher(env, group: str, hyperparameters: dict) -> Optional[ScriptedPolicy]:
    """The teacher of a stage whose hyperparameters imitate one (``imitation_coef > 0``): the
    library's scripted controller for the group; ``None`` otherwise."""
    return ScriptedPolicy(env, group) if hyperparameters.get("imitation_coef", 0) > 0 else None


def replay_buffer_path(checkpoint) -> Path:
    """The replay buffer that goes with a checkpoint: ``<stem>_replay_buffer.pt`` beside it."""
    checkpoint = Path(checkpoint)
    return checkpoint.with_name(f"{checkpoint.stem}_replay_buffer.pt")


def resume_model(algorithm: type, checkpoint, env, teacher=None, device="cpu", **collection):
    """Load ``checkpoint`` into ``env`` with the replay buffer saved beside it, if any (then the
    run continues exactly, ``docs/algorithms.md``); the learner on ``device``, collecting as
    ``collection`` says (``collector_workers``, ``async_collection``)."""
    model = algorithm.load(checkpoint, env=env, teacher=teacher, device=device, **collection)
    buffer = replay_buffer_path(checkpoint)
    if hasattr(model, "load_replay_buffer"):
        if buffer.is_file():
            model.load_replay_buffer(buffer)
        else:
            log.warning("no replay buffer beside %s (%s): the resumed %s stage starts with an empty one, so it "
                        "does not continue exactly", checkpoint, buffer.name, model.group)
    log.info("resuming %s from %s at %d frames", model.group, checkpoint, model.num_timesteps)
    return model


def final_evaluation(model, env, episodes: int) -> dict[str, Any]:
    """A stage's reported evaluation: :func:`~meancrft_rl.algos.evaluate_policy` plus the task
    metrics of its episodes."""
    summary, arrays = evaluate_policy(model, env, episodes, return_episodes=True)
    return {**summary, **task_metrics(arrays)}


def train_group(model, out: Path, settings: StageSettings, eval_env, final_eval_env, *, resumed: bool = False,
                loggers: Sequence[Any] = (), stop: Optional[Callable[[Any], bool]] = None,
                envs: Sequence[Any] = ()) -> StageResult:
    """Train ``model`` (a new or resumed algorithm over its training env) up to
    ``settings.total_timesteps`` frames and write the stage's files to ``out``:
    ``metrics_<group>.csv`` (appended to when ``resumed``), ``<group>/best_model.pt`` and
    ``<group>/checkpoint_<frames>.pt``, ``training_curve_<group>.png`` and the saved model.

    ``loggers`` (TorchRL loggers, ``torchrl.record.loggers``) get, with the model's frame count as
    the step, every iteration's metrics (``<group>/<column>``), every periodic evaluation
    (``<group>/eval/<key>``) and the final evaluation (``<group>/final/<key>``).

    ``stop(model)`` returning True (e.g. after Ctrl-C) ends training at the next batch or update: the
    model is saved as ``<group>_interrupted.pt``, with its replay buffer beside it, and no final
    evaluation runs. Otherwise the model's training memory is released and the saved final model
    is evaluated on ``final_eval_env`` (``settings.eval_episodes`` episodes).

    ``envs``: train in these in turn, ``settings.switch_every`` frames each after
    ``settings.lead_frames`` in the first alone (:func:`learn_across`,
    e.g. other vehicle counts for a count-invariant model) instead of the model's env, which the
    model is given back before it is saved.
    """
    group = model.group

    def stopped() -> bool:
        return stop is not None and stop(model)

    remaining = max(settings.total_timesteps - model.num_timesteps, 0)
    metrics = MetricsLogger(out / f"metrics_{group}.csv", loggers=loggers, prefix=f"{group}/", append=resumed)
    evaluation = EvalCallback(eval_env, n_eval_episodes=min(settings.eval_episodes, 100), eval_freq=settings.eval_freq,
                              best_model_save_path=out / group, verbose=1, loggers=loggers, prefix=f"{group}/")
    checkpoints = CheckpointCallback(max(settings.eval_freq, model.frames_per_batch), out / group, name_prefix="checkpoint")
    halt = LambdaCallback(on_batch=lambda m, batch: not stopped(), on_update=lambda m, losses: not stopped())
    callbacks, home = [metrics, evaluation, checkpoints, halt], model.env
    started, before = time.perf_counter(), dict(model.seconds)
    if remaining and not stopped() and envs:
        learn_across(model, envs, remaining, settings.switch_every, callback=callbacks, progress_bar=settings.progress_bar,
                     lead_frames=settings.lead_frames)
        model.set_env(home)
    elif remaining and not stopped():
        model.learn(remaining, callback=callbacks, progress_bar=settings.progress_bar)
    interrupted = stopped()
    seconds = {"training": time.perf_counter() - started,
               **{k: model.seconds[k] - before[k] for k in before}, "evaluation": evaluation.seconds}
    path = model.save(out / f"{group}_{'interrupted' if interrupted else 'model'}.pt")
    training_curves(out / f"training_curve_{group}.png", {settings.label: metrics.rows},
                    {settings.label: evaluation.evaluations}, title=f"{settings.label.upper()} {group.upper()} training")
    if interrupted:
        if hasattr(model, "save_replay_buffer"):  # what an exact resume needs besides the model
            model.save_replay_buffer(replay_buffer_path(path))
        return StageResult(model, path, seconds=seconds)
    model.release_training_memory()  # the final model only predicts from here on
    # The saved final model is the one evaluated, reported, replayed for the UAV stage's demos
    # and flown in the mission; the periodic evaluations' best stays in <group>/best_model.pt.
    evaluating = time.perf_counter()
    result = final_evaluation(model, final_eval_env, settings.eval_episodes)
    seconds["final_evaluation"] = time.perf_counter() - evaluating
    log_scalars(loggers, result, model.num_timesteps, f"{group}/final/")
    log.info("%s %s: %s", settings.label, group, json.dumps(result))
    return StageResult(model, path, result, seconds)

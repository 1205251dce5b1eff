"""Batched mission evaluation: every episode of a method in one rollout, metrics per method.

>>> from meancrft_rl.mission import MissionConfig
>>> from meancrft_rl.mission.evaluate import evaluate_methods
>>> metrics = evaluate_methods(MissionConfig(), ["meancrft", "iadrl", "no_zones"], "scripted", episodes=1000)

The controllers are ``"scripted"`` or trained models ``{"ugv": ugv_model, "uav": uav_model}``,
optionally with the scripted controller recovering the stalled vehicles of some groups
(``recover=("ugv",)``, :class:`~meancrft_rl.mission.controllers.StallRecovery`); every method
runs the same episodes (same seed, same maps).
"""

from __future__ import annotations

import time
from typing import Callable, Mapping, Optional, Sequence, Union

import numpy as np

from ..world.observation import ObservationLayout
from .config import MethodConfig, MissionConfig, method as resolve_method
from .controllers import Controller, ModelController, ScriptedController, StallRecovery
from ..metrics import EpisodeRecords, mission_metrics
from .task import MissionTask

RECORD_KEYS = ("success", "targets_reached", "targets_total", "collisions_agent_agent", "collisions_agent_obstacle",
               "steps", "uavs_lost")

ControllerSpec = Union[str, Mapping[str, object]]


def make_controllers(spec: ControllerSpec, task: MissionTask, recover: Sequence[str] = ()) -> dict[str, Controller]:
    """``"scripted"``, or a trained model (anything with ``predict``) or controller per group;
    the groups in ``recover`` get the scripted controller as their :class:`StallRecovery`."""
    scripted = {g: ScriptedController(task.layouts[g]) for g in task.groups}
    unknown = set(recover) - set(task.groups)
    if unknown:
        raise ValueError(f"recover names groups the mission does not have: {sorted(unknown)}; its groups are "
                         f"{list(task.groups)}")
    if isinstance(spec, str):
        if spec != "scripted":
            raise ValueError(f"unknown controller {spec!r}: use 'scripted' or {{'ugv': model, 'uav': model}}")
        return scripted
    missing = set(task.groups) - set(spec)
    if missing:
        raise ValueError(f"controllers must be given for every group; missing {sorted(missing)}")
    controllers = {g: ModelController(c, task.layouts[g]) if hasattr(c, "predict") else c
                   for g, c in spec.items() if g in task.groups}
    p = task.physics
    for g in recover:
        controllers[g] = StallRecovery(controllers[g], scripted[g], task.layouts[g], getattr(p, f"{g}_max_speed"), p.dt)
    return controllers


def rollout(task: MissionTask, controllers: Mapping[str, Controller], progress=None,
            on_step: Optional[Callable[[object], None]] = None) -> EpisodeRecords:
    """Run every env of a freshly reset ``task`` to the end of its episode; finished episodes
    leave the batch (:meth:`MissionTask.keep`). Returns one record per env, in env order.
    ``on_step(step)`` sees every step's result before finished episodes leave (e.g. to record
    frames of a one-env task)."""
    n = task.num_envs
    ids = np.arange(n)
    final = {k: np.zeros(n, dtype=bool if k == "success" else np.int64) for k in RECORD_KEYS}
    observation = task.observe()
    while ids.size:
        step = task.step({g: controllers[g](observation[g]) for g in task.groups}, with_reward=False)
        if on_step is not None:
            on_step(step)
        ended = step.terminated | step.truncated
        observation = step.observation
        if ended.any():
            for k in RECORD_KEYS:
                final[k][ids[ended]] = step.info[k][ended]
            ids = ids[~ended]
            if ids.size:
                task.keep(~ended)
                observation = {g: o[~ended] for g, o in observation.items()}
                for controller in controllers.values():
                    if hasattr(controller, "keep"):
                        controller.keep(~ended)
            if progress is not None:
                progress.update(int(ended.sum()))
    return EpisodeRecords.from_info(final)


def evaluate_methods(config: MissionConfig, methods: Sequence[Union[str, MethodConfig]], controllers: ControllerSpec,
                     episodes: int = 1000, seed: int = 0, layouts: Optional[dict[str, ObservationLayout]] = None,
                     progress_bar: bool = False, recover: Sequence[str] = (), jobs: int = 1) -> dict[str, dict]:
    """Metrics (:func:`~meancrft_rl.metrics.mission_metrics`) of each method on the same
    ``episodes`` episodes, each method as one batched rollout (``recover``: :func:`make_controllers`).

    ``jobs`` processes fly contiguous shares of the episodes side by side: each draws all of them
    (the same seed) and keeps its share, and no episode draws anything once started, so the
    episodes and, with per-episode controllers, the metrics are those of one process."""
    if not isinstance(episodes, (int, np.integer)) or episodes < 1:
        raise ValueError(f"episodes must be a positive integer, got {episodes!r}")
    if not isinstance(jobs, (int, np.integer)) or jobs < 1:
        raise ValueError(f"jobs must be a positive integer, got {jobs!r}")
    resolved = [resolve_method(m) for m in methods]
    if not resolved:
        raise ValueError("no methods to evaluate")
    results = {}
    for m in resolved:
        progress = _progress(progress_bar, int(episodes), m.name)
        try:
            if jobs == 1:
                records = _fly(config, m, controllers, int(episodes), seed, layouts, recover, None, progress)
            else:
                from joblib import Parallel, delayed

                shares = [rows for rows in np.array_split(np.arange(int(episodes)), jobs) if rows.size]
                parts = Parallel(n_jobs=len(shares))(delayed(_fly)(config, m, controllers, int(episodes), seed, layouts,
                                                                   recover, rows, one_thread=len(shares) > 1)
                                                     for rows in shares)
                records = EpisodeRecords.concatenate(parts)
                if progress is not None:
                    progress.update(int(episodes))
        finally:
            if progress is not None:
                progress.close()
        results[m.name] = mission_metrics(records, config.max_steps)
    return results


def _fly(config: MissionConfig, method: MethodConfig, controllers: ControllerSpec, episodes: int, seed: int,
         layouts, recover: Sequence[str], rows: Optional[np.ndarray], progress=None,
         one_thread: bool = False) -> EpisodeRecords:
    """The records of the episodes ``rows`` (all: ``None``) of the ``episodes`` drawn with ``seed``."""
    if one_thread:  # a worker process beside the others: one core each
        import torch

        torch.set_num_threads(1)
    task = MissionTask(config, method, num_envs=episodes, seed=seed, layouts=layouts)
    if rows is not None:
        task.keep(np.isin(np.arange(episodes), rows))
    return rollout(task, make_controllers(controllers, task, recover), progress)


def evaluate_controllers(config: MissionConfig, methods: Sequence[Union[str, MethodConfig]],
                         controllers: Mapping[str, tuple[ControllerSpec, Sequence[str]]], episodes: int = 1000,
                         seed: int = 0, layouts: Optional[dict[str, ObservationLayout]] = None,
                         progress_bar: bool = False, jobs: int = 1) -> tuple[dict[str, dict], dict[str, float]]:
    """:func:`evaluate_methods` for each ``{label: (controllers, recovered groups)}``: metrics keyed
    ``"<method>/<label>"`` and the seconds each label took."""
    results, seconds = {}, {}
    for label, (spec, recover) in controllers.items():
        started = time.perf_counter()
        metrics = evaluate_methods(config, methods, spec, episodes=episodes, seed=seed, layouts=layouts,
                                   progress_bar=progress_bar, recover=recover, jobs=jobs)
        seconds[label] = time.perf_counter() - started
        results.update({f"{name}/{label}": m for name, m in metrics.items()})
    return results, seconds


def _progress(enabled: bool, total: int, name: str):
    if not enabled:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, unit="episode", desc=name, dynamic_ncols=True)

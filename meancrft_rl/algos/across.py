"""``learn_across``: one count-invariant model trained across environments of other agent and
entity counts (or zone radii), the env changing every few batches."""

from __future__ import annotations

import logging
import math
from typing import Sequence

import numpy as np

from .callbacks import CallbackList, ProgressBarCallback, as_callback

log = logging.getLogger(__name__)


def _steps_per_batch(model, env) -> float:
    """Steps each of ``env``'s envs takes in one of ``model``'s batches."""
    workers = 1 if model.async_collection else model.collector_workers
    return model.frames_per_batch / (env.batch_size.numel() * workers)


def _step_limit(env):
    """The episodes' step limit of one of the project's envs (``None`` for another env)."""
    return getattr(getattr(env, "task", None), "max_steps", None)


def whole_episode_batches(model, envs: Sequence, batches: int) -> int:
    """``batches``, or more where a stretch of that many of ``model``'s batches would give an
    env of ``envs`` fewer steps than its episodes' step limit: each stretch starts the episodes
    anew, so a shorter one cuts every long episode short (a UAV would never fly home)."""
    limits = [math.ceil(limit / _steps_per_batch(model, env)) for env in envs
              if (limit := _step_limit(env)) is not None]
    return max([batches] + limits)


class _Stretches(CallbackList):
    """The caller's callbacks over every stretch: remembers a request to stop, whichever hook made it."""

    def __init__(self, callbacks):
        super().__init__(callbacks)
        self.stop_requested = False

    def _on_batch(self, batch) -> bool:
        return self._keep_going(super()._on_batch(batch))

    def _on_update(self, losses) -> bool:
        return self._keep_going(super()._on_update(losses))

    def _on_iteration_end(self) -> bool:
        return self._keep_going(super()._on_iteration_end())

    def _keep_going(self, going: bool) -> bool:
        self.stop_requested |= not going
        return going


class _OneBar(ProgressBarCallback):
    """One progress bar over all the stretches (each stretch is a ``learn`` call)."""

    def __init__(self, total: int):
        super().__init__()
        self.total = total

    def on_training_start(self, total_timesteps: int) -> None:
        if getattr(self, "_stack", None) is None:
            super().on_training_start(self.total)

    def on_training_end(self) -> None:
        pass  # closed by close()

    def close(self) -> None:
        if getattr(self, "_stack", None) is not None:
            super().on_training_end()


def learn_across(model, envs: Sequence, total_timesteps: int, switch_every: int, callback=None,
                 progress_bar: bool = False, lead_frames: int = 0):
    """Train ``model`` for ``total_timesteps`` frames, in ``envs[k]`` for the frames ``k * switch_every``
    up to ``(k + 1) * switch_every`` (cycling), each through :meth:`set_env` and one ``learn`` call.

    ``lead_frames`` (a curriculum): the model's first ``lead_frames`` frames (its frame count, so
    a resumed model keeps to it) are one stretch in ``envs[0]`` alone; the turns start after them.
    E.g. MADDPG's UAVs learn from scratch with 2 UGVs and 4 UAVs, and not across the paper-scale
    cells (1, 2), (2, 8), (4, 16), but go on to learn those after a lead in the first
    (``docs/benchmarks.md``).

    Each stretch's env is seeded from the model's seed and the stretch's first frame, so the
    episodes depend on the frame count alone. Each stretch starts its episodes anew: one with
    fewer steps per env than an env's step limit cuts its long episodes short (a warning says so;
    :func:`whole_episode_batches` gives the stretch that does not). A model resumed at a stretch
    boundary goes on as it would have; one resumed inside a stretch goes on in that stretch's env
    with episodes seeded at its frame count (not bit-exact). ``callback`` is the same object in every ``learn`` call: its
    evaluation and checkpoint schedules run on across the envs (an ``EvalCallback`` with
    ``eval_at_end`` evaluates at the end of each stretch), and a ``False`` from any of its hooks
    ends training. Returns ``model``.
    """
    envs = list(envs)
    if not envs:
        raise ValueError("learn_across needs at least one env")
    if not isinstance(switch_every, int) or switch_every < model.frames_per_batch or switch_every % model.frames_per_batch:
        raise ValueError(f"switch_every must be a positive multiple of the model's frames_per_batch "
                         f"({model.frames_per_batch}), got {switch_every!r}")
    if not isinstance(total_timesteps, int) or total_timesteps < 1:
        raise ValueError(f"total_timesteps must be a positive integer, got {total_timesteps!r}")
    if (not isinstance(lead_frames, int) or isinstance(lead_frames, bool) or lead_frames < 0
            or lead_frames % model.frames_per_batch):
        raise ValueError(f"lead_frames (frames in envs[0] before the turns) must be 0 or a positive multiple of the "
                         f"model's frames_per_batch ({model.frames_per_batch}), got {lead_frames!r}")
    short = [i for i, env in enumerate(envs) if whole_episode_batches(model, [env], 1) * model.frames_per_batch
             > switch_every]
    if short:
        log.warning("learn_across: a stretch of %d frames ends the episodes of envs %s before their step limits %s "
                    "(whole_episode_batches gives stretches that do not)", switch_every, short,
                    [_step_limit(envs[i]) for i in short])
    end = model.num_timesteps + total_timesteps
    bar = _OneBar(total_timesteps) if progress_bar else None
    callbacks = _Stretches(([] if callback is None else [as_callback(callback)]) + ([] if bar is None else [bar]))
    try:
        while model.num_timesteps < end and not callbacks.stop_requested:
            start = model.num_timesteps
            if start < lead_frames:
                env, stretch_left = envs[0], lead_frames - start
            else:
                turn = start - lead_frames
                env, stretch_left = envs[turn // switch_every % len(envs)], switch_every - turn % switch_every
            env.set_seed(int(np.random.SeedSequence([model.seed, start]).generate_state(1)[0]))
            model.set_env(env)
            model.learn(min(stretch_left, end - start), callback=callbacks)
    finally:
        if bar is not None:
            bar.close()
    return model

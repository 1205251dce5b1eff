"""``learn_across``: one count-invariant model trained across environments of other agent and
entity counts (or zone radii), the env changing every few batches."""

from __future__ import annotations

from typing import Sequence


def learn_across(model, envs: Sequence, total_timesteps: int, switch_every: int, callback=None,
                 progress_bar: bool = False):
    """Train ``model`` for ``total_timesteps`` frames, in ``envs[k]`` for the frames ``k * switch_every``
    up to ``(k + 1) * switch_every`` (cycling), each through :meth:`set_env` and one ``learn`` call.

    The env of a stretch depends only on the model's frame count, so a resumed model goes on in
    the env it was in. ``callback`` is the same object in every ``learn`` call (its evaluation and
    checkpoint schedules run on across the envs); one returning ``False`` ends training. Returns
    ``model``.
    """
    envs = list(envs)
    if not envs:
        raise ValueError("learn_across needs at least one env")
    if not isinstance(switch_every, int) or switch_every < model.frames_per_batch or switch_every % model.frames_per_batch:
        raise ValueError(f"switch_every must be a positive multiple of the model's frames_per_batch "
                         f"({model.frames_per_batch}), got {switch_every!r}")
    if not isinstance(total_timesteps, int) or total_timesteps < 1:
        raise ValueError(f"total_timesteps must be a positive integer, got {total_timesteps!r}")
    end = model.num_timesteps + total_timesteps
    while model.num_timesteps < end:
        start = model.num_timesteps
        model.set_env(envs[start // switch_every % len(envs)])
        stretch = min(switch_every - start % switch_every, end - start)
        model.learn(stretch, callback=callback, progress_bar=progress_bar)
        if model.num_timesteps - start < stretch:  # a callback stopped training
            break
    return model

"""Episodes as files: an :class:`EpisodeRecorder` keeps one env's states, :func:`trails_from_frames`
turns them into trails, :func:`save_png` and :func:`save_gif` write pictures atomically.

>>> recorder = EpisodeRecorder(task)          # task: UGVTask / UAVTask / MissionTask (env.task)
>>> recorder.record()                         # after reset and after every step
>>> save_gif("episode.gif", recorder, fps=10)
>>> save_png("state.png", task.state, task.physics, half_size=task.world.half_size, trails=recorder.trails())
"""

from __future__ import annotations

from collections import deque
from pathlib import Path
from typing import Any, Optional, Sequence, Union

import numpy as np
from matplotlib.figure import Figure

from ..io import PathType, atomic_path
from ..world.config import PhysicsConfig
from ..world.state import CARRIED, WorldState
from .scene import DEFAULT_FIGSIZE, FrameRenderer, arena_zone, infer_half_size, render_state, select_env

__all__ = ["EpisodeRecorder", "save_figure", "save_gif", "save_png", "trails_from_frames"]


# ------------------------------------------------------------------------------- trails
def _episode_start(steps: Sequence[int], end: int) -> int:
    """Index of the first frame of the episode that frame ``end`` belongs to."""
    start = end
    while start > 0 and steps[start] > steps[start - 1] and steps[start] > 0:
        start -= 1
    return start


def trails_from_frames(frames: Sequence[WorldState], end: Optional[int] = None, length: Optional[int] = None,
                       env_index: int = 0) -> dict[str, np.ndarray]:
    """Past positions ``{"ugv": [T, G, 2], "uav": [T, A, 2]}`` up to frame ``end`` (default: the last).

    Trails start at the episode of frame ``end`` (a reset, seen as ``steps`` not increasing,
    cuts them) and keep at most ``length`` frames. UAV positions are NaN while carried, so
    only flights are drawn.
    """
    if not len(frames):
        raise ValueError("no frames to build trails from")
    steps = [int(f.steps[env_index]) for f in frames]
    return _trails(frames, steps, len(frames) - 1 if end is None else end % len(frames), length, env_index)


def _trails(frames, steps, end, length, env_index) -> dict[str, np.ndarray]:
    start = _episode_start(steps, end)
    if length is not None:
        start = max(start, end - int(length) + 1)
    window = frames[start:end + 1]
    ugv = np.stack([f.ugv_pos[env_index] for f in window]).astype(np.float64)
    uav = np.stack([f.uav_pos[env_index] for f in window]).astype(np.float64)
    carried = np.stack([f.uav_status[env_index] == CARRIED for f in window])
    uav[carried] = np.nan
    return {"ugv": ugv, "uav": uav}


class EpisodeRecorder:
    """Keeps copies of one env's state of a task, for trails and GIFs.

    Call :meth:`record` after ``reset`` and after every ``step``. ``max_frames`` keeps only
    the most recent frames (a rolling window). The arena size and zone come from the task;
    pass ``zones`` to draw others (the mission's zones).
    """

    def __init__(self, task, env_index: int = 0, max_frames: Optional[int] = None, zones: Any = "arena"):
        self.task = task
        self.env_index = int(env_index)
        self.physics: PhysicsConfig = task.physics
        self.half_size = float(task.world.half_size)
        self.zones = arena_zone(task) if isinstance(zones, str) and zones == "arena" else zones
        self._frames: deque[WorldState] = deque(maxlen=max_frames)
        self._captions: deque[Optional[str]] = deque(maxlen=max_frames)

    def record(self, caption: Optional[str] = None) -> None:
        """Keep the current state; ``caption`` is drawn above that frame (e.g. the mission's phases)."""
        self._frames.append(select_env(self.task.state, self.env_index))
        self._captions.append(caption)

    def clear(self) -> None:
        self._frames.clear()
        self._captions.clear()

    @property
    def captions(self) -> list[Optional[str]]:
        return list(self._captions)

    @property
    def frames(self) -> list[WorldState]:
        return list(self._frames)

    def __len__(self) -> int:
        return len(self._frames)

    def trails(self, length: Optional[int] = None) -> Optional[dict[str, np.ndarray]]:
        """Trails of the current episode up to the last recorded frame (``None`` when nothing is recorded)."""
        return trails_from_frames(self.frames, length=length) if self._frames else None

    def save_gif(self, path: PathType, **kwargs) -> Path:
        return save_gif(path, self, self.physics, **kwargs)


# -------------------------------------------------------------------------------- files
def save_figure(path: PathType, fig: Figure, dpi: float = 120) -> Path:
    """Write a figure to ``path`` as a PNG, atomically. Returns the path."""
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
    return Path(path)


def save_png(path: PathType, state: WorldState, physics: PhysicsConfig, dpi: float = 120, **kwargs) -> Path:
    """Write :func:`render_state`'s picture to ``path`` as a PNG, atomically. Returns the path."""
    return save_figure(path, render_state(state, physics, **kwargs), dpi)


def save_gif(
    path: PathType,
    frames: Union[Sequence[WorldState], EpisodeRecorder],
    physics: Optional[PhysicsConfig] = None,
    fps: float = 10,
    dpi: float = 80,
    env_index: int = 0,
    half_size: Optional[float] = None,
    zones: Any = None,
    trail_length: Optional[int] = None,
    figsize: tuple[float, float] = DEFAULT_FIGSIZE,
    **kwargs,
) -> Path:
    """Write an animated GIF (one frame per state, looping) to ``path``, atomically.

    ``frames`` is a list of states (``task.state.copy()`` per step) or an
    :class:`EpisodeRecorder` (which also supplies physics, arena size and zone). Each frame
    shows the trails of its episode so far (at most ``trail_length`` steps). The axes are the
    same for every frame.
    """
    from PIL import Image

    captions = None
    if isinstance(frames, EpisodeRecorder):
        recorder = frames
        frames = recorder.frames
        captions = recorder.captions
        physics = recorder.physics if physics is None else physics
        half_size = recorder.half_size if half_size is None else half_size
        zones = recorder.zones if zones is None else zones
        env_index = 0
    frames = list(frames)
    if not frames:
        raise ValueError("save_gif needs at least one frame")
    if physics is None:
        raise ValueError("save_gif needs physics= when frames is a list of states")
    if not (np.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be positive, got {fps!r}")
    if half_size is None:
        half_size = infer_half_size(frames, physics, env_index)
    renderer = FrameRenderer(physics, half_size, zones=zones, figsize=figsize, dpi=dpi, **kwargs)
    steps = [int(f.steps[env_index]) for f in frames]
    rgb = [renderer(frame, env_index=env_index, trails=_trails(frames, steps, t, trail_length, env_index),
                    title=None if captions is None else captions[t])
           for t, frame in enumerate(frames)]
    # One palette for every frame (from a sample of frames): fast, no flicker, and Pillow then
    # stores each frame as its difference from the previous one.
    sample = np.linspace(0, len(rgb) - 1, min(len(rgb), 8)).astype(int)
    palette = Image.fromarray(np.concatenate([rgb[i] for i in sample], axis=0)).quantize(
        colors=256, method=Image.Quantize.MEDIANCUT)
    images = [Image.fromarray(a).quantize(palette=palette, dither=Image.Dither.NONE) for a in rgb]
    duration = max(int(round(1000 / fps)), 20)
    with atomic_path(path, suffix=".gif") as tmp:
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:], duration=duration, loop=0,
                       optimize=False)
    return Path(path)

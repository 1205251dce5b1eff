"""Pictures and figures: a world state drawn (:mod:`.scene`), episodes as PNGs and GIFs
(:mod:`.media`), training curves and experiment panels (:mod:`.plots`) with 95% confidence
intervals (:mod:`.intervals`).

Built on matplotlib's Agg canvas, never pyplot. The dependency points one way: viz reads the
numpy :class:`~meancrft_rl.world.WorldState` (and a task's ``state``, ``physics``, ``world``
and ``zones``); the world, envs and algorithms do not import it.
"""

from .media import EpisodeRecorder, save_figure, save_gif, save_png, trails_from_frames
from .plots import EXPERIMENT_PANELS, band_figure, experiment_figure, experiment_panels, training_curves, training_figure
from .scene import (ARTIST_KINDS, DEFAULT_FIGSIZE, FrameRenderer, ZoneCircles, arena_zone, infer_half_size, new_figure,
                    render_state, rgb_array, select_env)

__all__ = [
    "ARTIST_KINDS", "DEFAULT_FIGSIZE", "EXPERIMENT_PANELS", "EpisodeRecorder", "band_figure", "FrameRenderer", "ZoneCircles", "arena_zone",
    "experiment_figure", "experiment_panels", "infer_half_size", "new_figure", "render_state", "rgb_array", "save_figure",
    "save_gif", "save_png", "select_env", "trails_from_frames", "training_curves", "training_figure",
]

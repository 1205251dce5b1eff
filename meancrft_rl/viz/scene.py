"""Drawing one world state: a matplotlib figure (:func:`render_state`) or an RGB array
(:func:`rgb_array`, :class:`FrameRenderer` for many frames).

Everything draws on a ``matplotlib.figure.Figure`` with an Agg canvas attached directly, so
importing this module never touches pyplot or the global backend. Discs are drawn at their
true radii in metres on equal axes: zones (dashed circles), obstacles (grey), rough terrain
(hatched brown), ground targets (green, diamond) and aerial targets (gold, star), filled once
reached and hollow before; UGVs are discs and UAVs triangles, one colour per vehicle; a
carried UAV is a small triangle on its UGV, a lost one an ``x``. Every artist carries a
``gid`` naming its kind (``"obstacle"``, ``"uav_carried"``, ... see :data:`ARTIST_KINDS`) so
tests and tools can count what was drawn.

>>> fig = render_state(task.state, task.physics, half_size=task.world.half_size, zones=arena_zone(task))
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, Iterable, Mapping, Optional, Union

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.legend_handler import HandlerTuple
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Rectangle, RegularPolygon

from ..world.config import PhysicsConfig
from ..world.state import CARRIED, FLYING, LOST, WorldState

__all__ = [
    "ARTIST_KINDS", "DEFAULT_FIGSIZE", "FrameRenderer", "ZoneCircles", "arena_zone", "infer_half_size", "new_figure",
    "render_state", "rgb_array", "select_env",
]

ARTIST_KINDS = (
    "arena", "zone", "obstacle", "terrain", "ground_target", "aerial_target", "ugv", "uav_flying", "uav_carried",
    "uav_lost", "trail_ugv", "trail_uav",
)
"""The ``gid`` of every artist :func:`render_state` draws (targets also get ``_reached`` / ``_unreached``)."""

UGV_COLOURS = ("#1f77b4", "#ff7f0e", "#d62728", "#9467bd", "#17becf", "#e377c2", "#393b79", "#8c6d31")
UAV_COLOURS = ("#e6194b", "#4363d8", "#f58231", "#911eb4", "#42d4f4", "#f032e6", "#469990", "#9a6324",
               "#800000", "#000075", "#a9a9a9", "#fabed4", "#ffd8b1", "#dcbeff", "#aaffc3", "#808000")
GROUND_COLOUR = "#2ca02c"
AERIAL_COLOUR = "#c9a000"
OBSTACLE_FACE, OBSTACLE_EDGE = "#7a7a7a", "#404040"
TERRAIN_FACE, TERRAIN_EDGE = "#ead9bf", "#8b5a2b"
ZONE_COLOUR = "#5b7fa6"

DEFAULT_FIGSIZE = (7.6, 5.6)
"""Inches: a square arena on the left, the legend on the right."""


# ------------------------------------------------------------------------------------ zones
@dataclass(frozen=True)
class ZoneCircles:
    """Zone centres ``[Z, 2]`` and radius (a scalar or ``[Z]``), the shape of ``assign_zones``' result."""

    centers: np.ndarray
    radius: Union[float, np.ndarray]


def arena_zone(task, env_index: int = 0) -> ZoneCircles:
    """The zones of a task's env: the one zone of a training arena (the disc of ``zone_radius`` at
    the origin), or a mission's zones in service order."""
    return ZoneCircles(*task.zones(env_index))


def _zone_circles(zones, zone_radius) -> tuple[np.ndarray, np.ndarray]:
    if zones is None:
        return np.zeros((0, 2)), np.zeros(0)
    if hasattr(zones, "centers"):
        centers = zones.centers
        radius = getattr(zones, "radius", zone_radius) if zone_radius is None else zone_radius
    elif isinstance(zones, tuple) and len(zones) == 2 and np.ndim(zones[1]) <= 1 and np.ndim(zones[0]) == 2:
        centers, radius = zones
    else:
        centers, radius = zones, zone_radius
    centers = np.asarray(centers, dtype=np.float64).reshape(-1, 2) if np.size(centers) else np.zeros((0, 2))
    if radius is None:
        raise ValueError("zones given as an array of centres need zone_radius= (or pass an object with .centers and .radius)")
    radius = np.broadcast_to(np.asarray(radius, dtype=np.float64), (len(centers),))
    if not (np.isfinite(centers).all() and np.isfinite(radius).all() and (radius > 0).all()):
        raise ValueError("zone centres must be finite and zone radii positive and finite")
    return centers, radius


def select_env(state: WorldState, env_index: int = 0) -> WorldState:
    """A copy of env ``env_index`` of a batched state, as a state with batch size 1."""
    i = _check_env_index(state, env_index)
    return WorldState(**{f.name: getattr(state, f.name)[i:i + 1].copy() for f in fields(state)})


# ------------------------------------------------------------------------------- drawing
def new_figure(figsize: tuple[float, float] = DEFAULT_FIGSIZE, dpi: float = 100) -> Figure:
    """A ``Figure`` with an Agg canvas attached (no pyplot, no global backend change)."""
    fig = Figure(figsize=figsize, dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def infer_half_size(states: Iterable[WorldState], physics: PhysicsConfig, env_index: int) -> float:
    """A round half size holding every entity of env ``env_index`` in ``states``: the frame when
    the world's own size is not given."""
    extent = 0.0
    for s in states:
        for pos, valid, radius in (
            (s.ugv_pos, None, physics.ugv_radius), (s.uav_pos, None, physics.uav_radius),
            (s.ground_pos, s.ground_valid, physics.target_radius), (s.aerial_pos, s.aerial_valid, physics.target_radius),
            (s.obstacle_pos, s.obstacle_valid, physics.obstacle_radius), (s.terrain_pos, s.terrain_valid, physics.terrain_radius),
        ):
            p = pos[env_index]
            if valid is not None:
                p = p[valid[env_index]]
            if p.size:
                extent = max(extent, float(np.abs(p).max()) + radius)
    extent = max(extent * 1.05, 1.0)
    step = 10.0 ** np.floor(np.log10(extent))
    return float(np.ceil(extent / step) * step)


def _disc_kw(kind: str, reached: bool = False) -> dict:
    if kind == "obstacle":
        return dict(facecolor=OBSTACLE_FACE, edgecolor=OBSTACLE_EDGE, linewidth=1.0)
    if kind == "terrain":
        return dict(facecolor=TERRAIN_FACE, edgecolor=TERRAIN_EDGE, hatch="////", linewidth=1.0)
    colour = GROUND_COLOUR if kind == "ground" else AERIAL_COLOUR
    if reached:
        return dict(facecolor=colour, edgecolor=colour, alpha=0.55, linewidth=1.2)
    return dict(facecolor="none", edgecolor=colour, linewidth=1.6, linestyle=(0, (3, 2)))


def _legend_handles(s: WorldState, has_zones: bool) -> tuple[list, list]:
    """Legend entries for the kinds of entity this world can hold (from array sizes, not counts,
    so the legend stays the same through an episode)."""
    def marker(m, face, edge, size=8, **kw):
        return Line2D([], [], marker=m, markerfacecolor=face, markeredgecolor=edge, markersize=size, linestyle="none", **kw)

    def target(colour, m, reached):
        disc = marker("o", colour if reached else "none", colour, 12, markeredgewidth=1.4, alpha=0.55 if reached else 1.0)
        return (disc, marker(m, colour if reached else "white", colour, 5 if m == "D" else 8, markeredgewidth=1.0))

    grey = "#9aa5b1"
    entries = []
    if has_zones:
        entries.append((Patch(facecolor=ZONE_COLOUR, alpha=0.4, edgecolor=ZONE_COLOUR, linestyle="--"), "zone"))
    if s.obstacle_pos.shape[1]:
        entries.append((Patch(facecolor=OBSTACLE_FACE, edgecolor=OBSTACLE_EDGE), "obstacle"))
    if s.terrain_pos.shape[1]:
        entries.append((Patch(facecolor=TERRAIN_FACE, edgecolor=TERRAIN_EDGE, hatch="////"), "rough terrain"))
    if s.ground_pos.shape[1]:
        entries += [(target(GROUND_COLOUR, "D", False), "ground target"), (target(GROUND_COLOUR, "D", True), "ground target, reached")]
    if s.aerial_pos.shape[1]:
        entries += [(target(AERIAL_COLOUR, "*", False), "aerial target"), (target(AERIAL_COLOUR, "*", True), "aerial target, reached")]
    entries.append((marker("o", grey, "black", 9), "UGV"))
    if s.n_uavs:
        entries += [(marker("^", grey, "black", 9), "UAV flying"), (marker("^", grey, "black", 5), "UAV carried"),
                    (marker("x", "none", "black", 8, markeredgewidth=2), "UAV lost")]
    entries.append((Line2D([], [], color="#555555", linewidth=1.4), "UGV trail"))
    if s.n_uavs:
        entries.append((Line2D([], [], color="#555555", linewidth=1.2, linestyle=(0, (2, 1.5))), "UAV trail"))
    return [h for h, _ in entries], [label for _, label in entries]


def _axes_rect(legend: bool) -> tuple[float, float, float, float]:
    return (0.085, 0.075, 0.62, 0.85) if legend else (0.1, 0.075, 0.86, 0.85)


def _check_env_index(state: WorldState, env_index: int) -> int:
    if not -state.batch_size <= env_index < state.batch_size:
        raise IndexError(f"env_index {env_index} is out of range for a batch of {state.batch_size} envs")
    return env_index % state.batch_size


def _draw_static(ax, s: WorldState, b: int, p: PhysicsConfig, h: float, zones: tuple[np.ndarray, np.ndarray], legend: bool,
                 legend_outside: bool = True) -> None:
    """What does not change within an episode: walls, zones, obstacles, terrain, axes, legend."""

    def add(patch, gid):
        patch.set_gid(gid)
        ax.add_patch(patch)

    add(Rectangle((-h, -h), 2 * h, 2 * h, fill=False, edgecolor="#222222", linewidth=1.2, zorder=0.5), "arena")
    centers, radii = zones
    for z, (c, r) in enumerate(zip(centers, radii)):
        add(Circle(c, r, facecolor=ZONE_COLOUR, alpha=0.06, edgecolor="none", zorder=0.6), "zone_fill")
        add(Circle(c, r, fill=False, edgecolor=ZONE_COLOUR, linestyle="--", linewidth=1.2, zorder=0.7), "zone")
        if len(centers) > 1:
            ax.text(c[0], c[1] + r, f"Z{z}", color=ZONE_COLOUR, fontsize=8, ha="center", va="bottom", gid="zone_label")
    for pos in s.obstacle_pos[b][s.obstacle_valid[b]]:
        add(Circle(pos, p.obstacle_radius, zorder=1, **_disc_kw("obstacle")), "obstacle")
    for pos in s.terrain_pos[b][s.terrain_valid[b]]:
        add(Circle(pos, p.terrain_radius, zorder=1, **_disc_kw("terrain")), "terrain")
    margin = 0.03 * 2 * h
    ax.set_xlim(-h - margin, h + margin)
    ax.set_ylim(-h - margin, h + margin)
    ax.set_aspect("equal", adjustable="box")
    ax.tick_params(labelsize=8)
    ax.set_xlabel("x (m)", fontsize=8, labelpad=1)
    ax.set_ylabel("y (m)", fontsize=8, labelpad=1)
    if legend:
        handles, labels = _legend_handles(s, len(centers) > 0)
        kw = dict(handler_map={tuple: HandlerTuple(ndivide=1, pad=0.0)}, frameon=False, handlelength=1.6)
        if legend_outside:  # our own figure: the legend sits right of the axes
            ax.figure.legend(handles, labels, loc="center left", bbox_to_anchor=(0.73, 0.5), fontsize=8, borderaxespad=0.0, **kw)
        else:  # the caller's axes: the legend goes just right of them
            ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, borderaxespad=0.0, **kw)


def _draw_dynamic(ax, s: WorldState, b: int, p: PhysicsConfig, h: float, trails) -> list:
    """Targets, trails and vehicles; returns the artists added, in drawing order."""
    artists = []

    def add(patch, gid):
        patch.set_gid(gid)
        artists.append(ax.add_patch(patch))

    def plot(*args, **kwargs):
        artists.extend(ax.plot(*args, **kwargs))

    for kind, positions, valid, reached, m in (
        ("ground", s.ground_pos[b], s.ground_valid[b], s.ground_reached[b], "D"),
        ("aerial", s.aerial_pos[b], s.aerial_valid[b], s.aerial_reached[b], "*"),
    ):
        colour = GROUND_COLOUR if kind == "ground" else AERIAL_COLOUR
        for pos, done in zip(positions[valid], reached[valid]):
            add(Circle(pos, p.target_radius, zorder=1.5, **_disc_kw(kind, bool(done))), f"{kind}_target")
        for done in (False, True):
            pts = positions[valid & (reached == done)]
            if len(pts):
                plot(pts[:, 0], pts[:, 1], linestyle="none", marker=m, markersize=6 if m == "D" else 9,
                     markerfacecolor=colour if done else "white", markeredgecolor=colour, markeredgewidth=1.2,
                     zorder=1.6, gid=f"{kind}_target_{'reached' if done else 'unreached'}")

    tiny = 2 * h * 0.004  # radii below this get a point marker too, so a 2 km world still shows its vehicles
    if trails is not None:
        for key, style in (("ugv", dict(linewidth=1.4, alpha=0.7)),
                           ("uav", dict(linewidth=1.1, alpha=0.8, linestyle=(0, (2, 1.5))))):
            trail = trails.get(key) if isinstance(trails, Mapping) else getattr(trails, key, None)
            if trail is None:
                continue
            trail = np.asarray(trail, dtype=np.float64)
            if trail.ndim != 3 or trail.shape[-1] != 2:
                raise ValueError(f"trails[{key!r}] must have shape [T, n, 2], got {trail.shape}")
            palette = UGV_COLOURS if key == "ugv" else UAV_COLOURS
            for i in range(trail.shape[1]):
                if np.isfinite(trail[:, i]).all(axis=-1).sum() >= 2:
                    plot(trail[:, i, 0], trail[:, i, 1], color=palette[i % len(palette)], zorder=2, gid=f"trail_{key}", **style)

    for i, pos in enumerate(s.ugv_pos[b]):
        colour = UGV_COLOURS[i % len(UGV_COLOURS)]
        add(Circle(pos, p.ugv_radius, facecolor=colour, edgecolor="black", linewidth=1.0, zorder=3), "ugv")
        if p.ugv_radius < tiny:
            plot(*pos, marker="o", markersize=6, color=colour, markeredgecolor="black", zorder=3, gid="ugv_marker")

    status, carrier = s.uav_status[b], s.uav_carrier[b]
    slot = np.zeros(s.n_ugvs, dtype=int)
    for i, pos in enumerate(s.uav_pos[b]):
        colour = UAV_COLOURS[i % len(UAV_COLOURS)]
        if status[i] == CARRIED:
            # Small triangles on pads around the carrying UGV's centre.
            g = max(int(carrier[i]), 0)
            angle = np.pi / 2 + 2 * np.pi * slot[g] / max(p.ugv_capacity, 1)
            slot[g] += 1
            offset = 0.5 * p.ugv_radius * np.array([np.cos(angle), np.sin(angle)]) if p.ugv_capacity > 1 else 0.0
            add(RegularPolygon(pos + offset, 3, radius=0.45 * p.uav_radius, facecolor=colour, edgecolor="black",
                               linewidth=0.6, zorder=4), "uav_carried")
        elif status[i] == FLYING:
            add(RegularPolygon(pos, 3, radius=1.3 * p.uav_radius, facecolor=colour, edgecolor="black", linewidth=1.0,
                               zorder=4), "uav_flying")
            if p.uav_radius < tiny:
                plot(*pos, marker="^", markersize=7, color=colour, markeredgecolor="black", zorder=4, gid="uav_marker")
        elif status[i] == LOST:
            plot(*pos, marker="x", markersize=8, markeredgewidth=2.2, color=colour, zorder=4, gid="uav_lost")
    return sorted(artists, key=lambda a: a.get_zorder())


def _summary(s: WorldState, b: int, title: Optional[str]) -> str:
    reached = int((s.ground_reached[b] & s.ground_valid[b]).sum() + (s.aerial_reached[b] & s.aerial_valid[b]).sum())
    total = int(s.ground_valid[b].sum() + s.aerial_valid[b].sum())
    text = f"step {int(s.steps[b])}  |  targets {reached}/{total}  |  collisions {int(s.collisions[b].sum())}"
    if s.n_uavs:
        text += f"  |  UAVs lost {int(s.uavs_lost[b])}"
    return text if title is None else f"{title}\n{text}"


def render_state(
    state: WorldState,
    physics: PhysicsConfig,
    env_index: int = 0,
    half_size: Optional[float] = None,
    zones: Any = None,
    zone_radius: Optional[float] = None,
    trails: Optional[Mapping[str, np.ndarray]] = None,
    ax=None,
    figure: Optional[Figure] = None,
    title: Optional[str] = None,
    legend: bool = True,
) -> Figure:
    """Draw env ``env_index`` of ``state`` and return the figure.

    Parameters
    ----------
    half_size:
        The arena is ``[-half_size, half_size]^2`` (walls drawn as a frame); by default the
        smallest round size holding every entity (pass ``task.world.half_size``).
    zones:
        An object with ``.centers [Z, 2]`` and ``.radius`` (``assign_zones``' result,
        :class:`ZoneCircles`), a ``(centers, radius)`` pair, or an array of centres with
        ``zone_radius``.
    trails:
        ``{"ugv": [T, G, 2], "uav": [T, A, 2]}`` past positions (NaN breaks a line), e.g.
        :func:`trails_from_frames` or :meth:`EpisodeRecorder.trails`.
    ax / figure:
        Draw into an existing axes (its legend then goes just right of it), or clear and reuse
        ``figure``; by default a new figure.
    title:
        A first title line above the step / targets / collisions summary.
    """
    b = _check_env_index(state, env_index)
    h = float(infer_half_size([state], physics, b) if half_size is None else half_size)
    if not (np.isfinite(h) and h > 0):
        raise ValueError(f"half_size must be a positive finite number, got {half_size!r}")
    circles = _zone_circles(zones, zone_radius)
    own_axes = ax is None
    if own_axes:
        fig = figure if figure is not None else new_figure()
        fig.clear()
        ax = fig.add_axes(_axes_rect(legend))
    _draw_static(ax, state, b, physics, h, circles, legend, legend_outside=own_axes)
    _draw_dynamic(ax, state, b, physics, h, trails)
    ax.set_title(_summary(state, b, title), fontsize=9)
    return ax.figure


class FrameRenderer:
    """Fast repeated rendering to RGB arrays (GIFs, ``ParallelEnv.render``): the static part of
    the picture (walls, zones, obstacles, terrain, axes, legend) is drawn once per episode layout
    and restored from a cached background; only targets, trails, vehicles and the title are
    drawn per frame. The result matches :func:`rgb_array` for the same arguments.
    """

    def __init__(self, physics: PhysicsConfig, half_size: float, zones: Any = None, zone_radius: Optional[float] = None,
                 figsize: tuple[float, float] = DEFAULT_FIGSIZE, dpi: float = 80, legend: bool = True,
                 title: Optional[str] = None):
        if not (np.isfinite(half_size) and half_size > 0):
            raise ValueError(f"half_size must be a positive finite number, got {half_size!r}")
        self.physics = physics
        self.half_size = float(half_size)
        self.zones = _zone_circles(zones, zone_radius)
        self.legend = legend
        self.title = title
        self.figure = new_figure(figsize=figsize, dpi=dpi)
        self._key: Optional[tuple] = None
        self._background = None
        self._ax = None

    def __call__(self, state: WorldState, env_index: int = 0, trails: Optional[Mapping[str, np.ndarray]] = None,
                 title: Optional[str] = None) -> np.ndarray:
        """The frame as ``[H, W, 3]`` uint8; ``title`` replaces the renderer's title for this frame."""
        s, b = state, _check_env_index(state, env_index)
        key = tuple(a[b].tobytes() for a in (s.obstacle_pos, s.obstacle_valid, s.terrain_pos, s.terrain_valid))
        canvas = self.figure.canvas
        if key != self._key:
            self.figure.clear()
            self._ax = self.figure.add_axes(_axes_rect(self.legend))
            _draw_static(self._ax, s, b, self.physics, self.half_size, self.zones, self.legend)
            self._ax.set_title(" ", fontsize=9)
            canvas.draw()
            self._background = canvas.copy_from_bbox(self.figure.bbox)
            self._key = key
        ax = self._ax
        canvas.restore_region(self._background)
        artists = _draw_dynamic(ax, s, b, self.physics, self.half_size, trails)
        try:
            for artist in artists:
                ax.draw_artist(artist)
            ax.title.set_text(_summary(s, b, self.title if title is None else title))
            ax.draw_artist(ax.title)
            return np.asarray(canvas.buffer_rgba())[..., :3].copy()
        finally:
            for artist in artists:
                artist.remove()
            ax.title.set_text(" ")


def rgb_array(state: WorldState, physics: PhysicsConfig, env_index: int = 0, figure: Optional[Figure] = None,
              dpi: Optional[float] = None, **kwargs) -> np.ndarray:
    """The picture of :func:`render_state` as an ``[H, W, 3]`` uint8 array (``figure`` is reused when given)."""
    fig = figure if figure is not None else new_figure(dpi=80 if dpi is None else dpi)
    if dpi is not None:
        fig.set_dpi(dpi)
    render_state(state, physics, env_index=env_index, figure=fig, **kwargs)
    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()

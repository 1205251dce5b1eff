"""Figures of runs and experiments as PNGs (Agg canvas, no pyplot): a stage's training curves
and the four panels of an experiment sweep, with 95% confidence intervals (:mod:`.intervals`)
wherever the data has the episodes or runs to compute them."""

from __future__ import annotations

import math
import textwrap
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence

import numpy as np
from matplotlib.figure import Figure

from ..io import PathType
from . import intervals
from .media import save_figure
from .scene import new_figure

__all__ = ["EXPERIMENT_PANELS", "band_figure", "experiment_figure", "experiment_panels", "metric_interval",
           "training_curves", "training_figure"]

Rows = Sequence[Mapping[str, Any]]
Evaluations = Sequence[tuple[int, Mapping[str, Any]]]

MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")
LINESTYLES = ("-", "--", "-.", ":")
HATCHES = ("", "//", "..", "xx", "\\\\", "++", "oo", "--")
FEW_POINTS = 30
"""Curves with fewer points get markers: one or two points draw no visible line."""


# ---------------------------------------------------------------------------- training curves
def training_curves(path: PathType, curves: Mapping[str, Rows], evaluations: Optional[Mapping[str, Evaluations]] = None,
                    title: str = "Training curve") -> Path:
    """Write :func:`training_figure` to ``path`` as a PNG, atomically."""
    return save_figure(path, training_figure(curves, evaluations, title), dpi=110)


def training_figure(curves: Mapping[str, Rows], evaluations: Optional[Mapping[str, Evaluations]] = None,
                    title: str = "Training curve") -> Figure:
    """Episode return, and success rate where the rows or evaluations have it, against frames.

    ``curves``: labelled ``MetricsLogger.rows`` (each iteration's means over the episodes that
    finished in it); ``evaluations``: labelled ``EvalCallback.evaluations`` (``(frames, result)``),
    drawn as points with 95% intervals (Wilson for success, normal for return). A panel with
    nothing to draw says why (a run too short for any episode to finish) instead of staying empty.
    """
    evaluations = {label: points for label, points in (evaluations or {}).items() if points}
    with_success = bool(evaluations) or any("success" in r for rows in curves.values() for r in rows)
    panels = [("episode_return", "episode return")] + [("success", "success rate")] * with_success
    fig = new_figure(figsize=(6.4, 6.2 if with_success else 4.0), dpi=110)
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    for i, label in enumerate(dict.fromkeys([*curves, *evaluations])):
        for ax, (key, _) in zip(axes, panels):
            # Rows of iterations in which no episode finished have no episode statistics.
            points = [(r["frames"], r[key]) for r in curves.get(label, ()) if key in r]
            if points:
                xs, ys = zip(*points)
                ax.plot(xs, ys, color=f"C{i}", marker="o" if len(xs) < FEW_POINTS else None, markersize=3,
                        label=f"{label}, training")
            if label in evaluations:
                _evaluation_points(ax, key, evaluations[label], f"C{i}", f"{label}, evaluation (95% CI)")
    for ax, (_, name) in zip(axes, panels):
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
        if ax.has_data():
            ax.legend(fontsize=7)
        else:
            _say(ax, _nothing_to_plot(curves))
    if with_success and axes[1].has_data():
        axes[1].set_ylim(-0.03, 1.03)
    axes[-1].set_xlabel("environment frames")
    axes[0].set_title(title)
    fig.tight_layout()
    return fig


def _evaluation_points(ax, key: str, evaluations: Evaluations, colour: str, label: str) -> None:
    frames, points = [], []
    for f, result in evaluations:
        n = int(result["episodes"])
        if key == "success":
            mean = result["success_rate"]  # nan where the env reports no success: no point
            points.append((mean, *intervals.wilson(mean, n)) if np.isfinite(mean) else (mean, mean, mean))
        else:
            group = next(v for v in result.values() if isinstance(v, Mapping) and "mean_reward" in v)  # {"<group>": {...}}
            mean = group["mean_reward"]
            points.append((mean, *intervals.normal(mean, group["std_reward"], n)))
        frames.append(f)
    mean, lo, hi = np.array(points, dtype=np.float64).T
    # Hollow markers: an evaluation at the frames of a training point stays visible on it.
    ax.errorbar(frames, mean, yerr=[mean - lo, hi - mean], color=colour, marker="D", markersize=5, markerfacecolor="white",
                linestyle="none", capsize=3, label=label)


def _nothing_to_plot(curves: Mapping[str, Rows]) -> str:
    frames = max((r["frames"] for rows in curves.values() for r in rows), default=0)
    if not frames:
        return "No training iteration finished:\nnothing to plot."
    return f"No episode finished in the {int(frames):,} frames of this run:\ntoo short for a training curve."


def _say(ax, text: str) -> None:
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", fontsize=10, color="#444444", gid="no_data")
    ax.set_xticks([])
    ax.set_yticks([])


# ------------------------------------------------------------------------- experiment sweeps
EXPERIMENT_PANELS = (("steps_per_episode", "steps per episode"), ("collisions_per_1k", "collisions per 1K episodes"),
                     ("completion_rate", "task completion rate"), ("accuracy", "target reaching accuracy"))

INTERVAL_NOTES = {
    "t": "points with several runs (seeds): mean and Student-t interval over the runs, widened where it is narrower "
         "to the interval of all their episodes pooled (runs that agree exactly, e.g. all at 0, have a t-interval of "
         "zero width)",
    "wilson": "completion rate and accuracy of one run: Wilson interval over its episodes (for accuracy, a mean of "
              "per-episode shares, a conservative one)",
    "poisson": "collisions of one run: exact Poisson interval of its collision count",
    "steps": "steps per episode of one run: Student-t interval of the mean over its completed episodes",
    "none": "steps per episode of one run: none (fewer than two completed episodes, or no spread recorded)",
}
"""The caption's sentence for each kind of interval drawn."""


def experiment_figure(rows: Rows, path: PathType, xlabel: str, title: str) -> Path:
    """Write :func:`experiment_panels` to ``path`` as a PNG, atomically."""
    return save_figure(path, experiment_panels(rows, xlabel, title), dpi=110)


def experiment_panels(rows: Rows, xlabel: str, title: str) -> Figure:
    """The paper's four panels, one series per method; ``rows``: one per job and method
    (``x``, ``method``, ``episodes`` and the metrics of :data:`EXPERIMENT_PANELS`).

    A numeric swept value gives lines, others (vehicle mixes) grouped bars. Series differ in
    colour, marker and line style (bars: hatching) and lines are shifted slightly along x, so
    equal values stay visible. Error bars are 95% intervals: over runs where a point has
    several (jobs of the same swept value, e.g. one per seed), else over the run's episodes
    where the metric allows; the caption says which were drawn.
    """
    xs = list(dict.fromkeys(r["x"] for r in rows))
    numeric = all(_is_number(x) for x in xs)
    if numeric:
        xs.sort(key=float)
    methods = list(dict.fromkeys(r["method"] for r in rows))
    slanted = not numeric and max(len(str(x)) for x in xs) > 6  # long category names (the ablation's steps)
    fig = new_figure(figsize=(17, 4.8), dpi=110)
    axes = fig.subplots(1, len(EXPERIMENT_PANELS))
    kinds = set()
    for ax, (key, name) in zip(axes, EXPERIMENT_PANELS):
        for i, method in enumerate(methods):
            points = [metric_interval(key, [r for r in rows if r["method"] == method and r["x"] == x]) for x in xs]
            kinds.update(kind for *_, kind in points if kind)
            y, lo, hi = np.array([p[:3] for p in points], dtype=np.float64).T
            style = dict(color=f"C{i}", label=method, yerr=[y - lo, hi - y])
            if numeric:
                ax.errorbar(np.array([float(x) for x in xs]) + _offsets(len(methods), xs)[i], y,
                            marker=MARKERS[i % len(MARKERS)], linestyle=LINESTYLES[i % len(LINESTYLES)], markersize=5,
                            alpha=0.85, capsize=3, **style)
            else:
                width = 0.8 / len(methods)
                ax.bar(np.arange(len(xs)) + (i - (len(methods) - 1) / 2) * width, y, width, hatch=HATCHES[i % len(HATCHES)],
                       edgecolor="black", linewidth=0.5, error_kw=dict(capsize=2, elinewidth=1), **style)
        if not numeric:  # slanted names stay apart
            ax.set_xticks(np.arange(len(xs)), xs, **(dict(rotation=35, ha="right", fontsize=8) if slanted else {}))
        ax.set_xlabel(xlabel)
        ax.set_title(name, fontsize=10)
        ax.grid(alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.91), ncol=len(methods), frameon=False, fontsize=9)
    fig.suptitle(f"{title}: {_per_point(rows)}", fontsize=11)
    fig.text(0.5, 0.015, _caption(kinds), ha="center", va="bottom", fontsize=8, gid="caption")
    fig.subplots_adjust(left=0.04, right=0.99, top=0.76, bottom=0.36 if slanted else 0.27, wspace=0.25)
    return fig


def metric_interval(key: str, runs: Rows) -> tuple[float, float, float, Optional[str]]:
    """Mean, 95% interval and the interval's kind of one method at one swept value (``runs``: its rows)."""
    runs = [r for r in runs if r[key] is not None]  # steps per episode is None when no episode was completed
    if not runs:
        return math.nan, math.nan, math.nan, None
    pooled = _pooled_interval(key, runs)
    if len(runs) > 1:
        values = [float(r[key]) for r in runs]
        lo, hi = intervals.t_interval(values)
        if pooled is not None:  # never narrower than the episodes say
            lo, hi = min(lo, pooled[0]), max(hi, pooled[1])
        hi = min(hi, 1.0) if key in ("completion_rate", "accuracy") else hi  # a rate stays in [0, 1]
        return float(np.mean(values)), max(lo, 0.0), hi, "t"  # every metric here is >= 0
    value = float(runs[0][key])
    if pooled is None:
        return value, math.nan, math.nan, "none"
    kind = {"completion_rate": "wilson", "accuracy": "wilson", "collisions_per_1k": "poisson"}.get(key, "steps")
    return (value, *pooled, kind)


def _pooled_interval(key: str, runs: Rows) -> Optional[tuple[float, float]]:
    """The interval of ``key`` over the episodes of every run together (Wilson for a rate, exact
    Poisson for collisions, Student t for the steps of the completed episodes), or None for another
    metric or where the runs do not record what it needs (a run's spread of steps)."""
    episodes = [int(r["episodes"]) for r in runs]
    total = sum(episodes)
    if key in ("completion_rate", "accuracy"):
        return intervals.wilson(sum(float(r[key]) * n for r, n in zip(runs, episodes)) / total, total)
    if key == "collisions_per_1k":
        return intervals.poisson(round(sum(float(r[key]) * n for r, n in zip(runs, episodes)) / 1000), total / 1000)
    if key == "steps_per_episode":
        return _pooled_steps_interval(runs)
    return None


def _pooled_steps_interval(runs: Rows) -> Optional[tuple[float, float]]:
    """Student-t interval of the mean steps of all the runs' completed episodes together, from each
    run's mean, standard deviation and completed count (rate x episodes)."""
    if any(r.get("steps_per_episode_std") is None for r in runs):
        return None
    n = np.array([round(float(r["completion_rate"]) * int(r["episodes"])) for r in runs], dtype=np.float64)
    means = np.array([float(r["steps_per_episode"]) for r in runs])
    stds = np.array([float(r["steps_per_episode_std"]) for r in runs])
    mean = float((n * means).sum() / n.sum())
    variance = (((n - 1) * stds ** 2).sum() + (n * (means - mean) ** 2).sum()) / (n.sum() - 1)
    return intervals.t_mean(mean, math.sqrt(variance), int(n.sum()))


def _offsets(n_series: int, xs: Sequence[str]) -> np.ndarray:
    """Shifts along x that keep series with equal values apart, within 15% of the smallest gap between swept values."""
    values = np.unique([float(x) for x in xs])
    gap = float(np.diff(values).min()) if len(values) > 1 else 1.0
    return (np.arange(n_series) - (n_series - 1) / 2) * 0.15 * gap / max(n_series - 1, 1)


def _per_point(rows: Rows) -> str:
    episodes = sorted({int(r["episodes"]) for r in rows})
    runs = {}
    for r in rows:
        runs[r["x"], r["method"]] = runs.get((r["x"], r["method"]), 0) + 1
    counts = sorted(set(runs.values()))
    return (f"{'/'.join(map(str, episodes))} episodes per run, {'/'.join(map(str, counts))} "
            f"run{'s' * (counts != [1])} per point")


def _caption(kinds: set) -> str:
    if not kinds:
        return "No error bars: no point has a value."
    notes = "; ".join(note for kind, note in INTERVAL_NOTES.items() if kind in kinds)
    return "\n".join(textwrap.wrap(f"Error bars: 95% confidence intervals; {notes}.", 200))


def _is_number(x: str) -> bool:
    try:
        float(x)
        return True
    except ValueError:
        return False


# ------------------------------------------------------------------------------ sweep curves
def band_figure(path: PathType, curves: Mapping[str, tuple[np.ndarray, np.ndarray, np.ndarray]], xlabel: str,
                ylabel: str, title: str) -> Path:
    """One line per setting (``{label: (x, mean, half-width)}``) with its 95% band over seeds, as a PNG."""
    fig = new_figure(figsize=(8, 4.8), dpi=110)
    ax = fig.subplots()
    for i, (label, (x, mean, half)) in enumerate(curves.items()):
        ax.plot(x, mean, color=f"C{i % 10}", linestyle=LINESTYLES[i % len(LINESTYLES)], label=label,
                marker=MARKERS[i % len(MARKERS)] if len(x) < FEW_POINTS else None, markersize=4)
        ax.fill_between(x, mean - half, mean + half, color=f"C{i % 10}", alpha=0.2, linewidth=0)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(f"{title}: mean over seeds, 95% t-band", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return save_figure(path, fig, dpi=110)

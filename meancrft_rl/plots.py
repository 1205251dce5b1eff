"""Training curves as PNG (matplotlib's Agg canvas; no pyplot state)."""

from __future__ import annotations

from typing import Mapping, Sequence

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .io import PathType, atomic_path


def training_curves(path: PathType, curves: Mapping[str, Sequence[Mapping[str, float]]], y: str = "episode_return",
                    title: str = "Training curve") -> None:
    """Plot ``y`` against ``frames`` for each labelled list of rows (``MetricsLogger.rows``)."""
    fig = Figure(figsize=(6.4, 4.0), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for label, rows in curves.items():
        points = [(r["frames"], r[y]) for r in rows if y in r]
        if points:
            xs, ys = zip(*points)
            ax.plot(xs, ys, label=label)
    ax.set_xlabel("environment frames")
    ax.set_ylabel(y.replace("_", " "))
    ax.set_title(title)
    ax.grid(alpha=0.3)
    if ax.lines:
        ax.legend()
    fig.tight_layout()
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, format="png")

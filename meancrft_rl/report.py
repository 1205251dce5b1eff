"""The seeds of a sweep, aggregated: ``python -m meancrft_rl.report runs/multirun/<date>/<time>``
(or ``meancrft-report``).

Jobs whose overrides differ only in ``seed`` form one setting. For each setting it writes the
mean and 95% confidence interval over its seeds (Student t; a single seed shows its value) of
every stage's final evaluation (``results.json``) and every mission row (``metrics.json``) to
``summary.md`` and ``summary.csv`` in the sweep folder, and each stage's training curve
(success against frames, ``metrics_<group>.csv``) as the mean with a band per setting to
``summary_<group>.png``.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
from pathlib import Path
from typing import Any, Optional

import numpy as np
import yaml

from .algos.callbacks import read_csv
from .io import atomic_write_text
from .viz import intervals

STAGE_METRICS = ("success_rate", "accuracy", "mean_steps", "collisions_per_1k", "uavs_lost")
MISSION_METRICS = ("completion_rate", "accuracy", "steps_per_episode", "completion_time", "collisions_per_1k", "uavs_lost")


def jobs(sweep: Path) -> dict[str, list[Path]]:
    """``{setting: [job folders]}``: a setting is a job's overrides without ``seed=``."""
    settings: dict[str, list[Path]] = {}
    for job in sorted(p for p in Path(sweep).iterdir() if (p / ".hydra" / "overrides.yaml").is_file()):
        overrides = yaml.safe_load((job / ".hydra" / "overrides.yaml").read_text()) or []
        setting = " ".join(o for o in overrides if not o.split("=", 1)[0].lstrip("+~") == "seed") or "(defaults)"
        settings.setdefault(setting, []).append(job)
    if not settings:
        raise ValueError(f"{sweep} holds no Hydra job folders (<job>/.hydra/overrides.yaml)")
    return settings


def _scalar(value) -> Optional[float]:
    if isinstance(value, dict):  # collisions_per_1k: its total
        value = value.get("total")
    return None if value is None else float(value)


def mean_ci(values: list[Optional[float]]) -> tuple[Optional[float], Optional[float], Optional[float], int]:
    """Mean, 95% interval (``None`` for one value) and count of the values that exist."""
    present = [v for v in values if v is not None and not math.isnan(v)]
    if not present:
        return None, None, None, 0
    if len(present) == 1:
        return present[0], None, None, 1
    lo, hi = intervals.t_interval(present)
    return float(np.mean(present)), lo, hi, len(present)


def rows(sweep: Path) -> list[dict[str, Any]]:
    """One row per setting, source (``stage/<group>`` or ``mission/<method>/<controller>``) and metric."""
    out = []
    for setting, folders in jobs(sweep).items():
        results = [json.loads((f / "results.json").read_text()) for f in folders if (f / "results.json").is_file()]
        sources: dict[str, list[dict]] = {}
        for result in results:
            for stage, evaluation in result.items():
                if stage == "mission":
                    for key, metrics in evaluation.items():
                        sources.setdefault(f"mission/{key}", []).append(metrics)
                else:
                    sources.setdefault(f"stage/{stage}", []).append(evaluation)
        for source, entries in sources.items():
            names = MISSION_METRICS if source.startswith("mission/") else STAGE_METRICS
            for metric in names:
                mean, lo, hi, n = mean_ci([_scalar(e.get(metric)) for e in entries])
                out.append({"setting": setting, "source": source, "metric": metric, "mean": mean, "ci_low": lo,
                            "ci_high": hi, "seeds": n})
    return out


def _fmt(row) -> str:
    if row["mean"] is None:
        return "–"
    if row["ci_low"] is None:
        return f"{row['mean']:.3g} (1 seed)"
    return f"{row['mean']:.3g} [{row['ci_low']:.3g}, {row['ci_high']:.3g}]"


def markdown(table: list[dict[str, Any]]) -> str:
    lines = ["# Sweep summary", "", "Mean over seeds [95% t-interval]; one table per setting.", ""]
    for setting in dict.fromkeys(r["setting"] for r in table):
        mine = [r for r in table if r["setting"] == setting]
        metrics = list(dict.fromkeys(r["metric"] for r in mine))
        lines += [f"## {setting}", "", "| source | " + " | ".join(metrics) + " |", "|---|" + "---|" * len(metrics)]
        for source in dict.fromkeys(r["source"] for r in mine):
            cells = {r["metric"]: _fmt(r) for r in mine if r["source"] == source}
            lines.append(f"| {source} | " + " | ".join(cells.get(m, "") for m in metrics) + " |")
        lines.append("")
    return "\n".join(lines)


def curves(sweep: Path, group: str, metric: str = "success") -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """``{setting: (frames, mean, half-width of the 95% band)}`` of a stage's training metric,
    each seed's curve interpolated onto the frames the first seed logged."""
    out = {}
    for setting, folders in jobs(sweep).items():
        series = []
        for f in folders:
            path = f / f"metrics_{group}.csv"
            points = [(r["frames"], r[metric]) for r in read_csv(path) if metric in r] if path.is_file() else []
            if points:
                series.append(np.array(points, dtype=np.float64))
        if not series:
            continue
        frames = series[0][:, 0]
        ys = np.stack([np.interp(frames, s[:, 0], s[:, 1]) for s in series])
        half = np.zeros(len(frames)) if len(ys) < 2 else np.array(
            [(hi - lo) / 2 for lo, hi in map(intervals.t_interval, ys.T)])
        out[setting] = (frames, ys.mean(0), half)
    return out


def summarise(sweep: Path) -> list[Path]:
    """Write ``summary.md``, ``summary.csv`` and the curve figures; returns the paths written."""
    from .viz import band_figure

    sweep = Path(sweep)
    table = rows(sweep)
    written = [sweep / "summary.md", sweep / "summary.csv"]
    atomic_write_text(written[0], markdown(table))
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=["setting", "source", "metric", "mean", "ci_low", "ci_high", "seeds"])
    writer.writeheader()
    writer.writerows(table)
    atomic_write_text(written[1], buffer.getvalue())
    for group in ("ugv", "uav"):
        data = curves(sweep, group)
        if data:
            written.append(band_figure(sweep / f"summary_{group}.png", data, xlabel="env frames",
                                       ylabel="success of finished episodes", title=f"{group.upper()} training"))
    return written


def main(argv: Optional[list[str]] = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("sweep", type=Path, help="a Hydra multirun folder, e.g. runs/multirun/<date>/<time>")
    for path in summarise(parser.parse_args(argv).sweep):
        print(path)


if __name__ == "__main__":
    main()

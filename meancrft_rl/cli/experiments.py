"""The paper's three experiments as Hydra multiruns: a callback gathers every job's
``metrics.json`` into one CSV and one figure of four panels (steps per episode, collisions per
1K episodes, completion rate, accuracy), one line per method and controller.

``conf/experiment/{targets,mixes,radius}.yaml`` install it and run their jobs in parallel with
Hydra's joblib launcher (one job per core); a cluster takes the submitit or Ray launcher
(``docs/configuration.md``).
"""

from __future__ import annotations

import csv
import io
import json
import logging
from pathlib import Path
from typing import Any, Sequence

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from ..io import atomic_write_text
from ..viz import experiment_figure

log = logging.getLogger("meancrft_rl.experiments")

def collect(sweep_dir: Path, x_keys: Sequence[str]) -> list[dict[str, Any]]:
    """One row per job and method/controller: the swept value (``x_keys`` of the job's resolved
    config, joined with "-") and the metrics."""
    rows = []
    for job in sorted((p for p in Path(sweep_dir).iterdir() if (p / "metrics.json").is_file()),
                      key=lambda p: int(p.name) if p.name.isdigit() else p.name):
        cfg = OmegaConf.load(job / "config.yaml")
        x = "-".join(str(OmegaConf.select(cfg, k)) for k in x_keys)
        for name, m in json.loads((job / "metrics.json").read_text()).items():
            rows.append({"x": x, "method": name, "steps_per_episode": m["steps_per_episode"],
                         "steps_per_episode_std": m["steps_per_episode_std"],
                         "collisions_per_1k": m["collisions_per_1k"]["total"], "completion_rate": m["completion_rate"],
                         "accuracy": m["accuracy"], "episodes": m["episodes"], "job": job.name})
    return rows


def rows_csv(rows: list[dict[str, Any]]) -> str:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=["x", "method", "steps_per_episode", "steps_per_episode_std",
                                                "collisions_per_1k", "completion_rate", "accuracy", "episodes", "job"])
    writer.writeheader()
    writer.writerows(rows)
    return buffer.getvalue()


class ExperimentFigure(Callback):
    """Hydra callback: after a multirun, write ``<name>.csv`` and ``<name>.png`` in its sweep directory.

    ``x``: the config key(s) swept (a list is joined with "-", e.g. the vehicle mix "2-8").
    """

    def __init__(self, name: str, x: Any, xlabel: str, title: str = ""):
        self.name, self.xlabel = name, xlabel
        self.x_keys = [x] if isinstance(x, str) else list(x)
        self.title = title or name

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        sweep_dir = Path(config.hydra.sweep.dir)
        rows = collect(sweep_dir, self.x_keys)
        if not rows:
            log.warning("no metrics.json under %s: no figure", sweep_dir)
            return
        atomic_write_text(sweep_dir / f"{self.name}.csv", rows_csv(rows))
        experiment_figure(rows, sweep_dir / f"{self.name}.png", self.xlabel, self.title)
        log.info("wrote %s and %s", sweep_dir / f"{self.name}.csv", sweep_dir / f"{self.name}.png")

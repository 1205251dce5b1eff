"""Writing a mission evaluation: ``metrics.json`` and ``metrics.csv`` (one entry per
``<method>/<controller>``), a picture of one episode's zones, a GIF of one mission and
``report.md``. Library functions: ``evaluate.py`` and ``train.py group=all`` call them, and so
can any script.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any, Mapping

from ..io import atomic_write_text
from ..viz import EpisodeRecorder, ZoneCircles, save_png
from .config import MethodConfig, MissionConfig
from .evaluate import ControllerSpec, make_controllers, rollout
from .orchestrator import PHASES
from .task import MissionTask

GIF_STRIDE = 3
"""Steps between GIF frames: a mission is hundreds of steps."""


def flat_metrics(m: Mapping[str, Any]) -> dict[str, Any]:
    """One method's metrics with ``collisions_per_1k`` spread into ``collisions_per_1k_<kind>``."""
    flat = {k: v for k, v in m.items() if not isinstance(v, dict)}
    flat.update({f"collisions_per_1k_{k}": v for k, v in m["collisions_per_1k"].items()})
    return flat


def metrics_csv(results: Mapping[str, Mapping[str, Any]]) -> str:
    rows = [{"method": k.split("/")[0], "controller": k.split("/")[1], **flat_metrics(m)} for k, m in results.items()]
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    return buffer.getvalue()


def write_metrics(out: Path, results: Mapping[str, Mapping[str, Any]]) -> None:
    """``metrics.json`` and ``metrics.csv`` in ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "metrics.json", json.dumps(results, indent=2))
    atomic_write_text(out / "metrics.csv", metrics_csv(results))


def mission_media(mission: MissionConfig, method: MethodConfig, controllers: ControllerSpec, recovered, layouts,
                  out: Path, seed: int) -> dict[str, str]:
    """A picture of one episode's zones and a GIF of the whole mission, in ``out``."""
    task = MissionTask(mission, method, num_envs=1, seed=seed, layouts=layouts)
    o = task.orchestrator
    zones = ZoneCircles(o.zone_centre[0, :o.zone_count[0]].copy(), mission.zone_radius)
    save_png(out / "zones.png", task.state, task.physics, half_size=task.world.half_size, zones=zones,
             title=f"{method.name}: {o.zone_count[0]} zones")
    recorder = EpisodeRecorder(task, zones=zones)
    recorder.record(phase_caption(task))
    steps = 0

    def record(step) -> None:
        nonlocal steps
        ended = bool(step.terminated[0] or step.truncated[0])
        if steps % GIF_STRIDE == 0 or ended:
            recorder.record(phase_caption(task))
        steps += 1

    rollout(task, make_controllers(controllers, task, recovered), on_step=record)
    recorder.save_gif(out / "mission.gif", fps=15)
    return {"zones": "zones.png", "gif": "mission.gif"}


def phase_caption(task: MissionTask, env_index: int = 0) -> str:
    """``"UGV 0: work Z1 · UGV 1: travel Z2"``: each coalition's phase and zone."""
    o = task.orchestrator
    parts = []
    for g, (phase, zone) in enumerate(zip(o.ugv_phase[env_index], o.ugv_zone[env_index])):
        parts.append(f"UGV {g}: {PHASES[phase]}" + (f" Z{zone}" if zone >= 0 else ""))
    return f"{task.method.name}  " + " · ".join(parts)


def _fmt(v) -> str:
    if v is None:
        return "–"
    return f"{v:.3f}" if isinstance(v, float) and abs(v) < 10 else (f"{v:.1f}" if isinstance(v, float) else str(v))


def report_markdown(mission: MissionConfig, results: Mapping[str, Mapping[str, Any]], media: Mapping[str, str],
                    timings: Mapping[str, float], out: Path, episodes: int, seed: int) -> str:
    """``report.md``: the metrics table, the training curves found in ``out``, the zones and the mission GIF."""
    s = mission.scenario
    lines = [
        "# MEANCRFT mission report", "",
        f"{s.n_ugvs} UGVs + {s.n_uavs} UAVs, zone radius R = {mission.zone_radius:g} m, K = "
        f"{mission.coalitions_per_zone or 'all'} coalitions per zone, {s.world_size:g} m world, "
        f"targets {s.n_targets}; {episodes} evaluation episodes per row (seed {seed}).", "",
        "| method / controller | completion | accuracy | steps/episode | completion time | collisions/1k (agent-agent + agent-obstacle) | UAVs lost/episode | episodes |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for k, m in results.items():
        col = m["collisions_per_1k"]
        lines.append(f"| {k} | {_fmt(m['completion_rate'])} | {_fmt(m['accuracy'])} | {_fmt(m['steps_per_episode'])} | "
                     f"{_fmt(m['completion_time'])} | {col['total']:.0f} ({col['agent_agent']:.0f} + {col['agent_obstacle']:.0f}) | "
                     f"{_fmt(m['uavs_lost'])} | {m['episodes']} |")
    lines += ["", "Completion: every target reached and every UAV landed. Steps/episode: mean over completed "
              "episodes. Completion time: incomplete episodes count as the step limit "
              f"({mission.max_steps}). Evaluation time: " + ", ".join(f"{k} {v:.0f} s" for k, v in timings.items()) + ".", ""]
    curves = sorted(p.name for p in out.glob("training_curve_*.png"))
    if curves:
        lines += ["## Training curves", ""] + [f"![{p}]({p})" for p in curves] + [""]
    if media:
        lines += ["## One episode", "", f"![zones]({media['zones']})", "", f"![mission]({media['gif']})", ""]
    return "\n".join(lines)

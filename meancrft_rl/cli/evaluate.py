"""``python evaluate.py``: the mission (paper section 5) for trained models against the baselines.

Every method of ``mission.methods`` runs the same ``mission.episodes`` episodes (one batched
rollout each) with each low-level controller of ``mission.controllers`` (``learned``: the
trained UGV and UAV models; ``recovering``: the same, with the scripted controller taking over a
stalled vehicle of the groups of ``mission.recovered_groups`` for a while; ``scripted``: the
potential-field controller). Writes to the run directory: ``metrics.json`` (one entry per
``<method>/<controller>``), ``metrics.csv``, a picture of one episode's zones, a GIF of one
mission and ``report.md``.
"""

from __future__ import annotations

import csv
import io
import json
import logging
import time
from dataclasses import replace
from pathlib import Path
from typing import Any, Optional

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from ..algos import load_model
from ..algos.checkpoint import layout_blocks, layout_difference
from ..envs import UAVEnv, UGVEnv
from ..viz import EpisodeRecorder, ZoneCircles, save_png
from ..io import atomic_write_text
from ..mission import METHODS, PHASES, MissionConfig, MissionTask
from ..mission.config import with_meancrft_overrides
from ..mission.evaluate import evaluate_methods, make_controllers
from ..world import PhysicsConfig, UAVTask, UGVTask
from ..world.mission_scenario import MissionScenarioConfig
from .schema import kwargs_of
from .wandb_run import start_wandb

log = logging.getLogger("meancrft_rl.evaluate")

CONTROLLERS = ("learned", "recovering", "scripted")
GIF_STRIDE = 3
"""Steps between GIF frames: a mission is hundreds of steps."""


def mission_config(cfg: DictConfig) -> MissionConfig:
    """The :class:`MissionConfig` of ``cfg.env.mission`` (world), ``cfg.coalition`` and
    ``cfg.mission.battery_margin``."""
    world = kwargs_of(cfg.env.mission)
    max_steps = world.pop("max_steps")
    c = cfg.coalition
    margin = cfg.mission.battery_margin
    physics = PhysicsConfig() if margin is None else PhysicsConfig(battery_margin=float(margin))
    scenario = MissionScenarioConfig(n_ugvs=int(c.n_ugvs), n_uavs=int(c.n_uavs), physics=physics, **world)
    return MissionConfig(scenario=scenario, zone_radius=float(c.zone_radius),
                         coalitions_per_zone=c.coalitions_per_zone, max_steps=int(max_steps)).validate()


def training_layouts(env_cfg: DictConfig) -> dict:
    """Observation layouts of the training environments the models were trained in."""
    return {"ugv": UGVTask.observation_layout(UGVEnv.scenario(**kwargs_of(env_cfg.ugv)).validate()),
            "uav": UAVTask.observation_layout(UAVEnv.scenario(**kwargs_of(env_cfg.uav)).validate())}


def methods(cfg: DictConfig) -> list:
    """The configured methods; ``mission.zoning`` overrides the zoning of the MEANCRFT method,
    ``mission.launch_reach`` the take-off distance and ``mission.stall_takeover`` the takeover
    of stalled zones of the MEANCRFT methods."""
    out = []
    for name in cfg.mission.methods:
        if name not in METHODS:
            raise ValueError(f"unknown method {name!r}; choose from {sorted(METHODS)}")
        m = METHODS[name]
        if cfg.mission.zoning is not None and name == "meancrft":
            m = replace(m, zoning=cfg.mission.zoning)
        reach, takeover = cfg.mission.launch_reach, cfg.mission.stall_takeover
        m = with_meancrft_overrides(m, launch_reach=None if reach is None else float(reach),
                                    stall_takeover=None if takeover is None else bool(takeover))
        out.append(m.validate())
    return out


def _resolve_models(cfg: DictConfig) -> tuple[Optional[str], Optional[str], DictConfig]:
    """Model paths and the training env config (of ``run=`` when given)."""
    env_cfg = cfg.env
    ugv_model, uav_model = cfg.ugv_model, cfg.uav_model
    if cfg.run is not None:
        run = Path(cfg.run)
        if not (run / "config.yaml").is_file():
            raise ValueError(f"run={run} is not a train.py run directory (no config.yaml)")
        env_cfg = OmegaConf.load(run / "config.yaml").env
        ugv_model = ugv_model or str(run / "ugv_model.pt")
        uav_model = uav_model or str(run / "uav_model.pt")
    for name, path in (("ugv_model", ugv_model), ("uav_model", uav_model)):
        if path is not None and not Path(path).is_file():
            raise ValueError(f"{name}={path} does not exist")
    return ugv_model, uav_model, env_cfg


def evaluate_mission(cfg: DictConfig, out: Path, models: Optional[dict] = None, env_cfg: Optional[DictConfig] = None,
                     algo: str = "learned", sinks=()) -> dict[str, Any]:
    """Evaluate every method with every controller; writes metrics, media and ``report.md``.

    ``models`` (``{"ugv": model, "uav": model}``) and ``env_cfg`` (their training envs) are
    given by ``train.py``; ``algo`` names the learned rows (``meancrft/mappo``).
    """
    mission = mission_config(cfg)
    compared = methods(cfg)
    layouts = training_layouts(env_cfg if env_cfg is not None else cfg.env)
    for group, model in (models or {}).items():
        difference = layout_difference(model.observation_layout, layout_blocks(layouts[group]))
        if difference:
            raise ValueError(f"the {group} model was trained on another observation layout than env.{group} gives "
                             f"({difference}): pass run=<its train.py run> or the env= it was trained with")
    recovered_groups = tuple(cfg.mission.recovered_groups)
    if "recovering" in cfg.mission.controllers and not recovered_groups:
        raise ValueError("controller 'recovering' needs mission.recovered_groups: the groups it takes over "
                         "when they stall, e.g. [ugv] or [ugv,uav]")
    controllers = {}
    for name in cfg.mission.controllers:
        if name not in CONTROLLERS:
            raise ValueError(f"unknown controller {name!r}; choose from {list(CONTROLLERS)}")
        if name in ("learned", "recovering"):
            if not models:
                raise ValueError(f"controllers include {name!r} but no models are given: pass run=<train.py run directory> "
                                 "or ugv_model= and uav_model=, or mission.controllers=[scripted]")
            recovered = recovered_groups if name == "recovering" else ()
            controllers[algo + ("+recovery" if recovered else "")] = (models, recovered)
        else:
            controllers["scripted"] = ("scripted", ())
    seed = int(cfg.seed) + 30_000  # episodes no training stage has drawn
    results: dict[str, Any] = {}
    timings = {}
    for label, (spec, recovered) in controllers.items():
        started = time.perf_counter()
        metrics = evaluate_methods(mission, compared, spec, episodes=int(cfg.mission.episodes), seed=seed,
                                   layouts=layouts, progress_bar=bool(cfg.progress_bar), recover=recovered)
        timings[label] = time.perf_counter() - started
        for method_name, m in metrics.items():
            results[f"{method_name}/{label}"] = m
            log.info("%s/%s: %s", method_name, label, json.dumps(m))
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "metrics.json", json.dumps(results, indent=2))
    atomic_write_text(out / "metrics.csv", metrics_csv(results))
    for sink in sinks:
        sink({f"mission/{k}/{name}": v for k, m in results.items() for name, v in _flat(m).items() if v is not None}, 0)
    media = {}
    if cfg.mission.media:
        # One episode of the first method with the first controller (the learned one when given).
        media = mission_media(mission, compared[0], *next(iter(controllers.values())), layouts, out, seed)
    atomic_write_text(out / "report.md", report(cfg, results, media, timings, out))
    return results


def _flat(m: dict) -> dict:
    flat = {k: v for k, v in m.items() if not isinstance(v, dict)}
    flat.update({f"collisions_per_1k_{k}": v for k, v in m["collisions_per_1k"].items()})
    return flat


def metrics_csv(results: dict) -> str:
    rows = [{"method": k.split("/")[0], "controller": k.split("/")[1], **_flat(m)} for k, m in results.items()]
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    return buffer.getvalue()


def mission_media(mission: MissionConfig, method, controllers, recovered, layouts, out: Path, seed: int) -> dict[str, str]:
    """A picture of one episode's zones and a GIF of the whole mission."""
    task = MissionTask(mission, method, num_envs=1, seed=seed, layouts=layouts)
    o = task.orchestrator
    zones = ZoneCircles(o.zone_centre[0, :o.zone_count[0]].copy(), mission.zone_radius)
    save_png(out / "zones.png", task.state, task.physics, half_size=task.world.half_size, zones=zones,
             title=f"{method.name}: {o.zone_count[0]} zones")
    act = make_controllers(controllers, task, recovered)
    recorder = EpisodeRecorder(task, zones=zones)
    observation = task.observe()
    recorder.record(phase_caption(task))
    for t in range(mission.max_steps):
        step = task.step({g: act[g](observation[g]) for g in task.groups})
        observation = step.observation
        if t % GIF_STRIDE == 0 or step.terminated[0] or step.truncated[0]:
            recorder.record(phase_caption(task))
        if step.terminated[0] or step.truncated[0]:
            break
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


def report(cfg: DictConfig, results: dict, media: dict, timings: dict, out: Path) -> str:
    """``report.md``: the metrics table, the training curves, the zones and the mission GIF."""
    c = cfg.coalition
    lines = [
        "# MEANCRFT mission report", "",
        f"{c.n_ugvs} UGVs + {c.n_uavs} UAVs, zone radius R = {c.zone_radius} m, K = "
        f"{c.coalitions_per_zone or 'all'} coalitions per zone, {cfg.env.mission.world_size:g} m world, "
        f"targets {cfg.env.mission.n_targets}; {cfg.mission.episodes} evaluation episodes per row (seed {cfg.seed}).", "",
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
              f"({cfg.env.mission.max_steps}). Evaluation time: "
              + ", ".join(f"{k} {v:.0f} s" for k, v in timings.items()) + ".", ""]
    curves = sorted(p.name for p in out.glob("training_curve_*.png"))
    if curves:
        lines += ["## Training curves", ""] + [f"![{p}]({p})" for p in curves] + [""]
    if media:
        lines += ["## One episode", "", f"![zones]({media['zones']})", "", f"![mission]({media['gif']})", ""]
    return "\n".join(lines)


def run(cfg: DictConfig, out: Path) -> dict[str, Any]:
    """``evaluate.py``: load the models (``run=`` or ``ugv_model=``/``uav_model=``) and evaluate."""
    torch.set_num_threads(int(cfg.threads))
    methods(cfg)  # fail on an unknown method before loading anything
    ugv_model, uav_model, env_cfg = _resolve_models(cfg)
    models = None
    algo = "learned"
    if {"learned", "recovering"} & set(cfg.mission.controllers):
        if ugv_model is None or uav_model is None:
            raise ValueError("controllers include trained models ('learned' or 'recovering'): pass run=<train.py run "
                             "directory> or both ugv_model= and uav_model= (or mission.controllers=[scripted])")
        models = {"ugv": load_model(ugv_model), "uav": load_model(uav_model)}
        for group, model in models.items():
            if model.group != group:
                raise ValueError(f"{group}_model is a model of group {model.group!r}")
        algo = type(models["ugv"]).__name__.lower()
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "config.yaml", OmegaConf.to_yaml(cfg, resolve=True))
    sinks, wandb_run = start_wandb(cfg, out)
    try:
        return evaluate_mission(cfg, out, models, env_cfg, algo, sinks)
    finally:
        if wandb_run is not None:
            wandb_run.finish()


def main() -> None:
    """``meancrft-evaluate`` / ``python evaluate.py``: Hydra composes the config, :func:`run` evaluates."""
    from . import schema

    schema.register()
    _hydra_main()


@hydra.main(version_base="1.3", config_path="../conf", config_name="evaluate")
def _hydra_main(cfg: DictConfig) -> None:
    run(cfg, Path(HydraConfig.get().runtime.output_dir))

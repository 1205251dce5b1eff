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

import json
import logging
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any, Optional

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from .. import zoo
from ..algos import load_model
from ..algos.checkpoint import layout_blocks, layout_difference
from ..envs import UAVEnv, UGVEnv
from ..io import atomic_write_text
from ..mission import MissionConfig
from ..mission.config import method as resolve_method
from ..mission.evaluate import evaluate_controllers
from ..mission.report import flat_metrics, mission_media, report_markdown, write_metrics
from ..world import UAVTask, UGVTask
from ..mission.scenario import MissionScenarioConfig
from .schema import kwargs_of, physics_config
from .wandb_run import start_wandb

log = logging.getLogger("meancrft_rl.evaluate")

CONTROLLERS = ("learned", "recovering", "scripted")


def mission_config(cfg: DictConfig) -> MissionConfig:
    """The :class:`MissionConfig` of ``cfg.env.mission`` (world), ``cfg.env.physics``, ``cfg.coalition``
    and ``cfg.mission.battery_margin`` (which replaces ``env.physics.battery_margin`` when set)."""
    world = kwargs_of(cfg.env.mission)
    max_steps, stall_limit = world.pop("max_steps"), world.pop("stall_limit")
    c = cfg.coalition
    margin = cfg.mission.battery_margin
    physics = physics_config(cfg.env)
    if margin is not None:
        physics = replace(physics, battery_margin=float(margin))
    scenario = MissionScenarioConfig(n_ugvs=int(c.n_ugvs), n_uavs=int(c.n_uavs), physics=physics, **world)
    return MissionConfig(scenario=scenario, zone_radius=float(c.zone_radius),
                         coalitions_per_zone=c.coalitions_per_zone, max_steps=int(max_steps),
                         stall_limit=stall_limit).validate()


def training_layouts(env_cfg: DictConfig) -> dict:
    """Observation layouts of the training environments the models were trained in."""
    physics = physics_config(env_cfg)
    return {"ugv": UGVTask.observation_layout(UGVEnv.scenario(**kwargs_of(env_cfg.ugv), physics=physics).validate()),
            "uav": UAVTask.observation_layout(UAVEnv.scenario(**kwargs_of(env_cfg.uav), physics=physics).validate())}


def methods(cfg: DictConfig) -> list:
    """The configured methods (names of :data:`~meancrft_rl.mission.METHODS` or
    ``meancrft+<switch>+...``); ``mission.launch_reach`` sets the take-off distance of the
    MEANCRFT methods that carry their UAVs to reach."""
    out = []
    for name in cfg.mission.methods:
        m = resolve_method(name)
        if cfg.mission.launch_reach is not None and m.name.startswith("meancrft") and m.carry_to_reach:
            m = replace(m, launch_reach=float(cfg.mission.launch_reach))
        out.append(m.validate())
    return out


def _resolve_models(cfg: DictConfig) -> tuple[Optional[str], Optional[str], DictConfig]:
    """Model paths and the training env config (of ``run=`` when given)."""
    env_cfg = cfg.env
    ugv_model, uav_model = cfg.ugv_model, cfg.uav_model
    if cfg.pretrained is not None and cfg.run is not None:
        raise ValueError("pass run=<train.py run> or pretrained=<name>, not both")
    run = Path(cfg.run) if cfg.run is not None else (zoo.path(cfg.pretrained) if cfg.pretrained is not None else None)
    if run is not None:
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
    results, timings = evaluate_controllers(mission, compared, controllers, episodes=int(cfg.mission.episodes),
                                            seed=seed, layouts=layouts, progress_bar=bool(cfg.progress_bar),
                                            jobs=int(cfg.mission.jobs))
    for key, m in results.items():
        log.info("%s: %s", key, json.dumps(m))
    write_metrics(out, results)
    for sink in sinks:
        sink({f"mission/{k}/{name}": v for k, m in results.items() for name, v in flat_metrics(m).items() if v is not None}, 0)
    media = {}
    if cfg.mission.media:
        # One episode of the first method with the first controller (the learned one when given).
        media = mission_media(mission, compared[0], *next(iter(controllers.values())), layouts, out, seed)
    report = report_markdown(mission, results, media, timings, out, int(cfg.mission.episodes), int(cfg.seed))
    atomic_write_text(out / "report.md", report)
    return results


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
                             "directory>, pretrained=<name> or both ugv_model= and uav_model= (or mission.controllers=[scripted])")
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
    schema.require_launcher(sys.argv[1:])
    _hydra_main()


@hydra.main(version_base="1.3", config_path="../conf", config_name="evaluate")
def _hydra_main(cfg: DictConfig) -> None:
    run(cfg, Path(HydraConfig.get().runtime.output_dir))

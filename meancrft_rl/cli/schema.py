"""Typed schemas of the Hydra configs under ``conf/`` (a misspelt key or a wrong type fails at
start with a message naming it). The algorithm schemas are the algorithms' own config
dataclasses, so a hyperparameter is declared once."""

from __future__ import annotations

import dataclasses
import importlib.util
import sys
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING

from ..algos import MADDPG, MAPPO, algorithm_class
from ..world import PhysicsConfig, RewardConfig


def _hydra_schema(config_cls: type, name: str, target: bool = False) -> type:
    """A mutable copy of a frozen config dataclass (OmegaConf makes frozen ones read-only,
    which would refuse command-line overrides), importable as ``schema.<name>`` (so that a
    multirun's worker processes unpickle the same class); with ``target``,
    ``hydra.utils.instantiate`` builds the class from it."""
    hints = typing.get_type_hints(config_cls)
    specs = [("_target_", str, field(default=f"{config_cls.__module__}.{config_cls.__qualname__}"))] if target else []
    for f in dataclasses.fields(config_cls):
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        specs.append((f.name, hints[f.name], field(default_factory=lambda d=default: d) if isinstance(default, (list, tuple, dict))
                      else field(default=default)))
    schema = dataclasses.make_dataclass(name, specs)
    schema.__module__ = __name__
    return schema


MADDPGHyperparameters = _hydra_schema(MADDPG.Config, "MADDPGHyperparameters")
MAPPOHyperparameters = _hydra_schema(MAPPO.Config, "MAPPOHyperparameters")
RewardSchema = _hydra_schema(RewardConfig, "RewardSchema", target=True)
PhysicsSchema = _hydra_schema(PhysicsConfig, "PhysicsSchema")


# Types only: the values live in conf/env/*.yaml, the defaults in the environments' constructors;
# hydra.utils.instantiate builds the environment of a node.
@dataclass
class UGVEnvSchema:
    _target_: str = "meancrft_rl.envs.UGVEnv"
    num_envs: int = MISSING
    n_ugvs: int = MISSING
    n_targets: Any = MISSING  # int or [min, max]
    n_obstacles: Any = MISSING
    n_terrain: Any = MISSING
    zone_radius: float = MISSING
    arena_radius: Optional[float] = None  # room beyond the zone for vehicles and obstacles (null: the zone)
    max_steps: int = MISSING
    reward: RewardSchema = field(default_factory=RewardSchema)  # RewardConfig's defaults unless set


@dataclass
class UAVEnvSchema(UGVEnvSchema):
    _target_: str = "meancrft_rl.envs.UAVEnv"
    n_uavs: int = MISSING
    target_reach: Optional[float] = MISSING  # null: the battery's round trip; .inf: anywhere in the zone


@dataclass
class MissionWorldSchema:
    world_size: float = MISSING
    n_targets: Any = MISSING  # int or [min, max]
    aerial_fraction: float = MISSING
    n_clusters: Any = MISSING
    cluster_radius: float = MISSING
    obstacles_per_cluster: Any = MISSING
    terrain_per_cluster: Any = MISSING
    depot_radius: float = MISSING
    target_placement: str = "clustered"  # clustered | uniform (the paper's)
    max_steps: int = MISSING
    stall_limit: Optional[int] = 1000  # steps without a target reached or a UGV moving 2 m that end an episode (null: never)


@dataclass
class EnvSchema:
    ugv: UGVEnvSchema = MISSING
    uav: UAVEnvSchema = MISSING
    # The world's constants (PhysicsConfig), one set for both stages and the mission.
    physics: PhysicsSchema = field(default_factory=PhysicsSchema)
    eval_num_envs: int = MISSING
    mission: MissionWorldSchema = MISSING
    # A stage's training envs: env.<group> with each dict's keys changed, in turn (learn_across),
    # e.g. env.variants.ugv=[{n_ugvs:1},{n_ugvs:4}]; empty: env.<group> alone. Evaluations use env.<group>.
    variants: Dict[str, List[Dict[str, Any]]] = field(default_factory=lambda: {"ugv": [], "uav": []})
    variant_batches: int = 8  # batches in one variant before the next
    # A curriculum: a stage's first frames in its first variant alone, then the variants in turn.
    variant_lead_frames: Dict[str, int] = field(default_factory=lambda: {"ugv": 0, "uav": 0})


@dataclass
class CoalitionSchema:
    n_ugvs: int = MISSING
    n_uavs: int = MISSING
    zone_radius: float = MISSING
    coalitions_per_zone: Optional[int] = None


@dataclass
class GroupSchema:
    stages: List[str] = MISSING


@dataclass
class LoggerSchema:
    wandb: bool = False
    mode: str = "disabled"  # online | offline | disabled (wandb's)
    project: str = "meancrft_rl"
    csv: bool = True  # TorchRL's CSVLogger: <run>/csv/scalars/<name>.csv (metrics_<group>.csv is always written)
    tensorboard: bool = False  # TorchRL's TensorboardLogger: event files in <run>/tensorboard


@dataclass
class MADDPGSchema:
    name: str = "maddpg"
    preset: str = "learn"  # the preset whose hyperparameters these are (conf/algo_preset/ sets paper)
    total_timesteps: int = 1_000_000
    group_total_timesteps: Dict[str, int] = field(default_factory=dict)  # per-stage budgets, checked by stage_timesteps()
    hyperparameters: Any = field(default_factory=MADDPGHyperparameters)
    group_hyperparameters: Dict[str, Dict[str, Any]] = field(default_factory=dict)  # per-group changes, checked by group_hyperparameters()


@dataclass
class MAPPOSchema:
    name: str = "mappo"
    preset: str = "learn"  # the preset whose hyperparameters these are (conf/algo_preset/ sets paper)
    total_timesteps: int = 1_000_000
    group_total_timesteps: Dict[str, int] = field(default_factory=dict)  # per-stage budgets, checked by stage_timesteps()
    hyperparameters: Any = field(default_factory=MAPPOHyperparameters)
    group_hyperparameters: Dict[str, Dict[str, Any]] = field(default_factory=dict)  # per-group changes, checked by group_hyperparameters()


@dataclass
class MissionEvalSchema:
    """The mission evaluation of ``evaluate.py`` and of ``train.py group=all``."""

    episodes: int = 1000
    methods: List[str] = field(default_factory=lambda: ["meancrft", "meancrft_plus", "iadrl", "no_zones"])
    controllers: List[str] = field(default_factory=lambda: ["learned", "recovering", "scripted"])
    recovered_groups: List[str] = field(default_factory=lambda: ["ugv", "uav"])  # the groups ``recovering`` takes over when they stall
    launch_reach: Optional[float] = None  # take-off distance (metres) of the MEANCRFT methods that carry UAVs to reach
    battery_margin: Optional[float] = None  # metres a UAV keeps when it turns back (None: PhysicsConfig's 5 m)
    media: bool = True  # zones picture and mission GIF
    jobs: int = 1  # processes flying shares of the episodes side by side (the same metrics as one)


@dataclass
class CollectorSchema:
    workers: int = 1  # processes collecting batches, each with its own copy of env.<group> (num_envs envs)
    asynchronous: bool = False  # workers collect the next batch while the learner trains (MultiAsyncCollector)


@dataclass
class TrainSchema:
    algo: Any = MISSING
    group: GroupSchema = MISSING
    env: EnvSchema = MISSING
    coalition: CoalitionSchema = MISSING
    logger: LoggerSchema = MISSING
    mission: MissionEvalSchema = field(default_factory=MissionEvalSchema)
    seed: int = 0
    total_timesteps: Optional[int] = None
    threads: int = 1
    device: str = "cpu"  # the learner's torch device; the simulator stays numpy on the CPU
    collector: CollectorSchema = field(default_factory=CollectorSchema)
    ugv_model: Optional[str] = None
    resume: Optional[str] = None
    demo_episodes: int = 512
    eval_episodes: int = 500
    eval_freq: int = 250_000
    progress_bar: bool = True
    preset: str = "learn"  # set by the preset group (conf/preset/): learn | long | paper


@dataclass
class EvaluateSchema:
    env: EnvSchema = MISSING
    coalition: CoalitionSchema = MISSING
    logger: LoggerSchema = MISSING
    mission: MissionEvalSchema = field(default_factory=MissionEvalSchema)
    experiment: Optional[str] = None  # set by +experiment=<name> (conf/experiment/): a paper-figure sweep
    run: Optional[str] = None  # a train.py group=all run directory: its models and training config
    pretrained: Optional[str] = None  # a model shipped with the package (meancrft_rl.zoo.names()), as run=
    ugv_model: Optional[str] = None
    uav_model: Optional[str] = None
    seed: int = 0
    threads: int = 1
    progress_bar: bool = True
    preset: str = "learn"  # set by the preset group (conf/preset/): learn | long | paper


@dataclass
class RolloutSchema:
    """``rollout.py``: the scripted controller on UGVEnv and UAVEnv (their defaults)."""

    episodes: int = 500  # fresh episodes per environment
    seed: int = 0
    threads: int = 1


def stage_timesteps(cfg, group: str) -> int:
    """Env frames of ``group``'s training stage: a top-level ``total_timesteps=`` if given, else
    ``algo.group_total_timesteps[group]``, else ``algo.total_timesteps``."""
    unknown = sorted(set(cfg.algo.group_total_timesteps) - {"ugv", "uav"})
    if unknown:
        raise ValueError(f"algo.group_total_timesteps: unknown stage(s) {unknown}; the stages are ugv and uav")
    if cfg.total_timesteps is not None:
        name, value = "total_timesteps", cfg.total_timesteps
    elif group in cfg.algo.group_total_timesteps:
        name, value = f"algo.group_total_timesteps.{group}", cfg.algo.group_total_timesteps[group]
    else:
        name, value = "algo.total_timesteps", cfg.algo.total_timesteps
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{name}={value!r}: a stage trains for a positive number of env frames")
    return value


def overridden_stage_budgets(cfg, groups) -> list[str]:
    """The ``algo.group_total_timesteps`` entries of ``groups`` that a top-level
    ``total_timesteps=`` overrides (``["algo.group_total_timesteps.uav=4500000"]``), for a warning:
    ``algo.total_timesteps=`` changes the stages without a budget of their own instead."""
    if cfg.total_timesteps is None:
        return []
    budgets = cfg.algo.group_total_timesteps
    return [f"algo.group_total_timesteps.{g}={budgets[g]}" for g in groups
            if g in budgets and budgets[g] != cfg.total_timesteps]


def group_hyperparameters(algo_cfg, group: str) -> dict[str, Any]:
    """The hyperparameters of ``group``'s stage: ``hyperparameters`` updated with
    ``group_hyperparameters[group]``; a key that is not a field of the algorithm's config fails
    with a message naming it."""
    from omegaconf import OmegaConf

    config_cls = algorithm_class(algo_cfg.name).Config
    fields = {f.name for f in dataclasses.fields(config_cls)}
    changes = OmegaConf.to_container(algo_cfg.group_hyperparameters, resolve=True)
    for name, values in changes.items():
        unknown = sorted(set(values) - fields)
        if unknown:
            raise ValueError(f"algo.group_hyperparameters.{name}: unknown hyperparameter(s) {unknown} for "
                             f"{config_cls.__name__}")
    return {**OmegaConf.to_container(algo_cfg.hyperparameters, resolve=True), **changes.get(group, {})}


def physics_config(env_cfg) -> PhysicsConfig:
    """The :class:`PhysicsConfig` of ``env.physics`` (its defaults for a run saved before it existed)."""
    return PhysicsConfig(**kwargs_of(env_cfg.physics)) if "physics" in env_cfg else PhysicsConfig()


def kwargs_of(node) -> dict[str, Any]:
    """A config node as constructor keywords: resolved, with YAML lists (count ranges such as
    ``[1, 6]``) as tuples."""
    from omegaconf import OmegaConf

    return {k: tuple(v) if isinstance(v, list) else v for k, v in OmegaConf.to_container(node, resolve=True).items()
            if not k.startswith("_")}  # not instantiate's _target_


CONF = Path(__file__).resolve().parents[1] / "conf"
"""The shipped Hydra configs (``conf/`` at the repository root links here)."""


def config_groups(*excluded: str) -> str:
    """The config groups under ``conf/`` and their options, one line each, for ``--help``
    (Hydra's own listing would also show the ``*_schema`` entries)."""
    groups = sorted({f.parent for f in CONF.rglob("*.yaml") if f.parent != CONF})
    names = {d: d.relative_to(CONF).as_posix() for d in groups}
    return "\n".join(f"{names[d]}: {', '.join(sorted(f.stem for f in d.glob('*.yaml')))}" for d in groups
                     if names[d] not in excluded)


def register() -> None:
    from omegaconf import OmegaConf

    from .train import run_folder

    OmegaConf.register_new_resolver("run_folder", run_folder, replace=True)  # conf/config.yaml's hydra.run.dir
    OmegaConf.register_new_resolver("config_groups", config_groups, replace=True)  # the --help texts
    OmegaConf.register_new_resolver("equal", lambda a, b: a == b, replace=True)  # conf/config.yaml's collector
    cs = ConfigStore.instance()
    cs.store(name="train_schema", node=TrainSchema)
    cs.store(name="evaluate_schema", node=EvaluateSchema)
    cs.store(name="rollout_schema", node=RolloutSchema)
    cs.store(group="coalition", name="coalition_schema", node=CoalitionSchema)
    cs.store(group="algo", name="maddpg_schema", node=MADDPGSchema)
    cs.store(group="algo", name="mappo_schema", node=MAPPOSchema)
    cs.store(group="group", name="group_schema", node=GroupSchema)
    cs.store(group="env", name="env_schema", node=EnvSchema)
    cs.store(group="logger", name="logger_schema", node=LoggerSchema)


CLUSTER_LAUNCHERS = {"ray": "hydra_ray_launcher", "slurm": "hydra_submitit_launcher",
                     "submitit_slurm": "hydra_submitit_launcher", "submitit_local": "hydra_submitit_launcher"}
"""``hydra/launcher=`` options of the ``cluster`` extra -> the Hydra plugin each needs (joblib's is a
core dependency)."""


def require_launcher(argv: List[str]) -> None:
    """Exit with what to install when ``argv`` picks a launcher whose Hydra plugin is missing
    (Hydra itself fails deep in config composition, for ``ray`` with a RecursionError)."""
    for arg in argv:
        name = arg.split("=", 1)[1] if arg.startswith("hydra/launcher=") else None
        module = CLUSTER_LAUNCHERS.get(name)
        if module is not None and importlib.util.find_spec(f"hydra_plugins.{module}") is None:
            sys.exit(f"hydra/launcher={name} needs the {module.replace('_', '-')} plugin, which is not installed; "
                     'install the cluster extra: pip install "meancrft_rl[cluster]"')

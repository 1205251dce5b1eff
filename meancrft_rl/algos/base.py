"""The SB3-style surface shared by the algorithms: construction, ``learn``, ``predict``,
``save``/``load``, parameters and the spec signature.

An algorithm trains the agents of one *group* of a TorchRL multi-agent environment (this
library's ``"ugv"`` or ``"uav"``, or any other); the actions of other groups come from fixed policies
(``other_policies``), which act deterministically. Subclasses build the networks and the
TorchRL loss (``_build``), give the policy used for collection (``_exploration_policy``) and
the deterministic one (``deterministic_policy``), and turn a collected batch into gradient
updates (``_train``).
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path
from typing import Any, Iterator, Mapping, Optional, Union

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModuleBase, TensorDictSequential
from torchrl.collectors import Collector
from torchrl.envs.utils import ExplorationType, set_exploration_type

from ..io import PathType, atomic_path
from .callbacks import BaseCallback, CallbackList, ProgressBarCallback, as_callback
from .checkpoint import (FORMAT_VERSION, check_compatible, env_random_state, layout_blocks, layout_signature,
                         read_checkpoint, scale_difference, set_env_random_state)
from .collection import check_collection, make_collector
from .episode_stats import EpisodeStats
from .frozen import frozen
from .groups import GroupSpec, as_torchrl_env, group_names, with_group_signals
from .imitation import ImitationLoss
from .schedules import linear
from .set_networks import SetEncoder


def learner_device(device) -> torch.device:
    """``device`` as a ``torch.device`` the learner can use, or a ``ValueError`` saying why not."""
    try:
        device = torch.device(device)
    except (RuntimeError, TypeError) as error:
        raise ValueError(f"device={device!r} is not a torch device (cpu, cuda, cuda:1, mps, ...): {error}") from None
    if device.type == "cuda" and not torch.cuda.is_available():
        raise ValueError(f"device={device} asks for CUDA, which this torch build or machine does not have")
    if device.type == "mps" and not torch.backends.mps.is_available():
        raise ValueError(f"device={device} asks for Apple's MPS, which this machine does not have")
    return device


class MultiAgentAlgorithm:
    """Base class of :class:`~meancrft_rl.algos.MADDPG` and :class:`~meancrft_rl.algos.MAPPO`.

    Parameters
    ----------
    env:
        A TorchRL multi-agent environment with per-group specs (``UGVEnv``, ``UAVEnv``, ...) or a
        PettingZoo ``ParallelEnv``. ``None`` only when loading a model for ``predict``.
    group:
        The group whose agents learn; may be left out when the environment has one group.
    other_policies:
        ``{group: model or TensorDict module}`` acting for the other groups, deterministically.
    teacher:
        A model or TensorDict module acting for this group (e.g. the scripted controller,
        :class:`~meancrft_rl.policies.ScriptedPolicy`) whose deterministic actions the learner
        imitates on its own training states while ``imitation_coef > 0``; the imitation weight
        goes linearly to ``imitation_coef_end`` over ``imitation_frames`` (with 0 the policy is
        trained by the RL loss alone from then on). Only needed for training; checkpoints do
        not hold it.
    seed, device, verbose:
        Seed of torch and of the environment; torch device; 0 silent, 1 progress messages.
    collector_workers:
        Processes that collect the batches (TorchRL's :class:`~torchrl.collectors.MultiSyncCollector`),
        each stepping its own copy of ``env`` (so ``workers x num_envs`` envs in all, and
        ``frames_per_batch`` a multiple of that); 1: the environment is stepped in this process.
        Worker ``i`` draws its episodes from a seed of its own (``seed``, ``i`` and the frames
        collected before the ``learn`` call), so a resumed run collects new episodes rather than
        the exact ones of an uninterrupted run, as it does with one worker.
    async_collection:
        Collect in the background (TorchRL's :class:`~torchrl.collectors.MultiAsyncCollector` over
        ``collector_workers`` processes, one is enough): a worker collects its next batch while the
        learner trains on the last one, so collection and updates overlap on two cores. Each batch
        is one worker's (``frames_per_batch`` a multiple of ``num_envs``) and acts with the weights
        trained before the batch in between: off-policy by one batch, which MAPPO's clipped ratios
        (against the recorded log-probabilities) and MADDPG's replay take as they are. With one
        worker a run is the same for the same seed.
    **hyperparameters:
        Fields of the algorithm's ``Config`` dataclass.
    """

    Config: type = None  # set by subclasses: a dataclass with a validate() method
    registry: dict[str, type] = {}

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        MultiAgentAlgorithm.registry[cls.__name__] = cls

    def __init__(self, env, group: Optional[str] = None, *, other_policies: Optional[Mapping[str, Any]] = None,
                 teacher: Optional[Any] = None, seed: int = 0, device: Union[str, torch.device] = "cpu", verbose: int = 1,
                 collector_workers: int = 1, async_collection: bool = False, _spec: Optional[GroupSpec] = None,
                 _layout=None, **hyperparameters):
        unknown = set(hyperparameters) - {f.name for f in dataclasses.fields(self.Config)}
        if unknown:
            raise ValueError(f"unknown hyperparameter(s) {sorted(unknown)} for {type(self).__name__}; "
                             f"valid ones are {sorted(f.name for f in dataclasses.fields(self.Config))}")
        self.config = self.Config(**hyperparameters).validate()
        if not isinstance(seed, int):
            raise ValueError(f"seed must be an integer, got {seed!r}")
        self.collector_workers, self.async_collection = check_collection(collector_workers, async_collection)
        self.env = None if env is None else as_torchrl_env(env)
        group = _spec.group if _spec is not None else self._default_group(group)
        self.seed, self.device, self.verbose, self.group = seed, learner_device(device), verbose, group
        if self.env is None and _spec is None:
            raise ValueError("an environment is needed to build a new model")
        self.spec = GroupSpec.of(self.env, group) if self.env is not None else _spec
        self.observation_layout = layout_signature(self.env, group) if self.env is not None else _layout
        self.other_policies = {g: frozen(p) for g, p in (other_policies or {}).items()}
        self.teacher = None if teacher is None else frozen(teacher)
        self.imitation = None if self.teacher is None else ImitationLoss(self.teacher, group)
        if self.teacher is not None and self.key("action") not in self.teacher.out_keys:
            raise ValueError(f"the teacher must write {self.key('action')}, it writes {self.teacher.out_keys}")
        if self.env is not None:
            self._check_other_groups()
        torch.manual_seed(seed)
        if self.env is not None:
            self.env.set_seed(seed)
        self.num_timesteps = 0
        self.num_updates = 0
        self.seconds = {"collection": 0.0, "updates": 0.0}  # wall time of this process's learn() calls
        self._build()
        # This model's own torch random stream (exploration, sampling, minibatches): results do
        # not depend on what else drew from torch's global generator, and a checkpoint resumes it.
        self._rng_state = torch.get_rng_state()

    def _default_group(self, group: Optional[str]) -> str:
        """``group``, or the environment's only group when it has one."""
        if group is not None:
            return group
        groups = group_names(self.env) if self.env is not None else []
        if len(groups) != 1:
            raise ValueError(f"name the group to train: the environment's groups are {groups}")
        return groups[0]

    # ------------------------------------------------------------------ subclass hooks
    def _build(self) -> None:
        raise NotImplementedError

    def _exploration_policy(self) -> TensorDictModuleBase:
        raise NotImplementedError

    def deterministic_policy(self) -> TensorDictModuleBase:
        """A TensorDict module reading ``(group, "observation")`` and writing ``(group, "action")``."""
        raise NotImplementedError

    def _train(self, batch: TensorDictBase) -> Iterator[dict[str, float]]:
        """Gradient updates on a collected batch; yields the losses of each update."""
        raise NotImplementedError

    def _after_batch(self, batch: TensorDictBase) -> None:
        """Bookkeeping after each batch (e.g. annealing exploration noise)."""

    def _modules(self) -> dict[str, torch.nn.Module]:
        """Every network (and target network) whose state a checkpoint keeps."""
        raise NotImplementedError

    def _optimizers(self) -> dict[str, torch.optim.Optimizer]:
        raise NotImplementedError

    def release_training_memory(self) -> None:
        """Free what only training holds (MADDPG: its replay buffer). The model still predicts,
        saves and can learn again (refilling what was freed)."""

    @property
    def count_invariant(self) -> bool:
        """Whether the networks take any number of agents and entities (``network="set"``)."""
        return getattr(self.config, "network", "mlp") == "set"

    def set_env(self, env) -> None:
        """Train and act in ``env`` from now on (as SB3's ``set_env``): an env with the model's specs
        and observation layout, or, for count-invariant networks (``network="set"``), one with
        other numbers of agents and entities; e.g. to train across counts, one ``learn`` call per env."""
        env = as_torchrl_env(env)
        fixed_by = self._counts_fixed_by()
        try:
            check_compatible(f"this {type(self).__name__}", self.spec, self.observation_layout, env,
                             any_count=fixed_by is None)
        except ValueError as error:
            raise ValueError(f"{error} (set_env keeps the counts for {fixed_by})") from None
        previous = self.env
        self.env = env
        try:
            self._check_other_groups()
        except ValueError:
            self.env = previous
            raise
        if self.count_invariant:
            self.use_observation_layout(layout_signature(env, self.group))
            self.spec = GroupSpec.of(env, self.group)
        self._env_changed()

    def _counts_fixed_by(self) -> Optional[str]:
        """What makes :meth:`set_env` keep the numbers of agents and entities; ``None``: it takes any."""
        return None if self.count_invariant else "the fixed-slot networks (network='set' reads any count)"

    def _env_changed(self) -> None:
        """Hook: :meth:`set_env` gave the model another env."""

    def use_observation_layout(self, layout) -> None:
        """Count-invariant networks: read observations of ``layout`` (an ``ObservationLayout`` or
        its plain data) from now on, e.g. a mission's, with other numbers of entities than training had."""
        if not self.count_invariant:
            raise ValueError(f"this {type(self).__name__} has fixed-slot networks, which read the layout they were "
                             f"trained on only; network='set' reads any entity count")
        blocks = layout_blocks(layout) if hasattr(layout, "blocks") else [dict(b) for b in layout]
        difference = scale_difference(self.observation_layout, blocks)
        if difference:
            raise ValueError(f"this {type(self).__name__} cannot read that layout: {difference}")
        for module in self._modules().values():
            for encoder in (m for m in module.modules() if isinstance(m, SetEncoder)):
                encoder.use_layout(blocks)
        self.observation_layout = blocks
        self.spec = dataclasses.replace(self.spec, observation_dim=sum(b["slots"] * len(b["fields"]) for b in blocks))

    # -------------------------------------------------------------------------- keys
    def key(self, name: str) -> tuple[str, str]:
        return (self.group, name)

    def _check_other_groups(self) -> None:
        groups = group_names(self.env)
        for g in self.other_policies:
            if g not in groups or g == self.group:
                raise ValueError(f"other_policies has group {g!r}, which is not another group of the environment {groups}")
        missing = [g for g in groups if g != self.group and g not in self.other_policies]
        if missing:
            raise ValueError(f"the environment also has group(s) {missing}: give their actions with other_policies")

    def _collection_policy(self) -> TensorDictModuleBase:
        return TensorDictSequential(self._exploration_policy(), *self.other_policies.values())

    # -------------------------------------------------------------------------- learn
    def learn(self, total_timesteps: int, callback: Optional[Union[BaseCallback, list]] = None,
              progress_bar: bool = False) -> "MultiAgentAlgorithm":
        """Train for ``total_timesteps`` environment frames (one frame = one step of one env of
        the batch, whatever the number of agents) and return ``self``.

        Training stops early when a callback returns ``False``. Called again, it continues
        from where it stopped (counters, optimiser state and replay buffer are kept).
        """
        if self.env is None:
            raise ValueError("this model was loaded without an environment: pass env= to load() to train it")
        if not isinstance(total_timesteps, int) or total_timesteps < 1:
            raise ValueError(f"total_timesteps must be a positive integer, got {total_timesteps!r}")
        if self.teacher is None and self.imitation_weight() > 0:
            raise ValueError(f"imitation_coef={self.config.imitation_coef} needs a teacher: pass teacher= "
                             f"(e.g. ScriptedPolicy(env, {self.group!r})) or set imitation_coef=0")
        frames_per_batch = self.frames_per_batch
        if frames_per_batch % self._batch_envs():
            joined = self._batch_envs() // self.env.batch_size.numel()
            workers = f" x collector_workers={joined}" if joined > 1 else ""
            raise ValueError(f"frames_per_batch={frames_per_batch} must be a multiple of the environment's "
                             f"num_envs={self.env.batch_size.numel()}{workers} (every batch holds whole steps of all envs)")
        with torch.random.fork_rng(devices=[]):
            torch.set_rng_state(self._rng_state)
            try:
                return self._learn(total_timesteps, callback, progress_bar)
            finally:
                self._rng_state = torch.get_rng_state()

    def _learn(self, total_timesteps: int, callback, progress_bar: bool) -> "MultiAgentAlgorithm":
        frames_per_batch = self.frames_per_batch
        total = math.ceil(total_timesteps / frames_per_batch) * frames_per_batch
        callbacks = [as_callback(callback)] if callback is not None else []
        if progress_bar:
            callbacks.append(ProgressBarCallback())
        callback = CallbackList(callbacks)
        callback.init_callback(self)
        threads = torch.get_num_threads()  # TorchRL's multi-process collectors change them, and back, their own way
        collector = self._collector(frames_per_batch, total)
        self.episode_stats = EpisodeStats(self.group)
        callback.on_training_start(total_timesteps)
        start = time.perf_counter()
        try:
            self._iterate(collector, callback, start)
        except BaseException:
            # The interrupt or error that stopped training is what matters; a collector that
            # refuses to shut down mid-iteration must not replace it (Ctrl-C saves a checkpoint).
            try:
                collector.shutdown()
            except Exception:
                pass
            raise
        else:
            collector.shutdown()
        finally:
            torch.set_num_threads(threads)
            callback.on_training_end()
        return self

    def _collector(self, frames_per_batch: int, total: int):
        return make_collector(self.env, self._collection_transform(), self._collection_policy(), frames_per_batch,
                              total, self.device, self.collector_workers, [self.seed, self.num_timesteps],
                              asynchronous=self.async_collection)

    def _batch_envs(self) -> int:
        """The envs whose steps make up one batch: each worker's, or all of them joined (synchronous)."""
        return self.env.batch_size.numel() * (1 if self.async_collection else self.collector_workers)

    def _collection_transform(self):
        """The transform the collection env adds to ``self.env`` (recurrent policies), or ``None``."""
        return None

    def _iterate(self, collector: Collector, callback: BaseCallback, start: float) -> None:
        first = self.num_timesteps  # fps: the frames of this learn() call (a resumed model counts earlier ones)
        waited = time.perf_counter()
        for batch in collector:
            self.seconds["collection"] += time.perf_counter() - waited
            batch = with_group_signals(batch, self.group)
            frames = batch.numel()
            self.num_timesteps += frames
            self.last_batch_stats = self.episode_stats.update(batch)
            if callback.on_batch(batch) is False:
                # The batch is dropped untrained: it counts for nothing (frames, noise schedule).
                self.num_timesteps -= frames
                break
            self._after_batch(batch)
            stop, updating = False, time.perf_counter()
            for losses in self._train(batch):
                self.num_updates += 1
                self.last_losses = losses
                if callback.on_update(losses) is False:
                    stop = True
                    break
            self.seconds["updates"] += time.perf_counter() - updating
            if self.collector_workers > 1 and not self.async_collection:  # (async: between its batches)
                collector.update_policy_weights_()  # the workers act with the weights just trained
            self.fps = (self.num_timesteps - first) / max(time.perf_counter() - start, 1e-9)
            if stop or callback.on_iteration_end() is False:
                break
            waited = time.perf_counter()

    @property
    def frames_per_batch(self) -> int:
        return self.config.frames_per_batch

    # ---------------------------------------------------------------------- imitation
    def imitation_weight(self) -> float:
        """The weight of the imitation loss now: linear from ``imitation_coef`` to
        ``imitation_coef_end`` over the first ``imitation_frames`` collected frames, then constant."""
        c = self.config
        return linear(c.imitation_coef, c.imitation_coef_end, self.num_timesteps, c.imitation_frames)

    # ------------------------------------------------------------------------ predict
    @torch.no_grad()
    def predict(self, observation, deterministic: bool = True):
        """Actions for an observation.

        ``observation`` is the environment's output TensorDict (the actions are written under
        ``(group, "action")`` and the TensorDict is returned), or a numpy array
        ``[n_agents, obs_dim]`` / ``[batch, n_agents, obs_dim]`` (a numpy array of actions
        ``[..., n_agents, action_dim]`` is returned).
        """
        policy = self.deterministic_policy() if deterministic else self._exploration_policy()
        mode = ExplorationType.DETERMINISTIC if deterministic else ExplorationType.RANDOM
        if isinstance(observation, TensorDictBase):
            with set_exploration_type(mode):
                return policy(observation)
        obs = np.asarray(observation, dtype=np.float32)
        expected = (self.spec.n_agents, self.spec.observation_dim)
        agents_ok = self.count_invariant or (obs.ndim in (2, 3) and obs.shape[-2] == expected[0])
        if obs.ndim not in (2, 3) or obs.shape[-1] != expected[1] or not agents_ok:
            shape = f"(any n_agents, {expected[1]})" if self.count_invariant else str(expected)
            raise ValueError(f"observation must have shape {shape} or (batch, *{shape}), got {obs.shape}")
        if not np.isfinite(obs).all():
            raise ValueError("observation contains NaN or infinite values")
        single = obs.ndim == 2
        batch = torch.as_tensor(obs[None] if single else obs, device=self.device)
        td = TensorDict({self.group: TensorDict({"observation": batch}, batch_size=batch.shape[:2])},
                        batch_size=batch.shape[:1], device=self.device)
        with set_exploration_type(mode):
            action = policy(td).get(self.key("action")).cpu().numpy()
        return action[0] if single else action

    # --------------------------------------------------------------------- save / load
    def get_parameters(self) -> dict[str, dict[str, torch.Tensor]]:
        """State dicts of every network, target network and optimizer, by name."""
        params = {f"module/{k}": m.state_dict() for k, m in self._modules().items()}
        params.update({f"optimizer/{k}": o.state_dict() for k, o in self._optimizers().items()})
        return params

    def set_parameters(self, parameters: Mapping[str, Mapping[str, Any]], exact_match: bool = True) -> None:
        """Load state dicts given by :meth:`get_parameters`; names, shapes and finiteness are checked."""
        expected = set(self.get_parameters())
        if not isinstance(parameters, Mapping) or not parameters:
            raise ValueError("the parameters are empty")
        if exact_match and set(parameters) != expected:
            raise ValueError(f"parameters do not match this model: missing {sorted(expected - set(parameters))}, "
                             f"unexpected {sorted(set(parameters) - expected)}")
        modules, optimizers = self._modules(), self._optimizers()
        for name, state in parameters.items():
            kind, key = name.split("/", 1)
            if kind == "module":
                bad = [k for k, v in state.items() if torch.is_tensor(v) and v.is_floating_point() and not torch.isfinite(v).all()]
                if bad:
                    raise ValueError(f"parameters {name}: non-finite values in {bad}")
            try:
                (modules if kind == "module" else optimizers)[key].load_state_dict(state)
            except (RuntimeError, KeyError, ValueError) as error:  # shapes or entries that do not fit
                raise ValueError(f"parameters {name} do not fit this model: {error}") from error

    def save(self, path: PathType) -> Path:
        """Write one file (atomically; ``torch.load(weights_only=True)`` reads it) with the
        hyperparameters, the spec signature and observation layout, every network, target
        network and optimizer state, the counters, this model's torch random state and the
        training environment's random state. MADDPG's replay buffer is saved beside it with
        :meth:`~meancrft_rl.algos.MADDPG.save_replay_buffer`."""
        payload = {
            "format_version": FORMAT_VERSION,
            "algorithm": type(self).__name__,
            "config": dataclasses.asdict(self.config),
            "group": self.group,
            "spec": dataclasses.asdict(self.spec),
            "observation_layout": self.observation_layout,
            "seed": self.seed,
            "num_timesteps": self.num_timesteps,
            "num_updates": self.num_updates,
            "parameters": self.get_parameters(),
            "torch_rng_state": self._rng_state.clone(),
            "env_random_state": env_random_state(self.env),
            "extra": self._extra_state(),
        }
        path = Path(path)
        with atomic_path(path, suffix=path.suffix) as tmp:
            torch.save(payload, tmp)
        return path

    def _extra_state(self) -> dict[str, Any]:
        return {}

    def _load_extra_state(self, state: dict[str, Any]) -> None:
        pass

    @classmethod
    def load(cls, path: PathType, env=None, *, other_policies: Optional[Mapping[str, Any]] = None,
             teacher: Optional[Any] = None, device: Union[str, torch.device] = "cpu", verbose: int = 1,
             collector_workers: int = 1, async_collection: bool = False) -> "MultiAgentAlgorithm":
        """Restore a model saved with :meth:`save`. With ``env``, check that its specs and
        observation layout match, and restore the environment's random state, so that training
        continues exactly as a further :meth:`learn` call of the saved model would have."""
        payload = read_checkpoint(path, device)
        if payload["algorithm"] != cls.__name__:
            raise ValueError(f"{path} holds a {payload['algorithm']} model; load it with {payload['algorithm']}.load")
        spec = GroupSpec(**payload["spec"])
        # A count-invariant model loads into an env with other counts: its networks and spec follow the env.
        any_count = payload["config"].get("network") == "set" and env is not None
        if env is not None:
            env = as_torchrl_env(env)
            check_compatible(f"the checkpoint {path}", spec, payload["observation_layout"], env, any_count=any_count)
        model = cls(env, spec.group, other_policies=other_policies, teacher=teacher, seed=payload["seed"], device=device,
                    verbose=verbose, collector_workers=collector_workers, async_collection=async_collection,
                    _spec=None if any_count else spec,
                    _layout=payload["observation_layout"], **payload["config"])
        if not any_count:
            model.observation_layout = payload["observation_layout"]
        model.set_parameters(payload["parameters"])
        model.num_timesteps, model.num_updates = payload["num_timesteps"], payload["num_updates"]
        model._rng_state = payload["torch_rng_state"].cpu()
        model._load_extra_state(payload["extra"])
        if model.env is not None and payload["env_random_state"] is not None:
            set_env_random_state(model.env, payload["env_random_state"])
        return model


def algorithm_class(name: str) -> type:
    """The algorithm class registered under ``name``, case-insensitively (``"mappo"`` -> ``MAPPO``):
    every subclass of :class:`MultiAgentAlgorithm` registers itself."""
    by_name = {key.lower(): cls for key, cls in MultiAgentAlgorithm.registry.items()}
    if not isinstance(name, str) or name.lower() not in by_name:
        raise ValueError(f"unknown algorithm {name!r}; choose one of {sorted(by_name)}")
    return by_name[name.lower()]


def load_model(path: PathType, env=None, **kwargs) -> MultiAgentAlgorithm:
    """Load a checkpoint with the algorithm class that saved it (``MADDPG``, ``MAPPO``, ...)."""
    name = read_checkpoint(path)["algorithm"]
    try:
        cls = algorithm_class(name)
    except ValueError as error:
        raise ValueError(f"{path} holds an unknown algorithm: {error}") from None
    return cls.load(path, env=env, **kwargs)

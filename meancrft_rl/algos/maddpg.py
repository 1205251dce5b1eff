"""MADDPG (paper Algorithm 3) on TorchRL: deterministic per-agent actors, a centralised critic
that gives every agent its own ``Q_i``, ``DDPGLoss`` with target actor and critic, a replay
buffer, soft target updates.

Wiring (TorchRL 0.14)
---------------------
- Actor: ``MultiAgentMLP(obs_dim [+ n_agents], action_dim, n_agents, centralized=False,
  share_params=share_actor_params)`` writing ``(group, "param")``, then ``TanhModule`` scaling
  to the action bounds and writing ``(group, "action")``. With ``share_actor_params`` one network
  serves every agent and (``actor_agent_id``) a one-hot agent index is appended to its input.
- Critic (``critic="multi_head"``): :class:`CentralisedCritic`: every agent's observation and
  action, flattened over the agents, through one MLP trunk with ``n_agents`` outputs:
  ``Q_i(x, a_1..a_N)`` written to ``(group, "state_action_value")`` ``[..., n_agents, 1]``.
  TorchRL's centralised ``MultiAgentMLP`` would give every agent the same value although
  rewards are individual. ``critic="agent_centric"`` (the default): :class:`AgentCentricCritic`,
  one network shared by the agents that reads agent i's own observation and action first and the
  others' after them, so that every agent's experience teaches the same "my action here" weights.
  ``critic="per_agent"`` (the paper's, :meth:`MADDPGConfig.paper`): :class:`PerAgentCritic`, a
  network per agent (``MultiAgentMLP(share_params=False)``), network i reading every agent's
  observation and action and giving ``Q_i``.
- ``DDPGLoss(actor, critic, delay_actor=True, delay_value=True)`` with the group's
  ``state_action_value``, ``reward``, ``done``, ``terminated`` keys, a ``TD0`` value estimator
  (``y = r_i + gamma * (1 - terminated) * Q'_i(x', mu'(o'))``, bootstrapping through truncation),
  ``SoftUpdate(tau)`` after every gradient step. ``loss_actor + loss_value`` is back-propagated
  once, then both optimizers step (the actor loss uses detached critic parameters).
- ``actor_param_penalty`` adds ``coef * mean(param ** 2)`` of the actor's pre-tanh output to the
  loss, as the MADDPG reference code (Lowe et al.) does with 1e-3, so that the actor does not
  drift deep into the flat part of the tanh, where the critic's gradient barely reaches it.
- ``policy_gradient="own"`` (paper eq. 3): agent i's actor follows ``grad_{a_i} Q_i`` only (the
  critic sees the other agents' actions detached, one critic pass per agent in the actor loss);
  ``"all"`` follows ``grad_{a_i} sum_j Q_j`` (one pass; what the plain DDPGLoss gives).
- Exploration: ``AdditiveGaussianModule`` (``noise="gaussian"``) or
  ``OrnsteinUhlenbeckProcessModule`` (``noise="ou"``; the environment is wrapped with
  ``InitTracker`` so the process restarts with each episode). The noise scale is annealed
  linearly from ``sigma_init`` to ``sigma_end`` over ``annealing_frames`` collected frames; for
  OU, ``sigma`` is the stationary standard deviation of the (unit-normalised) process.
- Warm-up: batches collected while fewer than ``warmup_frames`` frames were collected before
  them use actions uniform in the action bounds (``warmup_actions="random"``) or the noisy
  policy's (``"policy"``); gradient updates start after the batch that brings the count to
  ``warmup_frames`` (and once the buffer holds ``batch_size`` transitions).
- Replay: :class:`~meancrft_rl.algos.replay.CompactReplayBuffer`, which stores each observation
  once (the next observation of step t is the observation of step t + 1) in TorchRL's
  ``LazyTensorStorage`` (``storage="memory"``) or ``LazyMemmapStorage`` (``"memmap"``, files in
  ``memmap_dir`` or a temporary folder), and samples uniformly as a ``RandomSampler`` does: the
  same transitions as a plain ``TensorDictReplayBuffer``, in about half the memory.
  ``replay_observation_dtype="float16"`` halves the observations again (error <= 5e-4 on the
  unit-scaled observations). :meth:`MADDPG.transition_nbytes` gives the bytes per transition.
  With the set networks (``network="set"``) a model trained across agent counts (``set_env``,
  ``learn_across``) keeps one such buffer per layout it collected in (the group's specs and the
  envs per batch), each of up to ``buffer_size`` transitions, and trains on the current one's.

Checkpoints (:meth:`save`) hold the actor, critic, both target networks, both optimizers and
the noise annealing state. The replay buffer is not in them: save it with
:meth:`MADDPG.save_replay_buffer` and restore it with :meth:`MADDPG.load_replay_buffer` (both
together make a resumed run continue exactly; ``docs/algorithms.md``).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import tempfile
from pathlib import Path
from typing import Any, Iterator, Optional

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictModuleBase, TensorDictSequential
from torch import nn
from torchrl.data import Bounded, Composite, LazyMemmapStorage, Unbounded
from torchrl.envs import Compose, InitTracker, TensorDictPrimer, TransformedEnv
from torchrl.envs.utils import ExplorationType, exploration_type
from torchrl.modules import AdditiveGaussianModule, OrnsteinUhlenbeckProcessModule, TanhModule
from torchrl.objectives import DDPGLoss, SoftUpdate, ValueEstimators

from ..io import PathType
from ..validation import check_bool, check_choice, check_layers, check_number, check_optional
from .base import MultiAgentAlgorithm
from .groups import GroupSpec
from .maddpg_networks import CRITICS, Actor, AgentCentricCritic, CentralisedCritic, PerAgentCritic
from .set_networks import SetPolicy, SetQCritic
from .replay import CompactReplayBuffer, read_buffer_file, write_buffer_file
from .schedules import linear

__all__ = ["MADDPG", "MADDPGConfig", "CentralisedCritic", "AgentCentricCritic", "PerAgentCritic"]

_ACTIVATIONS = {"relu": nn.ReLU, "tanh": nn.Tanh, "elu": nn.ELU}
_OU_IS_INIT = "is_init"
_OBSERVATION_DTYPES = {"float32": torch.float32, "float16": torch.float16}


@dataclasses.dataclass(frozen=True)
class MADDPGConfig:
    """MADDPG hyperparameters. The defaults are settings that learn the library's tasks
    (``docs/benchmarks.md``); :meth:`paper` gives the paper's values (Table "Training parameters":
    lr 0.01 for actor and critic, gamma 0.99, tau 0.01, batch 1024, buffer 10^6, hidden 64-64,
    a critic per agent), which do not learn them.

    Learning: ``actor_lr``, ``critic_lr`` (the paper's 0.01 saturates the tanh actor here),
    ``gamma``, ``tau`` (soft target update per gradient step), ``batch_size``, ``buffer_size``,
    ``hidden`` (actor and critic), ``activation``, ``max_grad_norm`` (``None``: no clipping),
    ``actor_param_penalty`` (weight of the mean squared pre-tanh actor output in the loss; 0.001
    as the MADDPG reference code, 0 in the paper).
    Cadence: ``frames_per_batch`` env frames per collected batch, then ``gradient_steps``
    updates; none before ``warmup_frames`` frames (and before the buffer holds ``batch_size``).
    Exploration: ``noise`` ("gaussian" | "ou"), ``sigma_init`` -> ``sigma_end`` over
    ``annealing_frames``, ``ou_theta``; ``warmup_actions`` ("random" | "policy").
    Networks: ``share_actor_params``, ``actor_agent_id``, ``critic`` ("agent_centric": one network
    shared by the agents, own observation and action first | "per_agent": a network per agent,
    the paper's | "multi_head": one trunk, one output per agent), ``policy_gradient`` ("own" | "all");
    ``network`` ("mlp": fixed-slot MLPs | "set": deep sets for any number of agents and entities,
    :mod:`~meancrft_rl.algos.set_networks`, with one shared actor and the agent-centric
    :class:`~meancrft_rl.algos.set_networks.SetQCritic`), ``entity_width`` (its per-entity MLP),
    ``entity_context`` (that MLP also reads the agent's fixed features).
    Replay: ``storage`` ("memory" | "memmap"), ``memmap_dir``, ``replay_observation_dtype``
    ("float32" | "float16": how observations are stored; they are sampled as float32).
    Imitation: ``imitation_coef`` weighs the squared distance between the actor's action and a
    teacher's (``MADDPG(..., teacher=...)``) on replayed observations, added to the actor loss and
    annealed linearly to ``imitation_coef_end`` over ``imitation_frames`` collected frames; 0:
    plain MADDPG.
    """

    actor_lr: float = 0.001
    critic_lr: float = 0.001
    gamma: float = 0.99
    tau: float = 0.01
    batch_size: int = 1024
    buffer_size: int = 1_000_000
    hidden: tuple[int, ...] = (128, 128)
    activation: str = "relu"
    max_grad_norm: Optional[float] = None
    actor_param_penalty: float = 0.001
    frames_per_batch: int = 1024
    gradient_steps: int = 8
    warmup_frames: int = 10_000
    warmup_actions: str = "random"
    noise: str = "gaussian"
    sigma_init: float = 0.5
    sigma_end: float = 0.05
    annealing_frames: int = 1_000_000
    ou_theta: float = 0.15
    share_actor_params: bool = False
    actor_agent_id: bool = True
    critic: str = "agent_centric"
    network: str = "mlp"
    entity_width: int = 32
    entity_context: bool = False
    policy_gradient: str = "own"
    storage: str = "memory"
    memmap_dir: Optional[str] = None
    replay_observation_dtype: str = "float32"
    imitation_coef: float = 0.0
    imitation_coef_end: float = 0.0
    imitation_frames: int = 1_000_000

    def __post_init__(self):
        if not isinstance(self.hidden, (tuple, str)) and hasattr(self.hidden, "__iter__"):  # list, ListConfig
            object.__setattr__(self, "hidden", tuple(self.hidden))

    @classmethod
    def paper(cls, **changes) -> "MADDPGConfig":
        """The paper's hyperparameters (``python train.py algo=maddpg preset=paper``): actor and
        critic lr 0.01, gamma 0.99, tau 0.01, batch 1024, buffer 10^6, hidden 64-64, one critic
        per agent (``critic="per_agent"``); the fields the paper does not give keep their defaults,
        among them the pre-tanh penalty of the reference MADDPG code (without it lr 0.01 drives the
        actions to the tanh bounds, where the actor's gradient is zero: ``docs/paper.md``).
        ``changes`` are applied on top."""
        paper = dict(actor_lr=0.01, critic_lr=0.01, gamma=0.99, tau=0.01, batch_size=1024, buffer_size=1_000_000,
                     hidden=(64, 64), critic="per_agent")
        return cls(**{**paper, **changes})

    def validate(self) -> "MADDPGConfig":
        def field(name: str) -> str:
            return f"MADDPG {name}"

        for name in ("actor_lr", "critic_lr"):
            check_number(field(name), getattr(self, name), positive=True)
        for name in ("gamma", "tau"):
            check_number(field(name), getattr(self, name), positive=True, maximum=1)
        for name in ("batch_size", "buffer_size", "frames_per_batch", "gradient_steps", "annealing_frames",
                     "imitation_frames"):
            check_number(field(name), getattr(self, name), integer=True, positive=True)
        if self.batch_size > self.buffer_size:
            raise ValueError(f"MADDPG batch_size={self.batch_size} is larger than buffer_size={self.buffer_size}")
        check_number(field("warmup_frames"), self.warmup_frames, integer=True, minimum=0)
        check_layers(field("hidden"), self.hidden)
        check_choice(field("activation"), self.activation, sorted(_ACTIVATIONS))
        check_optional(field("max_grad_norm"), self.max_grad_norm, positive=True)
        for name in ("actor_param_penalty", "imitation_coef", "sigma_init"):
            check_number(field(name), getattr(self, name), minimum=0)
        check_number(field("imitation_coef_end"), self.imitation_coef_end, minimum=0, maximum=self.imitation_coef)
        check_number(field("sigma_end"), self.sigma_end, minimum=0, maximum=self.sigma_init)
        check_number(field("ou_theta"), self.ou_theta, positive=True, below=1)  # mean reversion per step
        check_choice(field("warmup_actions"), self.warmup_actions, ("random", "policy"))
        check_choice(field("noise"), self.noise, ("gaussian", "ou"))
        for name in ("share_actor_params", "actor_agent_id", "entity_context"):
            check_bool(field(name), getattr(self, name))
        check_choice(field("critic"), self.critic, sorted(CRITICS))
        check_choice(field("network"), self.network, ("mlp", "set"))
        check_number(field("entity_width"), self.entity_width, integer=True, positive=True)
        if self.network == "set" and (not self.share_actor_params or self.actor_agent_id or self.critic != "agent_centric"):
            raise ValueError("MADDPG network='set' acts for any number of agents: one shared actor without agent ids "
                             "and the agent-centric critic (share_actor_params=True, actor_agent_id=False, "
                             "critic='agent_centric')")
        if self.entity_context and self.network != "set":
            raise ValueError("MADDPG entity_context=True is a setting of the set network: use network='set'")
        check_choice(field("policy_gradient"), self.policy_gradient, ("own", "all"))  # own: paper eq. 3
        check_choice(field("storage"), self.storage, ("memory", "memmap"))
        if self.memmap_dir is not None and not isinstance(self.memmap_dir, str):
            raise ValueError(f"MADDPG memmap_dir must be a path string or None, got {self.memmap_dir!r}")
        check_choice(field("replay_observation_dtype"), self.replay_observation_dtype, sorted(_OBSERVATION_DTYPES))
        return self


class _WarmupActions(TensorDictModuleBase):
    """Uniform random actions in ``[low, high]`` while ``active`` (only when exploring, i.e. under
    the collector's RANDOM exploration type). ``active`` is a buffer, so that the policy's copies
    in a collector's worker processes follow it with the weights."""

    def __init__(self, action_key, observation_key, low, high):
        super().__init__()
        self.in_keys, self.out_keys = [observation_key], [action_key]
        self.action_key, self.observation_key = action_key, observation_key
        self.register_buffer("low", torch.as_tensor(low, dtype=torch.float32))
        self.register_buffer("high", torch.as_tensor(high, dtype=torch.float32))
        self.register_buffer("active", torch.tensor(False))

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        if self.active and exploration_type() in (ExplorationType.RANDOM, None):
            action = tensordict.get(self.action_key)
            tensordict.set(self.action_key, self.low + (self.high - self.low) * torch.rand_like(action))
        return tensordict


class MADDPG(MultiAgentAlgorithm):
    """Multi-agent DDPG (paper Algorithm 3) for one group of a TorchRL multi-agent environment.

    >>> env = UGVEnv(num_envs=256, n_ugvs=3)
    >>> model = MADDPG(env, group="ugv", seed=0).learn(200_000)
    >>> action = model.predict(observation)        # [n_agents, obs_dim] -> [n_agents, 2]

    Hyperparameters are the fields of :class:`MADDPGConfig` (see the module docstring for the
    TorchRL wiring). ``learn`` collects ``frames_per_batch`` frames with the noisy policy, stores
    them, then runs ``gradient_steps`` updates of ``batch_size`` transitions each.
    """

    Config = MADDPGConfig

    # ------------------------------------------------------------------------- build
    def _build(self) -> None:
        c, s = self.config, self.spec
        n, obs_dim, act_dim = s.n_agents, s.observation_dim, s.action_dim
        activation = _ACTIVATIONS[c.activation]
        obs_key, act_key = self.key("observation"), self.key("action")
        if c.network == "set":
            actor = SetPolicy(self.observation_layout, act_dim, c.hidden, activation, c.entity_width, c.entity_context)
            critic = SetQCritic(self.observation_layout, act_dim, c.hidden, activation, c.entity_width,
                                own_action_grad=c.policy_gradient == "own", entity_context=c.entity_context)
        else:
            actor = Actor(n, obs_dim, act_dim, c.hidden, activation, c.share_actor_params, c.actor_agent_id)
            critic = CRITICS[c.critic](n, obs_dim, act_dim, c.hidden, activation, own_action_grad=c.policy_gradient == "own")
        self.actor = TensorDictSequential(
            TensorDictModule(actor, in_keys=[obs_key], out_keys=[self.key("param")]),
            TanhModule(in_keys=[self.key("param")], out_keys=[act_key], low=s.action_low, high=s.action_high),
        ).to(self.device)
        self.critic = TensorDictModule(critic, in_keys=[obs_key, act_key],
                                       out_keys=[self.key("state_action_value")]).to(self.device)

        self.noise = self._make_noise()
        if c.noise == "ou" and self.env is not None:
            self.env = self._ou_env(self.env)
        self._warmup = _WarmupActions(act_key, obs_key, self.spec.action_low, self.spec.action_high).to(self.device)
        self.noise_frames = 0
        self._set_noise_scale()

        self.loss = DDPGLoss(actor_network=self.actor, value_network=self.critic, delay_actor=True, delay_value=True)
        self.loss.set_keys(state_action_value=self.key("state_action_value"), reward=self.key("reward"),
                           done=self.key("done"), terminated=self.key("terminated"), priority=self.key("td_error"))
        self.loss.make_value_estimator(ValueEstimators.TD0, gamma=c.gamma)
        self.target_updater = SoftUpdate(self.loss, tau=c.tau)
        self.actor_optimizer = torch.optim.Adam(self.actor.parameters(), lr=c.actor_lr)
        self.critic_optimizer = torch.optim.Adam(self.critic.parameters(), lr=c.critic_lr)
        self._replay_buffers: dict[tuple[GroupSpec, int], CompactReplayBuffer] = {}  # (spec, num_envs) -> buffer

    @property
    def replay_buffer(self) -> CompactReplayBuffer:
        """The replay buffer of the current env's layout (made at first use): the transitions the
        updates sample. Set networks trained across counts keep one per layout."""
        key = (self.spec, self._num_envs())
        if key not in self._replay_buffers:
            self._replay_buffers[key] = self._make_replay_buffer(key[1], len(self._replay_buffers))
        return self._replay_buffers[key]

    def _make_noise(self) -> TensorDictModuleBase:
        """TorchRL's exploration noise for the spec's agent count (its action spec has their shape)."""
        c, s = self.config, self.spec
        action_spec = Composite({self.group: Composite(
            action=Bounded(s.action_low, s.action_high, shape=(s.n_agents, s.action_dim), device=self.device),
            shape=(s.n_agents,))})
        if c.noise == "gaussian":
            return AdditiveGaussianModule(spec=action_spec, sigma_init=float(c.sigma_init),
                                          sigma_end=float(c.sigma_end), annealing_num_steps=c.annealing_frames,
                                          action_key=self.key("action"), device=self.device)
        theta = c.ou_theta  # dt = 1; sigma_ou normalises the stationary std to 1, eps scales it
        return OrnsteinUhlenbeckProcessModule(
            spec=action_spec, eps_init=float(c.sigma_init), eps_end=float(c.sigma_end),
            annealing_num_steps=c.annealing_frames, theta=theta, mu=0.0, sigma=math.sqrt(1 - (1 - theta) ** 2), dt=1.0,
            action_key=self.key("action"), is_init_key=_OU_IS_INIT, device=self.device)

    def _env_changed(self) -> None:
        if self.count_invariant:  # the noise for the new agent count, at the annealed scale
            self.noise = self._make_noise()
            self._set_noise_scale()
        if self.config.noise == "ou" and not _declares_ou_state(self.env):  # e.g. set_env(model.env)
            self.env = self._ou_env(self.env)

    def _ou_env(self, env):
        """The env with an ``is_init`` flag (restarts the OU process per episode) and the OU state
        (``_ou_prev_noise``, ``_ou_steps``) declared as env state, so the collector carries it
        from step to step (it drops undeclared root entries)."""
        n, a = self.spec.n_agents, self.spec.action_dim
        primer = TensorDictPrimer(  # unbatched shapes: the primer prepends the env's batch size
            {self.noise.ou.noise_key: Unbounded(shape=(n, a), device=self.device),
             self.noise.ou.steps_key: Unbounded(shape=(n,), dtype=torch.int64, device=self.device)},
            expand_specs=True, reset_key="_reset")
        return TransformedEnv(env, Compose(InitTracker(init_key=_OU_IS_INIT), primer))

    def _make_replay_buffer(self, num_envs: int, index: int) -> CompactReplayBuffer:
        """A fresh buffer for batches of ``num_envs`` envs, the model's ``index``-th layout."""
        c = self.config
        return CompactReplayBuffer(c.buffer_size, c.batch_size, self.group, num_envs=num_envs,
                                   observation_dtype=_OBSERVATION_DTYPES[c.replay_observation_dtype],
                                   device=self.device, spare_cells=self._spare_cells(c.buffer_size, num_envs),
                                   storage=self._memmap_storage(index) if c.storage == "memmap" else None)

    def _memmap_storage(self, index: int):
        """The storage maker of the ``index``-th layout's memory-mapped buffer."""
        c = self.config
        if c.memmap_dir is None and getattr(self, "_memmap_tmp", None) is None:
            self._memmap_tmp = tempfile.TemporaryDirectory(prefix="maddpg_replay_")
        scratch = Path(c.memmap_dir if c.memmap_dir is not None else self._memmap_tmp.name)
        if index:  # the first layout's files where they always were, the others' beside them
            scratch = scratch / f"layout_{index}"
        folders = itertools.cycle(("transitions", "observations"))  # its two storages, in the order it makes them

        def storage(size):
            return LazyMemmapStorage(size, scratch_dir=scratch / next(folders), device=self.device)

        return storage

    def _num_envs(self) -> int:
        return self._batch_envs() if self.env is not None else 1

    def _spare_cells(self, capacity: int, num_envs: int) -> int:
        # Room for one terminal observation per 8 transitions (episodes of 8+ steps on average) and
        # for the cells a batch shares with the one before: then no transition loses its cells.
        return capacity // 8 + self.config.frames_per_batch + num_envs

    # ------------------------------------------------------------------- policies
    def deterministic_policy(self) -> TensorDictModuleBase:
        return self.actor

    def _exploration_policy(self) -> TensorDictModuleBase:
        """Actor + noise (+ uniform random actions during the warm-up, also for
        ``predict(deterministic=False)``)."""
        self._set_warmup()
        return TensorDictSequential(self.actor, self.noise, self._warmup)

    def _set_warmup(self) -> None:
        """Random actions while fewer than ``warmup_frames`` frames were collected."""
        c = self.config
        self._warmup.active.fill_(c.warmup_actions == "random" and self.num_timesteps < c.warmup_frames)

    # ----------------------------------------------------------------------- noise
    @property
    def sigma(self) -> float:
        """The current exploration noise scale (Gaussian std, or OU stationary std)."""
        return float(self.noise.sigma if self.config.noise == "gaussian" else self.noise.eps)

    def _set_noise_scale(self) -> None:
        c = self.config
        value = max(c.sigma_end, linear(c.sigma_init, c.sigma_end, self.noise_frames, c.annealing_frames))
        (self.noise.sigma if c.noise == "gaussian" else self.noise.eps).data.fill_(value)

    def _after_batch(self, batch: TensorDictBase) -> None:
        self.noise_frames += batch.numel()
        self._set_warmup()
        self._set_noise_scale()

    # -------------------------------------------------------------------- training
    def _transitions(self, batch: TensorDictBase) -> TensorDictBase:
        """What the loss needs from a collected batch (``[envs, T]``)."""
        g = self.group
        return batch.select(self.key("observation"), self.key("action"), ("next", g, "observation"),
                            ("next", g, "reward"), ("next", g, "done"), ("next", g, "terminated"))

    def _train(self, batch: TensorDictBase) -> Iterator[dict[str, float]]:
        c = self.config
        buffer = self.replay_buffer  # the current layout's
        buffer.extend(self._transitions(batch))
        if self.num_timesteps < c.warmup_frames or len(buffer) < c.batch_size:
            return
        for _ in range(c.gradient_steps):
            yield self._update(buffer.sample())

    def _losses(self, sample: TensorDictBase) -> dict[str, torch.Tensor]:
        """``DDPGLoss``'s actor and value losses (and the pre-tanh penalty) on one sample."""
        out = self.loss(sample)
        losses = {"loss_actor": out["loss_actor"], "loss_value": out["loss_value"],
                  "pred_value": out["pred_value"].mean(), "target_value": out["target_value"].mean()}
        penalty, imitating = self.config.actor_param_penalty, self.imitation_weight() > 0
        if penalty or imitating:
            acted = self.actor(sample.select(self.key("observation")))
        if penalty:
            losses["loss_actor_param_penalty"] = penalty * acted[self.key("param")].pow(2).mean()
        if imitating:
            losses.update(self.imitation(acted, self.imitation_weight()))
        return losses

    def _update(self, sample: TensorDictBase) -> dict[str, float]:
        losses = self._losses(sample)
        loss = sum(v for k, v in losses.items() if k.startswith("loss_"))
        self.actor_optimizer.zero_grad(set_to_none=True)
        self.critic_optimizer.zero_grad(set_to_none=True)
        loss.backward()
        if self.config.max_grad_norm is not None:
            nn.utils.clip_grad_norm_(self.actor.parameters(), self.config.max_grad_norm)
            nn.utils.clip_grad_norm_(self.critic.parameters(), self.config.max_grad_norm)
        self.critic_optimizer.step()
        self.actor_optimizer.step()
        self.target_updater.step()
        return {k: v.item() for k, v in losses.items()}

    # ------------------------------------------------------------------ save / load
    def _modules(self) -> dict[str, nn.Module]:
        return {"actor": self.actor, "critic": self.critic,
                "target_actor": self.loss.target_actor_network_params,
                "target_critic": self.loss.target_value_network_params}

    def _optimizers(self) -> dict[str, torch.optim.Optimizer]:
        return {"actor": self.actor_optimizer, "critic": self.critic_optimizer}

    def _extra_state(self) -> dict[str, Any]:
        return {"noise_frames": self.noise_frames, "sigma": self.sigma}

    def _load_extra_state(self, state: dict[str, Any]) -> None:
        self.noise_frames = int(state.get("noise_frames", 0))
        self._set_noise_scale()

    # --------------------------------------------------------------- replay buffer
    def transition_nbytes(self) -> int:
        """Bytes one stored transition takes in a full buffer (all agents of one env frame): its
        share of the observation store, the float32 action and reward, bool done and terminated,
        and two int64 cell numbers."""
        return math.ceil(self.replay_buffer_nbytes() / self.config.buffer_size)

    def replay_buffer_nbytes(self, transitions: Optional[int] = None) -> int:
        """Bytes of a full buffer of ``buffer_size`` transitions (or ``transitions``), as allocated."""
        s, rb = self.spec, self.replay_buffer
        capacity = self.config.buffer_size if transitions is None else transitions
        return rb.bytes_for(capacity, s.n_agents, s.observation_dim, s.action_dim, num_envs=rb.num_envs,
                            observation_dtype=rb.observation_dtype,
                            spare_cells=self._spare_cells(capacity, rb.num_envs))

    def release_training_memory(self) -> None:
        for buffer in self._replay_buffers.values():
            buffer.empty()

    def save_replay_buffer(self, path: PathType) -> Path:
        """Write the content of the replay buffers (one per layout trained in) to one file
        (atomically; ``torch.load(weights_only=True)`` reads it)."""
        buffers = [{"spec": dataclasses.asdict(spec), "state": buffer.state_dict()}
                   for (spec, _), buffer in self._replay_buffers.items()]
        return write_buffer_file(path, self.group, self.num_timesteps, buffers)

    def load_replay_buffer(self, path: PathType) -> None:
        """Replace the replay buffers with those written by :meth:`save_replay_buffer`."""
        mine = dataclasses.asdict(self.spec)
        loaded = {}
        for entry in read_buffer_file(path, self.device):
            if entry["spec"] != mine and not (self.count_invariant and entry["spec"]["group"] == mine["group"]):
                raise ValueError(f"the replay buffer {path} was recorded with other specs ({entry['spec']}) "
                                 f"than this model's ({mine})")
            capacity = entry["state"].get("capacity")
            if capacity != self.config.buffer_size:
                raise ValueError(f"the replay buffer {path} was recorded with buffer_size={capacity}, this model has "
                                 f"buffer_size={self.config.buffer_size}")
            key = (GroupSpec(**entry["spec"]), entry["state"]["num_envs"])
            loaded[key] = self._make_replay_buffer(key[1], len(loaded))
            loaded[key].load_state_dict(entry["state"])
        self._replay_buffers = loaded


def _declares_ou_state(env) -> bool:
    """Whether ``env`` is already wrapped by :meth:`MADDPG._ou_env`."""
    transforms = getattr(getattr(env, "transform", None), "transforms", [])
    return any(isinstance(t, InitTracker) and t.init_key == _OU_IS_INIT for t in transforms)

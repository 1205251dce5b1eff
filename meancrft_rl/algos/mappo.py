"""MAPPO (paper Algorithm 4): a shared stochastic policy with a centralised value function,
trained with TorchRL's :class:`~torchrl.objectives.multiagent.MAPPOLoss` (clipped PPO,
multi-agent GAE, value normalisation).

Networks (built from the group's :class:`~meancrft_rl.algos.base.GroupSpec` only, so a model
loads without an environment):

- actor: ``MultiAgentMLP(obs_dim -> 2 * act_dim, centralized=False, share_params=...)`` +
  ``NormalParamExtractor`` -> ``ProbabilisticActor(TanhNormal)`` writing ``(group, "action")``
  and ``(group, "action_log_prob")``; orthogonal init, final layer gain 0.01 (paper).
- critic: ``MultiAgentMLP(n_agents * obs_dim -> 1, centralized=True, share_params=True)``
  (``critic="shared"``, one value for the team, as in MAPPO) or one trunk over all observations
  with one output per agent (``critic="per_agent"``, for individual rewards such as
  penalties). With value normalisation the network predicts *normalised* values and a
  de-normalising step writes ``(group, "state_value")`` in real scale (for GAE); the loss
  regresses in normalised space (``PopArtValueNorm``, as the reference MAPPO's ValueNorm).

One batch of ``frames_per_batch`` env frames gives one GAE pass (no gradient), then
``epochs`` passes of shuffled minibatches of ``minibatch_size`` env frames (all agents of a
frame together) over the flattened batch; Adam over actor and critic, gradient norm clipped.

With ``recurrent=True`` both networks are GRUs (:mod:`~meancrft_rl.algos.recurrent`): the
collection env gets TorchRL's ``InitTracker`` and a ``TensorDictPrimer`` for the hidden states,
GAE runs over the unrolled critic, and minibatches are whole sequences of
``sequence_length`` steps that start from the hidden states seen during collection.
"""

from __future__ import annotations

import dataclasses
from typing import Iterator, Optional, Tuple

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictSequential
from torch import nn
from torchrl.modules import (MultiAgentMLP, PopArtValueNorm, ProbabilisticActor, RunningValueNorm, TanhNormal,
                             set_recurrent_mode)
from torchrl.modules.distributions import NormalParamExtractor
from torchrl.objectives import ValueEstimators
from torchrl.objectives.multiagent import MAPPOLoss

from ..validation import check_bool, check_choice, check_layers, check_number, check_optional
from .base import MultiAgentAlgorithm
from .recurrent import recurrent_actor, recurrent_critic, recurrent_env_transform
from .schedules import linear
from .set_networks import SetCritic, SetPolicy

__all__ = ["MAPPO", "MAPPOConfig"]

_ACTIVATIONS = {"tanh": nn.Tanh, "relu": nn.ReLU}
_VALUE_NORMS = ("popart", "running", "none")
_CRITICS = ("shared", "per_agent")
_NETWORKS = ("mlp", "set")
_CRITIC_LOSSES = ("l1", "l2", "smooth_l1")


@dataclasses.dataclass(frozen=True)
class MAPPOConfig:
    """Hyperparameters of :class:`MAPPO`. The defaults are settings that learn the library's
    tasks (``docs/benchmarks.md``); :meth:`paper` gives the paper's values (Table "Training
    parameters" and Algorithm 4's GRU policy), which learn slower here.

    ``frames_per_batch`` and ``minibatch_size`` count *environment frames* (one step of one env
    of the batch, all its agents together), like ``learn``'s ``total_timesteps``. With a
    batched env the collector rounds ``frames_per_batch`` up to a multiple of ``num_envs``
    (8192 = 256 envs x 32 steps).

    ``lr`` 0.001 (the paper's 7e-4 learned slower) and ``epochs`` 4 (the paper's 10 cost 2.5x the
    time per frame for no gain here) are the two defaults that differ from the paper's table.
    """

    lr: float = 0.001
    lr_end: Optional[float] = None
    """The learning rate after ``lr_frames`` collected frames, reached linearly from ``lr`` (CleanRL's
    and rl-zoo's annealing); ``None``: ``lr`` throughout."""
    lr_frames: int = 3_000_000
    """Collected frames over which the learning rate goes from ``lr`` to ``lr_end``."""
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_epsilon: float = 0.2
    epochs: int = 4
    frames_per_batch: int = 8192
    minibatch_size: int = 2048
    max_grad_norm: float = 10.0
    entropy_coeff: float = 0.01
    critic_coeff: float = 1.0
    loss_critic_type: str = "l2"
    clip_value: bool = False
    """Clip the value loss around the old prediction (radius ``clip_epsilon``, in normalised space)."""
    normalize_advantage: bool = True
    """Per minibatch, over frames but not across agents (``normalize_advantage_exclude_dims=(-2,)``)."""
    value_norm: str = "popart"
    """``"popart"`` (EMA stats, the reference MAPPO's ValueNorm), ``"running"`` (exact running stats) or ``"none"``."""
    hidden: Tuple[int, ...] = (64, 64)
    activation: str = "tanh"
    policy_final_gain: float = 0.01
    """Gain of the orthogonal init of the policy's last layer (paper: 0.01)."""
    share_params: bool = True
    """One policy for every agent of the group (the paper's parameter sharing)."""
    critic: str = "shared"
    """``"shared"``: TorchRL's centralised MultiAgentMLP, one value for all agents; ``"per_agent"``:
    one trunk over all observations with one value output per agent."""
    network: str = "mlp"
    """``"mlp"``: fixed-slot MLPs over the observation vector; ``"set"``: deep-set networks
    (:mod:`~meancrft_rl.algos.set_networks`) invariant to the order and number of entities and of
    agents, so one model acts for any vehicle and target count (``MAPPO.load(path, env)`` into an
    env with other counts). Needs ``share_params`` and an env that describes its observation layout."""
    entity_width: int = 32
    """``network="set"``: width of the two-layer MLP every entity goes through before pooling."""
    entity_context: bool = False
    """``network="set"``: that MLP also reads the agent's fixed features (own position, velocity,
    assigned target, status), so that it encodes each entity relative to them."""
    recurrent: bool = False
    """GRU policy and critic (the paper's pseudo-code): ``hidden[:-1]`` MLP layers, then TorchRL's
    ``GRUModule`` of ``hidden[-1]`` units. Needs ``share_params``."""
    sequence_length: int = 16
    """Recurrent only: steps per training sequence; must divide the steps per env in a batch
    (``frames_per_batch / num_envs``)."""
    imitation_coef: float = 0.0
    """Weight of the squared distance between the policy's deterministic action and a teacher's
    (``MAPPO(..., teacher=...)``), added to the loss; 0: plain MAPPO. Not with ``recurrent``."""
    imitation_coef_end: float = 0.0
    """The weight after ``imitation_frames`` (0: the RL loss alone from then on)."""
    imitation_frames: int = 2_000_000
    """Collected frames over which the weight goes linearly from ``imitation_coef`` to ``imitation_coef_end``."""

    def __post_init__(self):
        if not isinstance(self.hidden, (tuple, str)) and hasattr(self.hidden, "__iter__"):  # list, ListConfig
            object.__setattr__(self, "hidden", tuple(self.hidden))

    @classmethod
    def paper(cls, **changes) -> "MAPPOConfig":
        """The paper's hyperparameters (``python train.py algo=mappo preset=paper``): lr 7e-4,
        gamma 0.99, GAE lambda 0.95, 10 epochs, gradient clip norm 10, tanh, final-layer gain
        0.01, and Algorithm 4's recurrent policy and critic: two fully connected layers of 64,
        then one GRU layer of 64 (``hidden=(64, 64, 64)``, ``recurrent=True``) trained on
        chunks of 10 steps (``sequence_length``). The paper's rollout of 25 steps and single
        minibatch become ``frames_per_batch`` 7680 (256 envs x 30 steps, a multiple of the
        10-step chunks) in one minibatch (``minibatch_size`` 7680). The fields the paper does not
        give keep their defaults; ``changes`` are applied on top."""
        paper = dict(lr=7e-4, gamma=0.99, gae_lambda=0.95, epochs=10, max_grad_norm=10.0, activation="tanh",
                     policy_final_gain=0.01, hidden=(64, 64, 64), recurrent=True, sequence_length=10,
                     frames_per_batch=7680, minibatch_size=7680)
        return cls(**{**paper, **changes})

    def validate(self) -> "MAPPOConfig":
        def field(name: str) -> str:
            return f"MAPPO {name}"

        for name in ("lr", "clip_epsilon", "max_grad_norm", "critic_coeff", "policy_final_gain"):
            check_number(field(name), getattr(self, name), positive=True)
        for name in ("gamma", "gae_lambda"):
            check_number(field(name), getattr(self, name), positive=True, maximum=1)
        check_number(field("entropy_coeff"), self.entropy_coeff, minimum=0)
        check_optional(field("lr_end"), self.lr_end, minimum=0, maximum=self.lr)
        check_number(field("imitation_coef"), self.imitation_coef, minimum=0)
        check_number(field("imitation_coef_end"), self.imitation_coef_end, minimum=0, maximum=self.imitation_coef)
        for name in ("lr_frames", "imitation_frames", "epochs", "frames_per_batch", "minibatch_size", "sequence_length", "entity_width"):
            check_number(field(name), getattr(self, name), integer=True, positive=True)
        if self.minibatch_size > self.frames_per_batch:
            raise ValueError(f"MAPPO minibatch_size ({self.minibatch_size}) must not exceed frames_per_batch "
                             f"({self.frames_per_batch})")
        for name in ("clip_value", "normalize_advantage", "share_params", "recurrent", "entity_context"):
            check_bool(field(name), getattr(self, name))
        check_choice(field("loss_critic_type"), self.loss_critic_type, _CRITIC_LOSSES)
        check_choice(field("value_norm"), self.value_norm, _VALUE_NORMS)
        check_choice(field("activation"), self.activation, tuple(_ACTIVATIONS))
        check_choice(field("critic"), self.critic, _CRITICS)
        check_choice(field("network"), self.network, _NETWORKS)
        if self.network == "set" and (self.recurrent or not self.share_params):
            raise ValueError("MAPPO network='set' is one feed-forward policy for every agent: use recurrent=False "
                             "and share_params=True")
        if self.entity_context and self.network != "set":
            raise ValueError("MAPPO entity_context=True is a setting of the set network: use network='set'")
        check_layers(field("hidden"), self.hidden)
        if self.recurrent and self.imitation_coef > 0:
            raise ValueError("MAPPO imitation_coef > 0 is for feed-forward policies: use recurrent=False")
        if self.recurrent and not self.share_params:
            raise ValueError("recurrent MAPPO shares one GRU policy among the agents: use share_params=True")
        if self.recurrent and self.minibatch_size < self.sequence_length:
            raise ValueError(f"MAPPO minibatch_size ({self.minibatch_size}) must hold at least one sequence of "
                             f"sequence_length ({self.sequence_length}) frames")
        return self


class _Denormalize(nn.Module):
    """Critic output in normalised space -> real-scale value, with the loss's value normaliser.

    The normaliser is held outside the module tree (its state belongs to the loss), so the
    critic's parameters, which the loss makes functional, do not include its statistics.
    """

    def __init__(self, value_norm):
        super().__init__()
        self._norm = (value_norm,)

    def forward(self, value: torch.Tensor) -> torch.Tensor:
        return self._norm[0].denormalize(value)


class _PerAgentCritic(nn.Module):
    """One MLP over every agent's observation with one value output per agent."""

    def __init__(self, n_agents: int, obs_dim: int, hidden: tuple, activation: type):
        super().__init__()
        layers, width = [], n_agents * obs_dim
        for h in hidden:
            layers += [nn.Linear(width, h), activation()]
            width = h
        layers.append(nn.Linear(width, n_agents))
        self.net = nn.Sequential(*layers)

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        return self.net(observation.flatten(-2, -1)).unsqueeze(-1)


class _TanhAction(nn.Module):
    """The deterministic action of a TanhNormal(loc, scale, low, high): its squashed loc."""

    def __init__(self, low: float, high: float):
        super().__init__()
        self.low, self.high = float(low), float(high)

    def forward(self, loc: torch.Tensor) -> torch.Tensor:
        return self.low + (self.high - self.low) * (torch.tanh(loc) + 1.0) / 2.0


def _orthogonal_init(module: nn.Module, hidden_gain: float, final_gain: float) -> None:
    """Orthogonal weights, zero biases; ``final_gain`` on the last linear layer. Works on a
    ``MultiAgentMLP`` (its parameters live in a TensorDict, possibly stacked over agents)."""
    if isinstance(module, MultiAgentMLP):
        weights = [(k, v) for k, v in module.params.items(True, True) if k[-1] == "weight"]
        biases = [v for k, v in module.params.items(True, True) if k[-1] == "bias"]
        tensors = [v for _, v in sorted(weights, key=lambda kv: int(kv[0][-2]))]
    else:
        linears = [m for m in module.modules() if isinstance(m, nn.Linear)]
        tensors, biases = [m.weight for m in linears], [m.bias for m in linears]
    with torch.no_grad():
        for i, w in enumerate(tensors):
            gain = final_gain if i == len(tensors) - 1 else hidden_gain
            for matrix in w.data.reshape(-1, *w.shape[-2:]):  # one per agent when not shared
                nn.init.orthogonal_(matrix, gain=gain)
        for b in biases:
            b.data.zero_()


class MAPPO(MultiAgentAlgorithm):
    """Multi-Agent PPO with a centralised critic (paper Algorithm 4; GRU networks with ``recurrent=True``).

    Example::

        from meancrft_rl.envs import UGVEnv
        model = MAPPO(UGVEnv(num_envs=256, n_ugvs=2), group="ugv", seed=0, lr=1e-3)
        model.learn(400_000)
        actions = model.predict(observation)  # [n_agents, obs_dim] -> [n_agents, 2]

    Hyperparameters: the fields of :class:`MAPPOConfig`. ``learn`` yields, per gradient update,
    the losses to callbacks (``loss_objective``, ``loss_critic``, ``loss_entropy``, ``entropy``,
    ``loss_imitation`` while a teacher is imitated, ``loss`` (their sum), ``grad_norm``, ``clip_fraction``, ``kl_approx``, ``max_ratio``, ``mean_ratio``).
    """

    Config = MAPPOConfig

    # ---------------------------------------------------------------------- networks
    def _build(self) -> None:
        cfg, spec = self.config, self.spec
        activation = _ACTIVATIONS[cfg.activation]
        hidden_gain = nn.init.calculate_gain(cfg.activation)
        n, obs_dim, act_dim = spec.n_agents, spec.observation_dim, spec.action_dim
        mlp_kwargs = dict(depth=len(cfg.hidden), num_cells=list(cfg.hidden), activation_class=activation,
                          device=self.device)

        if cfg.recurrent:
            self.actor_module = recurrent_actor(self.group, n, obs_dim, act_dim, cfg.hidden, activation).to(self.device)
            _orthogonal_init(self.actor_module, hidden_gain, cfg.policy_final_gain)
        else:
            if cfg.network == "set":
                policy_net = SetPolicy(self.observation_layout, 2 * act_dim, cfg.hidden, activation, cfg.entity_width,
                                       cfg.entity_context).to(self.device)
            else:
                policy_net = MultiAgentMLP(n_agent_inputs=obs_dim, n_agent_outputs=2 * act_dim, n_agents=n,
                                           centralized=False, share_params=cfg.share_params, **mlp_kwargs)
            _orthogonal_init(policy_net, hidden_gain, cfg.policy_final_gain)
            self.actor_module = TensorDictModule(nn.Sequential(policy_net, NormalParamExtractor()),
                                                 in_keys=[self.key("observation")],
                                                 out_keys=[self.key("loc"), self.key("scale")])
        self.actor = ProbabilisticActor(
            self.actor_module, in_keys=[self.key("loc"), self.key("scale")], out_keys=[self.key("action")],
            distribution_class=TanhNormal,
            distribution_kwargs={"low": spec.action_low, "high": spec.action_high},
            return_log_prob=True, log_prob_key=self.key("action_log_prob"))
        self._deterministic = TensorDictSequential(
            self.actor_module,
            TensorDictModule(_TanhAction(spec.action_low, spec.action_high), in_keys=[self.key("loc")],
                             out_keys=[self.key("action")]))

        self.value_norm = {"popart": PopArtValueNorm, "running": RunningValueNorm}.get(cfg.value_norm)
        value_key = self.key("state_value" if self.value_norm is None else "state_value_normalized")
        if cfg.recurrent:
            critic_net = recurrent_critic(self.group, n, obs_dim, cfg.hidden, activation, cfg.critic == "per_agent",
                                          value_key).to(self.device)
        elif cfg.network == "set":
            critic_net = SetCritic(self.observation_layout, cfg.hidden, activation, cfg.entity_width,
                                   cfg.critic == "per_agent", cfg.entity_context).to(self.device)
        elif cfg.critic == "shared":
            critic_net = MultiAgentMLP(n_agent_inputs=obs_dim, n_agent_outputs=1, n_agents=n, centralized=True,
                                       share_params=True, **mlp_kwargs)
        else:
            critic_net = _PerAgentCritic(n, obs_dim, cfg.hidden, activation).to(self.device)
        _orthogonal_init(critic_net, hidden_gain, 1.0)
        self.critic_net = critic_net
        critic = critic_net if cfg.recurrent else TensorDictModule(critic_net, in_keys=[self.key("observation")],
                                                                   out_keys=[value_key])
        if self.value_norm is not None:
            self.value_norm = self.value_norm(shape=1, device=self.device)
            self.critic = TensorDictSequential(
                critic, TensorDictModule(_Denormalize(self.value_norm), in_keys=[value_key],
                                         out_keys=[self.key("state_value")]))
        else:
            self.critic = critic

        self.loss = MAPPOLoss(
            self.actor, self.critic, value_norm=self.value_norm, clip_epsilon=cfg.clip_epsilon,
            entropy_coeff=cfg.entropy_coeff, critic_coeff=cfg.critic_coeff, loss_critic_type=cfg.loss_critic_type,
            normalize_advantage=cfg.normalize_advantage, normalize_advantage_exclude_dims=(-2,),
            clip_value=cfg.clip_value)
        self.loss.set_keys(**self._loss_keys())
        # GAE values the root and "next" steps in one torch.vmap call by default, which the
        # data-dependent shapes of GRUModule's split at episode starts and of the set network's
        # packed entities do not support.
        self.loss.make_value_estimator(ValueEstimators.MAGAE, gamma=cfg.gamma, lmbda=cfg.gae_lambda,
                                       deactivate_vmap=cfg.recurrent or cfg.network == "set")
        self._params = list(self.loss.parameters())
        self.optimizer = torch.optim.Adam(self._params, lr=cfg.lr)

    def _loss_keys(self) -> dict:
        """Every loss key under the group (batches carry the group's reward and done entries:
        :func:`~meancrft_rl.algos.groups.with_group_signals`)."""
        names = {"action": "action", "sample_log_prob": "action_log_prob", "value": "state_value",
                 "advantage": "advantage", "value_target": "value_target", "reward": "reward", "done": "done",
                 "terminated": "terminated"}
        return {key: self.key(name) for key, name in names.items()}

    # ----------------------------------------------------------------------- policies
    def _exploration_policy(self):
        return self.actor

    def _collection_policy(self):
        if not self.config.recurrent:
            return super()._collection_policy()
        # The critic steps along with the actor so that its hidden state is collected too.
        return TensorDictSequential(self.actor, self.critic, *self.other_policies.values())

    def _collection_transform(self):
        return self.env_transform() if self.config.recurrent else None

    def env_transform(self):
        """Recurrent models: the TorchRL transform an environment needs for rollouts with this
        policy (``TransformedEnv(env, model.env_transform())``); ``collect_episodes`` and
        :func:`~meancrft_rl.algos.evaluate_policy` work without it."""
        if not self.config.recurrent:
            raise ValueError("env_transform is for recurrent models (recurrent=True)")
        return recurrent_env_transform(self.actor_module, self.critic_net)

    def predict(self, observation, deterministic: bool = True):
        if self.config.recurrent and not isinstance(observation, TensorDictBase):
            raise ValueError("a recurrent MAPPO carries a hidden state from step to step: call predict with the "
                             "environment's TensorDicts (the hidden state travels in them), not with arrays")
        return super().predict(observation, deterministic)

    predict.__doc__ = MultiAgentAlgorithm.predict.__doc__

    def deterministic_policy(self):
        return self._deterministic

    # ----------------------------------------------------------------------- training
    def _after_batch(self, batch: TensorDictBase) -> None:
        for group in self.optimizer.param_groups:  # the schedule's rate for this batch's updates
            group["lr"] = self.learning_rate()

    def _train(self, batch: TensorDictBase) -> Iterator[dict[str, float]]:
        cfg, loss = self.config, self.loss
        keep = (*loss.in_keys, self.key("advantage"), self.key("value_target"), self.key("state_value"))
        batch = self._advantages(batch)
        data = batch.select(*keep, strict=False)
        if cfg.recurrent:
            steps = batch.shape[-1]
            data = data.reshape(data.shape[0], steps // cfg.sequence_length, cfg.sequence_length).flatten(0, 1)
            size = max(cfg.minibatch_size // cfg.sequence_length, 1)  # sequences per minibatch
        else:
            data = data.reshape(-1)
            size = cfg.minibatch_size
        n = data.shape[0]
        size = min(size, n)
        count = n // size  # full minibatches only: a tiny last one would make noisy advantage stats
        for _ in range(cfg.epochs):
            order = torch.randperm(n, device=data.device)
            for i in range(count):
                sub = data[order[i * size:(i + 1) * size]]
                with set_recurrent_mode(cfg.recurrent):
                    out = loss(sub)
                total = out["loss_objective"] + out["loss_critic"] + out["loss_entropy"]
                if self.imitation_weight():
                    # The deterministic policy (squashed mean action), here with its gradient.
                    acted = self._deterministic(sub.select(self.key("observation")))
                    out.update(self.imitation(acted, self.imitation_weight()))
                    total = total + out["loss_imitation"]
                self.optimizer.zero_grad(set_to_none=True)
                total.backward()
                grad_norm = torch.nn.utils.clip_grad_norm_(self._params, cfg.max_grad_norm)
                self.optimizer.step()
                losses = {k: float(v.detach()) for k, v in out.items() if v.numel() == 1}
                losses["loss"] = float(total.detach())
                losses["grad_norm"] = float(grad_norm)
                losses["learning_rate"] = self.optimizer.param_groups[0]["lr"]
                yield losses

    def learning_rate(self) -> float:
        """The learning rate of the next update: linear from ``lr`` to ``lr_end`` over the first
        ``lr_frames`` collected frames, then constant (``lr`` when ``lr_end`` is ``None``)."""
        c = self.config
        return c.lr if c.lr_end is None else linear(c.lr, c.lr_end, self.num_timesteps, c.lr_frames)

    @torch.no_grad()
    def _advantages(self, batch: TensorDictBase) -> TensorDictBase:
        """The batch with the group's real-scale ``state_value``, ``advantage`` and ``value_target``
        from TorchRL's multi-agent GAE; recurrent models: reshaped to ``[envs, T]``."""
        cfg, loss = self.config, self.loss
        if cfg.recurrent:
            steps = batch.shape[-1]
            if steps % cfg.sequence_length:
                raise ValueError(f"recurrent MAPPO: sequence_length={cfg.sequence_length} must divide the "
                                 f"{steps} steps per env of each batch (frames_per_batch / num_envs)")
            # [envs, T], also for an unbatched env; without the values the critic wrote while
            # stepping along (for its hidden state): GAE computes them with the "next" ones.
            batch = batch.reshape(-1, steps).exclude(loss.tensor_keys.value)
        # Recurrent: the critic unrolls each env's T steps, and the "next" steps from the hidden
        # state after each step (TorchRL's GAE for RNN critics: exact where an episode ended).
        with set_recurrent_mode(cfg.recurrent):
            loss.value_estimator(batch, params=loss.critic_network_params,
                                 target_params=loss.target_critic_network_params)
        return batch

    # -------------------------------------------------------------------- checkpoints
    def _modules(self) -> dict[str, nn.Module]:
        modules = {"actor": self.actor_module, "critic": self.critic_net}
        if self.value_norm is not None:
            modules["value_norm"] = self.value_norm
        return modules

    def _optimizers(self) -> dict[str, torch.optim.Optimizer]:
        return {"optimizer": self.optimizer}

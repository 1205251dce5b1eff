"""What an algorithm needs to know of an environment's agent group, for any TorchRL
multi-agent environment: the group names, the spec signature a model depends on, and the
conversion of a PettingZoo ``ParallelEnv`` into a TorchRL one (one unbatched copy: for training
speed batch many copies with :func:`meancrft_rl.envs.third_party.pettingzoo_env`)."""

from __future__ import annotations

import dataclasses

from tensordict import TensorDictBase
from torchrl.envs import EnvBase
from torchrl.envs.batched_envs import BatchedEnvBase

from ..evaluation import group_names

__all__ = ["GroupSpec", "as_torchrl_env", "group_names", "with_group_signals"]


@dataclasses.dataclass(frozen=True)
class GroupSpec:
    """What a trained model depends on in its environment."""

    group: str
    n_agents: int
    observation_dim: int
    action_dim: int
    action_low: float
    action_high: float

    @classmethod
    def of(cls, env: EnvBase, group: str) -> "GroupSpec":
        groups = group_names(env)
        if group not in groups:
            raise ValueError(f"unknown group {group!r}; the environment's groups are {groups}")
        obs = env.full_observation_spec[group, "observation"]
        act = env.full_action_spec[group, "action"]
        if obs.ndim < 2 or act.ndim < 2:
            raise ValueError(f"group {group!r} needs observations and actions shaped [..., n_agents, dim]")
        low, high = getattr(act.space, "low", None), getattr(act.space, "high", None)
        if low is None or high is None:
            raise ValueError(f"group {group!r}: the algorithms need a bounded continuous action spec, got {type(act).__name__}")
        return cls(group, int(obs.shape[-2]), int(obs.shape[-1]), int(act.shape[-1]),
                   float(low.min()), float(high.max()))

    def differences(self, other: "GroupSpec") -> list[str]:
        return [f"{f.name}: model has {getattr(self, f.name)!r}, environment has {getattr(other, f.name)!r}"
                for f in dataclasses.fields(self) if getattr(self, f.name) != getattr(other, f.name)]


def as_torchrl_env(env) -> EnvBase:
    """Our envs and any TorchRL env pass through; a PettingZoo ``ParallelEnv`` is wrapped with
    TorchRL's ``PettingZooWrapper`` (agents grouped by name prefix, ``ugv_0`` -> ``"ugv"``): one
    unbatched copy, slow to train on (~2 ms of wrapper per step); batch copies with
    :func:`meancrft_rl.envs.third_party.pettingzoo_env` instead."""
    if isinstance(env, BatchedEnvBase) and env.is_closed:
        # TorchRL's SerialEnv/ParallelEnv start their copies lazily; until then any attribute they
        # do not have (``base_env``, ``group_map``) recurses without end in TorchRL 0.14.
        env.start()
    if isinstance(env, EnvBase):
        return env
    from pettingzoo.utils.env import ParallelEnv

    if isinstance(env, ParallelEnv):
        from torchrl.envs.libs.pettingzoo import PettingZooWrapper

        return PettingZooWrapper(env, use_mask=False, categorical_actions=False)
    raise TypeError(f"expected a TorchRL EnvBase or a pettingzoo ParallelEnv, got {type(env).__name__}")


_SIGNAL_SOURCES = (("reward", ("reward",)), ("done", ("done",)), ("terminated", ("terminated", "done")))


def with_group_signals(batch: TensorDictBase, group: str) -> TensorDictBase:
    """Give a collected batch ``("next", group, "reward" | "done" | "terminated")`` shaped
    ``[..., n_agents, 1]`` (in place; returned), expanding the root entries where the
    environment has only team-shared ones, as BenchMARL's ``process_batch`` does: the losses
    then read the group's keys alone."""
    nxt = batch.get("next")
    shape = batch.get((group, "action")).shape[:-1] + (1,)
    for name, sources in _SIGNAL_SOURCES:
        if (group, name) in nxt.keys(True):
            continue
        source = next((nxt.get(k) for k in sources if k in nxt.keys()), None)
        if source is None:
            raise ValueError(f"the environment gives no ('{group}', '{name}') nor a root '{name}' entry")
        nxt.set((group, name), source.unsqueeze(-2).expand(shape) if source.shape != shape else source)
    return batch

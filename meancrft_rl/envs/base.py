"""The TorchRL boundary: an ``EnvBase`` over a numpy :class:`~meancrft_rl.world.Task`.

Specs are nested per group (SPEC section 4): ``(group, "observation")`` ``[B, n, obs_dim]``,
``(group, "action")`` bounded in ``[-1, 1]``, ``(group, "reward" | "done" | "terminated" |
"truncated")`` ``[B, n, 1]``, root ``done``/``terminated``/``truncated`` ``[B, 1]`` and the
per-episode ``info`` entries (:data:`~meancrft_rl.world.INFO_KEYS` plus positions, battery
and status), so an evaluator needs no private attribute.
"""

from __future__ import annotations

from typing import Optional

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from ..world import INFO_KEYS, Task

_INFO_DTYPES = {"success": torch.bool}


def _spec_like(value: torch.Tensor):
    if value.dtype == torch.bool:
        return Categorical(2, shape=value.shape, dtype=torch.bool)
    return Unbounded(shape=value.shape, dtype=value.dtype)


class MultiGroupEnv(EnvBase):
    """TorchRL environment over a batched numpy task; one entry per agent group.

    Subclasses build the task; everything else (specs, reset masks, conversion) lives here.
    """

    batch_locked = True

    def __init__(self, task: Task, device: str = "cpu"):
        self.task = task
        super().__init__(batch_size=torch.Size([task.num_envs]), device=device)
        self._make_specs()

    def __reduce__(self):
        # Pickled as its numpy task (a collector's worker process gets a copy this way); the
        # TorchRL state an env gathers once stepped (weak references, caches) is rebuilt.
        return _rebuild, (type(self), self.task, str(self.device))

    # ------------------------------------------------------------------------- specs
    @property
    def groups(self) -> tuple[str, ...]:
        return self.task.groups

    @property
    def group_map(self) -> dict[str, list[str]]:
        """Agent names per group, as TorchRL's multi-agent wrappers expose them."""
        return {g: [f"{g}_{i}" for i in range(self.task.n_agents(g))] for g in self.groups}

    def observation_layout(self, group: str):
        """Which columns of ``(group, "observation")`` hold what (see ``docs/environments.md``)."""
        return self.task.layouts[group]

    def _make_specs(self) -> None:
        B = self.task.num_envs
        obs, act, rew, done = {}, {}, {}, {}
        for g in self.groups:
            n = self.task.n_agents(g)
            obs[g] = Composite(observation=Unbounded(shape=(B, n, self.task.layouts[g].dim), dtype=torch.float32), shape=(B, n))
            act[g] = Composite(action=Bounded(low=-1.0, high=1.0, shape=(B, n, 2), dtype=torch.float32), shape=(B, n))
            rew[g] = Composite(reward=Unbounded(shape=(B, n, 1), dtype=torch.float32), shape=(B, n))
            done[g] = Composite(
                {k: Categorical(2, shape=(B, n, 1), dtype=torch.bool) for k in ("done", "terminated", "truncated")}, shape=(B, n))
        info = self._numpy_info_to_torch(self.task.info())
        obs["info"] = Composite({k: _spec_like(v) for k, v in info.items()}, shape=(B,))
        self.full_observation_spec = Composite(obs, shape=(B,))
        self.full_action_spec = Composite(act, shape=(B,))
        self.full_reward_spec = Composite(rew, shape=(B,))
        self.full_done_spec = Composite(
            {**{k: Categorical(2, shape=(B, 1), dtype=torch.bool) for k in ("done", "terminated", "truncated")}, **done},
            shape=(B,))

    # ------------------------------------------------------------------------ convert
    @staticmethod
    def _numpy_info_to_torch(info: dict[str, np.ndarray]) -> dict[str, torch.Tensor]:
        out = {}
        for k, v in info.items():
            t = torch.from_numpy(np.ascontiguousarray(v))
            if k in INFO_KEYS:
                t = t.to(_INFO_DTYPES.get(k, torch.int64)).unsqueeze(-1)
            out[k] = t
        return out

    def _output(self, observation: dict, terminated: np.ndarray, truncated: np.ndarray, info: dict,
                reward: Optional[dict] = None) -> TensorDict:
        B = self.task.num_envs
        term = torch.from_numpy(terminated).unsqueeze(-1)
        trunc = torch.from_numpy(truncated).unsqueeze(-1)
        done = term | trunc
        data = {"done": done, "terminated": term, "truncated": trunc,
                "info": TensorDict(self._numpy_info_to_torch(info), batch_size=(B,))}
        for g in self.groups:
            n = self.task.n_agents(g)
            entry = {
                "observation": torch.from_numpy(observation[g]),
                "done": done.unsqueeze(1).expand(B, n, 1),
                "terminated": term.unsqueeze(1).expand(B, n, 1),
                "truncated": trunc.unsqueeze(1).expand(B, n, 1),
            }
            if reward is not None:
                entry["reward"] = torch.from_numpy(reward[g]).unsqueeze(-1)
            data[g] = TensorDict(entry, batch_size=(B, n))
        return TensorDict(data, batch_size=(B,), device=self.device)

    # -------------------------------------------------------------------- EnvBase API
    def _reset(self, tensordict: Optional[TensorDictBase] = None, **kwargs) -> TensorDict:
        rows = None
        if tensordict is not None:
            masks = [tensordict.get(key, None) for key in self.reset_keys]
            masks = [m.reshape(self.task.num_envs, -1).any(-1) for m in masks if m is not None]
            if masks:
                rows = torch.stack(masks).any(0).cpu().numpy()
        observation = self.task.reset(rows)
        none = np.zeros(self.task.num_envs, dtype=bool)
        return self._output(observation, none, none, self.task.info())

    def _step(self, tensordict: TensorDictBase) -> TensorDict:
        # EnvBase.step checks only the batch size; a missing action would be None here and an
        # action of a group this env does not have would be dropped without a word.
        for key in tensordict.keys():
            if key not in self.groups and _has_action(tensordict.get(key)):
                raise ValueError(f"{(key, 'action')!r}: this env has no group {key!r}; its groups are {list(self.groups)}")
        actions = {}
        for g in self.groups:
            action = tensordict.get((g, "action"), None)
            if action is None:
                raise ValueError(f"step() needs the action {(g, 'action')!r}, one per agent of group {g!r}")
            actions[g] = action.detach().cpu().numpy()
        result = self.task.step(actions)
        return self._output(result.observation, result.terminated, result.truncated, result.info, result.reward)

    def _set_seed(self, seed: Optional[int]) -> None:
        # TorchRL's set_seed() defaults to None (and batched envs pass it on): seed 0, reproducible.
        self.task.seed(0 if seed is None else seed)

    def random_state(self) -> dict:
        """The scenario generator's state, as plain data. Checkpoints save it and restore it
        with :meth:`set_random_state`, so a resumed training run draws the same episodes."""
        return self.task.world.rng.bit_generator.state

    def set_random_state(self, state: dict) -> None:
        self.task.world.rng.bit_generator.state = state


def _rebuild(cls: type, task: Task, device: str) -> MultiGroupEnv:
    env = cls.__new__(cls)
    MultiGroupEnv.__init__(env, task, device)
    return env


def _has_action(entry) -> bool:
    return isinstance(entry, TensorDictBase) and "action" in entry.keys()

"""Other people's environments: many copies of a PettingZoo ``ParallelEnv`` as one batched
TorchRL environment, which the algorithms train on like this library's own envs.

TorchRL's ``PettingZooWrapper`` steps one unbatched copy and spends about 2 ms of Python per
step building tensors agent by agent; its ``SerialEnv``/``ParallelEnv`` batch such wrappers but
keep that cost per copy. :class:`PettingZooBatchEnv` steps ``num_envs`` copies with one numpy
stack per group, optionally spread over worker processes, so the policy, the collector and the
losses see a batch ``[num_envs]`` (``docs/algorithms.md``, "Other people's environments").

>>> from mpe2 import simple_spread_v3
>>> env = pettingzoo_env(lambda: simple_spread_v3.parallel_env(continuous_actions=True), num_envs=64)
>>> env.group_map            # {"agent": ["agent_0", "agent_1", "agent_2"]}
"""

from __future__ import annotations

import multiprocessing
import traceback
from typing import Callable, Optional

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

__all__ = ["PettingZooBatchEnv", "default_group_map", "pettingzoo_env"]

Factory = Callable[[], "object"]  # () -> pettingzoo.ParallelEnv


def default_group_map(agents: list[str]) -> dict[str, list[str]]:
    """TorchRL's PettingZoo grouping: ``name_<int>`` agents share the group ``name``; any other
    agent is a group of its own (``["agent_0", "agent_1", "adversary_0"]`` ->
    ``{"agent": [...], "adversary": ["adversary_0"]}``)."""
    groups: dict[str, list[str]] = {}
    for agent in agents:
        prefix, _, index = agent.rpartition("_")
        groups.setdefault(prefix if prefix and index.isdigit() else agent, []).append(agent)
    return groups


class _Copies:
    """Some copies of a ParallelEnv, stepped in turn; arrays in, arrays out (also run in a worker)."""

    def __init__(self, factory: Factory, n: int, group_map: dict[str, list[str]]):
        self.envs = [factory() for _ in range(n)]
        self.group_map = group_map
        self.obs = None  # {group: [n, agents, dim]}, the last observation of every copy

    def reset(self, mask: np.ndarray, seeds: Optional[list]) -> dict[str, np.ndarray]:
        if self.obs is None:
            self.obs = {}
        for i in np.flatnonzero(mask):
            observations, _ = self.envs[i].reset(seed=None if seeds is None else seeds[i])
            self._store(i, observations)
        return {g: o.copy() for g, o in self.obs.items()}

    def _store(self, i: int, observations: dict) -> None:
        for g, agents in self.group_map.items():
            if g not in self.obs:
                first = np.asarray(observations[agents[0]], np.float32)
                self.obs[g] = np.zeros((len(self.envs), len(agents)) + first.shape, np.float32)
            self.obs[g][i] = [observations[a] for a in agents]

    def step(self, actions: dict[str, np.ndarray]):
        n = len(self.envs)
        out = {g: (np.zeros((n, len(a), 1), np.float32), np.zeros((n, len(a), 1), bool), np.zeros((n, len(a), 1), bool))
               for g, a in self.group_map.items()}
        for i, env in enumerate(self.envs):
            observations, rewards, terminations, truncations, _ = env.step(
                {a: actions[g][i, j] for g, agents in self.group_map.items() for j, a in enumerate(agents)})
            missing = [a for agents in self.group_map.values() for a in agents if a not in observations]
            if missing:
                raise ValueError(f"agents {missing} left the episode early: PettingZooBatchEnv needs every agent to act "
                                 "until the episode ends (use TorchRL's PettingZooWrapper(use_mask=True) for such envs)")
            self._store(i, observations)
            for g, agents in self.group_map.items():
                reward, terminated, truncated = out[g]
                for j, a in enumerate(agents):
                    reward[i, j, 0] = rewards[a]
                    terminated[i, j, 0] = terminations[a]
                    truncated[i, j, 0] = truncations[a]
        return {g: o.copy() for g, o in self.obs.items()}, out

    def close(self) -> None:
        for env in self.envs:
            env.close()


def _worker(conn, factory: Factory, n: int, group_map: dict[str, list[str]]) -> None:
    try:
        copies = _Copies(factory, n, group_map)
    except BaseException:
        conn.send(("error", traceback.format_exc()))
        return
    conn.send(("ok", None))
    while True:
        command, args = conn.recv()
        if command == "close":
            copies.close()
            conn.send(("ok", None))
            return
        try:
            conn.send(("ok", getattr(copies, command)(*args)))
        except BaseException:
            conn.send(("error", traceback.format_exc()))


class _Workers:
    """``_Copies`` split over processes; the same interface, the copies' arrays concatenated."""

    def __init__(self, factory: Factory, sizes: list[int], group_map: dict[str, list[str]], start_method: str):
        context = multiprocessing.get_context(start_method)
        self.sizes, self.conns, self.processes = sizes, [], []
        for n in sizes:
            parent, child = context.Pipe()
            process = context.Process(target=_worker, args=(child, factory, n, group_map), daemon=True)
            process.start()
            child.close()
            self.conns.append(parent)
            self.processes.append(process)
        self._gather()

    def _gather(self):
        results = []
        for rank, conn in enumerate(self.conns):
            status, value = conn.recv()
            if status == "error":
                raise RuntimeError(f"PettingZooBatchEnv worker {rank} failed:\n{value}")
            results.append(value)
        return results

    def _split(self, array: Optional[np.ndarray]):
        edges = np.cumsum([0] + self.sizes)
        return [None if array is None else array[a:b] for a, b in zip(edges[:-1], edges[1:])]

    def reset(self, mask, seeds):
        seeds = self._split(None if seeds is None else np.asarray(seeds, object))
        for conn, m, s in zip(self.conns, self._split(mask), seeds):
            conn.send(("reset", (m, None if s is None else list(s))))
        parts = self._gather()
        return {g: np.concatenate([p[g] for p in parts]) for g in parts[0]}

    def step(self, actions):
        split = {g: self._split(a) for g, a in actions.items()}
        for rank, conn in enumerate(self.conns):
            conn.send(("step", ({g: s[rank] for g, s in split.items()},)))
        parts = self._gather()
        obs = {g: np.concatenate([p[0][g] for p in parts]) for g in parts[0][0]}
        out = {g: tuple(np.concatenate([p[1][g][k] for p in parts]) for k in range(3)) for g in parts[0][1]}
        return obs, out

    def close(self) -> None:
        for conn in self.conns:
            try:
                conn.send(("close", ()))
                conn.recv()
            except (BrokenPipeError, EOFError, OSError):
                pass
        for process in self.processes:
            process.join(timeout=5)
            if process.is_alive():
                process.terminate()


def _box_spec(space, shape: tuple, what: str):
    low, high = getattr(space, "low", None), getattr(space, "high", None)
    if low is None or high is None:
        raise ValueError(f"{what}: PettingZooBatchEnv needs gymnasium Box spaces, got {type(space).__name__} "
                         "(for discrete actions use TorchRL's PettingZooWrapper)")
    low, high = np.broadcast_to(low, shape).astype(np.float32), np.broadcast_to(high, shape).astype(np.float32)
    if np.isfinite(low).all() and np.isfinite(high).all():
        return Bounded(low=torch.as_tensor(low), high=torch.as_tensor(high), shape=shape, dtype=torch.float32)
    return Unbounded(shape=shape, dtype=torch.float32)


class PettingZooBatchEnv(EnvBase):
    """``num_envs`` copies of a PettingZoo ``ParallelEnv`` (made by ``factory()``) as one TorchRL
    env with ``batch_size [num_envs]``.

    Specs are per group, as TorchRL's ``PettingZooWrapper`` builds them (``("agent", "observation")``
    ``[num_envs, n_agents, obs_dim]``, ``("agent", "action")``, ``("agent", "reward")``, ``done``,
    ``terminated``, ``truncated`` per group and at the root, where a copy is done as soon as one of its
    agents is); agents of a group need equal Box observation and action spaces. A copy that is done is
    reset by the collector alone. After :meth:`close` (which ``learn`` does when it ends) the next
    reset makes the copies (and workers) anew, unseeded unless ``set_seed`` is called. Agents must act until their episode ends (MPE, most butterfly and
    SISL envs); env ``info`` dicts are not carried.

    Parameters
    ----------
    factory:
        ``() -> ParallelEnv``, called once per copy (in the workers with ``num_workers > 1``: with
        ``start_method="spawn"`` it must pickle, e.g. a module-level function or ``functools.partial``).
    num_envs:
        Copies stepped together.
    num_workers:
        Processes the copies are split over (1: all in this process). On a machine whose cores are
        busy one or two workers are best; more only add switching.
    group_map:
        ``{group: [agent, ...]}``; default :func:`default_group_map` of the env's ``possible_agents``.
    start_method:
        ``multiprocessing`` start method of the workers (``"fork"`` where available, else ``"spawn"``).
    """

    def __init__(self, factory: Factory, num_envs: int = 1, *, num_workers: int = 1,
                 group_map: Optional[dict[str, list[str]]] = None, start_method: Optional[str] = None,
                 device: str = "cpu"):
        if not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        if not isinstance(num_workers, int) or not 1 <= num_workers <= num_envs:
            raise ValueError(f"num_workers must be an integer in [1, num_envs={num_envs}], got {num_workers!r}")
        super().__init__(batch_size=torch.Size([num_envs]), device=device)
        probe = factory()
        agents = list(probe.possible_agents)
        self.group_map = {g: list(a) for g, a in (group_map or default_group_map(agents)).items()}
        grouped = sorted(a for members in self.group_map.values() for a in members)
        if grouped != sorted(agents):
            raise ValueError(f"group_map must hold every agent exactly once: agents {agents}, group_map {self.group_map}")
        self._make_specs(probe)
        probe.close()
        self.num_envs, self.num_workers = num_envs, num_workers
        if start_method is None:
            start_method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
        self._factory, self._start_method = factory, start_method
        self._copies = self._open()
        self._seeds: Optional[list] = None

    def _open(self):
        if self.num_workers == 1:
            return _Copies(self._factory, self.num_envs, self.group_map)
        n, w = self.num_envs, self.num_workers
        return _Workers(self._factory, [n // w + (r < n % w) for r in range(w)], self.group_map, self._start_method)

    def _make_specs(self, env) -> None:
        B, obs, act, rew, done = self.batch_size, {}, {}, {}, {}
        for g, agents in self.group_map.items():
            shapes = {(tuple(env.observation_space(a).shape), tuple(env.action_space(a).shape)) for a in agents}
            if len(shapes) != 1:
                raise ValueError(f"group {g!r}: its agents' observation/action shapes differ {sorted(shapes)}; "
                                 "give a group_map that groups equal agents")
            (obs_shape, act_shape), = shapes
            n = len(agents)
            obs[g] = Composite(observation=_stack(env.observation_space, agents, B, obs_shape, f"{g} observation"),
                               shape=(*B, n))
            act[g] = Composite(action=_stack(env.action_space, agents, B, act_shape, f"{g} action"), shape=(*B, n))
            rew[g] = Composite(reward=Unbounded(shape=(*B, n, 1)), shape=(*B, n))
            done[g] = Composite({k: Categorical(2, shape=(*B, n, 1), dtype=torch.bool)
                                 for k in ("done", "terminated", "truncated")}, shape=(*B, n))
        self.full_observation_spec = Composite(obs, shape=B)
        self.full_action_spec = Composite(act, shape=B)
        self.full_reward_spec = Composite(rew, shape=B)
        self.full_done_spec = Composite(done, **{k: Categorical(2, shape=(*B, 1), dtype=torch.bool)
                                                  for k in ("done", "terminated", "truncated")}, shape=B)

    def _set_seed(self, seed: Optional[int]):
        # The next reset of copy i seeds it with seed + i; later resets continue its own generator.
        self._seeds = None if seed is None else [seed + i for i in range(self.num_envs)]
        return seed

    def _reset(self, tensordict: Optional[TensorDictBase] = None, **kwargs) -> TensorDictBase:
        mask = torch.ones(self.num_envs, dtype=torch.bool)
        if tensordict is not None:
            masks = [tensordict.get(k, None) for k in self.reset_keys]
            masks = [m.reshape(self.num_envs, -1).any(-1) for m in masks if m is not None]
            if masks:
                mask = torch.stack(masks).any(0)
        if self._copies is None:  # closed (the collector closes its env when training ends): open anew
            self._copies = self._open()
            mask[:] = True
        seeds, self._seeds = self._seeds, None
        obs = self._copies.reset(mask.numpy(), seeds)
        out = {g: TensorDict({"observation": torch.from_numpy(o),
                              **{k: torch.zeros(o.shape[:2] + (1,), dtype=torch.bool) for k in ("done", "terminated", "truncated")}},
                             batch_size=o.shape[:2]) for g, o in obs.items()}
        zeros = torch.zeros(self.num_envs, 1, dtype=torch.bool)
        return TensorDict({**out, "done": zeros, "terminated": zeros.clone(), "truncated": zeros.clone()},
                          batch_size=self.batch_size, device=self.device)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        actions = {g: tensordict.get((g, "action")).detach().cpu().numpy() for g in self.group_map}
        obs, signals = self._copies.step(actions)
        out, any_terminated, any_truncated = {}, np.zeros(self.num_envs, bool), np.zeros(self.num_envs, bool)
        for g, (reward, terminated, truncated) in signals.items():
            any_terminated |= terminated.any((1, 2))
            any_truncated |= truncated.any((1, 2))
            out[g] = TensorDict({"observation": torch.from_numpy(obs[g]), "reward": torch.from_numpy(reward),
                                 "terminated": torch.from_numpy(terminated), "truncated": torch.from_numpy(truncated),
                                 "done": torch.from_numpy(terminated | truncated)}, batch_size=reward.shape[:2])
        terminated = torch.from_numpy(any_terminated).unsqueeze(-1)
        truncated = torch.from_numpy(any_truncated).unsqueeze(-1)
        return TensorDict({**out, "done": terminated | truncated, "terminated": terminated, "truncated": truncated},
                          batch_size=self.batch_size, device=self.device)

    def close(self, *, raise_if_closed: bool = True) -> None:
        copies, self._copies = getattr(self, "_copies", None), None
        if copies is not None:
            copies.close()
        super().close(raise_if_closed=raise_if_closed)


def _stack(space_of, agents: list[str], B: torch.Size, shape: tuple, what: str):
    """One spec ``[B, n_agents, *shape]`` from the agents' Box spaces (bounds per agent)."""
    specs = [_box_spec(space_of(a), shape, f"{what} of {a}") for a in agents]
    full = (*B, len(agents), *shape)
    if all(isinstance(s, Bounded) for s in specs):
        low = torch.stack([s.space.low for s in specs]).expand(full).clone()
        high = torch.stack([s.space.high for s in specs]).expand(full).clone()
        return Bounded(low=low, high=high, shape=full, dtype=torch.float32)
    return Unbounded(shape=full, dtype=torch.float32)


def pettingzoo_env(factory: Factory, num_envs: int = 1, *, num_workers: int = 1,
                   group_map: Optional[dict[str, list[str]]] = None, start_method: Optional[str] = None) -> PettingZooBatchEnv:
    """``num_envs`` copies of the PettingZoo ``ParallelEnv`` that ``factory()`` makes, batched for
    training (:class:`PettingZooBatchEnv`); ``env.group_map`` (or
    :func:`~meancrft_rl.algos.group_names`) names the groups to pass as ``MAPPO(env, group=...)``."""
    return PettingZooBatchEnv(factory, num_envs, num_workers=num_workers, group_map=group_map, start_method=start_method)

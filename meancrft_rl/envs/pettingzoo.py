"""PettingZoo adapter: one environment of a numpy task as a ``pettingzoo.ParallelEnv``.

Agents are named ``<group>_<index>`` (``ugv_0``, ``uav_3``, ...) in group order. Every agent
of a task ends its episode at the same step (the task terminates or truncates per env), after
which ``agents`` is empty until the next :meth:`MeancrftParallelEnv.reset`.

Observation spaces are ``Box(-1, 1, (obs_dim,), float32)``: every entry of the observation is
scaled and clipped (see ``docs/environments.md``).

>>> env = ugv_parallel_env(n_ugvs=2, max_steps=50)
>>> observations, infos = env.reset(seed=0)
>>> actions = {agent: env.action_space(agent).sample() for agent in env.agents}
>>> observations, rewards, terminations, truncations, infos = env.step(actions)
"""

from __future__ import annotations

from typing import Any, Optional, Union

import gymnasium
import numpy as np
from pettingzoo import ParallelEnv

from ..world import INFO_KEYS, Task

__all__ = ["MeancrftParallelEnv", "mission_parallel_env", "uav_parallel_env", "ugv_parallel_env"]


def _python(value) -> Union[int, float, bool]:
    """A numpy scalar as the matching Python scalar."""
    return value.item() if isinstance(value, np.generic) else value


class MeancrftParallelEnv(ParallelEnv):
    """A single-env numpy task (``task.num_envs == 1``) as a PettingZoo ``ParallelEnv``.

    Parameters
    ----------
    task:
        A :class:`~meancrft_rl.world.Task` (``UGVTask``, ``UAVTask``) built with ``num_envs=1``,
        or a TorchRL environment holding one as ``.task`` (``UGVEnv(num_envs=1)``).
    render_mode:
        ``None`` or ``"rgb_array"`` (:meth:`render` returns an ``[H, W, 3]`` uint8 picture
        with the trails of the last ``trail_length`` steps).
    trail_length:
        Steps of trail kept for rendering.

    Notes
    -----
    Every agent's info holds the episode info of the task (``targets_reached``,
    ``collisions_*``, ``uavs_lost``, ``success``, ... as Python scalars, see
    :data:`~meancrft_rl.world.INFO_KEYS`) plus its own ``x``, ``y`` (metres) and, for UAVs,
    ``battery`` (metres of flight left) and ``status`` (0 carried, 1 flying, 2 lost).
    """

    metadata = {"render_modes": ["rgb_array"], "name": "meancrft_v0", "is_parallelizable": True}

    def __init__(self, task: Task, render_mode: Optional[str] = None, trail_length: int = 30):
        if not isinstance(task, Task) and isinstance(getattr(task, "task", None), Task):
            task = task.task
        if not isinstance(task, Task):
            raise TypeError(f"MeancrftParallelEnv needs a meancrft_rl Task (or an env holding one as .task), got {type(task).__name__}")
        if task.num_envs != 1:
            raise ValueError(f"MeancrftParallelEnv wraps one environment: the task must have num_envs=1, got {task.num_envs}")
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.task = task
        self.render_mode = render_mode
        self.trail_length = int(trail_length)
        self._slots: dict[str, tuple[str, int]] = {}
        for group in task.groups:
            for i in range(task.n_agents(group)):
                self._slots[f"{group}_{i}"] = (group, i)
        self.possible_agents: list[str] = list(self._slots)
        self.agents: list[str] = []
        self.observation_spaces = {
            a: gymnasium.spaces.Box(-1.0, 1.0, (task.layouts[g].dim,), np.float32) for a, (g, _) in self._slots.items()}
        self.action_spaces = {a: gymnasium.spaces.Box(-1.0, 1.0, (2,), np.float32) for a in self._slots}
        dim = sum(task.layouts[g].dim * task.n_agents(g) for g in task.groups)
        self.state_space = gymnasium.spaces.Box(-1.0, 1.0, (dim,), np.float32)
        self._observation: dict[str, np.ndarray] = {}
        self._recorder = None
        self._renderer = None

    # ----------------------------------------------------------------------------- spaces
    # The dicts hold one object per agent, so these return the same object on every call.
    def observation_space(self, agent: str) -> gymnasium.spaces.Box:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> gymnasium.spaces.Box:
        return self.action_spaces[agent]

    @property
    def groups(self) -> tuple[str, ...]:
        return self.task.groups

    # ---------------------------------------------------------------------------- episode
    def reset(self, seed: Optional[int] = None, options: Optional[dict[str, Any]] = None):
        """Start an episode; ``seed`` re-seeds the task's generator first (``options`` is unused)."""
        if seed is not None:
            self.task.seed(seed)
        self._observation = self.task.reset()
        self.agents = list(self.possible_agents)
        if self._recorder is not None:
            self._recorder.clear()
            self._recorder.record()
        return self._per_agent_observations(), self._infos(self.task.info())

    def step(self, actions: dict[str, Any]):
        if not self.agents:
            raise RuntimeError("no live agents: the episode is over (or never started); call reset() first")
        unknown = sorted(set(actions) - set(self.agents))
        if unknown:
            raise ValueError(f"actions for unknown or finished agent(s) {unknown}; live agents are {self.agents}")
        grouped = {g: np.zeros((1, self.task.n_agents(g), 2)) for g in self.groups}
        for agent in self.agents:
            if agent not in actions:
                raise ValueError(f"missing action for agent {agent!r}: step() needs one action per live agent")
            action = np.asarray(actions[agent], dtype=np.float64)
            if action.shape != (2,):
                raise ValueError(f"action of agent {agent!r} must have shape (2,), got {action.shape}")
            if not np.isfinite(action).all():
                raise ValueError(f"action of agent {agent!r} contains NaN or infinite values: {action}")
            group, i = self._slots[agent]
            grouped[group][0, i] = action
        result = self.task.step(grouped)
        self._observation = result.observation
        terminated, truncated = bool(result.terminated[0]), bool(result.truncated[0])
        observations = self._per_agent_observations()
        rewards = {a: float(result.reward[g][0, i]) for a, (g, i) in self._slots.items()}
        terminations = dict.fromkeys(self.possible_agents, terminated)
        truncations = dict.fromkeys(self.possible_agents, truncated)
        infos = self._infos(result.info)
        if self._recorder is not None:
            self._recorder.record()
        if terminated or truncated:
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def _per_agent_observations(self) -> dict[str, np.ndarray]:
        return {a: self._observation[g][0, i].copy() for a, (g, i) in self._slots.items()}

    def _infos(self, info: dict[str, np.ndarray]) -> dict[str, dict[str, Any]]:
        episode = {k: _python(info[k][0]) for k in INFO_KEYS}
        s = self.task.state
        out = {}
        for agent, (group, i) in self._slots.items():
            pos = s.ugv_pos[0, i] if group == "ugv" else s.uav_pos[0, i]
            entry = {**episode, "x": float(pos[0]), "y": float(pos[1])}
            if group == "uav":
                entry["battery"] = float(s.uav_battery[0, i])
                entry["status"] = int(s.uav_status[0, i])
            out[agent] = entry
        return out

    def state(self) -> np.ndarray:
        """Every agent's observation, concatenated in ``possible_agents`` order."""
        if not self._observation:
            self._observation = self.task.observe()
        return np.concatenate([self._observation[g][0].reshape(-1) for g in self.groups]).astype(np.float32)

    # -------------------------------------------------------------------------- rendering
    def render(self) -> Optional[np.ndarray]:
        if self.render_mode is None:
            return None
        from .. import viz as render

        if self._recorder is None:  # first call: start the trail from here
            self._recorder = render.EpisodeRecorder(self.task, max_frames=self.trail_length)
            self._recorder.record()
        if self._renderer is None:
            self._renderer = render.FrameRenderer(self.task.physics, self.task.world.half_size, zones=render.arena_zone(self.task))
        return self._renderer(self.task.state, trails=self._recorder.trails())

    def close(self) -> None:
        self._renderer = None
        self._recorder = None


def ugv_parallel_env(render_mode: Optional[str] = None, **kwargs) -> MeancrftParallelEnv:
    """A :class:`~meancrft_rl.envs.UGVEnv` task (keywords as there, ``num_envs`` fixed to 1) as a ParallelEnv."""
    from .ugv import UGVEnv

    return MeancrftParallelEnv(UGVEnv(num_envs=_one(kwargs), **kwargs).task, render_mode=render_mode)


def uav_parallel_env(render_mode: Optional[str] = None, **kwargs) -> MeancrftParallelEnv:
    """A :class:`~meancrft_rl.envs.UAVEnv` task (keywords as there, ``num_envs`` fixed to 1) as a ParallelEnv."""
    from .uav import UAVEnv

    return MeancrftParallelEnv(UAVEnv(num_envs=_one(kwargs), **kwargs).task, render_mode=render_mode)


def mission_parallel_env(render_mode: Optional[str] = None, **kwargs) -> MeancrftParallelEnv:
    """A :class:`~meancrft_rl.envs.MissionEnv` task (keywords as there: ``config``, ``method``,
    ``seed``, ...; ``num_envs`` fixed to 1) as a ParallelEnv with agents ``ugv_*`` and ``uav_*``."""
    from ..mission import MissionTask

    return MeancrftParallelEnv(MissionTask(num_envs=_one(kwargs), **kwargs), render_mode=render_mode)


def _one(kwargs: dict) -> int:
    num_envs = kwargs.pop("num_envs", 1)
    if num_envs != 1:
        raise ValueError(f"a PettingZoo env wraps one environment: num_envs must be 1, got {num_envs}")
    return 1

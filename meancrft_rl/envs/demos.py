"""Recorded UGV trajectories for the second training stage (UAVs land on UGVs that move).

:func:`record_ugv_demos` rolls any UGV policy out in a :class:`~meancrft_rl.envs.UGVEnv` and
returns (and optionally saves) positions ``[episodes, T, n_ugvs, 2]``; after an episode
ends its UGVs hold their last position. :func:`load_demos` reads the ``.npz`` back.
"""

from __future__ import annotations

from typing import Callable, Optional

import numpy as np
import torch
from tensordict import TensorDictBase

from ..evaluation import collect_episodes
from ..io import PathType, atomic_path

Policy = Callable[[TensorDictBase], TensorDictBase]


@torch.no_grad()
def record_ugv_demos(env, policy: Optional[Policy], episodes: int, path: Optional[PathType] = None) -> np.ndarray:
    """Roll ``policy`` (a TorchRL policy writing ``("ugv", "action")``; random when ``None``)
    out in ``env`` until ``episodes`` episodes are recorded, in rounds of ``env.num_envs``.

    Returns float array ``[episodes, max_steps + 1, n_ugvs, 2]`` (metres, arena frame) and
    writes it to ``path`` (``.npz`` with the zone radius) when given.
    """
    if not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes must be a positive integer, got {episodes!r}")
    if "ugv" not in env.groups:
        raise ValueError(f"record_ugv_demos needs an environment with a 'ugv' group, got groups {list(env.groups)}")
    recorder = _Trajectories(env.task.max_steps)
    collect_episodes(env, policy, episodes, on_step=recorder.step, on_reset=recorder.reset)
    demos = np.concatenate(recorder.rounds())[:episodes].astype(np.float64)
    if path is not None:
        save_demos(path, demos, zone_radius=env.task.scenario.zone_radius)
    return demos


class _Trajectories:
    """UGV positions per round of episodes; a finished episode's UGVs hold their last position
    up to ``max_steps``."""

    def __init__(self, max_steps: int):
        self.max_steps = max_steps
        self._rounds: list[list[torch.Tensor]] = []

    def reset(self, td: TensorDictBase) -> None:
        self._rounds.append([td["info", "ugv_position"].clone()])
        self._done = torch.zeros(td.batch_size[0], dtype=torch.bool)

    def step(self, td: TensorDictBase) -> None:
        nxt, last = td["next"], self._rounds[-1][-1]
        self._rounds[-1].append(torch.where(self._done[:, None, None], last, nxt["info", "ugv_position"]))
        self._done |= nxt["done"].squeeze(-1)

    def rounds(self) -> list[np.ndarray]:
        padded = [steps + [steps[-1]] * (self.max_steps + 1 - len(steps)) for steps in self._rounds]
        return [torch.stack(steps, dim=1).numpy() for steps in padded]


def save_demos(path: PathType, demos: np.ndarray, zone_radius: float) -> None:
    """Write demos atomically as ``.npz`` (keys ``ugv_positions`` and ``zone_radius``)."""
    with atomic_path(path, suffix=".npz") as tmp:
        np.savez_compressed(tmp, ugv_positions=demos, zone_radius=np.float64(zone_radius))


def load_demos(path: PathType) -> np.ndarray:
    """Read demos written by :func:`save_demos`."""
    with np.load(path) as data:
        if "ugv_positions" not in data:
            raise ValueError(f"{path} is not a UGV demo file: it has no 'ugv_positions' array (keys: {list(data.keys())})")
        return data["ugv_positions"]

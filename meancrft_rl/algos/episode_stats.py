"""Statistics of the episodes that finished inside collected batches (for logs and callbacks).

Returns are tracked per environment across batches, so an episode that spans two batches
is counted once, with its whole return, when it ends. Every scalar ``("next", "info", key)``
entry the environment gives is averaged over the episodes that ended, whatever its name.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase


class EpisodeStats:
    def __init__(self, group: str):
        self.group = group
        self._running = None

    def update(self, batch: TensorDictBase) -> dict[str, float]:
        """Digest a ``[num_envs, T]`` batch; return means over the episodes that ended in it
        (``episodes`` = their number; other entries absent when none ended)."""
        if batch.ndim == 1:  # an unbatched env (e.g. a wrapped PettingZoo env) gives [T]
            batch = batch.unsqueeze(0)
        reward = batch["next", self.group, "reward"].mean(dim=(-2, -1))  # [B, T], mean over agents
        done = batch["next", "done"].reshape(reward.shape)
        if self._running is None or self._running.shape != reward.shape[:1]:
            self._running = torch.zeros(reward.shape[0])
        returns = []
        for t in range(reward.shape[1]):
            self._running += reward[:, t]
            returns.append(torch.where(done[:, t], self._running, torch.nan))
            self._running = torch.where(done[:, t], 0.0, self._running)
        ended = torch.stack(returns, dim=1)
        stats: dict[str, float] = {"episodes": int(done.sum()), "reward_mean": float(reward.mean())}
        if done.any():
            stats["episode_return"] = float(ended[done].mean())
            info = batch.get(("next", "info"), None)
            for key, value in (info.items() if info is not None else ()):
                if value.shape == done.shape + (1,):  # one number per env and step
                    stats[key] = float(value.reshape(done.shape)[done].float().mean())
        return stats

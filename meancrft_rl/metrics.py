"""The domain's metrics, defined once: the mission metrics of SPEC section 7 (paper section 5)
and the same measures of training-task episodes, from per-episode records.

Every function takes :class:`EpisodeRecords` (one entry per evaluated episode) so that a
metric is a few lines that can be checked against hand-computed numbers.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Sequence

import numpy as np

METRIC_KEYS = ("completion_rate", "collisions_per_1k", "steps_per_episode", "steps_per_episode_std", "accuracy",
               "completion_time", "uavs_lost", "episodes")
"""The keys of every method's entry in ``metrics.json``."""


@dataclass
class EpisodeRecords:
    """What the metrics need of each episode, as arrays ``[N]``."""

    completed: np.ndarray  # bool: every target reached and every UAV landed
    targets_reached: np.ndarray
    targets_total: np.ndarray
    collisions_agent_agent: np.ndarray
    collisions_agent_obstacle: np.ndarray
    steps: np.ndarray
    uavs_lost: np.ndarray

    def __post_init__(self):
        n = {len(np.asarray(getattr(self, f.name))) for f in fields(self)}
        if len(n) != 1:
            raise ValueError(f"episode records must all have the same length, got lengths {sorted(n)}")
        for f in fields(self):
            setattr(self, f.name, np.asarray(getattr(self, f.name)))

    @classmethod
    def from_info(cls, info: dict[str, np.ndarray]) -> "EpisodeRecords":
        """From the final ``info`` of each episode (:data:`meancrft_rl.world.INFO_KEYS`)."""
        return cls(completed=info["success"].astype(bool), **{f.name: info[f.name] for f in fields(cls) if f.name != "completed"})

    def __len__(self) -> int:
        return len(self.completed)

    @classmethod
    def concatenate(cls, parts: Sequence["EpisodeRecords"]) -> "EpisodeRecords":
        """The episodes of ``parts``, in order."""
        return cls(**{f.name: np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(cls)})


def completion_rate(r: EpisodeRecords) -> float:
    """Share of episodes whose task was completed."""
    return float(r.completed.mean())


def collisions_per_1k(r: EpisodeRecords) -> dict[str, float]:
    """Collision events per 1,000 episodes: agent-agent, agent-obstacle (rough terrain included) and their sum."""
    scale = 1000.0 / len(r)
    agent_agent = float(r.collisions_agent_agent.sum() * scale)
    agent_obstacle = float(r.collisions_agent_obstacle.sum() * scale)
    return {"agent_agent": agent_agent, "agent_obstacle": agent_obstacle, "total": agent_agent + agent_obstacle}


def steps_per_episode(r: EpisodeRecords) -> float | None:
    """Mean steps of the completed episodes (``None`` when none completed)."""
    return float(r.steps[r.completed].mean()) if r.completed.any() else None


def steps_per_episode_std(r: EpisodeRecords) -> float | None:
    """Sample standard deviation of the completed episodes' steps (``None`` below two completed):
    with :func:`steps_per_episode` and the completed count, the interval of that mean."""
    steps = r.steps[r.completed]
    return float(steps.std(ddof=1)) if len(steps) > 1 else None


def accuracy(r: EpisodeRecords) -> float:
    """Mean over episodes of the share of targets reached."""
    return float((r.targets_reached / np.maximum(r.targets_total, 1)).mean())


def completion_time(r: EpisodeRecords, max_steps: int) -> float:
    """Mean steps, an incomplete episode counting as the step limit."""
    return float(np.where(r.completed, r.steps, max_steps).mean())


def uavs_lost(r: EpisodeRecords) -> float:
    """Mean UAVs lost (battery empty in the air) per episode."""
    return float(r.uavs_lost.mean())


def mission_metrics(r: EpisodeRecords, max_steps: int) -> dict:
    """Every metric of :data:`METRIC_KEYS` for one method."""
    if len(r) == 0:
        raise ValueError("no episodes to compute metrics on")
    return {
        "completion_rate": completion_rate(r),
        "collisions_per_1k": collisions_per_1k(r),
        "steps_per_episode": steps_per_episode(r),
        "steps_per_episode_std": steps_per_episode_std(r),
        "accuracy": accuracy(r),
        "completion_time": completion_time(r, max_steps),
        "uavs_lost": uavs_lost(r),
        "episodes": len(r),
    }


def task_metrics(episodes: dict[str, np.ndarray]) -> dict:
    """Training-task episodes (the arrays of :func:`~meancrft_rl.evaluation.collect_episodes`) in
    the mission's words: ``success_rate`` (every target reached, UAVs landed, no collision),
    ``collisions_per_1k``, ``mean_steps`` (all episodes), ``accuracy`` and ``uavs_lost``."""
    r = EpisodeRecords.from_info(episodes)
    if len(r) == 0:
        raise ValueError("no episodes to compute metrics on")
    return {"episodes": len(r), "success_rate": completion_rate(r), "collisions_per_1k": collisions_per_1k(r),
            "mean_steps": float(r.steps.mean()), "accuracy": accuracy(r), "uavs_lost": uavs_lost(r)}

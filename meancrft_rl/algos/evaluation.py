"""``evaluate_policy``: deterministic episodes of a trained model, per-group returns and success."""

from __future__ import annotations

from typing import Any

import numpy as np
from tensordict.nn import TensorDictSequential

from ..evaluation import collect_episodes
from .groups import as_torchrl_env


def evaluate_policy(model, env, n_eval_episodes: int = 100, deterministic: bool = True) -> dict[str, Any]:
    """Run ``n_eval_episodes`` fresh episodes (in rounds of ``env``'s batch size).

    Returns ``{"<group>": {"mean_reward": ..., "std_reward": ...}, ..., "success_rate": ...,
    "episodes": n}``: episode returns are summed over time and averaged over a group's agents;
    the success rate is the mean of the environment's ``("info", "success")`` (every target
    reached, for UAVs also landed, with no real collision), ``nan`` when the env has none.
    """
    env = as_torchrl_env(env)
    own = model.deterministic_policy() if deterministic else model._exploration_policy()
    policy = TensorDictSequential(own, *model.other_policies.values())
    episodes = collect_episodes(env, policy, n_eval_episodes)
    result: dict[str, Any] = {}
    for key, value in episodes.items():
        if key.startswith("return_"):
            result[key[len("return_"):]] = {"mean_reward": float(value.mean()), "std_reward": float(value.std())}
    result["success_rate"] = float(episodes["success"].mean()) if "success" in episodes else float("nan")
    collisions = [episodes[k] for k in ("collisions_agent_agent", "collisions_agent_obstacle") if k in episodes]
    result["collisions_per_1k"] = float(1000 * np.sum(collisions, axis=0).mean()) if collisions else float("nan")
    result["episodes"] = n_eval_episodes
    return result

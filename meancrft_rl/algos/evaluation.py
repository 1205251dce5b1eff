"""``evaluate_policy``: deterministic episodes of a policy, per-group returns, success and the
means of the environment's per-episode ``info`` entries.

Like Stable-Baselines3's ``evaluate_policy``, it needs only a ``predict`` method, not a base
class: ``predict(tensordict, deterministic) -> tensordict`` writing the actions of the policy's
group(s); a model's ``other_policies`` (``{group: module}``) act for the other groups.
"""

from __future__ import annotations

import warnings
from contextlib import contextmanager
from typing import Any, Protocol, Union

import numpy as np
from tensordict import TensorDictBase

from ..evaluation import collect_episodes
from .checkpoint import layout_signature
from .groups import as_torchrl_env


class Predictor(Protocol):
    def predict(self, observation: TensorDictBase, deterministic: bool = True) -> TensorDictBase: ...


def evaluate_policy(model: Predictor, env, n_eval_episodes: int = 100, deterministic: bool = True,
                    return_episodes: bool = False) -> Union[dict[str, Any], tuple[dict[str, Any], dict[str, np.ndarray]]]:
    """Run ``n_eval_episodes`` fresh episodes (in rounds of ``env``'s batch size).

    Returns ``{"<group>": {"mean_reward": ..., "std_reward": ...}, ..., "success_rate": ...,
    "episodes": n, "info": {key: mean}}``: episode returns are summed over time and averaged over
    a group's agents; the success rate is the mean of the environment's ``("info", "success")``,
    ``nan`` when the env has none; ``info`` holds the mean over episodes of every other scalar
    ``("info", key)`` entry at the step each episode ended. With ``return_episodes`` also the
    per-episode arrays (:func:`~meancrft_rl.evaluation.collect_episodes`).
    A count-invariant model (``network="set"``) reads ``env``'s observation layout for the
    evaluation, whatever counts it trains in (:func:`~meancrft_rl.algos.learn_across`).
    """
    env = as_torchrl_env(env)
    others = list(getattr(model, "other_policies", {}).values())

    def policy(td: TensorDictBase) -> TensorDictBase:
        td = model.predict(td, deterministic=deterministic)
        for other in others:
            td = other(td)
        return td

    with reading_layout_of(model, env):
        episodes = collect_episodes(env, policy, n_eval_episodes)
    result: dict[str, Any] = {}
    for key, value in episodes.items():
        if key.startswith("return_"):
            result[key[len("return_"):]] = {"mean_reward": float(value.mean()), "std_reward": float(value.std())}
    if "success" in episodes:
        result["success_rate"] = float(episodes["success"].mean())
    else:
        warnings.warn("the environment reports no ('info', 'success') entry: success_rate is nan (returns and info "
                      "means are still reported)", stacklevel=2)
        result["success_rate"] = float("nan")
    result["episodes"] = n_eval_episodes
    result["info"] = {k: float(v.mean()) for k, v in episodes.items() if not k.startswith("return_") and k != "success"}
    return (result, episodes) if return_episodes else result


@contextmanager
def reading_layout_of(model, env):
    """Inside the block, a count-invariant model reads the observations of ``env``'s layout; its
    own layout is back afterwards. Other models are left as they are."""
    layout = layout_signature(env, model.group) if getattr(model, "count_invariant", False) else None
    if layout is None or layout == model.observation_layout:
        yield
        return
    previous, spec = model.observation_layout, model.spec
    model.use_observation_layout(layout)
    try:
        yield
    finally:
        model.use_observation_layout(previous)
        model.spec = spec

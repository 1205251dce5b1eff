"""Run whole episodes of a batched TorchRL environment (:mod:`meancrft_rl.metrics` summarises them).

Episodes are collected in rounds: every env of the batch starts one episode together and the
round ends when all have finished, so short episodes are not over-represented (stopping at the
first N finished episodes would favour them).
"""

from __future__ import annotations

from typing import Callable, Optional

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.envs import EnvBase
from torchrl.envs.batched_envs import BatchedEnvBase
from torchrl.envs.utils import step_mdp

Policy = Callable[[TensorDictBase], TensorDictBase]
RoundCallback = Callable[[TensorDictBase], None]


def group_names(env) -> list[str]:
    """The agent groups of ``env``, the names to pass as ``MAPPO(env, group=...)``.

    Any TorchRL multi-agent env (``env.group_map`` where it has one, else the nested action
    entries: TorchRL's ``SerialEnv``/``ParallelEnv`` of wrappers included) or a PettingZoo
    ``ParallelEnv`` (grouped as :func:`~meancrft_rl.algos.groups.as_torchrl_env` wraps it:
    ``agent_0``, ``agent_1`` -> ``"agent"``).
    """
    if not isinstance(env, EnvBase):
        from .envs.third_party import default_group_map

        if not hasattr(env, "possible_agents"):
            raise TypeError(f"expected a TorchRL EnvBase or a pettingzoo ParallelEnv, got {type(env).__name__}")
        return list(default_group_map(list(env.possible_agents)))
    # hasattr(SerialEnv, "group_map") recurses in TorchRL 0.14 before its workers start: read the specs there.
    if not isinstance(env, BatchedEnvBase) and hasattr(env, "group_map"):
        return list(env.group_map)
    return [key[0] for key in env.full_action_spec.keys(True, True) if isinstance(key, tuple) and len(key) == 2]


@torch.no_grad()
def collect_episodes(env, policy: Optional[Policy], n_episodes: int, on_step: Optional[RoundCallback] = None,
                     on_reset: Optional[RoundCallback] = None) -> dict[str, np.ndarray]:
    """Run ``n_episodes`` episodes of ``policy`` (random actions when ``None``) in ``env``.

    Returns per-episode arrays: every ``("info", k)`` entry of shape ``[B, 1]`` at the step the
    episode ended, and ``return_<group>``: the undiscounted return, summed over time and averaged
    over the group's agents. ``on_reset(td)`` is called after each round's reset and
    ``on_step(td)`` after every step (e.g. to record frames or trajectories); the one rollout
    loop of the library's TorchRL environments (evaluation, demos, media).
    """
    if not isinstance(n_episodes, int) or n_episodes < 1:
        raise ValueError(f"n_episodes must be a positive integer, got {n_episodes!r}")
    if len(env.batch_size) > 1:
        raise ValueError(f"collect_episodes needs an env with one batch dimension, got batch_size {tuple(env.batch_size)}")
    unbatched = len(env.batch_size) == 0
    B = 1 if unbatched else env.batch_size[0]
    groups = group_names(env)
    results: dict[str, list[np.ndarray]] = {}
    collected = 0
    while collected < n_episodes:
        td = env.reset()
        if on_reset is not None:
            on_reset(td)
        finished = torch.zeros(B, dtype=torch.bool)
        returns = {g: torch.zeros(B) for g in groups}
        ended_info: dict[str, torch.Tensor] = {}
        while not finished.all():
            td = policy(td) if policy is not None else env.rand_action(td)
            td = env.step(td)
            nxt = td["next"].unsqueeze(0) if unbatched else td["next"]
            if on_step is not None:
                on_step(td)
            running = ~finished
            for g in groups:
                returns[g] += torch.where(running, nxt[g, "reward"].mean(dim=(-2, -1)), 0.0)
            done = nxt["done"].reshape(B) & running
            info = nxt.get("info", None)
            for key, value in (info.items() if info is not None else ()):
                if value.shape == (B, 1):
                    ended_info.setdefault(key, torch.zeros_like(value[:, 0]))
                    ended_info[key] = torch.where(done, value[:, 0], ended_info[key])
            finished |= done
            td = step_mdp(td)
        for key, value in ended_info.items():
            results.setdefault(key, []).append(value.numpy())
        for g in groups:
            results.setdefault(f"return_{g}", []).append(returns[g].numpy())
        collected += B
    return {k: np.concatenate(v)[:n_episodes] for k, v in results.items()}

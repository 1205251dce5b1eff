"""How a model's batches are collected: TorchRL's ``Collector`` in this process, or its
``MultiSyncCollector`` over worker processes, each stepping a pickled copy of the env."""

from __future__ import annotations

import pickle
from typing import Optional

import numpy as np
import torch
from torchrl.collectors import Collector, MultiSyncCollector
from torchrl.envs import EnvBase, Transform, TransformedEnv


class EnvCopy:
    """Builds, in a collector's worker process, a copy of an environment seeded anew."""

    def __init__(self, env: EnvBase, seed: int, transform: Optional[Transform] = None):
        self.blob, self.seed, self.transform = pickle.dumps(env), seed, transform

    def __call__(self) -> EnvBase:
        env = pickle.loads(self.blob)
        env.set_seed(self.seed)
        return env if self.transform is None else TransformedEnv(env, self.transform.clone())


def make_collector(env: EnvBase, transform: Optional[Transform], policy, frames_per_batch: int, total: int, device,
                   workers: int, seed_entropy: list[int]):
    """One process: ``Collector`` over ``env`` (with ``transform``). ``workers > 1``: a
    ``MultiSyncCollector`` whose worker ``i`` steps a copy of ``env`` seeded from
    ``SeedSequence(seed_entropy)``'s ``i``-th state; an env that cannot be pickled is refused."""
    if workers == 1:
        stepped = env if transform is None else TransformedEnv(env, transform)
        return Collector(stepped, policy, frames_per_batch=frames_per_batch, total_frames=total, device=device,
                         auto_register_policy_transforms=False)
    seeds = np.random.SeedSequence(seed_entropy).generate_state(workers)
    try:
        envs = [EnvCopy(env, int(s), transform) for s in seeds]
    except (TypeError, AttributeError, pickle.PicklingError) as error:
        raise ValueError(f"collector_workers={workers} sends a copy of the environment to each worker process, and "
                         f"this {type(env).__name__} cannot be pickled ({error}); use collector_workers=1") from None
    # cat_results=0: the workers' [num_envs, T] batches joined as [workers * num_envs, T], the
    # layout of a one-process batch; num_threads: the learner keeps the threads it has (TorchRL
    # would set one per worker).
    return MultiSyncCollector(envs, policy, frames_per_batch=frames_per_batch, total_frames=total, device=device,
                              cat_results=0, num_threads=torch.get_num_threads())

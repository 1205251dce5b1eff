"""How a model's batches are collected: TorchRL's ``Collector`` in this process, its
``MultiSyncCollector`` over worker processes, each stepping a pickled copy of the env, or its
``MultiAsyncCollector``, whose workers collect the next batches while the learner trains."""

from __future__ import annotations

import copy
import pickle
from typing import Optional

import numpy as np
import torch
from torchrl.collectors import Collector, MultiAsyncCollector, MultiSyncCollector
from torchrl.envs import EnvBase, Transform, TransformedEnv


def check_collection(workers, asynchronous) -> tuple[int, bool]:
    """The collection settings of a model, or a ``ValueError`` naming the bad one."""
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise ValueError(f"collector_workers must be an integer >= 1, got {workers!r}")
    if not isinstance(asynchronous, bool):
        raise ValueError(f"async_collection must be True or False, got {asynchronous!r}")
    return workers, asynchronous


class EnvCopy:
    """Builds, in a collector's worker process, a copy of an environment seeded anew, and seeds
    the process's torch stream (the policy's action sampling) with the same seed."""

    def __init__(self, env: EnvBase, seed: int, transform: Optional[Transform] = None):
        self.blob, self.seed, self.transform = pickle.dumps(env), seed, transform

    def __call__(self) -> EnvBase:
        env = pickle.loads(self.blob)
        env.set_seed(self.seed)
        torch.manual_seed(self.seed)
        return env if self.transform is None else TransformedEnv(env, self.transform.clone())


def make_collector(env: EnvBase, transform: Optional[Transform], policy, frames_per_batch: int, total: int, device,
                   workers: int, seed_entropy: list[int], asynchronous: bool = False):
    """One process: ``Collector`` over ``env`` (with ``transform``). ``workers > 1``: a
    ``MultiSyncCollector`` whose worker ``i`` steps a copy of ``env`` seeded from
    ``SeedSequence(seed_entropy)``'s ``i``-th state; an env that cannot be pickled is refused.
    ``asynchronous``: a ``MultiAsyncCollector`` over ``workers`` such copies (one is enough): each
    batch is one worker's, and a worker collects its next batch while the learner trains on this
    one, so on two cores collection and updates overlap."""
    if workers == 1 and not asynchronous:
        stepped = env if transform is None else TransformedEnv(env, transform)
        return Collector(stepped, policy, frames_per_batch=frames_per_batch, total_frames=total, device=device,
                         auto_register_policy_transforms=False)
    seeds = np.random.SeedSequence(seed_entropy).generate_state(workers)
    try:
        envs = [EnvCopy(env, int(s), transform) for s in seeds]
    except (TypeError, AttributeError, pickle.PicklingError) as error:
        setting = "async_collection" if asynchronous else f"collector_workers={workers}"
        fix = "async_collection=False" if asynchronous else "collector_workers=1"
        raise ValueError(f"{setting} sends a copy of the environment to each worker process, and "
                         f"this {type(env).__name__} cannot be pickled ({error}); use {fix}") from None
    # num_threads: the learner keeps the threads it has (TorchRL would set one per worker).
    if asynchronous:
        return SnapshotAsyncCollector(envs, policy, frames_per_batch=frames_per_batch, total_frames=total,
                                      device=device, num_threads=torch.get_num_threads())
    # cat_results=0: the workers' [num_envs, T] batches joined as [workers * num_envs, T], the
    # layout of a one-process batch.
    return MultiSyncCollector(envs, policy, frames_per_batch=frames_per_batch, total_frames=total, device=device,
                              cat_results=0, num_threads=torch.get_num_threads())


class SnapshotAsyncCollector(MultiAsyncCollector):
    """TorchRL's ``MultiAsyncCollector`` whose workers act with a copy of ``policy`` (in shared
    memory) that is refreshed from the learner's only between a worker's batches, just before it
    starts the next one; the learner's own weights stay private. With one worker, batch ``j``
    therefore acts with the weights trained on the batches before ``j - 1``, exactly: off-policy
    by one batch, and the same run for the same seed."""

    def __init__(self, envs, policy, **kwargs):
        self.learner_policy = policy
        super().__init__(envs, copy.deepcopy(policy), update_at_each_batch=True, **kwargs)

    def update_policy_weights_(self, *args, **kwargs) -> None:
        # Called by the iterator between receiving a worker's batch and telling it to go on;
        # load_state_dict copies in place, into the shared tensors the workers read.
        self.policy.load_state_dict(self.learner_policy.state_dict())
        super().update_policy_weights_(*args, **kwargs)

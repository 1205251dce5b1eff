"""The small MADDPG setup shared by tests/test_maddpg.py and tests/test_maddpg_networks.py."""

import torch

from meancrft_rl.algos.maddpg import MADDPG
from meancrft_rl.envs import UGVEnv

# small and fast: a few hundred frames, a few updates
TINY = dict(batch_size=64, buffer_size=2_000, frames_per_batch=64, gradient_steps=2, warmup_frames=64, hidden=(32, 32),
            actor_lr=1e-3, critic_lr=1e-3)


def small_env(seed=0, num_envs=16, n_ugvs=2, n_obstacles=1, max_steps=20):
    return UGVEnv(num_envs=num_envs, n_ugvs=n_ugvs, n_targets=1, n_obstacles=n_obstacles, max_steps=max_steps, seed=seed)


def model(env=None, seed=0, **kw):
    return MADDPG(env if env is not None else small_env(), "ugv", seed=seed, verbose=0, **{**TINY, **kw})


def flat_params(m):
    return torch.cat([p.detach().flatten() for p in [*m.actor.parameters(), *m.critic.parameters()]])

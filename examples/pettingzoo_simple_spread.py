"""Train MAPPO on someone else's environment: mpe2 ``simple_spread_v3`` (PettingZoo
``ParallelEnv``, 3 agents, continuous actions), 64 copies batched into one TorchRL env.

    pip install "mpe2==1.1.1"      # or: pip install -e ".[bench]"
    python examples/pettingzoo_simple_spread.py [--frames 50000] [--num-envs 64] [--num-workers 1]
"""

import argparse
import time
from functools import partial

import torch
from mpe2 import simple_spread_v3

from meancrft_rl.algos import MAPPO, evaluate_policy, group_names
from meancrft_rl.envs.third_party import pettingzoo_env


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--frames", type=int, default=50_000)
    parser.add_argument("--num-envs", type=int, default=64)
    parser.add_argument("--num-workers", type=int, default=1, help="processes stepping the copies")
    args = parser.parse_args()
    torch.set_num_threads(1)

    factory = partial(simple_spread_v3.parallel_env, N=3, continuous_actions=True, max_cycles=25)
    env = pettingzoo_env(factory, num_envs=args.num_envs, num_workers=args.num_workers)
    print("groups:", group_names(env), env.group_map, "batch_size:", tuple(env.batch_size))

    model = MAPPO(env, group="agent", seed=0, verbose=0, frames_per_batch=32 * args.num_envs, minibatch_size=512)
    before = evaluate_policy(model, env, n_eval_episodes=64)["agent"]["mean_reward"]
    start = time.perf_counter()
    model.learn(args.frames)
    elapsed = time.perf_counter() - start
    print(f"trained {model.num_timesteps} frames in {elapsed:.1f} s: {model.num_timesteps / elapsed:.0f} frames/s")
    # simple_spread has no success flag: evaluate_policy warns and reports success_rate nan
    after = evaluate_policy(model, env, n_eval_episodes=64)["agent"]["mean_reward"]
    print(f"mean episode return per agent: {before:.1f} before, {after:.1f} after")
    env.close()


if __name__ == "__main__":
    main()

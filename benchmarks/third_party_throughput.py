"""Training frames/s of MAPPO (and MADDPG) on a third-party PettingZoo env, mpe2
``simple_spread_v3`` (3 agents, continuous actions, 25-step episodes): one unbatched env through
TorchRL's ``PettingZooWrapper`` (what ``MAPPO(parallel_env)`` does), TorchRL's ``SerialEnv`` of
such wrappers, and :func:`meancrft_rl.envs.third_party.pettingzoo_env` with many copies in one
process or split over worker processes. All rows run back to back in one process with the same
hyperparameters, so they share the machine's load; frames/s is total frames over the wall time of
``learn`` (collector start, collection, GAE/replay and every gradient step).

    python benchmarks/third_party_throughput.py            # ~4 minutes on 2 loaded cores
    python benchmarks/third_party_throughput.py --quick    # fewer frames, MAPPO only

Needs ``mpe2`` (``pip install -e ".[bench]"``).
"""

from __future__ import annotations

import argparse
import os
import time
import warnings
import torch


def make_spread():
    from mpe2 import simple_spread_v3

    return simple_spread_v3.parallel_env(N=3, continuous_actions=True, max_cycles=25)


def _envs(num_envs: int, num_workers: int, kind: str):
    if kind == "wrapper":  # today's path: MAPPO(parallel_env) wraps it with PettingZooWrapper
        return make_spread()
    if kind == "serial":
        from torchrl.envs import SerialEnv

        return SerialEnv(num_envs, _wrapped)
    from meancrft_rl.envs.third_party import pettingzoo_env

    return pettingzoo_env(make_spread, num_envs=num_envs, num_workers=num_workers)


def _wrapped():
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper

    return PettingZooWrapper(make_spread(), use_mask=False, categorical_actions=False)


def raw_steps_per_second(steps: int = 2000) -> float:
    """Steps/s of one bare mpe2 env with fixed actions, no torch: the ceiling of one process."""
    import numpy as np

    env = make_spread()
    env.reset(seed=0)
    actions = {a: np.full(5, 0.5, np.float32) for a in env.possible_agents}
    start = time.perf_counter()
    for _ in range(steps):
        if not env.agents:
            env.reset()
        env.step(actions)
    return steps / (time.perf_counter() - start)


def measure(algo: str, kind: str, num_envs: int, num_workers: int, frames: int) -> float:
    from meancrft_rl.algos import MADDPG, MAPPO

    env = _envs(num_envs, num_workers, kind)
    if algo == "MAPPO":
        model = MAPPO(env, group="agent", seed=0, verbose=0, frames_per_batch=2048, minibatch_size=512)
    else:
        model = MADDPG(env, group="agent", seed=0, verbose=0, frames_per_batch=512, gradient_steps=4, batch_size=512,
                       warmup_frames=512)
    start = time.perf_counter()
    model.learn(frames)
    elapsed = time.perf_counter() - start
    fps = model.num_timesteps / elapsed
    if not model.env.is_closed:
        model.env.close()
    return fps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer frames, MAPPO only")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (default 1; see TORCHRL_NOTES)")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    warnings.filterwarnings("ignore", message="PettingZoo in TorchRL is tested")
    scale = 1 if args.quick else 2
    rows = [  # (label, kind, num_envs, num_workers, MAPPO frames)
        ("PettingZooWrapper, 1 env (today)", "wrapper", 1, 1, 2048 * scale),
        ("SerialEnv(8, PettingZooWrapper)", "serial", 8, 1, 2048 * scale),
        ("pettingzoo_env(num_envs=64)", "batch", 64, 1, 8192 * scale),
        ("pettingzoo_env(num_envs=128, num_workers=2)", "batch", 128, 2, 8192 * scale),
    ]
    algos = ["MAPPO"] if args.quick else ["MAPPO", "MADDPG"]
    print(f"mpe2 simple_spread_v3, 3 agents, continuous; {os.cpu_count()} cores, load average "
          f"{os.getloadavg()[0]:.1f} at start; torch threads {args.threads}")
    print(f"bare env (no torch, no learning): {raw_steps_per_second():.0f} steps/s, the ceiling of one process")
    print(f"{'algorithm':<8} {'env':<46} {'frames/s':>9} {'vs today':>9}")
    for algo in algos:
        base = None
        for label, kind, n, w, frames in rows:
            if algo == "MADDPG" and kind == "serial":
                continue
            fps = measure(algo, kind, n, w, frames if algo == "MAPPO" else frames // 2)
            base = fps if base is None else base
            print(f"{algo:<8} {label:<46} {fps:>9.0f} {fps / base:>8.1f}x", flush=True)
    print(f"load average {os.getloadavg()[0]:.1f} at end")


if __name__ == "__main__":
    main()

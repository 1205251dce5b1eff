"""Does splitting the batch over the two cores speed up a step? (issue 2's throughput targets)

One ``UGVTask`` of 1024 envs (8 UGVs, 8 targets, 3 obstacles, 1 terrain patch) against two tasks
of 512 envs stepped on two threads, and in two processes that never communicate (the best case
for any process-parallel scheme: no transfer, no synchronisation); and TorchRL's own answer,
``ParallelEnv`` of two 512-env ``UGVEnv`` workers, against one 1024-env ``UGVEnv``, through
``env.rollout``.

Usage: ``python experiments/sharded_step.py`` (prints the tables).
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import sys
from concurrent.futures import ThreadPoolExecutor
from functools import partial
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.env_throughput import rollout_rate  # noqa: E402
from benchmarks.report import best_of_interleaved, machine, ms_per_call  # noqa: E402
from meancrft_rl.envs import UGVEnv  # noqa: E402

NUM_ENVS, N_UGVS = 1024, 8
STEPS, ROUNDS, ROLLOUT_STEPS = 40, 5, 60
SIZES = dict(n_ugvs=N_UGVS, n_targets=8, n_obstacles=3, n_terrain=1)


def make_task(num_envs: int, seed: int):
    return UGVEnv(num_envs=num_envs, seed=seed, **SIZES).task


def actions(num_envs: int) -> dict:
    return {"ugv": np.random.default_rng(0).uniform(-1, 1, (num_envs, N_UGVS, 2))}


def _process_ms(seed: int, start, results) -> None:
    task, act = make_task(NUM_ENVS // 2, seed), actions(NUM_ENVS // 2)
    task.step(act)
    start.wait()  # both processes time the same seconds
    results.put(ms_per_call(lambda: task.step(act), STEPS))


def two_processes_ms() -> float:
    """ms per step of the slower of two processes stepping 512 envs each at the same time."""
    ctx = mp.get_context("spawn")
    start, results = ctx.Barrier(2), ctx.Queue()
    workers = [ctx.Process(target=_process_ms, args=(seed, start, results)) for seed in (0, 1)]
    for w in workers:
        w.start()
    times = [results.get() for _ in workers]
    for w in workers:
        w.join()
    return max(times)


def main() -> None:
    argparse.ArgumentParser(description=__doc__.split("\n")[0]).parse_args()
    from torchrl.envs import ParallelEnv

    torch.set_num_threads(1)
    whole, halves = make_task(NUM_ENVS, 0), [make_task(NUM_ENVS // 2, seed) for seed in (0, 1)]
    act, half_act = actions(NUM_ENVS), actions(NUM_ENVS // 2)
    with ThreadPoolExecutor(2) as pool:
        steps = best_of_interleaved({
            "one task of 1024 envs": lambda: ms_per_call(lambda: whole.step(act), STEPS),
            "two tasks of 512 envs, one after the other": lambda: ms_per_call(
                lambda: [task.step(half_act) for task in halves], STEPS),
            "two tasks of 512 envs on two threads": lambda: ms_per_call(
                lambda: list(pool.map(lambda task: task.step(half_act), halves)), STEPS),
            "two tasks of 512 envs in two processes (no communication; the slower one)": two_processes_ms,
        }, ROUNDS, key=min)
    single = UGVEnv(num_envs=NUM_ENVS, seed=0, **SIZES)
    parallel = ParallelEnv(2, [partial(UGVEnv, num_envs=NUM_ENVS // 2, seed=seed, **SIZES) for seed in (0, 1)],
                           mp_start_method="spawn", num_threads=1)
    rollouts = best_of_interleaved({
        "`UGVEnv(num_envs=1024).rollout`": lambda: rollout_rate(single, N_UGVS, ROLLOUT_STEPS),
        "`ParallelEnv(2, UGVEnv(num_envs=512)).rollout`": lambda: rollout_rate(parallel, N_UGVS, ROLLOUT_STEPS),
    }, ROUNDS)
    parallel.close()
    torch.set_num_threads(1)  # ParallelEnv.close() raises it (it ran at 1), and machine() reports it
    first = steps["one task of 1024 envs"]
    table = "\n".join([
        "| numpy task step, 1024 envs in all | ms per step | speed-up |", "|---|---:|---:|",
        *(f"| {k} | {v:.2f} | {first / v:.2f}x |" for k, v in steps.items()), "",
        "| TorchRL rollout, 1024 envs in all | agent-steps/s |", "|---|---:|",
        *(f"| {k} | {v:,.0f} |" for k, v in rollouts.items())])
    print(f"Machine: {machine()}.\n\n{table}")


if __name__ == "__main__":
    main()

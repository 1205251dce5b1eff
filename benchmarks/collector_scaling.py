"""Multi-process collection (``collector_workers``, TorchRL's ``MultiSyncCollector``): MAPPO's
frames per second on the fast preset's UGV env with 1, 2, 4 and 8 collector processes, the
256 envs split evenly between them, so every row trains on batches of the same shape; then
asynchronous collection (``async_collection``: one worker collects while the learner trains)
against collection in the learner's process, at 256 and 1,024 envs.

Usage: ``python benchmarks/collector_scaling.py [--workers 1,2,4,8] [--frames 196608] [--docs]``
(``--docs`` writes its section of docs/benchmarks.md). The first batch of each row (the workers
starting) is left out of its rates.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.learning import presets  # noqa: E402
from benchmarks.report import machine, update_section  # noqa: E402
from meancrft_rl.algos import MAPPO, BaseCallback  # noqa: E402
from meancrft_rl.envs import UGVEnv  # noqa: E402

TOTAL_ENVS = 256


class Timer(BaseCallback):
    """Collection time (from the end of one iteration to the next batch) and update time, after
    the first batch."""

    def _on_training_start(self, total_timesteps):
        self.collect = self.train = 0.0
        self.frames = self.batches = 0
        self._mark = time.perf_counter()

    def _on_batch(self, batch):
        now = time.perf_counter()
        if self.batches:
            self.collect += now - self._mark
            self.frames += batch.numel()
        self.batches += 1
        self._mark = now

    def _on_iteration_end(self):
        now = time.perf_counter()
        if self.batches > 1:
            self.train += now - self._mark
        self._mark = now


def measure(workers: int, frames: int, asynchronous: bool = False, envs: int = TOTAL_ENVS) -> dict:
    hyper = presets("mappo", "ugv")[0]
    env = UGVEnv(num_envs=envs // workers, n_ugvs=2, n_targets=2, n_obstacles=3, n_terrain=1, seed=0)
    model = MAPPO(env, "ugv", collector_workers=workers, async_collection=asynchronous, verbose=0, **hyper)
    timer = Timer()
    model.learn(frames, callback=timer)
    return {"workers": workers, "collect_fps": timer.frames / timer.collect,
            "train_fps": timer.frames / (timer.collect + timer.train)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--workers", default="1,2,4,8")
    parser.add_argument("--frames", type=int, default=24 * 8192)
    parser.add_argument("--docs", action="store_true")
    args = parser.parse_args()
    torch.set_num_threads(1)
    rows = []
    for workers in (int(w) for w in args.workers.split(",")):
        rows.append(measure(workers, args.frames))
        print(rows[-1], flush=True)
    base = rows[0]
    lines = [
        "## Multi-process collection (`collector.workers`)", "",
        f"`python benchmarks/collector_scaling.py --workers {args.workers} --frames {args.frames} --docs` on {machine()}, "
        f"{os.cpu_count()} cores visible. MAPPO (fast preset) on the UGV env (2 UGVs, 2 targets, 3 obstacles), "
        f"{TOTAL_ENVS} envs split evenly over the workers; the first batch (workers starting) is left out. "
        "Collection: frames per second of the collector alone (the workers' steps and policy, and the batch's way "
        "back); training: with MAPPO's updates in the main process.", "",
        "| workers | envs per worker | collection frames/s | x one process | training frames/s | x one process |",
        "|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(f"| {r['workers']} | {TOTAL_ENVS // r['workers']} | {r['collect_fps']:,.0f} | "
                     f"{r['collect_fps'] / base['collect_fps']:.2f} | {r['train_fps']:,.0f} | "
                     f"{r['train_fps'] / base['train_fps']:.2f} |")
    lines += ["", f"Asynchronous collection (`collector.asynchronous`, one worker) against collection in the learner's "
              f"process, MAPPO's {presets('mappo', 'ugv')[0]['frames_per_batch']:,} frames per batch (training frames/s: "
              "collection, or waiting for it, and updates):", "",
              "| envs | synchronous | asynchronous | x synchronous |", "|---:|---:|---:|---:|"]
    for envs in (TOTAL_ENVS, 1024):
        sync, overlapped = measure(1, args.frames, envs=envs), measure(1, args.frames, asynchronous=True, envs=envs)
        print(envs, sync, overlapped, flush=True)
        lines.append(f"| {envs} | {sync['train_fps']:,.0f} | {overlapped['train_fps']:,.0f} | "
                     f"{overlapped['train_fps'] / sync['train_fps']:.2f} |")
    table = "\n".join(lines)
    print(table)
    if args.docs:
        update_section("collector_scaling", table)


if __name__ == "__main__":
    main()

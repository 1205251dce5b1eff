"""Training throughput on the 3-UGV ``UGVEnv`` (256 envs): env frames per second including
updates, and where the time goes (collection vs gradient updates).

Usage: ``python benchmarks/training_throughput.py`` (writes its section of docs/benchmarks.md).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.learning import presets  # noqa: E402
from benchmarks.report import machine, update_section  # noqa: E402
from meancrft_rl.algos import MADDPG, MAPPO, BaseCallback  # noqa: E402
from meancrft_rl.pipeline import imitation_teacher  # noqa: E402
from meancrft_rl.envs import UGVEnv  # noqa: E402

PAPER_NETWORKS = dict(critic="multi_head", hidden=(64, 64), actor_param_penalty=0.0)
"""The paper's 64-64 networks as this row measured them, before ``MADDPGConfig.paper()`` took one
critic per agent (``critic="per_agent"``): one multi-head critic, no pre-tanh penalty."""
PAPER_MAPPO = dict(lr=7e-4, epochs=10)
"""The paper's MAPPO as this row measured it: its learning rate and 10 epochs on the feed-forward
networks of the defaults (``MAPPOConfig.paper()`` also has the GRU, chunks of 10 and one minibatch)."""
ONE_UPDATE_PER_100_FRAMES = dict(frames_per_batch=2560, gradient_steps=25, warmup_frames=0)

CASES = {
    "MAPPO (algo=mappo preset: 4 epochs)": (MAPPO, presets("mappo", "ugv")[0], 300_000),
    "MAPPO (algo=mappo_imitation preset: 4 epochs, imitating the scripted controller)": (
        MAPPO, presets("mappo_imitation", "ugv")[0], 300_000),
    "MAPPO (paper: 10 epochs)": (MAPPO, PAPER_MAPPO, 200_000),
    "MADDPG (paper networks: 64-64, multi-head critic; 1 update of batch 1024 per 100 frames)": (
        MADDPG, dict(presets("maddpg", "ugv")[0], **PAPER_NETWORKS, **ONE_UPDATE_PER_100_FRAMES), 100_000),
    "MADDPG (algo=maddpg preset networks: 128-128, agent-centric critic; 1 update per 100 frames)": (
        MADDPG, dict(presets("maddpg", "ugv")[0], **ONE_UPDATE_PER_100_FRAMES), 50_000),
    "MADDPG (algo=maddpg preset: 8 updates per 1024 frames)": (MADDPG, dict(presets("maddpg", "ugv")[0], warmup_frames=0), 100_000),
    "MADDPG (algo=maddpg preset, imitating the scripted controller)": (
        MADDPG, dict(presets("maddpg", "ugv")[0], warmup_frames=0, imitation_coef=1.0), 100_000),
}


class Timer(BaseCallback):
    """Splits wall time into collection (before ``on_batch``) and updates (until ``on_iteration_end``)."""

    def _on_training_start(self, total_timesteps):
        self.collect = self.train = 0.0
        self.updates = 0
        self._mark = time.perf_counter()

    def _on_batch(self, batch):
        now = time.perf_counter()
        self.collect += now - self._mark
        self._mark = now

    def _on_update(self, losses):
        self.updates += 1

    def _on_iteration_end(self):
        now = time.perf_counter()
        self.train += now - self._mark
        self._mark = now


def main() -> None:
    argparse.ArgumentParser(description=__doc__.split("\n")[0]).parse_args()
    torch.set_num_threads(1)
    rows = ["| algorithm | env frames | frames/s (with updates) | collection % | updates % | ms per update |",
            "|---|---:|---:|---:|---:|---:|"]
    for name, (algo, hyper, frames) in CASES.items():
        env = UGVEnv(num_envs=256, n_ugvs=3, n_targets=3, n_obstacles=3, seed=0)
        model = algo(env, "ugv", seed=0, verbose=0, teacher=imitation_teacher(env, "ugv", hyper), **hyper)
        model.learn(model.frames_per_batch)  # warm-up: first allocations, buffer
        timer = Timer()
        start = time.perf_counter()
        model.learn(frames, callback=timer)
        wall = time.perf_counter() - start
        total = timer.collect + timer.train
        rows.append(f"| {name} | {frames:,} | {frames / wall:,.0f} | {100 * timer.collect / total:.0f} | "
                    f"{100 * timer.train / total:.0f} | {1e3 * timer.train / max(timer.updates, 1):.1f} |")
        print(rows[-1], flush=True)
    table = "\n".join(rows)
    update_section("training_throughput", (
        "## Training throughput (UGVEnv, 3 UGVs, 3 targets, 3 obstacles, 256 envs)\n\n"
        f"Command: `python benchmarks/training_throughput.py`. Machine: {machine()}. Collection is TorchRL's "
        "`Collector` stepping the env with the exploration policy; updates include sampling, loss, backward and "
        "optimizer steps (and GAE for MAPPO).\n\n" + table + "\n"))


if __name__ == "__main__":
    main()

"""Scripted rollout of the training environments: metrics, a picture and a GIF of each.

``python rollout.py`` evaluates the scripted potential-field controller on ``UGVEnv`` and
``UAVEnv`` (their defaults) over fresh episodes, prints a table and writes under
``runs/<date>/<time>/``: ``summary.json``, ``<env>_state.png`` and ``<env>_episode.gif``.
"""

from __future__ import annotations

import argparse
import json
import logging
import time
from datetime import datetime
from pathlib import Path

import torch

from ..envs import UAVEnv, UGVEnv
from ..envs.render import EpisodeRecorder, save_png, trails_from_frames
from ..evaluation import collect_episodes, summarise
from ..io import atomic_write_text
from ..policies import ScriptedPolicy

log = logging.getLogger("meancrft_rl.rollout")


class FirstEpisode:
    """An ``on_step`` hook that records env 0 until its first episode ends."""

    def __init__(self, task):
        self.recorder = EpisodeRecorder(task)
        self.recorder.record()
        self.over = False

    def __call__(self, td) -> None:
        if not self.over:
            self.recorder.record()
            self.over = bool(td["next", "done"][0])


def run(out: Path, episodes: int, seed: int) -> dict[str, dict[str, float]]:
    summaries = {}
    for name, make in (("ugv", UGVEnv), ("uav", UAVEnv)):
        env = make(num_envs=episodes, seed=seed)
        first = FirstEpisode(env.task)
        start = time.perf_counter()
        stats = summarise(collect_episodes(env, ScriptedPolicy(env, env.groups[0]), episodes, on_step=first))
        stats["seconds"] = round(time.perf_counter() - start, 3)
        summaries[f"{name}_env"] = stats
        recorder = first.recorder
        recorder.save_gif(out / f"{name}_episode.gif")
        frames = recorder.frames
        save_png(out / f"{name}_state.png", frames[len(frames) // 2], env.task.physics, half_size=recorder.half_size,
                 zones=recorder.zones, trails=trails_from_frames(frames[: len(frames) // 2 + 1]),
                 title=f"{make.__name__}, scripted policy")
    atomic_write_text(out / "summary.json", json.dumps(summaries, indent=2))
    return summaries


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description="Scripted rollout of UGVEnv and UAVEnv with pictures.")
    parser.add_argument("--episodes", type=int, default=500, help="fresh episodes per environment (default 500)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None, help="output folder (default runs/<date>/<time>)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be positive, got {args.episodes}")
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    torch.set_num_threads(args.threads)
    now = datetime.now()
    out = args.out or Path("runs") / now.strftime("%Y-%m-%d") / now.strftime("%H-%M-%S")
    summaries = run(out, args.episodes, args.seed)
    keys = ("episodes", "success_rate", "collisions_per_1k", "mean_steps", "targets_reached_rate", "uavs_lost_per_episode", "seconds")
    print("| env | " + " | ".join(keys) + " |")
    print("|---|" + "---:|" * len(keys))
    for name, stats in summaries.items():
        print(f"| {name} | " + " | ".join(f"{stats[k]:g}" for k in keys) + " |")
    print(f"wrote {out}/summary.json, ugv_state.png, ugv_episode.gif, uav_state.png, uav_episode.gif")


if __name__ == "__main__":
    main()

"""Scripted rollout of the training environments: metrics, a picture and a GIF of each (Hydra).

``python rollout.py`` (or ``meancrft-rollout``) evaluates the scripted potential-field
controller on ``UGVEnv`` and ``UAVEnv`` (their defaults) over ``episodes`` fresh episodes, prints
a table and writes to its run folder (``runs/<date>/<time>/``, ``hydra.run.dir=`` to change):
``summary.json``, ``<env>_state.png`` and ``<env>_episode.gif``.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from ..envs import UAVEnv, UGVEnv
from ..evaluation import collect_episodes
from ..io import atomic_write_text
from ..metrics import task_metrics
from ..policies import ScriptedPolicy
from ..viz import EpisodeRecorder, save_png, trails_from_frames

TABLE_KEYS = ("episodes", "success_rate", "collisions_per_1k", "mean_steps", "accuracy", "uavs_lost", "seconds")


def record_episode(env, policy) -> EpisodeRecorder:
    """Env 0's states through one episode from a fresh reset: the reset state, then one frame per step."""
    recorder = EpisodeRecorder(env.task)
    # After the reset: the state before it belongs to another scenario.
    collect_episodes(env, policy, 1, on_reset=lambda td: recorder.record(), on_step=lambda td: recorder.record())
    return recorder


def run(cfg: DictConfig, out: Path) -> dict[str, dict[str, float]]:
    """Evaluate, write ``summary.json`` and each env's PNG and GIF to ``out``; returns the summaries."""
    if cfg.episodes < 1:
        raise ValueError(f"episodes must be positive, got {cfg.episodes}")
    torch.set_num_threads(int(cfg.threads))
    out.mkdir(parents=True, exist_ok=True)
    summaries = {}
    for name, make in (("ugv", UGVEnv), ("uav", UAVEnv)):
        env = make(num_envs=cfg.episodes, seed=cfg.seed)
        start = time.perf_counter()
        stats = task_metrics(collect_episodes(env, ScriptedPolicy(env, env.groups[0]), cfg.episodes))
        stats["seconds"] = round(time.perf_counter() - start, 3)
        summaries[f"{name}_env"] = stats
        # The pictures: one more episode, in an env of its own so that its first frame is its reset.
        media_env = make(num_envs=1, seed=cfg.seed)
        recorder = record_episode(media_env, ScriptedPolicy(media_env, media_env.groups[0]))
        recorder.save_gif(out / f"{name}_episode.gif")
        frames = recorder.frames
        middle = len(frames) // 2
        save_png(out / f"{name}_state.png", frames[middle], recorder.physics, half_size=recorder.half_size,
                 zones=recorder.zones, trails=trails_from_frames(frames[:middle + 1]),
                 title=f"{make.__name__}, scripted policy")
    atomic_write_text(out / "summary.json", json.dumps(summaries, indent=2))
    return summaries


def table(summaries: dict[str, dict[str, float]]) -> str:
    """The summaries as a markdown table, one row per env."""
    lines = ["| env | " + " | ".join(TABLE_KEYS) + " |", "|---|" + "---:|" * len(TABLE_KEYS)]
    def cell(value):
        return f"{value['total']:g}" if isinstance(value, dict) else f"{value:g}"  # collisions: their total

    lines += [f"| {name} | " + " | ".join(cell(stats[k]) for k in TABLE_KEYS) + " |" for name, stats in summaries.items()]
    return "\n".join(lines)


def main() -> None:
    """``meancrft-rollout`` / ``python rollout.py``: Hydra composes ``conf/rollout.yaml``, :func:`run` rolls out."""
    from . import schema

    schema.register()
    schema.require_launcher(sys.argv[1:])
    _hydra_main()


@hydra.main(version_base="1.3", config_path="../conf", config_name="rollout")
def _hydra_main(cfg: DictConfig) -> None:
    out = Path(HydraConfig.get().runtime.output_dir)
    print(table(run(cfg, out)))
    print(f"wrote {out}/summary.json, ugv_state.png, ugv_episode.gif, uav_state.png, uav_episode.gif")

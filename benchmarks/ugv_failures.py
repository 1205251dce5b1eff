"""Why a trained UGV model fails its training task: collisions or timeouts, and where it stood.

    python benchmarks/ugv_failures.py --run runs/results/maddpg_seed0 [--episodes 1000]

The run's UGV model drives, deterministically, fresh episodes of the run's own UGV arena
(``env.ugv`` of its ``config.yaml``; seed 123, never used in training). Prints the success rate,
the episodes with a real collision, and for the timed-out ones how many UGVs still holding a
target stalled (moved less than 2 m over the last 50 steps), how many of those chattered (more
than 10 m of path over those steps), and their gaps to the target and to the nearest obstacle.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from meancrft_rl.algos import load_model  # noqa: E402
from meancrft_rl.cli.schema import kwargs_of  # noqa: E402
from meancrft_rl.envs import UGVEnv  # noqa: E402
from meancrft_rl.world import RewardConfig, UGVTask  # noqa: E402
from meancrft_rl.world.geometry import norm, pairwise  # noqa: E402

WINDOW, STALL_METRES, CHATTER_METRES = 50, 2.0, 10.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--run", required=True, help="a train.py run directory (ugv_model.pt, config.yaml)")
    parser.add_argument("--episodes", type=int, default=1000)
    args = parser.parse_args()
    torch.set_num_threads(1)
    env_cfg = kwargs_of(OmegaConf.load(Path(args.run) / "config.yaml").env.ugv)
    reward = RewardConfig(**env_cfg.pop("reward"))
    scenario = UGVEnv.scenario(**env_cfg).validate()
    task = UGVTask(scenario, reward, num_envs=args.episodes, max_steps=env_cfg["max_steps"], seed=123)
    model = load_model(Path(args.run) / "ugv_model.pt")

    observation, ended = task.reset(), np.zeros(args.episodes, bool)
    final, trail = {}, []
    for _ in range(task.max_steps):
        trail = (trail + [task.state.ugv_pos.copy()])[-(WINDOW + 1):]
        step = task.step({"ugv": model.predict(observation["ugv"])}, with_reward=False)
        observation = step.observation
        new = (step.terminated | step.truncated) & ~ended
        for k in ("success", "targets_reached", "targets_total", "collisions_ugv_ugv", "collisions_ugv_obstacle",
                  "collisions_ugv_terrain"):
            final.setdefault(k, np.zeros_like(step.info[k]))[new] = step.info[k][new]
        ended |= new
        if ended.all():
            break
    s = task.state
    collided = (final["collisions_ugv_ugv"] + final["collisions_ugv_obstacle"] + final["collisions_ugv_terrain"]) > 0
    timeout = final["targets_reached"] < final["targets_total"]
    print(f"success {final['success'].mean():.3f}; episodes with a real collision {collided.sum()}, "
          f"timed out {timeout.sum()} of {args.episodes}")
    trail = np.array(trail)
    moved = norm(trail[-1] - trail[0])
    path = norm(np.diff(trail, axis=0)).sum(axis=0)
    stuck = timeout[:, None] & (s.ugv_target >= 0) & (moved < STALL_METRES)
    print(f"UGVs of timed-out episodes still holding a target: {(timeout[:, None] & (s.ugv_target >= 0)).sum()}, "
          f"stalled {stuck.sum()}, of which chattering {(stuck & (path > CHATTER_METRES)).sum()}")
    if stuck.any():
        p = task.physics
        target = np.take_along_axis(s.ground_pos, np.maximum(s.ugv_target, 0)[..., None], axis=1)
        to_target = norm(target - s.ugv_pos) - p.ugv_radius - p.target_radius
        to_obstacle = np.where(s.obstacle_valid[:, None], pairwise(s.ugv_pos, s.obstacle_pos)[1], np.inf).min(-1)
        to_obstacle = to_obstacle - p.ugv_radius - p.obstacle_radius
        for name, gap in (("target", to_target), ("nearest obstacle", to_obstacle)):
            print(f"stalled UGVs' gap to the {name} (m): 10/50/90% "
                  + " / ".join(f"{v:.1f}" for v in np.percentile(gap[stuck], [10, 50, 90])))


if __name__ == "__main__":
    main()

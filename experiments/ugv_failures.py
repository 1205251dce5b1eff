"""Why a trained UGV model fails its training task: collisions or timeouts, and where it stood.

    python experiments/ugv_failures.py --run runs/results/maddpg_seed0 [--episodes 1000]
    python experiments/ugv_failures.py --model benchmarks/results/maddpg_ugv_seed0/best_model.pt [--recovery]

The run's UGV model (or ``--model``, in the ``env=fast`` preset's UGV arena, the learning
benchmark's task) drives, deterministically, fresh episodes of the run's own UGV arena
(``env.ugv`` of its ``config.yaml``; seed 123, never used in training). Prints the success rate,
the episodes with a real collision, and for the timed-out ones how many UGVs still holding a
target stalled (moved less than 2 m over the last 50 steps), how many of those chattered (more
than 10 m of path over those steps), their gaps to the target, the nearest obstacle and the
nearest rough terrain, and how many stood before a *pass*: an obstacle and a terrain patch both
within 5 m and ahead (toward the target). With ``--recovery`` the model drives as the mission's
``recovering`` controller does: the scripted controller takes over a stalled UGV for a while
(``meancrft_rl.mission.controllers.StallRecovery``, default settings).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from meancrft_rl.algos import load_model  # noqa: E402
from meancrft_rl.cli.schema import kwargs_of  # noqa: E402
from meancrft_rl.envs import UGVEnv  # noqa: E402
from meancrft_rl.mission.controllers import ModelController, ScriptedController, StallRecovery  # noqa: E402
from meancrft_rl.world import RewardConfig, UGVTask  # noqa: E402
from meancrft_rl.world.geometry import nearest, norm, pairwise  # noqa: E402

WINDOW, STALL_METRES, CHATTER_METRES = 50, 2.0, 10.0
PASS_METRES, AHEAD_COSINE = 5.0, 0.3


def gap_and_direction(position: np.ndarray, discs: np.ndarray, valid: np.ndarray, touch: float) -> tuple:
    """Gap ``[B, n]`` to the nearest valid disc and the unit direction ``[B, n, 2]`` toward it."""
    offset, dist = pairwise(position, discs)
    index, dist = nearest(dist, valid[:, None])
    direction = np.take_along_axis(offset, index[..., None, None], axis=2)[:, :, 0]
    return dist - touch, direction / np.maximum(norm(direction), 1e-9)[..., None]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--run", help="a train.py run directory (ugv_model.pt, config.yaml)")
    source.add_argument("--model", help="a UGV model file, driven in the env=fast preset's UGV arena")
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--recovery", action="store_true", help="the scripted controller takes over stalled UGVs")
    args = parser.parse_args()
    torch.set_num_threads(1)
    config = OmegaConf.load(Path(args.run) / "config.yaml" if args.run else ROOT / "conf" / "env" / "fast.yaml")
    env_cfg = kwargs_of(config.env.ugv if args.run else config.ugv)
    reward = RewardConfig(**env_cfg.pop("reward"))
    scenario = UGVEnv.scenario(**env_cfg).validate()
    task = UGVTask(scenario, reward, num_envs=args.episodes, max_steps=env_cfg["max_steps"], seed=123)
    model = ModelController(load_model(Path(args.run) / "ugv_model.pt" if args.run else args.model))
    if args.recovery:
        layout, p = task.layouts["ugv"], task.physics
        model = StallRecovery(model, ScriptedController(layout), layout, p.ugv_max_speed, p.dt)

    observation, ended = task.reset(), np.zeros(args.episodes, bool)
    final, trail = {}, []
    for _ in range(task.max_steps):
        trail = (trail + [task.state.ugv_pos.copy()])[-(WINDOW + 1):]
        step = task.step({"ugv": model(observation["ugv"])}, with_reward=False)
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
        heading = (target - s.ugv_pos) / np.maximum(norm(target - s.ugv_pos), 1e-9)[..., None]
        to_obstacle, toward_obstacle = gap_and_direction(s.ugv_pos, s.obstacle_pos, s.obstacle_valid,
                                                         p.ugv_radius + p.obstacle_radius)
        to_terrain, toward_terrain = gap_and_direction(s.ugv_pos, s.terrain_pos, s.terrain_valid,
                                                       p.ugv_radius + p.terrain_radius)
        for name, gap in (("target", to_target), ("nearest obstacle", to_obstacle), ("nearest rough terrain", to_terrain)):
            print(f"stalled UGVs' gap to the {name} (m): 10/50/90% "
                  + " / ".join(f"{v:.1f}" for v in np.percentile(gap[stuck], [10, 50, 90])))

        def ahead(gap, direction):
            return (gap < PASS_METRES) & ((direction * heading).sum(-1) > AHEAD_COSINE)

        at_pass = stuck & ahead(to_obstacle, toward_obstacle) & ahead(to_terrain, toward_terrain)
        print(f"stalled before a pass (an obstacle and rough terrain both within {PASS_METRES:.0f} m, ahead): "
              f"{at_pass.sum()} of {stuck.sum()}")


if __name__ == "__main__":
    main()

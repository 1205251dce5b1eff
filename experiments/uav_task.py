"""Can the UAV task be solved? The learning benchmark's UAV task with each UAV's first target
within the battery's round trip (the default) and anywhere in the zone (``target_reach=inf``),
then the cells of the paper-scale UAV table (``benchmarks/count_invariance.py --group uav``).

    python experiments/uav_task.py [--episodes 500]

Prints, per setting, the share of episodes whose first targets all lie within
``World.launch_reach`` of their UAV at take-off, the scripted controller's success rate and, in
the default setting, that of the shipped fast-preset UAV models (``meancrft_rl.zoo``: ``mappo``,
``maddpg``); per cell, the success rate of the scripted controller and of the shipped
``mappo_paper_scale`` UAV model (150-step limit, as the benchmark's) with how its failed
episodes failed, and the share of episodes where a UGV touched an obstacle.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.count_invariance import GROUPS  # noqa: E402
from benchmarks.learning import make_env  # noqa: E402
from meancrft_rl import zoo  # noqa: E402
from meancrft_rl.algos import evaluate_policy, load_model  # noqa: E402
from meancrft_rl.evaluation import collect_episodes  # noqa: E402
from meancrft_rl.metrics import task_metrics  # noqa: E402
from meancrft_rl.policies import ScriptedPolicy  # noqa: E402


def shipped_episodes(name: str, make, seed: int, episodes: int) -> dict:
    """The per-episode results of the shipped model ``name``'s UAV network on ``episodes``
    episodes of ``make()`` (seeded ``seed`` after loading, which restores the training env's
    random state)."""
    env = make()
    model = load_model(zoo.path(name) / "uav_model.pt", env=env, verbose=0)
    env.set_seed(seed)
    return evaluate_policy(model, env, n_eval_episodes=episodes, return_episodes=True)[1]


def failures(episodes: dict) -> str:
    """How the failed episodes failed: a UAV lost (its battery ran out in the air), a collision
    of a UAV with another or with an obstacle (an episode may count in both)."""
    failed = episodes["success"] < 0.5
    lost = (episodes["uavs_lost"] > 0) & failed
    collided = ((episodes["collisions_uav_uav"] + episodes["collisions_uav_obstacle"]) > 0) & failed
    return f"{int(failed.sum())} failed: {int(lost.sum())} lost a UAV, {int(collided.sum())} had a UAV collision"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--episodes", type=int, default=500)
    args = parser.parse_args()
    torch.set_num_threads(1)
    for label, reach in (("within the round trip (default)", None), ("anywhere in the zone (inf)", math.inf)):
        env = make_env("uav", args.episodes, 2000, target_reach=reach)
        in_reach, _ = env.task.world.targets_in_reach()
        feasible = float(in_reach.all(axis=1).mean())
        success = task_metrics(collect_episodes(env, ScriptedPolicy(env, "uav"), args.episodes))["success_rate"]
        print(f"{label}: episodes with every first target in reach {feasible:.3f}, scripted success {success:.3f}")
        if reach is None:
            shipped = {name: shipped_episodes(name, lambda: make_env("uav", args.episodes, 2000), 2000, args.episodes)
                       for name in ("mappo", "maddpg")}
            print("  shipped models: " + ", ".join(f"{name} {e['success'].mean():.3f}" for name, e in shipped.items()))
    env_class, cells, _ = GROUPS["uav"]
    for ((n_ugvs, n_uavs), radius), kwargs in cells.items():
        def make():
            return env_class(num_envs=args.episodes, seed=10_000, max_steps=150, **kwargs)
        env = make()
        episodes = collect_episodes(env, ScriptedPolicy(env, "uav"), args.episodes)
        success = task_metrics(episodes)["success_rate"]
        pinned = float((episodes["collisions_ugv_obstacle"] > 0).mean())
        learned = shipped_episodes("mappo_paper_scale", make, 10_000, args.episodes)
        print(f"{n_ugvs} UGVs, {n_uavs} UAVs, R = {radius:g} m: scripted success {success:.3f}, shipped "
              f"mappo_paper_scale {learned['success'].mean():.3f} ({failures(learned)}); episodes where a UGV "
              f"touched an obstacle {pinned:.3f}")


if __name__ == "__main__":
    main()

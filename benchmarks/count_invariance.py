"""UGV success at the paper's vehicle and entity counts: the fixed-slot MLP against the deep-set
network (``MAPPO(network="set")``).

    python benchmarks/count_invariance.py [--frames 1000000] [--seeds 0,1,2] [--docs]

Each variant trains MAPPO (the ``algo=mappo`` preset's UGV stage) with 2 UGVs at R = 25 m, on
the fast preset's one count (2 targets, 3 obstacles, 1 terrain patch) or on the paper's entity
ranges (targets 1-6, obstacles 1-6, terrain 0-2 drawn per episode), the set network also
across 1, 2 and 4 UGVs (``set_env`` to the next count every 8 batches), then flies 500 fresh
episodes in each cell of the paper-scale issue's UGV table: 1, 2 and 4 UGVs, R = 25 m with 1-6
obstacles and R = 10 m with 1-3 (targets 1-6, terrain 0-2). A 10 m zone holds the targets; the
vehicles start and the obstacles lie in a 20 m arena around it (``arena_radius``: a 12 m one, the
least that holds a 3 m obstacle, places fewer than half of the 1-3 obstacles asked for, a 20 m one
about all of them, ``docs/environments.md``). A model is loaded into each cell's
env as it is: the MLP acts only where the layout is the one it trained on; the set network acts
everywhere, at agent counts it never trained on (zero-shot).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.learning import presets, reward_changes  # noqa: E402
from benchmarks.report import machine, mean_with_ci, rate_with_ci, update_section  # noqa: E402
from meancrft_rl.algos import MAPPO, evaluate_policy  # noqa: E402
from meancrft_rl.envs import UGVEnv  # noqa: E402
from meancrft_rl.world import RewardConfig  # noqa: E402

ONE_COUNT = dict(n_ugvs=2, n_targets=2, n_obstacles=3, n_terrain=1, zone_radius=25.0)
RANGES = dict(n_ugvs=2, n_targets=(1, 6), n_obstacles=(1, 6), n_terrain=(0, 2), zone_radius=25.0)
ACROSS_UGVS = dict(RANGES, n_ugvs=(1, 2, 4))  # a tuple of UGV counts: trained in turn
VARIANTS = {"MLP, one count": ("mlp", ONE_COUNT), "MLP, paper ranges": ("mlp", RANGES),
            "deep sets, one count": ("set", ONE_COUNT), "deep sets, paper ranges": ("set", RANGES),
            "deep sets, paper ranges, 1/2/4 UGVs": ("set", ACROSS_UGVS)}
CHUNK_BATCHES = 8
CELLS = [(n, radius, obstacles) for radius, obstacles in ((25.0, (1, 6)), (10.0, (1, 3))) for n in (1, 2, 4)]
ARENA = {25.0: None, 10.0: 20.0}  # zone radius -> arena radius
EPISODES = 500


def train(network: str, counts: dict, frames: int, seed: int, path: Path) -> float:
    hyper = presets("mappo", "ugv")[0]
    ugv_counts = counts["n_ugvs"] if isinstance(counts["n_ugvs"], tuple) else (counts["n_ugvs"],)
    reward = RewardConfig(**reward_changes("ugv"))
    envs = [UGVEnv(num_envs=256, seed=seed + 1000 * i, max_steps=100, reward=reward, **dict(counts, n_ugvs=n))
            for i, n in enumerate(ugv_counts)]
    started = time.perf_counter()
    model = MAPPO(envs[0], "ugv", seed=seed, network=network, verbose=0, **hyper)
    chunk = CHUNK_BATCHES * model.config.frames_per_batch
    while model.num_timesteps < frames:
        model.set_env(envs[model.num_timesteps // chunk % len(envs)])
        model.learn(min(chunk, frames - model.num_timesteps))
    model.save(path)
    return time.perf_counter() - started


def success(path: Path, env_kwargs: dict, seed: int):
    """The success rate on the cell's episodes; a string when the env or the model refuses the cell."""
    try:
        env = UGVEnv(num_envs=EPISODES, seed=10_000 + seed, max_steps=150, **env_kwargs)
    except ValueError as error:  # a start state the arena cannot hold
        return f"env refuses: {error}"
    try:
        model = MAPPO.load(path, env=env, verbose=0)
    except ValueError:  # a fixed-slot model in another layout
        return "cannot act (another layout)"
    return evaluate_policy(model, env, n_eval_episodes=EPISODES)["success_rate"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--frames", type=int, default=1_000_000)
    parser.add_argument("--seeds", default="0")
    parser.add_argument("--docs", action="store_true")
    args = parser.parse_args()
    torch.set_num_threads(1)
    seeds = [int(s) for s in args.seeds.split(",")]
    rates: dict = {}  # (variant, cell) -> [success per seed, or why the cell has none]
    minutes: dict = {}
    with tempfile.TemporaryDirectory() as scratch:
        for variant, (network, counts) in VARIANTS.items():
            for seed in seeds:
                path = Path(scratch) / f"{network}_{len(minutes)}_{seed}.pt"
                minutes.setdefault(variant, []).append(train(network, counts, args.frames, seed, path) / 60)
                home = dict(counts, n_ugvs=2)  # the 2-UGV env of its training
                rates.setdefault((variant, "train"), []).append(success(path, home, seed))
                for n, radius, obstacles in CELLS:
                    cell = dict(n_ugvs=n, n_targets=(1, 6), n_obstacles=obstacles, n_terrain=(0, 2), zone_radius=radius,
                                arena_radius=ARENA[radius])
                    rates.setdefault((variant, (n, radius, obstacles)), []).append(success(path, cell, seed))
                print({k: v for k, v in rates.items() if k[0] == variant}, flush=True)
    refusals = sorted({v[len("env refuses: "):] for values in rates.values() for v in values
                       if isinstance(v, str) and v.startswith("env refuses")})

    def cell(values):
        if isinstance(values[0], str):
            return "env refuses (below)" if values[0].startswith("env refuses") else values[0]
        return rate_with_ci(values[0], EPISODES) if len(values) == 1 else mean_with_ci(values)

    seeds_text = f"{len(seeds)} seed{'s' if len(seeds) > 1 else ''} ({args.seeds})"
    lines = [
        "## One network for every count (UGVs, deep sets against the fixed-slot MLP)", "",
        f"`python benchmarks/count_invariance.py --frames {args.frames} --seeds {args.seeds} --docs` on {machine()}. "
        f"MAPPO (`algo=mappo` preset) trained {args.frames:,} frames with 2 UGVs at R = 25 m, on one count (2 targets, "
        "3 obstacles, 1 terrain patch) or on the paper's entity ranges (targets 1-6, obstacles 1-6, terrain 0-2 drawn "
        f"per episode), or on those ranges with 1, 2 and 4 UGVs in turn (`set_env` every {CHUNK_BATCHES} batches), "
        f"{seeds_text}; success on {EPISODES} fresh episodes per cell (150-step limit; targets 1-6, terrain "
        "0-2; the R = 10 m zone lies in a 20 m arena, `arena_radius`). One seed: the 95% Wilson interval over episodes; several: the mean and its 95% t-interval over seeds. "
        "Training minutes per run: " + ", ".join(f"{v} {sum(m) / len(m):.1f}" for v, m in minutes.items()) + ".", "",
        "| UGVs | zone R (arena) | obstacles | " + " | ".join(VARIANTS) + " |",
        "|---:|---:|---|" + "---|" * len(VARIANTS),
        "| 2 | 25 | its training env (2 UGVs) | " + " | ".join(cell(rates[v, "train"]) for v in VARIANTS) + " |",
    ]
    for n, radius, obstacles in CELLS:
        arena = "" if ARENA[radius] is None else f" ({ARENA[radius]:.0f})"
        lines.append(f"| {n} | {radius:.0f}{arena} | {obstacles[0]}-{obstacles[1]} | "
                     + " | ".join(cell(rates[v, (n, radius, obstacles)]) for v in VARIANTS) + " |")
    if refusals:
        lines += ["", "The env refuses: " + "; ".join(refusals) + "."]
    table = "\n".join(lines)
    print(table)
    if args.docs:
        update_section("count_invariance", table)


if __name__ == "__main__":
    main()

"""UGV success at the paper's vehicle and entity counts: the fixed-slot MLP against the deep-set
network (``MAPPO(network="set")``), both trained on the fast preset's one count.

    python benchmarks/count_invariance.py [--frames 1000000] [--seeds 0,1,2] [--docs]

Each network trains MAPPO (the ``algo=mappo`` preset's UGV stage) on ``UGVEnv`` with 2 UGVs, 2
targets, 3 obstacles and 1 terrain patch (R = 25 m), then flies 500 fresh episodes in each cell of
the paper-scale issue's UGV table: 1, 2 and 4 UGVs, R = 25 m with 1-6 obstacles and R = 10 m
with 1-3, targets 1-6 and terrain 0-2 drawn per episode (the paper's table). The MLP reads
only the layout it was trained on, so outside that count it has no row; the set network is
loaded into each cell's env as it is (zero-shot: it never trained on those counts).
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

TRAIN = dict(n_ugvs=2, n_targets=2, n_obstacles=3, n_terrain=1, zone_radius=25.0)
CELLS = [(n, radius, obstacles) for radius, obstacles in ((25.0, (1, 6)), (10.0, (1, 3))) for n in (1, 2, 4)]
EPISODES = 500


def train(network: str, frames: int, seed: int, path: Path) -> float:
    hyper = presets("mappo", "ugv")[0]
    env = UGVEnv(num_envs=256, seed=seed, max_steps=100, reward=RewardConfig(**reward_changes("ugv")), **TRAIN)
    started = time.perf_counter()
    MAPPO(env, "ugv", seed=seed, network=network, verbose=0, **hyper).learn(frames).save(path)
    return time.perf_counter() - started


def success(path: Path, env_kwargs: dict, seed: int) -> float:
    env = UGVEnv(num_envs=EPISODES, seed=10_000 + seed, max_steps=150, **env_kwargs)
    return evaluate_policy(MAPPO.load(path, env=env, verbose=0), env, n_eval_episodes=EPISODES)["success_rate"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--frames", type=int, default=1_000_000)
    parser.add_argument("--seeds", default="0")
    parser.add_argument("--docs", action="store_true")
    args = parser.parse_args()
    torch.set_num_threads(1)
    seeds = [int(s) for s in args.seeds.split(",")]
    rates: dict = {}  # (network, cell) -> [success per seed]
    refusals: set = set()
    minutes: dict = {}
    with tempfile.TemporaryDirectory() as scratch:
        for network in ("mlp", "set"):
            for seed in seeds:
                path = Path(scratch) / f"{network}_{seed}.pt"
                minutes.setdefault(network, []).append(train(network, args.frames, seed, path) / 60)
                rates.setdefault((network, "train"), []).append(success(path, dict(TRAIN), seed))
                if network == "set":
                    for n, radius, obstacles in CELLS:
                        cell = dict(n_ugvs=n, n_targets=(1, 6), n_obstacles=obstacles, n_terrain=(0, 2), zone_radius=radius)
                        try:
                            rate = success(path, cell, seed)
                        except ValueError as error:  # a start state the arena cannot hold
                            refusals.add(str(error))
                            rate = float("nan")
                        rates.setdefault((network, (n, radius, obstacles)), []).append(rate)
                print({k: v for k, v in rates.items() if k[0] == network}, flush=True)

    def cell(values):
        if len(values) == 1:
            return "refused by the env (below)" if values[0] != values[0] else rate_with_ci(values[0], EPISODES)
        return mean_with_ci(values)

    seeds_text = f"{len(seeds)} seed{'s' if len(seeds) > 1 else ''} ({args.seeds})"
    lines = [
        "## One network for every count (UGVs, deep sets against the fixed-slot MLP)", "",
        f"`python benchmarks/count_invariance.py --frames {args.frames} --seeds {args.seeds} --docs` on {machine()}. "
        f"MAPPO (`algo=mappo` preset) trained {args.frames:,} frames on 2 UGVs, 2 targets, 3 obstacles, 1 terrain "
        f"patch (R = 25 m), {seeds_text}; success on {EPISODES} fresh episodes per cell (150-step limit; targets 1-6 and "
        "terrain 0-2 drawn per episode outside the training cell). One seed: the 95% Wilson interval over episodes; "
        "several: the mean and its 95% t-interval over seeds. Training minutes per run: "
        + ", ".join(f"{n} {sum(m) / len(m):.1f}" for n, m in minutes.items()) + ".", "",
        "| UGVs | R | obstacles | fixed-slot MLP | deep sets (zero-shot outside the training cell) |",
        "|---:|---:|---|---|---|",
        f"| 2 | 25 | 3 (training cell) | {cell(rates['mlp', 'train'])} | {cell(rates['set', 'train'])} |",
    ]
    for n, radius, obstacles in CELLS:
        lines.append(f"| {n} | {radius:.0f} | {obstacles[0]}-{obstacles[1]} | cannot act (another layout) | "
                     f"{cell(rates['set', (n, radius, obstacles)])} |")
    if refusals:
        lines += ["", "Refused: " + "; ".join(sorted(refusals)) + "."]
    table = "\n".join(lines)
    print(table)
    if args.docs:
        update_section("count_invariance", table)


if __name__ == "__main__":
    main()

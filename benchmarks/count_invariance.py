"""Success at the paper's vehicle and entity counts: the fixed-slot MLP against the deep-set
network (``network="set"``), for the UGVs or the UAVs.

    python benchmarks/count_invariance.py [--group ugv|uav] [--algo mappo|maddpg] [--frames 1000000] [--seeds 0,1,2]
                                          [--variants mlp-one,set-counts] [--docs]

``--group ugv``: each variant trains MAPPO (the ``algo=mappo`` preset's UGV stage) with 2 UGVs
at R = 25 m, on the fast preset's one count (2 targets, 3 obstacles, 1 terrain patch; ids
``mlp-one``, ``set-one``) or on the paper's entity ranges (targets 1-6, obstacles 1-6, terrain
0-2 drawn per episode; ``mlp-ranges``, ``set-ranges``), the set network also across 1, 2 and 4
UGVs (``set-counts``: ``set_env`` to the next env every 8 batches, or as many as one episode
needs, ``whole_episode_batches``), then flies 500 fresh episodes in each cell of the paper-scale
issue's UGV table: 1, 2 and 4 UGVs, R = 25 m with 1-6 obstacles and R = 10 m with 1-3 (targets
1-6, terrain 0-2).

``--group uav``: MAPPO's UAV stage on the fast preset's count (2 UGVs, 4 UAVs, 4 aerial targets,
2 obstacles, R = 25 m; ``mlp-one``, ``set-one``), the set network also across every cell
(``set-cells``), then 500 episodes in each cell of the UAV table: (UGVs, UAVs) = (1, 2), (2, 8),
(4, 16), R = 25 m with 1-6 obstacles and R = 10 m with 1-3 (4 aerial targets); ``set-one-cells``:
the one count and every cell in turn. The UGVs drive the scripted straight-line routes of
``UAVEnv`` without demos, the same in training and evaluation.

A preset that anneals its learning rate (``lr_end``) anneals it over ``--frames`` here.
``--reward KEY=VALUE`` (repeatable) changes a ``RewardConfig`` coefficient of training, on top of
the preset's; ``--hyper KEY=VALUE`` (repeatable) a hyperparameter of the algorithm's config.
``--physics KEY=VALUE`` (repeatable) changes a ``PhysicsConfig`` field of the world, in training
and in the cells alike (shipped models fly in the changed world too).
``--train-steps`` is the training episodes' step limit (default 100; the cells are flown with 150).
``--lead-frames N``: a curriculum, the first N frames of a variant with several training envs in
its first alone (``learn_across(lead_frames=N)``; ``set-one-cells``: the one count).

``--algo maddpg`` trains the ``algo=maddpg`` preset instead, its set network with one shared
actor (``share_actor_params=True, actor_agent_id=False``; a replay buffer per agent count).
``--variants`` trains some of the variants only (their ids above; default all; ``none``: none). ``--zoo
mappo_paper_scale`` also flies a shipped model (``meancrft_rl.zoo``, trained by ``train.py``)
in every cell, untrained here, beside the variants.

A 10 m zone holds the targets; the vehicles start and the obstacles lie in a 20 m arena around it
(``arena_radius``, ``docs/environments.md``). A model is loaded into each cell's env as it is: the
MLP acts only where the layout is the one it trained on; the set network acts everywhere, at
counts it never trained on (zero-shot) where it trained on one count.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.learning import parse_overrides, presets, reward_changes  # noqa: E402
from benchmarks.report import machine, mean_with_ci, rate_with_ci, update_section  # noqa: E402
from meancrft_rl import zoo  # noqa: E402
from meancrft_rl.algos import (MADDPG, MAPPO, evaluate_policy, learn_across, load_model,  # noqa: E402
                               whole_episode_batches)
from meancrft_rl.envs import UAVEnv, UGVEnv  # noqa: E402
from meancrft_rl.world import PhysicsConfig, RewardConfig  # noqa: E402

ARENA = {25.0: None, 10.0: 20.0}  # zone radius -> arena radius
OBSTACLES = {25.0: (1, 6), 10.0: (1, 3)}  # a 10 m zone cannot hold six 3 m obstacles with room to pass
RADII = (25.0, 10.0)
EPISODES = 500
CHUNK_BATCHES = 8
TRAIN_STEPS, EVAL_STEPS = 100, 150  # episode step limits of training and of the cells


def world(radius: float) -> dict:
    return dict(zone_radius=radius, arena_radius=ARENA[radius], n_obstacles=OBSTACLES[radius])


def ugv_cell(n_ugvs: int, radius: float) -> dict:
    return dict(n_ugvs=n_ugvs, n_targets=(1, 6), n_terrain=(0, 2), **world(radius))


def uav_cell(vehicles: tuple[int, int], radius: float) -> dict:
    return dict(n_ugvs=vehicles[0], n_uavs=vehicles[1], n_targets=4, n_terrain=0, **world(radius))


UGV_ONE_COUNT = dict(n_ugvs=2, n_targets=2, n_obstacles=3, n_terrain=1, zone_radius=25.0)
UGV_RANGES = dict(n_ugvs=2, n_targets=(1, 6), n_obstacles=(1, 6), n_terrain=(0, 2), zone_radius=25.0)
UAV_ONE_COUNT = dict(n_ugvs=2, n_uavs=4, n_targets=4, n_obstacles=2, n_terrain=0, zone_radius=25.0)
UAV_POINTS = ((1, 2), (2, 8), (4, 16))

GROUPS = {
    # group: (env class, cells {(counts, radius): env kwargs},
    #         variants {id: (column name, network, [training env kwargs])})
    "ugv": (UGVEnv,
            {(n, r): ugv_cell(n, r) for r in RADII for n in (1, 2, 4)},
            {"mlp-one": ("MLP, one count", "mlp", [UGV_ONE_COUNT]),
             "mlp-ranges": ("MLP, paper ranges", "mlp", [UGV_RANGES]),
             "set-one": ("deep sets, one count", "set", [UGV_ONE_COUNT]),
             "set-ranges": ("deep sets, paper ranges", "set", [UGV_RANGES]),
             "set-counts": ("deep sets, paper ranges, 1/2/4 UGVs", "set",
                            [dict(UGV_RANGES, n_ugvs=n) for n in (1, 2, 4)])}),
    "uav": (UAVEnv,
            {(p, r): uav_cell(p, r) for r in RADII for p in UAV_POINTS},
            {"mlp-one": ("MLP, one count", "mlp", [UAV_ONE_COUNT]),
             "set-one": ("deep sets, one count", "set", [UAV_ONE_COUNT]),
             "set-cells": ("deep sets, every cell", "set", [uav_cell(p, r) for r in RADII for p in UAV_POINTS]),
             "set-one-cells": ("deep sets, one count and every cell", "set",
                               [UAV_ONE_COUNT] + [uav_cell(p, r) for r in RADII for p in UAV_POINTS])}),
}


def home(trained_on: list[dict]) -> dict:
    """The training env a model is first scored in: the first with 2 UGVs."""
    return next(kwargs for kwargs in trained_on if kwargs["n_ugvs"] == 2)


ALGOS = {"mappo": MAPPO, "maddpg": MADDPG}
SET_OPTIONS = {"mappo": {}, "maddpg": dict(share_actor_params=True, actor_agent_id=False)}


def variants_of(group: str, ids: str | None) -> dict:
    """``{column name: (network, training env kwargs)}`` of the variants ``ids`` names (comma
    separated; ``None``: all; ``"none"``: none, to fly ``--zoo`` models only), or a ``SystemExit``
    naming the unknown ones."""
    known = GROUPS[group][2]
    if ids == "none":
        return {}
    chosen = list(known) if ids is None else ids.split(",")
    unknown = [i for i in chosen if i not in known]
    if unknown:
        raise SystemExit(f"--variants: unknown {unknown} for --group {group}; its variants are {list(known)}")
    return {known[i][0]: known[i][1:] for i in chosen}


def training_options(algo: str, group: str, network: str, frames: int, hyperparameters: dict) -> dict:
    """The algorithm's keyword arguments of one run: the preset's stage, the set network's options,
    then ``--hyper``; a preset that anneals its learning rate anneals it over the run's frames."""
    options = {**presets(algo, group)[0], **(SET_OPTIONS[algo] if network == "set" else {}), **hyperparameters,
               "network": network}
    if "lr_frames" in options:
        options["lr_frames"] = frames
    return options


def train(algo: str, group: str, network: str, trained_on: list[dict], frames: int, seed: int, path: Path,
          reward_overrides: dict, physics: PhysicsConfig, max_steps: int = TRAIN_STEPS, lead_frames: int = 0,
          hyperparameters: dict | None = None) -> float:
    """Train one model, in the next of ``trained_on`` every :data:`CHUNK_BATCHES` batches, or as
    many as one episode needs (``learn_across``, ``whole_episode_batches``), after ``lead_frames``
    in the first."""
    env_class = GROUPS[group][0]
    reward = RewardConfig(**{**reward_changes(group), **reward_overrides})
    envs = [env_class(num_envs=256, seed=seed + 1000 * i, max_steps=max_steps, reward=reward,
                      physics=physics, **kwargs)
            for i, kwargs in enumerate(trained_on)]
    started = time.perf_counter()
    options = training_options(algo, group, network, frames, hyperparameters or {})
    model = ALGOS[algo](envs[0], group, seed=seed, verbose=0, **options)
    batches = whole_episode_batches(model, envs, CHUNK_BATCHES)  # MADDPG's small batches: more of them
    learn_across(model, envs, frames, switch_every=batches * model.config.frames_per_batch,
                 lead_frames=lead_frames if len(envs) > 1 else 0)
    model.save(path)
    return time.perf_counter() - started


def success(group: str, path: Path, env_kwargs: dict, seed: int, episodes: int, physics: PhysicsConfig):
    """The success rate on the cell's episodes (seeded ``10_000 + seed``, the same for every
    model); a string when the env or the model refuses the cell."""
    try:
        env = GROUPS[group][0](num_envs=episodes, seed=10_000 + seed, max_steps=EVAL_STEPS, physics=physics,
                               **env_kwargs)
    except ValueError as error:  # a start state the arena cannot hold
        return f"env refuses: {error}"
    try:
        model = load_model(path, env=env, verbose=0)
    except ValueError:  # a fixed-slot model in another layout
        return "cannot act (another layout)"
    env.set_seed(10_000 + seed)  # loading restored the training env's random state into it
    return evaluate_policy(model, env, n_eval_episodes=episodes)["success_rate"]


def cell_label(group: str, key) -> tuple[str, str]:
    counts, radius = key
    vehicles = str(counts) if group == "ugv" else f"{counts[0]}, {counts[1]}"
    arena = "" if ARENA[radius] is None else f" ({ARENA[radius]:.0f})"
    return vehicles, f"{radius:.0f}{arena} | {OBSTACLES[radius][0]}-{OBSTACLES[radius][1]}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--group", choices=sorted(GROUPS), default="ugv")
    parser.add_argument("--algo", choices=sorted(ALGOS), default="mappo")
    parser.add_argument("--frames", type=int, default=1_000_000)
    parser.add_argument("--seeds", default="0")
    parser.add_argument("--episodes", type=int, default=EPISODES, help="fresh episodes per cell")
    parser.add_argument("--variants",
                        help="comma-separated variant ids (default: all; none: only the --zoo models; see the "
                             "docstring)")
    parser.add_argument("--zoo", help="comma-separated shipped models (meancrft_rl.zoo) to fly in every cell too")
    parser.add_argument("--reward", action="append", default=[], metavar="KEY=VALUE",
                        help="change a RewardConfig coefficient of training (repeatable)")
    parser.add_argument("--hyper", action="append", default=[], metavar="KEY=VALUE",
                        help="change a hyperparameter of the algorithm's config in training (repeatable)")
    parser.add_argument("--physics", action="append", default=[], metavar="KEY=VALUE",
                        help="change a PhysicsConfig field of the world, in training and evaluation (repeatable)")
    parser.add_argument("--train-steps", type=int, default=TRAIN_STEPS,
                        help=f"step limit of the training episodes (default {TRAIN_STEPS}; the cells use {EVAL_STEPS})")
    parser.add_argument("--lead-frames", type=int, default=0,
                        help="frames in a variant's first training env alone before the turns (default 0)")
    parser.add_argument("--docs", action="store_true")
    args = parser.parse_args()
    torch.set_num_threads(1)
    group, seeds, reward = args.group, [int(s) for s in args.seeds.split(",")], parse_overrides(args.reward)
    try:
        RewardConfig(**reward)
    except (TypeError, ValueError) as error:
        raise SystemExit(f"--reward: {error}") from None
    hyperparameters = parse_overrides(args.hyper)
    try:
        physics = PhysicsConfig(**parse_overrides(args.physics))
    except (TypeError, ValueError) as error:
        raise SystemExit(f"--physics: {error}") from None
    if args.train_steps < 1:
        raise SystemExit(f"--train-steps must be a positive step count, got {args.train_steps}")
    if args.lead_frames < 0:
        raise SystemExit(f"--lead-frames must be a non-negative frame count, got {args.lead_frames}")
    cells, variants, algo = GROUPS[group][1], variants_of(group, args.variants), args.algo
    if not variants and args.zoo is None:
        raise SystemExit("--variants none trains nothing: name the shipped models to fly with --zoo")
    for network in {network for network, _ in variants.values()}:  # what each run builds, before any training
        try:
            ALGOS[algo].Config(**training_options(algo, group, network, args.frames, hyperparameters)).validate()
        except (TypeError, ValueError) as error:
            raise SystemExit(f"--hyper: {error}") from None
    rates: dict = {}  # (variant, cell) -> [success per seed, or why the cell has none]
    minutes: dict = {}
    with tempfile.TemporaryDirectory() as scratch:
        for variant, (network, trained_on) in variants.items():
            for seed in seeds:
                path = Path(scratch) / f"{network}_{len(minutes)}_{seed}.pt"
                minutes.setdefault(variant, []).append(train(algo, group, network, trained_on, args.frames, seed, path,
                                                                 reward, physics, args.train_steps,
                                                                 args.lead_frames, hyperparameters) / 60)
                home_rate = success(group, path, home(trained_on), seed, args.episodes, physics)
                rates.setdefault((variant, "home"), []).append(home_rate)
                for key, kwargs in cells.items():
                    rates.setdefault((variant, key), []).append(
                        success(group, path, kwargs, seed, args.episodes, physics))
                print({k: v for k, v in rates.items() if k[0] == variant}, flush=True)
    for name in [] if args.zoo is None else args.zoo.split(","):
        column, path = f"shipped `{name}`", zoo.path(name) / f"{group}_model.pt"
        variants[column] = None
        rates[column, "home"] = ["not trained here"]
        for key, kwargs in cells.items():
            rates[column, key] = [success(group, path, kwargs, seed, args.episodes, physics) for seed in seeds]
    refusals = sorted({v[len("env refuses: "):] for values in rates.values() for v in values
                       if isinstance(v, str) and v.startswith("env refuses")})

    def cell(values):
        if isinstance(values[0], str):
            return "env refuses (below)" if values[0].startswith("env refuses") else values[0]
        return rate_with_ci(values[0], args.episodes) if len(values) == 1 else mean_with_ci(values)

    seeds_text = f"{len(seeds)} seed{'s' if len(seeds) > 1 else ''} ({args.seeds})"
    vehicles = "UGVs" if group == "ugv" else "UGVs, UAVs"
    lines = [
        f"## One network for every count ({group.upper()}s, {algo.upper()}, deep sets against the fixed-slot MLP)", "",
        f"`python benchmarks/count_invariance.py --group {group} --algo {algo} --frames {args.frames} --seeds {args.seeds}"
        f"{'' if args.episodes == EPISODES else f' --episodes {args.episodes}'}"
        f"{'' if args.variants is None else f' --variants {args.variants}'}"
        f"{'' if args.zoo is None else f' --zoo {args.zoo}'}{''.join(f' --reward {r}' for r in args.reward)}"
        f"{''.join(f' --hyper {h}' for h in args.hyper)}"
        f"{''.join(f' --physics {item}' for item in args.physics)}"
        f"{'' if args.train_steps == TRAIN_STEPS else f' --train-steps {args.train_steps}'}"
        f"{f' --lead-frames {args.lead_frames}' if args.lead_frames else ''} --docs` "
        f"on {machine()}. {algo.upper()} (`algo={algo}` preset, its {group.upper()} stage) trained {args.frames:,} frames per "
        f"run, {seeds_text}; the variants, cells and episodes are those of the script's docstring ({args.episodes} fresh "
        f"episodes per cell, {EVAL_STEPS}-step limit, {args.train_steps} in training; the R = 10 m zone lies in a 20 m "
        "arena, `arena_radius`). One seed: the 95% Wilson interval over episodes; several: the mean and its 95% "
        "t-interval over seeds. "
        "Training minutes per run: " + ", ".join(f"{v} {sum(m) / len(m):.1f}" for v, m in minutes.items()) + ".", "",
        f"| {vehicles} | zone R (arena) | obstacles | " + " | ".join(variants) + " |",
        "|---:|---:|---|" + "---|" * len(variants),
        "| 2 | 25 | its (first) training env with 2 UGVs | " + " | ".join(cell(rates[v, "home"]) for v in variants) + " |",
    ]
    for key in cells:
        label, place = cell_label(group, key)
        lines.append(f"| {label} | {place} | " + " | ".join(cell(rates[v, key]) for v in variants) + " |")
    if refusals:
        lines += ["", "The env refuses: " + "; ".join(refusals) + "."]
    table = "\n".join(lines)
    print(table)
    if args.docs:
        default = group == "ugv" and algo == "mappo"  # the section's name before --group and --algo
        update_section("count_invariance" if default else f"count_invariance_{group}_{algo}", table)


if __name__ == "__main__":
    main()

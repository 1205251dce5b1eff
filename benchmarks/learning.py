"""Learning quality: MADDPG and MAPPO against the scripted controller on the two training tasks.

One run trains one algorithm on one task for a wall-clock budget (or, with ``--frames``, a
budget of env frames: the same work on a slower or shared machine), keeps the best model of
periodic evaluations (every 500K frames and at the end of the budget), and evaluates it on 500
fresh episodes (seeds never seen in training)::

    python benchmarks/learning.py run --algo mappo --task ugv --seed 0 --minutes 15 [--set critic=per_agent]
        [--reward collision_penalty=20] [--frames 4000000]
    python benchmarks/learning.py scripted            # the scripted controller on both tasks
    python benchmarks/learning.py table               # results/*.json -> docs/benchmarks.md + curves PNG

Tasks: ``ugv`` = UGVEnv with 2 UGVs, 2 ground targets, 3 obstacles; ``uav`` = UAVEnv with 4 UAVs,
2 UGVs replaying demos of the scripted UGV controller, 2 obstacles.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.report import machine, rate_with_ci, update_section  # noqa: E402
from meancrft_rl.algos import MADDPG, MAPPO, EvalCallback, LambdaCallback, MetricsLogger, evaluate_policy  # noqa: E402
from meancrft_rl.pipeline import imitation_teacher  # noqa: E402
from meancrft_rl.envs import UAVEnv, UGVEnv, record_ugv_demos  # noqa: E402
from meancrft_rl.evaluation import collect_episodes  # noqa: E402
from meancrft_rl.metrics import task_metrics  # noqa: E402
from meancrft_rl.io import atomic_write_text  # noqa: E402
from meancrft_rl.viz import training_curves  # noqa: E402
from meancrft_rl.policies import ScriptedPolicy  # noqa: E402
from meancrft_rl.world import RewardConfig  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
EVAL_EPISODES = 500

ALGORITHMS = {"mappo": MAPPO, "maddpg": MADDPG}


def presets(algo: str, task: str) -> tuple[dict, dict]:
    """What ``train.py`` uses for the ``task`` stage with ``algo=<algo>`` (any preset of
    conf/algo/, ``preset=learn``) on ``env=fast``: the hyperparameters that differ from the class
    defaults (conf/algo/<algo>.yaml, with the group's ``group_hyperparameters``; the defaults are
    the settings that learn, so these are the stage's few changes) and the reward coefficients
    (conf/env/fast.yaml). :func:`paper_changes` gives the differences from the paper's values."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from meancrft_rl.cli import schema

    schema.register()
    with initialize_config_dir(config_dir=str(Path(__file__).resolve().parents[1] / "conf"), version_base="1.3"):
        cfg = compose(config_name="config", overrides=[f"algo={algo}", "env=fast"])
    defaults = dataclasses.asdict(ALGORITHMS[cfg.algo.name].Config())
    chosen = {k: tuple(v) if isinstance(v, list) else v for k, v in schema.group_hyperparameters(cfg.algo, task).items()}
    return ({k: v for k, v in chosen.items() if v != defaults[k]},
            OmegaConf.to_container(cfg.env[task].reward, resolve=True))



def paper_changes(algo: str, task: str) -> dict:
    """The hyperparameters of :func:`presets` that differ from the paper's (``<Config>.paper()``,
    what ``preset=paper`` trains with)."""
    from meancrft_rl.cli import schema
    from hydra import compose, initialize_config_dir

    schema.register()
    with initialize_config_dir(config_dir=str(Path(__file__).resolve().parents[1] / "conf"), version_base="1.3"):
        name = compose(config_name="config", overrides=[f"algo={algo}", "env=fast"]).algo.name
    config = ALGORITHMS[name].Config
    chosen, paper = dataclasses.asdict(config(**presets(algo, task)[0])), dataclasses.asdict(config.paper())
    return {k: v for k, v in chosen.items() if v != paper[k]}


def reward_changes(task: str) -> dict:
    """The preset's reward coefficients that differ from ``RewardConfig``'s defaults."""
    defaults = dataclasses.asdict(RewardConfig())
    return {k: v for k, v in presets("mappo", task)[1].items() if k != "_target_" and v != defaults[k]}


def parse_overrides(items: list[str]) -> dict:
    """``["key=value", ...]`` as a dict, the values read as YAML reads them (numbers, booleans, strings)."""
    malformed = [item for item in items if "=" not in item]
    if malformed:
        raise SystemExit(f"overrides must read KEY=VALUE, got {malformed}")
    return {key: yaml.safe_load(value) for key, _, value in (item.partition("=") for item in items)}


def make_env(task: str, num_envs: int, seed: int, reward: dict | None = None, target_reach: float | None = None):
    reward = RewardConfig(**(reward or {}))
    if task == "ugv":
        return UGVEnv(num_envs=num_envs, n_ugvs=2, n_targets=2, n_obstacles=3, n_terrain=1, seed=seed, reward=reward)
    demo_env = UGVEnv(num_envs=256, n_ugvs=2, n_targets=2, n_obstacles=3, n_terrain=1, seed=seed + 777)
    demos = record_ugv_demos(demo_env, ScriptedPolicy(demo_env, "ugv"), episodes=256)
    return UAVEnv(num_envs=num_envs, n_ugvs=2, n_uavs=4, n_targets=4, n_obstacles=2, n_terrain=0, ugv_demos=demos,
                  seed=seed, reward=reward, target_reach=target_reach)


def run(algo: str, task: str, seed: int, minutes: float, overrides: dict, reward: dict,
        frame_budget: int | None = None) -> dict:
    """Train, evaluate and save one row; the budget is ``frame_budget`` env frames when given, else ``minutes``."""
    torch.set_num_threads(1)
    preset_hyper, preset_reward = presets(algo, task)
    reward_overrides, reward = reward, {**preset_reward, **reward}
    env = make_env(task, 256, seed, reward)
    eval_env = make_env(task, 300, seed + 1000, reward)
    hyper = {**preset_hyper, **overrides}
    model = ALGORITHMS[algo](env, task, seed=seed, verbose=0, teacher=imitation_teacher(env, task, hyper), **hyper)
    label = (algo + "".join(f"+{k}={v}" for k, v in overrides.items())
             + "".join(f"+reward.{k}={v}" for k, v in reward_overrides.items()))
    out = RESULTS / f"{label}_{task}_seed{seed}"
    metrics = MetricsLogger(out / "metrics.csv")
    evaluation = EvalCallback(eval_env, n_eval_episodes=300, eval_freq=500_000, best_model_save_path=out,
                              eval_at_end=True, verbose=1)
    start = time.perf_counter()
    if frame_budget is None:
        budget = LambdaCallback(on_batch=lambda m, batch: time.perf_counter() - start < minutes * 60)
    else:
        budget = LambdaCallback(on_batch=lambda m, batch: m.num_timesteps < frame_budget)
    model.learn(10**9, callback=[metrics, evaluation, budget])
    wall = time.perf_counter() - start
    frames = model.num_timesteps
    best = out / "best_model.pt"
    if best.exists():
        model = ALGORITHMS[algo].load(best, env=env)
    final = evaluate_policy(model, make_env(task, EVAL_EPISODES, seed + 2000, reward), EVAL_EPISODES)
    result = {"algo": label, "task": task, "seed": seed, "frames": frames, "wall_s": round(wall, 1),
              "frames_per_s": round(frames / wall), "success_rate": final["success_rate"],
              "collisions_per_1k": total_collisions(final["collisions_per_1k"]), "best_model_frames": model.num_timesteps,
              "curve": [(r["frames"], r.get("episode_return")) for r in metrics.rows if "episode_return" in r]}
    atomic_write_text(RESULTS / f"{label}_{task}_seed{seed}.json", json.dumps(result))
    print(json.dumps({k: v for k, v in result.items() if k != "curve"}))
    return result


def total_collisions(collisions) -> float:
    """Collision events per 1,000 episodes, all kinds (``collisions_per_1k`` is a dict of kinds
    with their ``total``; results written before hold the total alone)."""
    return float(collisions["total"] if isinstance(collisions, dict) else collisions)


def scripted() -> None:
    for task in ("ugv", "uav"):
        env = make_env(task, EVAL_EPISODES, 2000)
        s = task_metrics(collect_episodes(env, ScriptedPolicy(env, task), EVAL_EPISODES))
        result = {"algo": "scripted", "task": task, "seed": 0, "frames": 0, "wall_s": 0, "frames_per_s": 0,
                  "success_rate": s["success_rate"], "collisions_per_1k": total_collisions(s["collisions_per_1k"]), "curve": []}
        atomic_write_text(RESULTS / f"scripted_{task}.json", json.dumps(result))
        print(json.dumps(result))


CURVE_PRESETS = ("maddpg", "mappo", "maddpg_imitation", "mappo_imitation")
"""The train.py presets whose stages the training-curve figures show (the other rows are ablations)."""


def preset_method(preset: str, task: str) -> str:
    """The method column of the runs that train ``task`` as the ``preset`` does: its algorithm
    plus, as ``--set`` overrides, what the preset changes on top of the plain algorithm's preset
    (``maddpg_imitation`` -> ``maddpg+imitation_coef=10.0+imitation_coef_end=10.0`` for the UGVs,
    ``maddpg`` for the UAVs, whose stage it does not change)."""
    algo = preset.split("_")[0]
    plain, chosen = presets(algo, task)[0], presets(preset, task)[0]
    return algo + "".join(f"+{k}={v}" for k, v in chosen.items() if plain.get(k) != v)


def mean_curve(runs: list[list[tuple[int, float]]], window: int = 25, points: int = 200) -> list[dict]:
    """Each run's ``(frames, episode return)`` curve as a moving average over ``window`` iterations,
    interpolated onto ``points`` frames up to the shortest run's end, then averaged over the runs."""
    smoothed = []
    for curve in runs:
        frames, returns = np.array(curve, dtype=float).T
        kernel = np.ones(min(window, len(returns))) / min(window, len(returns))
        smoothed.append((frames[len(kernel) - 1:], np.convolve(returns, kernel, mode="valid")))
    grid = np.linspace(max(f[0] for f, _ in smoothed), min(f[-1] for f, _ in smoothed), points)
    mean = np.mean([np.interp(grid, f, y) for f, y in smoothed], axis=0)
    return [{"frames": float(x), "episode_return": float(y)} for x, y in zip(grid, mean)]


def table() -> None:
    torch.set_num_threads(1)  # as in the runs, so that the machine line says so
    results = [json.loads(p.read_text()) for p in sorted(RESULTS.glob("*.json"))]
    rows = [f"| task | method | seed | frames | wall (s) | frames/s | success [95% CI] ({EVAL_EPISODES} fresh episodes) | "
            "collisions / 1K episodes |",
            "|---|---|---:|---:|---:|---:|---:|---:|"]
    for r in sorted(results, key=lambda r: (r["task"], r["algo"], r["seed"])):
        rows.append(f"| {r['task']} | {r['algo']} | {r['seed']} | {r['frames']:,} | {r['wall_s']} | {r['frames_per_s']:,} | "
                    f"{rate_with_ci(r['success_rate'], EVAL_EPISODES)} | {r['collisions_per_1k']:.0f} |")
    for task in ("ugv", "uav"):
        methods: dict[str, list[str]] = {}
        for preset in CURVE_PRESETS:
            methods.setdefault(preset_method(preset, task), []).append(preset)
        curves = {}
        for method, names in methods.items():
            runs = [r["curve"] for r in results if r["algo"] == method and r["task"] == task and r["curve"]]
            if runs:
                label = f"{method.split('+')[0].upper()}: algo={', '.join(names)} ({len(runs)} seed{'s' * (len(runs) > 1)})"
                curves[label] = mean_curve(runs)
        training_curves(Path(__file__).resolve().parents[1] / "docs" / "figures" / f"training_curves_{task}.png",
                        curves, title=f"{task.upper()} training: mean episode return, mean over seeds")
    body = ("## Learning (MADDPG, MAPPO, scripted controller)\n\n"
            "Commands: `python benchmarks/learning.py run --algo A --task T --seed S (--minutes M | --frames F) [--set KEY=VALUE ...] "
            "[--reward KEY=VALUE ...]` per row (the method column names the overrides), "
            "`python benchmarks/learning.py scripted`, then `python benchmarks/learning.py table`. "
            f"Machine: {machine()}. Success = every target reached (UAVs: and landed) with no real collision, on "
            f"{EVAL_EPISODES} fresh episodes, best model of the evaluations on 300 other episodes every 500K frames "
            "and at the end of the budget; the interval is the 95% Wilson interval over the fresh episodes. "
            "Hyperparameters and rewards: the "
            "`train.py` presets (`env=fast`); changes from the paper's values and the reward defaults: "
            + "; ".join(f"{algo.upper()} {task.upper()} `{paper_changes(algo, task)}`, reward `{reward_changes(task)}`"
                        for algo in ("maddpg", "mappo") for task in ("ugv", "uav")) + ".\n\n"
            + "\n".join(rows) + "\n\nCurves: `docs/figures/training_curves_ugv.png`, `docs/figures/training_curves_uav.png` (the presets' "
               "methods: each seed's return per iteration as a moving average over 25 iterations, then the mean over seeds "
               "up to the shortest seed's frames).\n")
    update_section("learning", body)
    print("\n".join(rows))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run")
    r.add_argument("--algo", choices=sorted(ALGORITHMS), required=True)
    r.add_argument("--task", choices=("ugv", "uav"), required=True)
    r.add_argument("--seed", type=int, default=0)
    budget = r.add_mutually_exclusive_group()
    budget.add_argument("--minutes", type=float, default=15.0, help="wall-clock training budget")
    budget.add_argument("--frames", type=int, default=None, help="env-frame training budget instead of --minutes")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a preset hyperparameter (repeatable), e.g. --set critic=per_agent")
    r.add_argument("--reward", action="append", default=[], metavar="KEY=VALUE",
                   help="override a RewardConfig coefficient (repeatable), e.g. --reward collision_penalty=20")
    sub.add_parser("scripted")
    sub.add_parser("table")
    args = parser.parse_args()
    if args.command == "run":
        run(args.algo, args.task, args.seed, args.minutes, parse_overrides(args.set), parse_overrides(args.reward),
            args.frames)
    elif args.command == "scripted":
        scripted()
    else:
        table()


if __name__ == "__main__":
    main()

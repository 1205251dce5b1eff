"""Mission evaluation speed and quality, scripted and with the shipped models (SPEC section 9:
1,000 paper-world episodes per method and model in under 2 minutes on 2 CPU cores).

    python benchmarks/mission_eval.py [--episodes 1000] [--methods meancrft,meancrft_plus,iadrl,no_zones]
                                      [--controllers scripted,mappo,maddpg] [--k all] [--docs]
    python benchmarks/mission_eval.py --methods meancrft+zoning+zone_order+split+carry_to_reach --stall-takeover   # prints

``--controllers`` are ``scripted`` and names of shipped models (``meancrft_rl.zoo.names()``), which
fly on the observation layouts they were trained on.
Methods are names of ``meancrft_rl.mission.METHODS`` or ``meancrft+<switch>+...`` (the paper's
MEANCRFT with some of ``meancrft_rl.mission.config.SWITCHES`` on; ``meancrft_plus`` has them all).
``--k`` sets K (coalitions per zone) of the MEANCRFT methods; ``--stall-takeover`` adds the
``stall_takeover`` switch to every MEANCRFT method that lacks it (``meancrft`` ->
``meancrft+stall_takeover``). Each method runs its episodes as one batched rollout
(``evaluate_methods``), on the paper's world with clustered targets (2000 m world, 10 targets in
2-4 clusters, 2 UGVs + 8 UAVs, R = 25 m, step limit 6000; ``preset=paper`` of ``evaluate.py``
places its targets uniformly instead).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.mission_learned import with_stall_takeover  # noqa: E402
from benchmarks.report import machine, rate_with_ci, update_section  # noqa: E402
from meancrft_rl import zoo  # noqa: E402
from meancrft_rl.cli.evaluate import training_layouts  # noqa: E402
from meancrft_rl.io import atomic_write_text  # noqa: E402
from meancrft_rl.mission import MissionConfig  # noqa: E402
from meancrft_rl.mission.config import method  # noqa: E402
from meancrft_rl.mission.evaluate import evaluate_methods  # noqa: E402
from meancrft_rl.mission.scenario import MissionScenarioConfig  # noqa: E402

PAPER = MissionScenarioConfig(world_size=2000.0, n_targets=10, n_clusters=(2, 4), cluster_radius=40.0)
RESULTS = Path(__file__).resolve().parent / "results" / "mission" / "paper.json"


def controller(name: str):
    """``(controllers, layouts)`` for :func:`evaluate_methods`: the scripted controller on the
    mission's layouts, or a shipped model on the layouts of the env it was trained in."""
    if name == "scripted":
        return "scripted", None
    from omegaconf import OmegaConf

    return zoo.load(name), training_layouts(OmegaConf.load(zoo.path(name) / "config.yaml").env)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--methods", default="meancrft,meancrft_plus,iadrl,no_zones",
                        help="comma-separated methods: names of METHODS or meancrft+<switch>+...")
    parser.add_argument("--controllers", default="scripted,mappo,maddpg",
                        help="comma-separated: scripted and/or shipped models (meancrft_rl.zoo.names())")
    parser.add_argument("--k", default="all",
                        help="coalitions per zone (K) for the MEANCRFT methods: 'all' and/or integers")
    parser.add_argument("--jobs", type=int, default=1, help="processes flying shares of each row's episodes")
    parser.add_argument("--docs", action="store_true", help="write the table into docs/benchmarks.md")
    parser.add_argument("--stall-takeover", action="store_true",
                        help="the MEANCRFT methods with the stall_takeover switch added (meancrft -> meancrft+stall_takeover; "
                             "results file *_takeover.json; no --docs)")
    args = parser.parse_args()
    if args.docs and args.stall_takeover:
        parser.error("--docs writes the default methods' table; run --stall-takeover without it")
    import torch

    torch.set_num_threads(1)
    names = [with_stall_takeover(n) if args.stall_takeover else n for n in args.methods.split(",")]
    for name in names:
        method(name)  # an unknown name or model fails before any episode runs
    controllers = {c: controller(c) for c in args.controllers.split(",")}
    rows = []
    for label, (spec, layouts) in controllers.items():
        for name in names:
            for k in (args.k.split(",") if name.startswith("meancrft") else ["all"]):
                config = MissionConfig(scenario=PAPER, coalitions_per_zone=None if k == "all" else int(k), max_steps=6000)
                started = time.perf_counter()
                chosen = method(name)
                metrics = evaluate_methods(config, [chosen], spec, episodes=args.episodes, seed=0, layouts=layouts,
                                           jobs=args.jobs)[chosen.name]
                seconds = time.perf_counter() - started
                rows.append({"controller": label, "method": name, "K": k, "seconds": round(seconds, 1), **metrics})
                print(json.dumps(rows[-1]), flush=True)
    results = RESULTS.with_name(RESULTS.stem + "_takeover.json") if args.stall_takeover else RESULTS
    results.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(results, json.dumps(rows, indent=2))
    if args.docs:
        lines = [
            "## Mission evaluation (`env=paper` world)", "",
            f"`python benchmarks/mission_eval.py --episodes {args.episodes} --controllers {args.controllers} --k {args.k} "
            f"--jobs {args.jobs} --docs` on {machine()}. "
            "The `env=paper` world (not `preset=paper`): 2000 m world, 10 targets in 2-4 clusters, 2 UGVs + 8 UAVs, R = 25 m, step limit 6000; "
            f"{args.episodes} episodes per row as one batched rollout (seed 0, the same maps for every row"
            f"{'' if args.jobs == 1 else f'; {args.jobs} processes, each a share of them'}); the shipped "
            "models (`meancrft_rl.zoo`) fly with learned navigation alone.", "",
            "| controller | method | K | seconds | completion [95% CI] | accuracy | steps/episode | completion time | "
            "collisions/1k | UAVs lost/episode |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for r in rows:
            steps = "–" if r["steps_per_episode"] is None else f"{r['steps_per_episode']:.0f}"
            lines.append(f"| {r['controller']} | {r['method']} | {r['K']} | {r['seconds']:.0f} | "
                         f"{rate_with_ci(r['completion_rate'], r['episodes'])} | "
                         f"{r['accuracy']:.3f} | "
                         f"{steps} | {r['completion_time']:.0f} | {r['collisions_per_1k']['total']:.0f} | {r['uavs_lost']:.3f} |")
        update_section("mission_eval", "\n".join(lines))


if __name__ == "__main__":
    main()

"""The mission with learned navigation: the models of ``python train.py algo=A seed=S`` (fast
training preset) on 1,000 paper-preset missions per training seed, written into ``docs/results.md``.

    python train.py algo=A seed=S hydra.run.dir=runs/results/A_seedS     # for S in 0 1 2, A a preset of conf/algo/
    python benchmarks/mission_learned.py [--algo A] [--seeds 0,1,2] [--episodes 1000] [--launch-reach 19.5]
        [--battery-margin 10] [--zone-radius 10] [--stall-takeover] [--methods meancrft,meancrft_k1,iadrl]   # the default
        [--recovery [ugv | ugv,uav]]

Each seed runs, per method M, ``evaluate.py run=runs/results/A_seedS env=paper seed=S mission.episodes=N
mission.methods=[M] mission.controllers=[learned]`` (``[learned,recovering]`` with ``--recovery``: the
same models, and the same with the scripted controller taking over the stalled vehicles of the
groups given, UGVs by default, row beside row) plus the overrides of the options given (into
``runs/results/A_seedS/paper[_reachL][_marginM][_rR][_takeover][_recovery[-ugv-uav]]/M``) and the table (per
seed, then the mean over seeds) replaces the ``learned_A<same suffix>`` section of
``docs/results.md``. An evaluation whose ``metrics.json`` is already in that folder with as many
episodes is reused (delete it to rerun); it was computed on this machine from the same models.

Every number of the table comes from the run directories on this machine: a seed whose run
directory is missing (or has not finished both training stages) is an error, naming the command
that trains it; nothing is read from results kept elsewhere. Per-seed completion carries its 95%
Wilson interval over the episodes, the mean over seeds the 95% Student-t interval over the seeds.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.report import mean_with_ci, rate_with_ci, update_section  # noqa: E402

METHODS = ("meancrft", "meancrft_k1", "iadrl")
RESULTS_MD = ROOT / "docs" / "results.md"


SETTINGS = {"launch_reach": ("mission.launch_reach", "reach", float),
            "battery_margin": ("mission.battery_margin", "margin", float),
            "zone_radius": ("coalition.zone_radius", "r", float),
            "stall_takeover": ("mission.stall_takeover", "takeover", bool)}
"""Mission settings the table can vary: option name -> (Hydra override key, suffix, type): metres
(``--zone-radius 10``) or a switch (``--stall-takeover``)."""


def variant(settings: dict[str, float | bool], recovered: tuple[str, ...] = ()) -> str:
    """Suffix naming the mission settings that differ from the defaults, and ``_recovery`` when the
    recovering controller is evaluated too (``_recovery-ugv-uav`` when it takes over other groups
    than the UGVs alone; of the output folder, the saved rows and the docs section)."""
    recovery = "" if not recovered else "_recovery" + ("" if recovered == ("ugv",) else "-" + "-".join(recovered))
    return "".join(f"_{SETTINGS[k][1]}" + ("" if isinstance(v, bool) else f"{v:g}") for k, v in settings.items()) + recovery


def evaluate(algo: str, seed: int, episodes: int, settings: dict[str, float], methods=METHODS,
             recovered: tuple[str, ...] = ()) -> tuple[dict, dict]:
    """Metrics per method (keys ``<method>/<algo>[+recovery]``) and the run's training results.
    Each method is evaluated on its own into ``<out>/<method>`` (every method runs the same
    episodes whether evaluated alone or together), so adding a method to the table reruns only
    that method."""
    run = ROOT / "runs" / "results" / f"{algo}_seed{seed}"
    suffix = "paper" + variant(settings, recovered)
    results = json.loads((run / "results.json").read_text())
    if not {"ugv", "uav"} <= set(results):
        sys.exit(f"{run.relative_to(ROOT)} has not finished training both groups (its results.json holds {sorted(results)})")
    training = {g: {"success_rate": results[g]["success_rate"]} for g in ("ugv", "uav")}
    out = run / suffix
    controllers = ("learned", "recovering") if recovered else ("learned",)
    metrics = {}
    for name in methods:
        done = out / name / "metrics.json"
        saved = json.loads(done.read_text()) if done.exists() else {}  # one key per controller, "<method>/<controller>"
        if len(saved) != len(controllers) or any(m["episodes"] != episodes for m in saved.values()):
            overrides = [f"run={run}", "env=paper", f"seed={seed}", f"mission.episodes={episodes}",
                         f"mission.methods=[{name}]", f"mission.controllers=[{','.join(controllers)}]", "mission.media=false",
                         "progress_bar=false", f"hydra.run.dir={out / name}"]
            overrides += [f"{SETTINGS[k][0]}={str(v).lower()}" for k, v in settings.items()]
            if recovered:
                overrides.append(f"mission.recovered_groups=[{','.join(recovered)}]")
            subprocess.run([sys.executable, str(ROOT / "evaluate.py"), *overrides], cwd=ROOT, check=True)
        metrics.update(json.loads(done.read_text()))
    return metrics, training


def missing_runs(algo: str, seeds) -> list[int]:
    """The seeds whose training run is not on this machine."""
    return [s for s in seeds if not (ROOT / "runs" / "results" / f"{algo}_seed{s}" / "results.json").exists()]


def table(rows: dict[int, tuple[dict, dict]]) -> str:
    lines = ["| training seed | UGV / UAV training success | method | completion [95% CI] | accuracy | steps/episode | "
             "collisions/1k (agent-agent + agent-obstacle) | UAVs lost/episode | episodes |",
             "|---|---|---|---|---|---|---|---|---|"]
    for seed, (metrics, training) in rows.items():
        success = f"{training['ugv']['success_rate']:.3f} / {training['uav']['success_rate']:.3f}"
        for name, m in metrics.items():
            c = m["collisions_per_1k"]
            steps = "–" if m["steps_per_episode"] is None else f"{m['steps_per_episode']:.0f}"
            lines.append(f"| {seed} | {success} | {name} | {rate_with_ci(m['completion_rate'], m['episodes'])} | "
                         f"{m['accuracy']:.3f} | {steps} | "
                         f"{c['total']:.0f} ({c['agent_agent']:.0f} + {c['agent_obstacle']:.0f}) | {m['uavs_lost']:.3f} | "
                         f"{m['episodes']} |")
    if len(rows) == 1:
        return "\n".join(lines)  # one seed: its rows are its mean
    for name in next(iter(rows.values()))[0]:
        per_seed = [metrics[name] for metrics, _ in rows.values()]
        steps = [m["steps_per_episode"] for m in per_seed if m["steps_per_episode"] is not None]
        lines.append(f"| mean [95% CI] ({len(rows)} seeds) | | {name} | {mean_with_ci(m['completion_rate'] for m in per_seed)} | "
                     f"{mean_with_ci(m['accuracy'] for m in per_seed)} | "
                     f"{mean_with_ci(steps, digits=0, bounds=None) if steps else '–'} | | | |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--algo", choices=sorted(p.stem for p in (ROOT / "conf" / "algo").glob("*.yaml")),
                        default="mappo", help="the train.py algo preset of the runs")
    parser.add_argument("--seeds", default="0,1,2")
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--methods", default=",".join(METHODS), help="comma-separated mission methods")
    for name, (key, _, kind) in SETTINGS.items():
        flag = "--" + name.replace("_", "-")
        if kind is bool:
            parser.add_argument(flag, action="store_true", default=None, help=f"{key}=true")
        else:
            parser.add_argument(flag, type=kind, default=None, help=f"{key} (metres)")
    parser.add_argument("--recovery", nargs="?", const="ugv", default=None, metavar="GROUPS",
                        help="mission.controllers=[learned,recovering]: also with the scripted controller taking over "
                             "the stalled vehicles of these comma-separated groups (mission.recovered_groups; default ugv)")
    args = parser.parse_args()
    settings = {k: getattr(args, k) for k in SETTINGS if getattr(args, k) is not None}
    recovered = tuple(args.recovery.split(",")) if args.recovery else ()
    seeds = [int(s) for s in args.seeds.split(",")]
    missing = missing_runs(args.algo, seeds)
    if missing:
        sys.exit(f"no finished training run for seeds {missing} of algo={args.algo} on this machine (runs/results/"
                 f"{args.algo}_seedS/results.json); train them first: python train.py algo={args.algo} seed=S "
                 f"hydra.run.dir=runs/results/{args.algo}_seedS, or leave them out with --seeds")
    rows = {s: evaluate(args.algo, s, args.episodes, settings, tuple(args.methods.split(",")), recovered) for s in seeds}
    text = table(rows)
    print(text)
    update_section(f"learned_{args.algo}" + variant(settings, recovered), text, path=RESULTS_MD)


if __name__ == "__main__":
    main()

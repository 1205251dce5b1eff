"""The mission with learned navigation: the models of ``python train.py algo=A seed=S`` (fast
training preset) on 1,000 paper-world missions per training seed, written into
``runs/results/mission_learned.md`` (one section per variant) beside the runs it evaluates.

    python train.py algo=A seed=S hydra.run.dir=runs/results/A_seedS     # for S in 0 1 2, A a preset of conf/algo/
    python benchmarks/mission_learned.py [--algo A] [--seeds 0,1,2] [--episodes 1000] [--launch-reach 19.5]
        [--battery-margin 10] [--zone-radius 10] [--stall-takeover] [--methods meancrft,meancrft_plus,iadrl]   # the default
        [--k all,1] [--recovery [ugv | ugv,uav]]

Methods are names of ``meancrft_rl.mission.METHODS`` or ``meancrft+<switch>+...`` (the paper's
MEANCRFT with some of ``meancrft_rl.mission.config.SWITCHES`` on; ``meancrft_plus`` has them all).
``--k`` gives K (``coalition.coalitions_per_zone``) of the MEANCRFT methods, one row per value
(``all``: every coalition serves each zone together). ``--stall-takeover``
adds the ``stall_takeover`` switch to every MEANCRFT method that lacks it (``meancrft`` ->
``meancrft+stall_takeover``; ``meancrft_plus`` has it).

Each seed runs, per method M and K, ``evaluate.py run=runs/results/A_seedS env=paper seed=S
mission.episodes=N mission.methods=[M] mission.controllers=[learned]`` (``coalition.coalitions_per_zone=K``
where K is not ``all``; ``[learned,recovering]`` with ``--recovery``: the same models, and the same
with the scripted controller taking over the stalled vehicles of the groups given, UGVs by default,
row beside row) plus the overrides of the options given (into
``runs/results/A_seedS/paper[_reachL][_marginM][_rR][_takeover][_recovery[-ugv-uav]]/M[_KK]``) and the table (per
seed, then the mean over seeds; a row of K = k names its method ``M (K=k)``) replaces the
``learned_A<same suffix>`` section of ``runs/results/mission_learned.md``. An evaluation whose ``metrics.json`` is
already in that folder with as many episodes, and whose ``method.json`` records the same method
configuration and K, is reused (delete it to rerun); it was computed on this machine from the same
models. A folder without ``method.json`` (evaluated before the method names changed) is evaluated again.

Every number of the table comes from the run directories on this machine: a seed whose run
directory is missing (or has not finished both training stages) is an error, naming the command
that trains it; nothing is read from results kept elsewhere. Per-seed completion carries its 95%
Wilson interval over the episodes, the mean over seeds the 95% Student-t interval over the seeds.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.report import mean_with_ci, rate_with_ci, update_section  # noqa: E402
from meancrft_rl.io import atomic_write_text  # noqa: E402

METHODS = ("meancrft", "meancrft_plus", "iadrl")
RESULTS_MD = ROOT / "runs" / "results" / "mission_learned.md"


SETTINGS = {"launch_reach": ("mission.launch_reach", "reach", float),
            "battery_margin": ("mission.battery_margin", "margin", float),
            "zone_radius": ("coalition.zone_radius", "r", float)}
"""Mission settings the table can vary: option name -> (Hydra override key, suffix, type), in
metres (``--zone-radius 10``). ``--stall-takeover`` is a switch of the methods' names instead
(:func:`with_stall_takeover`), suffix ``_takeover``."""


def with_stall_takeover(name: str) -> str:
    """The method ``name`` with the ``stall_takeover`` switch on: ``meancrft`` ->
    ``meancrft+stall_takeover``, ``meancrft+<switches>`` -> ``meancrft+<switches>+stall_takeover``;
    ``meancrft_plus`` (which has it) and the baselines unchanged."""
    if name == "meancrft":
        return "meancrft+stall_takeover"
    if name.startswith("meancrft+") and "stall_takeover" not in name.split("+")[1:]:
        return name + "+stall_takeover"
    return name


def variant(settings: dict[str, float], recovered: tuple[str, ...] = (), takeover: bool = False) -> str:
    """Suffix naming the mission settings that differ from the defaults, ``_takeover`` with
    ``--stall-takeover``, and ``_recovery`` when the recovering controller is evaluated too
    (``_recovery-ugv-uav`` when it takes over other groups than the UGVs alone; of the output
    folder, the saved rows and the docs section)."""
    recovery = "" if not recovered else "_recovery" + ("" if recovered == ("ugv",) else "-" + "-".join(recovered))
    return ("".join(f"_{SETTINGS[k][1]}{v:g}" for k, v in settings.items()) + ("_takeover" if takeover else "")
            + recovery)


def method_record(name: str, k: str) -> dict:
    """What ``method.json`` of an evaluation folder holds: the method's full configuration and K,
    so that a folder evaluated under another meaning of the same name is not reused."""
    from meancrft_rl.mission.config import method

    return {"method": dataclasses.asdict(method(name)), "K": k}


def evaluate(algo: str, seed: int, episodes: int, settings: dict[str, float], methods=METHODS,
             recovered: tuple[str, ...] = (), ks: tuple[str, ...] = ("all",), takeover: bool = False) -> tuple[dict, dict]:
    """Metrics per method (keys ``<method>[ (K=<K>)]/<algo>[+recovery]``) and the run's training results.
    Each method and K is evaluated on its own into ``<out>/<method>[_K<K>]`` (every method runs the same
    episodes whether evaluated alone or together), so adding a method to the table reruns only
    that method. ``ks`` apply to the MEANCRFT methods; the baselines run with K = all."""
    run = ROOT / "runs" / "results" / f"{algo}_seed{seed}"
    suffix = "paper" + variant(settings, recovered, takeover)
    results = json.loads((run / "results.json").read_text())
    if not {"ugv", "uav"} <= set(results):
        sys.exit(f"{run.relative_to(ROOT)} has not finished training both groups (its results.json holds {sorted(results)})")
    training = {g: {"success_rate": results[g]["success_rate"]} for g in ("ugv", "uav")}
    out = run / suffix
    controllers = ("learned", "recovering") if recovered else ("learned",)
    metrics = {}
    for name in methods:
        if takeover:
            name = with_stall_takeover(name)
        for k in (ks if name.startswith("meancrft") else ("all",)):
            label = name if k == "all" else f"{name} (K={k})"
            folder = out / (name if k == "all" else f"{name}_K{k}")
            done, record = folder / "metrics.json", folder / "method.json"
            saved = json.loads(done.read_text()) if done.exists() else {}  # one key per controller, "<method>/<controller>"
            current = method_record(name, k)
            if (len(saved) != len(controllers) or any(m["episodes"] != episodes for m in saved.values())
                    or not record.exists() or json.loads(record.read_text()) != current):
                overrides = [f"run={run}", "env=paper", f"seed={seed}", f"mission.episodes={episodes}",
                             f"mission.methods=[{name}]", f"mission.controllers=[{','.join(controllers)}]",
                             "mission.media=false", "progress_bar=false", f"hydra.run.dir={folder}"]
                overrides += [f"{SETTINGS[key][0]}={v}" for key, v in settings.items()]
                if k != "all":
                    overrides.append(f"coalition.coalitions_per_zone={int(k)}")
                if recovered:
                    overrides.append(f"mission.recovered_groups=[{','.join(recovered)}]")
                subprocess.run([sys.executable, str(ROOT / "evaluate.py"), *overrides], cwd=ROOT, check=True)
                atomic_write_text(record, json.dumps(current, indent=2))
            rows = json.loads(done.read_text())
            metrics.update({label + key[len(name):]: m for key, m in rows.items()})  # "<method>/<controller>"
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
    parser.add_argument("--methods", default=",".join(METHODS),
                        help="comma-separated mission methods: names of METHODS or meancrft+<switch>+...")
    parser.add_argument("--k", default="all", help="comma-separated K (coalition.coalitions_per_zone) of the MEANCRFT "
                                                   "methods, one row each: 'all' and/or integers, e.g. all,1")
    for name, (key, _, kind) in SETTINGS.items():
        parser.add_argument("--" + name.replace("_", "-"), type=kind, default=None, help=f"{key} (metres)")
    parser.add_argument("--stall-takeover", action="store_true",
                        help="add the stall_takeover switch to the MEANCRFT methods that lack it "
                             "(meancrft -> meancrft+stall_takeover; suffix _takeover)")
    parser.add_argument("--recovery", nargs="?", const="ugv", default=None, metavar="GROUPS",
                        help="mission.controllers=[learned,recovering]: also with the scripted controller taking over "
                             "the stalled vehicles of these comma-separated groups (mission.recovered_groups; default ugv)")
    args = parser.parse_args()
    settings = {k: getattr(args, k) for k in SETTINGS if getattr(args, k) is not None}
    recovered = tuple(args.recovery.split(",")) if args.recovery else ()
    methods = tuple(args.methods.split(","))
    ks = tuple(args.k.split(","))
    from meancrft_rl.mission.config import method

    for name in methods:  # an unknown name or K fails before any evaluation
        method(with_stall_takeover(name) if args.stall_takeover else name)
    for k in ks:
        if k != "all" and not (k.isdigit() and int(k) >= 1):
            parser.error(f"--k takes 'all' or positive integers, not {k!r}")
    seeds = [int(s) for s in args.seeds.split(",")]
    missing = missing_runs(args.algo, seeds)
    if missing:
        sys.exit(f"no finished training run for seeds {missing} of algo={args.algo} on this machine (runs/results/"
                 f"{args.algo}_seedS/results.json); train them first: python train.py algo={args.algo} seed=S "
                 f"hydra.run.dir=runs/results/{args.algo}_seedS, or leave them out with --seeds")
    rows = {s: evaluate(args.algo, s, args.episodes, settings, methods, recovered, ks, args.stall_takeover) for s in seeds}
    text = table(rows)
    print(text)
    update_section(f"learned_{args.algo}" + variant(settings, recovered, args.stall_takeover), text, path=RESULTS_MD)


if __name__ == "__main__":
    main()

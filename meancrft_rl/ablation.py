"""From the paper's system to ``meancrft_plus``, one improvement at a time (``docs/paper.md``).

    python -m meancrft_rl.ablation --paper-runs runs/p0 runs/p1 runs/p2 --learn-runs runs/l0 runs/l1 runs/l2 --jobs 2

Every step adds one improvement to the step before, in this order: the mission switches of
``meancrft_plus`` (:data:`~meancrft_rl.mission.config.SWITCHES`; no retraining), the scripted
recovery controller, the training (the models of ``preset=learn`` runs instead of
``preset=paper`` runs), and last the world's target placement (clustered instead of the
paper's uniform; that changes the task, not the method). Each step flies the models of every
run (one per training seed) on the same paper-world episodes (``preset=paper``: 2000 m, 10
targets, 2 UGVs + 8 UAVs, R = 25 m); ``--scripted`` adds the scripted navigation as a second
series of the mission steps. ``--jobs`` flies each step's episodes in that many processes;
``--combine`` joins the ``ablation.csv`` of several calls (e.g. one per seed) into one table.
Writes ``ablation.csv`` (one row per step and run), ``ablation.md`` (mean and 95% interval per
step: over the runs when there are several, over the episodes for one) and ``ablation.png``
(the paper's four panels as bars).
"""

from __future__ import annotations

import argparse
import csv
import io
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence

from .io import atomic_write_text
from .mission.config import SWITCHES

__all__ = ["Step", "STEPS", "run_ablation", "combine", "main"]


@dataclass(frozen=True)
class Step:
    """One row of the ablation: what it adds, the method it flies, and with what."""

    label: str
    tag: str  # the step's short name in the figure, after its number
    method: str
    models: str  # "paper" | "learn": whose runs' models drive
    recovering: bool = False
    placement: str = "uniform"


def _steps() -> tuple[Step, ...]:
    method, steps = "meancrft", [Step("paper (preset=paper)", "paper", "meancrft", "paper")]
    for s in SWITCHES:
        method += f"+{s.name}"
        steps.append(Step(f"+ {s.name}", f"+{s.name}", method, "paper"))
    plus = "meancrft_plus"
    steps += [Step("+ recovery controller", "+recovery", plus, "paper", recovering=True),
              Step("+ project training (preset=learn)", "+training", plus, "learn", recovering=True),
              Step("+ clustered targets (another world)", "+clustered", plus, "learn", recovering=True,
                   placement="clustered")]
    return tuple(steps)


STEPS = _steps()
"""The ablation's steps, in order; the mission steps need no retraining."""

METRICS = ("completion_rate", "accuracy", "steps_per_episode", "completion_time", "collisions_per_1k", "uavs_lost")


def mission_world(placement: str):
    """The paper's mission world of ``python evaluate.py preset=paper`` with ``placement`` targets,
    and that config (composed from the packaged configs, so the preset is the one source)."""
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from .cli import schema
    from .cli.evaluate import mission_config

    schema.register()
    GlobalHydra.instance().clear()
    with initialize_config_module("meancrft_rl.conf", version_base="1.3"):
        cfg = compose("evaluate", overrides=["preset=paper", f"env.mission.target_placement={placement}"])
    return mission_config(cfg), cfg


def _models(run: Path):
    from omegaconf import OmegaConf

    from .algos import load_model
    from .cli.evaluate import training_layouts

    _check_run(run)
    models = {g: load_model(run / f"{g}_model.pt", verbose=0) for g in ("ugv", "uav")}
    return models, training_layouts(OmegaConf.load(run / "config.yaml").env)


def run_ablation(paper_runs: Sequence[Path], learn_runs: Sequence[Path], episodes: int = 1000, seed: int = 50_000,
                 scripted: bool = False, out: Optional[Path] = None, jobs: int = 1) -> list[dict]:
    """One row per step, run and series (``series``: the runs' algorithm, or ``scripted``);
    ``jobs`` processes fly shares of each (step, run) pair's episodes side by side
    (:func:`~meancrft_rl.mission.evaluate.evaluate_methods`), with the same rows as one."""
    if not paper_runs and not learn_runs and not scripted:
        raise ValueError("nothing to evaluate: give --paper-runs, --learn-runs or --scripted")
    if not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be a positive integer, got {jobs!r}")
    runs = {"paper": [str(r) for r in paper_runs], "learn": [str(r) for r in learn_runs]}
    for run in runs["paper"] + runs["learn"]:
        _check_run(Path(run))
    worlds = {placement: mission_world(placement)[0] for placement in dict.fromkeys(s.placement for s in STEPS)}
    pairs = []
    for i, step in enumerate(STEPS):
        pairs += [(i, run) for run in runs[step.models]]
        if scripted and step.models == "paper" and not step.recovering:
            pairs.append((i, "scripted"))
    rows = []
    for i, run in pairs:
        rows.append(_evaluate(worlds[STEPS[i].placement], i, run, episodes, seed, jobs))
        if out is not None:  # after every row: an interrupted ablation keeps what it finished
            write(out, rows)
    return rows


def _check_run(run: Path) -> None:
    if not (run / "config.yaml").is_file():
        raise ValueError(f"{run} is not a train.py run (no config.yaml)")


def _evaluate(world, index: int, run: str, episodes: int, seed: int, jobs: int) -> dict:
    """The row of step ``index`` flown by the models of ``run`` (or ``"scripted"``)."""
    from .mission.evaluate import evaluate_methods

    step, started = STEPS[index], time.perf_counter()
    controllers, layouts = ("scripted", None) if run == "scripted" else _models(Path(run))
    recover = ("ugv", "uav") if step.recovering and controllers != "scripted" else ()
    metrics = evaluate_methods(world, [step.method], controllers, episodes=episodes, seed=seed, layouts=layouts,
                               recover=recover, jobs=jobs)[step.method]
    series = "scripted" if controllers == "scripted" else type(controllers["ugv"]).__name__.lower()
    return {"step": index, "x": step.label, "method": series, "run": run, "episodes": metrics["episodes"],
            "seconds": round(time.perf_counter() - started, 1),
            **{k: metrics[k]["total"] if k == "collisions_per_1k" else metrics[k] for k in METRICS},
            "steps_per_episode_std": metrics["steps_per_episode_std"]}


def write(out: Path, rows: list[dict]) -> None:
    """``ablation.csv``, ``ablation.md`` and ``ablation.png`` of ``rows`` in ``out``."""
    from .viz.plots import experiment_figure

    out.mkdir(parents=True, exist_ok=True)
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(dict.fromkeys(k for r in rows for k in r)))  # older CSVs lack columns
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(out / "ablation.csv", buffer.getvalue())
    atomic_write_text(out / "ablation.md", markdown(rows))
    tagged = [{**r, "x": f"{r['step']} {STEPS[int(r['step'])].tag}"} for r in rows]
    experiment_figure(tagged, out / "ablation.png", "", "From preset=paper to meancrft_plus, one improvement at a time")


def markdown(rows: list[dict]) -> str:
    """The table: one line per step and series, each metric as mean [95% interval]."""
    from .viz.plots import metric_interval

    names = {"completion_rate": "completion", "accuracy": "accuracy", "steps_per_episode": "steps (completed)",
             "completion_time": "completion time", "collisions_per_1k": "collisions / 1K", "uavs_lost": "UAVs lost"}
    lines = ["| step | series | runs | " + " | ".join(names[k] for k in METRICS) + " |",
             "|---|---|---|" + "---|" * len(METRICS)]
    keys = list(dict.fromkeys((r["step"], r["x"], r["method"]) for r in rows))
    for step, label, series in keys:
        group = [r for r in rows if r["step"] == step and r["method"] == series]
        cells = []
        for k in METRICS:
            mean, lo, hi, kind = metric_interval(k, group)
            digits = 3 if k in ("completion_rate", "accuracy", "uavs_lost") else 0
            cells.append("—" if mean != mean else f"{mean:.{digits}f}" + ("" if lo != lo else f" [{lo:.{digits}f}, {hi:.{digits}f}]"))
        lines.append(f"| {step}. {label} | {series} | {len(group)} × {group[0]['episodes']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def combine(folders: Sequence[Path], out: Path) -> list[dict]:
    """The rows of the ``ablation.csv`` of ``folders`` (calls on different runs), written to ``out``."""
    rows = []
    for folder in folders:
        path = Path(folder) / "ablation.csv"
        if not path.is_file():
            raise ValueError(f"{folder} holds no ablation.csv")
        for r in csv.DictReader(path.open()):
            rows.append({k: _number(v) for k, v in r.items()})
    if not rows:
        raise ValueError("the ablation.csv files hold no rows")
    rows.sort(key=lambda r: (r["step"], r["method"] == "scripted", r["run"]))
    write(Path(out), rows)
    return rows


def _number(text: str):
    """A CSV cell back as the int, float or None it was written from (strings stay strings)."""
    if text == "":
        return None
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def main(argv: Optional[list[str]] = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m meancrft_rl.ablation", description=__doc__.split("\n\n")[0])
    parser.add_argument("--paper-runs", nargs="*", default=[], help="train.py preset=paper run folders, one per seed")
    parser.add_argument("--learn-runs", nargs="*", default=[], help="train.py (preset=learn) run folders, one per seed")
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=50_000, help="seed of the mission episodes (the same for every step)")
    parser.add_argument("--scripted", action="store_true", help="also fly the mission steps with scripted navigation")
    parser.add_argument("--combine", nargs="*", type=Path, default=None,
                        help="instead: join the ablation.csv of these folders (e.g. one call per seed) into --out")
    parser.add_argument("--jobs", type=int, default=1, help="processes flying shares of each step's episodes side by side")
    parser.add_argument("--threads", type=int, default=1,
                        help="torch threads of this process (as train.py's threads=1: calls side by side do not "
                             "oversubscribe the cores)")
    parser.add_argument("--out", type=Path, default=Path("runs/ablation"))
    args = parser.parse_args(argv)
    if args.threads < 1:
        parser.error(f"--threads must be a positive integer, got {args.threads}")
    import torch

    torch.set_num_threads(args.threads)
    if args.combine is not None:
        rows = combine(args.combine, args.out)
    else:
        rows = run_ablation(args.paper_runs, args.learn_runs, args.episodes, args.seed, args.scripted, args.out,
                            args.jobs)
    print(markdown(rows))
    print(f"wrote {args.out}/ablation.csv, ablation.md and ablation.png")


if __name__ == "__main__":
    main()

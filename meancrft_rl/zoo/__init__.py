"""Pretrained models that ship with the package, as rl-zoo ships its agents.

Each entry is a folder ``meancrft_rl/zoo/<name>/`` with a run's ``ugv_model.pt`` and
``uav_model.pt``, its resolved ``config.yaml``, its training ``results.json`` and
``meta.json``: the command that trained it and a reference evaluation (a fixed set of mission
episodes) that :func:`reference_evaluation` reproduces and a test checks.

>>> from meancrft_rl import zoo
>>> models = zoo.load("mappo")          # {"ugv": MAPPO, "uav": MAPPO}
>>> zoo.names()

``python evaluate.py pretrained=<name>`` flies them in the mission with no training.
``python -m meancrft_rl.zoo <run folder> <name> --command "..."`` adds an entry.
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path
from typing import Any

from ..algos import load_model
from ..io import atomic_write_text
from ..world.observation import vehicle_layout

ROOT = Path(__file__).resolve().parent
FILES = ("ugv_model.pt", "uav_model.pt", "config.yaml", "results.json")
REFERENCE = {"methods": ["meancrft", "meancrft_plus"], "episodes": 16, "seed": 77_000}
"""The reference evaluation: these methods on these mission episodes of the default world."""


def names() -> list[str]:
    """The shipped models."""
    return sorted(d.name for d in ROOT.iterdir() if (d / "meta.json").is_file())


def path(name: str) -> Path:
    """The folder of a shipped model, a clear error for an unknown name."""
    if name not in names():
        raise ValueError(f"no pretrained model {name!r}; shipped: {names()}")
    return ROOT / name


def load(name: str, device="cpu") -> dict[str, Any]:
    """``{"ugv": model, "uav": model}`` of a shipped entry, loaded for prediction."""
    folder = path(name)
    models = {group: load_model(folder / f"{group}_model.pt", device=device, verbose=0) for group in ("ugv", "uav")}
    for group, model in models.items():
        model.observation_layout = _with_default_scales(model.observation_layout, aerial=group == "uav")
    return models


def _with_default_scales(layout: list, aerial: bool) -> list:
    """``layout`` with the default observation scales where its checkpoint, saved before scales
    were recorded, has none: every shipped model was trained by ``train.py`` in the default world."""
    default = {b.name: b.scale for b in vehicle_layout(0, 0, 0, 0, aerial=aerial).blocks}
    return [b if "scale" in b else {**b, "scale": default[b["name"]]} for b in layout]


def meta(name: str) -> dict[str, Any]:
    return json.loads((path(name) / "meta.json").read_text())


def reference_evaluation(models: dict[str, Any]) -> dict[str, Any]:
    """The mission metrics of ``models`` on :data:`REFERENCE`'s episodes (the default mission
    world, on the fast preset's observation layouts)."""
    from ..mission import MissionConfig
    from ..mission.evaluate import evaluate_methods

    return evaluate_methods(MissionConfig(), REFERENCE["methods"], models, episodes=REFERENCE["episodes"],
                            seed=REFERENCE["seed"])


def package(run: Path, name: str, command: str) -> Path:
    """Copy a ``train.py`` run's models, config and results into ``zoo/<name>/`` with the
    command that made it and its reference evaluation."""
    run, folder = Path(run), ROOT / name
    missing = [f for f in FILES if not (run / f).is_file()]
    if missing:
        raise ValueError(f"{run} is not a finished train.py run: it lacks {missing}")
    folder.mkdir(parents=True, exist_ok=True)
    for f in FILES:
        shutil.copyfile(run / f, folder / f)
    reference = reference_evaluation({g: load_model(folder / f"{g}_model.pt", verbose=0) for g in ("ugv", "uav")})
    atomic_write_text(folder / "meta.json", json.dumps({"command": command, "reference": {**REFERENCE, "metrics": reference}},
                                                       indent=2))
    return folder


def main() -> None:
    parser = argparse.ArgumentParser(description="Add a finished train.py run to the shipped models.")
    parser.add_argument("run", type=Path)
    parser.add_argument("name")
    parser.add_argument("--command", required=True, help="the command that trained the run")
    args = parser.parse_args()
    print(package(args.run, args.name, args.command))


if __name__ == "__main__":
    main()

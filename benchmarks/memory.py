"""Memory: MADDPG's replay buffer per preset, and the peak RSS of each preset's training run.

Usage:
    python benchmarks/memory.py                    # buffer sizes (seconds)
    python benchmarks/memory.py --runs 200000      # also each preset's run, 200K frames per stage

Presets are the algos of ``conf/algo/`` and ``maddpg``, ``mappo`` with ``preset=paper`` (the
paper's values, rows ``maddpg preset=paper``). Buffer sizes come from ``MADDPG.replay_buffer_nbytes`` (tests pin it to what the storages
allocate) for the envs of ``conf/env/{fast,paper}.yaml`` and the paper's 8 and 16 UAVs. Runs are
``train.py algo=<algo> [preset=paper] env=<env> group=uav total_timesteps=<frames>`` (both training stages and
the demos, no mission stage) in a child process whose peak RSS is read from
``resource.getrusage(RUSAGE_CHILDREN)``. Writes its section of docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.report import machine, update_section  # noqa: E402
from meancrft_rl.algos import MADDPG  # noqa: E402
from meancrft_rl.cli import schema  # noqa: E402
from meancrft_rl.cli.schema import group_hyperparameters, kwargs_of  # noqa: E402
from meancrft_rl.envs import UAVEnv, UGVEnv  # noqa: E402

PRESETS = [p.stem for p in sorted((ROOT / "conf" / "algo").glob("*.yaml"))] + ["maddpg preset=paper", "mappo preset=paper"]
"""``<algo>`` (``preset=learn``) or ``<algo> preset=paper``: the train.py overrides of a row."""
ENVS = {"ugv": UGVEnv, "uav": UAVEnv}


def _overrides(preset: str) -> list[str]:
    """The train.py overrides of a :data:`PRESETS` entry: ``maddpg preset=paper`` ->
    ``["algo=maddpg", "preset=paper"]``."""
    algo, *rest = preset.split()
    return [f"algo={algo}", *rest]


def _config(algo: str, env: str):
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        return compose(config_name="config", overrides=[*_overrides(algo), f"env={env}"])  # env= wins over preset=paper's


def _plain_nbytes(spec) -> int:
    """A ``TensorDictReplayBuffer`` of the same entries: float32 observation and next
    observation, action and reward, bool done and terminated, TorchRL's int64 index."""
    n = spec.n_agents
    return 4 * (2 * n * spec.observation_dim + n * spec.action_dim + n) + 2 * n + 8


def buffer_rows() -> list[str]:
    rows = ["| preset | env | group (agents) | observation dtype | bytes per transition (plain buffer) | "
            "10^6 transitions (plain buffer) |", "|---|---|---|---|---:|---:|"]
    cases = [(algo, env, group, {}) for algo in PRESETS if algo.startswith("maddpg")
             for env in ("fast", "paper") for group in ("ugv", "uav")]
    cases += [(algo, "paper", "uav", {"n_ugvs": 4, "n_uavs": 16}) for algo in PRESETS if algo.startswith("maddpg")]
    for algo, env_name, group, change in cases:
        cfg = _config(algo, env_name)
        kwargs = {**kwargs_of(cfg.env[group]), **change, "num_envs": 8}
        kwargs.pop("reward")
        env = ENVS[group](**kwargs)
        hyper = {**group_hyperparameters(cfg.algo, group), "buffer_size": 10**6}
        model = MADDPG(env, group, verbose=0, **hyper)
        per, full = model.transition_nbytes(), model.replay_buffer_nbytes()
        plain = _plain_nbytes(model.spec)
        rows.append(f"| {algo} | {env_name} | {group} ({model.spec.n_agents}) | {model.config.replay_observation_dtype} "
                    f"| {per:,} ({plain:,}) | {full / 1e9:.2f} GB ({plain * 10**6 / 1e9:.2f} GB) |")
    return rows


def run_rows(frames: int) -> list[str]:
    rows = ["| preset | env | peak RSS | wall |", "|---|---|---:|---:|"]
    for algo in PRESETS:
        for env in ("fast", "paper"):
            start = time.perf_counter()
            child = subprocess.Popen([sys.executable, "train.py", *_overrides(algo), f"env={env}", "group=uav",
                                      f"total_timesteps={frames}", "progress_bar=false",
                                      "hydra.run.dir=runs/memory_benchmark"],
                                     cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            _, status, usage = os.wait4(child.pid, 0)  # this child's own peak, in KB
            child.returncode = os.waitstatus_to_exitcode(status)
            if child.returncode:
                raise SystemExit(f"train.py {' '.join(_overrides(algo))} env={env} failed with exit code {child.returncode}")
            rows.append(f"| {algo} | {env} | {usage.ru_maxrss / 1024:,.0f} MB | {(time.perf_counter() - start) / 60:.1f} min |")
            print(rows[-1], flush=True)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=None, metavar="FRAMES",
                        help="also train every preset on both envs for FRAMES frames per stage and report peak RSS")
    args = parser.parse_args()
    torch.set_num_threads(1)
    schema.register()
    table = "\n".join(buffer_rows())
    print(table)
    text = ("## Memory\n\nCommand: `python benchmarks/memory.py` (buffer sizes). MADDPG's replay buffer "
            "(`CompactReplayBuffer`) stores each observation once, with the action, reward, done and terminated of "
            "every transition and the numbers of its two observation cells; spare cells hold the terminal "
            "observations of episode ends. In brackets: a plain `TensorDictReplayBuffer` of the same entries, which "
            "stores every observation twice (the layout before). `LazyTensorStorage` reserves the whole buffer at "
            "the first write and its pages fill as it fills; `storage=\"memmap\"` keeps it on disk.\n\n" + table + "\n")
    if args.runs is not None:
        runs = "\n".join(run_rows(args.runs))
        text += (f"\nPeak RSS of each preset's training run, `python benchmarks/memory.py --runs {args.runs}`: "
                 f"`train.py algo=<algo> [preset=paper] env=<env> group=uav total_timesteps={args.runs}` (both training stages "
                 f"and the demos, {args.runs:,} frames each; no mission stage), one run at a time. A MADDPG run of "
                 "more frames grows by its buffer's pages up to the size above.\n\n" + runs + "\n")
    text += f"\nMachine: {machine()}.\n"
    update_section("memory", text)


if __name__ == "__main__":
    main()

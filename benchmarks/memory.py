"""Replay-buffer size of MADDPG for the paper's 10^6 transitions, per training configuration.

Usage: ``python benchmarks/memory.py`` (writes its section of docs/benchmarks.md). The peak RSS
of the default run is measured with ``/usr/bin/time -v python train.py`` (numbers below).
"""

from __future__ import annotations

import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.report import update_section  # noqa: E402
from meancrft_rl.algos import MADDPG  # noqa: E402
from meancrft_rl.envs import UAVEnv, UGVEnv  # noqa: E402

PEAK_RSS_DEFAULT_RUN = ("667 MB, 20 min 7 s wall (measured alone on 2026-12-18, with PyTorch's huge pages; "
                        "an earlier, faster spell of the machine gave 1.16 GB and 13 min 1 s, before the mission "
                        "stage had its recovery rows)")


def main() -> None:
    torch.set_num_threads(1)
    envs = {
        "UGVEnv, 3 UGVs, 3 targets, 3 obstacles": UGVEnv(num_envs=8, n_ugvs=3, n_targets=3, n_obstacles=3),
        "UGVEnv fast preset (2 UGVs, 2 targets, 3 obstacles)": UGVEnv(num_envs=8),
        "UAVEnv fast preset (4 UAVs, 4 targets, 2 obstacles)": UAVEnv(num_envs=8),
    }
    rows = ["| environment | bytes per transition | 10^6 transitions |", "|---|---:|---:|"]
    for name, env in envs.items():
        model = MADDPG(env, env.groups[0], verbose=0)
        per = model.transition_nbytes()
        rows.append(f"| {name} | {per:,} | {per * 10**6 / 1e9:.2f} GB |")
    table = "\n".join(rows)
    print(table)
    update_section("memory", (
        "## Memory\n\nCommand: `python benchmarks/memory.py`. MADDPG's replay buffer stores, per env frame, every agent's "
        "float32 observation, next observation, action and reward, bool done and terminated, and an int64 index "
        "(`MADDPG.transition_nbytes`); `LazyTensorStorage` reserves the whole buffer at the first write but pages "
        "fill as it fills, and `storage=\"memmap\"` keeps it on disk.\n\n" + table + "\n\n"
        f"Peak RSS of the default run (`/usr/bin/time -v python train.py`: MAPPO, both training stages, then the mission "
        "stage, fast preset): "
        f"{PEAK_RSS_DEFAULT_RUN}.\n"))


if __name__ == "__main__":
    main()

"""Where the time of one batched step goes (UGVEnv, 1024 envs, 8 UGVs, random actions).

Usage: ``python experiments/step_profile.py`` (prints the table). It runs itself once more with
PyTorch's transparent huge pages off (``THP_MEM_ALLOC_ENABLE=0``, which ``import meancrft_rl``
otherwise sets to 1) for the rollout rows, to show what the pages buy.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.report import best_of_interleaved, machine, ms_per_call  # noqa: E402
from benchmarks.env_throughput import ReplayedTask, make_env  # noqa: E402
from meancrft_rl.envs.base import MultiGroupEnv  # noqa: E402

NUM_ENVS, N_UGVS = 1024, 8
REPEATS = 40
ROUNDS = 5
"""Each row is the fastest of ``ROUNDS`` rounds of ``REPEATS`` calls; every round measures every
row once (:func:`report.best_of_interleaved`), so a slow spell of the machine hits all rows."""


def per_call_ms(fn):
    """A measure: milliseconds per call of ``fn`` over ``REPEATS`` calls."""
    return lambda: ms_per_call(fn, REPEATS)


def per_rollout_step_ms(env):
    """A measure: milliseconds per step of ``env.rollout(REPEATS)`` (its reset and stacking included)."""
    env.rollout(REPEATS, break_when_any_done=False)  # see env_throughput.rollout_rate

    def measure() -> float:
        start = time.perf_counter()
        env.rollout(REPEATS, break_when_any_done=False)
        return (time.perf_counter() - start) / REPEATS * 1e3
    return measure


ROLLOUT_ROWS = {
    "`env.rollout`, per step (includes stacking the rollout)": lambda env: env,
    "the same `env.rollout` with no simulation (TorchRL's part: `ReplayedTask` returns one precomputed step)":
        lambda env: MultiGroupEnv(ReplayedTask(env.task)),
}
"""Rows timed twice: in this process, and in a fresh one with PyTorch's huge pages off."""
SMALL_PAGES = "THP_MEM_ALLOC_ENABLE=0"


def rollout_measures(env) -> dict:
    return {name: per_rollout_step_ms(wrap(env)) for name, wrap in ROLLOUT_ROWS.items()}


def rollouts_with_small_pages() -> dict[str, float]:
    """The rollout rows measured by a fresh interpreter running this script with ``--rollouts-only``
    and huge pages off (the setting only counts before PyTorch's first allocation)."""
    done = subprocess.run([sys.executable, __file__, "--rollouts-only"], env={**os.environ, "THP_MEM_ALLOC_ENABLE": "0"},
                          capture_output=True, text=True, check=True)
    return json.loads(done.stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--rollouts-only", action="store_true", help=argparse.SUPPRESS)  # the THP-off child run
    args = parser.parse_args()
    torch.set_num_threads(1)
    if args.rollouts_only:
        print(json.dumps(best_of_interleaved(rollout_measures(make_env("UGVEnv", NUM_ENVS, N_UGVS)), ROUNDS, key=min)))
        return
    env = make_env("UGVEnv", NUM_ENVS, N_UGVS)
    task = env.task
    actions = np.random.default_rng(0).uniform(-1, 1, (NUM_ENVS, N_UGVS, 2))
    outcome = task.world.step(actions)
    td = env.reset()
    td["ugv", "action"] = torch.as_tensor(actions, dtype=torch.float32)
    rows = best_of_interleaved({
        "world physics and rules (`World.step`)": per_call_ms(lambda: task.world.step(actions)),
        "observations (`Task.observe`, fresh geometry)": per_call_ms(lambda: (task.world.refresh(), task.observe())),
        "rewards r1-r3 + progress": per_call_ms(lambda: task._reward(outcome)),
        "episode info": per_call_ms(task.info),
        "whole numpy task step": per_call_ms(lambda: task.step({"ugv": actions})),
        "TorchRL `env.step` (numpy step + conversion + TensorDicts)": per_call_ms(lambda: env.step(td.clone(False))),
        "full reset of the 1024 envs (`env.reset()`: scenarios + assignment; once per `env.rollout`)": per_call_ms(env.reset),
        **rollout_measures(env),
    }, ROUNDS, key=min)
    small = rollouts_with_small_pages()
    table = "\n".join([f"| part | ms per batched step | with `{SMALL_PAGES}` |", "|---|---:|---:|",
                       *(f"| {k} | {v:.2f} | {f'{small[k]:.2f}' if k in small else ''} |" for k, v in rows.items())])
    print(f"Machine: {machine()}.\n\n{table}")


if __name__ == "__main__":
    main()

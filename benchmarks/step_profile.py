"""Where the time of one batched step goes (UGVEnv, 1024 envs, 8 UGVs, random actions).

Usage: ``python benchmarks/step_profile.py`` (writes its section of docs/benchmarks.md). It runs
itself once more with PyTorch's transparent huge pages off (``THP_MEM_ALLOC_ENABLE=0``, which
``import meancrft_rl`` otherwise sets to 1) for the rollout rows, to show what the pages buy.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.report import best_of_interleaved, machine, ms_per_call, update_section  # noqa: E402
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
    torch.set_num_threads(1)
    if sys.argv[1:] == ["--rollouts-only"]:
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
    print(table)
    body = (
        "## Where a step's time goes (UGVEnv, 1024 envs, 8 UGVs, 8 targets, 3 obstacles, random actions)\n\n"
        f"Command: `python benchmarks/step_profile.py`. Machine: {machine()}.\n\n{table}\n\n"
        "What was removed after profiling: `take_along_axis` per feature (replaced by one row gather of packed "
        "features per sorted block), pairwise distances computed several times per step (now once, in "
        "`Relations`, in float32), square roots and corrections for envs without any contact (contacts are "
        "decided on squared distances and corrected only in the envs that have one), the per-block arrays of an "
        "observation and their concatenation (`ObservationWriter` writes each block into its columns), and at "
        "reset a distance test per placed disc and try (`Placer` tests all placed discs at once, only in the "
        "envs still without a place) and the per-env assignment bookkeeping (cost matrices built for all reset "
        "envs at once). Then arrays with a trailing axis of 2 (x, y): numpy loops over such pairs with a "
        "slow inner loop of length 2, so offsets are stored component-first (`geometry.offsets`, a view of "
        "`[2, B, N, M]`) and norms add the squared components instead of an `einsum`; "
        "the sorted blocks gather their inputs in order and encode only the kept entries (float32 sort keys), "
        "and `env.step` no longer computes the episode info twice: at commit `0204e1a`, before these, this "
        "script measured 6.89 ms of physics, 10.86 ms of observations, 17.67 ms for the numpy step and 22.57 ms "
        "per `env.rollout` step (`git worktree add /tmp/before 0204e1a`, copy this script into its "
        "`benchmarks/`, run it there). "
        "Since then the sorted blocks order their entries by sorting integers that pack each float32 key's bits "
        "with the entry's index (`observation.nearest_first`: the stable argsort's order, which numpy's "
        "vectorised sort gives only for unique keys). "
        "Then `import meancrft_rl` began to ask PyTorch for transparent huge pages (`THP_MEM_ALLOC_ENABLE=1`, "
        "unless the user set it): `env.rollout` stacks its steps into freshly allocated tensors of hundreds of "
        "MB, and faulting those in 4 KB pages cost more than the copy itself (the last column: the rollout rows "
        f"in a fresh interpreter with `{SMALL_PAGES}`). "
        "What remains is mostly memory traffic of arrays of `1024 x 8 x M` in the numpy step.\n")
    update_section("step_profile", body)


if __name__ == "__main__":
    main()

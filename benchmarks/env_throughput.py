"""Agent-steps per second of ``UGVEnv``/``UAVEnv`` against VMAS and PettingZoo MPE ``simple_spread``.

Measured in one run, side by side, with random actions:

* ``UGVEnv.rollout`` / ``UAVEnv.rollout`` (TorchRL, stacking the whole rollout, as training does);
* ``UGVEnv`` stepped by TorchRL's ``step_and_maybe_reset`` in a loop (no stacking of the rollout);
* TorchRL's rollout alone: ``UGVEnv``'s specs over a task that replays one precomputed step
  (:class:`ReplayedTask`), the most any simulator behind these specs could reach;
* the raw numpy task step, without TorchRL;
* VMAS ``simple_spread`` on the CPU, stepped natively and through TorchRL's ``VmasEnv.rollout``;
* PettingZoo MPE ``simple_spread`` (mpe2, continuous actions), one env in a Python loop.

Usage::

    python benchmarks/env_throughput.py            # prints the table and writes docs/benchmarks.md
    python benchmarks/env_throughput.py --quick    # fewer steps, prints only

Needs the ``bench`` extra (``pip install -e ".[bench]"``).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import baselines  # noqa: E402
from benchmarks.report import best_of_interleaved, machine, update_section  # noqa: E402
from meancrft_rl.envs import UAVEnv, UGVEnv  # noqa: E402
from meancrft_rl.envs.base import MultiGroupEnv  # noqa: E402

NUM_ENVS = (1, 64, 1024)
AGENTS = (4, 8)
REPEATS = 3
"""Each rate is the best of this many measurements (a fresh env each), in rounds that interleave the
columns of a row (:func:`report.best_of_interleaved`)."""
COMMAND = "python benchmarks/env_throughput.py"


def _steps(num_envs: int, quick: bool) -> int:
    steps = {1: 2000, 64: 400, 1024: 60}[num_envs]
    return max(steps // 5, 20) if quick else steps


def make_env(kind: str, num_envs: int, n_agents: int):
    """The env of a row: ``kind`` ("UGVEnv" or "UAVEnv") with ``n_agents`` learners (the profiles use 1024 x 8 UGVs)."""
    if kind == "UGVEnv":
        return UGVEnv(num_envs=num_envs, n_ugvs=n_agents, n_targets=n_agents, n_obstacles=3, n_terrain=1, seed=0)
    return UAVEnv(num_envs=num_envs, n_ugvs=2, n_uavs=n_agents, n_targets=n_agents, n_obstacles=3, seed=0)


class ReplayedTask:
    """Stands in for a task and returns one precomputed step (and reset) of ``task`` forever.

    ``MultiGroupEnv(ReplayedTask(task))`` has the same specs and hands TorchRL tensors of the
    same sizes as the real env, but simulates nothing: its rollout costs what TorchRL costs.
    """

    def __init__(self, task):
        self.groups, self.layouts, self.num_envs, self.n_agents = task.groups, task.layouts, task.num_envs, task.n_agents
        self._reset, self._info = task.reset(), task.info()
        self._step = task.step({g: np.zeros((task.num_envs, task.n_agents(g), 2)) for g in task.groups})

    def info(self):
        return self._info

    def reset(self, rows=None):
        return self._reset

    def step(self, actions):
        return self._step

    def seed(self, seed):
        pass


def rollout_rate(env, n_agents: int, steps: int) -> float:
    """Agent-steps per second of ``env.rollout(steps)``, after one untimed rollout of the same length:
    the first rollout of a process also pays for growing the memory that holds every step until
    the rollout is stacked (for our envs, numpy's observations), which later rollouts reuse."""
    env.rollout(steps, break_when_any_done=False)
    start = time.perf_counter()
    env.rollout(steps, break_when_any_done=False)
    return env.batch_size.numel() * n_agents * steps / (time.perf_counter() - start)


def step_loop_rate(env, n_agents: int, steps: int) -> float:
    """TorchRL ``step_and_maybe_reset`` in a loop: the env's cost without the rollout's stacking."""
    td = env.reset()

    def step(i):
        nonlocal td
        _, td = env.step_and_maybe_reset(env.rand_action(td))

    seconds = baselines.time_loop(step, steps, warmup=5)
    return env.batch_size[0] * n_agents * steps / seconds


def raw_rate(env, n_agents: int, steps: int) -> float:
    task, group = env.task, env.groups[0]
    pool = np.random.default_rng(0).uniform(-1, 1, (16, task.num_envs, n_agents, 2))

    def step(i):
        out = task.step({group: pool[i % 16]})
        ended = out.terminated | out.truncated
        if ended.any():
            task.reset(ended)

    seconds = baselines.time_loop(step, steps, warmup=5)
    return task.num_envs * n_agents * steps / seconds


def vmas_torchrl_rate(n_agents: int, num_envs: int, steps: int) -> float:
    from torchrl.envs.libs.vmas import VmasEnv

    env = VmasEnv("simple_spread", num_envs=num_envs, n_agents=n_agents, continuous_actions=True, max_steps=25,
                  device="cpu", seed=0)
    with torch.no_grad():
        return rollout_rate(env, n_agents, steps)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer steps; print only, do not write docs")
    args = parser.parse_args()
    torch.set_num_threads(1)
    rows = []
    results = {}
    for n in AGENTS:
        repeats = 1 if args.quick else REPEATS
        for num_envs in NUM_ENVS:
            steps = _steps(num_envs, args.quick)
            measures = {
                "UGVEnv.rollout": lambda: rollout_rate(make_env("UGVEnv", num_envs, n), n, steps),
                "UAVEnv.rollout": lambda: rollout_rate(make_env("UAVEnv", num_envs, n), n, steps),
                "UGVEnv step loop": lambda: step_loop_rate(make_env("UGVEnv", num_envs, n), n, steps),
                "TorchRL rollout alone": lambda: rollout_rate(
                    MultiGroupEnv(ReplayedTask(make_env("UGVEnv", num_envs, n).task)), n, steps),
                "UGV numpy step": lambda: raw_rate(make_env("UGVEnv", num_envs, n), n, steps),
                "VMAS native": lambda: baselines.vmas_simple_spread_agent_steps_per_second(n, num_envs, steps),
                "VMAS TorchRL rollout": lambda: vmas_torchrl_rate(n, num_envs, steps),
            }
            measures["MPE (1 env)"] = lambda: baselines.mpe_simple_spread_agent_steps_per_second(
                n, 400 if args.quick else 2000)
            r = best_of_interleaved(measures, repeats)
            results[(n, num_envs)] = r
            rows.append(f"| {n} | {num_envs} | " + " | ".join(f"{v:,.0f}" for v in r.values()) + " |")
            print(rows[-1], flush=True)
    header = "| agents | num_envs | " + " | ".join(results[(AGENTS[0], NUM_ENVS[0])]) + " |"
    table = "\n".join([header, "|" + "---:|" * (len(results[(AGENTS[0], NUM_ENVS[0])]) + 2), *rows])
    best = results[(8, 1024)]
    per_step_ms = {name: 1024 * 8 / best[name] * 1e3 for name in ("UGVEnv.rollout", "TorchRL rollout alone")}
    summary = (
        f"At 1024 envs and 8 agents `UGVEnv.rollout` runs {best['UGVEnv.rollout'] / best['VMAS TorchRL rollout']:.1f}x "
        f"VMAS through the same TorchRL rollout, {best['UGVEnv.rollout'] / best['VMAS native']:.1f}x VMAS's native "
        f"step loop and {best['UGVEnv.rollout'] / best['MPE (1 env)']:.0f}x MPE; the numpy step alone runs "
        f"{best['UGV numpy step'] / best['VMAS native']:.1f}x VMAS native. Of the {per_step_ms['UGVEnv.rollout']:.1f} ms "
        f"of a rollout step, TorchRL's part (the same rollout with UGVEnv's specs and no simulation) is "
        f"{per_step_ms['TorchRL rollout alone']:.1f} ms: on its own it runs "
        f"{best['TorchRL rollout alone'] / best['VMAS TorchRL rollout']:.1f}x VMAS and "
        f"{best['TorchRL rollout alone'] / best['MPE (1 env)']:.0f}x MPE, so the simulation is what holds "
        "`UGVEnv.rollout` below the targets of 2x VMAS and 200x MPE.")
    print(table, "\n", summary, sep="")
    if not args.quick:
        body = (
            "## Environment throughput (agent-steps per second, random actions)\n\n"
            f"Command: `{COMMAND}` (needs `pip install -e \".[bench]\"`). Machine: {machine()}.\n"
            "UGVEnv: n UGVs, n ground targets, 3 obstacles, 1 rough-terrain patch; UAVEnv: 2 UGVs on a scripted path, "
            "n UAVs, n aerial targets, 3 obstacles. Episodes of at most 100 steps (ours) and 25 steps (VMAS, MPE), "
            "reset inside the timed loop. Each rollout is timed after an untimed rollout of the same length (the "
            "first rollout of a process also grows the memory that holds its steps until they are stacked). "
            f"Each rate is the best of {REPEATS} runs, in rounds that measure every "
            "column of the row once (a slow spell of the shared machine hits all columns). MPE is one env in a "
            "Python loop, measured again in each row. \"TorchRL rollout alone\" is `env.rollout` of a `MultiGroupEnv` "
            "with UGVEnv's specs over a task that returns one precomputed step (`ReplayedTask`): TorchRL's "
            "per-step work and the stacking of the rollout, no simulation.\n\n"
            f"{table}\n\n{summary}\n")
        update_section("env_throughput", body)


if __name__ == "__main__":
    main()

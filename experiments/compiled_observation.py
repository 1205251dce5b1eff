"""What a compiled step kernel would buy (issue 2): ``UGVEnv``'s observation as one numba kernel.

A prototype, not library code: the library's simulator is numpy and numba is not among its
dependencies. The kernel computes, per env and UGV, everything ``UGVTask.observe`` writes (own
position and velocity, assigned target, targets unreached-first then nearest-first, obstacles,
terrain, other UGVs) in one pass, with the same float32/float64 arithmetic in the same order, and
the script refuses to report a time unless the kernel's observations equal the library's bit for
bit on a batch that has been stepped with random actions. It then times ``env.rollout`` of a
``UGVEnv`` that observes through the kernel, beside the numpy env and VMAS ``simple_spread``.

Usage::

    pip install -e ".[bench]"                         # includes numba
    python experiments/compiled_observation.py        # prints the tables
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

if __name__ == "__main__":  # before numba, so that --help works without the bench extra
    argparse.ArgumentParser(description=__doc__.split("\n")[0]).parse_args()

import numba  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.env_throughput import make_env, rollout_rate, vmas_torchrl_rate  # noqa: E402
from benchmarks.report import best_of_interleaved, machine, ms_per_call  # noqa: E402
from meancrft_rl.envs import UGVEnv  # noqa: E402

NUM_ENVS, N_UGVS = 1024, 8
REPEATS, ROUNDS = 40, 5
ROLLOUT_STEPS, ROLLOUT_ROUNDS = 60, 3
F32 = np.float32
ABSENT = F32(1e30)


@numba.njit(inline="always")
def _sort_by_key(keys, index, m):
    """Stable insertion sort of ``index[:m]`` by ``keys[:m]`` (both permuted in place); rows are short."""
    for a in range(1, m):
        key, entry, b = keys[a], index[a], a - 1
        while b >= 0 and keys[b] > key:
            keys[b + 1], index[b + 1] = keys[b], index[b]
            b -= 1
        keys[b + 1], index[b + 1] = key, entry


@numba.njit(inline="always")
def _write_direction_gap(o, c, dx, dy, dist, touch, inv_range):
    """Unit direction and ``(dist - touch) / range`` clipped to [0, 1], as ``observation.encode``."""
    scale = F32(1.0) / max(dist, F32(1e-9))
    o[c], o[c + 1] = dx * scale, dy * scale
    o[c + 2] = min(max((dist - touch) * inv_range, F32(0.0)), F32(1.0))


@numba.njit(inline="always")
def _write_unit_disk(o, c, x, y):
    length = max(np.sqrt(x * x + y * y), 1.0)
    o[c], o[c + 1] = x / length, y / length


@numba.njit(parallel=True, cache=True)
def ugv_observation(pos, vel, anchor, assigned, target_pos, target_valid, target_reached, obstacle_pos,
                    obstacle_valid, terrain_pos, terrain_valid, sizes, slots, dim, reached_behind):
    """``[B, G, dim]`` float32 UGV observations in ``UGVTask.observation_layout``.

    ``sizes`` = (sensing range, max speed, clearance range, target touch, obstacle touch, terrain
    touch, UGV touch); ``slots`` = (targets, obstacles, terrain, others); ``reached_behind`` is the
    sort-key offset that puts reached targets after unreached ones (as the library computes it).
    """
    B, G = pos.shape[0], pos.shape[1]
    counts = (target_pos.shape[1], obstacle_pos.shape[1], terrain_pos.shape[1], G)
    longest = max(counts[0], counts[1], counts[2], counts[3])
    sensing, max_speed, clearance = sizes[0], sizes[1], sizes[2]
    inv_sensing, inv_clearance = F32(1.0 / sensing), F32(1.0 / clearance)
    out = np.empty((B, G, dim), np.float32)
    for b in numba.prange(B):
        keys, index = np.empty(longest, np.float32), np.empty(longest, np.int64)
        dx, dy, dist = np.empty(longest, np.float32), np.empty(longest, np.float32), np.empty(longest, np.float32)
        for i in range(G):
            o = out[b, i]
            px, py = F32(pos[b, i, 0]), F32(pos[b, i, 1])
            _write_unit_disk(o, 0, (pos[b, i, 0] - anchor[b, i, 0]) * (1.0 / sensing),
                             (pos[b, i, 1] - anchor[b, i, 1]) * (1.0 / sensing))
            _write_unit_disk(o, 2, vel[b, i, 0] * (1.0 / max_speed), vel[b, i, 1] * (1.0 / max_speed))
            M = counts[0]
            for m in range(M):
                dx[m], dy[m] = F32(target_pos[b, m, 0]) - px, F32(target_pos[b, m, 1]) - py
                dist[m] = np.sqrt(dx[m] * dx[m] + dy[m] * dy[m])
            t = assigned[b, i]
            if t >= 0:
                _write_direction_gap(o, 4, dx[t], dy[t], dist[t], F32(sizes[3]), inv_sensing)
                o[7] = 1.0
            else:
                o[4], o[5], o[6], o[7] = 0.0, 0.0, 1.0, 0.0
            start = 8
            for m in range(M):
                index[m] = m
                keys[m] = (dist[m] + reached_behind if target_reached[b, m] else dist[m]) if target_valid[b, m] else ABSENT
            _sort_by_key(keys, index, M)
            for s in range(slots[0]):
                c = start + 5 * s
                if s < M and target_valid[b, index[s]]:
                    m = index[s]
                    _write_direction_gap(o, c, dx[m], dy[m], dist[m], F32(sizes[3]), inv_sensing)
                    o[c + 3], o[c + 4] = 1.0 if target_reached[b, m] else 0.0, 1.0
                else:
                    o[c], o[c + 1], o[c + 2], o[c + 3], o[c + 4] = 0.0, 0.0, 1.0, 0.0, 0.0
            start += 5 * slots[0]
            for kind in range(3):  # obstacles, terrain, other UGVs: (direction, gap, present)
                M = counts[kind + 1]
                for m in range(M):
                    if kind == 0:
                        qx, qy, present = obstacle_pos[b, m, 0], obstacle_pos[b, m, 1], obstacle_valid[b, m]
                    elif kind == 1:
                        qx, qy, present = terrain_pos[b, m, 0], terrain_pos[b, m, 1], terrain_valid[b, m]
                    else:
                        qx, qy, present = pos[b, m, 0], pos[b, m, 1], m != i
                    dx[m], dy[m] = F32(qx) - px, F32(qy) - py
                    dist[m] = np.sqrt(dx[m] * dx[m] + dy[m] * dy[m])
                    index[m], keys[m] = m, dist[m] if present else ABSENT
                _sort_by_key(keys, index, M)
                for s in range(slots[kind + 1]):
                    c = start + 4 * s
                    if s < M and keys[s] < ABSENT:
                        m = index[s]
                        _write_direction_gap(o, c, dx[m], dy[m], dist[m], F32(sizes[4 + kind]), inv_clearance)
                        o[c + 3] = 1.0
                    else:
                        o[c], o[c + 1], o[c + 2], o[c + 3] = 0.0, 0.0, 1.0, 0.0
                start += 4 * slots[kind + 1]
    return out


def compiled_observe(task) -> np.ndarray:
    """The kernel's observations of ``task`` (a ``UGVTask``) at its current state."""
    s, p, layout = task.state, task.physics, task.layouts["ugv"]
    behind = task.world.relations.dist("ugv", "ground").max(initial=0.0) + F32(1.0)
    sizes = np.array([p.sensing_range, p.ugv_max_speed, p.clearance_range, p.ugv_radius + p.target_radius,
                      p.ugv_radius + p.obstacle_radius, p.ugv_radius + p.terrain_radius, 2 * p.ugv_radius])
    slots = np.array([layout[name].slots for name in ("targets", "obstacles", "terrain", "others")])
    return ugv_observation(s.ugv_pos, s.ugv_vel, s.ugv_anchor, s.ugv_target, s.ground_pos, s.ground_valid,
                           s.ground_reached, s.obstacle_pos, s.obstacle_valid, s.terrain_pos, s.terrain_valid,
                           sizes, slots, layout.dim, behind)


def compiled_env() -> UGVEnv:
    """A ``UGVEnv`` whose task observes through the kernel; the rest of its step stays numpy."""
    env = make_env("UGVEnv", NUM_ENVS, N_UGVS)
    env.task.observe = lambda: {"ugv": compiled_observe(env.task)}
    return env


def rollout_rows() -> dict[str, float]:
    """Agent-steps/s of ``env.rollout`` with numpy's and the kernel's observation, and VMAS's
    ``simple_spread`` through TorchRL (the target's yardstick), in interleaved rounds."""
    numpy_env, kernel_env = make_env("UGVEnv", NUM_ENVS, N_UGVS), compiled_env()

    def kernel_rollout(threads: int):
        def measure() -> float:
            numba.set_num_threads(threads)
            rate = rollout_rate(kernel_env, N_UGVS, ROLLOUT_STEPS)
            numba.set_num_threads(1)
            torch.set_num_threads(1)  # the other rows run on one thread (see the end of main)
            return rate
        return measure

    rates = best_of_interleaved({
        "`UGVEnv.rollout` (numpy)": lambda: rollout_rate(numpy_env, N_UGVS, ROLLOUT_STEPS),
        "`UGVEnv.rollout`, observation by the kernel, 1 thread": kernel_rollout(1),
        "`UGVEnv.rollout`, observation by the kernel, 2 threads": kernel_rollout(2),
        "VMAS `simple_spread`, TorchRL rollout": lambda: vmas_torchrl_rate(N_UGVS, NUM_ENVS, ROLLOUT_STEPS),
    }, ROLLOUT_ROUNDS)
    task = kernel_env.task
    if not np.array_equal(compiled_observe(task), type(task).observe(task)["ugv"]):
        raise SystemExit("after the rollouts the kernel differs from UGVTask.observe; no rollout rates")
    return rates


def main() -> None:
    torch.set_num_threads(1)
    env = make_env("UGVEnv", NUM_ENVS, N_UGVS)
    task, rng = env.task, np.random.default_rng(0)
    task.reset()
    for _ in range(40):  # some targets reached, some contacts, velocities of every size
        library = task.step({"ugv": rng.uniform(-1, 1, (NUM_ENVS, N_UGVS, 2))}).observation["ugv"]
    compiled = compiled_observe(task)
    if not np.array_equal(compiled, library):
        raise SystemExit(f"the kernel differs from UGVTask.observe in {(compiled != library).sum()} entries; no timing")

    def timed(observe, threads=None):
        def measure() -> float:
            if threads:
                numba.set_num_threads(threads)
            return ms_per_call(lambda: (task.world.refresh(), observe()), REPEATS)
        return measure

    rows = best_of_interleaved({
        "numpy (`UGVTask.observe`)": timed(task.observe),
        "numba kernel, 1 thread": timed(lambda: compiled_observe(task), threads=1),
        "numba kernel, 2 threads": timed(lambda: compiled_observe(task), threads=2),
    }, ROUNDS, key=min)
    rates = rollout_rows()
    numba.set_num_threads(1)
    torch.set_num_threads(1)  # numba's OpenMP threads change the count torch reports in machine()
    numpy_ms = rows["numpy (`UGVTask.observe`)"]
    table = "\n".join(["| observation of 1024 envs x 8 UGVs | ms | speed-up |", "|---|---:|---:|",
                       *(f"| {k} | {v:.2f} | {numpy_ms / v:.1f}x |" for k, v in rows.items())])
    vmas = rates["VMAS `simple_spread`, TorchRL rollout"]
    rollout_table = "\n".join([
        f"| {ROLLOUT_STEPS}-step rollout, 1024 envs x 8 agents | agent-steps/s | x VMAS |", "|---|---:|---:|",
        *(f"| {k} | {v:,.0f} | {v / vmas:.2f}x |" for k, v in rates.items())])
    print(f"numba {numba.__version__}; machine: {machine()}.", table, rollout_table, sep="\n\n")


if __name__ == "__main__":
    main()

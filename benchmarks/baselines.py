"""Environment-throughput baselines: PettingZoo MPE and VMAS ``simple_spread``.

These numbers are the comparison side of ``benchmarks/env_throughput.py``; they
measure *agent-steps per second* (one agent taking one action in one
environment counts as one agent-step) for random continuous actions.

Both packages are optional (``pip install -e ".[bench]"``) and are imported
lazily inside the functions, so this module imports without them.

Methodology (kept identical for both simulators where possible):

* Random actions are sampled **up front** into a small pool (``ACTION_POOL``
  entries, drawn once from a seeded generator, uniform in the action space's
  ``[low, high)`` box) and the loop cycles through that pool, so the timed loop
  contains no sampling cost, only a list/dict lookup.
* Episodes end after 25 env steps (MPE's default ``max_cycles=25``; VMAS is
  given ``max_steps=25`` because VMAS ``simple_spread`` never terminates on its
  own and with ``max_steps=None`` ``done`` is always ``False``). Resetting is
  part of the timed loop, as it is in a real rollout.
* ``warmup`` steps are run (and reset logic exercised) before timing; the timed
  section uses :func:`time.perf_counter`.
* The VMAS loop runs with ``torch.set_num_threads(1)`` (restored afterwards)
  and under ``torch.no_grad()``.

Run ``python -m benchmarks.baselines`` (or ``python benchmarks/baselines.py``)
to print a markdown table.
"""

from __future__ import annotations

import time
from collections.abc import Callable

#: Number of pre-sampled random joint actions the loops cycle through.
ACTION_POOL = 256
#: Episode length used for both simulators (MPE ``max_cycles`` default).
EPISODE_LEN = 25

__all__ = [
    "ACTION_POOL",
    "EPISODE_LEN",
    "time_loop",
    "mpe_simple_spread_agent_steps_per_second",
    "vmas_simple_spread_agent_steps_per_second",
]


def time_loop(step_fn: Callable[[int], None], steps: int, warmup: int = 0) -> float:
    """Call ``step_fn(i)`` ``warmup`` times untimed, then ``steps`` times timed.

    Returns the wall-clock seconds (``time.perf_counter``) of the timed part.
    The step index passed during warm-up continues into the timed part, so a
    cycling action pool / reset schedule is not restarted.
    """
    if steps <= 0:
        raise ValueError(f"steps must be positive, got {steps}")
    for i in range(warmup):
        step_fn(i)
    start = time.perf_counter()
    for i in range(warmup, warmup + steps):
        step_fn(i)
    return time.perf_counter() - start


def _default_warmup(steps: int) -> int:
    return max(EPISODE_LEN, min(steps // 10, 200))


def mpe_simple_spread_agent_steps_per_second(
    n_agents: int, steps: int, seed: int = 0, *, warmup: int | None = None
) -> float:
    """Agent-steps/s of one PettingZoo MPE (``mpe2``) ``simple_spread`` parallel env.

    ``simple_spread_v3.parallel_env(N=n_agents, continuous_actions=True,
    max_cycles=25)`` is stepped ``steps`` times in a Python loop with random
    actions from a pre-sampled pool of action dicts; when all agents are
    terminated/truncated (the parallel API then empties ``env.agents``) the env
    is reset inside the timed loop. Returns ``n_agents * steps / seconds``.
    """
    import numpy as np
    from mpe2 import simple_spread_v3

    env = simple_spread_v3.parallel_env(
        N=n_agents, continuous_actions=True, max_cycles=EPISODE_LEN
    )
    env.reset(seed=seed)
    agents = list(env.possible_agents)
    rng = np.random.default_rng(seed)
    pool: list[dict] = []
    for _ in range(ACTION_POOL):
        joint = {}
        for a in agents:
            space = env.action_space(a)
            joint[a] = rng.uniform(space.low, space.high, size=space.shape).astype(
                space.dtype
            )
        pool.append(joint)

    def step(i: int) -> None:
        _, _, terms, truncs, _ = env.step(pool[i % ACTION_POOL])
        if not env.agents or all(terms[a] or truncs[a] for a in terms):
            env.reset()

    if warmup is None:
        warmup = _default_warmup(steps)
    seconds = time_loop(step, steps, warmup)
    env.close()
    return n_agents * steps / seconds


def vmas_simple_spread_agent_steps_per_second(
    n_agents: int,
    num_envs: int,
    steps: int,
    seed: int = 0,
    *,
    max_steps: int | None = EPISODE_LEN,
    warmup: int | None = None,
) -> float:
    """Agent-steps/s of VMAS ``simple_spread`` with ``num_envs`` batched envs on CPU.

    ``vmas.make_env("simple_spread", num_envs=num_envs, device="cpu",
    continuous_actions=True, n_agents=n_agents, seed=seed, max_steps=max_steps)``
    is stepped ``steps`` times with a list of per-agent ``(num_envs, 2)`` action
    tensors drawn up front (uniform in the action box). VMAS never auto-resets:
    ``step`` returns a ``(num_envs,)`` bool ``dones``; if all are done the whole
    batch is reset with one vectorised ``env.reset()``, otherwise only the done
    indices are reset with ``env.reset_at(i)`` (the same policy as TorchRL's
    ``VmasEnv``). With the default ``max_steps=25`` all envs finish together,
    so only the vectorised reset ever runs. Returns
    ``n_agents * num_envs * steps / seconds``.
    """
    import torch
    import vmas

    prev_threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        with torch.no_grad():
            env = vmas.make_env(
                "simple_spread",
                num_envs=num_envs,
                device="cpu",
                continuous_actions=True,
                max_steps=max_steps,
                seed=seed,
                n_agents=n_agents,
            )
            env.reset()
            gen = torch.Generator().manual_seed(seed)
            spaces = list(env.action_space.spaces)
            pool: list[list[torch.Tensor]] = []
            for _ in range(ACTION_POOL):
                joint = []
                for space in spaces:
                    low = torch.as_tensor(space.low, dtype=torch.float32)
                    high = torch.as_tensor(space.high, dtype=torch.float32)
                    u = torch.rand((num_envs, *space.shape), generator=gen)
                    joint.append(low + (high - low) * u)
                pool.append(joint)

            def step(i: int) -> None:
                _, _, dones, _ = env.step(pool[i % ACTION_POOL])
                if dones.any():
                    if dones.all():
                        env.reset(return_observations=False)
                    else:
                        for idx in dones.nonzero().flatten().tolist():
                            env.reset_at(idx, return_observations=False)

            if warmup is None:
                warmup = _default_warmup(steps)
            seconds = time_loop(step, steps, warmup)
    finally:
        torch.set_num_threads(prev_threads)
    return n_agents * num_envs * steps / seconds


# Step counts for the __main__ table: chosen so the whole table takes ~1-2 min
# on a 2-core CPU machine (single torch thread).
_MPE_STEPS = {4: 10_000, 8: 5_000}
_VMAS_STEPS = {1: 2_000, 64: 2_000, 1024: 500}


def _main() -> None:
    import platform

    import torch

    torch.set_num_threads(1)
    rows = []
    t0 = time.perf_counter()
    for n in (4, 8):
        steps = _MPE_STEPS[n]
        sps = mpe_simple_spread_agent_steps_per_second(n, steps)
        rows.append(("MPE (mpe2)", n, 1, steps, sps))
        for num_envs in (1, 64, 1024):
            steps = _VMAS_STEPS[num_envs]
            rows.append(
                (
                    "VMAS",
                    n,
                    num_envs,
                    steps,
                    vmas_simple_spread_agent_steps_per_second(n, num_envs, steps),
                )
            )
    total = time.perf_counter() - t0

    print(
        f"simple_spread, random continuous actions, episode length {EPISODE_LEN}, "
        f"CPU ({platform.processor() or platform.machine()}), torch threads = 1"
    )
    print()
    print("| simulator | n_agents | num_envs | env steps | agent-steps/s |")
    print("|---|---:|---:|---:|---:|")
    for sim, n, num_envs, steps, sps in rows:
        print(f"| {sim} | {n} | {num_envs} | {steps} | {sps:,.0f} |")
    print()
    print(f"total wall time: {total:.1f} s")


if __name__ == "__main__":
    _main()

"""Why are learned UAVs lost in the paper-scale UAV cells at R = 25 m? Each UAV's flight home
from the step it starts returning: its battery left over the distance to its landing UGV
(the slack), whether an obstacle blocks the straight way there, and whether it lands or is lost.

    python experiments/uav_returns.py [--model mappo_paper_scale] [--episodes 300]

``--model`` is a shipped model (``meancrft_rl.zoo``) or a UAV checkpoint path. The cells are
those of ``benchmarks/count_invariance.py --group uav`` at R = 25 m (150-step limit, the
benchmark's episode seeds). Prints, per cell, how many flights landed and were lost and, for
each, the median slack at the start of the return and the share whose way home was blocked (the
way around the obstacles, grown by the UAV's radius, at least 0.5 m longer than straight).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch
from torchrl.envs.utils import step_mdp

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.count_invariance import EVAL_STEPS, uav_cell  # noqa: E402
from meancrft_rl import zoo  # noqa: E402
from meancrft_rl.algos import load_model  # noqa: E402
from meancrft_rl.algos.evaluation import reading_layout_of  # noqa: E402
from meancrft_rl.envs import UAVEnv  # noqa: E402
from meancrft_rl.world.state import CARRIED, FLYING, LOST  # noqa: E402

CELLS = (((1, 2), 25.0), ((2, 8), 25.0), ((4, 16), 25.0))
BLOCKED = 0.5  # metres the way around the obstacles must add to count as blocked


def flights_home(model_path: Path, cell: tuple, episodes: int) -> dict[str, np.ndarray]:
    """``{"landed"|"lost": [flights, 2]}``: each flight home's (slack, detour) at its start."""
    env = UAVEnv(num_envs=episodes, seed=10_000, max_steps=EVAL_STEPS, **uav_cell(*cell))
    model = load_model(model_path, env=env, verbose=0)
    env.set_seed(10_000)  # loading restored the training env's random state into it
    world = env.task.world
    starts, ends = {}, {"landed": [], "lost": []}
    with reading_layout_of(model, env):
        policy = model.deterministic_policy()
        td = env.reset()
        running = np.ones(episodes, dtype=bool)  # the env's first episode has not ended
        s = world.state
        returning, status = s.uav_returning.copy(), s.uav_status.copy()
        for _ in range(EVAL_STEPS):
            td = env.step(policy(td))
            s = world.state
            started = np.argwhere(s.uav_returning & ~returning & running[:, None])
            if len(started):
                index, dist = world.landing_ugv()
                b, a = started[:, 0], started[:, 1]
                detour = world.way_around_obstacles(index, dist, 0.0)[b, a] - dist[b, a]
                starts.update(zip(map(tuple, started), zip(s.uav_battery[b, a] - dist[b, a], detour)))
            for outcome, now in (("landed", CARRIED), ("lost", LOST)):
                ended = (s.uav_status == now) & (status == FLYING) & running[:, None]
                ends[outcome] += [starts.pop(key) for key in map(tuple, np.argwhere(ended)) if key in starts]
            returning, status = s.uav_returning.copy(), s.uav_status.copy()
            running &= ~td["next", "done"].reshape(episodes, -1).any(-1).numpy()
            td = step_mdp(td)
    return {k: np.array(v, dtype=float).reshape(-1, 2) for k, v in ends.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--model", default="mappo_paper_scale")
    parser.add_argument("--episodes", type=int, default=300)
    args = parser.parse_args()
    torch.set_num_threads(1)
    path = Path(args.model) if Path(args.model).is_file() else zoo.path(args.model) / "uav_model.pt"
    for cell in CELLS:
        (n_ugvs, n_uavs), radius = cell
        parts = []
        for outcome, flights in flights_home(path, cell, args.episodes).items():
            if len(flights):
                parts.append(f"{len(flights)} {outcome} (median slack {np.median(flights[:, 0]):.1f} m, "
                             f"way home blocked {np.mean(flights[:, 1] > BLOCKED):.2f})")
            else:
                parts.append(f"0 {outcome}")
        print(f"{n_ugvs} UGVs, {n_uavs} UAVs, R = {radius:g} m: " + "; ".join(parts))


if __name__ == "__main__":
    main()

"""Why are learned UAVs lost in the paper-scale UAV cells at R = 25 m? Each UAV's flight home
from the step it starts returning: its battery left over the distance to its landing UGV
(the slack), whether an obstacle blocks the straight way there, and whether it lands or is lost;
and each UAV's flights out (flying toward a target): how many steps they took and what share of
them it spent in an obstacle's danger zone or nearly still.

    python experiments/uav_returns.py [--model mappo_paper_scale] [--episodes 300]

``--model`` is a shipped model (``meancrft_rl.zoo``) or a UAV checkpoint path. The cells are
those of ``benchmarks/count_invariance.py --group uav`` at R = 25 m (150-step limit, the
benchmark's episode seeds). Prints, per cell, how many flights home landed and were lost and, for
each, the median slack at the start of the return and the share whose way home was blocked (the
way around the obstacles, grown by the UAV's radius, at least 0.5 m longer than straight); the
share of the lost UAVs that ran out within 4 m of their UGV; then, for the UAVs lost in an
episode and for the others that flew out, the flights out: steps per UAV, the share of those steps within an
obstacle's danger zone (``RewardConfig.obstacle_danger_width`` of contact) and the share slower
than half the top speed. Only each env's first episode counts.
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
from meancrft_rl.world import RewardConfig  # noqa: E402
from meancrft_rl.world.state import CARRIED, FLYING, LOST  # noqa: E402

CELLS = (((1, 2), 25.0), ((2, 8), 25.0), ((4, 16), 25.0))
BLOCKED = 0.5  # metres the way around the obstacles must add to count as blocked
NEAR_UGV = 4.0  # metres from its UGV within which a lost UAV counts as lost at the landing
SLOW = 0.5  # share of the top speed below which a step counts as nearly still


def flights(model_path: Path, cell: tuple, episodes: int) -> dict[str, np.ndarray]:
    """``{"landed"|"lost": [flights, 2]}``: each flight home's (slack, detour) at its start;
    ``"lost_gap"``: each lost UAV's distance to its UGV as it ran out; ``"outbound"``
    ``[episodes, uavs, 3]``: each UAV's outbound steps, those in an obstacle's danger zone and
    the slow ones; ``"lost_uav"`` ``[episodes, uavs]``: whether it was lost."""
    env = UAVEnv(num_envs=episodes, seed=10_000, max_steps=EVAL_STEPS, **uav_cell(*cell))
    model = load_model(model_path, env=env, verbose=0)
    env.set_seed(10_000)  # loading restored the training env's random state into it
    world = env.task.world
    p = world.physics
    danger = p.obstacle_radius + p.uav_radius + RewardConfig().obstacle_danger_width
    starts, ends, lost_gap = {}, {"landed": [], "lost": []}, []
    outbound = np.zeros((episodes, world.state.n_uavs, 3))
    lost_uav = np.zeros((episodes, world.state.n_uavs), dtype=bool)
    with reading_layout_of(model, env):
        policy = model.deterministic_policy()
        td = env.reset()
        running = np.ones(episodes, dtype=bool)  # the env's first episode has not ended
        s = world.state
        returning, status, position = s.uav_returning.copy(), s.uav_status.copy(), s.uav_pos.copy()
        gap, near_obstacle = world.landing_ugv()[1], _near_obstacle(world, danger)
        for _ in range(EVAL_STEPS):
            td = env.step(policy(td))
            s = world.state
            out = (status == FLYING) & ~returning & running[:, None]  # flew out this step
            speed = np.linalg.norm(s.uav_pos - position, axis=-1) / (p.uav_max_speed * p.dt)
            outbound += out[..., None] * np.stack([np.ones_like(speed), near_obstacle, speed < SLOW], axis=-1)
            started = np.argwhere(s.uav_returning & ~returning & running[:, None])
            if len(started):
                index, dist = world.landing_ugv()
                b, a = started[:, 0], started[:, 1]
                detour = world.way_around_obstacles(index, dist, 0.0)[b, a] - dist[b, a]
                starts.update(zip(map(tuple, started), zip(s.uav_battery[b, a] - dist[b, a], detour)))
            for outcome, now in (("landed", CARRIED), ("lost", LOST)):
                ended = (s.uav_status == now) & (status == FLYING) & running[:, None]
                ends[outcome] += [starts.pop(key) for key in map(tuple, np.argwhere(ended)) if key in starts]
                if outcome == "lost":
                    lost_gap += list(gap[ended])
                    lost_uav |= ended
            returning, status, position = s.uav_returning.copy(), s.uav_status.copy(), s.uav_pos.copy()
            gap, near_obstacle = world.landing_ugv()[1], _near_obstacle(world, danger)
            running &= ~td["next", "done"].reshape(episodes, -1).any(-1).numpy()
            td = step_mdp(td)
    result = {k: np.array(v, dtype=float).reshape(-1, 2) for k, v in ends.items()}
    return {**result, "lost_gap": np.array(lost_gap), "outbound": outbound, "lost_uav": lost_uav}


def _near_obstacle(world, danger: float) -> np.ndarray:
    """``[B, A]`` whether each UAV is closer than ``danger`` (centre distance) to an obstacle."""
    s = world.state
    dist = np.where(s.obstacle_valid[:, None, :], world.relations.dist("uav", "obstacle"), np.inf)
    return dist.min(axis=-1, initial=np.inf) < danger


def outbound_line(outbound: np.ndarray, uavs: np.ndarray) -> str:
    """Steps out per UAV and the shares of them near an obstacle and slow, over ``uavs``."""
    steps = outbound[uavs].sum(axis=0)
    if steps[0] == 0:
        return "no flights out"
    return (f"{steps[0] / uavs.sum():.1f} steps out per UAV, {steps[1] / steps[0]:.2f} of them in an obstacle's "
            f"danger zone, {steps[2] / steps[0]:.2f} slow")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--model", default="mappo_paper_scale")
    parser.add_argument("--episodes", type=int, default=300)
    args = parser.parse_args()
    torch.set_num_threads(1)
    path = Path(args.model) if Path(args.model).is_file() else zoo.path(args.model) / "uav_model.pt"
    for cell in CELLS:
        (n_ugvs, n_uavs), radius = cell
        found = flights(path, cell, args.episodes)
        parts = []
        for outcome in ("landed", "lost"):
            home = found[outcome]
            if len(home):
                parts.append(f"{len(home)} {outcome} (median slack {np.median(home[:, 0]):.1f} m, "
                             f"way home blocked {np.mean(home[:, 1] > BLOCKED):.2f})")
            else:
                parts.append(f"0 {outcome}")
        print(f"{n_ugvs} UGVs, {n_uavs} UAVs, R = {radius:g} m: " + "; ".join(parts))
        if len(found["lost_gap"]):
            print(f"  lost within {NEAR_UGV:g} m of their UGV: {np.mean(found['lost_gap'] < NEAR_UGV):.2f} "
                  f"(median gap {np.median(found['lost_gap']):.1f} m)")
        lost, flew_out = found["lost_uav"], found["outbound"][..., 0] > 0
        print(f"  lost UAVs ({lost.sum()}): {outbound_line(found['outbound'], lost)}; "
              f"the others that flew out ({(flew_out & ~lost).sum()}): {outbound_line(found['outbound'], flew_out & ~lost)}")


if __name__ == "__main__":
    main()

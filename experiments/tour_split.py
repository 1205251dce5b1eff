"""How good is the mission's split of the zone tour among coalition groups?

    python experiments/tour_split.py [--episodes 1000]

On paper-preset missions (2000 m world, 10 targets in 2-4 clusters, 2 UGVs, R = 25 m, K = 1:
two groups), compares three planned costs, each in metres of travel plus ``2 R`` of work per
zone, the cost the orchestrator minimises (``Orchestrator._split_tour``), with the zones of
``meancrft+zoning+zone_order+split+carry_to_reach`` (``meancrft_plus`` without the stall takeover:
cover zones, a tour from the depot, split into stretches):

- *one group*: the shortest open path from the depot through every zone (exact, Held-Karp),
  what a single coalition (like Simplified IADRL's one UGV) would have to drive at best;
- *planned split*: the longest of the two groups' jobs as the orchestrator cut the tour;
- *best split*: the exact minimum over every partition of the zones into two open paths.

The steps a mission takes are these costs plus what executing them adds (driving around
obstacles, UAV flights, landings).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.mission_eval import PAPER  # noqa: E402
from meancrft_rl.mission import MissionConfig, MissionTask  # noqa: E402



def open_path_costs(depot: np.ndarray, centres: np.ndarray, work: float) -> np.ndarray:
    """``[2^Z]``: the shortest open path from ``depot`` through each subset of ``centres``
    (Held-Karp over subsets), plus ``work`` per zone visited."""
    Z = len(centres)
    between = np.linalg.norm(centres[:, None] - centres[None], axis=-1)
    path = np.full((1 << Z, Z), np.inf)  # path[mask, j]: through ``mask``, ending at zone j
    path[1 << np.arange(Z), np.arange(Z)] = np.linalg.norm(centres - depot, axis=-1)
    for mask in range(1, 1 << Z):
        ends = np.flatnonzero(np.isfinite(path[mask]))
        for k in np.flatnonzero(~(mask >> np.arange(Z)) & 1):
            nxt = mask | (1 << k)
            path[nxt, k] = min(path[nxt, k], (path[mask, ends] + between[ends, k]).min())
    sizes = np.array([bin(m).count("1") for m in range(1 << Z)])
    best = np.concatenate([[0.0], path[1:].min(axis=1)])
    return best + work * sizes


def planned_job(depot, centres, zones, work) -> float:
    stops = np.concatenate([depot[None], centres[zones]])
    return float(np.linalg.norm(np.diff(stops, axis=0), axis=-1).sum() + work * len(zones))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--episodes", type=int, default=1000)
    args = parser.parse_args()
    radius = 25.0
    task = MissionTask(MissionConfig(PAPER, zone_radius=radius, coalitions_per_zone=1, max_steps=6000),
                       "meancrft+zoning+zone_order+split+carry_to_reach",
                       num_envs=args.episodes, seed=0)
    o, s = task.orchestrator, task.state
    assert o.n_groups == 2, "the comparison is for two coalition groups"
    single, planned, best = [], [], []
    for b in range(args.episodes):
        Z = int(o.zone_count[b])
        centres, depot = o.zone_centre[b, :Z], s.ugv_pos[b].mean(axis=0)
        costs = open_path_costs(depot, centres, 2 * radius)
        full = (1 << Z) - 1
        single.append(costs[full])
        best.append(min(max(costs[m], costs[full ^ m]) for m in range(1 << Z)))
        jobs = [planned_job(depot, centres, [z for z in np.argsort(o.zone_rank[b, :Z]) if o.zone_owner[b, z] == g],
                            2 * radius) for g in range(2)]
        planned.append(max(jobs))
    single, planned, best = map(np.array, (single, planned, best))
    text = "\n".join([
        f"`python experiments/tour_split.py --episodes {args.episodes}` (paper preset, seed 0, "
        f"{o.zone_count.mean():.2f} zones per episode on average; metres of travel plus 2 R per zone):",
        "",
        "| plan | mean cost | / one group |",
        "|---|---:|---:|",
        f"| one group, shortest path through every zone | {single.mean():.0f} | 1.00 |",
        f"| two groups, the orchestrator's split | {planned.mean():.0f} | {(planned / single).mean():.3f} |",
        f"| two groups, the best split | {best.mean():.0f} | {(best / single).mean():.3f} |",
    ])
    print(text)


if __name__ == "__main__":
    main()

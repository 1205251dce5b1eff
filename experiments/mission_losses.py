"""Where learned UAVs are lost in the mission: distance to the nearest UGV and to the nearest
flying UAV at the step each UAV's battery empties, and how fast it was closing on its landing
UGV over its last 10 steps (fast preset, seed-0 models; by default the method the findings were
measured with, meancrft+zoning+zone_order+split+carry_to_reach: meancrft_plus without the stall takeover); then the targets left
unreached at the end, and the UGVs of unfinished missions that stalled (moved less than 2 m over
the last 200 steps while heading for a target or a waypoint), with how many of those sat beyond
the sensing range of their zone centre (where their own-position input is clipped), and how
they act: action norm and cosine to the goal, with and without the obstacle block.

    python experiments/mission_losses.py [--run runs/results/mappo_seed0] [--episodes 200]
        [--method meancrft+zoning+zone_order+split+carry_to_reach | meancrft_plus | meancrft | ...] [env=paper
        mission.launch_reach=19.5 ...]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hydra import compose, initialize_config_dir  # noqa: E402
from omegaconf import OmegaConf  # noqa: E402

from meancrft_rl.algos import load_model  # noqa: E402
from meancrft_rl.cli import evaluate as cli, schema  # noqa: E402
from meancrft_rl.mission import MissionTask  # noqa: E402
from meancrft_rl.mission.evaluate import make_controllers  # noqa: E402
from meancrft_rl.mission.orchestrator import GOAL_NONE, GOAL_TARGET, GOAL_WAYPOINT  # noqa: E402
from meancrft_rl.world.geometry import norm, pairwise  # noqa: E402
from meancrft_rl.world.state import FLYING, LOST  # noqa: E402

UGV_BINS = [0, 2, 3, 5, 10, 20, 50, np.inf]
UAV_BINS = [0, 2, 3, 5, 10, np.inf]
CLOSING_STEPS = 10
STALL_STEPS, STALL_METRES = 200, 2.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--run", default=str(ROOT / "runs" / "results" / "mappo_seed0"))
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--method", default="meancrft+zoning+zone_order+split+carry_to_reach",
                        help="a mission method: a name of meancrft_rl.mission.METHODS or meancrft+<switch>+... "
                             "(meancrft_plus: with the stall takeover)")
    parser.add_argument("overrides", nargs="*", help="Hydra overrides of the world, e.g. env=paper")
    args = parser.parse_args()
    torch.set_num_threads(1)
    schema.register()
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose(config_name="config", overrides=[*args.overrides, f"mission.methods=[{args.method}]"])
    config = cli.mission_config(cfg)
    trained_in = OmegaConf.load(Path(args.run) / "config.yaml").env  # the layouts the models were trained with
    method = cli.methods(cfg)[0]  # with the mission.* overrides (launch_reach)
    task = MissionTask(config, method, num_envs=args.episodes, seed=0, layouts=cli.training_layouts(trained_in))
    models = {g: load_model(Path(args.run) / f"{g}_model.pt") for g in ("ugv", "uav")}
    controllers = make_controllers(models, task)
    observation, ended = task.observe(), np.zeros(args.episodes, bool)
    to_ugv, to_uav, closing = [], [], []
    landing_gaps = []  # the last CLOSING_STEPS + 1 distances of each UAV to its landing UGV
    ugv_trail = []  # the last STALL_STEPS + 1 positions of the UGVs
    for _ in range(config.max_steps):
        landing_gaps = (landing_gaps + [task.world.landing_ugv()[1]])[-(CLOSING_STEPS + 1):]
        ugv_trail = (ugv_trail + [task.state.ugv_pos.copy()])[-(STALL_STEPS + 1):]
        before = task.state.uav_status.copy()
        step = task.step({g: controllers[g](observation[g]) for g in task.groups}, with_reward=False)
        observation, s = step.observation, task.state
        lost = (s.uav_status == LOST) & (before != LOST) & ~ended[:, None]
        if lost.any():
            to_ugv += list(pairwise(s.uav_pos, s.ugv_pos)[1].min(axis=2)[lost])
            flying = (s.uav_status == FLYING)[:, None, :] & ~np.eye(s.n_uavs, dtype=bool)
            to_uav += list(np.where(flying, pairwise(s.uav_pos, s.uav_pos)[1], np.inf).min(axis=2)[lost])
            with np.errstate(invalid="ignore"):  # inf - inf for UAVs without a landing UGV, dropped below
                speed = (landing_gaps[0] - landing_gaps[-1]) / (len(landing_gaps) - 1)
            closing += list(speed[lost & np.isfinite(speed)])
        ended |= step.terminated | step.truncated
        if ended.all():
            break
    print(f"{len(to_ugv)} UAVs lost in {args.episodes} missions")
    print("metres to the nearest UGV:", dict(zip(UGV_BINS[:-1], np.histogram(to_ugv, bins=UGV_BINS)[0].tolist())))
    print("metres to the nearest flying UAV:", dict(zip(UAV_BINS[:-1], np.histogram(to_uav, bins=UAV_BINS)[0].tolist())))
    if closing:
        print(f"closing speed on the landing UGV over the last {CLOSING_STEPS} steps (m/step): "
              f"median {np.median(closing):.2f}, 10-90% {np.percentile(closing, 10):.2f}-{np.percentile(closing, 90):.2f}")
    s = task.state
    print(f"unreached targets: ground {(s.ground_valid & ~s.ground_reached).sum()} of {s.ground_valid.sum()}, "
          f"aerial {(s.aerial_valid & ~s.aerial_reached).sum()} of {s.aerial_valid.sum()}")
    o, p = task.orchestrator, task.physics
    unfinished = ~o.all_done
    stalled = unfinished[:, None] & (norm(ugv_trail[-1] - ugv_trail[0]) < STALL_METRES)
    far_from_centre = norm(s.ugv_pos - s.ugv_anchor) > p.sensing_range
    for kind, name in ((GOAL_TARGET, "a target"), (GOAL_WAYPOINT, "a waypoint")):
        heading = stalled & (o.ugv_goal_kind == kind)
        print(f"UGVs of the {unfinished.sum()} unfinished missions stalled while heading for {name}: {heading.sum()} "
              f"({(heading & far_from_centre).sum()} beyond {p.sensing_range:g} m of their zone centre)")
    stuck = stalled & (o.ugv_goal_kind != GOAL_NONE)
    if stuck.any():
        describe_stalled_actions(controllers["ugv"], observation["ugv"], stuck, task.layouts["ugv"])


def describe_stalled_actions(controller, observation: np.ndarray, stuck: np.ndarray, layout) -> None:
    """How the stalled UGVs act: the norm of the policy's action and its cosine to the goal
    direction, as observed and with the obstacle block blanked out (absent: zeros, gap 1)."""
    goal = observation[..., layout["assigned_target"].slice][..., :2]
    blanked = observation.copy()
    block = layout["obstacles"]
    absent = np.zeros((block.slots, len(block.fields)), np.float32)
    absent[:, block.fields.index("gap")] = 1.0
    blanked[..., block.slice] = absent.ravel()
    for name, obs in (("as observed", observation), ("without the obstacle block", blanked)):
        action = controller(obs)[stuck]
        cosine = (action * goal[stuck]).sum(-1) / np.maximum(norm(action) * norm(goal[stuck]), 1e-9)
        print(f"stalled UGVs' actions {name}: norm median {np.median(norm(action)):.2f}, "
              f"cosine to the goal median {np.median(cosine):.2f} (10-90% {np.percentile(cosine, 10):.2f} to "
              f"{np.percentile(cosine, 90):.2f})")


if __name__ == "__main__":
    main()

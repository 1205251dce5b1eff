"""The paper's reward terms r1-r7 (section 4) as small functions of distances, plus shaping.

r4 comes in two forms (``RewardConfig.uav_target_term``): ``"assigned"``, the distance to the
UAV's own target, and ``"closest"``, the paper's r1-like sum over targets of the distance to
the closest UAV (:func:`closest_target_term`).

Each term function returns the term per agent (``[B, n]``); :func:`ugv_reward` and
:func:`uav_reward` add them up per group, for every task. Danger zones: two discs touch at
centre distance ``delta`` (sum of radii); closer than ``delta + sigma`` is a *fake collision*
paying ``coef * (delta + sigma - d)``; a real collision (contact) pays the maximum
``coef * sigma`` plus ``collision_penalty``.
"""

from __future__ import annotations

from typing import Optional

import numpy as np

from .config import RewardConfig
from .simulator import StepOutcome, World, distance_to
from .state import FLYING, LOST, NO_TEAM


def danger_penalty(dist: np.ndarray, contact: np.ndarray, delta, sigma: float, coef: float, collision_penalty: float) -> np.ndarray:
    """Penalty (a negative number or zero) of each pair, same shape as ``dist``."""
    fake = np.clip(delta + sigma - dist, 0.0, sigma) * coef
    return -np.where(contact, coef * sigma + collision_penalty, fake)


def target_distance_term(dist: np.ndarray, unreached: np.ndarray, coef: float) -> np.ndarray:
    """r1: minus ``coef`` times the sum over unreached targets of the distance to the closest agent.

    ``dist [B, n, M]`` from agents to targets; the term is shared by every agent (``[B, n]``).
    """
    if dist.shape[1] == 0:
        return np.zeros(dist.shape[:2])
    total = -coef * np.where(unreached, dist.min(axis=1), 0.0).sum(axis=1)
    return np.broadcast_to(total[:, None], dist.shape[:2]).copy()


def vehicle_danger_term(dist: np.ndarray, contact: np.ndarray, active: np.ndarray, delta: float, cfg: RewardConfig) -> np.ndarray:
    """r2 (UGVs) and r5 (UAVs): danger-zone penalty summed over the other active vehicles."""
    n = dist.shape[1]
    pair = active[:, :, None] & active[:, None, :] & ~np.eye(n, dtype=bool)
    penalty = danger_penalty(dist, contact, delta, cfg.vehicle_danger_width, cfg.vehicle_danger_coef, cfg.collision_penalty)
    return np.where(pair, penalty, 0.0).sum(axis=2)


def obstacle_danger_term(dist: np.ndarray, contact: np.ndarray, active: np.ndarray, delta, cfg: RewardConfig) -> np.ndarray:
    """r3 (UGVs: obstacles and rough terrain) and r6 (UAVs: obstacles), summed over static discs.

    ``dist`` is ``inf`` for absent discs, which pay nothing.
    """
    penalty = danger_penalty(dist, contact, delta, cfg.obstacle_danger_width, cfg.obstacle_danger_coef, cfg.collision_penalty)
    return np.where(active[..., None], penalty, 0.0).sum(axis=2)


def assigned_target_term(distance: np.ndarray, has_target: np.ndarray, coef: float) -> np.ndarray:
    """r4 ``"assigned"``: minus ``coef`` times the distance to the UAV's own target; zero once it has none."""
    return np.where(has_target, -coef * distance, 0.0)


def closest_target_term(dist: np.ndarray, open_targets: np.ndarray, target_team: np.ndarray, seeking: np.ndarray,
                        agent_team: np.ndarray, has_target: np.ndarray, coef: float) -> np.ndarray:
    """r4 ``"closest"`` (the paper's): like r1, minus ``coef`` times the sum over the open targets
    of the distance to their closest seeking agent; zero for an agent without a target (the
    paper: "when a UAV reaches its assigned target, r4 becomes zero").

    ``dist [B, n, M]`` from agents to targets. A target counts while ``open_targets`` (valid,
    unreached; the simulator lets any flying UAV reach any aerial target). The agents that
    count for a target are the ``seeking`` ones (the simulator's pool of UAVs that may hold a
    target: not lost, not on the way back; a carried one at its UGV's position) of the
    target's team, and an agent sums only the targets of its own team. In the training envs
    every vehicle and target is in team 0, so this is the paper's sum over all unreached
    targets of the distance to the closest UAV; in a mission a coalition's UAVs pay for the
    targets of the zone it works on (targets open to no team, ``NO_TEAM``, count for nobody,
    as the UGVs' r1 there counts only targets in service). A target no seeking agent of its
    team could take (all lost or returning) adds nothing.
    """
    B, n, M = dist.shape
    if n == 0 or M == 0:
        return np.zeros((B, n))
    same_team = (agent_team[:, :, None] == target_team[:, None, :]) & (target_team[:, None, :] != NO_TEAM)
    closest = np.where(same_team & seeking[:, :, None], dist, np.inf).min(axis=1)  # [B, M]
    closest = np.where(open_targets & np.isfinite(closest), closest, 0.0)
    total = np.where(same_team, closest[:, None, :], 0.0).sum(axis=2)
    return np.where(has_target, -coef * total, 0.0)


def return_term(has_target: np.ndarray, returning: np.ndarray, landing_distance: np.ndarray, cfg: RewardConfig) -> np.ndarray:
    """r7: ``-r_T`` while the UAV's target is unreached, then minus ``coef`` times the distance to
    the UGV it will land on (zero once carried or lost)."""
    back = np.where(returning & np.isfinite(landing_distance), -cfg.distance_coef * landing_distance, 0.0)
    return np.where(has_target, -cfg.unreached_penalty, back)


def progress_term(progress: np.ndarray, coef: float) -> np.ndarray:
    """Potential-based shaping: ``coef`` per metre gained toward the current goal (not in the paper)."""
    return coef * progress


def static_distances(world: World, kind: str) -> np.ndarray:
    """``[B, n, O + K]`` distances to obstacles then terrain, ``inf`` for absent discs."""
    s, rel = world.state, world.relations
    return np.concatenate([np.where(s.obstacle_valid[:, None, :], rel.dist(kind, "obstacle"), np.inf),
                           np.where(s.terrain_valid[:, None, :], rel.dist(kind, "terrain"), np.inf)], axis=2)


def ugv_reward(world: World, outcome: StepOutcome, cfg: RewardConfig, unreached: Optional[np.ndarray] = None) -> np.ndarray:
    """r1 + r2 + r3 (+ progress) per UGV ``[B, G]``; ``unreached`` (default: every unreached
    ground target) are the targets of r1."""
    s, p, rel = world.state, world.physics, world.relations
    everyone = np.ones(s.ugv_target.shape, bool)
    touch_static = np.concatenate([
        np.full(s.obstacle_pos.shape[1], p.ugv_radius + p.obstacle_radius),
        np.full(s.terrain_pos.shape[1], p.ugv_radius + p.terrain_radius)])
    static_contact = np.concatenate([s.contact_ugv_obstacle, s.contact_ugv_terrain], axis=2)
    if unreached is None:
        unreached = s.ground_valid & ~s.ground_reached
    reward = (
        target_distance_term(rel.dist("ugv", "ground"), unreached, cfg.distance_coef)
        + vehicle_danger_term(rel.dist("ugv", "ugv"), s.contact_ugv_ugv, everyone, 2 * p.ugv_radius, cfg)
        + obstacle_danger_term(static_distances(world, "ugv"), static_contact, everyone, touch_static, cfg)
        + progress_term(outcome.ugv_progress, cfg.progress_coef)
    )
    return reward.astype(np.float32)


def uav_target_term(world: World, cfg: RewardConfig, unreached: Optional[np.ndarray] = None) -> np.ndarray:
    """r4 per UAV ``[B, A]`` in the form ``cfg.uav_target_term`` picks; ``unreached`` (default:
    every unreached aerial target) are the open targets of ``"closest"``."""
    s = world.state
    has_target = s.uav_target >= 0
    if cfg.uav_target_term == "assigned":
        return assigned_target_term(distance_to(s.uav_pos, s.aerial_pos, s.uav_target), has_target, cfg.distance_coef)
    if unreached is None:
        unreached = s.aerial_valid & ~s.aerial_reached
    seeking = (s.uav_status != LOST) & ~s.uav_returning
    return closest_target_term(world.relations.dist("uav", "aerial"), unreached, s.aerial_team, seeking, s.uav_team,
                               has_target, cfg.distance_coef)


def uav_reward(world: World, outcome: StepOutcome, cfg: RewardConfig, unreached: Optional[np.ndarray] = None) -> np.ndarray:
    """r4 + r5 + r6 + r7 (+ progress, - the lost penalty) per UAV ``[B, A]``; ``unreached``: see
    :func:`uav_target_term`."""
    s, p, rel = world.state, world.physics, world.relations
    flying = s.uav_status == FLYING
    has_target = s.uav_target >= 0
    obstacle_dist = np.where(s.obstacle_valid[:, None, :], rel.dist("uav", "obstacle"), np.inf)
    reward = (
        uav_target_term(world, cfg, unreached)
        + vehicle_danger_term(rel.dist("uav", "uav"), s.contact_uav_uav, flying, 2 * p.uav_radius, cfg)
        + obstacle_danger_term(obstacle_dist, s.contact_uav_obstacle, flying, p.uav_radius + p.obstacle_radius, cfg)
        + return_term(has_target, s.uav_returning & flying, world.landing_ugv()[1], cfg)
        + progress_term(outcome.uav_progress, cfg.progress_coef)
        - cfg.lost_penalty * outcome.newly_lost
    )
    return reward.astype(np.float32)

"""The batched world: one step of every rule of SPEC section 2, vectorised over envs and entities.

Order within a step, one method per phase of :meth:`World.step`: take-off -> UGVs move (walls,
vehicle separation, obstacles and rough terrain) -> flying UAVs move (walls, separation,
obstacles) and carried UAVs ride along -> battery -> targets reached -> return rule -> landing
-> landing pause -> collision events -> target reassignment where something changed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from . import physics
from .assignment import assign_targets
from ..validation import check_number
from .config import PhysicsConfig
from .geometry import nearest, norm, pairwise, path_around_discs
from .relations import Relations
from .state import CARRIED, FLYING, LOST, NO_TEAM, WorldState, count_per_ugv

ScenarioFn = Callable[[np.random.Generator, int], WorldState]

DETOUR_ALLOWANCE = 2.0
"""Metres of battery a UAV keeps for going around obstacles (see :attr:`World.launch_reach`)."""


@dataclass
class StepOutcome:
    """What happened in the last step beyond the new state (used by rewards and metrics).

    Distances at the new positions are in :attr:`World.relations`.
    """

    ugv_progress: np.ndarray  # [B, G] metres of gap closed toward the target held at the start of the step
    uav_progress: np.ndarray  # [B, A] toward the held target, or toward landing range when returning
    new_collisions: np.ndarray  # [B, len(COLLISION_KINDS)] events that started this step
    newly_lost: np.ndarray  # [B, A] bool
    landed: np.ndarray  # [B, A] bool


def check_action(name: str, action: Optional[np.ndarray], shape: tuple) -> np.ndarray:
    """Reject actions of the wrong shape or with NaN/inf before they can reach the state."""
    if action is None:
        return np.zeros(shape)
    action = np.asarray(action, dtype=np.float64)
    if action.shape != shape:
        raise ValueError(f"{name} action must have shape {shape}, got {action.shape}")
    if not np.isfinite(action).all():
        raise ValueError(f"{name} action contains NaN or infinite values")
    return action


def distance_to(pos: np.ndarray, targets: np.ndarray, index: np.ndarray) -> np.ndarray:
    """Distance from each agent ``[B, n, 2]`` to its target ``index [B, n]`` (0 where it holds none)."""
    if targets.shape[1] == 0:
        return np.zeros(index.shape)
    held = np.take_along_axis(targets, np.maximum(index, 0)[..., None], axis=1)
    return np.where(index >= 0, norm(held - pos), 0.0)


class World:
    """Owns the batched :class:`WorldState`, its random generator and the step rules.

    Parameters
    ----------
    physics:
        Sizes, speeds and rules.
    half_size:
        The arena is the square ``[-half_size, half_size]^2``.
    scenario:
        ``scenario(rng, n)`` draws ``n`` fresh episodes as a :class:`WorldState`.
    batch_size:
        Number of parallel environments ``B``.
    seed:
        Seed of the world's ``numpy.random.Generator``, an integer >= 0 (numpy would take ``None``
        for fresh OS entropy, which no run could reproduce).
    """

    def __init__(self, physics: PhysicsConfig, half_size: float, scenario: ScenarioFn, batch_size: int, seed: int = 0):
        check_number("batch_size (num_envs)", batch_size, integer=True, positive=True)
        self.physics = physics.validate()
        self.half_size = float(half_size)
        self.scenario = scenario
        self.batch_size = int(batch_size)
        self.seed(seed)
        self.state = scenario(self.rng, self.batch_size)
        self.refresh()
        self.reassign(np.ones(self.batch_size, dtype=bool))

    def seed(self, seed: int) -> None:
        self.rng = np.random.default_rng(check_number("seed", seed, integer=True, minimum=0))

    def reset(self, rows: Optional[np.ndarray] = None, fresh: Optional[WorldState] = None) -> None:
        """Start new episodes in the envs selected by ``rows`` (bool ``[B]``; all when ``None``).

        ``fresh`` holds their initial states (one per selected env, in order); by default they
        are drawn from the scenario.
        """
        if rows is None:
            rows = np.ones(self.batch_size, dtype=bool)
        n = int(rows.sum())
        if n == 0:
            return
        if fresh is None:
            fresh = self.scenario(self.rng, n)
        if fresh.batch_size != n:
            raise ValueError(f"fresh holds {fresh.batch_size} episodes for {n} envs to reset")
        if n == self.batch_size:
            self.state = fresh
        else:
            self.state.replace_rows(rows, fresh)
        self.refresh()
        self.reassign(rows)

    def view(self, rows: np.ndarray) -> "World":
        """A copy of the envs selected by ``rows`` to read from (observations of a subset of envs)."""
        sub = object.__new__(World)
        sub.physics, sub.half_size, sub.scenario, sub.rng = self.physics, self.half_size, self.scenario, self.rng
        sub.state = self.state.take(rows)
        sub.batch_size = sub.state.batch_size
        sub.refresh()
        return sub

    def keep(self, rows: np.ndarray) -> None:
        """Shrink the batch to the envs selected by ``rows`` (bool ``[B]``), in order."""
        self.state = self.state.take(rows)
        self.batch_size = self.state.batch_size
        self.refresh()

    # ------------------------------------------------------------------ helpers
    def _uav_free(self, s: WorldState) -> np.ndarray:
        """UAVs that may hold a target: airborne or carried, not lost, not on the way back."""
        return (s.uav_status != LOST) & ~s.uav_returning

    def reassign(self, rows: np.ndarray) -> None:
        """Solve the target assignment again in the envs selected by ``rows`` (bool ``[B]``);
        call after changing teams or targets in :attr:`state` by hand."""
        s = self.state
        assign_targets(s.ugv_pos, s.ugv_team, s.ground_pos,
                       np.where(s.ground_valid & ~s.ground_reached, s.ground_team, NO_TEAM), s.ugv_target, rows)
        if s.n_uavs:
            # An airborne UAV keeps the target it flies to while that target is open to its team:
            # re-solving for everyone would let a UAV still aboard (nearer, at the UGV's centre)
            # take it over, and the two could trade it back and forth with every landing.
            target_team = np.where(s.aerial_valid & ~s.aerial_reached, s.aerial_team, NO_TEAM)
            keep = (s.uav_status == FLYING) & ~s.uav_returning & (s.uav_target >= 0)
            if target_team.shape[1]:
                keep &= np.take_along_axis(target_team, np.maximum(s.uav_target, 0), axis=1) == s.uav_team
            assign_targets(s.uav_pos, np.where(self._uav_free(s), s.uav_team, NO_TEAM), s.aerial_pos, target_team,
                           s.uav_target, rows, keep=keep)

    def _launch_pad_offsets(self, s: WorldState) -> np.ndarray:
        """``[B, A, 2]`` offset of each carried UAV's take-off pad from its UGV's centre.

        UAVs riding one UGV sit on distinct pads spaced around it, so UAVs that take off
        together do not start in contact with each other.
        """
        carried = s.uav_status == CARRIED
        same_carrier = carried[..., None] & (s.uav_carrier[..., None] == np.arange(s.n_ugvs))
        rank = np.take_along_axis(np.cumsum(same_carrier, axis=1) - 1, np.maximum(s.uav_carrier, 0)[..., None], axis=2)[..., 0]
        angle = 2 * np.pi * rank / self.physics.ugv_capacity
        radius = self.physics.launch_pad_radius
        return radius * np.stack([np.cos(angle), np.sin(angle)], axis=-1)

    def _target_gap(self, kind: str, targets: np.ndarray, index: np.ndarray, margin: Optional[float]) -> np.ndarray:
        """Metres left before each vehicle of ``kind`` touches its held target (0 for none),
        straight or, with a ``margin``, around the discs in the way (see :meth:`step`)."""
        s, p = self.state, self.physics
        pos, radius = getattr(s, f"{kind}_pos"), getattr(p, f"{kind}_radius")
        if margin is None or targets.shape[1] == 0:
            dist = distance_to(pos, targets, index)
        else:
            held = np.take_along_axis(targets, np.maximum(index, 0)[..., None], axis=1)
            discs = [("obstacle", p.obstacle_radius)] + ([("terrain", p.terrain_radius)] if kind == "ugv" else [])
            centres = np.concatenate([getattr(s, f"{d}_pos") for d, _ in discs], axis=1)
            valid = np.concatenate([getattr(s, f"{d}_valid") for d, _ in discs], axis=1)
            radii = np.concatenate([np.full(getattr(s, f"{d}_pos").shape[1], radius + r + margin)
                                    for d, r in discs])
            dist = path_around_discs(pos, held, centres, radii, valid)
        return np.where(index >= 0, np.maximum(dist - radius - p.target_radius, 0.0), 0.0)

    def _landing_gap(self, landing_index: np.ndarray, landing_dist: np.ndarray, margin: Optional[float]) -> np.ndarray:
        """Metres left before each UAV is in landing range of its landing UGV (0 when it has none),
        straight or, with a ``margin``, around the obstacles in the way (see :meth:`step`)."""
        dist = landing_dist if margin is None else self.way_around_obstacles(landing_index, landing_dist, margin)
        return np.where(np.isfinite(dist), np.maximum(dist - self.physics.landing_distance, 0.0), 0.0)

    def landing_ugv(self, uav_ugv_dist: Optional[np.ndarray] = None) -> tuple[np.ndarray, np.ndarray]:
        """Per UAV, the UGV it will land on and its distance (``inf`` when there is none).

        A returning UAV keeps the UGV it was given a place on when it started returning; any
        other UAV looks at the nearest UGV with a free place (places promised to returning
        UAVs are not free). ``uav_ugv_dist`` defaults to the distances of :attr:`relations`.
        """
        s = self.state
        dist = self.relations.dist("uav", "ugv") if uav_ugv_dist is None else uav_ugv_dist
        index, nearest_dist = nearest(dist, (self._free_places(s) > 0)[:, None, :])
        bound = s.uav_landing >= 0
        if not bound.any():
            return index, nearest_dist
        bound_dist = np.take_along_axis(dist, np.maximum(s.uav_landing, 0)[..., None], axis=2)[..., 0]
        return np.where(bound, s.uav_landing, index), np.where(bound, bound_dist, nearest_dist)

    def _free_places(self, s: WorldState) -> np.ndarray:
        """``[B, G]`` places on each UGV neither taken nor promised to a returning UAV."""
        promised = count_per_ugv(s.uav_status == FLYING, s.uav_landing, s.n_ugvs)
        return self.physics.ugv_capacity - s.ugv_load - promised

    def _promise_places(self, s: WorldState, returning: np.ndarray) -> None:
        """Each UAV that starts returning lands on the nearest UGV with a free place, or on the one
        whose place it holds since take-off, whichever is nearer (in UAV order)."""
        dist = self.relations.dist("uav", "ugv")
        ugvs = np.arange(s.n_ugvs)
        for a in np.flatnonzero(returning.any(axis=0)):
            allowed = (self._free_places(s) > 0) | (ugvs == s.uav_landing[:, a:a + 1])
            index, d = nearest(dist[:, a:a + 1], allowed[:, None, :])
            take = returning[:, a] & np.isfinite(d[:, 0])
            s.uav_landing[take, a] = index[take, 0]

    @property
    def launch_reach(self) -> float:
        """Largest gap to its target (metres) from which a UAV should take off: the round trip back
        to the launch point fits the battery with its margin and a few metres of detour."""
        p = self.physics
        return 0.5 * (p.uav_battery - p.battery_margin - p.landing_distance) - DETOUR_ALLOWANCE

    def targets_in_reach(self, reach: Optional[float] = None) -> tuple[np.ndarray, np.ndarray]:
        """``[B, A]`` whether each UAV's assigned target is within ``reach`` (default and at most
        :attr:`launch_reach`) of it (False without a target), and the targets' positions ``[B, A, 2]``."""
        s, p = self.state, self.physics
        reach = self.launch_reach if reach is None else min(reach, self.launch_reach)
        if s.aerial_pos.shape[1] == 0:
            return np.zeros(s.uav_target.shape, bool), np.zeros(s.uav_pos.shape)
        target_pos = np.take_along_axis(s.aerial_pos, np.maximum(s.uav_target, 0)[..., None], axis=1)
        gap = norm(target_pos - s.uav_pos) - (p.uav_radius + p.target_radius)
        return (s.uav_target >= 0) & (gap <= reach), target_pos

    def refresh(self) -> None:
        """Recompute derived geometry; call after changing positions in :attr:`state` by hand."""
        self.relations = Relations(self.state)

    # --------------------------------------------------------------------- step
    def step(self, ugv_action: Optional[np.ndarray] = None, uav_action: Optional[np.ndarray] = None,
             progress_margin: Optional[float] = None) -> StepOutcome:
        """Advance every env by ``dt``. Actions are ``[B, n, 2]`` in ``[-1, 1]``; ``None`` means stand still.

        The progress of the outcome is the gap closed toward each vehicle's target: straight by
        default, or, given ``progress_margin`` (metres), along the way around the discs the vehicle
        must not touch (obstacles; for UGVs also rough terrain) grown by that margin, so that going
        around an obstacle in the way counts as progress.
        """
        s = self.state
        ugv_action = check_action("ugv", ugv_action, (s.batch_size, s.n_ugvs, 2))
        uav_action = check_action("uav", uav_action, (s.batch_size, s.n_uavs, 2))
        launch = self._take_off()
        uav_free_before = self._uav_free(s)
        before = self._progress_potentials(progress_margin)
        ugv_contacts = self._move_ugvs(ugv_action)
        flying = s.uav_status == FLYING
        uav_contacts = self._move_uavs(uav_action, flying)
        self._drain_batteries(flying)
        # Positions are final now (but for landing UAVs): geometry from here on comes from relations.
        self.refresh()
        target_event = self._reach_targets(flying)
        landed, newly_lost, landing_index, landing_dist = self._return_and_land(flying)
        new_collisions = self._collision_events(ugv_contacts, uav_contacts, launch, landed)
        s.steps += 1
        ugv_progress, uav_progress = self._progress(before, landed, landing_index, landing_dist, progress_margin)
        # Reassign where the pool of targets or free agents changed.
        self.reassign(target_event | (self._uav_free(s) != uav_free_before).any(axis=1))
        return StepOutcome(ugv_progress, uav_progress, new_collisions, newly_lost, landed)

    def _take_off(self) -> np.ndarray:
        """Take-off: a carried, deployable UAV with a target leaves its UGV from its pad.
        Returns the UAVs that took off ``[B, A]``."""
        s = self.state
        launch = (s.uav_status == CARRIED) & s.uav_deployable & (s.uav_target >= 0)
        if launch.any():
            s.uav_pos = np.where(launch[..., None], s.uav_pos + self._launch_pad_offsets(s), s.uav_pos)
            s.uav_status[launch] = FLYING
            s.uav_landing[launch] = s.uav_carrier[launch]  # its place stays promised to it
            s.uav_carrier[launch] = -1
        return launch

    def _progress_potentials(self, margin: Optional[float]) -> tuple:
        """Potentials of the progress term at the start of the step: gap to the held target, or to
        landing range when returning. ``(ugv_gap, uav_target, uav_gap, returning, land_gap)``."""
        s = self.state
        ugv_gap = self._target_gap("ugv", s.ground_pos, s.ugv_target, margin)
        uav_target = s.uav_target.copy()
        uav_gap = self._target_gap("uav", s.aerial_pos, uav_target, margin)
        returning = s.uav_returning & (s.uav_status == FLYING)
        # Relations predate the take-off, which moved UAVs onto their pads: distances afresh.
        land_gap = self._landing_gap(*self.landing_ugv(pairwise(s.uav_pos, s.ugv_pos)[1]), margin)
        return ugv_gap, uav_target, uav_gap, returning, land_gap

    def _move_ugvs(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """UGVs move (paused ones stand still), kept apart, inside the walls and out of obstacles
        and rough terrain. Returns their contacts with UGVs, obstacles and terrain."""
        s, p = self.state, self.physics
        velocity = physics.velocity_from_action(action, p.ugv_max_speed)
        velocity[s.ugv_paused] = 0.0
        # Order: move, separate vehicles, walls, then static discs (scenarios keep static discs far
        # enough from the walls that the last push never crosses a wall).
        all_ugvs = np.ones((s.batch_size, s.n_ugvs), dtype=bool)
        proposed, contact_uu = physics.separate_pairs(s.ugv_pos + velocity * p.dt, all_ugvs, 2 * p.ugv_radius)
        proposed = physics.clamp_to_arena(proposed, self.half_size, p.ugv_radius)
        proposed, contact_uo = physics.push_out_of_discs(
            proposed, all_ugvs, s.obstacle_pos, s.obstacle_valid, p.ugv_radius + p.obstacle_radius)
        proposed, contact_ut = physics.push_out_of_discs(
            proposed, all_ugvs, s.terrain_pos, s.terrain_valid, p.ugv_radius + p.terrain_radius)
        s.ugv_vel = (proposed - s.ugv_pos) / p.dt
        s.ugv_pos = proposed
        return contact_uu, contact_uo, contact_ut

    def _move_uavs(self, action: np.ndarray, flying: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Flying UAVs move, kept apart, inside the walls and out of obstacles (they fly over rough
        terrain); carried UAVs ride on their UGV. Returns their contacts with UAVs and obstacles."""
        s, p = self.state, self.physics
        velocity = physics.velocity_from_action(action, p.uav_max_speed) * flying[..., None]
        proposed, contact_aa = physics.separate_pairs(s.uav_pos + velocity * p.dt, flying, 2 * p.uav_radius)
        proposed = physics.clamp_to_arena(proposed, self.half_size, p.uav_radius)
        proposed, contact_ao = physics.push_out_of_discs(
            proposed, flying, s.obstacle_pos, s.obstacle_valid, p.uav_radius + p.obstacle_radius)
        carried = s.uav_status == CARRIED
        ride = np.take_along_axis(s.ugv_pos, np.maximum(s.uav_carrier, 0)[..., None], axis=1)
        proposed = np.where(carried[..., None], ride, proposed)
        s.uav_vel = np.where(flying[..., None], (proposed - s.uav_pos) / p.dt, 0.0)
        s.uav_pos = proposed
        return contact_aa, contact_ao

    def _drain_batteries(self, flying: np.ndarray) -> None:
        """Battery: flying costs max_speed * dt per step, moving or hovering (empty: see landing)."""
        s, p = self.state, self.physics
        s.uav_battery = np.where(flying, np.maximum(s.uav_battery - p.uav_max_speed * p.dt, 0.0), s.uav_battery)

    def _reach_targets(self, flying: np.ndarray) -> np.ndarray:
        """Targets reached (only by the right kind of vehicle; reached stays reached). Returns the
        envs ``[B]`` where a target was reached this step."""
        s, p, rel = self.state, self.physics, self.relations
        all_ugvs = np.ones((s.batch_size, s.n_ugvs), dtype=bool)
        reached_ground = s.ground_reached | physics.touching(
            rel.dist("ugv", "ground"), all_ugvs, s.ground_valid, p.ugv_radius + p.target_radius)
        reached_aerial = s.aerial_reached | physics.touching(
            rel.dist("uav", "aerial"), flying, s.aerial_valid, p.uav_radius + p.target_radius)
        target_event = (reached_ground != s.ground_reached).any(axis=1) | (reached_aerial != s.aerial_reached).any(axis=1)
        s.ground_reached, s.aerial_reached = reached_ground, reached_aerial
        return target_event

    def _return_and_land(self, flying: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Return rule, landing, lost UAVs and the landing pause, for the UAVs ``flying`` this step.
        Returns the UAVs that landed and were lost ``[B, A]``, and each UAV's landing UGV and its
        distance (:meth:`landing_ugv`), after the landings."""
        landing_index, landing_dist = self._start_returns(flying)
        landed, newly_lost = self._land(flying, landing_index, landing_dist)
        if landed.any():
            self.refresh()
            landing_index, landing_dist = self.landing_ugv()
        self._pause_for_landings(landing_index, landing_dist)
        return landed, newly_lost, landing_index, landing_dist

    def _start_returns(self, flying: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return rule: no task left, or not enough battery to reach the nearest UGV with room
        (straight, or around the obstacles with ``PhysicsConfig.return_around_obstacles``).
        Returns :meth:`landing_ugv` with the places promised to the UAVs that start returning."""
        s, p = self.state, self.physics
        landing_index, landing_dist = self.landing_ugv()
        task_done = (s.uav_target < 0) | (
            np.take_along_axis(s.aerial_reached, np.maximum(s.uav_target, 0), axis=1) if s.aerial_reached.shape[1] else True)
        way_home = (self.way_around_obstacles(landing_index, landing_dist, 0.0) if p.return_around_obstacles
                    else landing_dist)
        critical = s.uav_battery < way_home - p.landing_distance + p.battery_margin
        started_return = flying & ~s.uav_returning & (task_done | critical)
        s.uav_returning |= started_return
        if started_return.any():
            self._promise_places(s, started_return)
            landing_index, landing_dist = self.landing_ugv()
        return landing_index, landing_dist

    def way_around_obstacles(self, landing_index: np.ndarray, landing_dist: np.ndarray, margin: float) -> np.ndarray:
        """Metres from each UAV to its landing UGV (``landing_index``, ``landing_dist``: :meth:`landing_ugv`)
        around the obstacles between them, each grown by the UAV's radius and ``margin`` (``inf`` where it has none)."""
        s, p = self.state, self.physics
        if s.obstacle_pos.shape[1] == 0:
            return landing_dist
        ugv = np.take_along_axis(s.ugv_pos, np.maximum(landing_index, 0)[..., None], axis=1)
        radii = np.full(s.obstacle_pos.shape[1], p.obstacle_radius + p.uav_radius + margin)
        around = path_around_discs(s.uav_pos, ugv, s.obstacle_pos, radii, s.obstacle_valid)
        return np.where(np.isfinite(landing_dist), around, landing_dist)

    def _land(self, flying: np.ndarray, landing_index: np.ndarray, landing_dist: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
        """Landing: a returning UAV near a UGV with room lands; capacity is shared in UAV index order.
        A UAV still in the air with an empty battery is lost. Returns the landed and lost UAVs."""
        s, p = self.state, self.physics
        candidate = flying & s.uav_returning & (landing_dist <= p.landing_distance)
        on_ugv = candidate[..., None] & (landing_index[..., None] == np.arange(s.n_ugvs))
        room = p.ugv_capacity - s.ugv_load
        landed = (on_ugv & (np.cumsum(on_ugv, axis=1) <= room[:, None, :])).any(axis=2)
        s.uav_status[landed] = CARRIED
        s.uav_carrier[landed] = landing_index[landed]
        s.uav_pos[landed] = np.take_along_axis(s.ugv_pos, landing_index[..., None], axis=1)[landed]
        s.uav_vel[landed] = 0.0
        s.uav_battery[landed] = p.uav_battery
        s.uav_returning[landed] = False
        s.uav_landing[landed] = -1
        # Still in the air with an empty battery (a landing this step came first): lost.
        newly_lost = flying & ~landed & (s.uav_battery <= 0.0)
        s.uav_status[newly_lost] = LOST
        s.uav_vel[newly_lost] = 0.0
        s.uav_returning[newly_lost] = False
        s.uav_landing[newly_lost] = -1
        s.uavs_lost += newly_lost.sum(axis=1)
        return landed, newly_lost

    def _pause_for_landings(self, landing_index: np.ndarray, landing_dist: np.ndarray) -> None:
        """Landing pause: a UGV waits while a returning UAV that will land on it is close."""
        s, p = self.state, self.physics
        flying = s.uav_status == FLYING
        approaching = flying & s.uav_returning & (landing_dist <= p.approach_distance)
        s.ugv_paused = count_per_ugv(approaching, landing_index, s.n_ugvs) > 0

    def _collision_events(self, ugv_contacts: tuple, uav_contacts: tuple, launch: np.ndarray, landed: np.ndarray
                          ) -> np.ndarray:
        """Collision events: entries into contact, each vehicle pair once, counted per kind into
        the state, whose contacts become this step's. Returns ``[B, len(COLLISION_KINDS)]``."""
        s = self.state
        G, A = s.n_ugvs, s.n_uavs
        contact_uu, contact_uo, contact_ut = ugv_contacts
        contact_aa, contact_ao = uav_contacts
        # Altitude is not modelled: a UAV climbing off its pad (take-off step) or descending onto
        # one (landing step) touches no other UAV; a take-off does not count obstacle contacts either.
        climbing = launch | landed
        contact_aa &= ~(climbing[:, :, None] | climbing[:, None, :])
        contact_ao &= ~launch[:, :, None]
        upper_g = np.triu(np.ones((G, G), dtype=bool), 1)
        upper_a = np.triu(np.ones((A, A), dtype=bool), 1)
        new_collisions = np.stack([
            (contact_uu & ~s.contact_ugv_ugv & upper_g).sum(axis=(1, 2)),
            (contact_uo & ~s.contact_ugv_obstacle).sum(axis=(1, 2)),
            (contact_ut & ~s.contact_ugv_terrain).sum(axis=(1, 2)),
            (contact_aa & ~s.contact_uav_uav & upper_a).sum(axis=(1, 2)),
            (contact_ao & ~s.contact_uav_obstacle).sum(axis=(1, 2)),
        ], axis=1)
        s.collisions += new_collisions
        s.contact_ugv_ugv, s.contact_ugv_obstacle, s.contact_ugv_terrain = contact_uu, contact_uo, contact_ut
        s.contact_uav_uav, s.contact_uav_obstacle = contact_aa, contact_ao
        return new_collisions

    def _progress(self, before: tuple, landed: np.ndarray, landing_index: np.ndarray, landing_dist: np.ndarray,
                  margin: Optional[float]) -> tuple[np.ndarray, np.ndarray]:
        """Progress toward what each agent was heading for at the start of the step (``before``:
        :meth:`_progress_potentials`): per UGV ``[B, G]`` and per UAV ``[B, A]``."""
        s = self.state
        ugv_gap_before, uav_target_before, uav_gap_before, returning_before, land_gap_before = before
        ugv_progress = ugv_gap_before - self._target_gap("ugv", s.ground_pos, s.ugv_target, margin)
        toward_target = uav_gap_before - self._target_gap("uav", s.aerial_pos, uav_target_before, margin)
        toward_ugv = land_gap_before - np.where(landed, 0.0, self._landing_gap(landing_index, landing_dist, margin))
        uav_progress = np.where(uav_target_before >= 0, toward_target, np.where(returning_before, toward_ugv, 0.0))
        return ugv_progress, uav_progress

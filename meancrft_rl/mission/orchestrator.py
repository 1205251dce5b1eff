"""Coalition orchestration (SPEC section 4, paper section 3): zones, coalition groups, phases.

Plain numpy over the batched :class:`~meancrft_rl.world.WorldState`; nothing here is learned.
A *coalition* is a UGV and the UAVs it carries; coalitions are split into *groups* of ``K``
that serve one zone together. Per group:

1. ``TRAVEL``: the group takes its next zone (``MethodConfig.next_zone``: the first open zone of
   the service order, its own stretch of that order, or the nearest); its UGVs drive to the
   zone's staging point (its centre, moved out of any obstacle) with the UGV policy, UAVs carried.
2. ``WORK`` (per coalition, from its UGV's arrival): its UAVs get the zone's aerial targets,
   one each at a time, re-assigned as targets are reached, and take off at once (the paper's
   deployment at the zone) or, with ``carry_to_reach``, once the target is within reach (the
   UGV carries them closer first); its UGV takes the zone's ground targets. UAVs land on the
   UGV that promised them a place (that UGV pauses; battery rules included:
   :mod:`meancrft_rl.world.simulator`).
3. The zone is clear when its targets are reached and no UAV of the group is airborne; the
   group takes the next zone, or is ``DONE``. With ``stall_takeover``, a group whose UGVs have
   stalled (:data:`STALL_STEPS`) hands its zone to a ``DONE`` group, or with none puts it back
   at the end of its stretch, and goes on to its next zone. A zone whose only targets left are aerial while
   every UAV of the group is lost is given up (``ABANDONED``): nobody could reach them.

The orchestrator tells the world what to do only through the state's teams (which agent may
take which target), ``uav_deployable`` and the anchors, plus travel waypoints and the UGVs
to hold still, which the mission task puts into observations and actions.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Optional

import numpy as np

from ..world import CARRIED, FLYING, LOST, NO_TEAM, World, WorldState
from ..world.geometry import norm
from ..zoning import assign_zones
from .config import MethodConfig

TRAVEL, WORK, DONE = 0, 1, 2
GOAL_NONE, GOAL_TARGET, GOAL_WAYPOINT = 0, 1, 2
PHASES = ("travel", "work", "done")
OPEN, TAKEN, CLEAR, ABANDONED = 0, 1, 2, 3
NO_ZONE = -1
STALL_STEPS, STALL_METRES = 100, 2.0
"""A UGV heading somewhere that has moved less than ``STALL_METRES`` in ``STALL_STEPS`` steps has
stalled (a learned policy caught in front of an obstacle; see ``experiments/mission_losses.py``)."""


@dataclass
class OrchestratorState:
    """Every per-env array of the orchestration (``B`` envs, ``G`` UGVs, ``A`` UAVs, ``Z`` zone
    slots, one per target at most, ``Tg``/``Ta`` targets), as :class:`~meancrft_rl.world.WorldState`
    holds the world's."""

    ugv_group: np.ndarray  # [B, G] int: coalition group of each UGV (fixed: UGV index // K)
    zone_centre: np.ndarray  # [B, Z, 2] metres
    zone_stage: np.ndarray  # [B, Z, 2] staging point: the centre moved out of obstacles and rough terrain
    zone_status: np.ndarray  # [B, Z] int8: OPEN, TAKEN, CLEAR or ABANDONED (CLEAR for unused slots)
    zone_count: np.ndarray  # [B] int: zones of the episode
    zone_owner: np.ndarray  # [B, Z] int: group whose stretch of the service order holds the zone, -1 for none
    zone_rank: np.ndarray  # [B, Z] int: place of the zone in its owner's stretch
    ground_zone: np.ndarray  # [B, Tg] int: zone of each ground target, NO_ZONE for none
    aerial_zone: np.ndarray  # [B, Ta] int
    group_zone: np.ndarray  # [B, n_groups] int: zone each group serves, NO_ZONE when done
    ugv_arrived: np.ndarray  # [B, G] bool: reached the staging point of the zone it serves
    uav_group: np.ndarray  # [B, A] int: group of the UGV that carried it last
    ugv_goal_kind: np.ndarray  # [B, G] int: GOAL_NONE, GOAL_TARGET or GOAL_WAYPOINT
    ugv_waypoint: np.ndarray  # [B, G, 2] where a UGV heading for a waypoint goes
    ugv_mark: np.ndarray  # [B, G, 2] where each UGV last moved STALL_METRES from
    ugv_mark_step: np.ndarray  # [B, G] int: and at which step

    @classmethod
    def fresh(cls, s: WorldState, coalitions_per_zone: int) -> "OrchestratorState":
        """The state of episodes ``s`` before they are zoned: no zone, every group done, each
        UGV's stall mark where it stands now."""
        B, G, A = s.batch_size, s.n_ugvs, s.n_uavs
        Z = max(s.ground_pos.shape[1] + s.aerial_pos.shape[1], 1)
        return cls(
            ugv_group=np.broadcast_to(np.arange(G) // coalitions_per_zone, (B, G)).copy(),
            zone_centre=np.zeros((B, Z, 2)), zone_stage=np.zeros((B, Z, 2)),
            zone_status=np.full((B, Z), CLEAR, dtype=np.int8), zone_count=np.zeros(B, dtype=np.int64),
            zone_owner=np.full((B, Z), -1), zone_rank=np.zeros((B, Z), dtype=np.int64),
            ground_zone=np.full((B, s.ground_pos.shape[1]), NO_ZONE),
            aerial_zone=np.full((B, s.aerial_pos.shape[1]), NO_ZONE),
            group_zone=np.full((B, -(-G // coalitions_per_zone)), NO_ZONE), ugv_arrived=np.zeros((B, G), dtype=bool),
            uav_group=np.zeros((B, A), dtype=np.int64), ugv_goal_kind=np.zeros((B, G), dtype=np.int64),
            ugv_waypoint=np.zeros((B, G, 2)), ugv_mark=s.ugv_pos.copy(),
            ugv_mark_step=np.broadcast_to(s.steps[:, None], (B, G)).astype(np.int64),
        )

    def replace_rows(self, rows: np.ndarray, other: "OrchestratorState") -> None:
        """Overwrite the envs selected by ``rows`` (bool ``[B]``) with ``other``'s envs, in order."""
        for f in fields(self):
            getattr(self, f.name)[rows] = getattr(other, f.name)

    def take(self, rows: np.ndarray) -> "OrchestratorState":
        """The envs selected by ``rows`` (bool mask or indices), as a new state."""
        return OrchestratorState(**{f.name: getattr(self, f.name)[rows] for f in fields(self)})


def _state_fields(cls: type) -> type:
    """Give ``cls`` one property per field of :class:`OrchestratorState`, reading and writing the
    field of ``self.state``: the arrays keep the names callers index (``orchestrator.zone_status``)."""
    def forward(name: str) -> property:
        return property(lambda self: getattr(self.state, name), lambda self, value: setattr(self.state, name, value),
                        doc=f"``state.{name}``")

    for f in fields(OrchestratorState):
        setattr(cls, f.name, forward(f.name))
    return cls


@_state_fields
class Orchestrator:
    """Phases and zones of every env of a :class:`~meancrft_rl.world.World`.

    The per-env arrays are in :attr:`state` (an :class:`OrchestratorState`); each also reads
    and writes as an attribute of the orchestrator of the same name (``zone_status``).

    Parameters
    ----------
    world: the world whose state it drives.
    method: zoning and zone choice.
    zone_radius: ``R`` of the zoning.
    coalitions_per_zone: ``K`` (``None``: all coalitions form one group).
    """

    def __init__(self, world: World, method: MethodConfig, zone_radius: float, coalitions_per_zone: Optional[int] = None):
        self.world, self.method, self.zone_radius = world, method.validate(), float(zone_radius)
        G = world.state.n_ugvs
        self.coalitions_per_zone = G if coalitions_per_zone is None else min(int(coalitions_per_zone), G)
        self.n_groups = -(-G // self.coalitions_per_zone)
        self.state = OrchestratorState.fresh(world.state, self.coalitions_per_zone)

    # ----------------------------------------------------------------------- episode start
    def reset(self, rows: np.ndarray) -> None:
        """Zone the targets of the envs selected by ``rows`` and send every group off."""
        s = self.world.state
        self.state.replace_rows(rows, OrchestratorState.fresh(s.take(rows), self.coalitions_per_zone))
        for b in np.flatnonzero(rows):
            self._zone_episode(b)
        self.zone_stage[rows] = self._staging_points(self.zone_centre[rows], rows)
        carrier = np.maximum(s.uav_carrier, 0)
        self.uav_group[rows] = np.take_along_axis(self.ugv_group, carrier, axis=1)[rows]
        for g in range(self.n_groups):
            self._take_next_zone(g, rows)
        self.update(rows)

    def _zone_episode(self, b: int) -> None:
        s, m = self.world.state, self.method
        ground = np.flatnonzero(s.ground_valid[b])
        aerial = np.flatnonzero(s.aerial_valid[b])
        points = np.concatenate([s.ground_pos[b, ground], s.aerial_pos[b, aerial]])
        depot = s.ugv_pos[b].mean(axis=0)
        if m.zoning == "single":
            centres, labels = points.mean(axis=0, keepdims=True), np.zeros(len(points), dtype=np.int64)
        elif m.zoning == "per_target":
            centres, labels = points, np.arange(len(points))
        else:
            zoning = assign_zones(points, self.zone_radius, method=m.zoning, order=m.zone_order, start=depot)
            centres, labels = zoning.centers, zoning.labels
        n = len(centres)
        self.zone_count[b] = n
        self.zone_centre[b, :n] = centres
        self.zone_status[b, :n] = OPEN
        self.ground_zone[b, ground] = labels[: len(ground)]
        self.aerial_zone[b, aerial] = labels[len(ground):]
        self._split_tour(b, depot)

    def _staging_points(self, centre: np.ndarray, rows: np.ndarray) -> np.ndarray:
        """Zone centres moved just outside any obstacle or rough terrain they lie in."""
        s, p = self.world.state, self.world.physics
        stage = centre.copy()
        for pos, valid, radius in ((s.obstacle_pos[rows], s.obstacle_valid[rows], p.obstacle_radius),
                                   (s.terrain_pos[rows], s.terrain_valid[rows], p.terrain_radius)):
            clear = radius + p.ugv_radius + 1.0
            offset = stage[:, :, None, :] - pos[:, None, :, :]
            dist = norm(offset)
            inside = valid[:, None, :] & (dist < clear)
            direction = np.where(dist[..., None] > 1e-9, offset / np.maximum(dist, 1e-9)[..., None], [1.0, 0.0])
            push = np.where(inside[..., None], (clear - dist)[..., None] * direction, 0.0).sum(axis=2)
            stage = stage + push
        return stage

    # ------------------------------------------------------------------------ every step
    def update(self, rows: Optional[np.ndarray] = None) -> None:
        """Advance the phases after a world step (or a reset of ``rows``) and write the teams,
        deployability and anchors into the world state; the assignment is re-solved where they
        changed."""
        s = self.world.state
        B = s.batch_size
        before = (s.ugv_team.copy(), s.uav_team.copy(), s.ground_team.copy(), s.aerial_team.copy())
        carried = s.uav_status == CARRIED
        self.uav_group = np.where(carried, np.take_along_axis(self.ugv_group, np.maximum(s.uav_carrier, 0), axis=1),
                                  self.uav_group)
        env = np.arange(B)[:, None]

        # Arrival at the zone's staging point.
        zone = self.ugv_zone
        self.ugv_arrived |= (zone != NO_ZONE) & self._near_stage(zone)

        # Zones cleared, then free groups take their next zone (one group at a time, so two
        # groups never take the same zone).
        ground_left, aerial_left = self._remaining_targets()
        flying = s.uav_status == FLYING
        for g in range(self.n_groups):
            zone_g = self.group_zone[:, g]
            holding = zone_g != NO_ZONE
            at = (np.arange(B), np.maximum(zone_g, 0))
            airborne = (flying & (self.uav_group == g)).any(axis=1)
            cleared = holding & (ground_left[at] == 0) & (aerial_left[at] == 0) & ~airborne
            # Only aerial targets left and every UAV of the group lost: nobody can reach them, so
            # the group gives the zone up and goes on with the rest of the mission.
            no_uav = ~((s.uav_status != LOST) & (self.uav_group == g)).any(axis=1)
            abandoned = holding & ~cleared & (ground_left[at] == 0) & no_uav
            self.zone_status[cleared, zone_g[cleared]] = CLEAR
            self.zone_status[abandoned, zone_g[abandoned]] = ABANDONED
            if (cleared | abandoned).any():
                self._take_next_zone(g, cleared | abandoned)
        if self.method.stall_takeover:
            self._take_over_stalled_zones()
        zone = self.ugv_zone
        active = zone != NO_ZONE

        # What the world sees: teams and anchors.
        zone_team = np.full(self.zone_status.shape, NO_TEAM)
        for g in range(self.n_groups):
            has = self.group_zone[:, g] != NO_ZONE
            zone_team[has, self.group_zone[has, g]] = g
        s.ground_team = self._target_team(zone_team, self.ground_zone)
        s.aerial_team = self._target_team(zone_team, self.aerial_zone)
        working = active & self.ugv_arrived
        s.ugv_team = np.where(working, self.ugv_group, NO_TEAM)
        carrier_working = np.take_along_axis(working, np.maximum(s.uav_carrier, 0), axis=1)
        s.uav_team = np.where(flying | (carried & carrier_working), self.uav_group, NO_TEAM)
        centre = self.zone_centre[env, np.maximum(zone, 0)]
        s.ugv_anchor = np.where(active[..., None], centre, s.ugv_pos)
        uav_zone = self.uav_zone
        s.uav_anchor = np.where((uav_zone != NO_ZONE)[..., None], self.zone_centre[env, np.maximum(uav_zone, 0)], s.uav_pos)

        changed = ((s.ugv_team != before[0]).any(1) | (s.uav_team != before[1]).any(1)
                   | (s.ground_team != before[2]).any(1) | (s.aerial_team != before[3]).any(1))
        if rows is not None:
            changed |= rows
        if changed.any():
            self.world.reassign(changed)
        self._plan_moves(active, working, carried, flying)

    def _plan_moves(self, active: np.ndarray, working: np.ndarray, carried: np.ndarray, flying: np.ndarray) -> None:
        """Take-offs and UGV goals once targets are assigned.

        A carried UAV takes off at once, or with ``carry_to_reach`` when its target is within
        ``launch_reach`` of its UGV. A working UGV goes, in this order of priority,
        to its ground target; toward the target of a UAV it carries that is out of reach; stays
        where it is while UAVs of its group are airborne; back to the staging point.
        """
        s = self.world.state
        B, G = s.batch_size, s.n_ugvs
        env = np.arange(B)[:, None]
        has_target = carried & (s.uav_target >= 0)
        in_reach, target_pos = self.world.targets_in_reach(self.method.launch_reach)
        if not self.method.carry_to_reach:
            in_reach = np.ones(in_reach.shape, bool)
        s.uav_deployable = has_target & in_reach
        pending = has_target & ~in_reach  # [B, A]: its UGV should carry it closer

        carries = pending[:, None, :] & (s.uav_carrier[:, None, :] == np.arange(G)[:, None])  # [B, G, A]
        first = np.argmax(carries, axis=2)
        carry_goal = np.take_along_axis(target_pos, first[..., None], axis=1)
        carrying = carries.any(axis=2)
        group_airborne = np.stack([(flying & (self.uav_group == g)).any(axis=1) for g in range(self.n_groups)], axis=1)
        waiting = np.take_along_axis(group_airborne, self.ugv_group, axis=1)
        zone = self.ugv_zone
        stage = self.zone_stage[env, np.maximum(zone, 0)]
        own_target = s.ugv_target >= 0
        self.ugv_goal_kind = np.select(
            [~active, ~working, own_target, carrying, waiting, ~self._near_stage(zone)],
            [GOAL_NONE, GOAL_WAYPOINT, GOAL_TARGET, GOAL_WAYPOINT, GOAL_NONE, GOAL_WAYPOINT], GOAL_NONE)
        self.ugv_waypoint = np.where((working & ~own_target & carrying)[..., None], carry_goal, stage)

    @property
    def ugv_hold(self) -> np.ndarray:
        """``[B, G]`` UGVs with nowhere to go (their actions are replaced by standing still)."""
        return self.ugv_goal_kind == GOAL_NONE

    def _near_stage(self, zone: np.ndarray) -> np.ndarray:
        env = np.arange(zone.shape[0])[:, None]
        stage = self.zone_stage[env, np.maximum(zone, 0)]
        s = self.world.state
        return norm(s.ugv_pos - stage) <= self.method.arrival_distance

    def _remaining_targets(self) -> tuple[np.ndarray, np.ndarray]:
        """``[B, Z]`` unreached ground targets and unreached aerial targets per zone."""
        s = self.world.state
        out = []
        for zone, valid, reached in ((self.ground_zone, s.ground_valid, s.ground_reached),
                                     (self.aerial_zone, s.aerial_valid, s.aerial_reached)):
            counts = np.zeros(self.zone_status.shape, dtype=np.int64)
            env = np.broadcast_to(np.arange(zone.shape[0])[:, None], zone.shape)
            todo = valid & ~reached
            np.add.at(counts, (env[todo], zone[todo]), 1)
            out.append(counts)
        return out[0], out[1]

    def _take_next_zone(self, g: int, rows: np.ndarray) -> None:
        """Group ``g`` takes, in ``rows``, its next zone.

        ``next_zone="queue"``: the first open zone of the service order. ``next_zone="nearest"``:
        the open zone nearest to it. ``next_zone="split"``: its next own
        open zone in service order; with none left, it helps the group whose stretch it would
        shorten most: it takes that group's *last* open zone if it can be there sooner than
        the owner, which would first serve the zones before it (:meth:`_eta_to_last_zone`).
        Otherwise it is done. Helping anywhere else would make the mission longer: the owner
        would pass by a zone it then finds taken, while the helper drives across the world.
        """
        open_ = (self.zone_status == OPEN) & rows[:, None]
        distance = norm(self.zone_centre - self._group_position(g)[:, None, :])
        if self.method.next_zone == "queue":
            key = np.where(open_, np.arange(open_.shape[1], dtype=float), np.inf)
        elif self.method.next_zone == "split":
            own = open_ & (self.zone_owner == g)
            key = np.where(own, self.zone_rank, np.inf)
            best_saving = np.zeros(len(rows))
            for h in range(self.n_groups):
                if h == g:
                    continue
                eta, last = self._eta_to_last_zone(h, open_)
                to_last = np.take_along_axis(distance, last[:, None], axis=1)[:, 0]
                saving = np.where(np.isfinite(eta), eta - to_last, -np.inf)
                helps = ~own.any(axis=1) & (saving > best_saving)
                key[helps] = np.inf
                key[helps, last[helps]] = 0.0
                best_saving = np.where(helps, saving, best_saving)
        else:
            key = np.where(open_, distance, np.inf)
        has_open = np.isfinite(key).any(axis=1)
        nxt = np.argmin(key, axis=1)
        self.group_zone[rows, g] = np.where(has_open[rows], nxt[rows], NO_ZONE)
        took = rows & has_open
        self.zone_status[took, nxt[took]] = TAKEN
        self.ugv_arrived[rows[:, None] & (self.ugv_group == g)] = False

    def _track_stalls(self) -> np.ndarray:
        """Move each UGV's last-moved mark where it has moved ``STALL_METRES`` (or has nowhere to
        go), and return ``[B, n_groups]``: the groups whose UGVs with somewhere to go (at least
        one) have all stalled."""
        s = self.world.state
        busy = self.ugv_goal_kind != GOAL_NONE
        fresh = ~busy | (norm(s.ugv_pos - self.ugv_mark) >= STALL_METRES)
        self.ugv_mark = np.where(fresh[..., None], s.ugv_pos, self.ugv_mark)
        self.ugv_mark_step = np.where(fresh, s.steps[:, None], self.ugv_mark_step)
        stalled = busy & (s.steps[:, None] - self.ugv_mark_step >= STALL_STEPS)
        busy_member = (self.ugv_group[..., None] == np.arange(self.n_groups)) & busy[..., None]  # [B, G, n_groups]
        return busy_member.any(axis=1) & ~(busy_member & ~stalled[..., None]).any(axis=1)

    def _take_over_stalled_zones(self) -> None:
        """A stalled group hands its zone to a group that is done (the lowest-numbered), or, with
        none, puts it back at the end of its own stretch; either way it goes on to its next zone
        (possibly the same one again, from its staging point), so it gets a new goal."""
        stalled = self._track_stalls() & (self.group_zone != NO_ZONE)
        if not stalled.any():
            return
        idle = self.group_zone == NO_ZONE
        for h in range(self.n_groups):
            rows = stalled[:, h]
            if not rows.any():
                continue
            env, zone = np.flatnonzero(rows), self.group_zone[rows, h]
            helped = idle[env].any(axis=1)
            helper = np.argmax(idle[env], axis=1)
            to, hz = env[helped], zone[helped]
            self.group_zone[to, helper[helped]] = hz
            self.ugv_arrived[to] &= self.ugv_group[to] != helper[helped][:, None]
            idle[to, helper[helped]] = False
            back, bz = env[~helped], zone[~helped]
            self.zone_status[back, bz] = OPEN
            self.zone_rank[back, bz] = self.zone_rank[back].max(axis=1) + 1
            self._take_next_zone(h, rows)
        # Every UGV of these envs has a new goal or a new helper: their stall clocks restart.
        restart, s = stalled.any(axis=1), self.world.state
        self.ugv_mark[restart] = s.ugv_pos[restart]
        self.ugv_mark_step[restart] = s.steps[restart, None]

    def _group_position(self, g: int) -> np.ndarray:
        """``[B, 2]`` mean position of group ``g``'s UGVs."""
        members = self.ugv_group == g
        return (self.world.state.ugv_pos * members[..., None]).sum(1) / np.maximum(members.sum(1), 1)[:, None]

    def _eta_to_last_zone(self, h: int, open_: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """When group ``h`` would reach the last open zone of its stretch, and that zone.

        ``[B]`` cost in the units of :meth:`_split_tour` (metres of travel plus ``2 R`` per
        zone worked on the way: the one it holds and its open zones before the last), and
        ``[B]`` the zone (``inf`` cost where ``h`` has no open zone left)."""
        B, Z = open_.shape
        env = np.arange(B)
        mine = open_ & (self.zone_owner == h)
        order = np.argsort(np.where(mine, self.zone_rank, np.iinfo(np.int64).max), axis=1, kind="stable")
        count = mine.sum(axis=1)
        stops = self.zone_centre[env[:, None], order]  # [B, Z, 2], its open zones first, in rank order
        held = self.group_zone[:, h]
        here = self._group_position(h)
        start = np.where((held != NO_ZONE)[:, None], self.zone_centre[env, np.maximum(held, 0)], here)
        to_held = norm(start - here)
        legs = norm(np.diff(np.concatenate([start[:, None], stops], axis=1), axis=1))  # [B, Z]
        on_the_way = np.arange(Z)[None] < count[:, None]
        travel = to_held + (legs * on_the_way).sum(axis=1)
        worked = np.maximum(count - 1, 0) + (held != NO_ZONE)
        eta = np.where(count > 0, travel + 2 * self.zone_radius * worked, np.inf)
        last = order[env, np.maximum(count - 1, 0)]
        return eta, last

    def _split_tour(self, b: int, depot: np.ndarray) -> None:
        """Share the zones of episode ``b`` among the groups: the service order (a tour from the
        depot) is cut into one contiguous stretch per group, each served from the depot starting
        at its nearer end, with the cuts that make the longest job shortest ("route first,
        cluster second"; exact dynamic programme over the cut points). A job costs its travel
        plus a UAV round trip (``2 R``) per zone."""
        n, m = int(self.zone_count[b]), self.n_groups
        self.zone_owner[b] = -1
        self.zone_rank[b] = 0
        if n == 0:
            return
        c = self.zone_centre[b, :n]
        from_depot = norm(c - depot)
        legs = np.concatenate([[0.0], np.cumsum(norm(np.diff(c, axis=0)))])
        work = 2 * self.zone_radius

        def job(i: int, j: int) -> float:  # zones i..j-1
            return min(from_depot[i], from_depot[j - 1]) + legs[j - 1] - legs[i] + work * (j - i)

        best = np.full((m + 1, n + 1), np.inf)  # best[k, j]: zones 0..j-1 with k groups
        cut = np.zeros((m + 1, n + 1), dtype=np.int64)
        best[0, 0] = 0.0
        for k in range(1, m + 1):
            for j in range(0, n + 1):
                best[k, j], cut[k, j] = best[k - 1, j], j  # group k-1 gets nothing
                for i in range(j):
                    cost = max(best[k - 1, i], job(i, j))
                    if cost < best[k, j]:
                        best[k, j], cut[k, j] = cost, i
        j = n
        for k in range(m, 0, -1):
            i = cut[k, j]
            if i < j:
                zones = np.arange(i, j)
                if from_depot[j - 1] < from_depot[i]:
                    zones = zones[::-1]
                self.zone_owner[b, zones] = k - 1
                self.zone_rank[b, zones] = np.arange(len(zones))
            j = i

    @staticmethod
    def _target_team(zone_team: np.ndarray, target_zone: np.ndarray) -> np.ndarray:
        team = np.take_along_axis(zone_team, np.maximum(target_zone, 0), axis=1)
        return np.where(target_zone != NO_ZONE, team, NO_TEAM)

    def keep(self, rows: np.ndarray) -> None:
        """Keep only the envs selected by ``rows`` (after :meth:`World.keep`): finished episodes
        leave the batch so an evaluation does not keep stepping them."""
        self.state = self.state.take(rows)

    # ------------------------------------------------------------------------- read-outs
    @property
    def ugv_phase(self) -> np.ndarray:
        """``[B, G]`` phase of each coalition (:data:`PHASES` index)."""
        zone = self.ugv_zone
        return np.where(zone == NO_ZONE, DONE, np.where(self.ugv_arrived, WORK, TRAVEL))

    @property
    def ugv_zone(self) -> np.ndarray:
        """``[B, G]`` zone each coalition serves (``-1``: done)."""
        return np.take_along_axis(self.group_zone, self.ugv_group, axis=1)

    @property
    def uav_zone(self) -> np.ndarray:
        """``[B, A]`` zone of each UAV's group (``-1``: done)."""
        return np.take_along_axis(self.group_zone, self.uav_group, axis=1)

    @property
    def zones_clear(self) -> np.ndarray:
        """``[B]`` zones cleared so far."""
        exists = np.arange(self.zone_status.shape[1]) < self.zone_count[:, None]
        return (exists & (self.zone_status == CLEAR)).sum(axis=1)

    @property
    def all_done(self) -> np.ndarray:
        """``[B]``: every zone is clear or given up (the episode is over)."""
        return (self.zone_status >= CLEAR).all(axis=1)

    def waypoint_offset(self) -> tuple[np.ndarray, np.ndarray]:
        """Offset ``[B, G, 2]`` and distance ``[B, G]`` from each UGV to its waypoint."""
        offset = self.ugv_waypoint - self.world.state.ugv_pos
        return offset, norm(offset)

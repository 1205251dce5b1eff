"""Per-agent observation vectors and their layout.

Every relative quantity is encoded as a unit direction plus a *gap* (distance to contact)
divided by the sensing range and clipped to ``[0, 1]``: a far target gives its exact
direction and a gap of 1, never a huge number, so one policy works in a 50 m zone and
across a 2000 m world. Lists of entities (targets, obstacles, terrain, other vehicles) are
sorted nearest-first per agent; absent slots are zeros with a gap of 1.

:class:`ObservationLayout` names every slice, so code and docs can find "which columns are
the assigned target" without counting. :func:`vehicle_observation` assembles one group's
observations from a :class:`~meancrft_rl.world.World` in that layout, for every task.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from .config import PhysicsConfig
from .geometry import EPS, clip_to_unit_disk
from .simulator import World
from .state import FLYING

ABSENT_KEY = np.float32(1e30)
"""Sort key of absent entities: after every present one."""

ENTITY_FIELDS = ("dir_x", "dir_y", "gap", "present")
TARGET_FIELDS = ("dir_x", "dir_y", "gap", "reached", "present")
ASSIGNED_FIELDS = ("dir_x", "dir_y", "gap", "has_target")


@dataclass(frozen=True)
class Block:
    name: str
    start: int
    slots: int
    fields: tuple[str, ...]
    doc: str
    scale: Optional[float] = None
    """Metres per unit of the block's gaps and positions (``PhysicsConfig.sensing_range`` or
    ``clearance_range``); ``None``: the block holds no distances. A model records it with the layout."""

    @property
    def stop(self) -> int:
        return self.start + self.slots * len(self.fields)

    @property
    def slice(self) -> slice:
        return slice(self.start, self.stop)


@dataclass
class ObservationLayout:
    """Ordered blocks of one agent's observation vector."""

    blocks: list[Block] = field(default_factory=list)

    def add(self, name: str, slots: int, fields: tuple[str, ...], doc: str,
            scale: Optional[float] = None) -> "ObservationLayout":
        self.blocks.append(Block(name, self.dim, slots, fields, doc, scale))
        return self

    @property
    def dim(self) -> int:
        return self.blocks[-1].stop if self.blocks else 0

    def __getitem__(self, name: str) -> Block:
        for block in self.blocks:
            if block.name == name:
                return block
        raise KeyError(f"no observation block {name!r}; blocks are {[b.name for b in self.blocks]}")

    def slice(self, name: str) -> slice:
        return self[name].slice

    def split(self, observation: np.ndarray) -> dict[str, np.ndarray]:
        """Cut ``[..., dim]`` into ``{name: [..., slots, fields]}`` (the inverse of :func:`concat`)."""
        return {
            b.name: observation[..., b.slice].reshape(observation.shape[:-1] + (b.slots, len(b.fields)))
            for b in self.blocks
        }

    def markdown(self) -> str:
        rows = ["| block | columns | slots x fields | scale (m) | meaning |", "|---|---|---|---:|---|"]
        for b in self.blocks:
            scale = "-" if b.scale is None else f"{b.scale:g}"
            rows.append(f"| `{b.name}` | {b.start}:{b.stop} | {b.slots} x ({', '.join(b.fields)}) | {scale} | {b.doc} |")
        return "\n".join(rows)


def vehicle_layout(n_targets: int, n_obstacles: int, n_terrain: int, n_others: int, aerial: bool,
                   physics: PhysicsConfig = PhysicsConfig()) -> ObservationLayout:
    """The layout of a UGV's (``aerial=False``) or a UAV's observation; its blocks' scales are
    ``physics.sensing_range`` (own position, targets, the UGV to land on) and
    ``physics.clearance_range`` (obstacles, terrain, other vehicles)."""
    sensing, clearance = physics.sensing_range, physics.clearance_range
    layout = ObservationLayout()
    layout.add("self_position", 1, ("x", "y"), "own position relative to the zone centre, / sensing range, clipped to the unit disk", sensing)
    layout.add("self_velocity", 1, ("vx", "vy"), "own velocity of the last step / max speed, clipped to the unit disk (pushes add to it)")
    layout.add("assigned_target", 1, ASSIGNED_FIELDS, "the target assigned to this agent (zeros and has_target=0 when none)", sensing)
    layout.add("targets", n_targets, TARGET_FIELDS, "all targets of this agent's kind, unreached first, then nearest first", sensing)
    layout.add("obstacles", n_obstacles, ENTITY_FIELDS, "obstacles nearest first; gap = clearance to contact / clearance range", clearance)
    layout.add("terrain", n_terrain, ENTITY_FIELDS, "rough terrain patches nearest first (UAVs fly over them); gap / clearance range", clearance)
    layout.add("others", n_others, ENTITY_FIELDS, "other vehicles of the same kind nearest first (flying ones, for UAVs); gap / clearance range", clearance)
    if aerial:
        layout.add("nearest_ugv", 1, ENTITY_FIELDS, "nearest UGV with room to land on", sensing)
        layout.add("status", 1, ("returning", "battery", "flying"),
                   "1 when the task is over or the battery is critical; battery / capacity; 1 when airborne")
    return layout


def encode(offset: np.ndarray, dist: np.ndarray, present: np.ndarray, touch, sensing_range: float) -> tuple:
    """Unit direction (zero when absent) and gap / sensing range clipped to [0, 1] (1 when absent)."""
    scale = present / np.maximum(dist, EPS)
    gap = np.where(present, np.clip((dist - touch) * (1.0 / sensing_range), 0.0, 1.0), 1.0)
    return offset * scale[..., None], gap


def nearest_first(key: np.ndarray) -> np.ndarray:
    """``np.argsort(key, axis=-1, kind="stable")`` for non-negative ``key [..., M]``. For float32
    keys and rows of up to 256 it is about twice as fast: each key's bits (ordered like the floats)
    carry the entry's index in their low byte, and numpy's vectorised sort of those unique integers
    needs no stability."""
    M = key.shape[-1]
    if key.dtype != np.float32 or M > 256:
        return np.argsort(key, axis=-1, kind="stable")
    packed = (key.view(np.int32) & 0x7FFFFFFF).astype(np.int64)  # & clears the sign of a -0.0
    packed <<= 8
    packed |= np.arange(M)
    packed.sort(axis=-1)
    packed &= 0xFF
    return packed


class ObservationWriter:
    """One group's ``[B, n, layout.dim]`` float32 observations, filled block by block in place.

    Each ``write_*`` method writes one block of :attr:`layout` straight into its columns (no
    per-block arrays to concatenate afterwards); every block must be written once.
    """

    def __init__(self, layout: ObservationLayout, batch: int, n_agents: int):
        self.layout = layout
        self.out = np.empty((batch, n_agents, layout.dim), dtype=np.float32)

    def view(self, name: str) -> np.ndarray:
        """The columns of block ``name`` as a writable ``[B, n, slots, fields]`` view of :attr:`out`."""
        b = self.layout[name]
        return self.out[..., b.slice].reshape(self.out.shape[:2] + (b.slots, len(b.fields)), copy=False)

    def scale(self, name: str) -> float:
        """The metres per unit of block ``name``'s distances (:attr:`Block.scale`)."""
        scale = self.layout[name].scale
        if scale is None:
            raise ValueError(f"observation block {name!r} has no scale for its distances")
        return scale

    def write_vector(self, name: str, vector: np.ndarray, scale: Optional[float] = None) -> None:
        """``vector [B, n, 2] / scale`` (default: the block's) clipped to the unit disk (own position and velocity)."""
        self.view(name)[:, :, 0] = clip_to_unit_disk(vector * (1.0 / (self.scale(name) if scale is None else scale)))

    def write_goal(self, name: str, offset: np.ndarray, dist: np.ndarray, has: np.ndarray, touch) -> None:
        """(direction, gap, has) toward one goal per agent at ``offset [B, n, 2]``, ``dist [B, n]``
        (the assigned target, a travel waypoint, the UGV to land on)."""
        out = self.view(name)[:, :, 0]
        out[..., :2], out[..., 2] = encode(offset, dist, has, touch, self.scale(name))
        out[..., 3] = has

    def write_assigned(self, name: str, offset: np.ndarray, dist: np.ndarray, index: np.ndarray, touch) -> None:
        """The goal block of each agent's assigned target ``index [B, n]`` (``-1``: none) among
        ``offset [B, n, M, 2]``, ``dist [B, n, M]``."""
        has = index >= 0
        if dist.shape[-1] == 0:
            return self.write_goal(name, np.zeros(index.shape + (2,)), np.zeros(index.shape), has, touch)
        held = np.maximum(index, 0)[..., None]
        self.write_goal(name, np.take_along_axis(offset, held[..., None], axis=2)[:, :, 0],
                        np.take_along_axis(dist, held, axis=2)[..., 0], has, touch)

    def write_targets(self, name: str, offset: np.ndarray, dist: np.ndarray, valid: np.ndarray, reached: np.ndarray,
                      touch) -> None:
        """(direction, gap, reached, present) of targets ``[B, n, M]``, unreached first, then nearest
        first. ``valid`` and ``reached`` are ``[B, M]`` (every agent sees the same targets) or ``[B, n, M]``."""
        valid = np.broadcast_to(valid if valid.ndim == 3 else valid[:, None, :], dist.shape)
        reached = np.broadcast_to(reached if reached.ndim == 3 else reached[:, None, :], dist.shape) & valid
        # Reached targets sort after every unreached one: their key is pushed past the largest distance.
        behind = dist.max(initial=0.0) + np.float32(1.0)
        key = np.where(valid, np.where(reached, dist + behind, dist), ABSENT_KEY)
        self._write_sorted(name, key, offset, dist, valid, touch, reached, valid)

    def write_entities(self, name: str, offset: np.ndarray, dist: np.ndarray, present: np.ndarray, touch) -> None:
        """(direction, gap, present) of entities ``[B, n, M]`` nearest first; ``present`` broadcasts
        to ``[B, n, M]``."""
        present = np.broadcast_to(present, dist.shape)
        self._write_sorted(name, np.where(present, dist, ABSENT_KEY), offset, dist, present, touch, present)

    def write_others(self, name: str, offset: np.ndarray, dist: np.ndarray, active: np.ndarray, touch: float,
                     observed: Optional[np.ndarray] = None) -> None:
        """The other vehicles of the group nearest first, from the group's square ``offset``/``dist``;
        inactive ones (carried or lost UAVs), and those ``observed [B, n, n]`` leaves out, are absent."""
        n = dist.shape[1]
        # Each agent is absent from its own row, so after sorting it sits last and is cut off.
        present = active[:, None, :] & ~np.eye(n, dtype=bool)
        if observed is not None:
            present = present & observed
        self.write_entities(name, offset, dist, present, touch)

    def _write_sorted(self, name: str, key: np.ndarray, offset: np.ndarray, dist: np.ndarray, present: np.ndarray,
                      touch, *flags: np.ndarray) -> None:
        """Features of ``M`` entities written in increasing ``key [B, n, M]`` order: the first
        ``slots`` of them, the rest of the slots absent (a policy trained with ``slots`` entries
        sees the nearest ones of a larger world)."""
        block = self.view(name)
        B, n, slots, F = block.shape
        M = dist.shape[-1]
        kept = min(M, slots)
        block[:, :, kept:] = 0.0
        block[:, :, kept:, 2] = 1.0  # absent: gap 1
        if kept == 0:
            return
        # Pick the kept entities' inputs in order (one flat gather per contiguous [B, n, M] input),
        # then encode only those, straight into the block's columns.
        order = nearest_first(key)[..., :kept] if M > 1 else np.zeros((B, n, 1), np.intp)
        order += (np.arange(B * n) * M).reshape(B, n, 1)

        def pick(values: np.ndarray) -> np.ndarray:
            return np.take(np.broadcast_to(values, dist.shape).reshape(-1), order)

        kept_offset = np.moveaxis(np.stack([pick(offset[..., 0]), pick(offset[..., 1])]), 0, -1)  # component-first
        direction, gap = encode(kept_offset, pick(dist), pick(present), touch, self.scale(name))
        # One stacked copy into the block's interleaved columns beats a strided write per field.
        block[:, :, :kept] = np.stack([direction[..., 0], direction[..., 1], gap, *(pick(flag) for flag in flags)],
                                      axis=-1)


GROUP_TARGETS = {"ugv": "ground", "uav": "aerial"}
"""The kind of target each group reaches."""


def vehicle_observation(world: World, kind: str, layout: ObservationLayout, target_visible: np.ndarray,
                        goal: Optional[tuple] = None, goal_listed: Optional[np.ndarray] = None,
                        others_observed: Optional[np.ndarray] = None) -> np.ndarray:
    """``[B, n, layout.dim]`` observations of the vehicles of ``kind`` ("ugv" or "uav").

    ``goal`` (``(offset [B, n, 2], dist [B, n], has [B, n])``) replaces the assigned target;
    where ``goal_listed [B, n]`` is set, the goal also joins the agent's target list as an
    unreached target, so a waypoint looks like the assigned targets of training, which are
    always among the unreached targets listed. ``others_observed [B, n, n]`` leaves other
    vehicles out of an agent's ``others`` block (default: it sees them all). Distances are
    divided by the scales of ``layout``'s blocks (those of the model's training world), not by
    ``world.physics``'s own ranges."""
    s, p, rel = world.state, world.physics, world.relations
    target_kind = GROUP_TARGETS[kind]
    radius = getattr(p, f"{kind}_radius")
    touch_target = radius + p.target_radius
    to_targets = rel(kind, target_kind)
    active = np.ones(s.ugv_target.shape, bool) if kind == "ugv" else s.uav_status == FLYING
    writer = ObservationWriter(layout, *active.shape)
    writer.write_vector("self_position", getattr(s, f"{kind}_pos") - getattr(s, f"{kind}_anchor"))
    writer.write_vector("self_velocity", getattr(s, f"{kind}_vel"), getattr(p, f"{kind}_max_speed"))
    if goal is None:
        writer.write_assigned("assigned_target", *to_targets, getattr(s, f"{kind}_target"), touch_target)
    else:
        writer.write_goal("assigned_target", *goal, touch_target)
    offset, dist = to_targets
    visible, reached = target_visible, getattr(s, f"{target_kind}_reached")
    if goal_listed is not None:  # the goal as one more, unreached target in front of the others
        visible = np.broadcast_to(visible if visible.ndim == 3 else visible[:, None, :], dist.shape)
        reached = np.broadcast_to(reached[:, None, :], dist.shape)
        offset = np.concatenate([goal[0][:, :, None], offset], axis=2)
        dist = np.concatenate([goal[1][..., None], dist], axis=2)
        visible = np.concatenate([goal_listed[..., None], visible], axis=2)
        reached = np.concatenate([np.zeros_like(goal_listed)[..., None], reached], axis=2)
    writer.write_targets("targets", offset, dist, visible, reached, touch_target)
    writer.write_entities("obstacles", *rel(kind, "obstacle"), s.obstacle_valid[:, None, :], radius + p.obstacle_radius)
    writer.write_entities("terrain", *rel(kind, "terrain"), s.terrain_valid[:, None, :], radius + p.terrain_radius)
    writer.write_others("others", *rel(kind, kind), active, 2 * radius, others_observed)
    if kind == "uav":
        write_uav_status(world, writer)
    return writer.out


def write_uav_status(world: World, writer: ObservationWriter) -> None:
    """The UAV-only blocks: nearest UGV with room to land on, and (returning, battery, flying)."""
    s, p = world.state, world.physics
    land_index, land_dist = world.landing_ugv()
    has_ugv = np.isfinite(land_dist)
    offset = np.take_along_axis(world.relations("uav", "ugv")[0], land_index[..., None, None], axis=2)
    writer.write_goal("nearest_ugv", offset[:, :, 0], land_dist, has_ugv, p.landing_distance)
    status = writer.view("status")[:, :, 0]
    status[..., 0], status[..., 1], status[..., 2] = s.uav_returning, s.uav_battery / p.uav_battery, s.uav_status == FLYING

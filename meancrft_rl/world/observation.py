"""Per-agent observation vectors and their layout.

Every relative quantity is encoded as a unit direction plus a *gap* (distance to contact)
divided by the sensing range and clipped to ``[0, 1]``: a far target gives its exact
direction and a gap of 1, never a huge number, so one policy works in a 50 m zone and
across a 2000 m world. Lists of entities (targets, obstacles, terrain, other vehicles) are
sorted nearest-first per agent; absent slots are zeros with a gap of 1.

:class:`ObservationLayout` names every slice, so code and docs can find "which columns are
the assigned target" without counting.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .geometry import EPS, pairwise

ABSENT_KEY = 1e9
REACHED_KEY = 1e6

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

    def add(self, name: str, slots: int, fields: tuple[str, ...], doc: str) -> "ObservationLayout":
        self.blocks.append(Block(name, self.dim, slots, fields, doc))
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
        rows = ["| block | columns | slots x fields | meaning |", "|---|---|---|---|"]
        for b in self.blocks:
            rows.append(f"| `{b.name}` | {b.start}:{b.stop} | {b.slots} x ({', '.join(b.fields)}) | {b.doc} |")
        return "\n".join(rows)


def vehicle_layout(n_targets: int, n_obstacles: int, n_terrain: int, n_others: int, aerial: bool) -> ObservationLayout:
    """The layout of a UGV's (``aerial=False``) or a UAV's observation."""
    layout = ObservationLayout()
    layout.add("self_position", 1, ("x", "y"), "own position relative to the zone centre, / sensing range, clipped to the unit disk")
    layout.add("self_velocity", 1, ("vx", "vy"), "own velocity / max speed")
    layout.add("assigned_target", 1, ASSIGNED_FIELDS, "the target assigned to this agent (zeros and has_target=0 when none)")
    layout.add("targets", n_targets, TARGET_FIELDS, "all targets of this agent's kind, unreached first, then nearest first")
    layout.add("obstacles", n_obstacles, ENTITY_FIELDS, "obstacles nearest first; gap = clearance to contact")
    layout.add("terrain", n_terrain, ENTITY_FIELDS, "rough terrain patches nearest first (UAVs fly over them)")
    layout.add("others", n_others, ENTITY_FIELDS, "other vehicles of the same kind nearest first (flying ones, for UAVs)")
    if aerial:
        layout.add("nearest_ugv", 1, ENTITY_FIELDS, "nearest UGV with room to land on")
        layout.add("status", 1, ("returning", "battery", "flying"),
                   "1 when the task is over or the battery is critical; battery / capacity; 1 when airborne")
    return layout


def _direction_gap(offset: np.ndarray, dist: np.ndarray, touch, sensing_range: float) -> tuple[np.ndarray, np.ndarray]:
    direction = offset / np.maximum(dist, EPS)[..., None]
    gap = np.clip((dist - touch) / sensing_range, 0.0, 1.0)
    return direction, gap


def _nearest_first(features: np.ndarray, key: np.ndarray) -> np.ndarray:
    """Sort ``features [B, n, M, F]`` along M by ``key [B, n, M]``."""
    order = np.argsort(key, axis=-1, kind="stable")
    return np.take_along_axis(features, order[..., None], axis=2)


def entity_block(observer: np.ndarray, entity: np.ndarray, present: np.ndarray, touch, sensing_range: float) -> np.ndarray:
    """``[B, n, M, 4]`` (direction, gap, present), nearest first; ``present`` is ``[B, n, M]``."""
    offset, dist = pairwise(observer, entity)
    direction, gap = _direction_gap(offset, dist, touch, sensing_range)
    features = np.concatenate([direction * present[..., None], np.where(present, gap, 1.0)[..., None], present[..., None]], axis=-1)
    return _nearest_first(features, np.where(present, dist, ABSENT_KEY))


def target_block(observer: np.ndarray, targets: np.ndarray, valid: np.ndarray, reached: np.ndarray, touch, sensing_range: float) -> np.ndarray:
    """``[B, n, M, 5]`` (direction, gap, reached, present): unreached first, then nearest first."""
    offset, dist = pairwise(observer, targets)
    direction, gap = _direction_gap(offset, dist, touch, sensing_range)
    valid_b = np.broadcast_to(valid[:, None, :], dist.shape)
    reached_b = np.broadcast_to(reached[:, None, :], dist.shape) & valid_b
    features = np.concatenate([
        direction * valid_b[..., None], np.where(valid_b, gap, 1.0)[..., None], reached_b[..., None], valid_b[..., None]], axis=-1)
    key = dist + REACHED_KEY * reached_b + ABSENT_KEY * ~valid_b
    return _nearest_first(features, key)


def assigned_block(observer: np.ndarray, targets: np.ndarray, index: np.ndarray, touch, sensing_range: float) -> np.ndarray:
    """``[B, n, 1, 4]`` (direction, gap, has_target) of each agent's assigned target."""
    has = index >= 0
    if targets.shape[1] == 0:
        held = np.zeros_like(observer)
    else:
        held = np.take_along_axis(targets, np.maximum(index, 0)[..., None], axis=1)
    offset = held - observer
    dist = np.sqrt((offset**2).sum(-1))
    direction, gap = _direction_gap(offset, dist, touch, sensing_range)
    features = np.concatenate([direction * has[..., None], np.where(has, gap, 1.0)[..., None], has[..., None]], axis=-1)
    return features[:, :, None, :]


def others_block(pos: np.ndarray, active: np.ndarray, touch: float, sensing_range: float) -> np.ndarray:
    """``[B, n, n-1, 4]``: the other vehicles of the group, nearest first (absent when inactive)."""
    B, n = pos.shape[:2]
    others = np.array([[j for j in range(n) if j != i] for i in range(n)], dtype=np.int64).reshape(n, n - 1)
    offset, dist = pairwise(pos, pos)
    # Keep each agent's n-1 others: drop the diagonal.
    offset, dist = offset[:, np.arange(n)[:, None], others], dist[:, np.arange(n)[:, None], others]
    present = active[:, others]
    direction, gap = _direction_gap(offset, dist, touch, sensing_range)
    features = np.concatenate(
        [direction * present[..., None], np.where(present, gap, 1.0)[..., None], present[..., None]], axis=-1)
    return _nearest_first(features, np.where(present, dist, ABSENT_KEY))


def position_block(pos: np.ndarray, anchor: np.ndarray, sensing_range: float) -> np.ndarray:
    """``[B, n, 1, 2]``: position relative to the anchor, / sensing range, clipped to the unit disk."""
    rel = (pos - anchor) / sensing_range
    length = np.sqrt((rel**2).sum(-1, keepdims=True))
    return (rel / np.maximum(length, 1.0))[:, :, None, :]


def concat(blocks: list[np.ndarray]) -> np.ndarray:
    """Flatten ``[B, n, slots, fields]`` blocks into ``[B, n, dim]`` float32."""
    B, n = blocks[0].shape[:2]
    return np.concatenate([b.reshape(B, n, -1) for b in blocks], axis=-1).astype(np.float32)

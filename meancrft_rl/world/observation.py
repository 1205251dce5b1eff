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

from .geometry import EPS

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
    layout.add("self_velocity", 1, ("vx", "vy"), "own velocity of the last step / max speed, clipped to the unit disk (pushes add to it)")
    layout.add("assigned_target", 1, ASSIGNED_FIELDS, "the target assigned to this agent (zeros and has_target=0 when none)")
    layout.add("targets", n_targets, TARGET_FIELDS, "all targets of this agent's kind, unreached first, then nearest first")
    layout.add("obstacles", n_obstacles, ENTITY_FIELDS, "obstacles nearest first; gap = clearance to contact / clearance range")
    layout.add("terrain", n_terrain, ENTITY_FIELDS, "rough terrain patches nearest first (UAVs fly over them); gap / clearance range")
    layout.add("others", n_others, ENTITY_FIELDS, "other vehicles of the same kind nearest first (flying ones, for UAVs); gap / clearance range")
    if aerial:
        layout.add("nearest_ugv", 1, ENTITY_FIELDS, "nearest UGV with room to land on")
        layout.add("status", 1, ("returning", "battery", "flying"),
                   "1 when the task is over or the battery is critical; battery / capacity; 1 when airborne")
    return layout


def encode(offset: np.ndarray, dist: np.ndarray, present: np.ndarray, touch, sensing_range: float) -> tuple:
    """Unit direction (zero when absent) and gap / sensing range clipped to [0, 1] (1 when absent)."""
    scale = present / np.maximum(dist, EPS)
    gap = np.where(present, np.clip((dist - touch) * (1.0 / sensing_range), 0.0, 1.0), 1.0)
    return offset * scale[..., None], gap


def _features(offset: np.ndarray, dist: np.ndarray, present: np.ndarray, touch, sensing_range: float,
              *flags: np.ndarray) -> np.ndarray:
    """``[B, n, M, 3 + len(flags)]`` float32: direction, gap, then the flags (unsorted)."""
    out = np.empty(dist.shape + (3 + len(flags),), dtype=np.float32)
    direction, out[..., 2] = encode(offset, dist, present, touch, sensing_range)
    out[..., :2] = direction
    for i, flag in enumerate(flags):
        out[..., 3 + i] = flag
    return out


def _sorted(key: np.ndarray, features: np.ndarray) -> np.ndarray:
    """Reorder ``features [B, n, M, F]`` along M by increasing ``key [B, n, M]``.

    One row-gather on the flattened array: far cheaper than ``take_along_axis`` per field.
    """
    B, n, M, F = features.shape
    if M < 2:
        return features
    order = np.argsort(key, axis=-1, kind="stable").reshape(B * n, M)
    order += (np.arange(B * n) * M)[:, None]
    return features.reshape(B * n * M, F)[order.ravel()].reshape(B, n, M, F)


def entity_block(offset: np.ndarray, dist: np.ndarray, present: np.ndarray, touch, sensing_range: float) -> np.ndarray:
    """``[B, n, M, 4]`` (direction, gap, present) nearest first, from observer-to-entity ``offset [B, n, M, 2]``
    and ``dist [B, n, M]``; ``present`` broadcasts to ``[B, n, M]``."""
    present = np.broadcast_to(present, dist.shape)
    features = _features(offset, dist, present, touch, sensing_range, present)
    return _sorted(np.where(present, dist, ABSENT_KEY), features)


def target_block(offset: np.ndarray, dist: np.ndarray, valid: np.ndarray, reached: np.ndarray, touch,
                 sensing_range: float) -> np.ndarray:
    """``[B, n, M, 5]`` (direction, gap, reached, present): unreached first, then nearest first.

    ``valid`` is ``[B, M]`` (every agent sees the same targets) or ``[B, n, M]``."""
    valid = np.broadcast_to(valid if valid.ndim == 3 else valid[:, None, :], dist.shape)
    reached = np.broadcast_to(reached[:, None, :], dist.shape) & valid
    features = _features(offset, dist, valid, touch, sensing_range, reached, valid)
    return _sorted(dist + REACHED_KEY * reached + ABSENT_KEY * ~valid, features)


def assigned_block(offset: np.ndarray, dist: np.ndarray, index: np.ndarray, touch, sensing_range: float) -> np.ndarray:
    """``[B, n, 1, 4]`` (direction, gap, has_target) of each agent's assigned target ``index [B, n]``."""
    has = index >= 0
    if dist.shape[-1] == 0:
        return goal_block(np.zeros(index.shape + (2,)), np.zeros(index.shape), has, touch, sensing_range)
    held = np.maximum(index, 0)[..., None]
    return goal_block(np.take_along_axis(offset, held[..., None], axis=2)[:, :, 0],
                      np.take_along_axis(dist, held, axis=2)[..., 0], has, touch, sensing_range)


def goal_block(offset: np.ndarray, dist: np.ndarray, has: np.ndarray, touch, sensing_range: float) -> np.ndarray:
    """``[B, n, 1, 4]`` (direction, gap, has_target) toward a goal at ``offset [B, n, 2]``, ``dist [B, n]``."""
    direction, gap = encode(offset, dist, has, touch, sensing_range)
    return np.concatenate([direction, gap[..., None], has[..., None]], axis=-1)[:, :, None, :]


def fit(block: np.ndarray, slots: int, absent: np.ndarray) -> np.ndarray:
    """Keep the first ``slots`` entries of a sorted ``[B, n, M, F]`` block, padding with ``absent``
    (``[F]``) rows: a policy trained with ``slots`` entries sees the nearest ones of a larger world."""
    B, n, M, F = block.shape
    if M == slots:
        return block
    if M > slots:
        return block[:, :, :slots]
    pad = np.broadcast_to(absent.astype(block.dtype), (B, n, slots - M, F))
    return np.concatenate([block, pad], axis=2)


ABSENT_ENTITY = np.array([0.0, 0.0, 1.0, 0.0], dtype=np.float32)
ABSENT_TARGET = np.array([0.0, 0.0, 1.0, 0.0, 0.0], dtype=np.float32)


def others_block(offset: np.ndarray, dist: np.ndarray, active: np.ndarray, touch: float, sensing_range: float) -> np.ndarray:
    """``[B, n, n-1, 4]``: the other vehicles of the group nearest first, from the group's square
    ``offset``/``dist``; inactive ones (carried or lost UAVs) are absent."""
    n = dist.shape[1]
    # Each agent is absent from its own row, so after sorting it sits last and is cut off.
    present = active[:, None, :] & ~np.eye(n, dtype=bool)
    return entity_block(offset, dist, present, touch, sensing_range)[:, :, : n - 1]


def scaled_vector_block(vector: np.ndarray, scale: float) -> np.ndarray:
    """``[B, n, 1, 2]``: ``vector / scale`` clipped to the unit disk (own position and velocity)."""
    rel = vector * (1.0 / scale)
    length = np.sqrt((rel**2).sum(-1, keepdims=True))
    return (rel / np.maximum(length, 1.0))[:, :, None, :]


def concat(blocks: list[np.ndarray]) -> np.ndarray:
    """Flatten ``[B, n, slots, fields]`` blocks into ``[B, n, dim]`` float32."""
    B, n = blocks[0].shape[:2]
    out = np.empty((B, n, sum(b.shape[2] * b.shape[3] for b in blocks)), dtype=np.float32)
    start = 0
    for b in blocks:
        width = b.shape[2] * b.shape[3]
        out[..., start:start + width] = b.reshape(B, n, width)
        start += width
    return out

"""Random scenarios for the training arenas, drawn from a seeded ``numpy.random.Generator``.

Placement is rejection sampling vectorised over the batch (a Python loop runs over entity
slots and tries, never over environments). Minimum gaps guarantee that nothing starts in
contact, that every target can be touched without touching an obstacle, and that no vehicle
can touch two static discs at once (so push-out from obstacles is exact).
"""

from __future__ import annotations

import numpy as np

from .config import ScenarioConfig, count_range
from .geometry import norm, offsets
from .state import WorldState

PLACEMENT_TRIES = 40
START_GAP = 1.0
"""Extra clearance (metres) between entities at the start of an episode."""


def sample_counts(rng: np.random.Generator, batch: int, spec, name: str, low: int, high: int) -> np.ndarray:
    lo, hi = count_range(name, spec, low, high)
    return rng.integers(lo, hi + 1, size=batch)


def uniform_in_disk(rng: np.random.Generator, shape: tuple, radius: float | np.ndarray,
                    keep: np.ndarray | None = None) -> np.ndarray:
    """Points uniform in a disc of ``radius`` around the origin, shape ``shape + (2,)``; with
    ``keep`` (an index into the first axis) only those points, drawn from the same random
    numbers as the whole batch (the stream does not depend on ``keep``)."""
    u_radius, u_angle = rng.random(shape), rng.random(shape)
    if keep is not None:
        u_radius, u_angle = u_radius[keep], u_angle[keep]
    r = np.sqrt(u_radius) * np.asarray(radius)
    angle = u_angle * 2 * np.pi
    return np.stack([r * np.cos(angle), r * np.sin(angle)], axis=-1)


class Placer:
    """Places discs one slot at a time, each clear of everything already placed.

    Every try draws a candidate for the whole batch (so the random stream does not depend on
    which envs still need one) and tests only the envs still without a place, against all
    placed discs at once.
    """

    def __init__(self, rng: np.random.Generator, batch: int):
        self.rng = rng
        self.batch = batch
        self._pos = np.zeros((batch, 0, 2))  # placed discs [B, S, 2]
        self._valid = np.zeros((batch, 0), dtype=bool)
        self._radius = np.zeros(0)
        self._kinds: list[str] = []

    def _append(self, pos: np.ndarray, valid: np.ndarray, radius: float, kind: str) -> None:
        self._pos = np.concatenate([self._pos, pos[:, None]], axis=1)
        self._valid = np.concatenate([self._valid, valid[:, None]], axis=1)
        self._radius = np.append(self._radius, radius)
        self._kinds.append(kind)

    def add(self, pos: np.ndarray, radius: float, kind: str) -> None:
        """Register discs placed elsewhere (``pos [B, count, 2]``, all valid) as obstacles to later placements."""
        for slot in range(pos.shape[1]):
            self._append(pos[:, slot], np.ones(self.batch, dtype=bool), radius, kind)

    def place(self, count: int, radius: float, disk: float, kind: str, gap_to, centre=None,
              within: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Place ``count`` slots of discs of ``radius`` uniformly in a disc of radius ``disk``
        around ``centre`` (``[B, count, 2]``; default the origin), and within ``within`` of the
        origin when given.

        ``gap_to(kind)`` is the clearance required between this disc's edge and an already
        placed disc of ``kind`` (``None``: no constraint). Returns positions ``[B, count, 2]``
        and ``ok [B, count]`` (False where no try succeeded; the last try is kept).
        """
        pos = np.zeros((self.batch, count, 2))
        ok = np.zeros((self.batch, count), dtype=bool)
        for slot in range(count):
            gaps = [gap_to(k) for k in self._kinds]
            constrained = np.array([g is not None for g in gaps], dtype=bool)
            need = (radius + self._radius + np.array([g or 0.0 for g in gaps]))[constrained]
            others, others_valid = self._pos[:, constrained], self._valid[:, constrained]
            for _ in range(PLACEMENT_TRIES):
                todo = np.flatnonzero(~ok[:, slot])
                if todo.size == 0:
                    break
                candidate = uniform_in_disk(self.rng, (self.batch,), disk, keep=todo)
                if centre is not None:
                    candidate = candidate + centre[todo, slot]
                fits = np.ones(todo.size, dtype=bool) if within is None else norm(candidate) <= within
                if need.size:
                    clear = norm(offsets(candidate[:, None], others[todo])[:, 0]) >= need
                    fits &= (clear | ~others_valid[todo]).all(axis=1)
                pos[todo, slot] = candidate
                ok[todo, slot] = fits
            self._append(pos[:, slot], ok[:, slot], radius, kind)
        return pos, ok

    def mark_invalid(self, valid: np.ndarray, first_slot: int) -> None:
        """Tell the placer which of the last placed slots are not really there (masked out)."""
        self._valid[:, first_slot:first_slot + valid.shape[1]] &= valid


def generate(config: ScenarioConfig, rng: np.random.Generator, batch: int, start_radius: float | None = None,
             ugv_start: np.ndarray | None = None, aerial_reach: float | None = None) -> WorldState:
    """Draw ``batch`` fresh training-arena episodes.

    The arena is the zone: a disc of ``config.zone_radius`` around the origin. UGVs start
    within ``start_radius`` of the centre (default: anywhere in the zone), or at ``ugv_start``
    (``[batch, n_ugvs, 2]``, e.g. the first positions of recorded demos), with their UAVs
    carried, shared out round-robin within capacity. With ``aerial_reach``, aerial target ``j``
    lies within that gap (edge to edge) of the start of UAV ``j mod n_uavs``: every UAV starts
    with a target the mission would launch it to (see ``World.launch_reach``).
    """
    phys = config.physics
    B, G, A = batch, config.n_ugvs, config.n_uavs
    R = config.zone_radius
    vehicle = max(phys.ugv_radius, phys.uav_radius)
    start_disk = R - phys.ugv_radius if start_radius is None else min(start_radius, R - phys.ugv_radius)
    placer = Placer(rng, B)
    slots = 0

    def gap_vehicle(kind):  # UGV starts: clear of each other
        return START_GAP if kind == "ugv" else None

    # With UAVs aboard, a UGV's footprint includes the take-off pads around it.
    footprint = phys.ugv_radius if A == 0 else phys.launch_pad_radius + phys.uav_radius
    if ugv_start is None:
        ugv_pos, _ = placer.place(G, footprint, start_disk, "ugv", gap_vehicle)
    else:
        ugv_pos = np.array(ugv_start, dtype=np.float64)
        if ugv_pos.shape != (B, G, 2):
            raise ValueError(f"ugv_start must have shape {(B, G, 2)}, got {ugv_pos.shape}")
        placer.add(ugv_pos, footprint, "ugv")
    slots += G

    def gap_target(kind):
        return {"ugv": START_GAP, "ground": 0.0, "aerial": 0.0}.get(kind)

    def place_targets(kind, spec, max_count):
        nonlocal slots
        counts = sample_counts(rng, B, spec, f"n_{kind}_targets", 0, max_count)
        inside = R - phys.target_radius
        if kind == "aerial" and aerial_reach is not None and A and max_count:
            launch_points = ugv_pos[:, np.arange(max_count) % A % G]  # UAV j rides UGV j mod G
            reach = min(aerial_reach + phys.uav_radius + phys.target_radius, 2 * R)
            pos, _ = placer.place(max_count, phys.target_radius, reach, kind, gap_target, centre=launch_points, within=inside)
            pos *= np.minimum(1.0, inside / np.maximum(np.linalg.norm(pos, axis=-1, keepdims=True), 1e-9))  # a failed slot's last try
        else:
            pos, _ = placer.place(max_count, phys.target_radius, inside, kind, gap_target)
        valid = np.arange(max_count) < counts[:, None]
        placer.mark_invalid(valid, slots)
        slots += max_count
        return pos, valid

    ground_pos, ground_valid = place_targets("ground", config.n_ground_targets, config.max_ground_targets)
    aerial_pos, aerial_valid = place_targets("aerial", config.n_aerial_targets, config.max_aerial_targets)

    def gap_static(kind):
        # Room for a vehicle between a static disc and anything else; static discs are far
        # enough apart that no vehicle touches two at once.
        return {"ugv": START_GAP, "ground": 2 * vehicle, "aerial": 2 * vehicle}.get(kind, 2 * vehicle + START_GAP)

    def place_static(kind, spec, max_count, radius, name):
        nonlocal slots
        counts = sample_counts(rng, B, spec, name, 0, max_count)
        pos, ok = placer.place(max_count, radius, R - radius - 2 * vehicle, kind, gap_static)
        valid = ok & (np.arange(max_count) < counts[:, None])
        placer.mark_invalid(valid, slots)
        slots += max_count
        return pos, valid

    obstacle_pos, obstacle_valid = place_static("obstacle", config.n_obstacles, config.max_obstacles, phys.obstacle_radius, "n_obstacles")
    terrain_pos, terrain_valid = place_static("terrain", config.n_terrain, config.max_terrain, phys.terrain_radius, "n_terrain")

    return fresh_state(A, phys.uav_battery, ugv_pos, (ground_pos, ground_valid), (aerial_pos, aerial_valid),
                       (obstacle_pos, obstacle_valid), (terrain_pos, terrain_valid))


def fresh_state(n_uavs: int, battery: float, ugv_pos: np.ndarray, ground, aerial, obstacles, terrain) -> WorldState:
    """A new episode's state from placed entities (``(positions, valid)`` pairs): UAVs carried
    round-robin with a full battery, every target in team 0."""
    B, G = ugv_pos.shape[:2]
    state = WorldState.empty(B, G, n_uavs, ground[0].shape[1], aerial[0].shape[1], obstacles[0].shape[1],
                             terrain[0].shape[1], battery=battery)
    state.ugv_pos = ugv_pos
    state.uav_pos = np.take_along_axis(ugv_pos, state.uav_carrier[..., None], axis=1)
    state.ground_pos, state.ground_valid = ground
    state.aerial_pos, state.aerial_valid = aerial
    state.obstacle_pos, state.obstacle_valid = obstacles
    state.terrain_pos, state.terrain_valid = terrain
    return state

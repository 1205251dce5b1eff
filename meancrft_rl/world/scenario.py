"""Random scenarios for the training arenas, drawn from a seeded ``numpy.random.Generator``.

Placement is rejection sampling vectorised over the batch (a Python loop runs over entity
slots and tries, never over environments). Minimum gaps guarantee that nothing starts in
contact, that every target can be touched without touching an obstacle, and that no vehicle
can touch two static discs at once (so push-out from obstacles is exact). Episodes where a
UGV start or a target found no place are drawn again, all of them at once, and configurations
too crowded to draw reliably are refused; obstacles and terrain that find no place are left out.
"""

from __future__ import annotations

import numpy as np

from .config import PhysicsConfig, ScenarioConfig, count_range
from .geometry import EPS, norm, offsets, pairwise
from .state import WorldState

PLACEMENT_TRIES = 40
RETRY_TRIES = 400
"""Tries per target when redrawing episodes that failed: they are crowded, and few."""
START_GAP = 1.0
"""Extra clearance (metres) between entities at the start of an episode."""
ROUTE_GAP = 0.5
"""Clearance (metres) between a UGV driving its route and an obstacle or terrain patch beside it."""
ROUTE_SPACING = 0.5
"""Largest gap (metres) between the points of a straight UGV route that obstacles keep clear of."""
MAX_REDRAWS = 30
"""Rounds of redrawing the episodes where a UGV start or a target found no place; a configuration
with failures left after them is too crowded to draw reliably and is refused."""
MAX_FILL = 0.45
"""Largest share of a training zone that the targets and the UGVs' footprints (with their gaps) may
cover: rejection sampling places them reliably up to about this share (it jams near 0.55)."""
SPREAD_STEPS = 100
"""Rounds of pushing apart in :func:`spread_apart`; a few dozen are enough down to :data:`ROOM_MARGIN`."""
ROOM_MARGIN = 1.1
"""Start discs must be this much wider than the densest arrangement of the UGVs: nearer to it,
even pushing them apart (:func:`spread_apart`) rarely finds room."""
MIN_SPREAD = (0.0, 0.0, 0.5, 0.5774, 0.7071, 0.8507, 1.0, 1.0, 1.1524, 1.3066, 1.4065, 1.4619, 1.5148, 1.6180,
              1.6642, 1.7607, 1.8077)
"""``MIN_SPREAD[n]``: radius of the smallest disc that holds ``n <= 16`` points at least 1 apart (the
best known packings of ``n`` equal circles in a circle, packomania.com, radius ratio ``2 * MIN_SPREAD + 1``)."""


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
              within: float | None = None, keep_off: tuple[np.ndarray, float] | None = None,
              tries: int = PLACEMENT_TRIES) -> tuple[np.ndarray, np.ndarray]:
        """Place ``count`` slots of discs of ``radius`` uniformly in a disc of radius ``disk``
        around ``centre`` (``[B, count, 2]``; default the origin), within ``within`` of the
        origin when given, and with their centres at least ``distance`` from every point of
        ``keep_off = (points [B, P, 2], distance)`` when given, in at most ``tries`` tries per slot.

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
            for _ in range(tries):
                todo = np.flatnonzero(~ok[:, slot])
                if todo.size == 0:
                    break
                candidate = uniform_in_disk(self.rng, (self.batch,), disk, keep=todo)
                if centre is not None:
                    candidate = candidate + centre[todo, slot]
                fits = np.ones(todo.size, dtype=bool) if within is None else norm(candidate) <= within
                if keep_off is not None:
                    fits &= norm(offsets(candidate[:, None], keep_off[0][todo])[:, 0]).min(axis=1) >= keep_off[1]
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


def ugv_footprint(physics: PhysicsConfig, n_uavs: int) -> float:
    """Radius a UGV keeps clear at the start: with UAVs aboard, its take-off pads and the UAVs on them."""
    return physics.ugv_radius if n_uavs == 0 else physics.launch_pad_radius + physics.uav_radius


def check_room(physics: PhysicsConfig, n_ugvs: int, n_uavs: int, disk: float, where: str, advice: str) -> None:
    """Refuse UGV starts that cannot be placed reliably: ``n_ugvs`` footprints (:func:`ugv_footprint`)
    ``START_GAP`` apart with their centres within ``disk`` of ``where``."""
    footprint = ugv_footprint(physics, n_uavs)
    need = ROOM_MARGIN * MIN_SPREAD[n_ugvs] * (2 * footprint + START_GAP)
    if disk < need:
        pads = " with the take-off pads of their UAVs" if n_uavs else ""
        raise ValueError(f"{n_ugvs} UGVs{pads} (radius {footprint:g} m, {START_GAP:g} m apart) do not fit with their "
                         f"centres within {disk:g} m of {where}: that needs at least {need:.2f} m; {advice}")


def spread_apart(rng: np.random.Generator, batch: int, count: int, radius: float, disk: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """``count`` discs of ``radius`` with centres in a disc of radius ``disk`` (``[batch, count, 2]``),
    ``START_GAP`` apart where ``ok [batch]``: drawn uniformly, then pushed apart until clear.

    Rejection sampling jams far below the density a start disc can hold; pushing every overlapping
    pair apart by half its overlap (aiming a little beyond, so the pushes do not creep) and back
    into the disc finds room in all but a few episodes down to :data:`ROOM_MARGIN`.
    """
    pos = uniform_in_disk(rng, (batch, count), disk)
    need = 2 * radius + START_GAP
    others = ~np.eye(count, dtype=bool)
    todo = np.arange(batch)
    for _ in range(SPREAD_STEPS):
        offset, dist = pairwise(pos[todo], pos[todo])  # offset[b, i, j] points from i to j
        crowded = ~(dist >= need).all(axis=(1, 2), where=others)
        todo, offset, dist = todo[crowded], offset[crowded], dist[crowded]
        if todo.size == 0:
            break
        overlap = np.where(others, np.maximum(1.03 * need - dist, 0.0), 0.0)  # 3% beyond: no creeping
        moved = pos[todo] - (offset / np.maximum(dist, EPS)[..., None] * (0.5 * overlap)[..., None]).sum(axis=2)
        pos[todo] = moved * np.minimum(1.0, disk / np.maximum(norm(moved), EPS))[..., None]
    return pos, (pairwise(pos, pos)[1] >= need).all(axis=(1, 2), where=others)


def place_ugvs(placer: Placer, count: int, footprint: float, disk: float, retry: bool) -> tuple[np.ndarray, np.ndarray]:
    """UGV starts, the first discs of ``placer``: positions ``[B, count, 2]`` and ``ok [B]``.

    A first draw is rejection sampling; redraws (``retry``), of episodes where something failed,
    spread the UGVs apart instead, which also fits them where sampling jammed.
    """
    if not retry:
        pos, ok = placer.place(count, footprint, disk, "ugv", lambda kind: START_GAP if kind == "ugv" else None)
        return pos, ok.all(axis=1)
    pos, ok = spread_apart(placer.rng, placer.batch, count, footprint, disk)
    placer.add(pos, footprint, "ugv")
    return pos, ok


def check_fill(config: ScenarioConfig, start_disk: float) -> None:
    """Refuse a training zone whose targets and UGV footprints (with their gaps) cover more than
    :data:`MAX_FILL` of it. UGVs starting within ``start_disk`` of the centre count by the share
    of that disc the zone covers: in an arena beyond the zone, some start outside it."""
    phys, G, R = config.physics, config.n_ugvs, config.zone_radius
    n_targets = config.max_ground_targets + config.max_aerial_targets
    in_zone = G * min(1.0, (R / start_disk) ** 2)
    fill = (n_targets * phys.target_radius**2 + in_zone * (ugv_footprint(phys, config.n_uavs) + START_GAP)**2) / R**2
    if fill > MAX_FILL:
        raise ValueError(f"the zone is too crowded: {n_targets} targets and {G} UGVs with their gaps would cover "
                         f"{fill:.0%} of it, more than the {MAX_FILL:.0%} that can be placed reliably; use fewer targets "
                         f"or UGVs, a larger zone_radius (now {R:g} m) or an arena_radius beyond the zone")


def draw_placed(draw, rng: np.random.Generator, batch: int, advice: dict[str, str]) -> WorldState:
    """``batch`` episodes of ``draw(rng, rows, retry) -> (state, failed)``, drawn again where a required
    placement failed. ``failed`` maps what was placed (a key of ``advice``: what to change when it
    keeps failing) to ``[len(rows)]`` bool; the failed episodes (``rows``: their indices) are redrawn
    together (``retry``), round after round, at most :data:`MAX_REDRAWS` rounds.

    The first round uses ``rng`` as a single draw would; redraws use a generator spawned from it
    (spawning draws nothing), so the episodes placed at the first try, and everything drawn from
    ``rng`` afterwards, do not depend on how many redraws were needed.
    """
    state, failed = draw(rng, np.arange(batch), False)
    rows, redraw_rng = np.flatnonzero(np.any(list(failed.values()), axis=0)), rng.spawn(1)[0]
    for _ in range(MAX_REDRAWS):
        if rows.size == 0:
            break
        fresh, failed = draw(redraw_rng, rows, True)
        state.replace_rows(np.isin(np.arange(batch), rows), fresh)
        rows = rows[np.any(list(failed.values()), axis=0)]
    if rows.size:
        what = [name for name, f in failed.items() if f.any()]
        raise ValueError(f"the configuration is too crowded: after {MAX_REDRAWS} redraws, {rows.size} of {batch} "
                         f"episodes still found no place for their {' and '.join(what)}; "
                         + "; ".join(dict.fromkeys(advice[name] for name in what)))
    return state


def generate(config: ScenarioConfig, rng: np.random.Generator, batch: int, start_radius: float | None = None,
             ugv_route: np.ndarray | None = None, aerial_reach: float | None = None,
             ugv_end: np.ndarray | None = None) -> WorldState:
    """Draw ``batch`` fresh training-arena episodes.

    The arena is a disc of ``config.arena`` around the origin (the zone's ``zone_radius`` unless
    ``arena_radius`` gives it more room): targets lie in the zone, obstacles and terrain in the
    arena. UGVs start within ``start_radius`` of the centre (default: anywhere in the arena), with
    their UAVs carried, shared out round-robin within capacity. The UGVs' routes, where the UAV
    task drives them: ``ugv_route`` (``[batch, T, n_ugvs, 2]``, e.g. recorded demos; the UGVs
    start at its first points) or ``ugv_end`` (``[batch, n_ugvs, 2]``: straight from the start to
    it). Obstacles and terrain keep clear of a route (:data:`ROUTE_GAP`): a UGV driven along it
    into an obstacle would be pinned there, and its UAVs made to land beside the obstacle.

    With ``aerial_reach``, aerial target ``j`` lies within that gap (edge to edge) of the start
    of UAV ``j mod n_uavs``: every UAV starts with a target the mission would launch it to (see
    ``World.launch_reach``). Given also a route and more aerial targets than UAVs (some UAVs fly
    again), target ``j`` lies within that gap of the end of that UGV's route instead: the world
    assigns targets in its own order, and a target in reach of the start alone may be out of
    reach once the UGV has moved on, so that no policy completes the episode; from the end, where
    the UGV waits, every target is in reach.

    Episodes where a UGV start or a target found no place are drawn again (:func:`draw_placed`);
    UGVs or targets too many for the start disc or the zone are refused with a ``ValueError``.
    """
    phys, G = config.physics, config.n_ugvs
    start_disk = config.arena - phys.ugv_radius
    if start_radius is not None:
        start_disk = min(start_radius, start_disk)
    wider = "a larger zone_radius" + ("" if start_radius is None else f" (UGVs start within {start_radius:g} m of the centre)")
    if ugv_route is not None and ugv_end is not None:
        raise ValueError("give the UGVs' ugv_route or their ugv_end, not both")
    if ugv_route is not None:
        ugv_route = np.array(ugv_route, dtype=np.float64)
        if ugv_route.ndim != 4 or ugv_route.shape[0] != batch or ugv_route.shape[2:] != (G, 2):
            raise ValueError(f"ugv_route must have shape ({batch}, steps, {G}, 2), got {ugv_route.shape}")
        ugv_end = ugv_route[:, -1]  # where the UGVs wait
    else:
        check_room(phys, G, config.n_uavs, start_disk, "the zone's centre", f"use fewer UGVs or {wider}")
        if ugv_end is not None:
            ugv_end = np.array(ugv_end, dtype=np.float64)
            if ugv_end.shape != (batch, G, 2):
                raise ValueError(f"ugv_end must have shape {(batch, G, 2)}, got {ugv_end.shape}")
    check_fill(config, start_disk)
    # An aerial target keeps START_GAP off the footprint of the UGV its UAV rides, whatever the reach.
    shortest = ugv_footprint(phys, config.n_uavs) + START_GAP - phys.uav_radius
    if aerial_reach is not None and config.max_aerial_targets and aerial_reach < shortest:
        raise ValueError(f"target_reach={aerial_reach:g} m leaves no room for aerial targets: they start at least "
                         f"{shortest:g} m (edge to edge) from their UAV, clear of its UGV's take-off pads")
    reach = "" if aerial_reach is None else f" or a longer target_reach (now {aerial_reach:g} m)"
    advice = {
        "UGV starts": f"use fewer UGVs (n_ugvs={G}) or {wider}",
        "ground targets": f"use fewer ground targets (at most {config.max_ground_targets} now) or a larger zone_radius",
        "aerial targets": f"use fewer aerial targets (at most {config.max_aerial_targets} now) or a larger zone_radius"
                          + reach,
    }

    def draw(gen, rows, retry):
        route = None if ugv_route is None else ugv_route[rows]
        end = None if ugv_end is None else ugv_end[rows]
        return _draw_arena(config, gen, len(rows), retry, start_disk, route, aerial_reach, end)

    return draw_placed(draw, rng, batch, advice)


def _draw_arena(config: ScenarioConfig, rng: np.random.Generator, batch: int, retry: bool, start_disk: float,
                ugv_route: np.ndarray | None, aerial_reach: float | None,
                ugv_end: np.ndarray | None) -> tuple[WorldState, dict[str, np.ndarray]]:
    """One round of :func:`generate`: the episodes and, per required kind, where a placement failed."""
    phys = config.physics
    B, G, A = batch, config.n_ugvs, config.n_uavs
    R = config.zone_radius
    vehicle = max(phys.ugv_radius, phys.uav_radius)
    placer = Placer(rng, B)
    tries = RETRY_TRIES if retry else PLACEMENT_TRIES
    slots = 0

    footprint = ugv_footprint(phys, A)
    if ugv_route is None:
        ugv_pos, ugv_ok = place_ugvs(placer, G, footprint, start_disk, retry)
    else:  # given routes (demos) are kept as they are
        ugv_pos, ugv_ok = ugv_route[:, 0], np.ones(B, dtype=bool)
        placer.add(ugv_pos, footprint, "ugv")
    slots += G
    route = route_points(ugv_pos, ugv_end, ugv_route)

    def gap_target(kind):
        return {"ugv": START_GAP, "ground": 0.0, "aerial": 0.0}.get(kind)

    def place_targets(kind, spec, max_count):
        nonlocal slots
        counts = sample_counts(rng, B, spec, f"n_{kind}_targets", 0, max_count)
        inside = R - phys.target_radius
        if kind == "aerial" and aerial_reach is not None and A and max_count:
            carrier = np.arange(max_count) % A % G  # UAV j rides UGV j mod G
            # With more targets than UAVs the world's assignment decides which sortie serves
            # which target: each must lie in reach of where its UGV waits at the end.
            launch_points = (ugv_end if ugv_end is not None and max_count > A else ugv_pos)[:, carrier]
            reach = min(aerial_reach + phys.uav_radius + phys.target_radius, 2 * R)
            pos, ok = placer.place(max_count, phys.target_radius, reach, kind, gap_target, centre=launch_points,
                                   within=inside, tries=tries)
            # A masked-out slot that found no place keeps its last try: pull it into the zone too.
            pos *= np.minimum(1.0, inside / np.maximum(np.linalg.norm(pos, axis=-1, keepdims=True), 1e-9))
        else:
            pos, ok = placer.place(max_count, phys.target_radius, inside, kind, gap_target, tries=tries)
        valid = np.arange(max_count) < counts[:, None]
        placer.mark_invalid(valid, slots)
        slots += max_count
        return pos, valid, (valid & ~ok).any(axis=1)

    ground_pos, ground_valid, ground_failed = place_targets("ground", config.n_ground_targets,
                                                            config.max_ground_targets)
    aerial_pos, aerial_valid, aerial_failed = place_targets("aerial", config.n_aerial_targets,
                                                            config.max_aerial_targets)

    def gap_static(kind):
        # Room for a vehicle between a static disc and anything else; static discs are far
        # enough apart that no vehicle touches two at once.
        return {"ugv": START_GAP, "ground": 2 * vehicle, "aerial": 2 * vehicle}.get(kind, 2 * vehicle + START_GAP)

    def place_static(kind, spec, max_count, radius, name):
        # Obstacles and terrain that find no place are left out of the episode (masked out).
        nonlocal slots
        counts = sample_counts(rng, B, spec, name, 0, max_count)
        keep_off = None if route is None else (route, radius + phys.ugv_radius + ROUTE_GAP)
        pos, ok = placer.place(max_count, radius, config.arena - radius - 2 * vehicle, kind, gap_static,
                               keep_off=keep_off)
        valid = ok & (np.arange(max_count) < counts[:, None])
        placer.mark_invalid(valid, slots)
        slots += max_count
        return pos, valid

    obstacle_pos, obstacle_valid = place_static("obstacle", config.n_obstacles, config.max_obstacles, phys.obstacle_radius, "n_obstacles")
    terrain_pos, terrain_valid = place_static("terrain", config.n_terrain, config.max_terrain, phys.terrain_radius, "n_terrain")

    state = fresh_state(A, phys.uav_battery, ugv_pos, (ground_pos, ground_valid), (aerial_pos, aerial_valid),
                        (obstacle_pos, obstacle_valid), (terrain_pos, terrain_valid))
    return state, {"UGV starts": ~ugv_ok, "ground targets": ground_failed, "aerial targets": aerial_failed}


def route_points(ugv_pos: np.ndarray, ugv_end: np.ndarray | None, ugv_route: np.ndarray | None) -> np.ndarray | None:
    """``[B, P, 2]`` points along every UGV's route, at most :data:`ROUTE_SPACING` apart on a
    straight one (``ugv_pos`` to ``ugv_end``); a given ``ugv_route``'s own points (a recorded
    UGV moves at most its top speed per step); ``None`` without a route."""
    if ugv_route is not None:
        return ugv_route.reshape(ugv_route.shape[0], -1, 2)
    if ugv_end is None:
        return None
    steps = max(1, int(np.ceil(norm(ugv_end - ugv_pos).max(initial=0.0) / ROUTE_SPACING)))
    fraction = np.linspace(0.0, 1.0, steps + 1)[None, :, None, None]
    points = ugv_pos[:, None] + fraction * (ugv_end - ugv_pos)[:, None]
    return points.reshape(points.shape[0], -1, 2)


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

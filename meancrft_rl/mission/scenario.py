"""Random mission worlds (SPEC section 4, ``MissionEnv``): a large square with clusters of
targets, obstacles and rough terrain around each cluster, and every vehicle starting at a depot.

The paper draws positions "following a uniform random distribution" in a 2000 m square but
its zone-radius experiment only changes anything when several targets share a zone, so by
default (``target_placement="clustered"``) the targets are uniform within clusters whose
centres are uniform in the world (the paper's "target clusters"). ``target_placement="uniform"``
is the paper's literal reading: every target is a cluster of its own, so the targets are
spread uniformly over the world. Obstacles and rough terrain are placed per cluster (the
paper's "1-6 obstacles per zone"), hence per target with ``"uniform"``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..validation import check_choice, check_number
from ..world.config import PhysicsConfig, CountSpec, count_range, MAX_TARGETS, MAX_UAVS, MAX_UGVS
from ..world.scenario import (PLACEMENT_TRIES, RETRY_TRIES, START_GAP, Placer, check_room, draw_placed, fresh_state,
                              place_ugvs, sample_counts, ugv_footprint)
from ..world.state import WorldState

MAX_CLUSTERS = 20
TARGET_PLACEMENTS = ("clustered", "uniform")
"""The values of :attr:`MissionScenarioConfig.target_placement`."""


@dataclass(frozen=True)
class MissionScenarioConfig:
    """What a mission episode contains (metres). Counts are ``int`` or inclusive ``(min, max)``."""

    world_size: float = 300.0
    """Side of the square world, centred on the origin (paper: 2000)."""
    n_ugvs: int = 2
    n_uavs: int = 8
    n_targets: CountSpec = 10
    aerial_fraction: float = 0.5
    """Share of the targets that are aerial (rounded per episode); the rest are ground targets."""
    target_placement: str = "clustered"
    """``"clustered"``: the targets are shared out among ``n_clusters`` clusters. ``"uniform"``
    (the paper's placement): every target is a cluster of its own, its centre uniform in the
    world (keeping the clusters' wall margin), so the targets are spread uniformly over the
    world and ``obstacles_per_cluster`` and ``terrain_per_cluster`` count per target."""
    n_clusters: CountSpec = (2, 3)
    """Number of target clusters (``"clustered"`` only; ignored with ``target_placement="uniform"``,
    where there are as many clusters as targets)."""
    cluster_radius: float = 30.0
    """Targets lie uniformly within this distance of their cluster's centre."""
    obstacles_per_cluster: CountSpec = (1, 6)
    """Obstacles around each cluster (each target with ``target_placement="uniform"``)."""
    terrain_per_cluster: CountSpec = (0, 2)
    """Rough-terrain discs around each cluster (each target with ``target_placement="uniform"``)."""
    depot_radius: float = 10.0
    """Vehicles start within this distance of the world's centre."""
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)

    def validate(self) -> "MissionScenarioConfig":
        # Types first: comparing None, a string or a range below would raise an unrelated TypeError.
        if not isinstance(self.physics, PhysicsConfig):
            raise ValueError(f"physics must be a PhysicsConfig, got {self.physics!r}")
        self.physics.validate()
        check_choice("target_placement", self.target_placement, TARGET_PLACEMENTS)
        for name in ("world_size", "cluster_radius", "depot_radius"):
            check_number(name, getattr(self, name), positive=True)
        check_number("aerial_fraction", self.aerial_fraction)
        for name in ("n_ugvs", "n_uavs"):  # the fleet: fixed sizes, never a range
            check_number(name, getattr(self, name), integer=True)
        count_range("n_ugvs", self.n_ugvs, 1, MAX_UGVS)
        count_range("n_uavs", self.n_uavs, 0, MAX_UAVS)
        count_range("n_targets", self.n_targets, 1, MAX_TARGETS)
        count_range("n_clusters", self.n_clusters, 1, MAX_CLUSTERS)
        count_range("obstacles_per_cluster", self.obstacles_per_cluster, 0, 10)
        count_range("terrain_per_cluster", self.terrain_per_cluster, 0, 10)
        if not 0.0 <= self.aerial_fraction <= 1.0:
            raise ValueError(f"aerial_fraction must lie in [0, 1], got {self.aerial_fraction!r}")
        capacity = self.n_ugvs * self.physics.ugv_capacity
        if self.n_uavs > capacity:
            raise ValueError(f"n_uavs={self.n_uavs} is more than the UGVs can carry: {self.n_ugvs} UGVs x capacity "
                             f"{self.physics.ugv_capacity} = {capacity}")
        check_room(self.physics, self.n_ugvs, self.n_uavs, self.depot_radius, "the world's centre",
                   "use fewer UGVs or a larger depot_radius")
        if self.world_size < 2 * (self.cluster_margin + self.depot_radius):
            raise ValueError(f"world_size={self.world_size} is too small for clusters of radius {self.cluster_radius}: "
                             f"it must be at least {2 * (self.cluster_margin + self.depot_radius)}")
        return self

    @property
    def half_size(self) -> float:
        return 0.5 * self.world_size

    @property
    def cluster_margin(self) -> float:
        """Cluster centres keep this far from the walls: obstacles around a cluster leave room to pass."""
        p = self.physics
        return self.cluster_radius + max(p.obstacle_radius, p.terrain_radius) + 4 * max(p.ugv_radius, p.uav_radius)

    @property
    def max_ground_targets(self) -> int:
        hi = count_range("n_targets", self.n_targets, 1, MAX_TARGETS)[1]
        return hi - round(hi * self.aerial_fraction)

    @property
    def max_aerial_targets(self) -> int:
        hi = count_range("n_targets", self.n_targets, 1, MAX_TARGETS)[1]
        return round(hi * self.aerial_fraction)


def generate_mission(config: MissionScenarioConfig, rng: np.random.Generator, batch: int) -> WorldState:
    """Draw ``batch`` fresh mission episodes (UAVs carried round-robin, every target in team 0).

    Episodes where a UGV start or a target found no place are drawn again (``draw_placed``);
    :meth:`MissionScenarioConfig.validate` refuses UGVs that cannot fit in the depot at all.
    """
    if config.target_placement == "uniform":
        targets = "use fewer targets or a larger cluster_radius"
    else:
        targets = "use fewer targets, more clusters (n_clusters) or a larger cluster_radius"
    advice = {"UGV starts": f"use fewer UGVs (n_ugvs={config.n_ugvs}) or a larger depot_radius",
              "ground targets": targets, "aerial targets": targets}
    return draw_placed(lambda gen, rows, retry: _draw_mission(config, gen, len(rows), retry), rng, batch, advice)


def _draw_mission(config: MissionScenarioConfig, rng: np.random.Generator, batch: int, retry: bool
                  ) -> tuple[WorldState, dict[str, np.ndarray]]:
    """One round of :func:`generate_mission`: the episodes and, per required kind, where a placement failed."""
    phys = config.physics
    B, G, A = batch, config.n_ugvs, config.n_uavs
    vehicle = max(phys.ugv_radius, phys.uav_radius)
    placer = Placer(rng, B)

    ugv_pos, ugv_ok = place_ugvs(placer, G, ugv_footprint(phys, A), config.depot_radius, retry)

    uniform = config.target_placement == "uniform"
    if uniform:  # one cluster per target: ground targets first, then aerial ones
        n_targets = sample_counts(rng, B, config.n_targets, "n_targets", 1, MAX_TARGETS)
        n_clusters = n_targets
        max_clusters = count_range("n_targets", config.n_targets, 1, MAX_TARGETS)[1]
    else:
        n_clusters = sample_counts(rng, B, config.n_clusters, "n_clusters", 1, MAX_CLUSTERS)
        max_clusters = count_range("n_clusters", config.n_clusters, 1, MAX_CLUSTERS)[1]
    reach = config.half_size - config.cluster_margin
    centres = rng.uniform(-reach, reach, size=(B, max_clusters, 2))
    cluster_valid = np.arange(max_clusters) < n_clusters[:, None]

    if not uniform:
        n_targets = sample_counts(rng, B, config.n_targets, "n_targets", 1, MAX_TARGETS)
    n_aerial = np.round(n_targets * config.aerial_fraction).astype(int)
    slots = 0

    def gap_target(kind):
        return {"ugv": START_GAP, "ground": 0.0, "aerial": 0.0}.get(kind)

    def place_targets(kind, counts, max_count, first_cluster):
        nonlocal slots
        if uniform:  # target i of this kind in cluster first_cluster + i (clusters past the last hold no target)
            cluster = np.minimum(first_cluster[:, None] + np.arange(max_count), max_clusters - 1)
        else:
            cluster = (rng.random((B, max_count)) * n_clusters[:, None]).astype(int)
        around = np.take_along_axis(centres, cluster[..., None], axis=1)
        pos, ok = placer.place(max_count, phys.target_radius, config.cluster_radius, kind, gap_target, centre=around,
                               tries=RETRY_TRIES if retry else PLACEMENT_TRIES)
        valid = np.arange(max_count) < counts[:, None]
        placer.mark_invalid(valid, slots)
        slots += max_count
        return pos, valid, (valid & ~ok).any(axis=1)

    slots = G
    n_ground = n_targets - n_aerial
    ground_pos, ground_valid, ground_failed = place_targets("ground", n_ground, config.max_ground_targets,
                                                            np.zeros(B, dtype=int))
    aerial_pos, aerial_valid, aerial_failed = place_targets("aerial", n_aerial, config.max_aerial_targets, n_ground)

    def gap_static(kind):
        return {"ugv": START_GAP, "ground": 2 * vehicle, "aerial": 2 * vehicle}.get(kind, 2 * vehicle + START_GAP)

    def place_static(kind, spec, name, radius):
        # Obstacles and terrain that find no place are left out of the episode (masked out).
        nonlocal slots
        lo, hi = count_range(name, spec, 0, 10)
        per_cluster = rng.integers(lo, hi + 1, size=(B, max_clusters))
        slot_cluster = np.repeat(np.arange(max_clusters), hi)
        around = centres[:, slot_cluster]
        count = max_clusters * hi
        pos, ok = placer.place(count, radius, config.cluster_radius + radius, kind, gap_static, centre=around)
        rank = np.tile(np.arange(hi), max_clusters)
        valid = ok & cluster_valid[:, slot_cluster] & (rank < per_cluster[:, slot_cluster])
        placer.mark_invalid(valid, slots)
        slots += count
        return pos, valid

    obstacle_pos, obstacle_valid = place_static("obstacle", config.obstacles_per_cluster, "obstacles_per_cluster",
                                                phys.obstacle_radius)
    terrain_pos, terrain_valid = place_static("terrain", config.terrain_per_cluster, "terrain_per_cluster",
                                              phys.terrain_radius)

    state = fresh_state(A, phys.uav_battery, ugv_pos, (ground_pos, ground_valid), (aerial_pos, aerial_valid),
                        (obstacle_pos, obstacle_valid), (terrain_pos, terrain_valid))
    return state, {"UGV starts": ~ugv_ok, "ground targets": ground_failed, "aerial targets": aerial_failed}

"""Physical constants, scenario sizes and reward coefficients of the world.

Everything here is a plain frozen dataclass so that a Hydra config (or a test) can
build it from keywords; `validate()` turns a bad value into a `ValueError` that names
the field, before any array is allocated (`PhysicsConfig` and `RewardConfig` run it when
built) with the checks of :mod:`meancrft_rl.validation`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Optional, Tuple, Union

from ..validation import check_bool, check_choice, check_number

CountSpec = Union[int, Tuple[int, int]]
"""A count fixed for every episode (``3``) or sampled per episode from an inclusive range (``(1, 6)``)."""


def count_range(name: str, value: CountSpec, low: int, high: int) -> Tuple[int, int]:
    """Normalise a :data:`CountSpec` to an inclusive ``(lo, hi)`` and check it lies in ``[low, high]``."""
    if isinstance(value, (list, tuple)):
        if len(value) != 2:
            raise ValueError(f"{name} must be an int or a (min, max) pair, got {value!r}")
        lo, hi = value
    else:
        lo = hi = value
    if not all(isinstance(v, int) and not isinstance(v, bool) for v in (lo, hi)):
        raise ValueError(f"{name} must hold integers, got {value!r}")
    if lo > hi:
        raise ValueError(f"{name}: min {lo} is larger than max {hi}")
    if lo < low or hi > high:
        raise ValueError(f"{name} must lie in [{low}, {high}], got {value!r}")
    return int(lo), int(hi)


def _check_positive(obj) -> None:
    """Every field declared ``float`` of the dataclass ``obj`` must be a positive finite number."""
    for f in fields(obj):
        if f.type in (float, "float"):
            check_number(f"{type(obj).__name__}.{f.name}", getattr(obj, f.name), positive=True)


@dataclass(frozen=True)
class PhysicsConfig:
    """Sizes, speeds and rules shared by every scenario (metres, seconds)."""

    dt: float = 1.0
    ugv_max_speed: float = 1.0
    uav_max_speed: float = 1.0
    ugv_radius: float = 1.0
    uav_radius: float = 1.0
    target_radius: float = 2.0
    obstacle_radius: float = 3.0
    terrain_radius: float = 3.0
    uav_battery: float = 50.0
    """Flight range in metres; flying costs ``uav_max_speed * dt`` per step, moving or not."""
    battery_margin: float = 5.0
    """A UAV returns once its battery is below the distance to its landing UGV plus this margin."""
    return_around_obstacles: bool = False
    """Measure that distance around the obstacles in the way (each grown by the UAV's radius,
    ``geometry.path_around_discs``) instead of straight: a UAV whose way home is blocked turns back sooner."""
    landing_distance: float = 2.0
    """A returning UAV this close to a UGV with free capacity lands on it."""
    approach_distance: float = 50.0
    """A UGV pauses while a returning UAV that will land on it is this close (default: the flight range)."""
    ugv_capacity: int = 4
    """How many UAVs one UGV can carry."""
    sensing_range: float = 20.0
    """Distances to targets and landing UGVs in observations are divided by this and clipped to 1."""
    clearance_range: float = 5.0
    """Clearances to obstacles, rough terrain and other vehicles are divided by this and clipped to 1:
    a finer scale where a metre decides between a near miss and a collision."""

    @property
    def launch_pad_radius(self) -> float:
        """UAVs ride on pads spaced around their UGV, far enough apart that neighbours do not touch."""
        return max(self.landing_distance, 1.05 * self.uav_radius / math.sin(math.pi / max(self.ugv_capacity, 2)))

    def __post_init__(self):
        self.validate()  # dt=0 alone would give NaN observations after one step

    def validate(self) -> "PhysicsConfig":
        _check_positive(self)
        check_number("PhysicsConfig.ugv_capacity", self.ugv_capacity, integer=True, minimum=1)
        check_bool("PhysicsConfig.return_around_obstacles", self.return_around_obstacles)
        if self.battery_margin + self.landing_distance >= self.uav_battery:
            raise ValueError(f"PhysicsConfig.battery_margin={self.battery_margin!r} leaves no flight: it plus "
                             f"landing_distance={self.landing_distance!r} must stay below uav_battery={self.uav_battery!r}")
        return self


UAV_TARGET_TERMS = ("assigned", "closest")
"""The forms of the UAVs' r4 (:attr:`RewardConfig.uav_target_term`)."""


@dataclass(frozen=True)
class RewardConfig:
    """Coefficients of the paper's reward terms r1-r7 (paper section 4) and of optional shaping.

    ``distance_coef`` is the paper's T1, ``vehicle_danger_coef`` T2 and ``obstacle_danger_coef``
    T3; ``vehicle_danger_width`` and ``obstacle_danger_width`` are sigma_V and sigma_O (delta_V and
    delta_O are the touching distances, sums of radii). ``progress_coef`` is potential-based
    shaping (reward per metre gained toward the assigned target); it is not in the paper and
    is 0 in :meth:`paper`. ``progress_around_obstacles`` measures that gain along the way around
    the obstacles (for UGVs also rough terrain) grown by ``obstacle_danger_width``, instead of
    straight, so that going around an obstacle in the way pays as progress.

    ``uav_target_term`` picks the form of r4: ``"assigned"`` (minus ``distance_coef`` times the
    UAV's distance to its own assigned target) or ``"closest"`` (the paper's: minus
    ``distance_coef`` times the sum over the open aerial targets of the distance to their
    closest UAV, like the UGVs' r1); both are zero for a UAV that has reached its target. See
    :func:`meancrft_rl.world.rewards.closest_target_term` for which targets and UAVs count.
    """

    distance_coef: float = 0.05
    vehicle_danger_coef: float = 1.0
    vehicle_danger_width: float = 2.0
    obstacle_danger_coef: float = 1.0
    obstacle_danger_width: float = 2.0
    collision_penalty: float = 5.0
    """Added to the maximum danger penalty on a real collision (distance below the touching distance)."""
    unreached_penalty: float = 0.1
    """r7's constant r_T, paid every step while a UAV's target is not reached."""
    lost_penalty: float = 20.0
    """Paid once when a UAV's battery empties in the air (the paper leaves this implicit)."""
    progress_coef: float = 1.0
    progress_around_obstacles: bool = False
    uav_target_term: str = "assigned"
    """The form of r4: ``"assigned"`` (distance to the UAV's own target) or ``"closest"`` (the paper's)."""

    @classmethod
    def paper(cls, **changes) -> "RewardConfig":
        """Only the paper's terms, with ``changes`` (field values) on top: no progress shaping, no
        lost-UAV penalty, no extra collision penalty (a real collision pays the maximum danger
        penalty ``coef * sigma`` and nothing more) and the paper's r4 (``"closest"``)."""
        values = dict(progress_coef=0.0, lost_penalty=0.0, collision_penalty=0.0, uav_target_term="closest")
        return cls(**{**values, **changes})

    def __post_init__(self):
        self.validate()

    def validate(self) -> "RewardConfig":
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(f.default, bool):  # a switch
                if not isinstance(value, bool):
                    raise ValueError(f"RewardConfig.{f.name} must be True or False, got {value!r}")
            elif isinstance(f.default, str):  # a choice: only uav_target_term
                check_choice(f"RewardConfig.{f.name}", value, UAV_TARGET_TERMS)
            else:
                check_number(f"RewardConfig.{f.name}", value, minimum=0)
        for name in ("vehicle_danger_width", "obstacle_danger_width"):
            check_number(f"RewardConfig.{name}", getattr(self, name), positive=True)
        return self


MAX_UGVS = 16
MAX_UAVS = 16
MAX_TARGETS = 20
MAX_OBSTACLES = 6
MAX_TERRAIN = 6


@dataclass(frozen=True)
class ScenarioConfig:
    """What one episode contains and where it is placed.

    The training arenas are one zone: a disc of radius ``zone_radius`` in which vehicles,
    targets and obstacles are placed, inside a square of side ``2 * zone_radius`` whose
    walls stop the vehicles. ``arena_radius`` (at least ``zone_radius``) gives the arena room
    beyond the zone: the targets stay in the zone, the vehicles start and the obstacles and
    terrain lie in the arena's disc, the walls bound its square (a 10 m zone cannot hold 3 m
    obstacles with room to pass them; a 12 m arena can). Counts are :data:`CountSpec` values.
    """

    n_ugvs: int = 2
    n_uavs: int = 0
    n_ground_targets: CountSpec = 2
    n_aerial_targets: CountSpec = 0
    n_obstacles: CountSpec = 3
    n_terrain: CountSpec = 1
    zone_radius: float = 25.0
    arena_radius: Optional[float] = None
    """The arena's radius (metres); ``None``: the zone's."""
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)

    @property
    def arena(self) -> float:
        """The radius of the disc vehicles start in and obstacles lie in (and half the walls' side)."""
        return self.zone_radius if self.arena_radius is None else self.arena_radius

    def validate(self) -> "ScenarioConfig":
        if not isinstance(self.physics, PhysicsConfig):
            raise ValueError(f"physics must be a PhysicsConfig, got {self.physics!r}")
        self.physics.validate()
        for name in ("n_ugvs", "n_uavs"):  # the sizes of the agent groups: fixed, never a range
            check_number(name, getattr(self, name), integer=True)
        count_range("n_ugvs", self.n_ugvs, 1, MAX_UGVS)
        count_range("n_uavs", self.n_uavs, 0, MAX_UAVS)
        count_range("n_ground_targets", self.n_ground_targets, 0, MAX_TARGETS)
        count_range("n_aerial_targets", self.n_aerial_targets, 0, MAX_TARGETS)
        count_range("n_obstacles", self.n_obstacles, 0, MAX_OBSTACLES)
        count_range("n_terrain", self.n_terrain, 0, MAX_TERRAIN)
        check_number("zone_radius", self.zone_radius, positive=True)
        if self.arena_radius is not None:
            check_number("arena_radius", self.arena_radius, minimum=self.zone_radius)
        capacity = self.n_ugvs * self.physics.ugv_capacity
        if self.n_uavs > capacity:
            raise ValueError(
                f"n_uavs={self.n_uavs} is more than the UGVs can carry: "
                f"{self.n_ugvs} UGVs x capacity {self.physics.ugv_capacity} = {capacity}"
            )
        if self.arena < 4 * self.physics.obstacle_radius:
            raise ValueError(
                f"zone_radius={self.zone_radius} is too small to hold obstacles of radius "
                f"{self.physics.obstacle_radius}: it must be at least {4 * self.physics.obstacle_radius}, "
                f"or give the arena room beyond the zone with arena_radius >= {4 * self.physics.obstacle_radius}"
            )
        return self

    @property
    def max_ground_targets(self) -> int:
        return count_range("n_ground_targets", self.n_ground_targets, 0, MAX_TARGETS)[1]

    @property
    def max_aerial_targets(self) -> int:
        return count_range("n_aerial_targets", self.n_aerial_targets, 0, MAX_TARGETS)[1]

    @property
    def max_obstacles(self) -> int:
        return count_range("n_obstacles", self.n_obstacles, 0, MAX_OBSTACLES)[1]

    @property
    def max_terrain(self) -> int:
        return count_range("n_terrain", self.n_terrain, 0, MAX_TERRAIN)[1]

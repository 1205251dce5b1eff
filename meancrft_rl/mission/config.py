"""Configuration of a mission: the world it runs in, the coalitions, and the method that
orchestrates them (MEANCRFT or a baseline). Plain frozen dataclasses, built by Hydra or by hand."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Optional

from ..validation import check_bool, check_choice, check_number, check_optional
from .scenario import MissionScenarioConfig

ZONINGS = ("cover", "meanshift", "exact", "per_target", "none")
NEXT_ZONE = ("order", "nearest")


@dataclass(frozen=True)
class MethodConfig:
    """How targets are grouped and served; the low-level controllers are chosen separately.

    ``zoning``: ``cover``/``meanshift``/``exact`` zone the targets with
    :func:`~meancrft_rl.zoning.assign_zones` (MEANCRFT); ``per_target`` makes every target its
    own zone (Simplified IADRL: target to target); ``none`` is one zone holding every target,
    worked from where the vehicles stand (CRFT without zones: no travel, UAVs launched
    straight at their targets).
    """

    name: str = "meancrft"
    zoning: str = "cover"
    zone_order: str = "tour"
    """Service order of the zones (:data:`meancrft_rl.zoning.ORDERS`): ``tour`` from the depot, or
    ``density``/``found`` (the paper's densest first)."""
    next_zone: str = "order"
    """``order``: the service order is cut into one stretch of zones per coalition group (the
    cuts that make the longest job shortest), each group serves its stretch from its nearer
    end, then takes another group's last open zone where it gets there before its owner;
    ``nearest``: a free group always takes the nearest open zone (IADRL's nearest target first)."""
    n_ugvs: Optional[int] = None
    """Use only this many of the fleet's UGVs (IADRL: 1); ``None``: all."""
    n_uavs: Optional[int] = None
    coalitions_per_zone: Optional[int] = None
    """When set, overrides the mission's ``K`` (``meancrft_k1``: every coalition serves its own zone)."""
    carry_to_reach: bool = True
    """A UGV carries a UAV toward its target until the round trip fits the battery, and the UAV
    takes off only then; ``False`` launches UAVs at once wherever they are (CRFT w/o zones)."""
    launch_reach: Optional[float] = None
    """Largest gap (metres) to its target from which a carried UAV takes off; ``None``: the
    battery's round trip (:attr:`World.launch_reach`, 19.5 m by default); the MEANCRFT methods use
    :data:`MEANCRFT_LAUNCH_REACH`."""
    arrival_distance: float = 5.0
    """A travelling UGV this close to its zone's staging point has arrived and deploys its UAVs
    (IADRL: the launch distance from an aerial target)."""
    stall_takeover: bool = False
    """A coalition group whose UGVs have stalled (moved less than 2 m in 100 steps while heading
    somewhere) hands its zone to a group done with its own, or with none puts the zone back at
    the end of its stretch, and goes on to its next zone (:mod:`meancrft_rl.mission.orchestrator`)."""

    def validate(self) -> "MethodConfig":
        from ..zoning import ORDERS

        check_choice("zoning", self.zoning, ZONINGS)
        check_choice("next_zone", self.next_zone, NEXT_ZONE)
        check_choice("zone_order", self.zone_order, ORDERS)
        check_optional("launch_reach", self.launch_reach, positive=True)
        check_bool("carry_to_reach", self.carry_to_reach)
        check_bool("stall_takeover", self.stall_takeover)
        check_number("arrival_distance", self.arrival_distance, positive=True)
        for name in ("n_ugvs", "n_uavs", "coalitions_per_zone"):
            check_optional(name, getattr(self, name), integer=True, minimum=0 if name == "n_uavs" else 1)
        return self


MEANCRFT_LAUNCH_REACH = 12.0
"""Metres from its target at which a MEANCRFT UAV takes off: closer than the battery's 19.5 m round
trip, so a learned UAV policy has battery to spare (``docs/results.md``)."""

_MEANCRFT = MethodConfig("meancrft", zoning="cover", launch_reach=MEANCRFT_LAUNCH_REACH)

METHODS = {
    "meancrft": _MEANCRFT,
    "meancrft_meanshift": replace(_MEANCRFT, name="meancrft_meanshift", zoning="meanshift", zone_order="found"),
    "meancrft_k1": replace(_MEANCRFT, name="meancrft_k1", coalitions_per_zone=1),
    "iadrl": MethodConfig("iadrl", zoning="per_target", next_zone="nearest", n_ugvs=1, n_uavs=1, arrival_distance=15.0),
    "no_zones": MethodConfig("no_zones", zoning="none", carry_to_reach=False),
}
"""The named methods of the paper's comparison (``docs/results.md``)."""


def with_meancrft_overrides(m: MethodConfig, **changes) -> MethodConfig:
    """``m`` with the ``changes`` that are not ``None`` when it is a MEANCRFT method (its name
    starts with ``meancrft``); the baselines unchanged. How ``mission.launch_reach`` and
    ``mission.stall_takeover`` reach the methods."""
    changes = {k: v for k, v in changes.items() if v is not None}
    return replace(m, **changes) if changes and m.name.startswith("meancrft") else m


def method(name_or_config) -> MethodConfig:
    """A :class:`MethodConfig` from a name of :data:`METHODS` or a config (validated)."""
    if isinstance(name_or_config, MethodConfig):
        return name_or_config.validate()
    if name_or_config not in METHODS:
        raise ValueError(f"unknown method {name_or_config!r}; choose one of {sorted(METHODS)}")
    return METHODS[name_or_config]


@dataclass(frozen=True)
class MissionConfig:
    """A mission: the world, the zone radius, ``K`` coalitions per zone and the step limit."""

    scenario: MissionScenarioConfig = field(default_factory=MissionScenarioConfig)
    zone_radius: float = 25.0
    coalitions_per_zone: Optional[int] = None
    """``K``: how many coalitions (a UGV and its UAVs) serve a zone together; the fleet splits
    into groups of ``K`` that work different zones at once. ``None``: all of them."""
    max_steps: int = 1500

    def validate(self) -> "MissionConfig":
        self.scenario.validate()
        check_number("zone_radius", self.zone_radius, positive=True)
        if self.coalitions_per_zone is not None:
            check_number("coalitions_per_zone (K)", self.coalitions_per_zone, integer=True, minimum=1)
        check_number("max_steps", self.max_steps, integer=True, positive=True)
        return self

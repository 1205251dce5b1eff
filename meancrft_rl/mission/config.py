"""Configuration of a mission: the world it runs in, the coalitions, and the method that
orchestrates them (the paper's MEANCRFT, the improved ``meancrft_plus``, or a baseline). Plain
frozen dataclasses, built by Hydra or by hand."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Optional

from ..validation import check_bool, check_choice, check_number, check_optional
from .scenario import MissionScenarioConfig

ZONINGS = ("meanshift", "cover", "exact", "per_target", "single")
NEXT_ZONE = ("queue", "split", "nearest")


@dataclass(frozen=True)
class MethodConfig:
    """How targets are grouped into zones and served; the low-level controllers are chosen
    separately. The defaults are the paper's MEANCRFT (section 3); :data:`SWITCHES` names the
    fields that :data:`METHODS` ``["meancrft_plus"]`` changes.

    ``zoning``: ``meanshift`` (the paper's Algorithms 1 and 2), ``cover`` or ``exact`` zone the
    targets with :func:`~meancrft_rl.zoning.assign_zones`; ``per_target`` makes every target its
    own zone (Simplified IADRL: target to target); ``single`` is one zone holding every target,
    centred on their centroid (CRFT without zones: no zoning heuristic).
    """

    name: str = "meancrft"
    zoning: str = "meanshift"
    zone_order: str = "density"
    """Service order of the zones (:data:`meancrft_rl.zoning.ORDERS`): ``density`` (the paper's
    densest first), ``found`` (the order mean-shift found them) or ``tour`` (a short tour from the depot)."""
    next_zone: str = "queue"
    """``queue``: a free coalition group takes the first open zone of the service order (the
    paper's step 3); ``split``: the service order is cut into one stretch of zones per group (the
    cuts that make the longest job shortest), each group serves its stretch from its nearer end,
    then takes another group's last open zone where it gets there before its owner;
    ``nearest``: a free group takes the nearest open zone (IADRL's nearest target first).
    With one group (K = all) ``queue`` and ``split`` differ only in direction."""
    n_ugvs: Optional[int] = None
    """Use only this many of the fleet's UGVs (IADRL: 1); ``None``: all."""
    n_uavs: Optional[int] = None
    coalitions_per_zone: Optional[int] = None
    """When set, overrides the mission's ``K`` (coalitions per zone)."""
    carry_to_reach: bool = False
    """``False`` (the paper): a coalition deploys its UAVs when it arrives at the zone; ``True``:
    a UGV carries a UAV toward its target until the round trip fits the battery (``launch_reach``),
    and the UAV takes off only then."""
    launch_reach: Optional[float] = None
    """With ``carry_to_reach``, the largest gap (metres) to its target from which a carried UAV
    takes off; ``None``: the battery's round trip (:attr:`World.launch_reach`, 19.5 m by default)."""
    arrival_distance: float = 5.0
    """A travelling UGV this close to its zone's staging point has arrived and deploys its UAVs
    (IADRL: the launch distance from an aerial target)."""
    stall_takeover: bool = False
    """A coalition group whose UGVs have stalled (moved less than 2 m in 100 steps while heading
    somewhere) hands its zone to a group done with its own, or with none puts the zone back at
    the end of its queue, and goes on to its next zone (:mod:`meancrft_rl.mission.orchestrator`)."""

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


@dataclass(frozen=True)
class Switch:
    """One improvement of ``meancrft_plus`` over the paper's ``meancrft``: the fields it sets."""

    name: str
    changes: dict
    meaning: str


MEANCRFT_LAUNCH_REACH = 12.0
"""Metres from its target at which a ``meancrft_plus`` UAV takes off: closer than the battery's
19.5 m round trip, so a learned UAV policy has battery to spare (``docs/mission.md``)."""

SWITCHES = (
    Switch("zoning", {"zoning": "cover"}, "near-minimum circle cover instead of mean-shift zones: fewer zones to visit"),
    Switch("zone_order", {"zone_order": "tour"}, "zones in the order of a short tour from the depot instead of densest first"),
    Switch("split", {"next_zone": "split"},
           "with K < all, each coalition group serves its own stretch of the tour (route first, split second)"),
    Switch("carry_to_reach", {"carry_to_reach": True, "launch_reach": MEANCRFT_LAUNCH_REACH},
           "a UGV carries each UAV to 12 m of its target before take-off instead of deploying at the zone"),
    Switch("stall_takeover", {"stall_takeover": True},
           "a coalition group whose UGVs stalled hands its zone on and goes to its next one"),
)
"""The mission-level switches from ``meancrft`` to ``meancrft_plus``, in the order the ablation
turns them on (``docs/paper.md``). The world (``target_placement``), the controllers
(``recovering``) and the training (rewards, hyperparameters) have switches of their own there."""

_PAPER = MethodConfig()


def with_switches(names, base: MethodConfig = _PAPER) -> MethodConfig:
    """``base`` with the named :data:`SWITCHES` turned on, named ``meancrft+<switch>+...``."""
    by_name = {s.name: s for s in SWITCHES}
    changes, label = {}, base.name
    for name in names:
        if name not in by_name:
            raise ValueError(f"unknown switch {name!r} of meancrft_plus; choose from {[s.name for s in SWITCHES]}")
        changes.update(by_name[name].changes)
        label += f"+{name}"
    return replace(base, name=label, **changes)


METHODS = {
    "meancrft": _PAPER,
    "meancrft_plus": replace(with_switches([s.name for s in SWITCHES]), name="meancrft_plus"),
    "iadrl": MethodConfig("iadrl", zoning="per_target", next_zone="nearest", n_ugvs=1, n_uavs=1, carry_to_reach=True,
                          arrival_distance=15.0),
    "no_zones": MethodConfig("no_zones", zoning="single"),
}
"""The named methods: the paper's MEANCRFT, the improved system, and the paper's two baselines
(``docs/mission.md``). ``meancrft+<switch>+...`` names MEANCRFT with some :data:`SWITCHES` on."""


def method(name_or_config) -> MethodConfig:
    """A :class:`MethodConfig` from a name of :data:`METHODS`, a ``meancrft+<switch>+...`` name,
    or a config (validated)."""
    if isinstance(name_or_config, MethodConfig):
        return name_or_config.validate()
    if isinstance(name_or_config, str) and name_or_config.startswith("meancrft+"):
        return with_switches(name_or_config.split("+")[1:]).validate()
    if name_or_config not in METHODS:
        raise ValueError(f"unknown method {name_or_config!r}; choose one of {sorted(METHODS)} "
                         f"or meancrft+<switch>+... with switches {[s.name for s in SWITCHES]}")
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
    stall_limit: Optional[int] = 1000
    """An episode in which for this many steps no target was reached and no UGV moved 2 m ends
    there (truncated, incomplete, as at ``max_steps``): its coalitions are stuck or its UAVs fly
    sorties that cannot reach their targets. ``None``: episodes run to ``max_steps``."""

    def validate(self) -> "MissionConfig":
        self.scenario.validate()
        check_number("zone_radius", self.zone_radius, positive=True)
        if self.coalitions_per_zone is not None:
            check_number("coalitions_per_zone (K)", self.coalitions_per_zone, integer=True, minimum=1)
        check_number("max_steps", self.max_steps, integer=True, positive=True)
        check_optional("stall_limit", self.stall_limit, integer=True, minimum=1)
        return self

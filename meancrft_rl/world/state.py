"""The batched state of the world: plain numpy arrays with a leading batch dimension ``B``.

Entity counts may vary per episode, so every entity array has a fixed maximum size and a
validity mask. Arrays are named ``<entity>_<quantity>``; shapes are documented per field.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

# UAV status codes (``WorldState.uav_status``).
CARRIED = 0
FLYING = 1
LOST = 2

NO_ASSIGNMENT = -1
NO_TEAM = -1

COLLISION_KINDS = ("ugv_ugv", "ugv_obstacle", "ugv_terrain", "uav_uav", "uav_obstacle")
"""Kinds of collision event counted per episode (vehicle-vehicle within one kind only)."""


@dataclass
class WorldState:
    """Every array of the simulation (``B`` envs, ``G`` UGVs, ``A`` UAVs, ``Tg``/``Ta`` targets,
    ``O`` obstacles, ``K`` terrain patches)."""

    ugv_pos: np.ndarray  # [B, G, 2] metres
    ugv_vel: np.ndarray  # [B, G, 2] metres per second
    ugv_paused: np.ndarray  # [B, G] bool: waiting for a UAV to land
    ugv_anchor: np.ndarray  # [B, G, 2] reference point of the own-position observation (zone centre)
    uav_pos: np.ndarray  # [B, A, 2]
    uav_vel: np.ndarray  # [B, A, 2]
    uav_status: np.ndarray  # [B, A] int8: CARRIED, FLYING or LOST
    uav_carrier: np.ndarray  # [B, A] int: index of the carrying UGV, -1 when not carried
    uav_battery: np.ndarray  # [B, A] metres of flight left
    uav_returning: np.ndarray  # [B, A] bool: task over or battery critical, heading to a UGV
    uav_landing: np.ndarray  # [B, A] int: the UGV a returning UAV has a place on, -1 before it returns
    uav_deployable: np.ndarray  # [B, A] bool: a carried UAV may take off when it has a target
    uav_anchor: np.ndarray  # [B, A, 2]
    ground_pos: np.ndarray  # [B, Tg, 2] ground target centres
    ground_valid: np.ndarray  # [B, Tg] bool
    ground_reached: np.ndarray  # [B, Tg] bool
    aerial_pos: np.ndarray  # [B, Ta, 2]
    aerial_valid: np.ndarray  # [B, Ta] bool
    aerial_reached: np.ndarray  # [B, Ta] bool
    ground_team: np.ndarray  # [B, Tg] int: the team that may take the target now, NO_TEAM for none
    aerial_team: np.ndarray  # [B, Ta] int
    ugv_team: np.ndarray  # [B, G] int: agents take targets of their own team only (the mission's coalition groups)
    uav_team: np.ndarray  # [B, A] int
    obstacle_pos: np.ndarray  # [B, O, 2]
    obstacle_valid: np.ndarray  # [B, O] bool
    terrain_pos: np.ndarray  # [B, K, 2]
    terrain_valid: np.ndarray  # [B, K] bool
    ugv_target: np.ndarray  # [B, G] int: assigned ground target, NO_ASSIGNMENT when none
    uav_target: np.ndarray  # [B, A] int: assigned aerial target
    contact_ugv_ugv: np.ndarray  # [B, G, G] bool, contacts of the last step (events are entries)
    contact_ugv_obstacle: np.ndarray  # [B, G, O] bool
    contact_ugv_terrain: np.ndarray  # [B, G, K] bool
    contact_uav_uav: np.ndarray  # [B, A, A] bool
    contact_uav_obstacle: np.ndarray  # [B, A, O] bool
    collisions: np.ndarray  # [B, len(COLLISION_KINDS)] int: events this episode, by kind
    uavs_lost: np.ndarray  # [B] int
    steps: np.ndarray  # [B] int: steps taken this episode

    @classmethod
    def empty(cls, batch: int, n_ugvs: int, n_uavs: int, n_ground: int = 0, n_aerial: int = 0,
              n_obstacles: int = 0, n_terrain: int = 0, battery: float = 50.0) -> "WorldState":
        """A state with every entity at the origin, every slot invalid, UAVs carried round-robin
        by the UGVs with a full ``battery``; scenario generators and tests fill it in."""
        B, G, A = batch, n_ugvs, n_uavs

        def z(*shape, dtype=float):
            return np.zeros((B, *shape), dtype=dtype)

        return cls(
            ugv_pos=z(G, 2), ugv_vel=z(G, 2), ugv_paused=z(G, dtype=bool), ugv_anchor=z(G, 2),
            uav_pos=z(A, 2), uav_vel=z(A, 2), uav_status=np.full((B, A), CARRIED, dtype=np.int8),
            uav_carrier=np.broadcast_to(np.arange(A) % max(G, 1), (B, A)).copy(),
            uav_battery=np.full((B, A), float(battery)), uav_returning=z(A, dtype=bool),
            uav_landing=np.full((B, A), -1),
            uav_deployable=np.ones((B, A), dtype=bool), uav_anchor=z(A, 2),
            ground_pos=z(n_ground, 2), ground_valid=z(n_ground, dtype=bool), ground_reached=z(n_ground, dtype=bool),
            aerial_pos=z(n_aerial, 2), aerial_valid=z(n_aerial, dtype=bool), aerial_reached=z(n_aerial, dtype=bool),
            ground_team=np.zeros((B, n_ground), dtype=np.int64), aerial_team=np.zeros((B, n_aerial), dtype=np.int64),
            ugv_team=np.zeros((B, G), dtype=np.int64), uav_team=np.zeros((B, A), dtype=np.int64),
            obstacle_pos=z(n_obstacles, 2), obstacle_valid=z(n_obstacles, dtype=bool),
            terrain_pos=z(n_terrain, 2), terrain_valid=z(n_terrain, dtype=bool),
            ugv_target=np.full((B, G), NO_ASSIGNMENT), uav_target=np.full((B, A), NO_ASSIGNMENT),
            contact_ugv_ugv=z(G, G, dtype=bool), contact_ugv_obstacle=z(G, n_obstacles, dtype=bool),
            contact_ugv_terrain=z(G, n_terrain, dtype=bool), contact_uav_uav=z(A, A, dtype=bool),
            contact_uav_obstacle=z(A, n_obstacles, dtype=bool),
            collisions=z(len(COLLISION_KINDS), dtype=np.int64), uavs_lost=z(dtype=np.int64), steps=z(dtype=np.int64),
        )

    @property
    def batch_size(self) -> int:
        return self.ugv_pos.shape[0]

    @property
    def n_ugvs(self) -> int:
        return self.ugv_pos.shape[1]

    @property
    def n_uavs(self) -> int:
        return self.uav_pos.shape[1]

    def copy(self) -> "WorldState":
        return WorldState(**{f.name: getattr(self, f.name).copy() for f in fields(self)})

    def replace_rows(self, rows: np.ndarray, other: "WorldState") -> None:
        """Overwrite the envs selected by ``rows`` (bool ``[B]``) with ``other``'s envs, in order."""
        for f in fields(self):
            getattr(self, f.name)[rows] = getattr(other, f.name)

    @property
    def ugv_load(self) -> np.ndarray:
        """``[B, G]`` number of UAVs each UGV carries."""
        return count_per_ugv(self.uav_status == CARRIED, self.uav_carrier, self.n_ugvs)

    def take(self, rows: np.ndarray) -> "WorldState":
        """The envs selected by ``rows`` (bool mask or indices), as a new state."""
        return WorldState(**{f.name: getattr(self, f.name)[rows] for f in fields(self)})

    def with_vehicles(self, n_ugvs: int, n_uavs: int) -> "WorldState":
        """The same episodes with only the first ``n_ugvs`` UGVs and ``n_uavs`` UAVs (a smaller
        fleet on the same map, as the Simplified IADRL baseline uses). UAVs whose carrier is
        dropped ride on UGV 0."""
        if not (1 <= n_ugvs <= self.n_ugvs and 0 <= n_uavs <= self.n_uavs):
            raise ValueError(f"with_vehicles({n_ugvs}, {n_uavs}): the state has {self.n_ugvs} UGVs and {self.n_uavs} UAVs")
        if (self.uav_status != CARRIED).any() or self.steps.any():
            raise ValueError("with_vehicles applies to fresh episodes (every UAV carried, no step taken)")
        out = self.copy()
        for name in ("ugv_pos", "ugv_vel", "ugv_paused", "ugv_anchor", "ugv_target", "ugv_team"):
            setattr(out, name, getattr(out, name)[:, :n_ugvs])
        for name in ("uav_pos", "uav_vel", "uav_status", "uav_carrier", "uav_battery", "uav_returning",
                     "uav_landing", "uav_deployable", "uav_anchor", "uav_target", "uav_team"):
            setattr(out, name, getattr(out, name)[:, :n_uavs])
        out.uav_carrier = np.where(out.uav_carrier < n_ugvs, out.uav_carrier, 0)
        out.uav_landing[:] = -1
        out.uav_pos = np.take_along_axis(out.ugv_pos, out.uav_carrier[..., None], axis=1)
        out.contact_ugv_ugv = out.contact_ugv_ugv[:, :n_ugvs, :n_ugvs]
        out.contact_ugv_obstacle = out.contact_ugv_obstacle[:, :n_ugvs]
        out.contact_ugv_terrain = out.contact_ugv_terrain[:, :n_ugvs]
        out.contact_uav_uav = out.contact_uav_uav[:, :n_uavs, :n_uavs]
        out.contact_uav_obstacle = out.contact_uav_obstacle[:, :n_uavs]
        return out


def count_per_ugv(which: np.ndarray, ugv: np.ndarray, n_ugvs: int) -> np.ndarray:
    """``[B, G]``: how many of the UAVs selected by ``which [B, A]`` have ``ugv [B, A] == g``
    (``-1``: none). One ``bincount`` over the batch: summing a ``[B, A, G]`` mask over its
    middle axis costs several times more."""
    B = which.shape[0]
    picked = which & (ugv >= 0)
    flat = (np.arange(B)[:, None] * n_ugvs + ugv)[picked]
    return np.bincount(flat, minlength=B * n_ugvs).reshape(B, n_ugvs)

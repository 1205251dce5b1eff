"""Offsets and distances between kinds of entity at the current positions, computed once per step.

Observations, rewards and metrics all need the same pairwise geometry; a :class:`Relations`
object is made fresh after every step and reset, computes each pair of kinds on first use
and keeps it for the rest of that step.
"""

from __future__ import annotations

import numpy as np

from .geometry import pairwise
from .state import WorldState

POSITIONS = {
    "ugv": "ugv_pos", "uav": "uav_pos", "ground": "ground_pos", "aerial": "aerial_pos",
    "obstacle": "obstacle_pos", "terrain": "terrain_pos",
}


class Relations:
    """Lazily computed pairwise geometry in float32 (observations and rewards are float32 anyway;
    the physics keeps float64)."""

    def __init__(self, state: WorldState):
        self._state = state
        self._positions: dict[str, np.ndarray] = {}
        self._cache: dict[tuple[str, str], tuple[np.ndarray, np.ndarray]] = {}

    def position(self, kind: str) -> np.ndarray:
        if kind not in self._positions:
            self._positions[kind] = getattr(self._state, POSITIONS[kind]).astype(np.float32)
        return self._positions[kind]

    def __call__(self, observer: str, other: str) -> tuple[np.ndarray, np.ndarray]:
        """``offset [B, N, M, 2]`` from each ``observer`` to each ``other`` and ``dist [B, N, M]``."""
        key = (observer, other)
        if key not in self._cache:
            self._cache[key] = pairwise(self.position(observer), self.position(other))
        return self._cache[key]

    def dist(self, observer: str, other: str) -> np.ndarray:
        return self(observer, other)[1]

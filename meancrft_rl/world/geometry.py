"""Small vectorised geometry helpers shared by physics, rewards and observations."""

from __future__ import annotations

import numpy as np

EPS = 1e-9


def pairwise(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Offsets ``b - a`` (``[B, N, M, 2]``) and distances (``[B, N, M]``) from every ``a`` to every ``b``."""
    offset = b[:, None, :, :] - a[:, :, None, :]
    return offset, np.sqrt(np.einsum("...i,...i->...", offset, offset))


def norm(v: np.ndarray) -> np.ndarray:
    return np.sqrt(np.einsum("...i,...i->...", v, v))


def clip_to_unit_disk(v: np.ndarray) -> np.ndarray:
    """Scale vectors longer than 1 back onto the unit circle, so diagonal moves are not faster."""
    length = norm(v)
    return v / np.maximum(length, 1.0)[..., None]


def nearest(distance: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Index and distance of the nearest valid column per row of ``distance [..., M]``.

    Rows without a valid column get index 0 and distance ``inf``.
    """
    masked = np.where(valid, distance, np.inf)
    index = masked.argmin(axis=-1)
    return index, np.take_along_axis(masked, index[..., None], axis=-1)[..., 0]

"""Small vectorised geometry helpers shared by physics, rewards and observations."""

from __future__ import annotations

import numpy as np

EPS = 1e-9


def offsets(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Offsets ``b - a`` (``[B, N, M, 2]``) from every ``a [B, N, 2]`` to every ``b [B, M, 2]``.

    The result is a view of a component-first ``[2, B, N, M]`` array: numpy runs arithmetic on
    it (and on what is computed from it) over long contiguous rows instead of pairs of numbers,
    several times faster.
    """
    out = np.empty((2, a.shape[0], a.shape[1], b.shape[1]), np.result_type(a, b))
    for i in range(2):
        np.subtract(b[:, None, :, i], a[:, :, None, i], out=out[i])
    return np.moveaxis(out, 0, -1)


def squared_norm(v: np.ndarray) -> np.ndarray:
    x, y = v[..., 0], v[..., 1]
    return x * x + y * y


def norm(v: np.ndarray) -> np.ndarray:
    return np.sqrt(squared_norm(v))


def pairwise(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Offsets ``b - a`` (``[B, N, M, 2]``, see :func:`offsets`) and distances (``[B, N, M]``) from every ``a`` to every ``b``."""
    offset = offsets(a, b)
    return offset, norm(offset)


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


def path_around_discs(start: np.ndarray, end: np.ndarray, centres: np.ndarray, radii: np.ndarray,
                      valid: np.ndarray) -> np.ndarray:
    """Length of the way from each ``start [B, n, 2]`` to its ``end [B, n, 2]`` that goes around
    the discs ``centres [B, D, 2]`` of ``radii [D]`` (``valid [B, D]``) it would cross.

    Each disc the straight segment crosses adds its own detour: the two tangents and the arc
    between them, minus the straight length. Detours of overlapping discs simply add up, an
    approximation of the true shortest path that is continuous in both ends (a point inside a
    disc starts on its rim), which is what a shaping potential needs.
    """
    straight = norm(end - start)
    if centres.shape[1] == 0:
        return straight
    from_start, from_end = offsets(start, centres), offsets(end, centres)  # [B, n, D, 2] to each centre
    d_start, d_end = np.maximum(norm(from_start), EPS), np.maximum(norm(from_end), EPS)
    cos_between = (from_start[..., 0] * from_end[..., 0] + from_start[..., 1] * from_end[..., 1]) / (d_start * d_end)
    r = np.broadcast_to(radii, d_start.shape)
    # Angle left between the two tangent points; positive exactly when the segment cuts the disc.
    arc = (np.arccos(np.clip(cos_between, -1.0, 1.0)) - np.arccos(np.minimum(r / d_start, 1.0))
           - np.arccos(np.minimum(r / d_end, 1.0)))
    around = (np.sqrt(np.maximum(d_start**2 - r**2, 0.0)) + np.sqrt(np.maximum(d_end**2 - r**2, 0.0))
              + r * np.maximum(arc, 0.0))
    detour = np.where(valid[:, None, :] & (arc > 0), np.maximum(around - straight[..., None], 0.0), 0.0)
    return straight + detour.sum(axis=-1)

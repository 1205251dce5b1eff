"""Kinematics and contacts: move discs, keep them out of static discs, detect touching.

A contact is decided on the *proposed* position (before push-out), so a vehicle pressing
against an obstacle stays in contact for as long as it presses, and one contact that lasts
many steps is one collision event (events are entries into contact, counted elsewhere).
"""

from __future__ import annotations

import numpy as np

from .geometry import EPS, clip_to_unit_disk, offsets, squared_norm

CONTACT_TOLERANCE = 1e-6
"""Metres; a disc resting exactly on another's boundary after push-out counts as touching."""


def velocity_from_action(action: np.ndarray, max_speed: float) -> np.ndarray:
    """Desired velocity in metres per second from an action in ``[-1, 1]^2`` (clipped to the unit disk)."""
    # Bring long actions into [-2, 2]^2 by a power of two first: the result is the same bit for
    # bit, and the norm of a huge finite action (1e200) no longer overflows to inf, which divided
    # the action down to a standstill.
    exponent = np.frexp(np.abs(action).max(axis=-1, keepdims=True))[1]
    action = np.ldexp(action, -np.maximum(exponent - 1, 0))
    return clip_to_unit_disk(action) * max_speed


def clamp_to_arena(pos: np.ndarray, half_size: float, radius: float) -> np.ndarray:
    """Walls: keep disc centres inside the square ``[-half_size + radius, half_size - radius]^2``."""
    return np.clip(pos, -half_size + radius, half_size - radius)


def separate_pairs(pos: np.ndarray, active: np.ndarray, touch: float) -> tuple[np.ndarray, np.ndarray]:
    """Push overlapping active discs apart symmetrically (one pass), returning new positions and
    the contact matrix ``[B, N, N]`` measured before separation.

    Only the envs with a contact pay for the correction.
    """
    offset = offsets(pos, pos)
    squared = squared_norm(offset)  # no square root until a contact needs one
    n = pos.shape[1]
    contact = (squared <= (touch + CONTACT_TOLERANCE) ** 2) & active[:, :, None] & active[:, None, :] & ~np.eye(n, dtype=bool)
    rows = np.flatnonzero(contact.any(axis=(1, 2)))
    if rows.size == 0:
        return pos, contact
    offset, dist, hit = offset[rows], np.sqrt(squared[rows]), contact[rows]
    overlap = np.where(hit, np.maximum(touch - dist, 0.0), 0.0)
    # offset[b, i, j] points from i to j: i moves away from j by half the overlap.
    direction = offset / np.maximum(dist, EPS)[..., None]
    # Coincident discs have no direction: separate them along x, by index order.
    index = np.arange(n)
    direction[..., 0] = np.where(hit & (dist < EPS), np.sign(index[None, :] - index[:, None]), direction[..., 0])
    pos = pos.copy()
    pos[rows] -= (direction * (0.5 * overlap)[..., None]).sum(axis=2)
    return pos, contact


def push_out_of_discs(
    pos: np.ndarray, active: np.ndarray, disc_pos: np.ndarray, disc_valid: np.ndarray, touch: float
) -> tuple[np.ndarray, np.ndarray]:
    """Move active vehicles that penetrate a static disc back onto its boundary.

    ``touch`` is the centre distance at which they touch (sum of radii). Scenario generation
    keeps static discs far enough apart that a vehicle touches at most one, so summing the
    corrections is exact. Returns new positions and contacts ``[B, N, M]`` (decided on ``pos``).
    """
    offset = offsets(pos, disc_pos)  # offset[b, n, m]: from vehicle n to disc m
    squared = squared_norm(offset)
    contact = (squared <= (touch + CONTACT_TOLERANCE) ** 2) & active[:, :, None] & disc_valid[:, None, :]
    rows = np.flatnonzero(contact.any(axis=(1, 2)))
    if rows.size == 0:
        return pos, contact
    offset, dist = offset[rows], np.sqrt(squared[rows])
    depth = np.where(contact[rows], np.maximum(touch - dist, 0.0), 0.0)
    outward = -offset / np.maximum(dist, EPS)[..., None]
    # A vehicle exactly at a disc's centre has no outward direction: push it along +x.
    outward[..., 0] = np.where(dist < EPS, 1.0, outward[..., 0])
    pos = pos.copy()
    pos[rows] += (outward * depth[..., None]).sum(axis=2)
    return pos, contact


def touching(dist: np.ndarray, active: np.ndarray, disc_valid: np.ndarray, touch: float) -> np.ndarray:
    """``[B, M]``: whether any active vehicle touches each valid disc, from ``dist [B, N, M]`` (targets)."""
    return (active[:, :, None] & (dist <= touch + CONTACT_TOLERANCE)).any(axis=1) & disc_valid

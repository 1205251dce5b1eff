"""Service order of zones (:func:`order_zones`): a short open tour from the coalitions'
start (Held-Karp for few zones, else nearest neighbour + 2-opt), densest first, or as found.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from .common import ORDERS, _as_points, _as_radius, _as_start, _check_choice, _density_perm

# Tours of up to this many zones are solved exactly (Held-Karp), longer ones by
# nearest neighbour + 2-opt.
_EXACT_TOUR = 9


def path_length(centers, start=None) -> float:
    """Length of the open path ``start -> centers[0] -> ... -> centers[-1]``."""
    c = np.asarray(centers, dtype=float).reshape(-1, 2)
    legs = np.diff(c, axis=0)
    total = float(np.hypot(legs[:, 0], legs[:, 1]).sum())
    if start is not None and len(c):
        total += float(np.hypot(*(c[0] - _as_start(start))))
    return total


def _nearest_neighbour(c: np.ndarray, start: np.ndarray) -> np.ndarray:
    z = len(c)
    tree = cKDTree(c)
    visited = np.zeros(z + 1, bool)  # index z = "no neighbour" from cKDTree
    visited[z] = True
    out = np.empty(z, np.intp)
    cur = start
    for step in range(z):
        k = min(z, 8)
        while True:
            _, idx = tree.query(cur, k=k)
            idx = np.atleast_1d(idx)
            free = idx[~visited[idx]]
            if free.size or k == z:
                break
            k = min(z, 4 * k)  # all k nearest visited: look further
        nxt = int(free[0])
        out[step] = nxt
        visited[nxt] = True
        cur = c[nxt]
    return out


def _held_karp(c: np.ndarray, start: np.ndarray) -> np.ndarray:
    """Shortest open path from ``start`` through all of ``c`` (exact, O(2^Z Z^2))."""
    z = len(c)
    d = np.hypot(*(c[:, None, :] - c[None, :, :]).transpose(2, 0, 1))
    full = 1 << z
    cost = np.full((full, z), np.inf)
    parent = np.full((full, z), -1, dtype=np.intp)
    bits = 1 << np.arange(z)
    cost[bits, np.arange(z)] = np.hypot(*(c - start).T)
    for mask in range(1, full):
        ends = np.flatnonzero(mask & bits)
        if len(ends) < 2:
            continue
        prev = mask ^ bits[ends]  # the path before its last stop j
        via = cost[prev] + d[:, ends].T  # (len(ends), z): ... -> i -> j
        best = np.argmin(via, axis=1)
        cost[mask, ends] = via[np.arange(len(ends)), best]
        parent[mask, ends] = best
    mask, j = full - 1, int(np.argmin(cost[full - 1]))
    path = []
    while j >= 0:
        path.append(j)
        mask, j = mask ^ (1 << j), int(parent[mask, j])
    return np.asarray(path[::-1], dtype=np.intp)


def _tour(c: np.ndarray, start: np.ndarray) -> np.ndarray:
    """Open path from start: exact for up to _EXACT_TOUR zones, else NN + 2-opt."""
    if len(c) <= _EXACT_TOUR:
        return _held_karp(c, start) if len(c) else np.empty(0, np.intp)
    return _two_opt(c, start, _nearest_neighbour(c, start))


def _two_opt(c: np.ndarray, start: np.ndarray, perm: np.ndarray, max_passes: int = 100) -> np.ndarray:
    """2-opt on the open path start -> c[perm]; only improving moves, so never longer.

    Neighbour lists (k nearest) limit the moves tried: an improving move always
    creates an edge shorter than one it removes, from a node to one of its
    near neighbours.
    """
    z = len(c)
    if z < 2:
        return perm
    pts = np.vstack([c, start[None, :]])  # node z is the start, fixed at path[0]
    xy = [(float(p[0]), float(p[1])) for p in pts]
    k = min(z, 10)
    _, knn = cKDTree(pts).query(pts, k=k + 1)
    knn = [[int(j) for j in row if j != i][:k] for i, row in enumerate(knn)]
    path = [z] + [int(p) for p in perm]
    pos = [0] * (z + 1)
    for i, node in enumerate(path):
        pos[node] = i
    scale = max(1e-300, path_length(c[perm], start))
    eps = 1e-12 * scale

    def dist(p, q):
        return math.hypot(xy[p][0] - xy[q][0], xy[p][1] - xy[q][1])

    def delta(i, j):  # change in length from reversing path[i+1 .. j], i < j
        a, b, cc = path[i], path[i + 1], path[j]
        dd = dist(a, cc) - dist(a, b)
        if j < z:
            e = path[j + 1]
            dd += dist(b, e) - dist(cc, e)
        return dd

    def reverse(i, j):
        path[i + 1:j + 1] = path[i + 1:j + 1][::-1]
        for t in range(i + 1, j + 1):
            pos[path[t]] = t

    for _ in range(max_passes):
        improved = False
        for a in range(z + 1):
            i = pos[a]
            moves = []
            if i < z:  # new edge a-c replacing a-succ(a)
                dab = dist(a, path[i + 1])
                for cn in knn[a]:
                    if dist(a, cn) >= dab:
                        break
                    j = pos[cn]
                    if j > i + 1:
                        moves.append((i, j))
                    elif j < i:
                        moves.append((j, i))
            if i >= 1:  # new edge a-c replacing a-pred(a)
                dap = dist(a, path[i - 1])
                for cn in knn[a]:
                    if dist(a, cn) >= dap:
                        break
                    j = pos[cn]
                    if 1 <= j < i - 1:
                        moves.append((j - 1, i - 1))
                    elif j > i:
                        moves.append((i - 1, j - 1))
            for (p, q) in moves:
                if delta(p, q) < -eps:
                    reverse(p, q)
                    improved = True
                    break
        if not improved:
            break
    return np.asarray(path[1:], dtype=np.intp)


def order_zones(centers, start=None, order: str = "tour", *, points=None, radius=None) -> np.ndarray:
    """Service order of zones, as a permutation of ``range(Z)``.

    Parameters
    ----------
    centers : array_like, shape (Z, 2)
        Zone centres.
    start : array_like, shape (2,), optional
        Where the coalitions start (``"tour"`` only).  Default: the centroid
        of ``points`` if given, else of ``centers``.
    order : {"tour", "density", "found"}
        ``"tour"``: nearest neighbour from ``start`` then 2-opt, an open path
        (no return).  ``"density"``: the zone holding the most targets not yet
        served by an earlier zone first (the paper's densest-first); needs
        ``points`` and ``radius``.  ``"found"``: keep the given order.
    points : array_like, shape (N, 2), optional
        The targets (``"density"``, default ``start``).
    radius : float, optional
        Zone radius (``"density"``).

    Returns
    -------
    ndarray of int, shape (Z,)
        ``centers[perm]`` is the service order.
    """
    order = _check_choice("order", order, ORDERS)
    c = _as_points(centers)
    z = len(c)
    if order == "found" or z == 0:
        return np.arange(z, dtype=np.intp)
    if order == "density":
        if points is None or radius is None:
            raise ValueError('order="density" needs points and radius')
        pts = _as_points(points)
        u, inv = np.unique(pts, axis=0, return_inverse=True)
        w = np.bincount(inv.reshape(-1), minlength=len(u))
        return _density_perm(c, u, w, _as_radius(radius))
    if start is not None:
        s = _as_start(start)
    elif points is not None and len(_as_points(points)):
        s = _as_points(points).mean(axis=0)
    else:
        s = c.mean(axis=0)
    return _tour(c, s)

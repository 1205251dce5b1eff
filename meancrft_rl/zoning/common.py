"""Shared pieces of the zoning package: the :class:`Zoning` result type, the method and
order names, input validation, chunked ``cKDTree`` neighbourhood queries, and the coverage
matrix with its greedy maximum coverage (used by the ``cover`` method and by
densest-first ordering).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.spatial import cKDTree

METHODS = ("cover", "meanshift", "exact")
ORDERS = ("tour", "density", "found")

#: A target is inside a zone when ``|p - c| <= R * (1 + COVER_RTOL)``: ``R`` up
#: to floating-point rounding, so that two targets exactly ``2R`` apart (or a
#: target exactly ``R`` from a centre) count as covered.
COVER_RTOL = 1e-12

_CHUNK_PAIRS = 4_000_000  # pairs enumerated at once by the window sums


# --------------------------------------------------------------------------
# result type
# --------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Zoning:
    """Zones of a set of targets, in service order.

    Attributes
    ----------
    centers : ndarray of float, shape (Z, 2)
        Zone centres, in the order the zones should be served.
    labels : ndarray of int, shape (N,)
        ``labels[i]`` is the index into ``centers`` of the zone that serves
        target ``i``: the first zone in service order whose disc holds it.
        Every zone serves at least one target.
    radius : float
        Zone radius ``R``; ``|points[i] - centers[labels[i]]| <= R (1 + COVER_RTOL)``.
    method : str
        The method that made the zones (one of :data:`METHODS`).
    order : str
        The ordering used (one of :data:`ORDERS`).
    """

    centers: np.ndarray
    labels: np.ndarray
    radius: float
    method: str
    order: str = "found"

    def __post_init__(self) -> None:
        # Private read-only copies: a frozen dataclass should not be mutable
        # through its arrays either.
        centers = np.array(self.centers, dtype=float).reshape(-1, 2)
        labels = np.array(self.labels, dtype=np.intp).reshape(-1)
        centers.setflags(write=False)
        labels.setflags(write=False)
        object.__setattr__(self, "centers", centers)
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "radius", float(self.radius))

    @property
    def n_zones(self) -> int:
        """Number of zones ``Z``."""
        return int(self.centers.shape[0])

    def __len__(self) -> int:
        return self.n_zones

    @property
    def counts(self) -> np.ndarray:
        """Number of targets served by each zone, shape (Z,)."""
        return np.bincount(self.labels, minlength=self.n_zones)

    def members(self, zone: int) -> np.ndarray:
        """Indices of the targets served by ``zone``."""
        return np.flatnonzero(self.labels == zone)


# --------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------


def _as_points(points) -> np.ndarray:
    try:
        arr = np.asarray(points, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"points must be a numeric array of shape [N, 2]: {exc}") from None
    if arr.size == 0 and arr.ndim == 1:
        return np.empty((0, 2))
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"points must have shape [N, 2], got shape {arr.shape}")
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        rows = np.flatnonzero(bad)[:5].tolist()
        raise ValueError(f"points must be finite; NaN or inf in rows {rows}")
    # +0.0 turns -0.0 into 0.0 so equal coordinates compare equal bitwise too.
    return arr + 0.0


def _as_radius(radius) -> float:
    if np.ndim(radius) != 0 or isinstance(radius, (bool, np.bool_)):
        raise ValueError(f"radius must be a positive finite number, got {radius!r}")
    try:
        r = float(radius)
    except (TypeError, ValueError):
        raise ValueError(f"radius must be a positive finite number, got {radius!r}") from None
    if not math.isfinite(r) or r <= 0.0:
        raise ValueError(f"radius must be a positive finite number, got {radius!r}")
    return r


def _as_start(start) -> np.ndarray:
    try:
        s = np.asarray(start, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"start must be a finite 2-vector, got {start!r}") from None
    if s.shape != (2,) or not np.isfinite(s).all():
        raise ValueError(f"start must be a finite 2-vector, got {start!r}")
    return s


def _check_choice(name: str, value, valid: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in valid:
        raise ValueError(f"unknown {name} {value!r}; valid: {', '.join(valid)}")
    return value


def _reach(radius: float) -> float:
    return radius * (1.0 + COVER_RTOL)


# --------------------------------------------------------------------------
# neighbourhood helpers (cKDTree, chunked so memory stays bounded)
# --------------------------------------------------------------------------


def _pairs_within(query: np.ndarray, tree: cKDTree, r: float, qtree: cKDTree | None = None):
    """Yield ``(i, j)`` index arrays of all pairs ``|query[i] - tree.data[j]| <= r``.

    The pairs come in chunks of query rows so at most about ``_CHUNK_PAIRS``
    pairs are held at once, whatever the density.  ``qtree``: a tree over
    ``query`` if one exists already.
    """
    m = len(query)
    if m == 0 or tree.n == 0:
        return
    if qtree is None:
        qtree = cKDTree(query)
    total = int(qtree.count_neighbors(tree, r))
    n_chunks = max(1, min(m, -(-total // _CHUNK_PAIRS)))
    bounds = np.linspace(0, m, n_chunks + 1).astype(np.intp)
    for a, b in zip(bounds[:-1], bounds[1:]):
        if b <= a:
            continue
        sub = qtree if n_chunks == 1 else cKDTree(query[a:b])
        pr = sub.sparse_distance_matrix(tree, r, output_type="ndarray")
        yield pr["i"].astype(np.intp) + a, pr["j"].astype(np.intp)


def _ball_weights(query: np.ndarray, tree: cKDTree, weights: np.ndarray, r: float) -> np.ndarray:
    """Total weight of the tree's points within ``r`` of each query point."""
    out = np.zeros(len(query))
    for i, j in _pairs_within(query, tree, r):
        out += np.bincount(i, weights=weights[j], minlength=len(query))
    return out


def _first_cover(centers: np.ndarray, points: np.ndarray, r: float) -> np.ndarray:
    """Index of the first centre within ``r`` of each point (-1 if none)."""
    first = np.full(len(points), len(centers), dtype=np.intp)
    if len(centers) and len(points):
        tree = cKDTree(points)
        for i, j in _pairs_within(centers, tree, r):
            np.minimum.at(first, j, i)
    first[first == len(centers)] = -1
    return first


# --------------------------------------------------------------------------
# coverage matrix, greedy maximum coverage, densest-first order
# --------------------------------------------------------------------------


def _coverage(cands: np.ndarray, tree: cKDTree, radius: float) -> sparse.csr_matrix:
    """Boolean (candidate x target) matrix: candidate's disc holds the target."""
    rows, cols = [], []
    for i, j in _pairs_within(cands, tree, _reach(radius)):
        rows.append(i)
        cols.append(j)
    i = np.concatenate(rows) if rows else np.empty(0, np.intp)
    j = np.concatenate(cols) if cols else np.empty(0, np.intp)
    # (i, j) pairs are distinct, so the matrix is canonical as built.
    return sparse.csr_matrix((np.ones(len(i), np.int8), (i, j)), shape=(len(cands), tree.n))


def _segment_max(values: np.ndarray, indptr: np.ndarray, empty) -> np.ndarray:
    out = np.full(len(indptr) - 1, empty, dtype=values.dtype)
    nonempty = indptr[1:] > indptr[:-1]
    if values.size:
        out[nonempty] = np.maximum.reduceat(values, indptr[:-1][nonempty])
    return out


def _greedy(a: sparse.csr_matrix, w: np.ndarray) -> np.ndarray:
    """Greedy maximum coverage: repeatedly take the candidate covering the most
    uncovered target weight (ties: lowest index) until all are covered, or until no
    candidate covers any target left (targets that lie in no candidate's disc).

    Vectorised exactly: a candidate whose (gain, -index) beats every candidate
    sharing an uncovered target with it is taken by the sequential greedy with
    that same gain, and taking it does not change the other such local maxima,
    so all of them can be taken in one round.  The picks, and their gains
    when taken, are the sequential greedy's; sorting them by that gain gives
    its order back (the sequential greedy's gains never increase).
    """
    n_cand = a.shape[0]
    cand = np.arange(n_cand)  # original indices of the live rows
    wl = np.asarray(w, dtype=np.int64)
    picks: list[np.ndarray] = []
    keys: list[np.ndarray] = []
    while a.shape[1]:
        gain = a @ wl
        live = gain > 0
        if not live.any():  # the targets left lie in no candidate's disc
            break
        if not live.all():
            a, cand, gain = a[live], cand[live], gain[live]
        key = gain * n_cand + (n_cand - 1 - cand)  # unique, orders (gain, -index)
        at = a.T.tocsr()
        best_at_target = _segment_max(key[at.indices], at.indptr, -1)
        best_near = _segment_max(best_at_target[a.indices], a.indptr, -1)
        win = np.flatnonzero(best_near == key)
        picks.append(cand[win])
        keys.append(key[win])
        hit = np.zeros(a.shape[1], bool)
        sub = a[win]
        hit[sub.indices] = True
        keep_cols = np.flatnonzero(~hit)
        a, wl = a[:, keep_cols], wl[keep_cols]
    if not picks:
        return np.empty(0, np.intp)
    picks_all, keys_all = np.concatenate(picks), np.concatenate(keys)
    return picks_all[np.argsort(-keys_all)]  # keys are unique


def _density_perm(centres: np.ndarray, pts: np.ndarray, w: np.ndarray, radius: float) -> np.ndarray:
    """Greedy densest-first: the zone holding the most not-yet-served targets next."""
    z = len(centres)
    if z == 0:
        return np.empty(0, np.intp)
    a = _coverage(centres, cKDTree(pts), radius)
    order = _greedy(a, w)
    rest = np.setdiff1d(np.arange(z), order)  # zones that would serve nothing: last
    return np.concatenate([order, rest]).astype(np.intp)

"""Zoning: dividing the targets into circular zones of radius ``R``.

Two methods share one interface, :func:`assign_zones`:

``"meanshift"``
    The paper's heuristic (MEANCRFT, Algorithms 1 and 2): repeatedly run a
    *blurring* flat-kernel mean shift over the targets not yet covered, add the
    modes as zone centres and remove the targets within ``R`` of a centre.
``"cover"`` (default)
    A near-minimum disc cover: greedy maximum coverage over a candidate set
    that contains an optimal solution (the targets plus the pairwise
    intersections of the radius-``R`` circles around them), refined with a
    set-cover integer programme (``scipy.optimize.milp``) up to 128 distinct
    targets, or a large-neighbourhood search of small exact re-solves up to
    2,000.
``"exact"``
    The set-cover integer programme alone (the minimum over the candidate set;
    exponential in the worst case, meant for small inputs and benchmarks).

The zones are then put in service order (:func:`order_zones`): a short tour
from the coalitions' start (default) or densest first, and every target is
labelled with the first zone in that order that covers it.

numpy + scipy only: this module must stay importable without torch.
See ``docs/zoning.md`` for the design decisions and measured quality.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.optimize import Bounds, LinearConstraint, milp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

__all__ = [
    "COVER_RTOL",
    "METHODS",
    "ORDERS",
    "Zoning",
    "assign_zones",
    "mean_shift_modes",
    "order_zones",
    "path_length",
]

METHODS = ("cover", "meanshift", "exact")
ORDERS = ("tour", "density", "found")

#: A target is inside a zone when ``|p - c| <= R * (1 + COVER_RTOL)``: ``R`` up
#: to floating-point rounding, so that two targets exactly ``2R`` apart (or a
#: target exactly ``R`` from a centre) count as covered.
COVER_RTOL = 1e-12

# Intersection candidates are built on circles of radius R(1 - _SHRINK), so the
# rounding in their coordinates cannot push a defining target outside R.
_SHRINK = 1e-9
# Blurred points closer than _FUSE * R are fused into one (weights added): the
# flat-kernel blur collapses clusters, but summation order can leave copies
# one ulp apart; fusing keeps the cost falling as the clusters collapse.
_FUSE = 1e-9

# Work limits of the cover method (sizes of neighbour lists / coverage matrix).
_PAIR_BUDGET = 50_000  # candidate pairs of targets closer than 2R
_NNZ_BUDGET = 1_500_000  # (candidate, covered target) entries
_CHUNK_PAIRS = 4_000_000  # pairs enumerated at once by the window sums

# MILP refinement of the cover method: only for this many distinct targets,
# and with a node limit rather than a time limit so the result is deterministic.
_MILP_MAX_POINTS = 128
_MILP_NODE_LIMIT = 2_000
_MILP_TIME_LIMIT = 10.0  # safety net only; not expected to be reached
_EXACT_TIME_LIMIT = 3600.0  # method="exact": warn if reached

# Local search of the cover method, for inputs too large for one ILP.
_LNS_MAX_POINTS = 2_000  # distinct targets; beyond, greedy only (10^4 in < 1 s)
_LNS_ZONES = 4  # zones re-solved together
_LNS_MAX_TARGETS = 80  # skip a neighbourhood serving more targets
_LNS_NODE_LIMIT = 200
_LNS_PASSES = 2

# Tours of up to this many zones are solved exactly (Held-Karp), longer ones by
# nearest neighbour + 2-opt.
_EXACT_TOUR = 9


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
# Algorithm 2: blurring flat-kernel mean shift
# --------------------------------------------------------------------------


def _fuse(x: np.ndarray, w: np.ndarray, eps: float):
    """Merge points closer than ``eps`` (transitively); weighted-mean positions."""
    pairs = cKDTree(x).query_pairs(eps, output_type="ndarray")
    if len(pairs) == 0:
        return x, w, np.arange(len(x))
    graph = sparse.coo_matrix(
        (np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(x), len(x))
    )
    k, comp = connected_components(graph, directed=False)
    wk = np.bincount(comp, weights=w, minlength=k)
    xk = np.stack(
        [np.bincount(comp, weights=w * x[:, d], minlength=k) for d in (0, 1)], axis=1
    ) / wk[:, None]
    return xk, wk, comp


def _blur(x: np.ndarray, w: np.ndarray, radius: float, tol: float, max_iter: int):
    """Blurring mean shift (paper Alg. 2) on weighted distinct points.

    Every round each point moves to the (weighted) mean of the points within
    ``radius`` of it; stop when the mean shift magnitude is ``<= tol * radius``
    or after ``max_iter`` rounds.  A weight stands for that many identical
    targets, which is exactly equivalent and far cheaper for duplicates.

    Returns the final distinct positions, their weights and, for each input
    point, the index of the position it ended at.
    """
    assign = np.arange(len(x))
    total_w = w.sum()
    for _ in range(max_iter):
        tree = cKDTree(x)
        s = np.zeros_like(x)
        sw = np.zeros(len(x))
        for i, j in _pairs_within(x, tree, radius, qtree=tree):
            sw += np.bincount(i, weights=w[j], minlength=len(x))
            for d in (0, 1):
                s[:, d] += np.bincount(i, weights=w[j] * x[j, d], minlength=len(x))
        y = s / sw[:, None]  # sw >= own weight > 0
        # The paper's M = mean(U - P): read as the mean shift *magnitude*
        # (the mean of the vectors cancels out for a symmetric cluster).
        shift = float((w * np.hypot(*(y - x).T)).sum() / total_w)
        if shift <= tol * radius:
            break
        x, w, comp = _fuse(y, w, _FUSE * radius)
        assign = comp[assign]
    return x, w, assign


def _modes(x: np.ndarray, w: np.ndarray, radius: float, tol: float, max_iter: int,
           merge_tol: float):
    """Modes of the weighted points, merged, densest window first."""
    ends, _, _ = _blur(x, w, radius, tol, max_iter)
    tree = cKDTree(x)
    # "The sliding window with the most points is kept": rank the modes by the
    # weight of the *input* points within R of them.
    counts = _ball_weights(ends, tree, w, _reach(radius))
    rank = np.lexsort((np.arange(len(ends)), -counts))  # count desc, then index
    ends, counts = ends[rank], counts[rank]
    if len(ends) > 1 and merge_tol > 0:
        close = cKDTree(ends).query_pairs(merge_tol * radius, output_type="ndarray")
        if len(close):
            # Suppress every mode within merge_tol of a better-ranked kept one.
            adj = sparse.coo_matrix(
                (np.ones(len(close), bool), (close[:, 0], close[:, 1])),
                shape=(len(ends), len(ends)),
            )
            adj = (adj + adj.T).tocsr()
            keep = np.ones(len(ends), bool)
            for k in range(len(ends)):
                if keep[k]:
                    nb = adj.indices[adj.indptr[k]:adj.indptr[k + 1]]
                    keep[nb[nb > k]] = False
            ends, counts = ends[keep], counts[keep]
    return ends, counts


def mean_shift_modes(points, radius, *, weights=None, tol: float = 1e-6,
                     max_iter: int = 300, merge_tol: float = 1e-3):
    """Paper Algorithm 2: modes of a blurring flat-kernel mean shift.

    Parameters
    ----------
    points : array_like, shape (N, 2)
        Target coordinates.
    radius : float
        Window radius ``R`` (> 0).
    weights : array_like, shape (N,), optional
        Multiplicity of each point (default 1).
    tol : float
        Stop when the mean shift magnitude is ``<= tol * R`` (the paper's ``T``).
    max_iter : int
        Iteration cap (the paper's ``k``).
    merge_tol : float
        Modes closer than ``merge_tol * R`` are merged, keeping the one whose
        window holds the most points.

    Returns
    -------
    modes : ndarray, shape (M, 2)
        The distinct modes, the one whose window holds most points first.
    counts : ndarray, shape (M,)
        Weight of the input points within ``R`` of each mode (may be 0: a
        ring wider than ``R`` blurs onto its empty centre).
    """
    pts = _as_points(points)
    r = _as_radius(radius)
    w = np.ones(len(pts)) if weights is None else np.asarray(weights, float).reshape(-1)
    if w.shape != (len(pts),) or not (np.isfinite(w).all() and (w > 0).all()):
        raise ValueError("weights must be positive and finite, one per point")
    if len(pts) == 0:
        return np.empty((0, 2)), np.empty(0)
    uniq, inv = np.unique(pts, axis=0, return_inverse=True)
    wu = np.bincount(inv.reshape(-1), weights=w, minlength=len(uniq))
    return _modes(uniq, wu, r, tol, int(max_iter), merge_tol)


def _meanshift_centres(u: np.ndarray, wu: np.ndarray, radius: float, tol: float,
                       max_iter: int, merge_tol: float) -> np.ndarray:
    """Paper Algorithm 1 on weighted distinct points; centres in found order."""
    reach = _reach(radius)
    remaining = np.arange(len(u))
    centres: list[np.ndarray] = []
    while remaining.size:
        x, w = u[remaining], wu[remaining]
        modes, _ = _modes(x, w, radius, tol, max_iter, merge_tol)
        first = _first_cover(modes, x, reach)
        covered = first >= 0
        if covered.any():
            # Keep only the modes that claim a target in their rank order:
            # the others would be empty zones.
            used = np.unique(first[covered])
            centres.append(modes[used])
        else:
            # No mode covers anything (e.g. a ring wider than R blurs onto its
            # empty centre): centre a zone on the densest uncovered target so
            # every round makes progress.
            dens = _ball_weights(x, cKDTree(x), w, reach)
            c = x[int(np.argmax(dens))][None, :]
            covered = _first_cover(c, x, reach) >= 0
            centres.append(c)
        remaining = remaining[~covered]
    return np.concatenate(centres, axis=0)


# --------------------------------------------------------------------------
# cover: candidates, greedy maximum coverage, exact set cover
# --------------------------------------------------------------------------


def _candidate_pairs(u: np.ndarray, tree: cKDTree, r2: float, capped: bool) -> np.ndarray:
    n = len(u)
    if not capped:
        return tree.query_pairs(r2, output_type="ndarray")
    n_pairs = (int(tree.count_neighbors(tree, r2)) - n) // 2
    if n_pairs <= _PAIR_BUDGET:
        return tree.query_pairs(r2, output_type="ndarray")
    # Too dense for all pairs: pair each target with its k nearest neighbours
    # only (circles through close pairs already sample every direction).
    k = max(2, min(n - 1, (2 * _PAIR_BUDGET) // n))
    _, nb = tree.query(u, k=k + 1, distance_upper_bound=r2)
    i = np.repeat(np.arange(n), k + 1)
    j = nb.reshape(-1)
    ok = (j < n) & (j != i)
    a, b = np.minimum(i[ok], j[ok]), np.maximum(i[ok], j[ok])
    key = np.unique(a.astype(np.int64) * n + b)  # 1-D keys: far faster than unique(axis=0)
    return np.stack([key // n, key % n], axis=1).astype(np.intp)


def _intersections(u: np.ndarray, pairs: np.ndarray, radius: float) -> np.ndarray:
    """Centres of radius-R discs with both points of a pair on (or in) the rim."""
    if len(pairs) == 0:
        return np.empty((0, 2))
    a, b = u[pairs[:, 0]], u[pairs[:, 1]]
    v = b - a
    d = np.hypot(v[:, 0], v[:, 1])
    mid = 0.5 * (a + b)
    rs = radius * (1.0 - _SHRINK)
    lens = d < 2.0 * rs
    # Pairs between 2R(1-eps) and 2R apart: the midpoint is the only centre
    # (it is within R of both up to rounding, see COVER_RTOL).
    out = [mid[~lens]]
    if lens.any():
        h = np.sqrt(rs * rs - 0.25 * d[lens] ** 2)
        perp = np.stack([-v[lens, 1], v[lens, 0]], axis=1) / d[lens, None]
        out += [mid[lens] + h[:, None] * perp, mid[lens] - h[:, None] * perp]
    return np.concatenate(out, axis=0)


def _thin(cands: np.ndarray, per_disc: float, radius: float) -> np.ndarray:
    """Keep one candidate per grid cell so the coverage matrix fits the budget."""
    if len(cands) * per_disc <= _NNZ_BUDGET:
        return cands
    h = radius / 64.0
    while h <= radius / 2.0:  # h < R / sqrt(2): a cell's keeper covers its cell's targets
        cell = np.floor((cands - cands.min(axis=0)) / h).astype(np.int64)
        key = cell[:, 0] * (int(cell[:, 1].max()) + 1) + cell[:, 1]
        _, first = np.unique(key, return_index=True)
        if len(first) * per_disc <= _NNZ_BUDGET or h * 2 > radius / 2.0:
            # Targets come first in `cands`, so a cell with a target keeps it.
            return cands[np.sort(first)]
        h *= 2.0
    return cands


def _cover_candidates(u: np.ndarray, tree: cKDTree, radius: float, capped: bool) -> np.ndarray:
    """Targets + pairwise circle intersections: contains an optimal cover.

    Any disc covering a set S can be slid until two points of S lie on its rim
    (or it sits on the single point of S), so the minimum over this finite set
    equals the true minimum (up to the 1e-9 R shrink).
    """
    pairs = _candidate_pairs(u, tree, 2.0 * _reach(radius), capped)
    cands = np.concatenate([u, _intersections(u, pairs, radius)], axis=0)
    if capped and len(u) > 1:
        per_disc = float(tree.count_neighbors(tree, radius)) / len(u)
        cands = _thin(cands, per_disc, radius)
    return cands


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
    uncovered target weight (ties: lowest index) until all are covered.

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


def _drop_redundant(a: sparse.csr_matrix, picks: np.ndarray) -> np.ndarray:
    """Remove picks whose targets are all covered by other picks (latest first).

    Greedy can take a disc early that later discs cover entirely; it then
    only costs a zone.
    """
    sub = a[picks]
    times = np.bincount(sub.indices, minlength=a.shape[1])
    keep = np.ones(len(picks), bool)
    for k in range(len(picks) - 1, -1, -1):
        mine = sub.indices[sub.indptr[k]:sub.indptr[k + 1]]
        if times[mine].min() >= 2:
            keep[k] = False
            times[mine] -= 1
    return picks[keep]


def _pack(a_dense: np.ndarray) -> np.ndarray:
    """Pack boolean rows into uint64 words (row i of the result is a bitset)."""
    bits = np.packbits(a_dense, axis=1, bitorder="little")
    pad = (-bits.shape[1]) % 8
    if pad:
        bits = np.pad(bits, ((0, 0), (0, pad)))
    return np.ascontiguousarray(bits).view(np.uint64)


def _set_cover_milp(a_dense: np.ndarray, node_limit, time_limit):
    """Minimum set cover by integer programming.

    Returns (selected candidate indices or None, proved optimal).
    """
    # Identical columns go; HiGHS' presolve removes dominated ones faster than
    # an O(C^2) subset test here would.
    _, cols = np.unique(_pack(a_dense), axis=0, return_index=True)
    cols = np.sort(cols)
    m = a_dense[cols].T.astype(float)  # targets x candidates
    options = {"time_limit": float(time_limit), "presolve": True}
    if node_limit is not None:
        options["node_limit"] = int(node_limit)
    res = milp(
        c=np.ones(len(cols)),
        constraints=LinearConstraint(sparse.csr_matrix(m), lb=1.0, ub=np.inf),
        integrality=np.ones(len(cols)),
        bounds=Bounds(0.0, 1.0),
        options=options,
    )
    if res.x is None:
        return None, False
    sel = cols[np.flatnonzero(res.x > 0.5)]
    if not a_dense[sel].any(axis=0).all():  # never trust a solver blindly
        return None, False
    return sel, res.status == 0


def _lower_bound(u: np.ndarray, radius: float) -> int:
    """Targets pairwise more than 2R apart each need their own zone."""
    d = np.hypot(*(u[:, None, :] - u[None, :, :]).transpose(2, 0, 1))
    far = d > 2.0 * _reach(radius)
    chosen = np.zeros(len(u), bool)
    blocked = np.zeros(len(u), bool)
    for i in np.argsort(-far.sum(axis=1), kind="stable"):  # fewest conflicts first
        if not blocked[i]:
            chosen[i] = True
            blocked |= ~far[i]
    return int(chosen.sum())


def _local_search(a: sparse.csr_matrix, cands: np.ndarray, u: np.ndarray, picks: np.ndarray,
                  radius: float) -> np.ndarray:
    """Large-neighbourhood search over a cover given as candidate indices.

    For each zone in turn, take it and its nearest ``_LNS_ZONES - 1`` zones,
    collect the targets only they serve and re-solve that small set cover
    exactly (ILP over the candidates holding those targets); accept when it
    needs fewer zones.  Deterministic (fixed visiting order, ILP node limit);
    every accepted move removes a zone, so it terminates.
    """
    at = a.T.tocsr()
    alive = np.zeros(a.shape[0], bool)
    alive[picks] = True
    times = np.bincount(a[picks].indices, minlength=a.shape[1])
    for _ in range(_LNS_PASSES):
        improved = False
        order = np.flatnonzero(alive)  # visiting order of this pass
        sel = order
        tree = cKDTree(cands[sel])
        stale = False
        for zone in order:
            if not alive[zone]:
                continue
            if stale:  # the zone set changed: refresh the neighbour index
                sel = np.flatnonzero(alive)
                tree = cKDTree(cands[sel])
                stale = False
            k = min(_LNS_ZONES, len(sel))
            _, nb = tree.query(cands[zone], k=k)
            nb = sel[np.atleast_1d(nb)]
            held = np.concatenate([a.indices[a.indptr[c]:a.indptr[c + 1]] for c in nb])
            tgt, cnt = np.unique(held, return_counts=True)
            t = tgt[cnt == times[tgt]]  # served by these zones only
            if len(t) > _LNS_MAX_TARGETS or (len(t) and _lower_bound(u[t], radius) >= k):
                continue
            ids = np.unique(at[t].indices) if len(t) else np.empty(0, np.intp)
            if len(t):
                sol, _ = _set_cover_milp(a[ids][:, t].toarray().astype(bool), _LNS_NODE_LIMIT,
                                         _MILP_TIME_LIMIT)
                if sol is None or len(sol) >= k:
                    continue
                new = ids[sol]
            else:
                new = ids  # the zones were all redundant
            alive[nb] = False
            np.subtract.at(times, held, 1)
            alive[new] = True
            for c in new:
                times[a.indices[a.indptr[c]:a.indptr[c + 1]]] += 1
            improved = stale = True
        if not improved:
            break
    return np.flatnonzero(alive)


def _cover_centres(u: np.ndarray, wu: np.ndarray, radius: float, refine: bool,
                   exact: bool) -> np.ndarray:
    """Near-minimum (or, with ``exact``, minimum) cover; centres in found order."""
    if len(u) == 1:
        return u.copy()
    tree = cKDTree(u)
    cands = _cover_candidates(u, tree, radius, capped=not exact)
    a = _coverage(cands, tree, radius)
    lonely = np.flatnonzero(np.diff(a.T.tocsr().indptr) == 0)
    if lonely.size:  # only reachable after thinning; each target covers itself
        cands = np.concatenate([cands, u[lonely]])
        a = _coverage(cands, tree, radius)
    if exact:
        sel, optimal = _set_cover_milp(a.toarray().astype(bool), None, _EXACT_TIME_LIMIT)
        if sel is None:
            raise RuntimeError("exact zoning: the set-cover ILP found no solution")
        if not optimal:
            warnings.warn("exact zoning: ILP time limit reached; the zone count may not be "
                          "minimal", RuntimeWarning, stacklevel=3)
        return _density_first(cands[sel], u, wu, radius)
    # Unit weights: the count of zones is the objective, not the targets held.
    picks = _drop_redundant(a, _greedy(a, np.ones(len(u), np.int64)))
    better = picks
    if refine and len(u) <= _MILP_MAX_POINTS:
        if len(picks) > _lower_bound(u, radius):  # else greedy is provably optimal
            sel, _ = _set_cover_milp(a.toarray().astype(bool), _MILP_NODE_LIMIT,
                                     _MILP_TIME_LIMIT)
            if sel is not None:
                better = sel
    elif refine and len(u) <= _LNS_MAX_POINTS:
        better = _local_search(a, cands, u, picks, radius)
    if len(better) < len(picks):
        return _density_first(cands[better], u, wu, radius)
    return cands[picks]


# --------------------------------------------------------------------------
# ordering
# --------------------------------------------------------------------------


def _density_perm(centres: np.ndarray, pts: np.ndarray, w: np.ndarray, radius: float) -> np.ndarray:
    """Greedy densest-first: the zone holding the most not-yet-served targets next."""
    z = len(centres)
    if z == 0:
        return np.empty(0, np.intp)
    a = _coverage(centres, cKDTree(pts), radius)
    order = _greedy(a, w)
    rest = np.setdiff1d(np.arange(z), order)  # zones that would serve nothing: last
    return np.concatenate([order, rest]).astype(np.intp)


def _density_first(centres, pts, w, radius):
    return centres[_density_perm(centres, pts, w, radius)]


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


# --------------------------------------------------------------------------
# public entry point
# --------------------------------------------------------------------------


def assign_zones(points, radius, method: str = "cover", order: str = "tour", start=None, *,
                 refine: bool = True, tol: float = 1e-6, max_iter: int = 300,
                 merge_tol: float = 1e-3) -> Zoning:
    """Divide targets into circular zones of radius ``radius`` and order them.

    Parameters
    ----------
    points : array_like, shape (N, 2)
        Target coordinates (finite).  ``N = 0`` gives zero zones.
    radius : float
        Zone radius ``R`` > 0 (paper: 10-25 m).
    method : {"cover", "meanshift", "exact"}
        ``"cover"`` (default): near-minimum number of zones (greedy maximum
        coverage over a candidate set containing an optimum; refined by a
        set-cover ILP up to 128 distinct targets, by local search up to
        2,000).  ``"meanshift"``: the
        paper's Algorithms 1 and 2.  ``"exact"``: the set-cover ILP alone
        (minimum; small inputs only).
    order : {"tour", "density", "found"}
        Service order, see :func:`order_zones`.  ``"found"`` keeps the order
        the method produced (meanshift: round by round, densest window first).
    start : array_like, shape (2,), optional
        Start of the tour (e.g. the coalitions' start); default the centroid
        of the targets.
    refine : bool
        ``"cover"`` only: allow the ILP refinement / local search (False:
        greedy only).
    tol, max_iter, merge_tol : float, int, float
        ``"meanshift"`` only: stop when the mean shift magnitude is
        ``<= tol * R`` or after ``max_iter`` rounds; merge modes closer than
        ``merge_tol * R``.

    Returns
    -------
    Zoning
        Centres in service order and, per target, the first zone in that
        order holding it (so no zone is empty, and zones that would serve
        nothing are dropped).

    Raises
    ------
    ValueError
        Bad ``points``, ``radius``, ``start``, ``method`` or ``order``.
    """
    pts = _as_points(points)
    r = _as_radius(radius)
    method = _check_choice("method", method, METHODS)
    order = _check_choice("order", order, ORDERS)
    s = None if start is None else _as_start(start)
    if not (math.isfinite(tol) and tol >= 0 and max_iter >= 1 and math.isfinite(merge_tol)
            and merge_tol >= 0):
        raise ValueError("tol and merge_tol must be finite and >= 0, max_iter >= 1")
    if len(pts) == 0:
        return Zoning(np.empty((0, 2)), np.empty(0, np.intp), r, method, order)

    # Work on distinct points with multiplicities: duplicates change nothing
    # but the cost, and the sorted unique set makes the result independent of
    # the input order.
    u, inv = np.unique(pts, axis=0, return_inverse=True)
    inv = inv.reshape(-1)
    wu = np.bincount(inv, minlength=len(u))

    if method == "meanshift":
        centres = _meanshift_centres(u, wu.astype(float), r, float(tol), int(max_iter),
                                     float(merge_tol))
    else:
        centres = _cover_centres(u, wu, r, refine=bool(refine), exact=method == "exact")

    if order == "density":
        perm = _density_perm(centres, u, wu, r)
    elif order == "tour":
        perm = _tour(centres, pts.mean(axis=0) if s is None else s)
    else:
        perm = np.arange(len(centres))
    centres = centres[perm]

    # Each target is served by the first zone in service order that holds it;
    # zones left with nothing to serve are dropped (a path with a stop removed
    # is never longer).
    first = _first_cover(centres, u, _reach(r))
    if (first < 0).any():  # pragma: no cover - construction guarantees coverage
        raise RuntimeError("zoning left a target uncovered")
    used, lab_u = np.unique(first, return_inverse=True)
    centres = centres[used]
    labels = lab_u.reshape(-1)[inv]
    return Zoning(centres, labels, r, method, order)

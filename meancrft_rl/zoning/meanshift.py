"""The paper's modified mean-shift zoning (MEANCRFT, Algorithms 1 and 2): a blurring
flat-kernel mean shift (:func:`mean_shift_modes`) run round by round over the targets not
yet covered.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from .common import _as_points, _as_radius, _ball_weights, _first_cover, _pairs_within, _reach

# Blurred points closer than _FUSE * R are fused into one (weights added): the
# flat-kernel blur collapses clusters, but summation order can leave copies
# one ulp apart; fusing keeps the cost falling as the clusters collapse.
_FUSE = 1e-9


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

"""The near-minimum disc ``cover`` zoning (and ``exact``): candidate centres that contain
an optimal cover, greedy maximum coverage, then a set-cover integer programme or a
large-neighbourhood search of small exact re-solves.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy import sparse
from scipy.optimize import Bounds, LinearConstraint, milp
from scipy.spatial import cKDTree

from .common import _coverage, _density_perm, _greedy, _reach

# Intersection candidates are built on circles of radius R(1 - _SHRINK), so the
# rounding in their coordinates cannot push a defining target outside R.
_SHRINK = 1e-9

# Work limits of the cover method (sizes of neighbour lists / coverage matrix).
_PAIR_BUDGET = 50_000  # candidate pairs of targets closer than 2R
_NNZ_BUDGET = 1_500_000  # (candidate, covered target) entries

# MILP refinement of the cover method: only for this many distinct targets,
# and with a node limit rather than a time limit so the result is deterministic.
_MILP_MAX_POINTS = 128
_MILP_NODE_LIMIT = 2_000
_MILP_TIME_LIMIT = 10.0  # safety net only; not expected to be reached
_EXACT_TIME_LIMIT = 3600.0  # method="exact": warn if reached

# Local search of the cover method, for inputs too large for one ILP.
_LNS_MAX_POINTS = 2_000  # distinct targets; beyond, greedy only (timings: docs/zoning.md)
_LNS_ZONES = 4  # zones re-solved together
_LNS_MAX_TARGETS = 80  # skip a neighbourhood serving more targets
_LNS_NODE_LIMIT = 200
_LNS_PASSES = 2


# --------------------------------------------------------------------------
# cover: candidates, set cover by ILP and local search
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


def _density_first(centres, pts, w, radius):
    return centres[_density_perm(centres, pts, w, radius)]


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

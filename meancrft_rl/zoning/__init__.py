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

numpy + scipy only: this package must stay importable without torch.
Layout: :mod:`.common` (result type, validation, shared helpers), :mod:`.meanshift`,
:mod:`.cover`, :mod:`.tour`; this module holds :func:`assign_zones`.
See ``docs/zoning.md`` for the design decisions and measured quality.
"""

from __future__ import annotations

import math

import numpy as np

from .common import COVER_RTOL, METHODS, ORDERS, Zoning, _as_points, _as_radius, _as_start
from .common import _check_choice, _density_perm, _first_cover, _reach
from .cover import _cover_centres
from .meanshift import _meanshift_centres, mean_shift_modes
from .tour import _tour, order_zones, path_length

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

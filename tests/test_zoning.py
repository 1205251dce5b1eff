"""Tests for meancrft_rl.zoning (SPEC section 3, paper Algorithms 1 and 2)."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy import sparse
from scipy.optimize import Bounds, LinearConstraint, milp
from zoning_checks import FAST, check_valid, same, seeded_layouts

from meancrft_rl.zoning import (
    METHODS,
    ORDERS,
    assign_zones,
    mean_shift_modes,
    order_zones,
)
from meancrft_rl.zoning.common import _greedy


def exact_min_cover(points, radius) -> int:
    """Minimum zone count, computed independently of the module: set-cover ILP
    over targets + all pairwise circle intersections (the classic candidate set
    that holds an optimum)."""
    p = np.unique(np.asarray(points, float), axis=0)
    rs = radius * (1 - 1e-9)
    cands = [p]
    for i, j in itertools.combinations(range(len(p)), 2):
        v = p[j] - p[i]
        d = np.hypot(*v)
        mid = (p[i] + p[j]) / 2
        if d <= 2 * radius:  # the midpoint also handles pairs exactly 2R apart
            cands.append(mid[None])
        if d <= 2 * rs:
            h = np.sqrt(rs**2 - (d / 2) ** 2)
            perp = np.array([-v[1], v[0]]) / d
            cands.append(np.array([mid + h * perp, mid - h * perp]))
    c = np.concatenate(cands)
    dist = np.hypot(*(c[:, None, :] - p[None, :, :]).transpose(2, 0, 1))
    cover = dist <= radius * (1 + 1e-12)
    res = milp(
        np.ones(len(c)),
        constraints=LinearConstraint(sparse.csr_matrix(cover.T.astype(float)), lb=1),
        integrality=np.ones(len(c)),
        bounds=Bounds(0, 1),
    )
    assert res.status == 0
    return int(round(res.fun))


# ---------------------------------------------------------------------------
# property tests
# ---------------------------------------------------------------------------

coords = st.floats(-100, 100, allow_nan=False, allow_infinity=False)
point_lists = st.lists(st.tuples(coords, coords), min_size=1, max_size=40)
# Integer grids give many pairs exactly R or 2R apart, and duplicates.
grid_lists = st.lists(st.tuples(st.integers(0, 8), st.integers(0, 8)), min_size=1, max_size=40)
radii = st.floats(0.5, 60, allow_nan=False)


@pytest.mark.parametrize("method", ["cover", "meanshift"])
@FAST
@given(pts=point_lists, radius=radii)
def test_property_random_points(method, pts, radius):
    z = assign_zones(pts, radius, method=method)
    check_valid(z, pts, radius)
    assert same(z, assign_zones(pts, radius, method=method)), "not deterministic"


@pytest.mark.parametrize("method", ["cover", "meanshift"])
@FAST
@given(pts=grid_lists, radius=st.integers(1, 4), order=st.sampled_from(ORDERS))
def test_property_grid_points_exact_distances(method, pts, radius, order):
    z = assign_zones(pts, float(radius), method=method, order=order, start=(0.0, 0.0))
    check_valid(z, pts, float(radius))
    assert same(z, assign_zones(pts, float(radius), method=method, order=order, start=(0, 0)))


@FAST
@given(pts=st.lists(st.tuples(coords, coords), min_size=1, max_size=12), radius=radii)
def test_property_cover_no_worse_than_meanshift_and_at_least_optimum(pts, radius):
    cover = assign_zones(pts, radius).n_zones
    assert cover <= assign_zones(pts, radius, method="meanshift").n_zones
    assert cover >= exact_min_cover(pts, radius)


# ---------------------------------------------------------------------------
# edge cases
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("empty", [[], np.empty((0, 2))])
def test_empty_input_gives_zero_zones(method, empty):
    z = assign_zones(empty, 10.0, method=method)
    assert z.n_zones == 0 and z.centers.shape == (0, 2) and z.labels.shape == (0,)
    assert len(z) == 0 and z.counts.shape == (0,)


@pytest.mark.parametrize("method", METHODS)
def test_single_point_is_its_own_zone(method):
    z = assign_zones([[3.0, -4.0]], 10.0, method=method)
    assert z.n_zones == 1
    np.testing.assert_allclose(z.centers[0], [3.0, -4.0])
    assert z.labels.tolist() == [0]


@pytest.mark.parametrize("method", METHODS)
def test_many_identical_points_one_zone(method):
    pts = np.tile([[5.0, 5.0]], (1000, 1))
    z = assign_zones(pts, 2.0, method=method)
    assert z.n_zones == 1 and (z.labels == 0).all()
    np.testing.assert_allclose(z.centers[0], [5.0, 5.0])


@pytest.mark.parametrize("method", METHODS)
def test_duplicates_plus_far_point(method):
    pts = np.concatenate([np.tile([[0.0, 0.0]], (50, 1)), [[100.0, 0.0]]])
    z = assign_zones(pts, 10.0, method=method)
    check_valid(z, pts, 10.0)
    assert z.n_zones == 2


def test_collinear_points_cover_is_optimal():
    # 50 points 1 m apart on a line, R = 5: a disc spans 2R = 10 m, i.e. 11
    # points (endpoints exactly 2R apart count), so ceil(50 / 11) = 5 zones.
    pts = np.stack([np.arange(50.0), np.zeros(50)], axis=1)
    z = assign_zones(pts, 5.0)
    check_valid(z, pts, 5.0)
    assert z.n_zones == 5
    check_valid(assign_zones(pts, 5.0, method="meanshift"), pts, 5.0)
    # and on a diagonal line too (no axis alignment to lean on)
    diag = pts @ np.array([[np.cos(0.3), np.sin(0.3)], [-np.sin(0.3), np.cos(0.3)]])
    assert assign_zones(diag, 5.0).n_zones == 5


def test_two_points_exactly_2R_apart():
    # Decision: exactly 2R apart is coverable by one zone (centre at the
    # midpoint, within R up to COVER_RTOL).  Mean shift's windows of radius R
    # do not reach from one to the other, so it keeps two zones.
    pts = [[0.0, 0.0], [50.0, 0.0]]
    z = assign_zones(pts, 25.0)
    assert z.n_zones == 1
    np.testing.assert_allclose(z.centers[0], [25.0, 0.0])
    assert assign_zones(pts, 25.0, method="meanshift").n_zones == 2
    # just over 2R apart: two zones for every method
    assert assign_zones([[0.0, 0.0], [50.0 + 1e-6, 0.0]], 25.0).n_zones == 2


@pytest.mark.parametrize("method", METHODS)
def test_two_points_exactly_R_apart(method):
    z = assign_zones([[0.0, 0.0], [0.0, 25.0]], 25.0, method=method)
    assert z.n_zones == 1
    check_valid(z, [[0.0, 0.0], [0.0, 25.0]], 25.0)
    if method == "meanshift":  # each window holds both: one blur step to the midpoint
        np.testing.assert_allclose(z.centers[0], [0.0, 12.5])


def test_meanshift_ring_wider_than_R_uses_fallback():
    # A ring of radius 1.5R blurs onto its centre, which covers nothing: the
    # fallback must centre zones on targets and still terminate.
    ang = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    pts = 1.5 * 10.0 * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    modes, counts = mean_shift_modes(pts, 10.0)
    assert len(modes) == 1 and counts[0] == 0
    np.testing.assert_allclose(modes[0], [0.0, 0.0], atol=1e-9)
    z = assign_zones(pts, 10.0, method="meanshift")
    check_valid(z, pts, 10.0)
    assert assign_zones(pts, 10.0).n_zones <= z.n_zones


@pytest.mark.parametrize("method", ["cover", "meanshift"])
def test_max_iter_one_still_valid(method):
    pts = np.random.default_rng(3).uniform(0, 100, (80, 2))
    z = assign_zones(pts, 15.0, method=method, max_iter=1)
    check_valid(z, pts, 15.0)


@pytest.mark.parametrize("method", ["cover", "meanshift"])
def test_1e5_points_terminate_mostly_duplicates(method):
    # 10^5 targets at 2,000 distinct spots of a 2 km world: the duplicates are
    # folded into weights, so this exercises the bookkeeping at full size.
    rng = np.random.default_rng(0)
    spots = rng.uniform(0, 2000, (2000, 2))
    pts = spots[rng.integers(0, len(spots), 100_000)]
    z = assign_zones(pts, 25.0, method=method)
    check_valid(z, pts, 25.0)


def test_1e5_distinct_points_terminate_cover():
    pts = np.random.default_rng(1).uniform(0, 2000, (100_000, 2))
    z = assign_zones(pts, 25.0)
    check_valid(z, pts, 25.0)


def test_1e5_distinct_clustered_points_terminate_meanshift():
    # Distinct, clustered 10^5 targets: tight clusters collapse in one blur step.
    rng = np.random.default_rng(2)
    centres = rng.uniform(0, 50_000, (2_000, 2))
    pts = centres[rng.integers(0, 2_000, 100_000)] + rng.normal(0, 0.3, (100_000, 2))
    z = assign_zones(pts, 10.0, method="meanshift", order="found")
    check_valid(z, pts, 10.0)


# ---------------------------------------------------------------------------
# hand-computed cases
# ---------------------------------------------------------------------------


def three_clusters():
    rng = np.random.default_rng(7)
    where = np.array([[0.0, 0.0], [200.0, 0.0], [0.0, 200.0]])
    sizes = [10, 30, 20]
    parts = [where[k] + rng.uniform(-2, 2, (sizes[k], 2)) for k in range(3)]
    return parts, np.concatenate(parts)


def test_meanshift_three_clusters_centroids_densest_first():
    parts, pts = three_clusters()
    z = assign_zones(pts, 20.0, method="meanshift", order="found")
    assert z.n_zones == 3
    by_size = sorted(parts, key=len, reverse=True)
    for centre, part in zip(z.centers, by_size):
        np.testing.assert_allclose(centre, part.mean(axis=0), atol=1e-9)
    assert z.counts.tolist() == [30, 20, 10]
    modes, counts = mean_shift_modes(pts, 20.0)
    assert counts.tolist() == [30, 20, 10]
    np.testing.assert_allclose(modes, z.centers, atol=1e-9)


@pytest.mark.parametrize("method", METHODS)
def test_three_clusters_three_zones(method):
    _, pts = three_clusters()
    z = assign_zones(pts, 20.0, method=method, order="density")
    check_valid(z, pts, 20.0)
    assert z.n_zones == 3 and z.counts.tolist() == [30, 20, 10]


def test_meanshift_blurring_chain():
    # 0, 0.6R, 1.2R on a line: first blur -> 0.3R, 0.6R, 0.9R (all within R of
    # each other), second -> all at 0.6R.  One zone, centred at 0.6R.
    r = 10.0
    z = assign_zones([[0.0, 0.0], [6.0, 0.0], [12.0, 0.0]], r, method="meanshift")
    assert z.n_zones == 1
    np.testing.assert_allclose(z.centers[0], [6.0, 0.0], atol=1e-12)


@pytest.mark.parametrize("method", ["cover", "exact"])
def test_points_on_small_circle_one_zone(method):
    ang = np.linspace(0, 2 * np.pi, 17, endpoint=False)
    pts = np.array([40.0, -7.0]) + 0.99 * 25.0 * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    z = assign_zones(pts, 25.0, method=method)
    assert z.n_zones == 1
    check_valid(z, pts, 25.0)


@pytest.mark.parametrize(
    "side, expected",
    [(35.0, 1), (36.0, 2), (50.0, 2), (51.0, 4)],  # R = 25: diagonal 49.5 vs 50.9; side vs 2R
)
def test_square_corners_known_optimum(side, expected):
    pts = np.array([[0, 0], [side, 0], [0, side], [side, side]], float)
    assert assign_zones(pts, 25.0).n_zones == expected
    assert exact_min_cover(pts, 25.0) == expected


# ---------------------------------------------------------------------------
# quality: cover vs meanshift vs the exact minimum
# ---------------------------------------------------------------------------


def test_cover_never_worse_than_meanshift_on_seeded_layouts():
    for pts in seeded_layouts(30, (5, 120), 200.0):
        cover = assign_zones(pts, 25.0)
        check_valid(cover, pts, 25.0)
        assert cover.n_zones <= assign_zones(pts, 25.0, method="meanshift").n_zones


def test_local_search_on_medium_layouts_improves_greedy():
    # 128 < N <= 2000 distinct targets: greedy + large-neighbourhood search.
    total_greedy = total_cover = 0
    for pts in seeded_layouts(4, (150, 350), 250.0):
        cover = assign_zones(pts, 25.0)
        check_valid(cover, pts, 25.0)
        assert same(cover, assign_zones(pts, 25.0))
        greedy = assign_zones(pts, 25.0, refine=False).n_zones
        assert cover.n_zones <= greedy
        assert cover.n_zones <= assign_zones(pts, 25.0, method="meanshift").n_zones
        total_greedy += greedy
        total_cover += cover.n_zones
    assert total_cover < total_greedy


def test_cover_within_5_percent_of_exact_minimum_on_small_layouts():
    ratios, greedy = [], []
    for pts in seeded_layouts(40, (3, 16), 100.0):
        opt = exact_min_cover(pts, 25.0)
        ratios.append(assign_zones(pts, 25.0).n_zones / opt)
        greedy.append(assign_zones(pts, 25.0, refine=False).n_zones / opt)
    assert min(ratios) >= 1.0 and np.mean(ratios) <= 1.05
    assert min(greedy) >= 1.0 and np.mean(greedy) <= 1.10  # the greedy alone, unrefined


def test_exact_method_matches_independent_milp():
    for pts in seeded_layouts(10, (3, 16), 100.0):
        assert assign_zones(pts, 25.0, method="exact").n_zones == exact_min_cover(pts, 25.0)


def test_greedy_matches_sequential_greedy():
    # The vectorised greedy must make exactly the sequential greedy's picks.
    rng = np.random.default_rng(11)
    for _ in range(20):
        a = sparse.random(60, 40, density=0.08, random_state=rng, format="csr")
        a = sparse.vstack([a, sparse.identity(40, format="csr")]).tocsr()
        a.data[:] = 1
        a = a.astype(np.int8)
        w = rng.integers(1, 4, 40)
        dense = a.toarray().astype(bool)
        unc, seq = np.ones(40, bool), []
        while unc.any():
            gain = dense[:, unc] @ w[unc]
            k = int(np.argmax(gain))  # first index among ties
            seq.append(k)
            unc &= ~dense[k]
        assert _greedy(a, w).tolist() == seq  # same picks, same order


# ---------------------------------------------------------------------------
# validation and the result type
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("radius", [0.0, -1.0, float("nan"), float("inf"), "abc", [1.0], None, True])
def test_bad_radius(radius):
    with pytest.raises(ValueError, match="radius"):
        assign_zones([[0.0, 0.0]], radius)


@pytest.mark.parametrize(
    "points, match",
    [
        (np.zeros((4, 3)), r"shape \[N, 2\]"),
        (np.zeros(4), r"shape \[N, 2\]"),
        (np.zeros((2, 2, 2)), r"shape \[N, 2\]"),
        ([[0.0, np.nan]], "finite"),
        ([[0.0, 0.0], [np.inf, 1.0]], "finite"),
        ([["a", "b"]], "numeric"),
    ],
)
def test_bad_points(points, match):
    with pytest.raises(ValueError, match=match):
        assign_zones(points, 1.0)


def test_unknown_method_lists_valid_ones():
    with pytest.raises(ValueError, match="unknown method 'kmeans'.*cover, meanshift, exact"):
        assign_zones([[0.0, 0.0]], 1.0, method="kmeans")


def test_unknown_order_lists_valid_ones():
    with pytest.raises(ValueError, match="unknown order 'random'.*tour, density, found"):
        assign_zones([[0.0, 0.0]], 1.0, order="random")
    with pytest.raises(ValueError, match="unknown order"):
        order_zones(np.zeros((2, 2)), order="zigzag")


@pytest.mark.parametrize("start", [(0.0,), (0.0, 1.0, 2.0), (np.nan, 0.0), "ab"])
def test_bad_start(start):
    with pytest.raises(ValueError, match="start"):
        assign_zones([[0.0, 0.0]], 1.0, start=start)


def test_bad_meanshift_options():
    with pytest.raises(ValueError, match="max_iter"):
        assign_zones([[0.0, 0.0]], 1.0, method="meanshift", max_iter=0)
    with pytest.raises(ValueError, match="weights"):
        mean_shift_modes([[0.0, 0.0]], 1.0, weights=[-1.0])


def test_zoning_is_frozen_and_read_only():
    z = assign_zones([[0.0, 0.0], [100.0, 0.0], [101.0, 0.0]], 5.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        z.radius = 3.0
    with pytest.raises(ValueError):
        z.centers[0, 0] = 1.0
    with pytest.raises(ValueError):
        z.labels[0] = 1
    assert z.method == "cover" and z.order == "tour"
    assert sorted(np.concatenate([z.members(k) for k in range(len(z))]).tolist()) == [0, 1, 2]


def test_module_does_not_import_torch():
    import subprocess
    import sys

    code = "import sys, meancrft_rl.zoning; assert 'torch' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_density_order_ignores_targets_no_zone_holds():
    # A target outside every zone used to keep the greedy looking for a zone to serve it, forever.
    assert order_zones([[0, 0]], order="density", points=[[100, 100]], radius=1.0).tolist() == [0]
    perm = order_zones([[0, 0], [10, 0]], order="density", points=[[10, 0], [10, 1], [0, 0], [500, 500]], radius=2.0)
    assert perm.tolist() == [1, 0]  # two targets beat one; the far one counts for neither

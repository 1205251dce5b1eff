"""Tests for the service order of the zones (meancrft_rl.zoning.tour, SPEC section 3)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from zoning_checks import FAST, check_valid, same, seeded_layouts

from meancrft_rl.zoning import ORDERS, assign_zones, order_zones, path_length
from meancrft_rl.zoning.tour import _nearest_neighbour, _two_opt


def test_order_found_is_identity_and_perm_is_permutation():
    c = np.random.default_rng(0).uniform(0, 100, (15, 2))
    assert order_zones(c, order="found").tolist() == list(range(15))
    for order in ("tour", "density"):
        perm = order_zones(c, (0, 0), order, points=c, radius=5.0)
        assert sorted(perm.tolist()) == list(range(15))
    assert order_zones(np.empty((0, 2)), (0, 0)).shape == (0,)


@FAST
@given(n=st.integers(2, 60), seed=st.integers(0, 10_000))
def test_two_opt_never_lengthens_nearest_neighbour(n, seed):
    rng = np.random.default_rng(seed)
    c = rng.uniform(0, 1000, (n, 2))
    s = rng.uniform(0, 1000, 2)
    nn = _nearest_neighbour(c, s)
    opt = _two_opt(c, s, nn)
    assert sorted(opt.tolist()) == list(range(n))
    assert path_length(c[opt], s) <= path_length(c[nn], s) + 1e-9


@pytest.mark.parametrize("z", range(1, 8))
def test_small_tours_are_optimal(z):
    rng = np.random.default_rng(z)
    c = rng.uniform(0, 100, (z, 2))
    s = rng.uniform(0, 100, 2)
    best = min(path_length(c[list(p)], s) for p in itertools.permutations(range(z)))
    assert path_length(c[order_zones(c, s)], s) == pytest.approx(best, rel=1e-12)


def test_tour_not_longer_than_density_order_on_seeded_layouts():
    for k, pts in enumerate(seeded_layouts(20, (10, 200), 1000.0)):
        start = np.array([0.0, 0.0]) if k % 2 else pts.mean(axis=0)
        c = assign_zones(pts, 25.0, order="found").centers
        tour = order_zones(c, start, "tour")
        dens = order_zones(c, start, "density", points=pts, radius=25.0)
        assert path_length(c[tour], start) <= path_length(c[dens], start) + 1e-9


@pytest.mark.parametrize("n", [6, 25])  # exact tour and 2-opt tour
def test_tour_respects_start(n):
    c = np.stack([np.arange(n) * 60.0, np.zeros(n)], axis=1)[::-1].copy()
    perm_left = order_zones(c, start=(-100.0, 0.0))
    assert np.all(np.diff(c[perm_left, 0]) > 0)  # walks left to right
    perm_right = order_zones(c, start=(n * 60.0 + 100.0, 0.0))
    assert np.all(np.diff(c[perm_right, 0]) < 0)
    z = assign_zones(c, 5.0, start=(-100.0, 0.0))
    assert np.all(np.diff(z.centers[:, 0]) > 0)


def test_density_order_counts_non_increasing():
    pts = np.random.default_rng(4).uniform(0, 300, (300, 2))
    for method in ("cover", "meanshift"):
        z = assign_zones(pts, 25.0, method=method, order="density")
        check_valid(z, pts, 25.0)
        assert np.all(np.diff(z.counts) <= 0)


def test_labels_follow_service_order():
    # Each target is labelled with the first zone (in service order) holding it.
    pts = np.random.default_rng(9).uniform(0, 150, (120, 2))
    for order in ORDERS:
        z = assign_zones(pts, 25.0, order=order)
        inside = np.hypot(*(pts[:, None, :] - z.centers[None]).transpose(2, 0, 1)) <= 25.0 * (1 + 1e-12)
        assert np.array_equal(z.labels, inside.argmax(axis=1))


def test_default_start_is_targets_centroid():
    pts = np.random.default_rng(8).uniform(0, 500, (60, 2))
    a = assign_zones(pts, 25.0)
    b = assign_zones(pts, 25.0, start=pts.mean(axis=0))
    assert same(a, b)


def test_density_order_needs_points_and_radius():
    with pytest.raises(ValueError, match="points and radius"):
        order_zones(np.zeros((3, 2)), order="density")

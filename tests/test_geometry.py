"""The geometry helpers against hand-computed lengths and their invariants."""

import math

import numpy as np
from hypothesis import assume, given, settings, strategies as st

from meancrft_rl.world.geometry import norm, offsets, pairwise, path_around_discs


def _path(start, end, centres, radii, valid=None):
    centres = np.asarray(centres, float).reshape(1, -1, 2)
    valid = np.ones(centres.shape[:2], bool) if valid is None else np.asarray(valid, bool).reshape(1, -1)
    return path_around_discs(np.asarray(start, float).reshape(1, 1, 2), np.asarray(end, float).reshape(1, 1, 2),
                             centres, np.asarray(radii, float), valid)[0, 0]


def test_path_around_a_disc_in_the_way_is_two_tangents_and_the_arc_between():
    # Disc of radius 1 at the origin between (-2, 0) and (2, 0): tangents sqrt(4 - 1) each, and
    # the arc between the tangent points spans pi - 2 * acos(1/2) = pi/3.
    assert math.isclose(_path([-2, 0], [2, 0], [[0, 0]], [1.0]), 2 * math.sqrt(3) + math.pi / 3, rel_tol=1e-12)


def test_path_is_straight_past_a_disc_it_does_not_cut_or_one_that_is_absent():
    assert math.isclose(_path([-2, 1.0], [2, 1.0], [[0, 0]], [1.0]), 4.0)  # grazes the disc
    assert math.isclose(_path([-2, 3.0], [2, 3.0], [[0, 0]], [1.0]), 4.0)
    assert math.isclose(_path([-2, 0], [2, 0], [[0, 0]], [1.0], valid=[False]), 4.0)
    assert math.isclose(_path([-2, 0], [-1.5, 0], [[0, 0]], [1.0]), 0.5)  # the disc lies beyond the end


def test_a_start_on_the_rim_goes_along_the_arc_then_the_tangent():
    # From (-1, 0) on the rim to (2, 0): arc pi - acos(1/2) = 2 pi / 3, then the tangent sqrt(3).
    assert math.isclose(_path([-1, 0], [2, 0], [[0, 0]], [1.0]), math.sqrt(3) + 2 * math.pi / 3, rel_tol=1e-12)


def test_detours_of_several_discs_add_up():
    one = _path([-10, 0], [10, 0], [[-4, 0]], [1.0]) - 20.0
    two = _path([-10, 0], [10, 0], [[-4, 0], [4, 0]], [1.0, 1.0]) - 20.0
    assert one > 0 and math.isclose(two, 2 * one, rel_tol=1e-12)


points = st.tuples(st.floats(-20, 20), st.floats(-20, 20))


@settings(max_examples=200, deadline=None)
@given(points, points, points, st.floats(0.5, 8.0))
def test_path_is_at_least_straight_symmetric_and_continuous(start, end, centre, radius):
    # Vehicles stay out of the discs (which are obstacles grown by a margin) but for that margin.
    assume(math.dist(start, centre) >= radius and math.dist(end, centre) >= radius)
    straight = math.dist(start, end)
    length = _path(start, end, [centre], [radius])
    assert straight - 1e-9 <= length <= straight + math.pi * radius + 1e-9
    assert math.isclose(length, _path(end, start, [centre], [radius]), rel_tol=1e-9, abs_tol=1e-9)
    # Moving the start by 1 mm changes the length by at most about 1 mm (a potential must not jump).
    nudged = _path((start[0] + 1e-3, start[1]), end, [centre], [radius])
    assert abs(nudged - length) <= 1e-3 + 1e-6


def test_offsets_and_pairwise_distances_match_plain_broadcasting():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(3, 4, 2)), rng.normal(size=(3, 5, 2))
    offset, dist = pairwise(a, b)
    assert offset.shape == (3, 4, 5, 2) and dist.shape == (3, 4, 5)
    np.testing.assert_array_equal(offset, b[:, None] - a[:, :, None])
    np.testing.assert_allclose(dist, np.linalg.norm(b[:, None] - a[:, :, None], axis=-1), rtol=1e-12)
    # Stored component-first: each component is one contiguous block.
    assert offsets(a, b)[..., 0].flags.c_contiguous


def test_norm_of_a_batch():
    np.testing.assert_allclose(norm(np.array([[3.0, 4.0], [0.0, 0.0]])), [5.0, 0.0])

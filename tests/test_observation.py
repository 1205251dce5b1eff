"""Observation blocks on a hand-built scene against hand-computed values."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from meancrft_rl.world.geometry import pairwise
from meancrft_rl.world.observation import ABSENT_KEY, ENTITY_FIELDS, TARGET_FIELDS, ObservationLayout, ObservationWriter, nearest_first

AGENTS = np.array([[[0.0, 0.0], [10.0, 0.0]]])  # [B=1, n=2, 2]
TARGETS = np.array([[[3.0, 4.0], [0.0, -2.0], [20.0, 0.0]]])  # 5, 2 and 20 m from agent 0
TOUCH, RANGE = 1.0, 10.0


def _writer(name: str, slots: int, fields) -> ObservationWriter:
    layout = ObservationLayout().add("before", 1, ("x",), "").add(name, slots, fields, "", RANGE).add("after", 1, ("x",), "")
    writer = ObservationWriter(layout, 1, 2)
    writer.out[:] = -7.0  # what a block writer must not touch
    return writer


@pytest.mark.parametrize("slots", [2, 3, 4])
def test_targets_unreached_first_then_nearest_cut_or_padded_to_the_slots(slots):
    writer = _writer("targets", slots, TARGET_FIELDS)
    offset, dist = pairwise(AGENTS.astype(np.float32), TARGETS.astype(np.float32))
    writer.write_targets("targets", offset, dist, np.ones((1, 3), bool), np.array([[False, True, False]]), TOUCH)
    expected = np.array([
        [0.6, 0.8, 0.4, 0.0, 1.0],  # target 0: 5 m, gap (5 - 1) / 10
        [1.0, 0.0, 1.0, 0.0, 1.0],  # target 2: 20 m, gap clipped to 1
        [0.0, -1.0, 0.1, 1.0, 1.0],  # target 1: nearest, but reached: last
        [0.0, 0.0, 1.0, 0.0, 0.0],  # an absent slot
    ])[:slots]
    np.testing.assert_allclose(writer.view("targets")[0, 0], expected, atol=1e-6)
    assert (writer.view("before") == -7).all() and (writer.view("after") == -7).all()


def test_entities_nearest_first_with_absent_ones_last():
    writer = _writer("obstacles", 3, ENTITY_FIELDS)
    discs = np.array([[[1.0, 0.0], [0.0, 3.0], [-6.0, 0.0]]], dtype=np.float32)
    offset, dist = pairwise(AGENTS.astype(np.float32), discs)
    present = np.array([[[False, True, True]]])  # the nearest disc (1 m) is not there
    writer.write_entities("obstacles", offset, dist, present, TOUCH)
    np.testing.assert_allclose(writer.view("obstacles")[0, 0], [
        [0.0, 1.0, 0.2, 1.0],   # 3 m: gap (3 - 1) / 10
        [-1.0, 0.0, 0.5, 1.0],  # 6 m
        [0.0, 0.0, 1.0, 0.0],   # the absent one
    ], atol=1e-6)


def test_others_leave_out_the_agent_itself_and_inactive_agents():
    writer = _writer("others", 1, ENTITY_FIELDS)
    offset, dist = pairwise(AGENTS.astype(np.float32), AGENTS.astype(np.float32))
    writer.write_others("others", offset, dist, np.array([[True, True]]), 2 * TOUCH)
    np.testing.assert_allclose(writer.view("others")[0], [[[1.0, 0.0, 0.8, 1.0]], [[-1.0, 0.0, 0.8, 1.0]]], atol=1e-6)
    writer.write_others("others", offset, dist, np.array([[True, False]]), 2 * TOUCH)
    np.testing.assert_allclose(writer.view("others")[0, 0], [[0.0, 0.0, 1.0, 0.0]])  # agent 1 carried or lost


def test_assigned_target_and_no_target():
    writer = _writer("assigned_target", 1, ("dir_x", "dir_y", "gap", "has_target"))
    offset, dist = pairwise(AGENTS.astype(np.float32), TARGETS.astype(np.float32))
    writer.write_assigned("assigned_target", offset, dist, np.array([[0, -1]]), TOUCH)
    np.testing.assert_allclose(writer.view("assigned_target")[0, :, 0], [[0.6, 0.8, 0.4, 1.0], [0.0, 0.0, 1.0, 0.0]],
                               atol=1e-6)


# Few distinct values, so that ties (which a plain argsort may reorder) are common.
_keys = st.sampled_from([0.0, -0.0, 0.5, 1.0, 1.0 + 2**-23, 7.25, 1e6, float(ABSENT_KEY)])


@settings(max_examples=200, deadline=None)
@given(hnp.arrays(np.float32, hnp.array_shapes(min_dims=1, max_dims=3, min_side=1, max_side=12), elements=_keys))
def test_nearest_first_is_the_stable_argsort(key):
    np.testing.assert_array_equal(nearest_first(key), np.argsort(key, axis=-1, kind="stable"))
    # float64 keys (a mission goal joined to float32 distances) take numpy's stable argsort
    np.testing.assert_array_equal(nearest_first(key.astype(np.float64)), np.argsort(key, axis=-1, kind="stable"))

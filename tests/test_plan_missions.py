"""gcs.plan_missions: the rule that leaves out the waypoints just behind a vehicle, in
skip_behind and join_index, on hand-worked cases (v = 100 m/s at 18 deg/s: R = 0.318 km, six radii
1.91 km)."""

from __future__ import annotations

import math

import numpy as np

from gcs.plan_missions import join_index, skip_behind

KW = dict(turn_rate_dps=18.0, radii=6.0)
EAST = 0.0


def test_skip_behind_leaves_out_the_leading_vertices_near_and_behind_the_start():
    w = np.array([[0.0, 0.0], [-0.5, 0.2], [-1.0, -0.5], [3.0, 0.0], [4.0, 1.0]])
    assert np.array_equal(skip_behind(w, EAST, 100.0, **KW), w[[0, 3, 4]])


def test_skip_behind_stops_at_the_first_vertex_it_keeps():
    # (-2.5, 0) is behind but 2.5 km away: kept, and (-0.5, 0.1) after it too
    w = np.array([[0.0, 0.0], [-0.5, 0.0], [-2.5, 0.0], [-0.5, 0.1], [3.0, 0.0]])
    assert np.array_equal(skip_behind(w, EAST, 100.0, **KW), w[[0, 2, 3, 4]])
    # ahead (within 90 deg of the heading) and near: kept
    w = np.array([[0.0, 0.0], [0.5, 1.0], [3.0, 0.0]])
    assert np.array_equal(skip_behind(w, EAST, 100.0, **KW), w)


def test_skip_behind_always_keeps_the_start_and_the_target():
    w = np.array([[0.0, 0.0], [-0.5, 0.0], [-0.6, 0.0]])
    assert np.array_equal(skip_behind(w, EAST, 100.0, **KW), w[[0, 2]])
    assert np.array_equal(skip_behind(w, None, 100.0, **KW), w)  # no heading: nothing left out
    assert np.array_equal(skip_behind(w[:2], EAST, 100.0, **KW), w[:2])


def test_join_index_passes_the_waypoints_just_behind_the_vehicle():
    # before the first leg's start (t = 0 on it) but that start is 0.58 km behind: the next one
    w = np.array([[-0.5, 0.3], [-0.4, 3.0], [5.0, 3.0]])
    assert join_index((0.0, 0.0), EAST, w, 100.0, **KW) == 1
    # heading west, the same start is ahead: it is flown to
    assert join_index((0.0, 0.0), math.pi, w, 100.0, **KW) == 0
    # never past the target, however near behind it is
    w = np.array([[-0.5, 0.3], [-0.6, 0.2]])
    assert join_index((0.0, 0.0), EAST, w, 100.0, **KW) == 1

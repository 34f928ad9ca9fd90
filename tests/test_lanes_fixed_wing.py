"""planner.lanes.fixed_wing_route: the lane route re-ordered and extended for a fixed-wing turn radius."""

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.lanes import fixed_wing_route


def boustrophedon(n_pass: int, length_km: float, sr_km: float) -> np.ndarray:
    pts = []
    for k in range(n_pass):
        y = (k + 0.5) * sr_km
        a, b = [0.0, y], [length_km, y]
        pts += [a, b] if k % 2 == 0 else [b, a]
    return np.asarray(pts)


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 60), st.floats(0.5, 20.0), st.sampled_from([0.025, 0.05, 0.1, 0.2]),
       st.floats(0.0, 0.6), st.floats(0.0, 1.5), st.integers(0, 4))
def test_every_pass_flown_once_on_its_line(n, length, sr, radius, lead, arcs):
    w = boustrophedon(n, length, sr)
    r = fixed_wing_route(w, turn_radius_km=radius, lead_km=lead, arc_points=arcs)
    assert len(r) == 2 * n + arcs * (n - 1)
    # the pass legs are every (arcs + 2)-th pair: each lies on one original pass line, extended by lead
    legs = [(r[i], r[i + 1]) for i in range(0, len(r), arcs + 2)]
    ys = sorted(round(a[1], 9) for a, _ in legs)
    assert ys == sorted(round(p[1], 9) for p in w[0::2])  # each pass exactly once
    for a, b in legs:
        assert a[1] == pytest.approx(b[1])
        assert sorted([a[0], b[0]]) == pytest.approx([-lead, length + lead])
    # direction alternates: each pass starts at the end where the previous one finished
    for (a0, b0), (a1, b1) in zip(legs, legs[1:]):
        assert np.sign(b0[0] - a0[0]) == -np.sign(b1[0] - a1[0])
    # the original passes are covered by the route
    line = shapely.LineString(r)
    for a, b in zip(w[0::2], w[1::2]):
        assert line.buffer(1e-6).covers(shapely.LineString([a, b]))


def test_turns_wider_than_the_turn_diameter_where_possible():
    sr, radius = 0.1, 0.39  # 100 m lanes, a 390 m turn radius
    w = boustrophedon(100, 20.0, sr)
    r = fixed_wing_route(w, turn_radius_km=radius, lead_km=0.8, arc_points=0)
    ys = r[0::2, 1]
    jumps = np.abs(np.diff(ys))
    assert np.all(jumps >= 2 * radius - 1e-9)
    # the connectors cost about one turn diameter each, not the whole width per pass
    extra = shapely.LineString(r).length - 100 * (20.0 + 1.6)
    assert extra < 100 * (2 * radius + 3 * sr)  # vs 100 x 20 km of passes + 9.9 km in plain order


def test_first_pass_kept_and_arcs_outside_the_strip():
    w = boustrophedon(20, 2.0, 0.1)[::-1].copy()  # a route that starts at the top
    r = fixed_wing_route(w, turn_radius_km=0.39, lead_km=0.8, arc_points=4)
    assert r[0, 1] == pytest.approx(w[0, 1])
    inner = r[(r[:, 0] > 0) & (r[:, 0] < 2.0)]
    assert len(inner) == 0  # no waypoint inside the strip: the turns are all beyond its ends


def test_bad_input():
    with pytest.raises(ValueError):
        fixed_wing_route(np.zeros((3, 2)), turn_radius_km=0.3, lead_km=0.5)
    with pytest.raises(ValueError):
        fixed_wing_route(np.zeros((4, 2)), turn_radius_km=-1, lead_km=0.5)

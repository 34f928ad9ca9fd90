"""Tests of planner.lanes: region frame, division into strips, boustrophedon lanes (SPEC 5, eq. 4.4)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
import shapely.affinity as aff
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon, box

from planner import lanes


def _hexagon(r: float = 8.0) -> Polygon:
    # Convex hexagon, wider than tall (long axis along x before any rotation).
    a = np.linspace(0, 2 * np.pi, 7)[:-1]
    return Polygon(np.c_[1.6 * r * np.cos(a), r * np.sin(a)])


def _l_shape() -> Polygon:
    return Polygon([(0, 0), (30, 0), (30, 4), (8, 4), (8, 12), (0, 12)])


def _footprint(passes_km: np.ndarray, sr_km: float):
    """Union of the sensor footprints: each pass buffered by SR/2 (round caps).

    The overlay runs on a 1 micrometre precision grid: GEOS's floating union of many exactly
    abutting swaths can fail (it silently dropped a 31 km^2 band of a rotated L-shape).
    """
    return shapely.union_all(shapely.buffer(shapely.linestrings(passes_km), sr_km / 2, quad_segs=8), grid_size=1e-9)


def _tiles(region, strips) -> None:
    """Strips do not overlap and their union is the region."""
    polys = [s.polygon for s in strips if not s.polygon.is_empty]
    assert sum(p.area for p in polys) == pytest.approx(region.area, rel=1e-9)
    for i in range(len(polys)):
        for j in range(i + 1, len(polys)):
            assert polys[i].intersection(polys[j]).area <= 1e-9 * region.area
    assert shapely.union_all(polys).symmetric_difference(region).area <= 1e-9 * region.area


def _covered(region, plans, sr_km: float) -> None:
    foot = shapely.union_all([_footprint(p.passes_km, sr_km) for p in plans], grid_size=1e-9)
    missing = region.difference(foot)
    # Tolerance well under one lane width: what is left is numerical dust only.
    assert missing.area <= 1e-6 * sr_km * math.sqrt(region.area)
    assert region.buffer(-0.01 * sr_km).difference(foot).area <= 1e-9 * region.area


# ----------------------------------------------------------------------------- frame


def test_frame_of_axis_aligned_rectangle_is_identity():
    f = lanes.lane_frame(box(0, 0, 60, 10))
    assert f.angle_rad == 0.0
    f2 = lanes.lane_frame(box(0, 0, 10, 60))  # tall: length along north
    assert abs(abs(f2.angle_rad) - math.pi / 2) < 1e-12 or abs(f2.angle_rad + math.pi / 2) < 1e-12


@given(st.floats(-179.0, 179.0), st.floats(20.0, 80.0), st.floats(2.0, 15.0))
@settings(max_examples=40, deadline=None)
def test_frame_finds_long_axis_of_rotated_rectangle(angle_deg, length, width):
    region = aff.rotate(box(0, 0, length, width), angle_deg, origin=(3.0, -2.0))
    f = lanes.lane_frame(region)
    # Axis direction modulo pi.
    d = (f.angle_rad - math.radians(angle_deg)) % math.pi
    assert min(d, math.pi - d) < 1e-7
    x0, y0, x1, y1 = f.geom_to_aligned(region).bounds
    assert x1 - x0 == pytest.approx(length, rel=1e-9)
    assert y1 - y0 == pytest.approx(width, rel=1e-9)
    pts = np.array([[1.0, 2.0], [-3.0, 7.5]])
    assert np.allclose(f.from_aligned(f.to_aligned(pts)), pts)


# ----------------------------------------------------------------------------- division


def test_thesis_rectangle_equal_strips_of_20_and_30_km():
    region = box(0, 0, 60, 10)
    for n, length in ((3, 20.0), (2, 30.0)):
        _, strips = lanes.divide_region(region, n)
        assert [s.length_km for s in strips] == [length] * n
        assert [s.width_km for s in strips] == [10.0] * n
        assert [s.area_km2 for s in strips] == [length * 10.0] * n  # 200 / 300 sq-km (Figs. 4.3, 4.4)
        _tiles(region, strips)


@pytest.mark.parametrize("region", [_hexagon(), _l_shape(), aff.rotate(_l_shape(), 33, origin=(0, 0))])
@pytest.mark.parametrize("n", [1, 2, 5])
def test_equal_split_of_general_polygons_has_equal_areas_and_tiles(region, n):
    _, strips = lanes.divide_region(region, n)
    assert len(strips) == n
    for s in strips:
        assert s.area_km2 == pytest.approx(region.area / n, rel=1e-9)
    _tiles(region, strips)


def test_balanced_rectangle_matches_closed_form_and_general_solver(monkeypatch):
    aligned = box(0, 0, 60, 10)
    v_kmph = np.array([0.176, 0.22, 0.2]) * 3600
    sr_km = np.array([0.08, 0.1, 0.05])
    cuts = lanes.balanced_cuts(aligned, v_kmph, sr_km)
    # Closed form, computed here: t_i = (L_i W / SR_i + W) / v_i equal for all i, sum L_i = L.
    W, L = 10.0, 60.0
    T = W * (L + sr_km.sum()) / np.sum(v_kmph * sr_km)
    assert np.allclose(np.diff(cuts), (T * v_kmph - W) * sr_km / W, rtol=1e-12)
    # A rectangle given with an extra vertex on an edge is still recognised as one.
    same = Polygon([(0, 0), (30, 0), (60, 0), (60, 10), (0, 10)])
    assert lanes.balanced_cuts(same, v_kmph, sr_km) == pytest.approx(cuts)
    # The generic solver (bisection on the finishing time) must land on the same closed form.
    monkeypatch.setattr("planner.lanes_division._is_box", lambda aligned: False)  # balanced_cuts lives there
    generic = lanes.balanced_cuts(aligned, v_kmph, sr_km)
    assert np.allclose(generic, cuts, atol=1e-8)


@pytest.mark.parametrize("region", [_hexagon(), _l_shape(), aff.rotate(_hexagon(), -50, origin=(1, 1))])
def test_balanced_split_of_general_polygon_finishes_together(region):
    v_kmph = np.array([400.0, 792.0, 520.0, 650.0])
    sr_km = np.array([0.1, 0.08, 0.1, 0.05])
    frame, strips = lanes.divide_region(region, 4, split="balanced", speed_kmph=v_kmph, sensor_range_km=sr_km)
    _tiles(region, strips)
    # Independent time per strip: eq. 4.4 generalised (A / SR + W) over eq. 4.5.
    t = [(s.area_km2 / sr + s.width_km) / v for s, sr, v in zip(strips, sr_km, v_kmph)]
    assert max(t) / min(t) - 1 < 1e-6


def test_division_rejects_bad_input():
    with pytest.raises(ValueError, match="split"):
        lanes.divide_region(box(0, 0, 60, 10), 3, split="diagonal")
    with pytest.raises(ValueError, match="at least one"):
        lanes.divide_region(box(0, 0, 60, 10), 0)
    with pytest.raises(ValueError, match="balanced"):
        lanes.divide_region(box(0, 0, 60, 10), 3, split="balanced", speed_kmph=[1.0], sensor_range_km=[0.1])
    with pytest.raises(ValueError, match=r"\(K, 2\)"):
        lanes.as_region(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="valid"):
        lanes.as_region([[0, 0], [1, 1], [1, 0], [0, 1]])  # bow tie
    with pytest.raises(ValueError, match="zero area|valid"):
        lanes.as_region([[0, 0], [1, 0], [2, 0]])
    with pytest.raises(ValueError, match="too slow"):
        lanes.balanced_cuts(box(0, 0, 60, 10), [1.0, 800.0], [0.1, 0.1])


# ----------------------------------------------------------------------------- lanes


def test_thesis_strip_lanes_match_eq_4_4_and_fig_4_2():
    region = box(0, 0, 60, 10)
    frame, strips = lanes.divide_region(region, 3)
    for s in strips:
        plan = lanes.plan_lanes(s, 0.1, frame)
        # 100 passes of 20 km spaced 100 m, first at SR/2 from the edge (Fig. 4.2).
        assert plan.passes_km.shape == (100, 2, 2)
        ys = np.unique(plan.passes_km[:, 0, 1])
        assert ys[0] == pytest.approx(0.05) and ys[-1] == pytest.approx(9.95)
        assert np.allclose(np.diff(ys), 0.1)
        assert np.allclose(np.abs(plan.passes_km[:, 1, 0] - plan.passes_km[:, 0, 0]), 20.0)
        # Eq. 4.4: D = 20 * (10 / 0.1) + 10 = 2010 km; the route is 100 * 20 + 99 * 0.1 = 2009.9 km.
        assert plan.length_km == pytest.approx(2009.9, abs=1e-9)
        assert abs(plan.length_km - 2010.0) <= 0.1 + 1e-9
        # Boustrophedon: consecutive passes fly opposite directions, joined by SR-long connectors.
        dx = plan.passes_km[:, 1, 0] - plan.passes_km[:, 0, 0]
        assert np.all(dx[:-1] * dx[1:] < 0)
        conn = plan.waypoints_km[2::2] - plan.waypoints_km[1:-1:2]
        assert np.allclose(np.hypot(conn[:, 0], conn[:, 1]), 0.1)
    _covered(region, [lanes.plan_lanes(s, 0.1, frame) for s in strips], 0.1)


@given(
    angle=st.floats(-90.0, 90.0),
    aspect=st.floats(1.05, 12.0),
    passes=st.integers(1, 40),
    sr_m=st.sampled_from([25.0, 50.0, 80.0, 100.0, 250.0]),
    n=st.integers(1, 6),
)
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_rectangle_lane_length_agrees_with_eq_4_4_and_covers(angle, aspect, passes, sr_m, n):
    sr = sr_m / 1000.0
    width = passes * sr  # a whole number of passes, as in the thesis (WRA / SR_i = 100, 125, 200)
    length = aspect * width
    region = aff.rotate(box(0, 0, length, width), angle, origin=(0, 0))
    frame, strips = lanes.divide_region(region, n)
    plans = [lanes.plan_lanes(s, sr, frame) for s in strips]
    for s, p in zip(strips, plans):
        d44 = (length / n) * (width / sr) + width
        assert abs(p.length_km - d44) <= sr * (1 + 1e-6)
        assert abs(lanes.strip_distance_km(s.area_km2, s.width_km, sr) - d44) <= 1e-6 * d44
    _tiles(region, strips)
    _covered(region, plans, sr)


@given(
    shape=st.sampled_from(["hexagon", "L", "rotated-rect"]),
    angle=st.floats(-180.0, 180.0),
    sr_m=st.sampled_from([100.0, 200.0, 333.0, 500.0]),
    n=st.integers(1, 5),
    split=st.sampled_from(["equal", "balanced"]),
    data=st.data(),
)
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_general_polygons_are_tiled_and_covered(shape, angle, sr_m, n, split, data):
    base = {"hexagon": _hexagon(5.0), "L": _l_shape(), "rotated-rect": box(0, 0, 25, 6)}[shape]
    region = aff.rotate(base, angle, origin=(2.0, 3.0))
    sr = np.full(n, sr_m / 1000.0)
    v = np.array(data.draw(st.lists(st.floats(300.0, 800.0), min_size=n, max_size=n)))
    frame, strips = lanes.divide_region(region, n, split=split, speed_kmph=v, sensor_range_km=sr)
    _tiles(region, strips)
    plans = [lanes.plan_lanes(s, sr[0], frame) for s in strips]
    _covered(region, plans, sr[0])
    for s, p in zip(strips, plans):
        # Every waypoint is close to its strip (passes overshoot slanted edges by < SR/2 cot(angle)).
        assert shapely.distance(s.polygon, shapely.points(p.waypoints_km)).max() <= 2 * sr[0]
        # The route is never shorter than the swept area demands (A / SR), nor absurdly longer.
        assert p.length_km >= s.area_km2 / sr[0] * (1 - 1e-9)
        assert p.length_km <= lanes.strip_distance_km(s.area_km2, s.width_km, sr[0]) + 4 * s.length_km + 2 * s.width_km


def test_width_not_a_multiple_of_sensor_range_clamps_last_pass_inside():
    strip = box(0, 0, 10, 1.05)
    passes = lanes.generate_passes(strip, 0.1)
    ys = np.unique(passes[:, 0, 1])
    assert len(ys) == 11
    assert ys[-1] == pytest.approx(1.0)  # y_max - SR/2, not 1.05
    _covered(strip, [lanes.plan_lanes(lanes.cut_strips(strip, lanes.lane_frame(strip), [0, 10])[0], 0.1, lanes.lane_frame(strip))], 0.1)


def test_entry_point_picks_the_nearest_start_corner():
    region = box(0, 0, 20, 1)
    frame, (strip,) = lanes.divide_region(region, 1)
    for entry, corner in (((-1, -1), (0, 0.05)), ((25, 3), (20, 0.95)), ((21, -2), (20, 0.05)), ((-3, 2), (0, 0.95))):
        plan = lanes.plan_lanes(strip, 0.1, frame, entry_km=entry)
        assert plan.waypoints_km[0] == pytest.approx(corner)
        assert plan.length_km == pytest.approx(10 * 20 + 9 * 0.1)


def test_region_too_small_for_one_lane():
    with pytest.raises(ValueError, match="too small for one lane"):
        lanes.generate_passes(box(0, 0, 10, 0.05), 0.1)
    with pytest.raises(ValueError, match="sensor range"):
        lanes.pass_offsets_km(0, 1, 0.0)
    with pytest.raises(ValueError, match=r"\(M, 2, 2\)"):
        lanes.order_passes(np.zeros((3, 2)))

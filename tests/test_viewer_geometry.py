"""The mission viewer's geometry and chart data (gcs.viewer_geometry, gcs.viewer_plot_data,
gcs.viewer_plots) against independent computations: circles, polylines, meshes, headings,
framing, nice grid steps, the coordination and surveillance chart columns, the legend."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from scipy.spatial.transform import Rotation

from camera_checks import sees
from gcs import viewer_geometry as geo
from gcs import viewer_plot_data as plot_data
from planner.scenario import load_scenario

SC = load_scenario("thesis")


def _region() -> np.ndarray:
    return np.asarray(SC.surveillance.polygon_km, dtype=float)


# =========================================================================== pure geometry


def test_circle_segments_lie_on_their_circles():
    rng = np.random.default_rng(7)
    c = rng.uniform(0, 50, (5, 2))
    r = rng.uniform(0.5, 4.0, 5)
    seg = geo.circle_segments(c, r, z_km=0.25, n=40)
    assert seg.shape == (5 * 40, 2, 3)
    blocks = seg.reshape(5, 40, 2, 3)
    for i in range(5):
        ends = blocks[i].reshape(-1, 3)
        np.testing.assert_allclose(np.hypot(*(ends[:, :2] - c[i]).T), r[i], rtol=0, atol=1e-12)
        np.testing.assert_allclose(ends[:, 2], 0.25)
        # consecutive segments join and the ring closes
        np.testing.assert_allclose(blocks[i, 1:, 0], blocks[i, :-1, 1], atol=1e-12)
        np.testing.assert_allclose(blocks[i, 0, 0], blocks[i, -1, 1], atol=1e-12)
        # perimeter of the inscribed 40-gon: 2 n r sin(pi / n)
        per = np.linalg.norm(blocks[i, :, 1] - blocks[i, :, 0], axis=1).sum()
        assert per == pytest.approx(2 * 40 * r[i] * math.sin(math.pi / 40), rel=1e-12)
    with pytest.raises(ValueError, match="radii"):
        geo.circle_segments(c, r[:3])
    with pytest.raises(ValueError, match="positive"):
        geo.circle_segments(c, -1.0)


def test_polyline_and_polygon_segments():
    p = np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 10.0]])
    s = geo.polyline_segments(p, z_km=1.0)
    assert s.shape == (2, 2, 3)
    assert np.linalg.norm(s[:, 1] - s[:, 0], axis=1).sum() == pytest.approx(11.0)
    ring = geo.polygon_segments(np.array([[0, 0], [4, 0], [4, 3], [0, 0]]))  # closed input
    assert ring.shape == (3, 2, 3)
    assert np.linalg.norm(ring[:, 1] - ring[:, 0], axis=1).sum() == pytest.approx(12.0)
    with pytest.raises(ValueError, match=r"\(P, 2\)"):
        geo.polyline_segments(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="at least 2"):
        geo.polyline_segments(np.zeros((1, 2)))
    with pytest.raises(ValueError, match="finite"):
        geo.polyline_segments(np.array([[0, 0], [np.nan, 1]]))


def test_polygon_mesh_covers_a_concave_polygon_exactly():
    ell = np.array([[0, 0], [6, 0], [6, 2], [2, 2], [2, 5], [0, 5]], dtype=float)
    v, f = geo.polygon_mesh(ell, z_km=0.1)
    tri = v[f][:, :, :2]
    cross = (tri[:, 1, 0] - tri[:, 0, 0]) * (tri[:, 2, 1] - tri[:, 0, 1]) - \
            (tri[:, 1, 1] - tri[:, 0, 1]) * (tri[:, 2, 0] - tri[:, 0, 0])
    x, y = ell[:, 0], ell[:, 1]
    shoelace = 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
    assert 0.5 * np.abs(cross).sum() == pytest.approx(shoelace) == pytest.approx(18.0)
    poly = shapely.Polygon(ell)
    assert all(poly.contains(shapely.Point(c)) for c in tri.mean(axis=1))  # no triangle in the notch
    np.testing.assert_allclose(v[:, 2], 0.1)


@pytest.mark.parametrize("psi", [0.0, 0.3, math.pi / 2, 2.5, -1.2, math.pi])
def test_heading_quaternion_turns_plus_x_onto_the_heading(psi):
    w, x, y, z = geo.heading_wxyz(psi)
    fwd = Rotation.from_quat([x, y, z, w]).apply([1.0, 0.0, 0.0])  # scipy is (x, y, z, w)
    np.testing.assert_allclose(fwd, [math.cos(psi), math.sin(psi), 0.0], atol=1e-12)


def test_dart_points_along_plus_x_and_mast_stands_up():
    v, f = geo.dart_mesh(2.0)
    nose = v[np.argmax(v[:, 0])]
    assert nose[1] == 0.0 and nose[0] > 0
    assert f.max() < len(v) and f.shape[1] == 3
    mv, mf = geo.mast_mesh(1.0, 0.2)
    assert mv[:, 2].min() == 0.0 and mv[:, 2].max() == 1.0


def test_scene_frame_camera_sees_every_point():
    pts = np.vstack([SC.area_km, _region(), SC.radars_km, SC.target_km[None]])
    fr = geo.scene_frame(pts)
    # vertical and (aspect >= 1, so at least as wide as) horizontal half-angles
    assert sees(fr.camera_position_km, fr.camera_look_at_km, fr.camera_fov_rad, pts)
    assert not sees(fr.camera_position_km, fr.camera_look_at_km, fr.camera_fov_rad, pts + [0.0, 200.0])
    assert fr.grid_step_km == 10.0  # 70 km box -> 10 km cells


@pytest.mark.parametrize("span,step", [(60.0, 10.0), (70.0, 10.0), (7.0, 1.0), (3000.0, 500.0), (0.8, 0.1), (0.9, 0.2)])
def test_nice_step(span, step):  # smallest 1-2-5 step >= span / 8
    assert geo.nice_step(span) == pytest.approx(step)


def test_split_intervals_follows_nan_gaps():
    t = np.arange(10.0)
    c = np.array([1, 2, np.nan, np.nan, 5, 6, 7, np.nan, 9, np.nan])
    runs = plot_data.split_intervals(t, c)
    assert [list(r[0]) for r in runs] == [[0, 1], [4, 5, 6], [8]]
    with pytest.raises(ValueError, match="increasing"):
        plot_data.split_intervals(t[::-1], c)
    # the executive's format: each interval sampled with linspace, NaN after each (theta
    # too); a one-velocity band is linspace(a, a, n) -> one point
    th = np.concatenate([np.linspace(290.4, 423.5, 5), [np.nan], np.full(4, 483.4), [np.nan]])
    cc = np.concatenate([np.linspace(1.0, 2.0, 5), [np.nan], np.full(4, 0.7), [np.nan]])
    runs = plot_data.split_intervals(th, cc)
    assert len(runs) == 2 and len(runs[0][0]) == 5 and list(runs[1][0]) == [483.4]
    pdata = plot_data.coordination_plot_data({1: (th, cc)}, window_s=[(290.4, 423.5)], arrival_t_s=400.0)
    assert pdata.labels[:2] == ("UAV 1", "UAV 1 (2)")
    assert pdata.points[:2] == (False, True)  # the one-point interval is drawn as a dot
    assert len(pdata.points) == len(pdata.labels) == len(pdata.columns) - 1


def test_coordination_plot_series_are_contiguous_and_exact():
    th = np.linspace(100.0, 200.0, 101)
    c1 = (th - 150.0) ** 2 / 1e3
    c1[40:60] = np.nan  # a gap in UAV 1's arrival set
    c2 = 0.3 + 0 * th[:50]
    window = [(110.0, 139.0), (160.0, 149.0 + 0.5)]  # second is invalid (a > b)
    with pytest.raises(ValueError, match="window"):
        plot_data.coordination_plot_data({1: (th, c1), 2: (th[:50], c2)}, window_s=window, arrival_t_s=139.0)
    pdata = plot_data.coordination_plot_data({1: (th, c1), 2: (th[:50], c2)}, window_s=[(110.0, 139.0)], arrival_t_s=125.5)
    x = pdata.columns[0]
    assert np.all(np.diff(x) > 0)
    assert pdata.labels[:3] == ("UAV 1", "UAV 1 (2)", "UAV 2")
    lo, hi = pdata.y_range
    for col in pdata.columns[1:]:
        finite = np.flatnonzero(np.isfinite(col))
        assert finite.size >= 2 and np.all(np.diff(finite) == 1)  # one run, NaN only outside
    # the curves pass through every input sample exactly
    for ser, (t, c) in zip(pdata.columns[1:4], [(th[:40], c1[:40]), (th[60:], c1[60:]), (th[:50], c2)]):
        idx = np.searchsorted(x, t)
        np.testing.assert_allclose(ser[idx], c, rtol=0, atol=1e-12)
        assert np.all(lo < c) and np.all(c < hi)
    # window bracket: a short tick at both edges, a bar along the bottom between them, nothing
    # outside [a, b + eps] and nothing above a tenth of the chart (not a tall bar over the curves)
    win = pdata.columns[4]
    fin = x[np.isfinite(win)]
    assert fin[0] == 110.0 and fin[-1] == pytest.approx(139.0, abs=1e-3)
    tick = lo + plot_data.WINDOW_TICK * (hi - lo)
    assert win[np.searchsorted(x, 110.0)] == tick and win[np.flatnonzero(np.isfinite(win))[-1]] == tick
    assert np.nanmax(win) <= lo + 0.1 * (hi - lo) and np.nanmin(win) < lo + 0.05 * (hi - lo)
    # the arrival time's line: exactly two samples, at the time, spanning the y range, labelled as
    # the mission time it is ("arrives at t", docs/glossary.md), not as an ETA (a duration)
    assert pdata.labels[4] == "arrives at t = 125.5 s"
    eta = pdata.columns[5]
    k = np.flatnonzero(np.isfinite(eta))
    assert len(k) == 2 and x[k[0]] == 125.5 and x[k[1]] == pytest.approx(125.5, abs=1e-3)
    assert sorted(eta[k]) == [lo, hi]


def test_plot_legend_folds_intervals_and_escapes():
    from gcs.viewer_plots import legend_html

    out = legend_html(("UAV 1", "UAV 1 (2)", "UAV 2", "team window", "team window", "<b>"),
                       ("rgb(1,2,3)", "rgb(1,2,3)", "rgb(4,5,6)", "grey", "grey", "red"))
    assert out.count(">UAV 1<") == 1 and "UAV 1 (2)" not in out and out.count(">team window<") == 1
    assert "&lt;b&gt;" in out and "<b>" not in out


def test_surveillance_plot_data_validates_shapes():
    a = np.round(np.arange(0.1, 1.0, 0.1), 1)
    pdata = plot_data.surveillance_plot_data(a, {"all": a * 2, "healthy": a * 3})
    assert pdata.labels == ("all", "healthy") and len(pdata.columns) == 3
    assert pdata.y_range[0] < 0.2 and pdata.y_range[1] > 2.7
    with pytest.raises(ValueError, match="expected shape"):
        plot_data.surveillance_plot_data(a, {"all": a[:5]})
    with pytest.raises(ValueError, match="increasing"):
        plot_data.surveillance_plot_data(a[::-1], {"all": a})

"""Tests of the mission viewer (gcs.viewer and its gcs.viewer_* modules): input validation,
rate limiting, port release, and the live view in a real headless Chromium (scene nodes on the
server and in the page, a non-blank screenshot, GUI controls reaching the callbacks, layer
toggles, live updates, both charts on screen). Geometry and chart data: test_viewer_geometry.py;
the feed from the GCS's news records: test_viewer_feed.py."""

from __future__ import annotations

import math
import queue
import socket
import time
import urllib.request

import numpy as np
import pytest
import shapely
from scipy.spatial import Voronoi

from browser import open_browser, viewing
from gcs.viewer import MissionViewer, VehiclePose, VehicleRow
from planner.scenario import load_scenario

SC = load_scenario("thesis")
IDS = [v.id for v in SC.vehicles]
RADAR_RANGE_KM = 3.0
PATH_KM = {  # synthetic plans: base -> a dog-leg waypoint -> target
    v.id: np.array([v.base, 0.5 * (v.base + SC.target_km) + np.array([0.0, 6.0 * (i - 1)]), SC.target_km])
    for i, v in enumerate(SC.vehicles)
}


def _region() -> np.ndarray:
    if SC.surveillance is not None:
        return np.asarray(SC.surveillance.polygon_km, dtype=float)
    return np.array([[0.0, 60.0], [60.0, 60.0], [60.0, 70.0], [0.0, 70.0]])


def _voronoi_km() -> np.ndarray:
    """Finite Voronoi ridges of the radar sites clipped to the area (independent of planner)."""
    vor = Voronoi(SC.radars_km)
    area = shapely.Polygon(SC.area_km)
    out = []
    for ridge in vor.ridge_vertices:
        if -1 in ridge:
            continue
        clipped = shapely.LineString(vor.vertices[ridge]).intersection(area)
        if clipped.geom_type == "LineString" and not clipped.is_empty:
            out.append(np.asarray(clipped.coords)[:2])
    return np.array(out)


def _lanes_km() -> dict[int, np.ndarray]:
    """Boustrophedon lanes in equal strips of the region, 2 km apart."""
    r = _region()
    lo, hi = r.min(axis=0), r.max(axis=0)
    w = (hi[0] - lo[0]) / len(IDS)
    lanes = {}
    for i, vid in enumerate(IDS):
        pts = []
        for j, y in enumerate(np.arange(lo[1] + 1.0, hi[1], 2.0)):
            xs = [lo[0] + i * w + 0.5, lo[0] + (i + 1) * w - 0.5]
            pts += [[xs[j % 2], y], [xs[1 - j % 2], y]]
        lanes[vid] = np.array(pts)
    return lanes


def _feed(viewer: MissionViewer) -> None:
    viewer.set_scene(
        area_km=SC.area_km, radars_km=SC.radars_km, radar_range_km=RADAR_RANGE_KM,
        target_km=SC.target_km, bases_km={v.id: v.base for v in SC.vehicles},
        region_km=_region(), voronoi_segments_km=_voronoi_km(), vehicle_ids=IDS,
        altitudes_rel_m={v.id: v.altitude_rel_m for v in SC.vehicles})
    viewer.set_paths(PATH_KM)
    viewer.set_paths({v.id: [np.array([v.base, SC.target_km])] for v in SC.vehicles}, kind="candidate")
    viewer.set_lanes(_lanes_km())
    for step in range(5):
        viewer.update_vehicles({v.id: _state_along(v.id, 0.05 * step) for v in SC.vehicles})
        assert viewer.flush(10.0)  # each pose drawn: a trail of five points, whatever the load
    viewer.set_status(mission_time_s=123.4, speedup=100.0, paused=False, team=IDS, arrival_t_s=507.1,
                      vehicles=[VehicleRow(i, "en route", speed_mps=126.0, cost=0.5072, v_min_mps=89.0,
                                           v_max_mps=220.0) for i in IDS])
    viewer.log_event(0.0, "healthy plan: team 1, 2, 3, ETA 507.1 s")
    viewer.log_event(100.0, "UAV 1 actuator fault k = 0.545: re-plan")
    th = np.linspace(290.0, 520.0, 231)
    c1 = 0.5 + ((th - 450.0) / 200.0) ** 2
    c1[(th > 423.5) & (th < 483.4)] = np.nan
    viewer.set_coordination_plot({1: (th, c1), 2: (th, 0.8 + ((th - 400.0) / 300.0) ** 2), 3: (th, 0.6 + 0 * th)},
                                 window_s=[(290.4, 423.5), (483.4, 507.1)], arrival_t_s=507.1)
    alphas = np.round(np.arange(0.1, 1.0, 0.1), 1)
    viewer.set_surveillance_plot(alphas, {"all": 20.0 + 5.0 * alphas, "healthy": 18.0 + 9.0 * alphas})
    assert viewer.flush(10.0)


def _state_along(vid: int, f: float) -> VehiclePose:
    p = PATH_KM[vid]
    d = p[1] - p[0]
    pos = p[0] + f * d
    return VehiclePose(float(pos[0]), float(pos[1]), SC.vehicle(vid).altitude_rel_m,
                       float(math.atan2(d[1], d[0])), speed_mps=126.0)


# =========================================================================== viewer, no browser


def test_viewer_rejects_bad_input_in_the_callers_thread():
    v = MissionViewer(port=0)  # never started: validation needs no server
    good = dict(area_km=SC.area_km, radars_km=SC.radars_km, radar_range_km=3.0, target_km=SC.target_km,
                bases_km={1: [0, 0]}, vehicle_ids=[1])
    with pytest.raises(ValueError, match="area_km"):
        v.set_scene(**{**good, "area_km": np.zeros((4, 3))})
    with pytest.raises(ValueError, match="radar_range_km"):
        v.set_scene(**{**good, "radar_range_km": np.ones(2)})
    with pytest.raises(ValueError, match="target_km"):
        v.set_scene(**{**good, "target_km": [1, 2, 3]})
    with pytest.raises(ValueError, match="unique"):
        v.set_scene(**{**good, "vehicle_ids": [1, 1]})
    with pytest.raises(ValueError, match="voronoi"):
        v.set_scene(**{**good, "voronoi_segments_km": np.zeros((3, 2))})
    with pytest.raises(ValueError, match="kind"):
        v.set_paths({1: PATH_KM[1]}, kind="best")
    with pytest.raises(ValueError, match="at least 2"):
        v.set_paths({1: np.zeros((1, 2))})
    with pytest.raises(ValueError, match="VehiclePose"):  # the string-keyed dicts of old
        v.update_vehicles({1: dict(x_km=0.0, y_km=0.0, altitude_rel_m=1000.0, heading_rad=0.0)})
    with pytest.raises(ValueError, match="finite"):
        v.update_vehicles({1: VehiclePose(math.nan, 0.0, 1000.0, 0.0)})
    with pytest.raises(ValueError, match="VehicleRow"):
        v.set_status(mission_time_s=0.0, speedup=1.0, paused=False, team=[1], arrival_t_s=None,
                     vehicles=[dict(id=1, state="strike")])
    with pytest.raises(ValueError, match="port"):
        MissionViewer(port=70000)


def test_update_vehicles_is_cheap_and_rate_limited():
    rate = 5.0
    with MissionViewer(port=0, max_rate_hz=rate, trail_rate_hz=rate) as v:
        v.set_scene(area_km=SC.area_km, radars_km=SC.radars_km, radar_range_km=3.0, target_km=SC.target_km,
                    bases_km={1: SC.vehicle(1).base}, vehicle_ids=[1])
        assert v.flush(10.0)
        t0 = time.monotonic()
        n = 0
        while time.monotonic() - t0 < 0.8:  # the "MAVLink loop": thousands of calls
            v.update_vehicles({1: VehiclePose(1.0 + 0.001 * n, 5.0, 1000.0, 0.0)})
            n += 1
        elapsed = time.monotonic() - t0
        assert v.flush(10.0)
        trail = v.server.scene.get_handle_by_name("/vehicles/1/trail")
        drawn = len(trail.points) + 1  # segments + 1 = trail points, one per applied update
        assert n > 1000
        assert 2 <= drawn <= rate * elapsed + 3, (n, drawn, elapsed)
        marker = v.server.scene.get_handle_by_name("/vehicles/1/marker")
        assert marker.position[0] == pytest.approx(1.0 + 0.001 * (n - 1), abs=1e-6)  # latest wins


def test_set_scene_again_resets_the_view():
    with MissionViewer(port=0) as v:
        _feed(v)
        assert "/vehicles/3/path" in v.node_names()
        v.set_scene(area_km=[[0, 0], [10, 0], [10, 10], [0, 10]], radars_km=np.zeros((0, 2)),
                    radar_range_km=1.0, target_km=[9, 9], bases_km={7: [1, 1]}, vehicle_ids=[7])
        v.set_paths({7: [[1, 1], [5, 2], [9, 9]]})
        assert v.flush(10.0)
        names = v.node_names()
        assert not any(n.startswith(("/vehicles/1", "/vehicles/2", "/vehicles/3", "/radars", "/voronoi",
                                     "/region", "/bases/1")) for n in names), names
        for gone in ("/vehicles/1/path", "/vehicles/3/marker", "/radars/sites", "/region/fill"):
            assert v.server.scene.get_handle_by_name(gone) is None, gone
        assert {"/vehicles/7/path", "/bases/7", "/target", "/area/outline"} <= set(names)


def _port_accepts(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(0.5)
        return s.connect_ex(("127.0.0.1", port)) == 0


def test_stop_frees_the_port_and_the_viewer_binds_loopback():
    v = MissionViewer(port=0).start()
    port = v.port
    try:
        assert v.url == f"http://127.0.0.1:{port}"
        with urllib.request.urlopen(v.url, timeout=10) as r:
            assert r.status == 200 and b"<html" in r.read(2000).lower()
    finally:
        v.stop()
    assert not _port_accepts(port)
    # the port is really free: a new viewer gets exactly it (viser would move on if busy)
    v2 = MissionViewer(port=port).start()
    try:
        assert v2.port == port
    finally:
        v2.stop()
    assert not _port_accepts(port)


# =========================================================================== headless Chromium


EXPECTED_NODES = [
    "/area/outline", "/radars/sites", "/radars/ranges", "/voronoi", "/target", "/region/fill",
    *[f"/bases/{i}" for i in IDS],
    *[f"/vehicles/{i}/{leaf}" for i in IDS for leaf in ("path", "candidates", "lanes", "marker", "trail")],
]


@pytest.fixture(scope="module")
def live():
    calls: queue.Queue = queue.Queue()
    holder: dict = {}

    def on_fault(vid, k):  # what the GCS does: re-plan and log it
        calls.put(("fault", vid, k))
        holder["viewer"].log_event(130.0, f"re-plan after UAV {vid} fault k = {k:.3f}")

    viewer = MissionViewer(port=0, on_fault=on_fault, on_speedup=lambda x: calls.put(("speedup", x)),
                           on_pause=lambda p: calls.put(("pause", p)))
    holder["viewer"] = viewer
    viewer.start()
    try:
        _feed(viewer)
        with viewing(viewer.url, EXPECTED_NODES, showing="507.1", width=1400, height=900) as browser:
            yield viewer, browser, calls
    finally:
        viewer.stop()


def _drain(calls: queue.Queue, timeout_s: float = 15.0):
    return calls.get(timeout=timeout_s)


def _by_label(browser, label: str):
    from selenium.webdriver.common.by import By

    lab = browser.driver.find_element(By.XPATH, f"//label[normalize-space(.)='{label}']")
    return browser.driver.find_element(By.ID, lab.get_attribute("for"))


def _button(browser, text: str):
    from selenium.webdriver.common.by import By

    return browser.driver.find_element(By.XPATH, f"//button[normalize-space(.)='{text}']")


def _open_folder(browser, title: str, shows: str) -> None:
    """Expand a collapsed panel folder by clicking its title, until its control ``shows`` is visible."""
    from selenium.webdriver.common.by import By

    visible = ("const l = [...document.querySelectorAll('label')].find(x => x.innerText.trim() === arguments[0]);"
               "return !!l && l.offsetParent !== null;")
    if not browser.js(visible, shows):
        browser.driver.find_element(By.XPATH, f"//*[normalize-space(text())='{title}']").click()
        browser.wait_js(visible, shows, timeout_s=10)


def test_browser_scene_holds_the_expected_objects(live):
    viewer, browser, _ = live
    names = set(viewer.node_names())
    for n in EXPECTED_NODES:
        assert n in names
        assert viewer.server.scene.get_handle_by_name(n) is not None, n  # viser's own registry
    # drawn geometry equals the data fed in
    ranges = viewer.server.scene.get_handle_by_name("/radars/ranges").points
    R = len(SC.radars_km)
    assert ranges.shape == (R * 72, 2, 3)
    ends = ranges.reshape(R, -1, 3)[:, :, :2]
    np.testing.assert_allclose(np.hypot(*(ends - SC.radars_km[:, None, :]).transpose(2, 0, 1)),
                               RADAR_RANGE_KM, atol=1e-4)
    for vid, p in PATH_KM.items():
        seg = viewer.server.scene.get_handle_by_name(f"/vehicles/{vid}/path").points
        np.testing.assert_allclose(seg[:, 0, :2], p[:-1], atol=1e-4)
        np.testing.assert_allclose(seg[:, 1, :2], p[1:], atol=1e-4)
        np.testing.assert_allclose(seg[:, :, 2], SC.vehicle(vid).altitude_rel_m / 1000 + 0.05, atol=1e-4)
    # the page's own scene tree (the client side) holds them; candidates hidden by default
    state = browser.js(
        "const s = window.__viserSceneTree.getState(); const o = {};"
        "for (const k in s) o[k] = s[k].effectiveVisibility; return o;")
    for n in EXPECTED_NODES:
        assert n in state, n
    assert state["/vehicles/1/path"] is True and state["/vehicles/1/candidates"] is False
    # ... and three.js objects exist for them in the rendered scene
    mounted = browser.js("const m = window.__viserMutable.nodeRefFromName;"
                         "return arguments[0].filter(n => m[n] && m[n].isObject3D);", EXPECTED_NODES)
    assert sorted(mounted) == sorted(EXPECTED_NODES)


def _canvas(browser, *, settle_timeout_s: float = 8.0) -> np.ndarray:
    """The 3-D view once it has settled (viser renders at a lower pixel ratio for a moment
    after a change): two consecutive captures 0.3 s apart agree."""
    x, y, w, h = browser.canvas_rect()
    prev = None
    deadline = time.monotonic() + settle_timeout_s
    while True:
        view = browser.screenshot()[y : y + h, x : x + w]
        if prev is not None and (np.abs(view.astype(int) - prev).max(axis=2) > 40).sum() < 30:
            return view
        if time.monotonic() > deadline:
            return view
        prev = view.astype(int)
        time.sleep(0.3)


def _bluish(view: np.ndarray) -> int:
    """UAV 1's colour family (VEHICLE_COLOURS[0] is blue; the renderer's colour management
    shifts exact RGB values, so match the hue, not the triple)."""
    r, g, b = (view[..., i].astype(int) for i in range(3))
    return int(((b > r + 80) & (b > g + 30)).sum())


def _reddish(view: np.ndarray) -> int:
    """Radar masts, exposure circles and the target (red with g ~ b; excludes orange UAV 2)."""
    r, g, b = (view[..., i].astype(int) for i in range(3))
    return int(((r > g + 60) & (r > b + 60) & (np.abs(g - b) < 25)).sum())


def test_browser_screenshot_is_not_blank_and_shows_paths_and_radars(live):
    viewer, browser, _ = live
    view = _canvas(browser)
    assert view.shape[0] > 300 and view.shape[1] > 500
    assert view.astype(float).mean(axis=2).std() > 8.0  # not a blank canvas
    assert _bluish(view) > 300
    assert _reddish(view) > 1000


def test_browser_panel_shows_status_table_and_events(live):
    _, browser, _ = live
    text = browser.js("return document.body.innerText")
    assert "Mission time" in text and "123.4 s" in text and "100×" in text
    assert "arrives at" in text and "507.1 s" in text
    assert "0.5072" in text and "89–220" in text
    assert "UAV 1 actuator fault k = 0.545: re-plan" in text
    assert browser.js("return Object.keys(window.__viserTestpoints.uplots || {}).length") == 2


def test_browser_both_charts_are_above_the_fold(live):
    """Mission line, vehicle table and both charts on screen without scrolling (1400 x 900)."""
    _, browser, _ = live
    got = browser.wait_js(
        "const u = [...document.querySelectorAll('.uplot')]; if (u.length < 2) return null;"
        "return [window.innerHeight, ...u.map(e => e.getBoundingClientRect().bottom)];", timeout_s=15)
    height, *bottoms = got
    assert len(bottoms) == 2 and all(0 < b <= height for b in bottoms), got


def test_browser_marker_follows_live_updates(live):
    viewer, browser, _ = live
    viewer.update_vehicles({2: VehiclePose(30.0, 20.0, 1500.0, 1.0)})
    assert viewer.flush(10.0)
    pos = browser.wait_js(
        "const o = window.__viserMutable.nodeRefFromName['/vehicles/2/marker'];"
        "return o && Math.abs(o.position.x - 30) < 1e-3 ? [o.position.x, o.position.y, o.position.z,"
        " o.quaternion.w, o.quaternion.z] : null;", timeout_s=15)
    np.testing.assert_allclose(pos, [30.0, 20.0, 1.5, math.cos(0.5), math.sin(0.5)], atol=1e-4)


def test_browser_fault_speedup_and_pause_controls_reach_the_callbacks(live):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    viewer, browser, calls = live
    _button(browser, "UAV 2").click()  # the vehicle selector: plain buttons
    browser.wait_js("return document.body.innerText.includes('Selected UAV 2')", timeout_s=10)
    k = _by_label(browser, "Fault: k")
    k.send_keys(Keys.CONTROL, "a")
    k.send_keys("0.545")
    browser.wait_js("return arguments[0].value === '0.545'", k, timeout_s=5)
    time.sleep(0.3)  # let the typed value reach the server before the click
    _button(browser, "Inject fault").click()
    kind, vid, kk = _drain(calls)
    assert (kind, vid) == ("fault", 2) and kk == pytest.approx(0.545, abs=1e-9)
    browser.wait_js("return document.body.innerText.includes('re-plan after UAV 2 fault k = 0.545')",
                    timeout_s=15)

    _button(browser, "1000×").click()
    assert _drain(calls) == ("speedup", 1000.0)
    _button(browser, "Pause").click()
    assert _drain(calls) == ("pause", True)
    browser.wait_js("return [...document.querySelectorAll('button')].some(b => b.innerText.trim() === 'Resume')",
                    timeout_s=10)
    _button(browser, "Resume").click()
    assert _drain(calls) == ("pause", False)
    assert calls.empty()


def test_browser_layer_toggle_hides_planned_paths(live):
    viewer, browser, _ = live

    def wait_visible(flag: bool) -> None:
        browser.wait_js("const s = window.__viserSceneTree.getState();"
                        "return s['/vehicles/1/path'].effectiveVisibility === arguments[0];", flag, timeout_s=15)

    before = _canvas(browser)
    _open_folder(browser, "Layers", "Planned paths")  # collapsed by default, under the plots and controls
    box = _by_label(browser, "Planned paths")
    box.click()
    wait_visible(False)
    assert all(viewer.server.scene.get_handle_by_name(f"/vehicles/{i}/path").visible is False for i in IDS)
    assert viewer.server.scene.get_handle_by_name("/vehicles/1/lanes").visible is True  # other layers stay
    hidden = _canvas(browser)
    box.click()
    wait_visible(True)
    restored = _canvas(browser)
    changed = np.abs(hidden.astype(int) - before.astype(int)).max(axis=2) > 40
    back = np.abs(restored.astype(int) - before.astype(int)).max(axis=2) > 40
    assert changed.sum() > 1000, changed.sum()  # three 4 px paths disappeared ...
    assert _bluish(hidden) < _bluish(before) - 300  # ... among them UAV 1's blue one
    assert back.sum() < 0.1 * changed.sum(), (back.sum(), changed.sum())  # ... and came back


def test_stop_with_a_browser_connected_frees_the_port():
    viewer = MissionViewer(port=0).start()
    port = viewer.port
    browser = open_browser(width=800, height=600)
    try:
        viewer.set_scene(area_km=SC.area_km, radars_km=SC.radars_km, radar_range_km=3.0,
                         target_km=SC.target_km, bases_km={}, vehicle_ids=[])
        browser.open(viewer.url)
        browser.wait_for_viser(["/radars/sites"], timeout_s=60)
        viewer.stop()
        assert not _port_accepts(port)
        with socket.socket() as s:  # a new server (SO_REUSEADDR, as any server sets) can bind
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            s.bind(("127.0.0.1", port))
            s.listen()
    finally:
        browser.close()
        viewer.stop()

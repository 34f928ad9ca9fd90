"""gcs.mission_files: QGroundControl .plan and QGC WPL 110 files, written, read back, and read by MAVProxy's loader."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from pymavlink import mavwp
from pymavlink.dialects.v20 import ardupilotmega as mavlink

import gcs.mission_files
import gcs.mission_items
from gcs.mission_files import check_mission, read_plan, read_wpl, typed_speed_mps, write_plan, write_wpl
from gcs.mission_items import missions_equal, strike_mission
from mavwire import MissionItem
from planner.scenario import Origin

ORIGIN = Origin(45.0, -75.0, 0.0)


def sample_mission():
    wps = np.array([[2.0, 5.0], [10.0, 10.0], [20.0, 12.5], [55.0, 25.0]])
    return strike_mission(wps, origin=ORIGIN, altitude_m=1000.0, airspeed_mps=106.8)


def test_plan_file_round_trip_and_qgc_schema(tmp_path):
    items = sample_mission()
    p = write_plan(tmp_path / "v1.plan", items, home=(45.01, -74.97, 0.0))
    doc = json.loads(p.read_text())
    assert doc["fileType"] == "Plan" and doc["mission"]["plannedHomePosition"] == [45.01, -74.97, 0.0]
    qitems = doc["mission"]["items"]
    assert all(q["type"] == "SimpleItem" and len(q["params"]) == 7 for q in qitems)
    assert qitems[1]["frame"] == mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT  # QGC stores degrees
    assert qitems[1]["params"][4] == pytest.approx(items[1].x_degE7 / 1e7, abs=1e-12)
    assert doc["mission"]["cruiseSpeed"] == 107.0  # 106.8 m/s, as a person would type it
    assert doc["mission"]["firmwareType"] == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    back = read_plan(p)
    assert back.items == items and missions_equal(back.items, items)
    assert (back.home_lat_deg, back.home_lon_deg, back.home_alt_m) == (45.01, -74.97, 0.0)
    # NaN params survive as null
    nan_items = (MissionItem(seq=0, frame=6, command=16, param4=math.nan, x_degE7=1, y_degE7=2, z_m=3.0),)
    p2 = write_plan(tmp_path / "nan.plan", nan_items, home=(0.0, 0.0, 0.0))
    assert json.loads(p2.read_text())["mission"]["items"][0]["params"][3] is None
    assert missions_equal(read_plan(p2).items, nan_items)


def test_wpl_round_trip_and_mavproxy_loader(tmp_path):
    items = sample_mission()
    p = write_wpl(tmp_path / "v1.waypoints", items, home=(45.01, -74.97, 12.5))
    assert p.read_text().splitlines()[0] == "QGC WPL 110"
    back = read_wpl(p)
    assert back.items == items
    assert (back.home_lat_deg, back.home_lon_deg, back.home_alt_m) == (45.01, -74.97, 12.5)
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(p)) == len(items) + 1  # home + items, as MAVProxy's `wp load` reads it
    home = loader.wp(0)
    assert (home.x, home.y, home.z) == (45.01, -74.97, 12.5)
    for i, it in enumerate(items):
        w = loader.wp(i + 1)
        assert (w.seq, w.command, w.autocontinue) == (i + 1, it.command, it.autocontinue)
        assert w.frame == (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT if it.frame == 6 else it.frame)
        if it.frame == 6:
            assert round(w.x * 1e7) == it.x_degE7 and round(w.y * 1e7) == it.y_degE7
        assert (np.float32(w.param2), np.float32(w.z)) == (np.float32(it.param2), np.float32(it.z_m))


def test_file_readers_reject_bad_files(tmp_path):
    bad = tmp_path / "bad.plan"
    bad.write_text("{not json")
    with pytest.raises(ValueError, match="not JSON"):
        read_plan(bad)
    bad.write_text(json.dumps({"fileType": "Plan", "mission": {"items": [{"type": "ComplexItem"}]}}))
    with pytest.raises(ValueError, match="SimpleItem"):
        read_plan(bad)
    w = tmp_path / "bad.waypoints"
    w.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n1\t0\t3\t16\t0\n")
    with pytest.raises(ValueError, match="12 values"):
        read_wpl(w)
    w.write_text("QGC WPL 100\n")
    with pytest.raises(ValueError, match="QGC WPL 110"):
        read_wpl(w)
    with pytest.raises(ValueError, match="seq"):
        write_wpl(tmp_path / "x.waypoints", [MissionItem(seq=1, frame=6, command=16)], home=(0, 0, 0))


def test_check_mission_and_typed_speed():
    a, b = MissionItem(seq=0, frame=6, command=16), MissionItem(seq=1, frame=6, command=16)
    assert check_mission([a, b]) == (a, b) and check_mission([]) == ()
    with pytest.raises(ValueError, match="expected seq 1, got 0"):
        check_mission([a, a])
    with pytest.raises(ValueError, match="expected a MissionItem"):
        check_mission([a, "waypoint"])
    assert [typed_speed_mps(v) for v in (106.8, 10.0, 9.96, 9.94)] == [107.0, 10.0, 10.0, 9.9]


def test_mission_items_still_exports_the_file_names():
    for name in gcs.mission_files.__all__:
        if name != "check_mission":
            assert getattr(gcs.mission_items, name) is getattr(gcs.mission_files, name), name

"""gcs.mission_items: builders (SPEC 7 mission shape), wire round trip; files: tests/test_mission_files.py."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.mission_items import missions_equal, renumber, strike_mission, surveillance_mission
from mavwire import MissionItem
from planner.scenario import Origin

ORIGIN = Origin(45.0, -75.0, 0.0)
# WGS-84, for an independent small-offset conversion (meridian / prime-vertical radii)
A_KM, E2 = 6378.137, 6.69437999014e-3


def small_offset_deg(lat0_deg, east_km, north_km):
    s2 = math.sin(math.radians(lat0_deg)) ** 2
    m = A_KM * (1 - E2) / (1 - E2 * s2) ** 1.5
    n = A_KM / math.sqrt(1 - E2 * s2)
    return math.degrees(north_km / m), math.degrees(east_km / (n * math.cos(math.radians(lat0_deg))))


def ecef_km(lat_deg, lon_deg, h_km=0.0):
    la, lo = math.radians(lat_deg), math.radians(lon_deg)
    n = A_KM / math.sqrt(1 - E2 * math.sin(la) ** 2)
    return np.array([(n + h_km) * math.cos(la) * math.cos(lo), (n + h_km) * math.cos(la) * math.sin(lo),
                     (n * (1 - E2) + h_km) * math.sin(la)])


def enu_km_of(lat_deg, lon_deg, lat0_deg, lon0_deg):
    d = ecef_km(lat_deg, lon_deg) - ecef_km(lat0_deg, lon0_deg)
    la, lo = math.radians(lat0_deg), math.radians(lon0_deg)
    east = -math.sin(lo) * d[0] + math.cos(lo) * d[1]
    north = -math.sin(la) * math.cos(lo) * d[0] - math.sin(la) * math.sin(lo) * d[1] + math.cos(la) * d[2]
    return east, north


def test_strike_mission_shape_and_geodesy():
    wps = np.array([[2.0, 5.0], [0.0, 0.1], [1.0, 0.0], [55.0, 25.0]])
    items = strike_mission(wps, origin=ORIGIN, altitude_m=1000.0, airspeed_mps=126.0)
    assert [it.seq for it in items] == [0, 1, 2, 3]
    assert items[0].command == mavlink.MAV_CMD_DO_CHANGE_SPEED
    assert (items[0].param1, items[0].param2, items[0].param3) == (0.0, 126.0, -1.0)
    nav = items[1:]
    assert all(it.command == mavlink.MAV_CMD_NAV_WAYPOINT and it.frame == mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
               and it.z_m == 1000.0 for it in nav)
    # the start is left out; the target is last
    for it, (e, n) in zip(nav[:2], wps[1:3]):
        dlat, dlon = small_offset_deg(45.0, e, n)
        # tangent plane vs ellipsoid differ by ~d^2/2R: < 0.2 m at these 1 km offsets
        assert it.lat_deg == pytest.approx(45.0 + dlat, abs=2e-6)
        assert it.lon_deg == pytest.approx(-75.0 + dlon, abs=2e-6)
    # the far target: back to the origin's tangent plane with textbook ECEF -> ENU; the item has
    # dropped the ~240 m the plane rises above the ellipsoid at 60 km, which moves E/N by < 5 m
    e, n = enu_km_of(nav[-1].lat_deg, nav[-1].lon_deg, 45.0, -75.0)
    assert math.hypot(e - 55.0, n - 25.0) < 0.005
    with_start = strike_mission(wps, origin=ORIGIN, altitude_m=1000.0, airspeed_mps=126.0, include_start=True)
    assert len(with_start) == len(items) + 1


def test_surveillance_mission_ends_with_loiter():
    lanes = np.array([[0.0, 60.0], [60.0, 60.0], [60.0, 60.1], [0.0, 60.1]])
    items = surveillance_mission(lanes, origin=ORIGIN, altitude_m=800.0, airspeed_mps=89.0, loiter_radius_m=400.0)
    assert items[0].command == mavlink.MAV_CMD_DO_CHANGE_SPEED and items[0].param2 == 89.0
    assert [it.command for it in items[1:-1]] == [mavlink.MAV_CMD_NAV_WAYPOINT] * 4
    last = items[-1]
    assert last.command == mavlink.MAV_CMD_NAV_LOITER_UNLIM and last.param3 == 400.0
    assert (last.x_degE7, last.y_degE7) == (items[-2].x_degE7, items[-2].y_degE7)
    assert [it.seq for it in items] == list(range(6))
    no_speed = surveillance_mission(lanes, origin=ORIGIN, altitude_m=800.0)
    assert no_speed[0].command == mavlink.MAV_CMD_NAV_WAYPOINT and len(no_speed) == 5


def test_builders_validate_input():
    with pytest.raises(ValueError, match=r"\(P, 2\)"):
        strike_mission(np.zeros((3, 3)), origin=ORIGIN, altitude_m=1.0, airspeed_mps=100.0)
    with pytest.raises(ValueError, match="start and at least one"):
        strike_mission(np.zeros((1, 2)), origin=ORIGIN, altitude_m=1.0, airspeed_mps=100.0)
    with pytest.raises(ValueError, match="airspeed"):
        strike_mission(np.zeros((2, 2)), origin=ORIGIN, altitude_m=1.0, airspeed_mps=0.0)
    with pytest.raises(ValueError, match="NaN"):
        surveillance_mission([[0.0, math.nan]], origin=ORIGIN, altitude_m=1.0)
    with pytest.raises(ValueError, match="seq"):
        MissionItem(seq=-1, frame=0, command=16)
    with pytest.raises(ValueError, match="lat/lon"):
        MissionItem(seq=0, frame=6, command=16, x_degE7=950_000_000)


def test_item_wire_round_trip_is_exact_and_current_is_ignored():
    enc = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    dec = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    it = MissionItem(seq=3, frame=6, command=16, param1=0.1, param2=12.345, x_degE7=451234567,
                     y_degE7=-749876543, z_m=1000.3)
    assert it.param1 != 0.1  # stored as the float32 the wire carries
    (back,) = dec.parse_buffer(it.to_message(1, 1).pack(enc))
    got = MissionItem.from_message(back)
    assert got == it
    from dataclasses import replace
    assert replace(it, current=1) == it
    assert missions_equal([it], [replace(got, current=1)])
    nan_a = MissionItem(seq=0, frame=6, command=16, param4=math.nan)
    nan_b = MissionItem(seq=0, frame=6, command=16, param4=float("nan"))
    assert nan_a != nan_b and missions_equal([nan_a], [nan_b])
    assert [i.seq for i in renumber([it, it], 5)] == [5, 6]


def test_missions_equal_through_an_autopilots_frames():
    from dataclasses import replace

    from gcs.autopilot import ARDUPILOT_PLANE
    sent = [MissionItem(seq=k, frame=6, command=16, x_degE7=450000000 + k, y_degE7=-750000000, z_m=100.0 + k,
                        param4=math.nan if k == 1 else 0.0) for k in range(3)]
    back = [replace(it, frame=3) for it in sent]  # ArduPlane reports GLOBAL_RELATIVE_ALT_INT as GLOBAL_RELATIVE_ALT
    assert missions_equal(sent, back, ARDUPILOT_PLANE.same_frame)  # NaN param4 included
    assert not missions_equal(sent, back)  # without the profile the frames differ
    assert not missions_equal(sent, back[:2] + [replace(back[2], z_m=101.0)], ARDUPILOT_PLANE.same_frame)
    assert not missions_equal(sent, [replace(back[0], frame=0)] + back[1:], ARDUPILOT_PLANE.same_frame)
    assert not missions_equal(sent, back[:1] + [replace(back[1], param4=0.0)] + back[2:], ARDUPILOT_PLANE.same_frame)

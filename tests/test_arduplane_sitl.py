"""`uavcoord run` flies a real autopilot: three ArduPlane SITL instances, end to end.

Each instance starts on the ground, disarmed, in MANUAL at its vehicle's base. The GCS arms them,
takes them off, flies the strike of the built-in `arduplane` scenario, re-plans on the faults
that `uavcoord inject` sets from outside (AIRSPEED_MAX lowered: a fault the autopilot reports),
and flies the surveillance phase. The arrival spread is measured from the vehicles' own position
tracks in the .tlog, independently of the GCS's events. Skipped where the binary named by
UAVCOORD_ARDUPLANE is absent.
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading

import numpy as np
import pytest
from pymavlink import mavutil

from arduplane_sitl import binary, start_fleet, stop_fleet
from gcs.links import free_udp_port
from planner.geodesy import geodetic_to_enu_km
from planner.scenario import load_scenario

pytestmark = pytest.mark.skipif(binary() is None, reason="UAVCOORD_ARDUPLANE does not name an ArduPlane SITL binary")

SPEEDUP = 10.0
V_MAX = 30.0  # ArduPlane's AIRSPEED_MAX in plane.parm
FAULT_V_MAX = (16, 15)  # k = 0.533 then 0.5 (AIRSPEED_MAX is an integer parameter on ArduPlane)


def arrivals_from_tlog(tlog, scenario, zero_boot_s: dict[int, float]) -> dict[int, float]:
    """Mission time of each vehicle's closest approach to the target, from its GLOBAL_POSITION_INT."""
    m = mavutil.mavlink_connection(str(tlog), dialect="ardupilotmega")
    track: dict[int, list] = {}
    while (msg := m.recv_match(type="GLOBAL_POSITION_INT")) is not None:
        track.setdefault(msg.get_srcSystem(), []).append((msg.time_boot_ms / 1000.0, msg.lat * 1e-7, msg.lon * 1e-7))
    out = {}
    for v in scenario.vehicles:
        if v.id not in zero_boot_s or v.sysid not in track:
            continue
        t, lat, lon = np.asarray(track[v.sysid]).T
        xy = np.asarray(geodetic_to_enu_km(scenario.origin, lat, lon))[:, :2]
        d = np.hypot(*(xy - np.asarray(scenario.target_km)).T)
        k = int(np.argmin(d))
        if d[k] < 0.2:  # it did pass the target (within its waypoint radius and a bit)
            out[v.id] = float(t[k]) - zero_boot_s[v.id]
    return out


@pytest.mark.timeout(600)  # about 4.5 min alone on two cores; the bound is 10 min
def test_arduplane_sitl_flies_the_whole_mission(tmp_path):
    scenario = load_scenario("arduplane")
    port, op_port = free_udp_port(), free_udp_port()
    procs = start_fleet(scenario, port, tmp_path, speedup=SPEEDUP, second_port=op_port)
    report, tlog = tmp_path / "report.json", tmp_path / "flight.tlog"
    gcs = subprocess.Popen([sys.executable, "-m", "gcs", "run", "--scenario", "arduplane", "--listen",
                            f"udpin:127.0.0.1:{port}", "--no-viewer", "--report", str(report), "--tlog", str(tlog),
                            "--timeout", "420", "--discover-timeout", "60"],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    started = threading.Event()

    def read():
        for line in gcs.stdout:
            lines.append(line)
            if "missions uploaded, verified and started" in line:
                started.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        assert started.wait(timeout=180), "".join(lines[-30:])
        for after, v_max in zip((100.0, 200.0), FAULT_V_MAX):  # mission t = 100 s, then 300 s
            r = subprocess.run([sys.executable, "-m", "gcs", "inject", "--vehicle", "1", "--listen",
                                f"udpin:127.0.0.1:{op_port}", "--after", str(after), f"AIRSPEED_MAX={v_max}"],
                               capture_output=True, text=True, timeout=120)
            assert r.returncode == 0, r.stdout + r.stderr
        assert gcs.wait(timeout=480) == 0, "".join(lines[-40:])
    finally:
        if gcs.poll() is None:
            gcs.kill()
        gcs.wait()
        stop_fleet(procs)
    out = "".join(lines)
    for step in ("armed", "taking off", "airborne"):
        assert out.count(f"{step}") >= 3, out[-3000:]
    rep = json.loads(report.read_text())
    assert rep["outcome"]["succeeded"] is True
    reasons = [p["reason"] for p in rep["plans"]]
    assert reasons[0] == "initial" and "fault" in reasons
    assert [f["vehicle"] for f in rep["faults"]] == [1, 1]
    assert [f["value"] for f in rep["faults"]] == pytest.approx([v / V_MAX for v in FAULT_V_MAX], abs=1e-3)
    team = rep["plans"][-1]["team"]
    zero = {int(k): v for k, v in rep["mission_zero_boot_s"].items()}
    flown = arrivals_from_tlog(tlog, scenario, zero)
    assert sorted(flown) == sorted(team), (flown, team)
    spread = max(flown.values()) - min(flown.values())
    assert spread < 1.5, flown
    assert rep["surveillance"] is not None and set(rep["surveillance"]["finished_t_s"]) == \
        {str(i) for i in rep["surveillance"]["members"]}

"""`uavcoord run` flies a real autopilot: three ArduPlane SITL instances, end to end.

Each instance starts on the ground, disarmed, in MANUAL at its vehicle's base. The GCS arms them,
takes them off, flies the strike of the built-in `arduplane` scenario, re-plans on the faults
that `uavcoord inject` sets from outside, and flies the surveillance phase. The first fault is
one ArduPlane does not report: half thrust on its engine (SIM_ENGINE_FAIL = 4 selects the
throttle output, SIM_ENGINE_MUL = 0.5; the plane then reaches ~21.5 m/s at full throttle, k ~
0.72, and needs twice the throttle for the 13 m/s it flies), which the GCS must see in the
telemetry: suspected from the throttle, probed at v_max, measured. The second lowers
AIRSPEED_MAX, a fault the autopilot reports. The arrival spread is measured from the vehicles' own position
tracks in the .tlog, independently of the GCS's events. Skipped where the binary named by
UAVCOORD_ARDUPLANE is absent.
"""

from __future__ import annotations

import json
import re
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
#: t = 100 s: half thrust, silent; t = 300 s: AIRSPEED_MAX 15 (k = 0.5; an integer parameter on ArduPlane)
FAULTS = (("SIM_ENGINE_FAIL=4", "SIM_ENGINE_MUL=0.5"), ("AIRSPEED_MAX=15",))
K_HALF_THRUST = (0.65, 0.8)  # what the plane reaches at full throttle with half thrust, / 30 m/s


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
        for after, assignments in zip((100.0, 200.0), FAULTS):  # mission t = 100 s, then 300 s
            r = subprocess.run([sys.executable, "-m", "gcs", "inject", "--vehicle", "1", "--listen",
                                f"udpin:127.0.0.1:{op_port}", "--after", str(after), *assignments],
                               capture_output=True, text=True, timeout=120)
            assert r.returncode == 0, r.stdout + r.stderr
        assert gcs.wait(timeout=480) == 0, "".join(lines[-40:])
    finally:
        if gcs.poll() is None:
            gcs.kill()
        gcs.wait()
        stop_fleet(procs)
    out = "".join(lines)
    for step in ("armed", "taking off", "airborne"):  # each of the three said it, by name
        assert {v.id for v in scenario.vehicles} <= {int(i) for i in re.findall(rf"UAV(\d+) {step}\b", out)}, out[-3000:]
    rep = json.loads(report.read_text())
    assert rep["outcome"]["succeeded"] is True
    reasons = [p["reason"] for p in rep["plans"]]
    assert reasons[0] == "initial" and "fault" in reasons
    said = [ln for ln in lines if "probe" in ln or "fault" in ln or "suspect" in ln]
    assert [(f["vehicle"], f["source"]) for f in rep["faults"]] == [(1, "detected"), (1, "reported")], \
        (rep["faults"], rep["probes"], "".join(said[-20:]))
    detected, reported = rep["faults"]
    assert K_HALF_THRUST[0] <= detected["value"] <= K_HALF_THRUST[1]
    assert reported["value"] == pytest.approx(15 / V_MAX, abs=1e-3)
    # seen through a probe at v_max, begun after the fault and ended by the loss it found
    probes = [p for p in rep["probes"] if p["outcome"].startswith("loss found")]
    assert [p["vehicle"] for p in probes] == [1] and 100.0 < probes[0]["t_s"] < detected["detected_at_s"], \
        rep["probes"]
    assert detected["detected_at_s"] < 300.0  # before the second fault
    assert all(p["end_t_s"] < 0.9 * rep["plans"][-1]["flown_arrival_t_s"] for p in rep["probes"])
    team = rep["plans"][-1]["team"]
    zero = {int(k): v for k, v in rep["mission_zero_boot_s"].items()}
    flown = arrivals_from_tlog(tlog, scenario, zero)
    assert sorted(flown) == sorted(team), (flown, team)
    spread = max(flown.values()) - min(flown.values())
    assert spread < 1.5, flown
    assert rep["surveillance"] is not None and set(rep["surveillance"]["finished_t_s"]) == \
        {str(i) for i in rep["surveillance"]["members"]}

"""`uavcoord run` flies a second real autopilot: three PX4 SITL (SIH) fixed wings, end to end.

Each instance boots disarmed on the ground at its vehicle's base of the built-in `px4` scenario
(tests/px4_sitl.py). The GCS recognises PX4 from its HEARTBEAT, reads FW_AIRSPD_MIN/MAX, takes
the vehicles off (take-off mission, MISSION_START arms them), flies the strike and ends; each
PX4 then flies the landing its missions carry, to its base: it lands there, or, where its
landing aborts (PX4 then holds above the landing point: "Holding at .. m above landing
waypoint"), holds there; a vehicle a re-plan drops loiters at the border region. The arrival spread is measured from the vehicles' own position
tracks in the .tlog, independently of the GCS's events; the end from the vehicles' own
telemetry after the GCS has gone (the test listens on its port).

Mid-strike, an operator lowers UAV1's thrust (`uavcoord inject SIH_T_MAX=4` on its second link:
12 N -> 4 N, from ~20 to ~10.3 m/s at full throttle, measured; k ~ 0.52). PX4 reports nothing
of it but the parameter, which names no limit: the GCS must see it in the telemetry (the
fault detector) and re-plan. Skipped where UAVCOORD_PX4_DIR names no PX4 build.
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from pymavlink import mavutil

from gcs.autopilot import PX4_PLANE, FlightMode
from gcs.endpoints import free_udp_port
from planner.geodesy import geodetic_to_enu_km
from planner.scenario import load_scenario
from px4_sitl import console_notes, px4_dir, start_fleet, stop_fleet

pytestmark = pytest.mark.skipif(px4_dir() is None, reason="UAVCOORD_PX4_DIR does not name a PX4 SITL folder")

SPEED_FACTOR = 3.0  # PX4 times a mission transfer out after 5 s of its clock: 1.7 s of wall time at 3x
WALL_LIMIT_S = 780.0
FAULT_AFTER_S = 200.0  # vehicle seconds after the missions start: mid-strike (the plan's ETA ~600 s)
FAULT_THRUST_N = 4.0
#: the k (achievable / nominal top speed) such a loss may honestly be found with: at most the
#: quadratic-drag bound sqrt(4 N / 12 N) = 0.577 (12 N reaches FW_AIRSPD_MAX = 20 m/s, 6 N ~14 m/s
#: = 20 sqrt(1/2): drag ~ v^2 up there; induced drag only lowers the speed at 4 N), and not
#: below FW_AIRSPD_MIN / FW_AIRSPD_MAX = 10 / 20 (PX4's TECS gives up height, not airspeed, in an
#: underspeed); +- 0.05 for the estimate's spread and the ~ in those speeds. Measured: 0.515 +- 0.007
K_RANGE = (10.0 / 20.0 - 0.05, (FAULT_THRUST_N / 12.0) ** 0.5 + 0.05)
#: after the GCS ends, each vehicle flies home (up to ~5.5 km from the target at 10-20 m/s) and lands
#: (or holds there): budgeted in each vehicle's own time (its time_boot_ms), as PX4's clock runs
#: slower than SPEED_FACTOR x wall time on a loaded machine (150 s of wall time once ran out with
#: one vehicle still on its way), within a wall-time cap
END_WAIT_VEHICLE_S = 700.0
END_WAIT_WALL_S = 330.0
NEAR_BASE_KM = 0.3  # a landing ends on the runway at its base


class RunOutput:
    """What `uavcoord run` prints, read on a thread; ``started`` is set once its missions are."""

    def __init__(self, proc: subprocess.Popen):
        self.lines: list[str] = []
        self.started = threading.Event()
        self.reader = threading.Thread(target=self._read, args=(proc.stdout,), daemon=True)
        self.reader.start()

    def _read(self, stream) -> None:
        for line in stream:
            self.lines.append(line)
            if "missions uploaded, verified and started" in line:
                self.started.set()

    def tail(self, n: int) -> str:
        return "".join(self.lines[-n:])


def tracks_from_tlog(tlog) -> dict[int, np.ndarray]:
    """(time_boot_s, lat, lon, relative_alt_m) rows of each system's GLOBAL_POSITION_INT."""
    m = mavutil.mavlink_connection(str(tlog), dialect="ardupilotmega")
    track: dict[int, list] = {}
    while (msg := m.recv_match(type="GLOBAL_POSITION_INT")) is not None:
        track.setdefault(msg.get_srcSystem(), []).append(
            (msg.time_boot_ms / 1000.0, msg.lat * 1e-7, msg.lon * 1e-7, msg.relative_alt / 1000.0))
    return {s: np.asarray(rows) for s, rows in track.items()}


def arrivals(tracks, scenario, zero_boot_s: dict[int, float]) -> dict[int, float]:
    """Mission time of each vehicle's closest approach to the target, from its own track."""
    out = {}
    for v in scenario.vehicles:
        if v.id not in zero_boot_s or v.sysid not in tracks:
            continue
        t, lat, lon, _ = tracks[v.sysid].T
        xy = np.asarray(geodetic_to_enu_km(scenario.origin, lat, lon))
        d = np.hypot(*(xy - np.asarray(scenario.target_km)).T)
        k = int(np.argmin(d))
        if d[k] < 0.2:  # it did pass the target (PX4 turns for its next leg inside that)
            out[v.id] = float(t[k]) - zero_boot_s[v.id]
    return out


def wait_end(port: int, scenario, missions: dict) -> tuple[dict[int, str], dict[int, str]]:
    """Listen where the vehicles send (the GCS has ended) until each has ended: "landed"
    (disarmed on the ground at its base), "holding" (AUTO.LOITER: PX4 holds above its landing
    point when the landing aborts) or "loitering" (flying the NAV_LOITER_UNLIM that ends the
    mission the GCS gave it last: the border region, for a vehicle a re-plan dropped), or until
    :data:`END_WAIT_VEHICLE_S` of its own time has passed (or :data:`END_WAIT_WALL_S` of wall
    time). ``missions``: the report's, by vehicle id. How each ended, and what each that did not
    was last seen doing."""
    bases = {v.sysid: np.asarray(v.base_km) for v in scenario.vehicles}
    loiters = {v.sysid: {int(row[0]) for row in missions.get(str(v.id), ())
                         if row[2] == mavutil.mavlink.MAV_CMD_NAV_LOITER_UNLIM} for v in scenario.vehicles}
    link = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", dialect="ardupilotmega")
    ended, seen, boot0 = {}, {s: {} for s in bases}, {}
    wall_deadline = time.monotonic() + END_WAIT_WALL_S

    def waiting() -> bool:  # someone has not ended and has time left on its own clock
        return any(s not in ended and (s not in boot0 or _boot_s(seen[s]) - boot0[s] < END_WAIT_VEHICLE_S)
                   for s in bases)

    try:
        while waiting() and time.monotonic() < wall_deadline:
            msg = link.recv_match(type=["HEARTBEAT", "GLOBAL_POSITION_INT", "MISSION_CURRENT"], blocking=True,
                                  timeout=1.0)
            s = None if msg is None else msg.get_srcSystem()
            if s in bases and s not in ended:
                seen[s][msg.get_type()] = msg
                if msg.get_type() == "GLOBAL_POSITION_INT":
                    boot0.setdefault(s, _boot_s(seen[s]))
                if (how := _ended(seen[s], bases[s], loiters[s], scenario.origin)) is not None:
                    ended[s] = how
    finally:
        link.close()
    last = {s: _doing(seen[s], bases[s], scenario.origin, _boot_s(seen[s]) - boot0.get(s, 0.0))
            for s in bases if s not in ended}
    return ended, last


def _ended(seen: dict, base_km, loiter_seqs, origin) -> str | None:
    hb, pos, current = (seen.get(k) for k in ("HEARTBEAT", "GLOBAL_POSITION_INT", "MISSION_CURRENT"))
    if hb is None or pos is None:
        return None
    armed = hb.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    mode = PX4_PLANE.mode_of(hb.custom_mode)
    xy = geodetic_to_enu_km(origin, pos.lat * 1e-7, pos.lon * 1e-7)
    if not armed and pos.relative_alt < 2000 and np.hypot(*(xy - base_km)) < NEAR_BASE_KM:
        return "landed"
    if armed and mode == FlightMode.LOITER:
        return "holding"
    if armed and mode == FlightMode.AUTO and current is not None and current.seq in loiter_seqs:
        return "loitering"
    return None


def _boot_s(seen: dict) -> float:
    pos = seen.get("GLOBAL_POSITION_INT")
    return 0.0 if pos is None else pos.time_boot_ms / 1000.0


def _doing(seen: dict, base_km, origin, waited_s: float) -> str:
    """What a vehicle that has not ended was last seen doing (for the failure message)."""
    hb, pos, current = (seen.get(k) for k in ("HEARTBEAT", "GLOBAL_POSITION_INT", "MISSION_CURRENT"))
    if hb is None or pos is None:
        return f"heartbeat {hb is not None}, position {pos is not None}"
    xy = geodetic_to_enu_km(origin, pos.lat * 1e-7, pos.lon * 1e-7)
    return (f"mode {PX4_PLANE.mode_of(hb.custom_mode)}, armed {bool(hb.base_mode & 128)}, "
            f"{np.hypot(*(xy - base_km)):.2f} km from base at {pos.relative_alt / 1000:.0f} m, "
            f"item {None if current is None else current.seq}, after {waited_s:.0f} s of its time")


@pytest.mark.timeout(WALL_LIMIT_S)
def test_px4_sitl_flies_the_strike_and_lands(tmp_path):
    t0 = time.monotonic()
    scenario = load_scenario("px4")
    port, op_port = free_udp_port(), free_udp_port()
    procs = start_fleet(scenario, port, tmp_path, speed_factor=SPEED_FACTOR, operator_port=op_port)
    report, tlog = tmp_path / "report.json", tmp_path / "flight.tlog"
    options = {"--scenario": "px4", "--listen": f"udpin:127.0.0.1:{port}", "--report": report, "--tlog": tlog,
               "--timeout": 420, "--discover-timeout": 60}
    argv = [str(x) for kv in options.items() for x in kv]
    gcs = subprocess.Popen([sys.executable, "-m", "gcs", "run", "--no-viewer", *argv],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    out = RunOutput(gcs)
    try:
        assert out.started.wait(timeout=240), out.tail(30) + console_notes(tmp_path)
        r = subprocess.run([sys.executable, "-m", "gcs", "inject", "--vehicle", "1", "--listen",
                            f"udpin:127.0.0.1:{op_port}", "--after", str(FAULT_AFTER_S),
                            f"SIH_T_MAX={FAULT_THRUST_N:g}"], capture_output=True, text=True, timeout=180)
        assert r.returncode == 0, r.stdout + r.stderr
        assert gcs.wait(timeout=420) == 0, out.tail(40) + console_notes(tmp_path)
        out.reader.join(timeout=5)
        rep = json.loads(report.read_text())
        end_t0 = time.monotonic()
        ended, unended = wait_end(port, scenario, rep["missions"])
        end_wall_s = time.monotonic() - end_t0
    finally:
        if gcs.poll() is None:
            gcs.kill()
        gcs.wait()
        stop_fleet(procs)
    wall_s = time.monotonic() - t0
    text = out.tail(len(out.lines))
    for step in ("taking off", "airborne"):
        assert text.count(step) >= 3, text[-3000:]
    assert text.count("v=10-20 m/s") == 3, text[-3000:]  # FW_AIRSPD_MIN / MAX, read as PX4 encodes them
    assert rep["outcome"]["succeeded"] is True, rep["outcome"]
    assert [(f["vehicle"], f["source"]) for f in rep["faults"]] == [(1, "detected")], rep["faults"]
    (fault,) = rep["faults"]  # found after it was injected (mission time), with a k the loss can give
    assert fault["detected_at_s"] > FAULT_AFTER_S and fault["t_s"] <= fault["detected_at_s"], fault
    assert K_RANGE[0] < fault["value"] < K_RANGE[1], (fault, K_RANGE)
    assert "fault" in [p["reason"] for p in rep["plans"]], [p["reason"] for p in rep["plans"]]
    arrived = sorted(int(k) for k in rep["arrivals"])  # the team as flown: a member dropped by a re-plan is not
    zero = {int(k): v for k, v in rep["mission_zero_boot_s"].items()}
    flown = arrivals(tracks_from_tlog(tlog), scenario, zero)
    assert sorted(flown) == arrived and len(arrived) >= 2, (flown, arrived)
    spread = max(flown.values()) - min(flown.values())
    moves = [e["text"] for e in rep["events"] if "arrival moved" in e["text"]]
    print(f"PX4 SITL: arrivals {flown} (from the tracks), spread {spread:.2f} s, ended {ended} "
          f"({end_wall_s:.0f} s after the GCS), wall {wall_s:.0f} s, "
          f"{len(moves)} arrival moves logged ({sum('ahead' in t for t in moves)} earlier)")
    assert sorted(ended) == sorted(v.sysid for v in scenario.vehicles), (ended, unended)
    assert wall_s < WALL_LIMIT_S, wall_s
    plans = [(p["reason"], p.get("t_s"), p.get("eta_s")) for p in rep["plans"]]
    assert spread < 2.0, (flown, plans, text[-4000:])

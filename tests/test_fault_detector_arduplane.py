"""gcs.fault_detector and gcs.throttle_watch on telemetry recorded from ArduPlane SITL (issue 12).

The fixture (tests/data/arduplane_half_thrust.*; extracted from a run of tests/test_arduplane_sitl.py
with tools/tlog_samples.py) holds the three planes of the `arduplane` scenario from t = 5 s to
196 s of their strike: every VFR_HUD with the latest roll, and the airspeed commands the GCS
sent. At t = 100 s UAV1's engine lost half its thrust (SIM_ENGINE_FAIL = 4, SIM_ENGINE_MUL =
0.5), which ArduPlane does not report; flying 13.3 m/s it still made its speed, at twice the
throttle. At 144 s the GCS probed it at its v_max (30 m/s), and it reached ~21.5-23 m/s at full
throttle, sinking and climbing in TECS's height-speed exchange. Replayed here through the
detector as the GCS feeds it: what a real autopilot's telemetry does to it, not a model's.
"""

import gzip
from pathlib import Path

import numpy as np

from gcs.fault_detector import FlightSample, VehicleFaultDetector, VehicleModel

DATA = Path(__file__).parent / "data"
FAULT_T_S = 100.0
PROBE_T_S = 144.039  # the probe's DO_CHANGE_SPEED 30 m/s in that flight
V_MIN, V_MAX = 10.0, 30.0  # ArduPlane's AIRSPEED_MIN / AIRSPEED_MAX in plane.parm
K_HALF_THRUST = (0.65, 0.8)  # 19.5-24 m/s at full throttle / 30


def recorded():
    with gzip.open(DATA / "arduplane_half_thrust.samples.csv.gz", "rt") as f:
        samples = np.loadtxt(f, delimiter=",", skiprows=1)
    commands = np.loadtxt(DATA / "arduplane_half_thrust.commands.csv", delimiter=",", skiprows=1)
    return samples, commands


def replay(vehicle: int, t_end_s: float = np.inf):
    """Feed one plane's samples and commands in time order; (detections, times the throttle was suspected)."""
    samples, commands = recorded()
    rows = samples[(samples[:, 0] == vehicle) & (samples[:, 1] <= t_end_s)]
    cmds = commands[commands[:, 0] == vehicle]
    det = VehicleFaultDetector(vehicle, VehicleModel(V_MIN, V_MAX))
    found, suspected, i = [], [], 0
    for _, t, va, vg, thr, climb, roll in rows:
        while i < len(cmds) and cmds[i, 1] <= t:
            det.command(float(cmds[i, 1]), float(cmds[i, 2]))
            i += 1
        d = det.update(FlightSample(float(t), float(va), float(vg), float(thr), float(climb), float(roll)))
        if d is not None:
            found.append(d)
        if det.throttle.suspected:
            suspected.append(float(t))
    return found, suspected, rows


def test_the_fixture_is_what_it_says():
    samples, commands = recorded()
    assert set(samples[:, 0]) == {1.0, 2.0, 3.0}
    one = samples[samples[:, 0] == 1]
    before = one[(one[:, 1] > 60) & (one[:, 1] < FAULT_T_S) & (np.abs(one[:, 2] - 13.4) < 1.0)]
    after = one[(one[:, 1] > 110) & (one[:, 1] < PROBE_T_S) & (np.abs(one[:, 2] - 13.4) < 1.0)]
    assert np.median(before[:, 4]) < 25 < 35 < np.median(after[:, 4])  # twice the throttle for its speed
    probe = one[(one[:, 1] > PROBE_T_S + 10) & (one[:, 1] < PROBE_T_S + 40)]
    assert np.median(probe[:, 4]) >= 95 and 19.0 < np.median(probe[:, 2]) < 24.0  # full throttle, short of 30
    assert np.ptp(probe[:, 5]) > 2.0  # climbing and sinking, not level
    assert [tuple(c) for c in commands if c[0] == 1 and c[2] == V_MAX] == [(1.0, PROBE_T_S, V_MAX)]


def test_healthy_arduplane_flight_raises_nothing():
    for vehicle, t_end in ((1, FAULT_T_S), (2, np.inf), (3, np.inf)):
        found, suspected, rows = replay(vehicle, t_end)
        assert len(rows) > 900 and found == [] and suspected == [], (vehicle, found, suspected[:3])


def test_half_thrust_is_suspected_from_the_throttle_then_measured_by_the_probe():
    found, suspected, _ = replay(1)
    assert suspected and FAULT_T_S < suspected[0] < PROBE_T_S  # before the probe that flight flew
    (d,) = found
    assert K_HALF_THRUST[0] <= d.k_estimate <= K_HALF_THRUST[1]
    assert PROBE_T_S < d.detected_at_s < PROBE_T_S + 40.0  # within the probe's time (gcs.speed_probe)
    assert d.t_s >= PROBE_T_S - 1.0  # dated when it first limited the plane: the probe

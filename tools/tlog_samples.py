"""Extract the fault detector's inputs from a flight's .tlog into a compact test fixture.

The GCS writes every MAVLink message of a flight to its ``--tlog``; the report gives each
vehicle's ``mission_zero_boot_s`` (the boot time of its mission's t = 0). This writes, for
the vehicles asked, one gzipped CSV of :class:`gcs.fault_detector.FlightSample` fields (one
row per VFR_HUD, with the latest ATTITUDE's roll, stamped in mission time) and the airspeed
commands the GCS sent (DO_CHANGE_SPEED as COMMAND_LONG, and the speed items of the missions
it uploaded, in force from the mission's start)::

    python tools/tlog_samples.py RUN_DIR OUT_STEM --vehicles 1 2 3 --t0 5 --t1 195

RUN_DIR holds flight.tlog and report.json; OUT_STEM.samples.csv.gz and OUT_STEM.commands.csv
are written.
"""

from __future__ import annotations

import argparse
import gzip
import json
from pathlib import Path

from pymavlink import mavutil

SPEED_CMD = 178  # MAV_CMD_DO_CHANGE_SPEED


def extract(run: Path, vehicles: list[int], t0: float, t1: float):
    report = json.loads((run / "report.json").read_text())
    zero = {int(k): v for k, v in report["mission_zero_boot_s"].items()}
    link = mavutil.mavlink_connection(str(run / "flight.tlog"), dialect="ardupilotmega")
    t_now: dict[int, float] = {}
    roll: dict[int, float] = {}
    samples, commands = [], []
    while (m := link.recv_match(type=["VFR_HUD", "ATTITUDE", "COMMAND_LONG", "MISSION_ITEM_INT"])) is not None:
        kind, src = m.get_type(), m.get_srcSystem()
        if kind == "ATTITUDE" and src in vehicles and src in zero:
            t_now[src], roll[src] = m.time_boot_ms / 1000.0 - zero[src], m.roll
        elif kind == "VFR_HUD" and src in t_now and t0 <= t_now[src] <= t1:
            samples.append((src, t_now[src], m.airspeed, m.groundspeed, m.throttle, m.climb, roll[src]))
        elif kind == "COMMAND_LONG" and m.command == SPEED_CMD and m.target_system in t_now \
                and t0 <= t_now[m.target_system] <= t1:
            commands.append((m.target_system, t_now[m.target_system], m.param2))
        elif kind == "MISSION_ITEM_INT" and m.command == SPEED_CMD and m.target_system in vehicles \
                and t_now.get(m.target_system, -1e9) < t0:  # a mission sent before t0: its speed is in force at t0
            commands.append((m.target_system, t0, m.param2))
    return samples, commands


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--vehicles", type=int, nargs="+", required=True)
    ap.add_argument("--t0", type=float, default=0.0)
    ap.add_argument("--t1", type=float, default=1e9)
    a = ap.parse_args()
    samples, commands = extract(a.run, a.vehicles, a.t0, a.t1)
    with gzip.open(f"{a.out}.samples.csv.gz", "wt") as f:
        f.write("vehicle,t_s,airspeed_mps,groundspeed_mps,throttle_pct,climb_mps,roll_rad\n")
        f.writelines(f"{v},{t:.3f},{va:.2f},{vg:.2f},{thr},{c:.3f},{r:.4f}\n" for v, t, va, vg, thr, c, r in samples)
    Path(f"{a.out}.commands.csv").write_text("vehicle,t_s,v_mps\n" + "".join(
        f"{v},{t:.3f},{s:.3f}\n" for v, t, s in commands))
    print(f"{len(samples)} samples, {len(commands)} commands")


if __name__ == "__main__":
    main()

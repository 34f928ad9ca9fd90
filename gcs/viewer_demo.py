"""A static demo of the mission view, and capturing a running view to a PNG.

    python -m gcs.viewer_demo [--scenario thesis] [--port 8080] [--seconds 0]
    python -m gcs.viewer_demo --screenshot URL OUT.png

The demo draws a scenario with SYNTHETIC straight-line routes from each base to the
target (no planner runs) and moves the vehicles along them at v_min; ``uavcoord demo``
shows a real mission.  ``--screenshot`` uses headless Chromium (:mod:`gcs.viewer_browser`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from gcs.viewer import MissionViewer
from gcs.viewer_records import VehiclePose, VehicleRow

__all__ = ["demo_feed", "main"]

DEMO_RADAR_RING_KM = 3.0
DEMO_SPEEDUP = 10.0  # demo seconds per wall second


def demo_feed(viewer: MissionViewer, scenario_name: str) -> Callable[[float], None]:
    """Feed ``viewer`` a scenario with synthetic straight routes; returns step(t_s) that
    moves the vehicles to where they are ``t_s`` seconds after leaving their bases."""
    from planner.scenario import load_scenario

    sc = load_scenario(scenario_name)
    ids = [v.id for v in sc.vehicles]
    region = sc.surveillance.polygon_km if sc.surveillance is not None else None
    viewer.set_scene(area_km=sc.area_km, radars_km=sc.radars_km, radar_range_km=DEMO_RADAR_RING_KM,
                     target_km=sc.target_km, bases_km={v.id: v.base for v in sc.vehicles},
                     region_km=region, vehicle_ids=ids,
                     altitudes_rel_m={v.id: v.altitude_rel_m for v in sc.vehicles})
    routes = {v.id: np.array([v.base, sc.target_km]) for v in sc.vehicles}
    viewer.set_paths(routes)
    viewer.log_event(0.0, f"demo: scenario {sc.name!r}, synthetic straight routes (no planner)")

    def step(t_s: float) -> None:
        poses, rows = {}, []
        for v in sc.vehicles:
            a, b = routes[v.id]
            d = b - a
            s = min(1.0, (v.v_min_mps / 1000.0) * t_s / max(float(np.hypot(*d)), 1e-9))
            p = a + s * d
            poses[v.id] = VehiclePose(float(p[0]), float(p[1]), v.altitude_rel_m, math.atan2(d[1], d[0]), v.v_min_mps)
            rows.append(VehicleRow(v.id, "arrived" if s >= 1.0 else "en route", v.v_min_mps, None,
                                   v.v_min_mps, v.v_max_mps))
        viewer.update_vehicles(poses)
        viewer.set_status(mission_time_s=t_s, speedup=DEMO_SPEEDUP, paused=False, team=ids, arrival_t_s=None,
                          vehicles=rows)

    return step


def main(argv: list[str] | None = None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m gcs.viewer_demo", description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="thesis", help="scenario name or TOML path")
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--port", type=int, default=8080)
    ap.add_argument("--seconds", type=float, default=0.0, help="stop after this many s (0: run until Ctrl-C)")
    ap.add_argument("--screenshot", nargs=2, metavar=("URL", "OUT_PNG"),
                    help="capture a running view with headless Chromium and exit (no demo)")
    args = ap.parse_args(argv)
    if args.screenshot:
        from gcs.viewer_browser import capture

        capture(args.screenshot[0], args.screenshot[1])
        print(f"wrote {args.screenshot[1]}")
        return 0
    with MissionViewer(host=args.host, port=args.port) as viewer:
        step = demo_feed(viewer, args.scenario)
        print(f"viewer at {viewer.url} (Ctrl-C to stop)")
        t0 = time.monotonic()
        try:
            while args.seconds <= 0 or time.monotonic() - t0 < args.seconds:
                step(DEMO_SPEEDUP * (time.monotonic() - t0))
                time.sleep(0.05)
        except KeyboardInterrupt:
            pass
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

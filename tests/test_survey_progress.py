"""How much of its strip a surveyor has swept (gcs.survey_progress), on the thesis scenario's real
lane missions: against an independent measure (the flown route cut by the strip polygon,
shapely), monotonic along the mission, 0 before the first item and 1 after the last, and None
for a vehicle that is not flying this mission yet."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from gcs.mission_config import MissionConfig
from gcs.survey_orders import Candidate, plan_survey
from gcs.telemetry import plane_km
from planner.scenario import load_scenario
from pymavlink.dialects.v20 import ardupilotmega as mavlink

SC = load_scenario("thesis")


@pytest.fixture(scope="module")
def orders():
    cfg = MissionConfig()
    cands = [Candidate(v.id, v.sysid, tuple(SC.target_km), v.altitude_rel_m, tuple(v.base_km), v.v_min_mps,
                       110.0 if v.id == 1 else v.v_max_mps, v.sensor_range_m, v.v_max_mps, v.sensor_range_m)
             for v in SC.vehicles]
    return plan_survey(SC, cands, split="equal", turn_rate_dps=cfg.turn_rate_dps, lead_in_km=cfg.lane_lead_in_km,
                       loiter_radius_m=cfg.region_loiter_radius_m, max_items=cfg.max_mission_items)


def _route(items):
    """(seq, km) of every waypoint, converted back as the GCS converts telemetry."""
    nav = [it for it in items if it.command == mavlink.MAV_CMD_NAV_WAYPOINT]
    return [it.seq for it in nav], np.array([plane_km(SC.origin, it.lat_deg, it.lon_deg) for it in nav])


def _strip(vs) -> shapely.Polygon:
    ring = np.asarray(vs.strip_km)
    ring = ring[np.all(np.isfinite(ring) & (np.abs(ring) < 1e8), axis=1)]
    return shapely.Polygon(ring).buffer(1e-6)


def _swept_independently(strip, pts_flown) -> float:
    return shapely.LineString(pts_flown).intersection(strip).length if len(pts_flown) > 1 else 0.0


@pytest.mark.parametrize("vid", [1, 2, 3])
def test_swept_fraction_matches_the_route_cut_by_the_strip(orders, vid):
    vs = next(v for v in orders.chosen.vehicles if v.id == vid)
    prog = orders.progress[vid]
    seqs, pts = _route(orders.missions[SC.vehicle(vid).sysid])
    strip = _strip(vs)
    total = _swept_independently(strip, pts)
    assert len(prog.end_seq) == len(vs.waypoints_km) // 2  # every pass found, once
    assert prog.total_km == pytest.approx(total, rel=1e-3)
    assert prog.fraction(seqs[0], pts[0]) == 0.0 and prog.fraction(seqs[-1] + 1, pts[-1]) == 1.0
    last = 0.0
    rng = np.random.default_rng(vid)
    for i in sorted(rng.choice(np.arange(1, len(seqs)), size=60, replace=False)):
        for f in (0.0, 0.37, 1.0):  # along the leg towards item seqs[i]
            p = pts[i - 1] + f * (pts[i] - pts[i - 1])
            got = prog.fraction(seqs[i], p)
            want = _swept_independently(strip, np.vstack([pts[:i], p])) / total
            assert got == pytest.approx(want, abs=2e-3), (i, f)
            assert got >= last - 1e-9  # never goes back while flying the mission
            last = got


def test_a_vehicle_not_on_this_mission_yet_is_not_counted(orders):
    prog = orders.progress[2]
    seqs, pts = _route(orders.missions[SC.vehicle(2).sysid])
    mid = len(seqs) // 2
    assert prog.fraction(seqs[mid], SC.target_km) is None  # still at the target: an older mission's seq
    assert prog.fraction(None, pts[mid]) is None and prog.fraction(seqs[mid], None) is None
    assert 0.3 < prog.fraction(seqs[mid], pts[mid]) < 0.7

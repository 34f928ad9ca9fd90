"""Egress flown in lock-step (gcs.lockstep, gcs.egress_flight): after the strike every vehicle
flies home along its planned egress path, and a vehicle the allocation drops for fuel goes home
from the start.

Two runs, each a few seconds: the built-in ``thesis-popup`` as shipped (egress on; the pop-up
radar is found in flight and the team re-plans around it before the strike), and the thesis
layout with no faults or surveillance, egress on, and UAV2 given ``fuel_km = 120`` and a far
egress base (10, 3) km, so that its range covers a strike path but not the strike path and the
way home.

Checked independently of the GCS's own accounting:

- where each vehicle ended: the simulator's final position and the MISSION_ITEM_REACHED log of
  its base's waypoint (positions converted with the simulator's geodesy, not the GCS's), against
  the egress base read from the scenario;
- the flown track (the simulator's positions, as the mission record samples them every 2 s of
  mission time) from the instant it was sent home to the instant it reached its base: its radar
  exposure, by scipy quadrature of eq. 3.9 along the track's polyline over every radar of the
  scenario file (the pop-up one included), against the straight line from the same start to the
  base; its nearest approach to any radar; its length against the planned path's and the
  straight line's; how long it took, against the planned path's length at the egress speed;
- the fuel drop: UAV2's shortest strike path and its way home from the target by the planner
  (as tests/test_mission_core_popup_egress.py), the distance it flew by the track.
"""

from __future__ import annotations

from importlib import resources

import numpy as np
import pytest

from gcs.lockstep import LockstepMission, LockstepOptions
from gcs.mission_config import MissionConfig
from mavlink_sim.geo import geodetic_to_enu
from planner.egress import EgressPlanner
from planner.rendezvous import RendezvousPlanner
from planner.scenario import load_scenario
from test_mission_core_popup_egress import exposure_all

pytestmark = pytest.mark.timeout(120)

V_MIN, V_MAX = 89.0, 220.0
LOITER_KM = MissionConfig().region_loiter_radius_m / 1000.0  # the base's loiter circle
NAV_WAYPOINT = 16
FAR_BASE_KM = (10.0, 3.0)  # UAV2's egress base in the fuel run


def fuel_scenario_text() -> str:
    text = resources.files("planner.scenarios").joinpath("thesis.toml").read_text("utf-8")
    text = text[:text.index("[surveillance]")] + "[egress]\nenabled = true\n"  # no surveillance, no faults
    old = "id = 2\nbase = [7.17, 30.69]"
    assert old in text
    return text.replace(old, f"{old}\nfuel_km = 120.0\negress_base = [{FAR_BASE_KM[0]}, {FAR_BASE_KM[1]}]")


def fly(scenario):
    mission = LockstepMission(scenario, MissionConfig(survey=False), LockstepOptions())
    result = mission.run()
    assert result.finished and result.record.succeeded, result.record.to_json()["outcome"]
    return mission, result.record.to_json()


@pytest.fixture(scope="module")
def popup_run():
    scenario = load_scenario("thesis-popup")
    return (scenario, *fly(scenario))


@pytest.fixture(scope="module")
def fuel_run(tmp_path_factory):
    path = tmp_path_factory.mktemp("fuel") / "thesis-fuel.toml"
    path.write_text(fuel_scenario_text(), encoding="utf-8")
    scenario = load_scenario(path)
    return (scenario, *fly(scenario))


def every_radar_km(scenario) -> np.ndarray:
    return np.vstack([scenario.radars_km] + [np.reshape(p.position_km, (1, 2)) for p in scenario.popup_radars])


def sim_km(scenario, lat_deg, lon_deg) -> np.ndarray:
    o = scenario.origin
    e, n = geodetic_to_enu(np.asarray(lat_deg, dtype=float), np.asarray(lon_deg, dtype=float),
                           o.lat_deg, o.lon_deg, 0.0)
    return np.stack([np.asarray(e), np.asarray(n)], axis=-1) / 1000.0


def ended_at_base(scenario, mission, vid) -> float:
    """The vehicle's base's waypoint was reached (simulator log) and it ends near it: its final
    distance from the base (km)."""
    v, sim = scenario.vehicle(vid), mission.sim
    home = np.asarray(v.home_km)
    items = sim.mission_items(v.sysid)
    wps = [(it.seq, sim_km(scenario, it.x_degE7 / 1e7, it.y_degE7 / 1e7)) for it in items[1:]
           if it.command == NAV_WAYPOINT]
    base_seqs = [seq for seq, p in wps if np.hypot(*(p - home)) < 0.01]  # 10 m: the two geodesies
    assert base_seqs, f"UAV{vid}: its mission in force has no waypoint at its base {v.home_km}"
    reached = {seq for seq, _ in sim.vehicle(v.sysid).reached_log}
    assert reached & set(base_seqs), f"UAV{vid}: the simulator never reached its base's waypoint"
    lat, lon = sim.positions_geodetic()[sim.index(v.sysid)]
    return float(np.hypot(*(sim_km(scenario, lat, lon) - home)))


def homeward(scenario, rec, vid):
    """(track rows from when it was sent home until it first came within the loiter circle of its
    base, the egress record of the path it flew)."""
    sent = rec["egress"][str(vid)][-1]
    tr = np.asarray(rec["tracks"][str(vid)], dtype=float)
    tr = tr[tr[:, 0] >= (sent["t_s"] or 0.0) - 1e-9]
    d = np.hypot(*(tr[:, 1:] - np.asarray(scenario.vehicle(vid).home_km)).T)
    inside = np.flatnonzero(d <= LOITER_KM + 0.05)
    assert inside.size, f"UAV{vid}: its track never came near its base"
    return tr[:inside[0] + 1], sent


def distance_to_polyline(p, polyline) -> float:
    pts = np.asarray(polyline, dtype=float)
    best = np.inf
    for a, b in zip(pts[:-1], pts[1:]):
        d = b - a
        u = np.clip(np.dot(p - a, d) / max(np.dot(d, d), 1e-12), 0.0, 1.0)
        best = min(best, float(np.hypot(*(a + u * d - p))))
    return best


def check_flown_home(scenario, mission, rec, vid):
    """The checks every homebound vehicle must pass; returns the exposures (track, line)."""
    assert ended_at_base(scenario, mission, vid) <= LOITER_KM + 0.05
    tr, sent = homeward(scenario, rec, vid)
    home = np.asarray(scenario.vehicle(vid).home_km)
    xy = tr[:, 1:]
    radars = every_radar_km(scenario)
    e_track = exposure_all(xy, radars)
    e_line = exposure_all(np.array([xy[0], home]), radars)
    assert e_track < 0.1 * e_line, (vid, e_track, e_line)
    # nearer than 2 km to no radar (the straight line passes within 0.75 km of one, for each vehicle here)
    near_track = min(float(np.hypot(*(xy - r).T).min()) for r in radars)
    line = np.linspace(xy[0], home, 2000)
    near_line = min(float(np.hypot(*(line - r).T).min()) for r in radars)
    assert near_track > 2.0 and near_line < 1.0, (vid, near_track, near_line)
    # along its planned path, not the straight line: the track stays near the path, is about as
    # long as it (the turns add up to 5%), and took about its length at the egress speed
    # (off it by up to ~0.9 km in the turn back from the target, ~0.7 km cutting a corner)
    planned = np.vstack([xy[0], sent["waypoints_km"]])
    off_km = np.array([distance_to_polyline(p, planned) for p in xy])
    assert off_km.max() < 1.2 and np.percentile(off_km, 90) < 0.3, (vid, off_km.max(), np.percentile(off_km, 90))
    flown_km = float(np.hypot(*np.diff(xy, axis=0).T).sum()) + float(np.hypot(*(xy[-1] - home)))
    straight_km = float(np.hypot(*(home - xy[0])))
    assert flown_km == pytest.approx(sent["path_km"], rel=0.08) and flown_km > 1.1 * straight_km, \
        (vid, flown_km, sent["path_km"], straight_km)
    took_s = tr[-1, 0] - tr[0, 0]
    assert took_s == pytest.approx(1000.0 * sent["path_km"] / sent["v_mps"], rel=0.08), (vid, took_s)
    return e_track, e_line


def test_after_the_strike_and_a_popup_replan_every_vehicle_flies_its_egress_path_home(popup_run):
    scenario, mission, rec = popup_run
    assert [p["reason"] for p in rec["plans"]] == ["initial", "popup-threat"] and len(rec["threats"]) == 1
    assert sorted(rec["arrivals"]) == ["1", "2", "3"] and rec["arrival_spread_s"] < 1.0
    target = np.asarray(scenario.target_km)
    for v in scenario.vehicles:
        (sent,) = rec["egress"][str(v.id)]
        assert sent["why"] == "after the strike"
        assert sent["t_s"] == pytest.approx(rec["arrivals"][str(v.id)], abs=1e-6)
        assert v.home_km == v.base_km  # the shipped scenario: home is where it took off
        tr, _ = homeward(scenario, rec, v.id)
        assert np.hypot(*(tr[0, 1:] - target)) < 0.5  # sent home from the target
        check_flown_home(scenario, mission, rec, v.id)


def test_a_vehicle_dropped_for_fuel_flies_home_and_the_others_home_after_the_strike(fuel_run):
    scenario, mission, rec = fuel_run
    # independently: UAV2 could reach the target, not get home from it
    planner = RendezvousPlanner(scenario)
    shortest_strike = min(b.path_km for b in planner.plan(planner.healthy_states()).bands[2])
    home_km = EgressPlanner(scenario).from_target(2, V_MIN, V_MAX).length_km
    assert shortest_strike < 120.0 < shortest_strike + home_km
    (first,) = rec["plans"]
    assert first["team"] == [1, 3] and first["dropped"] == [2] and rec["dropped"] == [2]
    assert sorted(rec["arrivals"]) == ["1", "3"] and rec["arrival_spread_s"] < 1.0
    (sent,) = rec["egress"]["2"]
    assert sent["t_s"] in (None, 0.0) and "range" in sent["why"]
    assert tuple(sent["home_km"]) == FAR_BASE_KM
    check_flown_home(scenario, mission, rec, 2)
    tr, _ = homeward(scenario, rec, 2)  # from its base at mission time 0 to its egress base
    assert tr[0, 0] == 0.0 and np.allclose(tr[0, 1:], scenario.vehicle(2).base_km, atol=0.01)
    assert float(np.hypot(*np.diff(tr[:, 1:], axis=0).T).sum()) < 120.0  # home within its range
    # it never went towards the target (57.9, 5.1) km: its track stays in the west of the area
    assert float(np.asarray(rec["tracks"]["2"])[:, 1].max()) < 20.0
    for vid in (1, 3):
        assert rec["egress"][str(vid)][-1]["why"] == "after the strike"
        check_flown_home(scenario, mission, rec, vid)

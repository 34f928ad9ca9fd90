"""The surveillance phase of the mission core under faults, on fake time (no sockets).

The vehicles are flown here along the missions the core uploads (straight legs between the
items, at the mission's speed); the area they swept is computed here from that flight (shapely
buffer of the flown legs at the sensor range each had then) and the re-plan is checked against
the planner run on it, and against the eq. 4.1 costs of both alternatives.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import shapely
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs import mission_actions as act
from gcs.listeners import EventLogged, SurveyCoverage, SurveyPlanMade
from gcs.mission_config import MissionConfig
from gcs.mission_core import MissionCore
from gcs.phases import Phase
from gcs.telemetry_events import LimitsChanged, LinkLost, LinkRegained, MissionItemReached
from gcs.vehicle_telemetry import Position, VehicleLimits
from planner.geodesy import geodetic_to_enu_km
from planner.surveillance import SurveyVehicle
from planner.survey_replan import FlownRoutes, flown_time_s, plan_remainder
from planner.scenario import load_scenario
from test_mission_core import Fleet, news, of

SC = load_scenario(str(Path(__file__).parent / "data" / "survey_faults.toml"))
REGION = SC.surveillance.polygon
DT_S = 0.5


class Flight:
    """A core past the strike, its vehicles flown along their missions on fake time."""

    def __init__(self, config: MissionConfig):
        self.fleet = Fleet(SC)
        self.core = MissionCore(SC, config)
        self.now = 0.0
        self.routes: dict[int, dict] = {}
        self.flown: dict[int, list] = {v.id: [] for v in SC.vehicles}  # (t_s, x, y, sensor_m)
        self.sensor = {v.id: v.sensor_range_m for v in SC.vehicles}
        self.silent: set[int] = set()
        core, fleet = self.core, self.fleet
        core.adopt_limits(fleet.snap(0.0), 0.0)
        (up,) = of(core.begin(fleet.snap(0.0), 0.0), act.UploadMissions)
        (start,) = of(core.handle(act.UploadsDone(up), fleet.snap(0.1), 0.1), act.StartMissions)
        fleet.started = True
        core.handle(act.MissionsStarted(start), fleet.snap(0.2), 0.2)
        fleet.t_s = core.strike.arrival_t_s
        for v in SC.vehicles:  # at the target
            fleet.pos[v.id] = tuple(SC.target_km)
            m = core.members[v.id]
            core.handle(MissionItemReached(v.sysid, m.last_wp_seq, m.last_wp_seq + 1, fleet.t_s,
                                           Position(0, 0, 0, 0, tuple(SC.target_km)), 1.0), fleet.snap(1.0), 1.0)
        self.now = 1.1
        out = core.poll(fleet.snap(self.now), self.now)
        (self.first,) = news(out, SurveyPlanMade)
        (up,) = of(out, act.UploadMissions)
        self.deliver(up)

    def deliver(self, up: act.UploadMissions, failed=()) -> list:
        """The upload is done: each vehicle flies its new mission from where it is."""
        for sysid, items in up.missions.items():
            if sysid in failed:
                continue
            vid = self.core.by_sysid[sysid].id
            nav = [it for it in items if it.command in (mavlink.MAV_CMD_NAV_WAYPOINT, mavlink.MAV_CMD_NAV_LOITER_UNLIM)]
            km = geodetic_to_enu_km(SC.origin, [it.x_degE7 * 1e-7 for it in nav], [it.y_degE7 * 1e-7 for it in nav])
            v = items[0].param2 if items[0].command == mavlink.MAV_CMD_DO_CHANGE_SPEED else 120.0
            pts = np.vstack([self.fleet.pos[vid], km])
            s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
            self.routes[vid] = {"pts": pts, "s": s, "seqs": [it.seq for it in nav], "t0": self.fleet.t_s, "v": v,
                                "reached": -1}
            self.fleet.active[vid] = True
        self.now += 0.2
        return self.core.handle(act.UploadsDone(up, {s: "no" for s in failed}), self.fleet.snap(self.now), self.now)

    def step(self) -> list:
        fleet, out = self.fleet, []
        fleet.t_s += DT_S
        self.now += DT_S / 20.0  # the GCS clock runs 20x slower than mission time
        for vid, r in self.routes.items():
            along = min(r["v"] / 1000.0 * (fleet.t_s - r["t0"]), r["s"][-1])
            fleet.pos[vid] = (float(np.interp(along, r["s"], r["pts"][:, 0])),
                              float(np.interp(along, r["s"], r["pts"][:, 1])))
            k = int(np.searchsorted(r["s"], along, side="right"))  # the next point (1 = first item)
            fleet.seq[vid] = r["seqs"][min(k, len(r["seqs"])) - 1]
            self.flown[vid].append((fleet.t_s, *fleet.pos[vid], self.sensor[vid]))
            sysid = SC.vehicle(vid).sysid
            while r["reached"] + 1 < min(k - 1, len(r["seqs"])) and vid not in self.silent:
                r["reached"] += 1
                seq = r["seqs"][r["reached"]]
                out += self.core.handle(MissionItemReached(sysid, seq, seq + 1, fleet.t_s, None, self.now),
                                        fleet.snap(self.now), self.now)
        snap = fleet.snap(self.now)
        snap = dataclasses.replace(snap, vehicles={k: v for k, v in snap.vehicles.items() if k not in self.silent})
        return out + self.core.poll(snap, self.now)

    def until(self, cond, limit_s=3000.0) -> list:
        out = []
        t_end = self.fleet.t_s + limit_s
        while not cond(out) and self.fleet.t_s < t_end:
            out += self.step()
        assert cond(out), "the condition never held"
        return out

    def swept_here(self, upto_s: float):
        """The flown footprint computed here: each leg buffered by half the range in force."""
        parts = []
        for vid, tr in self.flown.items():
            a = np.array([p for p in tr if p[0] <= upto_s])
            for p, q in zip(a[:-1], a[1:]):
                parts.append(shapely.LineString([p[1:3], q[1:3]]).buffer(p[3] / 2000.0))
        return shapely.union_all(parts)

    def half_way(self, vid: int) -> None:
        """Fly until ``vid`` has flown half of its lane mission's length."""
        r = self.routes[vid]
        self.until(lambda out: r["v"] / 1000.0 * (self.fleet.t_s - r["t0"]) >= 0.5 * r["s"][-1])

    def sensor_fault(self, vid: int, m: float) -> list:
        old = self.fleet.limits[vid]
        new = dataclasses.replace(old, sensor_range_m=m * SC.vehicle(vid).sensor_range_m)
        self.fleet.limits[vid], self.sensor[vid] = new, new.sensor_range_m
        return self.core.handle(LimitsChanged(SC.vehicle(vid).sysid, new, old, self.fleet.t_s, None, self.now),
                                self.fleet.snap(self.now), self.now)


def _vehicles(core, ids):
    return [SurveyVehicle(i, core.members[i].v_min_mps, core.members[i].v_max_mps, core.members[i].sensor_m,
                          core.members[i].v_max_nominal_mps, core.members[i].sensor_nominal_m) for i in ids]


def _check_replan(fl: Flight, made: SurveyPlanMade, ids, split="equal"):
    """The core's re-plan is the planner's on the area swept as computed here."""
    rep = fl.core.record.surveillance["replans"][-1]
    swept = fl.swept_here(fl.fleet.t_s)
    assert rep["coverage"] == pytest.approx(REGION.intersection(swept).area / REGION.area, abs=0.01)
    entry = {i: fl.fleet.pos[i] for i in ids}
    again = plan_remainder(REGION, swept, _vehicles(fl.core, ids), alpha=SC.surveillance.alpha, split=split,
                           entry_km=entry)
    assert made.chosen.members == again.chosen.members
    assert made.chosen.team_cost == pytest.approx(again.chosen.team_cost, rel=0.03)
    assert (made.other is None) == (again.other is None)
    if made.other is not None:
        assert made.other.members == again.other.members
        assert made.other.team_cost == pytest.approx(again.other.team_cost, rel=0.03)
    return again


def test_sensor_fault_half_way_replans_the_remainder_and_the_degraded_vehicle_leaves():
    fl = Flight(MissionConfig(survey=True))
    assert set(fl.first.chosen.members) == {1, 2}
    fl.half_way(1)
    out = fl.sensor_fault(1, 0.5)
    assert not news(out, SurveyPlanMade)  # the debounce first
    out = fl.until(lambda o: news(o, SurveyPlanMade), limit_s=5.0)
    (made,) = news(out, SurveyPlanMade)
    (up,) = of(out, act.UploadMissions)
    assert up.purpose == act.UploadPurpose.SURVEY
    again = _check_replan(fl, made, [1, 2])
    rep = fl.core.record.surveillance["replans"][-1]
    assert rep["reasons"] == [{"reason": "fault", "vehicle": 1}] and 0.3 < rep["coverage"] < 0.7
    assert made.chosen.members == (2,) and made.other.members == (1, 2)  # eq. 4.1: without it
    assert again.other.team_cost > again.chosen.team_cost
    assert fl.core.members[1].phase == Phase.STANDBY and fl.core.members[2].phase == Phase.SURVEY
    assert any("UAV1 leaves the surveillance team" in n.text for n in news(out, EventLogged))
    lane_sysid = SC.vehicle(2).sysid
    assert set(up.missions) == {1, 2} and len(up.missions[lane_sysid]) > 4  # UAV1: to hold at the region
    out = fl.deliver(up)
    out += fl.until(lambda o: of(o, act.Finish))
    (fin,) = of(out, act.Finish)
    assert fin.succeeded
    swept = fl.swept_here(fl.fleet.t_s)
    assert REGION.intersection(swept).area / REGION.area > 0.99
    cov = fl.core.record.surveillance["coverage"]
    assert cov[0][1] == 0.0 and cov[-1][1] == pytest.approx(REGION.intersection(swept).area / REGION.area, abs=0.01)
    assert all(b[1] >= a[1] - 1e-9 for a, b in zip(cov, cov[1:]))  # the swept share only grows


def test_a_surveyor_lost_for_the_grace_has_its_remainder_covered_by_the_others():
    fl = Flight(MissionConfig(survey=True, lost_grace_s=2.0))
    fl.half_way(2)
    fl.silent.add(2)
    sysid = SC.vehicle(2).sysid
    fl.core.handle(LinkLost(sysid, 1.5, fl.now), fl.fleet.snap(fl.now), fl.now)
    lost_at = fl.now
    del fl.routes[2]  # it flies on, unseen: its samples stop
    out = fl.until(lambda o: news(o, SurveyPlanMade), limit_s=200.0)
    assert fl.now - lost_at >= 2.0  # not before the core's grace
    (made,) = news(out, SurveyPlanMade)
    rep = fl.core.record.surveillance["replans"][-1]
    assert rep["reasons"] == [{"reason": "link-loss", "vehicle": 2}]
    fl.flown[2] = [p for p in fl.flown[2] if p[0] <= fl.core.tracks[2][-1][0] + 1e-9]  # what the GCS saw of it
    _check_replan(fl, made, [1])
    assert made.chosen.members == (1,)
    (up,) = of(out, act.UploadMissions)
    out = fl.deliver(up) + fl.until(lambda o: of(o, act.Finish))
    assert of(out, act.Finish)[0].succeeded
    assert REGION.intersection(fl.swept_here(fl.fleet.t_s)).area / REGION.area > 0.99


def test_back_within_the_grace_goes_on_and_the_mission_waits_for_the_grace():
    fl = Flight(MissionConfig(survey=True, lost_grace_s=5.0))
    fl.half_way(2)
    sysid = SC.vehicle(2).sysid
    fl.core.handle(LinkLost(sysid, 1.5, fl.now), fl.fleet.snap(fl.now), fl.now)
    assert fl.core.survey.busy and fl.core.members[2].phase == Phase.LOST
    fl.until(lambda o: False if fl.now < fl.core.survey.lost_since[2] + 1.0 else True, limit_s=100.0)
    out = fl.core.handle(LinkRegained(sysid, 3.0, fl.now), fl.fleet.snap(fl.now), fl.now)
    assert fl.core.members[2].phase == Phase.SURVEY and not fl.core.survey.busy
    out += fl.until(lambda o: of(o, act.Finish))
    assert not fl.core.record.surveillance["replans"]  # it kept its lanes: nothing to re-plan
    assert set(fl.core.record.survey_finished) == {1, 2}


def test_a_vehicle_back_after_the_grace_is_planned_for_again():
    fl = Flight(MissionConfig(survey=True, lost_grace_s=1.0))
    fl.half_way(2)
    sysid = SC.vehicle(2).sysid
    fl.core.handle(LinkLost(sysid, 1.5, fl.now), fl.fleet.snap(fl.now), fl.now)
    fl.silent.add(2)
    out = fl.until(lambda o: news(o, SurveyPlanMade), limit_s=100.0)
    fl.deliver(of(out, act.UploadMissions)[0])
    fl.silent.discard(2)
    for _ in range(20):
        fl.step()
    out = fl.core.handle(LinkRegained(sysid, 5.0, fl.now), fl.fleet.snap(fl.now), fl.now)
    out += fl.until(lambda o: news(o, SurveyPlanMade), limit_s=5.0)
    rep = fl.core.record.surveillance["replans"][-1]
    assert rep["reasons"] == [{"reason": "link-regained", "vehicle": 2}]
    (made,) = news(out, SurveyPlanMade)
    assert {v.id for v in made.vehicles} == {1, 2}  # a candidate again (healthy: the whole team flies)
    assert made.chosen.members == (1, 2)


def test_actuator_fault_with_balanced_split_re_balances_the_routes_as_flown():
    fl = Flight(MissionConfig(survey=True, split="balanced"))
    fl.half_way(1)
    old = fl.fleet.limits[1]
    fl.fleet.limits[1] = dataclasses.replace(old, v_max_mps=0.5 * 220.0)
    fl.core.handle(LimitsChanged(SC.vehicle(1).sysid, fl.fleet.limits[1], old, fl.fleet.t_s, None, fl.now),
                   fl.fleet.snap(fl.now), fl.now)
    out = fl.until(lambda o: news(o, SurveyPlanMade), limit_s=5.0)
    (made,) = news(out, SurveyPlanMade)
    _check_replan(fl, made, [1, 2], split="balanced")
    assert made.chosen.members == (1, 2)  # eq. 4.1 keeps the slower vehicle (cf. the planner's tests)
    times = [flown_time_s(v.waypoints_km, v.v_mps, fl.fleet.pos[v.id], FlownRoutes()) for v in made.chosen.vehicles]
    assert abs(times[0] - times[1]) / max(times) < 0.005
    t_plan = fl.fleet.t_s
    out = fl.deliver(of(out, act.UploadMissions)[0]) + fl.until(lambda o: of(o, act.Finish))
    fin = fl.core.record.survey_finished
    assert abs(fin[1] - fin[2]) <= 0.01 * (max(fin.values()) - t_plan)  # the fake flight flies the legs straight


def test_the_coverage_announced_for_the_view_is_the_region_less_the_flown_footprints():
    """What the viewer is told (SurveyCoverage): the share swept and the outline of what is left,
    against the footprints of the flown track computed here (the ledger's samples come from
    the same track, so they agree to the sliver the outline leaves out)."""
    fl = Flight(MissionConfig(survey=True))
    fl.half_way(1)
    out = fl.sensor_fault(1, 0.5)
    out += fl.until(lambda o: news(o, SurveyPlanMade), limit_s=5.0)
    cov = news(out, SurveyCoverage)[-1]
    rep = fl.core.record.surveillance["replans"][-1]
    assert cov.fraction == rep["coverage"]
    swept = fl.swept_here(fl.fleet.t_s)
    here = REGION.intersection(swept).area / REGION.area
    assert 0.3 < here < 0.7 and cov.fraction == pytest.approx(here, abs=0.01)
    rings = [shapely.Polygon(r) for r in cov.remaining_km]
    assert rings and all(r.covered_by(REGION.buffer(1e-3)) for r in rings)
    left = shapely.Polygon()
    for r in rings:  # boundaries and holes, even-odd
        left = left.symmetric_difference(r)
    rest = REGION.difference(swept)
    # what they enclose is what the track left (the slivers thinner than a fifth of a range aside)
    assert left.symmetric_difference(rest).area < 0.01 * REGION.area
    assert left.area == pytest.approx(rest.area, rel=0.02)


def test_a_sensor_repaired_in_the_survey_is_replanned_as_a_repair_with_it():
    fl = Flight(MissionConfig(survey=True))
    fl.half_way(1)
    fl.sensor_fault(1, 0.5)
    out = fl.until(lambda o: news(o, SurveyPlanMade), limit_s=5.0)
    (up,) = of(out, act.UploadMissions)
    fl.deliver(up)
    t_end = fl.fleet.t_s + 20.0
    while fl.fleet.t_s < t_end:  # flies on without it a while
        fl.step()
    out = fl.sensor_fault(1, 1.0)  # back to nominal
    said = [n.text for n in news(out, EventLogged)]
    assert any(t.startswith("REPAIR UAV1: sensor range back to") for t in said), said
    out = fl.until(lambda o: news(o, SurveyPlanMade), limit_s=5.0)
    (made,) = news(out, SurveyPlanMade)
    rep = fl.core.record.surveillance["replans"][-1]
    assert rep["reasons"] == [{"reason": "repair", "vehicle": 1}]
    assert [r["reason"] for r in fl.core.record.surveillance["replans"][-2]["reasons"]] == ["fault"]
    assert fl.core.members[1].sensor_m == pytest.approx(SC.vehicle(1).sensor_range_m)
    _check_replan(fl, made, [1, 2])  # the planner's own choice with the repaired sensor

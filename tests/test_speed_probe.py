"""gcs.speed_probe through the mission core, on fake time: a loss that the speed flown hides is
suspected from the throttle, probed at v_max, measured and re-planned; a healthy probe finds
none; no probe runs in the last 10 % of the strike."""

from __future__ import annotations

import numpy as np
import pytest

from gcs import mission_actions as act
from gcs.listeners import EventLogged
from gcs.telemetry_events import FlightData
from test_mission_core import V_MAX, news, of, started_core

DT_S = 0.1  # mission seconds between samples
ACCEL_MPS2 = 5.0  # the test airframe's response (what MissionConfig's detector assumes)


class Airframes:
    """Each vehicle flies its strike path at its airspeed, which follows the GCS's last command at
    ACCEL_MPS2 up to what its thrust gives: thrust ~ k^2 (full throttle at k v_max), throttle
    the fraction of it the drag V^2 needs (times ``drag``), full while accelerating."""

    def __init__(self, core, fleet):
        self.core, self.fleet = core, fleet
        self.v = {m.id: m.v_cmd_mps for m in core.members.values()}
        self.cmd = dict(self.v)
        self.k = {vid: 1.0 for vid in self.v}
        self.drag = {vid: 1.0 for vid in self.v}
        self.path = {}
        for m in core.members.values():
            self.path[m.id] = np.vstack([fleet.pos[m.id], m.waypoints_km])
        self.s_km = {vid: 0.0 for vid in self.v}
        self.speed_commands: list[tuple[float, int, float]] = []

    def throttle(self, vid: int) -> float:
        v_hi = self.k[vid] * V_MAX
        if self.cmd[vid] >= v_hi - 1e-9 or self.v[vid] < min(self.cmd[vid], v_hi) - 0.5:
            return 100.0
        return min(100.0, 100.0 * self.drag[vid] * (self.v[vid] / v_hi) ** 2)

    def step(self, t_s: float) -> None:
        for vid in self.v:
            goal = min(self.cmd[vid], self.k[vid] * V_MAX)
            self.v[vid] += float(np.clip(goal - self.v[vid], -ACCEL_MPS2 * DT_S, ACCEL_MPS2 * DT_S))
            self.s_km[vid] += self.v[vid] * DT_S / 1000.0
            p = self.path[vid]
            legs = np.hypot(*np.diff(p, axis=0).T)
            ends = np.cumsum(legs)
            j = int(min(np.searchsorted(ends, self.s_km[vid]), len(legs) - 1))
            f = (self.s_km[vid] - (ends[j] - legs[j])) / legs[j]
            self.fleet.pos[vid] = tuple(p[j] + f * (p[j + 1] - p[j]))
            self.fleet.psi[vid] = float(np.arctan2(*(p[j + 1] - p[j])[::-1]))
            self.fleet.gs[vid] = self.v[vid]
            self.fleet.seq[vid] = 1 + j
        self.fleet.t_s = t_s

    def fly(self, until_s: float, *, stop_on_upload: bool = True):
        """Fly to mission time ``until_s`` (or a re-plan's upload); returns every action."""
        core, fleet = self.core, self.fleet
        out, t = [], fleet.t_s
        now = 1.0 + 0.1 * t  # GCS clock: 0.01 s per sample
        while t < until_s:
            t += DT_S
            now += 0.01
            self.step(t)
            for m in core.members.values():
                data = FlightData(m.sysid, t, self.v[m.id], self.v[m.id], self.throttle(m.id), 0.0, 0.0, 0.0, now)
                out += core.handle(data, fleet.snap(now), now)
            new = core.poll(fleet.snap(now), now)
            for a in of(new, act.ChangeSpeed):
                vid = core.by_sysid[a.sysid].id
                self.cmd[vid] = a.airspeed_mps
                self.speed_commands.append((t, vid, a.airspeed_mps))
                new += core.handle(act.SpeedChanged(a.sysid, True, a.airspeed_mps), fleet.snap(now), now)
            out += new
            if stop_on_upload and of(new, act.UploadMissions):
                break
        return out


def _texts(out):
    return [n.text for n in news(out, EventLogged)]


def test_a_loss_below_the_speed_flown_is_probed_measured_and_replanned():
    core, fleet, _ = started_core()
    air = Airframes(core, fleet)
    v1 = core.members[1].v_cmd_mps
    k = (v1 + 30.0) / V_MAX  # it can still fly its plan: its airspeed shows nothing
    out = air.fly(150.0)
    assert not core.record.probes and not core.record.faults  # healthy: no throttle rise, no probe
    air.k[1] = k
    out = air.fly(400.0)
    assert of(out, act.UploadMissions), _texts(out)[-5:]
    (fault,) = core.record.faults
    assert fault["source"] == "detected" and fault["vehicle"] == 1
    assert fault["value"] == pytest.approx(k, abs=0.05)
    assert fault["detected_at_s"] - 150.0 < 90.0  # two throttle windows, then the probe's climb to k v_max
    (probe,) = core.record.probes
    assert probe["vehicle"] == 1 and probe["v_mps"] == V_MAX and probe["outcome"].startswith("loss found")
    assert probe["t_s"] > 150.0 and any("probed at its v_max" in x for x in _texts(out))
    # only the suspect was flown at its limit
    assert {vid for _, vid, v in air.speed_commands if v == V_MAX} == {1}


def test_a_probe_that_reaches_v_max_finds_no_loss_and_the_member_goes_back_to_its_time():
    core, fleet, _ = started_core()
    air = Airframes(core, fleet)
    v1 = core.members[1].v_cmd_mps
    air.fly(150.0)
    air.drag[1] = 1.5  # more throttle for its speed (a draggier airframe), its top speed unchanged
    out = air.fly(330.0, stop_on_upload=False)
    (probe,) = core.record.probes
    assert probe["outcome"].endswith("no loss") and not core.record.faults
    after = [v for t, vid, v in air.speed_commands if vid == 1 and t > probe["end_t_s"]]
    assert after and after[0] < v1  # ahead of its time after the probe: slower for a while
    assert not of(out, act.UploadMissions)
    # its throttle's new normal: no second probe
    assert len(core.record.probes) == 1


def test_no_probe_runs_in_the_last_tenth_of_the_strike():
    core, fleet, _ = started_core()
    air = Airframes(core, fleet)
    arrival = core.strike.arrival_t_s
    t_fault = 0.9 * arrival - 40.0  # suspected ~30 s later: a probe could not end before 0.9 T
    air.fly(t_fault)
    air.k[1] = (core.members[1].v_cmd_mps + 30.0) / V_MAX
    out = air.fly(0.9 * arrival + 30.0, stop_on_upload=False)
    assert not core.record.probes
    assert not [c for c in air.speed_commands if c[2] == V_MAX]
    assert any("is not probed: the last 10 % of the strike is near" in x for x in _texts(out))

"""The mission core's hand-over of missions to the vehicles: uploads in flight, their outcomes, the starts.

:meth:`MissionHandover.upload` asks the driver for an upload (:class:`gcs.mission_actions.UploadMissions`)
and counts it in flight: the core starts no re-plan while one is (:attr:`MissionHandover.in_flight`).
What comes back:

- :class:`~gcs.mission_actions.UploadTaken`: one vehicle accepted its re-planned strike mission.
  It flies it at once (its start, the arrival control by it), not when the read-back or the
  slowest vehicle's upload is done.
- :class:`~gcs.mission_actions.UploadsDone`: the vehicles whose upload was not verified are asked
  again, up to ``upload_attempts`` (a lossy link); a vehicle that failed keeps its mission in
  force. The missions taken are recorded and adopted by their phase (:mod:`gcs.strike_phase`,
  :mod:`gcs.survey_phase`), then started: the initial ones all together at item 0, a strike
  vehicle past the waypoints it flew by while its mission uploaded
  (:meth:`gcs.strike_phase.StrikeFlight.joins`), the others as their autopilot documents
  (:func:`gcs.mission_actions.start_by`). A strike re-plan's upload ends the fault's latency.
- :class:`~gcs.mission_actions.MissionsStarted`: a start a vehicle did not answer is asked again,
  up to ``upload_attempts``; the initial missions not started on every vehicle end the mission.
  A vehicle begun by a set-current alone whose mission is then reported not active (within
  :data:`START_WATCH_S`: it completed the mission on taking it, its index past the new
  mission's end, and flies RTL -- an index report lost on the way hid that) is set, then
  started (:meth:`MissionHandover.poll`).

Part of :class:`gcs.mission_core.MissionCore` (it records, announces and finishes through it);
sans-I/O like it.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

from gcs import mission_actions as act
from gcs.fleet_snapshot import FleetSnapshot
from gcs.phases import Phase
from gcs.resume import item_row
from gcs.upload_record import record_upload
from planner.rendezvous import PlanReason

if TYPE_CHECKING:
    from gcs.mission_core import MissionCore

__all__ = ["FIRST_WP_SEQ", "START_WATCH_S", "MissionHandover"]

FIRST_WP_SEQ = 1  # strike missions: a DO_CHANGE_SPEED first, then the waypoints
#: GCS seconds after a set-current began a new mission in which its mission reported not active
#: is taken for one completed on acceptance (not an operator's later mode change)
START_WATCH_S = 3.0


class MissionHandover:
    def __init__(self, core: "MissionCore"):
        self.core = core
        self.in_flight = 0  # uploads asked for and not done
        self._begun_early: dict[int, set] = {}  # id of an UploadMissions -> the vehicles begun before it was done
        self._watched: dict[int, tuple[float, int]] = {}  # sysid -> (GCS time until, plan seq): begun by a set-current

    def upload(self, missions: dict, purpose: act.UploadPurpose, reason: PlanReason | None = None,
               first: bool = False) -> None:
        self.in_flight += 1
        self.core.emit(act.UploadMissions(missions, purpose, reason, first, t_s=self.core._team_t_s))

    def join_seq_now(self, sysid: int, snap: FleetSnapshot) -> int | None:
        """The plan seq a strike vehicle begun on its re-planned mission joins at now (a lost
        set-current is re-sent there: the vehicle flew on meanwhile); None for any other."""
        core = self.core
        m = core.by_sysid.get(sysid)
        if m is None or m.phase != Phase.STRIKE or core.strike.pending.get(sysid) is not None:
            return None
        return core.strike.joins((sysid,), snap).get(sysid, FIRST_WP_SEQ)

    def starts(self, sysids, snap: FleetSnapshot, *, all_of_them: bool, missions=None) -> tuple:
        """How each vehicle begins its new mission (:func:`gcs.mission_actions.start_by`);
        ``missions``: the new missions by system id (their lengths: one a vehicle completes on
        acceptance is started again)."""
        out = ((s, act.start_by(snap.get(self.core.by_sysid[s].id), all_of_them, _items(missions, s)))
               for s in sysids)
        return tuple((s, by) for s, by in out if by is not None)

    # ------------------------------------------------------------------ one vehicle took its mission

    def on_upload_taken(self, ev: act.UploadTaken, snap: FleetSnapshot, now: float) -> None:
        """A re-planned strike mission accepted by one vehicle: it flies it now."""
        core, req = self.core, ev.request
        if req.first or req.purpose != act.UploadPurpose.STRIKE or ev.sysid not in req.missions:
            return
        begun = self._begun_early.setdefault(id(req), set())
        if ev.sysid in begun:
            return
        begun.add(ev.sysid)
        core.record.missions[core.by_sysid[ev.sysid].id] = [item_row(it) for it in req.missions[ev.sysid]]
        core.strike.adopt((ev.sysid,))
        core.faults.plan_speeds_commanded((ev.sysid,), snap, None)
        self._begin((ev.sysid,), snap, req.missions)

    def _begin(self, sysids, snap: FleetSnapshot, missions) -> None:
        """Start what these vehicles took (``missions``, by system id): at their first items, or
        past those a strike vehicle flew by while its mission uploaded
        (:meth:`gcs.strike_phase.StrikeFlight.joins`)."""
        core = self.core
        starts = dict(self.starts(sysids, snap, all_of_them=False, missions=missions))
        at = core.strike.joins(sysids, snap)  # passed its first waypoints while the mission uploaded
        for s in sysids:
            if s in at:
                starts[s] = act.join_by(snap.get(core.by_sysid[s].id), _items(missions, s))
            elif starts.get(s) in (act.StartBy.SET_CURRENT, act.StartBy.SET_CURRENT_AND_START) and \
                    core.by_sysid[s].phase == Phase.STRIKE:
                # its first waypoint, not the speed item before it (the plan's speed went at once):
                # the vehicle stays on a waypoint long enough for MISSION_CURRENT to confirm the set
                at[s] = FIRST_WP_SEQ
        if starts:
            core.emit(act.StartMissions(tuple(sorted(starts.items())), at=tuple(sorted(at.items()))))

    # ------------------------------------------------------------------ an upload done

    def on_uploads_done(self, ev: act.UploadsDone, snap: FleetSnapshot, now: float) -> None:
        core = self.core
        self.in_flight = max(0, self.in_flight - 1)
        begun = self._begun_early.pop(id(ev.request), set())
        t_s = None if ev.request.first else core.team_time(snap)
        ev = self._ask_again(ev, t_s)
        if ev is None:
            return
        req = ev.request
        self._adopt(ev, snap, t_s)
        if req.first:
            if ev.failed:
                core._finish(False, "the initial missions could not be uploaded to every vehicle")
            else:
                core.emit(act.StartMissions(self.starts(req.missions, snap, all_of_them=True, missions=req.missions),
                                            mission_zero=True))
            return
        if req.purpose == act.UploadPurpose.STRIKE:
            self._strike_replanned(ev, begun, snap, now)
            return
        for sysid in ev.failed:  # no lanes: it cannot take part
            m = core.by_sysid[sysid]
            if req.purpose == act.UploadPurpose.SURVEY and m.phase == Phase.SURVEY:
                m.phase = Phase.STANDBY
        starts = self.starts(ev.took, snap, all_of_them=False, missions=req.missions)
        if starts:
            core.emit(act.StartMissions(starts))
        if req.purpose == act.UploadPurpose.SURVEY:
            core._check_phase_end(snap)
            if core.config.survey_speedup is not None and not core.record.surveillance.get("replans"):
                core.emit(act.SetSpeedup(core.config.survey_speedup))

    def _ask_again(self, ev: act.UploadsDone, t_s: float | None) -> act.UploadsDone | None:
        """Upload again to the vehicles in contact whose upload was not verified, within
        ``upload_attempts``: the outcome of the others (None: the initial upload, all again)."""
        core, req = self.core, ev.request
        again = {s: req.missions[s] for s in ev.failed if core.by_sysid[s].phase != Phase.LOST}
        if not again or req.attempt >= core.config.upload_attempts:
            return ev
        core.say(f"mission upload to system(s) {sorted(again)} not verified (attempt {req.attempt}): again", t_s)
        self.in_flight += 1
        core.emit(dataclasses.replace(req, missions=dict(req.missions) if req.first else again,
                                      attempt=req.attempt + 1))
        if req.first:
            return None
        return dataclasses.replace(ev, request=dataclasses.replace(req, missions={
            s: m for s, m in req.missions.items() if s not in again}), failed={})

    def _adopt(self, ev: act.UploadsDone, snap: FleetSnapshot, t_s: float | None) -> None:
        """Say the failures, record the missions taken, and hand them to their phase."""
        core, req = self.core, ev.request
        for sysid, err in sorted(ev.failed.items()):
            core.say(f"mission upload to system {sysid} failed ({err}); it keeps its mission in force", t_s)
        for sysid in ev.took:
            core.record.missions[core.by_sysid[sysid].id] = [item_row(it) for it in req.missions[sysid]]
            record_upload(core.record, core.scenario, core.by_sysid[sysid].id, req, req.missions[sysid])
        if req.purpose == act.UploadPurpose.STRIKE:
            core.strike.adopt(ev.took, failed=ev.failed)
        if req.purpose == act.UploadPurpose.SURVEY:
            core.survey.adopt(req.missions, ev.took, ev.failed, core.team_time(snap))
        if req.purpose == act.UploadPurpose.STRIKE:
            core.record.upload_latency(str(req.reason), ev.elapsed_ms)

    def _strike_replanned(self, ev: act.UploadsDone, begun: set, snap: FleetSnapshot, now: float) -> None:
        """A strike re-plan uploaded: its speeds commanded, the fault's latency ends, and the
        vehicles not begun early begin."""
        core = self.core
        core.faults.plan_speeds_commanded([s for s in ev.took if s not in begun], snap, None)
        if core.fault_seen_at_s is not None:  # fault PARAM_VALUE -> all new missions acknowledged
            core.record.fault_latency_ms.append(1000.0 * (now - core.fault_seen_at_s))
            core.fault_seen_at_s = None
        self._begin([s for s in ev.took if s not in begun], snap, ev.request.missions)

    # ------------------------------------------------------------------ the starts done

    def on_started(self, ev: act.MissionsStarted, snap: FleetSnapshot, now: float) -> None:
        core = self.core
        core.record.start_uncertainty_s = max(core.record.start_uncertainty_s, ev.start_uncertainty_s)
        req = ev.request
        if ev.failed and req.attempt < core.config.upload_attempts:  # a lossy link: ask again
            core.say(f"system(s) {sorted(ev.failed)} did not answer the start (attempt {req.attempt}): again")
            core.emit(dataclasses.replace(req, starts=tuple((s, by) for s, by in req.starts if s in ev.failed),
                                          attempt=req.attempt + 1))
            if req.mission_zero and len(ev.failed) == len(req.starts):
                return
            ev = dataclasses.replace(ev, failed={}, request=dataclasses.replace(
                req, starts=tuple((s, by) for s, by in req.starts if s not in ev.failed)))
        for sysid, err in sorted(ev.failed.items()):
            core.say(f"system {sysid} did not start its mission: {err}")
        if ev.request.mission_zero:
            if ev.failed:
                core._finish(False, "the initial missions could not be started on every vehicle")
            elif ev.request.attempt == 1:
                core.say("missions uploaded, verified and started", 0.0)
        core.faults.plan_speeds_commanded(ev.request.sysids, snap, 0.0 if ev.request.mission_zero else None)
        for sysid, by in ev.request.starts:
            if by is act.StartBy.SET_CURRENT and sysid not in ev.failed:
                self._watched[sysid] = (now + START_WATCH_S, ev.request.seq_of(sysid))

    def poll(self, snap: FleetSnapshot, now: float) -> None:
        """A vehicle begun by a set-current alone whose mission is reported not active (its
        MISSION_CURRENT, after the set-current's): it completed the mission on acceptance and
        flies RTL, where a set-current leaves it: set it again (at the item it joins now), then
        start it."""
        core = self.core
        for sysid, (until, seq) in list(self._watched.items()):
            s = snap.get(core.by_sysid[sysid].id)
            if now > until or s is None:
                self._watched.pop(sysid)
            elif s.mission_active is False:
                self._watched.pop(sysid)
                joins = self.join_seq_now(sysid, snap)
                at = seq if joins is None else joins
                core.say(f"UAV{core.by_sysid[sysid].id} does not fly the mission it took (completed on acceptance, "
                         f"{'mode ' + s.mode.value if s.mode is not None else 'mode unknown'}): started at item {at}")
                core.emit(act.StartMissions(((sysid, act.StartBy.SET_CURRENT_AND_START),), at=((sysid, at),)))


def _items(missions, sysid: int) -> int | None:
    """The plan items of a vehicle's new mission (None: not known)."""
    return None if missions is None or sysid not in missions else len(missions[sysid])

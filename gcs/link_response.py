"""The mission core's response to a vehicle's link lost and regained (thesis 3.4: a re-plan event).

A vehicle whose link is lost (:class:`gcs.telemetry_events.LinkLost`, no message for
``link_lost_s``) is let go by the fault watch and counted out: a strike member's loss asks for
a re-plan of the others (``link-loss``); when the last strike vehicle in contact is lost the GCS
says it can no longer re-plan (:data:`NO_STRIKE_LINK`: a GCS link cut, docs/distributed.md);
after the strike the surveillance phase plans what it leaves (:mod:`gcs.survey_phase`).

A vehicle back (:class:`gcs.telemetry_events.LinkRegained`) takes the limits it reports now.
One sent home flies on as such (:mod:`gcs.egress_flight`); during the strike it waits for the
re-plan it asks for (``link-regained``); after it, it joins the surveillance phase, or counts
as arrived when there is none.

Part of :class:`gcs.mission_core.MissionCore` (it records, announces and asks for re-plans
through it); sans-I/O like it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from gcs import mission_actions as act
from gcs.fleet_snapshot import FleetSnapshot
from gcs.phases import Phase
from gcs.telemetry_events import LinkLost, LinkRegained
from planner.rendezvous import PlanReason

if TYPE_CHECKING:
    from gcs.mission_config import Member
    from gcs.mission_core import MissionCore

__all__ = ["NO_STRIKE_LINK", "LinkResponse"]

#: said when the last strike vehicle in contact is lost: from then on the central GCS cannot re-plan
NO_STRIKE_LINK = ("no link to any strike vehicle: the GCS can neither see a fault nor upload a re-plan, so a fault "
                  "from now on cannot be flown (the vehicles fly the plan in force until a link is back)")


class LinkResponse:
    def __init__(self, core: "MissionCore"):
        self.core = core

    def on_lost(self, m: "Member", ev: LinkLost, snap: FleetSnapshot, now: float) -> None:
        core = self.core
        if m.phase == Phase.LOST:
            return
        core.watch.let_go(m.id)
        prev, m.phase = m.phase, Phase.LOST
        t_s = core.team_time(snap)
        core.record.link_event(m.id, "lost", t_s)
        core.say(f"UAV{m.id} link lost (silent {ev.silent_s:.1f} s)", t_s)
        if prev == Phase.STRIKE:
            core.requests.append(act.ReplanRequest(PlanReason.LINK_LOSS, m.id))
        if prev.in_strike and not core.strike_done and not any(x.phase.in_strike for x in core.members.values()):
            core.say(NO_STRIKE_LINK, t_s)  # a GCS link cut: the team cannot re-plan (docs/distributed.md)
        if core.strike_done:
            core.survey.on_lost(m, prev, now)
        core._check_phase_end(snap)

    def on_regained(self, m: "Member", ev: LinkRegained, snap: FleetSnapshot, now: float) -> None:
        core = self.core
        if m.phase != Phase.LOST:
            return
        t_s = core.team_time(snap)
        core.record.link_event(m.id, "regained", t_s)
        core.say(f"UAV{m.id} link regained after {ev.outage_s:.1f} s", t_s)
        s = snap.get(m.id)
        if s is not None:
            m.take_limits(s.v_min_mps, s.v_max_mps, s.sensor_range_m)
        if core.egress.phase_of(m.id) is not None:
            m.phase = core.egress.phase_of(m.id)  # it flew on with its egress mission: still sent home
        elif not core.strike_done:
            m.phase = Phase.WAITING
            core.requests.append(act.ReplanRequest(PlanReason.LINK_REGAINED, m.id))
        elif core.survey.plan_in_force is None:
            m.phase = Phase.ARRIVED
        else:
            core.survey.on_regained(m, snap, now)

"""Faults in the mission core: reported ones, and the watch for those no vehicle reports.

:class:`FaultResponse` (part of :class:`gcs.mission_core.MissionCore`): a vehicle's changed
AIRSPEED_MAX / AIRSPEED_MIN / sensor range (a reported fault), or a detection, is recorded and
announced, and a strike vehicle's loss of effectiveness asks for a re-plan from its instant
(thesis 3.4.2). A limit back at its nominal value (the panel's *Repair*: SIM_ENGINE_MUL or
SIM_SENSOR_MUL back to 1) is a *repair*: logged ``REPAIR``, recorded in the report's
``repairs`` (not its ``faults``), and, while the strike is ahead, a re-plan with the restored
limit (``repair``): a strike member is planned with its v_max again, and a vehicle dropped to
the border region is planned for again (the planner takes it back into the team if it can
make the team's window) as long as no vehicle has reached the target yet; one on its way home
(egress) keeps going home. After the strike the surveillance phase re-plans what is left.

:class:`FaultWatch` keeps one :class:`gcs.fault_detector.FleetFaultDetector` for the strike
team and feeds it what the core knows: each vehicle's flight data (:class:`FlightData`, stamped
in its mission time), the airspeed commanded to it (the plan's speed when its mission begins,
each DO_CHANGE_SPEED it accepted) and the limit the plan uses (a reported limit wins). It watches
a vehicle only while it flies the strike, and lets go of it when it arrives, is dropped, is lost
or its mission ends. Sans-I/O, as the core.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from gcs import mission_actions as act
from gcs.fault_detector import Detection, FleetFaultDetector, FlightSample, VehicleModel
from gcs.phases import Phase
from gcs.telemetry_events import FlightData, LimitsChanged
from mavwire.faults import FaultKind, FaultSource
from planner.rendezvous import PlanReason

if TYPE_CHECKING:
    from gcs.mission_core import MissionCore

__all__ = ["FaultWatch", "FaultResponse", "at_nominal", "NOMINAL_TOLERANCE"]

#: a limit within this fraction of its nominal value is back at nominal (a repair)
NOMINAL_TOLERANCE = 1e-3


def at_nominal(value: float | None, nominal: float) -> bool:
    """Whether a reported limit is back at (or above) its nominal value."""
    return value is not None and value >= nominal * (1.0 - NOMINAL_TOLERANCE)


class FaultWatch:
    def __init__(self, members, *, accel_max_mps2: float, enabled: bool = True):
        self.enabled = enabled
        self.accel_max_mps2 = accel_max_mps2
        self.watching: set[int] = set()
        self.reset_limits(members)

    def reset_limits(self, members) -> None:
        """Watch against these nominal limits (at the start: the vehicles' own, :mod:`gcs.limits`)."""
        self.detector = FleetFaultDetector({m.id: VehicleModel(m.v_min_nominal_mps, m.v_max_nominal_mps,
                                                               self.accel_max_mps2) for m in members.values()})
        self.watching.clear()

    def commanded(self, vehicle_id: int, t_s: float | None, airspeed_mps: float) -> None:
        """An airspeed the vehicle was asked for (and took) at mission time ``t_s``."""
        if self.enabled and t_s is not None:
            self.detector.command(vehicle_id, t_s, airspeed_mps)
            self.watching.add(vehicle_id)

    def limit(self, vehicle_id: int, v_max_mps: float) -> None:
        if self.enabled:
            self.detector.set_limit(vehicle_id, v_max_mps)

    def let_go(self, vehicle_id: int) -> None:
        if self.enabled and vehicle_id in self.watching:
            self.watching.discard(vehicle_id)
            self.detector.release(vehicle_id)

    def sample(self, member, ev: FlightData, t_s: float | None) -> Detection | None:
        """A Detection when this sample confirms a loss of effectiveness of ``member``."""
        if not self.enabled or t_s is None or member.id not in self.watching:
            return None
        if member.phase != Phase.STRIKE:
            self.let_go(member.id)
            return None
        return self.detector.update(member.id, FlightSample(
            t_s=t_s, airspeed_mps=ev.airspeed_mps, groundspeed_mps=ev.groundspeed_mps,
            throttle_pct=ev.throttle_pct, climb_mps=ev.climb_mps, roll_rad=ev.roll_rad,
            turn_rate_rps=ev.yawspeed_rps))


class FaultResponse:
    """What the mission core does with a fault (it records, announces and asks for re-plans)."""

    def __init__(self, core: "MissionCore"):
        self.core = core

    def on_limits(self, m, ev: LimitsChanged, snap, now: float) -> None:
        """A vehicle's speed-limit / sensor-range parameters changed: a fault."""
        old, new = ev.previous, ev.limits
        m.take_limits(new.v_min_mps, new.v_max_mps, new.sensor_range_m)
        s = snap.get(m.id)
        t_s = None if s is None else s.mission_time_at(ev.time_boot_s)
        if s is None or s.t0_boot_s is None or old is None:
            return
        speed_changed = (old.v_max_mps, old.v_min_mps) != (new.v_max_mps, new.v_min_mps) \
            and None not in (old.v_max_mps, new.v_max_mps)
        if new.v_max_mps is not None:
            self.core.watch.limit(m.id, new.v_max_mps)  # a reported limit wins over a detected one
        nominal = m.v_max_nominal_mps
        if speed_changed and at_nominal(new.v_max_mps, nominal) and not at_nominal(old.v_max_mps, nominal):
            self.actuator_repair(m, t_s, old.v_max_mps, new.v_max_mps)
        elif speed_changed:
            self.actuator_fault(m, t_s, old.v_max_mps, new.v_max_mps, ev.at_s)
        if None not in (old.sensor_range_m, new.sensor_range_m) and old.sensor_range_m != new.sensor_range_m:
            ratio = new.sensor_range_m / m.sensor_nominal_m
            if at_nominal(new.sensor_range_m, m.sensor_nominal_m) and \
                    not at_nominal(old.sensor_range_m, m.sensor_nominal_m):
                self.core.record.repair(t_s, m.id, FaultKind.SENSOR, ratio)
                self.core.say(f"REPAIR UAV{m.id}: sensor range back to {new.sensor_range_m:.0f} m (from "
                              f"{old.sensor_range_m:.0f} m)", t_s)
                return
            self.core.record.fault(t_s, m.id, FaultKind.SENSOR, ratio)
            self.core.say(f"FAULT UAV{m.id}: sensor range {old.sensor_range_m:.0f} -> {new.sensor_range_m:.0f} m "
                          f"(x{ratio:.3f})", t_s)

    def on_flight_data(self, m, ev: FlightData, snap, now: float) -> None:
        s = snap.get(m.id)
        det = self.core.watch.sample(m, ev, None if s is None else s.mission_time_at(ev.time_boot_s))
        if det is not None:
            old = m.v_max_mps
            m.take_limits(None, det.v_max_estimate_mps, None)
            self.actuator_fault(m, det.t_s, old, m.v_max_mps, now, det)

    def actuator_fault(self, m, t_s, old_v_max: float, new_v_max: float, at_s: float,
                       detection=None) -> None:
        """A loss of effectiveness (reported, or ``detection``): recorded, and a re-plan from its instant."""
        k = new_v_max / m.v_max_nominal_mps
        if detection is None:
            self.core.record.fault(t_s, m.id, FaultKind.ACTUATOR, k)
            self.core.say(f"FAULT UAV{m.id}: loss of effectiveness k={k:.3f}, v_max {old_v_max:.1f} -> "
                          f"{new_v_max:.1f} m/s", t_s)
        else:
            self.core.record.fault(t_s, m.id, FaultKind.ACTUATOR, k, source=FaultSource.DETECTED,
                                   value_std=detection.k_std,
                                   detected_at_s=detection.detected_at_s)
            self.core.say(f"FAULT UAV{m.id} (detected from its telemetry): loss of effectiveness k={k:.3f} "
                          f"+- {detection.k_std:.3f} since t={t_s:.1f} s (seen at {detection.detected_at_s:.1f} s), "
                          f"v_max {old_v_max:.1f} -> {new_v_max:.1f} m/s", detection.detected_at_s)
        if not self.core.strike_done and m.phase.in_strike:
            self.core.requests.append(act.ReplanRequest(PlanReason.FAULT, m.id, t_s))
            if self.core.fault_seen_at_s is None:
                self.core.fault_seen_at_s = at_s  # GCS clock when the fault became known

    def actuator_repair(self, m, t_s, old_v_max: float, new_v_max: float) -> None:
        """v_max back at nominal: recorded as a repair, and a re-plan with it where the strike allows."""
        core = self.core
        core.record.repair(t_s, m.id, FaultKind.ACTUATOR, new_v_max / m.v_max_nominal_mps)
        core.say(f"REPAIR UAV{m.id}: v_max back to {new_v_max:.1f} m/s (from {old_v_max:.1f} m/s)", t_s)
        if core.strike_done or core.strike.plan_in_force is None:
            return  # before the first plan (it plans with the limits it finds) or after the strike
        if m.phase.in_strike:
            core.requests.append(act.ReplanRequest(PlanReason.REPAIR, m.id, t_s))
        elif m.phase in (Phase.TRANSIT, Phase.HOMEBOUND):
            why = self._stays_out(m)
            if why is not None:
                core.say(f"UAV{m.id} stays out of the strike team: {why}", t_s)
                return
            m.phase = Phase.WAITING  # planned for again: the planner decides whether it rejoins
            core.say(f"UAV{m.id} repaired before the strike: planned for again (it rejoins the team if it can make "
                     f"the team's window)", t_s)
            core.requests.append(act.ReplanRequest(PlanReason.REPAIR, m.id, t_s))

    def _stays_out(self, m) -> str | None:
        """Why a repaired vehicle off the strike team is not planned for again (None: it is)."""
        if m.phase == Phase.HOMEBOUND:
            return "it flies its egress path home (sent home for its range or with no surveillance to follow)"
        if any(x.phase == Phase.ARRIVED for x in self.core.members.values()):
            return "a member has reached the target already"
        return None

    def plan_speeds_commanded(self, sysids, snap, t_s: float | None) -> None:
        """A strike mission begun: its first item commands the plan's speed (for the fault watch)."""
        for sysid in sysids:
            m = self.core.by_sysid[sysid]
            s = snap.get(m.id)
            if m.phase == Phase.STRIKE and m.v_cmd_mps is not None and s is not None:
                self.core.watch.commanded(m.id, s.mission_time_s if t_s is None else t_s, m.v_cmd_mps)

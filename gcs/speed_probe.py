"""Probing a strike member's maximum speed when its throttle suggests a hidden loss (issue 12).

A loss of effectiveness k lowers what a vehicle can fly to k v_max; flown below that, it shows
only as more throttle for the same airspeed (:mod:`gcs.throttle_watch`). The plan, and every
re-plan the team may still need, counts on each member's v_max, so when a member's throttle
rises at its speed the executive *probes*: it commands the limit it plans with, and the airspeed
test of :mod:`gcs.fault_detector` measures what the vehicle reaches (a detection, with k) or
the vehicle reaches the limit (no loss: the throttle's reference is learned again). Each probe
is said in the log and kept in the report (``probes``).

Rules (sans-I/O; times are mission times of the member, from its telemetry):
 - a probe starts only when the throttle is suspected, the member flies below its limit and
   takes speed commands, none has run on it in the last COOLDOWN_S, it can end before the last
   10 % of the strike (mission time 0.9 T, T the member's arrival time), and the member can still
   make its time at v_min after flying max_s at v_max (its latest arrival, eq. of
   :func:`gcs.arrival.arrival_bounds`, less max_s (v_max / v_min - 1));
 - it ends on a detection or a reported limit (the fault's re-plan follows), on reaching the
   limit within the detector's onset tolerance, at max_s (inconclusive), at 0.9 T, or when a
   re-plan takes over the member's speed. The arrival control then takes the member back to its
   time (its path ahead is shorter: it flies slower for a while).
 - max_s = HOLD_S + 3 |v_max - v| / a_max: three times the acceleration the detector assumes
   (ArduPlane's TECS accelerates at ~1 m/s^2 at full throttle), then time for a steady sample.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from gcs.arrival import arrival_bounds

if TYPE_CHECKING:
    from gcs.mission_core import MissionCore

__all__ = ["SpeedProbes", "Probe", "LAST_FRACTION", "COOLDOWN_S"]

#: no probe runs in this last part of the strike (the issue's bound: never in the last 10 %)
LAST_FRACTION = 0.1
COOLDOWN_S = 120.0
HOLD_S = 25.0
MIN_MAX_S = 40.0


@dataclass
class Probe:
    vehicle_id: int
    t_s: float  # mission time it began
    v_mps: float  # the limit commanded
    max_s: float
    detections: int  # the detector's count when it began
    end_t_s: float | None = None
    outcome: str = ""


class SpeedProbes:
    def __init__(self, core: "MissionCore"):
        self.core = core
        self.active: dict[int, Probe] = {}
        self.done: list[Probe] = []
        self.refused: set[int] = set()  # members told they could not be probed (said once per suspicion)

    def speed(self, m, s, t_s: float, arrival_t_s: float) -> float | None:
        """The airspeed to command member ``m`` at mission time ``t_s`` for a probe, None when it is not probed."""
        det = self._detector(m)
        p = self.active.get(m.id)
        if p is not None:
            why = self._ended(p, m, det, t_s, arrival_t_s)
            if why is None:
                return p.v_mps
            self._end(p, t_s, why, det)
            return None
        if det is None or not det.throttle.suspected or m.v_cmd_mps is None:
            self.refused.discard(m.id)
            return None
        if m.v_cmd_mps >= m.v_max_mps - det.settings.onset_tol_mps:
            return None  # flown at its limit: the airspeed test sees a loss directly
        if any(q.vehicle_id == m.id and t_s - q.end_t_s < COOLDOWN_S for q in self.done):
            return None
        max_s = max(MIN_MAX_S, HOLD_S + 3.0 * (m.v_max_mps - m.v_cmd_mps) / det.model.accel_max_mps2)
        _, late, _ = arrival_bounds(s.position_km, m.waypoints_km, self.core.strike.next_index(m, s),
                                    s.heading_rad, t_s, m.v_min_mps, m.v_max_mps, self.core.config.turn_rate_dps)
        fits = t_s + max_s <= (1.0 - LAST_FRACTION) * arrival_t_s
        absorbed = late - max_s * (m.v_max_mps / m.v_min_mps - 1.0) >= arrival_t_s
        if not (fits and absorbed):
            if m.id not in self.refused:
                self.refused.add(m.id)
                self.core.say(f"UAV{m.id} needs {det.throttle.rise_pct:+.0f} % throttle at {det.throttle.at_mps:.1f} m/s "
                              f"but is not probed: " + ("the last 10 % of the strike is near" if not fits else
                                                        "it could not make its time after it"), t_s)
            return None
        p = Probe(m.id, t_s, m.v_max_mps, max_s, len(det.detections))
        self.active[m.id] = p
        self.core.say(f"UAV{m.id} probed at its v_max {p.v_mps:.1f} m/s for up to {max_s:.0f} s: it needs "
                      f"{det.throttle.rise_pct:+.0f} % throttle at {det.throttle.at_mps:.1f} m/s, a loss its speed "
                      f"cannot show (nothing else in its telemetry tells its limit)", t_s)
        return p.v_mps

    def stop(self, vehicle_id: int, t_s: float | None, why: str) -> None:
        """A re-plan (or the member's leaving the strike) takes over its speed."""
        p = self.active.get(vehicle_id)
        if p is not None:
            det = self._detector(self.core.members[vehicle_id])
            found = self._found(p, det)  # the plan is the fault's: the probe's answer is the loss
            self._end(p, p.t_s if t_s is None else t_s, found or why, None)

    # ------------------------------------------------------------------ inside

    def _detector(self, m):
        w = self.core.watch
        return w.detector[m.id] if w.enabled and m.id in w.watching else None

    def _ended(self, p: Probe, m, det, t_s: float, arrival_t_s: float) -> str | None:
        if det is None:
            return "the fault watch let the vehicle go"
        if (found := self._found(p, det)) is not None:
            return found
        if m.v_max_mps != p.v_mps:
            return f"its limit changed to {m.v_max_mps:.1f} m/s"
        last = det.last_sample
        if last is not None and last.t_s > p.t_s and last.airspeed_mps >= p.v_mps - det.settings.onset_tol_mps:
            return f"it reached {last.airspeed_mps:.1f} m/s: no loss"
        if t_s >= (1.0 - LAST_FRACTION) * arrival_t_s:
            return "the last 10 % of the strike began"
        if t_s - p.t_s >= p.max_s:
            return "no answer within its time: inconclusive"
        return None

    @staticmethod
    def _found(p: Probe, det) -> str | None:
        if det is None or len(det.detections) <= p.detections:
            return None
        d = det.detections[-1]
        return f"loss found, k={d.k_estimate:.3f} (v_max {d.v_max_estimate_mps:.1f} m/s)"

    def _end(self, p: Probe, t_s: float, why: str, det) -> None:
        del self.active[p.vehicle_id]
        p.end_t_s, p.outcome = float(t_s), why
        self.done.append(p)
        if det is not None and why.endswith("no loss"):
            det.throttle.reset()  # its throttle's new normal (an airframe that changed, not its thrust)
        self.core.record.probe(p.vehicle_id, p.t_s, p.end_t_s, p.v_mps, why)
        self.core.say(f"UAV{p.vehicle_id} probe ended after {p.end_t_s - p.t_s:.1f} s: {why}", t_s)

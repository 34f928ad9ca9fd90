"""Which mission items one vehicle reached, from MISSION_CURRENT and MISSION_ITEM_REACHED (wire seqs).

MISSION_ITEM_REACHED is one event per item reached: where the autopilot's profile says it
repeats it (PX4, :attr:`gcs.autopilot.AutopilotProfile.repeats_reached`), a report of the item
last reported is dropped until the vehicle goes back before it (MISSION_CURRENT) or gets a new
mission (:meth:`ItemProgress.replaced`).

An autopilot sends MISSION_ITEM_REACHED once (ArduPilot): a lossy link may lose it. When
MISSION_CURRENT shows the item passed and no report of it came, the item is told reached then;
its own report, should it come late, is dropped. Passed means: the current item moved on by
one within the same mission, or by more from an autopilot that reports its mission active (a
vehicle flying fast against its telemetry rate: several items between two reports; one that
reports no state, PX4, may have jumped on its own), or the mission became complete at it. A
move to an item the GCS set current (:meth:`ItemProgress.expect_jump`) is that command, not
progress.

Pure bookkeeping, in the vehicle's wire seqs; :class:`gcs.telemetry.TelemetryStore` keeps one
per vehicle, stamps what it says reached and turns the seqs into plan seqs (:mod:`gcs.plan_seq`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from pymavlink.dialects.v20 import ardupilotmega as mavlink

__all__ = ["ItemProgress"]


@dataclass
class ItemProgress:
    """The mission progress a vehicle has shown: its current item (MISSION_CURRENT) and what it reached."""

    mission_seq_raw: int | None = None
    mission_total_raw: int | None = None
    mission_state: int | None = None
    reached_raw: int | None = None
    repeat_of: int | None = None  # wire seq whose repeated MISSION_ITEM_REACHED are dropped
    inferred_raw: int | None = None  # wire seq told reached from MISSION_CURRENT, its own report not seen
    jumps: set = field(default_factory=set)  # wire seqs the GCS set current: MISSION_CURRENT there is no progress

    def current(self, seq: int, total: int, state: int, *, repeats_reached: bool) -> tuple[list[int], bool]:
        """A MISSION_CURRENT: the wire seqs it shows reached whose reports were lost (in order),
        and whether it changed the current item, the total or the state."""
        changed = (seq, total, state) != (self.mission_seq_raw, self.mission_total_raw, self.mission_state)
        if self.repeat_of is not None and (seq < self.repeat_of or total != self.mission_total_raw):
            self.repeat_of = None  # it went back before the item, or flies another mission
        reached = []
        for item in self._passed(seq, total, state):
            if item == self.reached_raw:
                continue
            # its MISSION_ITEM_REACHED was lost on the link: the item is reached all the same
            self.reached_raw = self.inferred_raw = item
            self.repeat_of = item if repeats_reached else None  # its own reports, if they come, are repeats
            reached.append(item)
        self.mission_seq_raw, self.mission_total_raw, self.mission_state = seq, total, state
        return reached, changed

    def _passed(self, seq: int, total: int, state: int) -> range:
        """The wire seqs of the items MISSION_CURRENT shows just reached: those the current item
        moved on past in the same mission, unless it moved to an item the GCS set current; or
        the item at which the mission became complete."""
        prev = self.mission_seq_raw
        if prev is None or total != self.mission_total_raw or seq == prev and state == self.mission_state:
            return range(0)
        if seq in self.jumps:
            self.jumps.clear()  # the set-current took effect
            return range(0)
        active = self.mission_state in (None, mavlink.MISSION_STATE_UNKNOWN, mavlink.MISSION_STATE_ACTIVE)
        # by one: the item reached; by more, only from an autopilot that says its mission is active
        # (one that does not, PX4, may have jumped on its own)
        if seq > prev and active and state != mavlink.MISSION_STATE_NOT_STARTED and (
                seq == prev + 1 or self.mission_state == mavlink.MISSION_STATE_ACTIVE):
            return range(prev, seq)
        if (seq == prev and self.mission_state == mavlink.MISSION_STATE_ACTIVE
                and state == mavlink.MISSION_STATE_COMPLETE):
            return range(seq, seq + 1)
        return range(0)

    def reached(self, seq: int, *, repeats_reached: bool) -> bool:
        """A MISSION_ITEM_REACHED of wire seq ``seq``: True when it is news (not a repeat, not
        an item already told reached from MISSION_CURRENT)."""
        if seq == self.repeat_of:
            return False  # the autopilot repeating its report (gcs.autopilot.PX4_PLANE)
        if seq == self.inferred_raw:
            self.inferred_raw = None  # already told, from MISSION_CURRENT (this report came late)
            return False
        self.reached_raw = seq
        self.repeat_of = seq if repeats_reached else None
        return True

    def replaced(self) -> None:
        """A new mission: the next report of any item is news, even of the item last reported."""
        self.repeat_of = self.inferred_raw = None
        self.jumps.clear()  # a set-current of the old mission is not one of this

    def expect_jump(self, raw_seq: int) -> None:
        """The GCS sets item ``raw_seq`` current: the current item moving there is not progress."""
        self.jumps.add(int(raw_seq))

"""gcs.held_events: events held for the SYSTEM_TIME + GLOBAL_POSITION_INT that stamp them."""

from __future__ import annotations

from dataclasses import dataclass

from gcs.held_events import HeldEvents


@dataclass(frozen=True)
class Ev:
    name: str
    at_s: float
    time_boot_s: float | None
    position: object


def test_a_group_is_stamped_by_the_first_system_time_and_released_with_the_position():
    h = HeldEvents()
    assert not h and not h.released_by("VFR_HUD")
    h.hold(Ev, 10.0, name="param")
    assert h.released_by("VFR_HUD") and not h.released_by("SYSTEM_TIME") and not h.released_by("GLOBAL_POSITION_INT")
    assert not h.released_by("STATUSTEXT")  # another of the group, before its stamp
    h.hold(Ev, 10.01, name="text")
    h.stamp(42.5)
    h.stamp(43.0)  # a later SYSTEM_TIME is not the group's instant
    assert h.released_by("STATUSTEXT")  # stamped: another event begins a new group
    out = h.release(43.0, "here")
    assert out == [Ev("param", 10.0, 42.5, "here"), Ev("text", 10.01, 42.5, "here")]
    assert not h and h.release(1.0, None) == []


def test_a_group_never_stamped_takes_the_latest_time_and_is_overdue_after_the_hold():
    h = HeldEvents()
    h.stamp(5.0)  # nothing held: no stamp kept
    h.hold(Ev, 3.0, name="reached")
    assert not h.overdue(3.49, 0.5) and h.overdue(3.5, 0.5)
    assert h.release(7.25, None) == [Ev("reached", 3.0, 7.25, None)]
    h.hold(Ev, 9.0, name="next")
    assert not h.overdue(9.2, 0.5)  # the hold counts from the new group's first event


def test_an_event_released_without_its_stamp_says_so_where_it_can():
    """An event class with a ``stamped`` field (MissionItemReached) is told when its group came
    unstamped (its time is then the latest known before it); stamped, it keeps the default."""
    from gcs.telemetry_events import MissionItemReached

    h = HeldEvents()
    h.hold(MissionItemReached, 3.0, sysid=1, seq=4, raw_seq=5)
    h.hold(Ev, 3.0, name="text")  # a class without the field: as before
    (reached, text) = h.release(7.25, None)
    assert reached.stamped is False and reached.time_boot_s == 7.25 and text == Ev("text", 3.0, 7.25, None)
    h.hold(MissionItemReached, 8.0, sysid=1, seq=5, raw_seq=6)
    h.stamp(8.5)
    (reached,) = h.release(9.0, None)
    assert reached.stamped is True and reached.time_boot_s == 8.5

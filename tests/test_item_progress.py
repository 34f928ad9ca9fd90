"""gcs.item_progress: the items a vehicle reached, from MISSION_CURRENT and MISSION_ITEM_REACHED
(wire seqs), on hand-worked report sequences."""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.item_progress import ItemProgress

ACTIVE, COMPLETE = mavlink.MISSION_STATE_ACTIVE, mavlink.MISSION_STATE_COMPLETE
UNKNOWN, NOT_STARTED = mavlink.MISSION_STATE_UNKNOWN, mavlink.MISSION_STATE_NOT_STARTED


def reports(p: ItemProgress, *currents, repeats=False) -> list[list[int]]:
    return [p.current(seq, total, state, repeats_reached=repeats)[0] for seq, total, state in currents]


def test_a_move_on_by_one_is_the_item_reached_and_a_report_of_it_then_is_no_news():
    p = ItemProgress()
    assert reports(p, (1, 6, ACTIVE), (1, 6, ACTIVE), (2, 6, ACTIVE)) == [[], [], [1]]
    assert not p.reached(1, repeats_reached=False)  # its own report, late
    assert p.reached(2, repeats_reached=False)  # the next one is news
    assert reports(p, (3, 6, ACTIVE)) == [[]]  # reported already: not inferred again


def test_a_move_by_several_counts_all_only_from_an_autopilot_that_reports_its_mission_active():
    assert reports(ItemProgress(), (1, 9, ACTIVE), (4, 9, ACTIVE)) == [[], [1, 2, 3]]
    assert reports(ItemProgress(), (1, 9, UNKNOWN), (4, 9, UNKNOWN)) == [[], []]  # PX4: may have jumped
    assert reports(ItemProgress(), (1, 9, UNKNOWN), (2, 9, UNKNOWN)) == [[], [1]]
    assert reports(ItemProgress(), (1, 9, ACTIVE), (2, 9, NOT_STARTED)) == [[], []]


def test_the_mission_complete_at_its_item_reaches_it():
    assert reports(ItemProgress(), (5, 6, ACTIVE), (5, 6, COMPLETE)) == [[], [5]]


def test_another_mission_or_a_set_current_is_no_progress():
    p = ItemProgress()
    assert reports(p, (1, 6, ACTIVE), (2, 8, ACTIVE)) == [[], []]  # the total changed: a new mission
    p.expect_jump(5)
    assert reports(p, (5, 8, ACTIVE), (6, 8, ACTIVE)) == [[], [5]]  # the jump, then progress again


def test_repeated_reports_are_dropped_until_the_vehicle_goes_back_or_gets_a_new_mission():
    p = ItemProgress()
    reports(p, (3, 6, ACTIVE), repeats=True)
    assert p.reached(3, repeats_reached=True)
    assert not p.reached(3, repeats_reached=True)  # PX4 repeating its report
    reports(p, (2, 6, ACTIVE), repeats=True)  # back before it
    assert p.reached(3, repeats_reached=True)
    p.replaced()
    assert p.reached(3, repeats_reached=True)
    ardupilot = ItemProgress()
    assert ardupilot.reached(3, repeats_reached=False) and ardupilot.reached(3, repeats_reached=False)  # each is news

"""GCS mission-transfer state machines (gcs.mission_transfer) under fake time.

The peer is a small vehicle-side responder written here (no timers: only the GCS's retries
drive recovery) and messages go through the real pymavlink codec both ways, so system ids,
target fields and float32 rounding are those of the wire.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from mavwire import MissionItem
from gcs.mission_transfer import (
    ITEM_TIMEOUT_S,
    RETRIES,
    TIMEOUT_S,
    ClearTransfer,
    DownloadTransfer,
    Step,
    TransferResult,
    UploadTransfer,
)

VEH = 7


def codec(sysid, compid):
    m = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    m.robust_parsing = True
    return m


class Wire:
    """Pack with the sender's codec, parse with the receiver's."""

    def __init__(self):
        self.gcs_enc, self.gcs_dec = codec(255, 190), codec(255, 190)
        self.veh_enc, self.veh_dec = codec(VEH, 1), codec(VEH, 1)
        self.other_enc = codec(VEH + 1, 1)

    @staticmethod
    def _x(msg, enc, dec):
        buf = msg.pack(enc)
        enc.seq = (enc.seq + 1) % 256
        out = dec.parse_buffer(buf)
        assert out and len(out) == 1 and out[0].get_type() == msg.get_type()
        return out[0]

    def to_vehicle(self, msg):
        return self._x(msg, self.gcs_enc, self.veh_dec)

    def to_gcs(self, msg):
        return self._x(msg, self.veh_enc, self.gcs_dec)

    def from_other(self, msg):
        return self._x(msg, self.other_enc, self.gcs_dec)


class RefVehicle:
    """Minimal vehicle side: answers each message at once, never times out by itself."""

    def __init__(self, mission=(), legacy_requests=False):
        self.mission = list(mission)
        self.rx: list[MissionItem] | None = None
        self.rx_count = 0
        self.legacy = legacy_requests

    def _req(self, seq):
        cls = mavlink.MAVLink_mission_request_message if self.legacy else mavlink.MAVLink_mission_request_int_message
        return cls(255, 190, seq, 0)

    def handle(self, m):
        t = m.get_type()
        if t == "MISSION_COUNT":
            self.rx, self.rx_count = [], m.count
            if m.count == 0:
                self.mission, self.rx = [], None
                return [mavlink.MAVLink_mission_ack_message(255, 190, 0, 0)]
            return [self._req(0)]
        if t == "MISSION_ITEM_INT":
            if self.rx is None:  # already complete: the GCS missed our ACK
                if self.mission and m.seq == len(self.mission) - 1:
                    return [mavlink.MAVLink_mission_ack_message(255, 190, 0, 0)]
                return []
            if m.seq != len(self.rx):
                return [self._req(len(self.rx))]
            self.rx.append(MissionItem.from_message(m))
            if len(self.rx) == self.rx_count:
                self.mission, self.rx = self.rx, None
                return [mavlink.MAVLink_mission_ack_message(255, 190, 0, 0)]
            return [self._req(len(self.rx))]
        if t == "MISSION_REQUEST_LIST":
            return [mavlink.MAVLink_mission_count_message(255, 190, len(self.mission), 0)]
        if t == "MISSION_REQUEST_INT":
            if m.seq >= len(self.mission):
                return [mavlink.MAVLink_mission_ack_message(255, 190, mavlink.MAV_MISSION_INVALID_SEQUENCE, 0)]
            return [self.mission[m.seq].to_message(255, 190)]
        if t == "MISSION_CLEAR_ALL":
            self.mission = []
            return [mavlink.MAVLink_mission_ack_message(255, 190, 0, 0)]
        return []


def make_items(n, seed=0):
    items = []
    for i in range(n):
        if i == 0:
            items.append(MissionItem(seq=0, frame=mavlink.MAV_FRAME_MISSION, command=mavlink.MAV_CMD_DO_CHANGE_SPEED,
                                     param1=0, param2=126.0 + seed, param3=-1))
        else:
            items.append(MissionItem(seq=i, frame=mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                                     command=mavlink.MAV_CMD_NAV_WAYPOINT, x_degE7=450_000_000 + 1000 * i + seed,
                                     y_degE7=-750_000_000 - 777 * i, z_m=1000.0 + 0.1 * i))
    return items


def run(transfer, vehicle, drops_g2v=(), drops_v2g=(), t_max=1000.0):
    """Drive ``transfer`` against ``vehicle``; dropN[i] True drops the i-th packet of that direction."""
    wire = Wire()
    g2v, v2g = list(drops_g2v), list(drops_v2g)
    counts = {"g2v": 0, "v2g": 0, "polls": 0}
    now = 0.0
    out = transfer.start(now)
    while True:
        while out:
            nxt = []
            for m in out:
                i = counts["g2v"]
                counts["g2v"] += 1
                if i < len(g2v) and g2v[i]:
                    continue
                for reply in vehicle.handle(wire.to_vehicle(m)):
                    j = counts["v2g"]
                    counts["v2g"] += 1
                    if j < len(v2g) and v2g[j]:
                        continue
                    nxt += transfer.handle(wire.to_gcs(reply), now)
            out = nxt
        if transfer.done:
            return now, counts
        assert math.isfinite(transfer.deadline)
        now = max(now, transfer.deadline)
        assert now < t_max, "transfer did not terminate"
        counts["polls"] += 1
        out = transfer.poll(now)


# ------------------------------------------------------------------ upload


def test_upload_happy_path_answers_request_int_with_item_int():
    items = make_items(5)
    v = RefVehicle()
    up = UploadTransfer(VEH, items)
    t, counts = run(up, v)
    assert up.result is TransferResult.SUCCESS and up.error is None and t == 0.0
    assert v.mission == items
    assert counts == {"g2v": 6, "v2g": 6, "polls": 0}  # COUNT + 5 items; 5 requests + the ACK
    assert up.total_retries == 0


def test_upload_answers_legacy_mission_request_with_mission_item_int():
    items = make_items(3)
    wire = Wire()
    up = UploadTransfer(VEH, items)
    (count,) = up.start(0.0)
    assert count.get_type() == "MISSION_COUNT" and count.count == 3
    for seq in range(3):
        (out,) = up.handle(wire.to_gcs(mavlink.MAVLink_mission_request_message(255, 190, seq, 0)), 0.1)
        assert out.get_type() == "MISSION_ITEM_INT" and out.seq == seq
        assert MissionItem.from_message(wire.to_vehicle(out)) == items[seq]
    assert up.step is Step.WAIT_ACK
    assert up.handle(wire.to_gcs(mavlink.MAVLink_mission_ack_message(255, 190, 0, 0)), 0.2) == []
    assert up.result is TransferResult.SUCCESS


def _resend_times(t0, first, cap, give_up):
    """Re-send instants from ``t0``: waits first, then 2 first (MAX_BACKOFF) each, at most cap, before give_up."""
    from gcs.mission_transfer import MAX_BACKOFF

    assert MAX_BACKOFF == 2.0
    out, t, wait = [], t0, first
    while t + min(wait, cap) < give_up - 1e-9:
        t += min(wait, cap)
        out.append(t)
        wait = first * MAX_BACKOFF
    return out


def _resent_while_silent(transfer, kind: str) -> tuple[list[float], float]:
    """Poll ``transfer`` at each of its deadlines, the peer silent, until it is done (nothing
    before a deadline): the instants its first message ``kind`` was re-sent, and the last poll."""
    got, now = [], transfer.deadline
    while not transfer.done:
        assert transfer.poll(transfer.deadline - 1e-6) == []  # nothing before the deadline
        now = transfer.deadline
        out = transfer.poll(now)
        if out:
            assert [m.get_type() for m in out] == [kind]
            got.append(now)
    return got, now


def test_upload_count_timeout_and_retries():
    """No request after COUNT: COUNT again after the item timeout (no round trip measured yet),
    backing off to the step timeout; TIMEOUT after RETRIES + 1 step timeouts of silence."""
    up = UploadTransfer(VEH, make_items(2))
    out = up.start(10.0)
    assert [m.get_type() for m in out] == ["MISSION_COUNT"]
    give_up = 10.0 + (RETRIES + 1) * TIMEOUT_S
    expected = _resend_times(10.0, ITEM_TIMEOUT_S, TIMEOUT_S, give_up)
    got, now = _resent_while_silent(up, "MISSION_COUNT")
    assert got == pytest.approx(expected) and len(got) >= RETRIES
    assert now == pytest.approx(give_up)
    assert up.result is TransferResult.TIMEOUT
    assert up.error.result is TransferResult.TIMEOUT and up.error.step is Step.SEND_COUNT
    assert up.total_retries == len(expected)


def test_upload_resends_last_item_after_the_measured_round_trip_and_backs_off():
    """Item re-sends follow the round trip the transfer measured (RFC 6298: srtt + 4 rttvar, at
    least MIN_RESEND_S), doubling while the vehicle is silent; progress resets all of it."""
    from gcs.mission_transfer import MIN_RESEND_S

    wire = Wire()
    up = UploadTransfer(VEH, make_items(3))
    up.start(0.0)
    rtt = 0.004  # the first request 4 ms after COUNT: rto = max(MIN_RESEND_S, rtt + 4 rtt / 2)
    (it0,) = up.handle(wire.to_gcs(mavlink.MAVLink_mission_request_int_message(255, 190, 0, 0)), rtt)
    assert it0.seq == 0
    first = max(MIN_RESEND_S, rtt + 4 * rtt / 2)
    assert up.deadline == pytest.approx(rtt + first)
    expected = _resend_times(rtt, first, TIMEOUT_S, rtt + (RETRIES + 1) * TIMEOUT_S)
    for t in expected[:6]:  # the vehicle is silent: item 0 re-sent, backing off
        assert up.poll(t - 1e-6) == []
        (again,) = up.poll(t)
        assert again.get_type() == "MISSION_ITEM_INT" and again.seq == 0
    now = expected[5]
    (it1,) = up.handle(wire.to_gcs(mavlink.MAVLink_mission_request_int_message(255, 190, 1, 0)), now + 0.01)
    assert it1.seq == 1 and up.retries_done == 0  # progress resets the retry count...
    assert up.deadline == pytest.approx(now + 0.01 + max(MIN_RESEND_S, up.round_trip.srtt + 4 * up.round_trip.rttvar))
    assert up.round_trip.srtt == pytest.approx(rtt)  # ...and a re-sent item's answer is no sample (Karn)
    (it2,) = up.handle(wire.to_gcs(mavlink.MAVLink_mission_request_int_message(255, 190, 2, 0)), now + 0.02)
    assert up.step is Step.WAIT_ACK
    (again,) = up.poll(up.deadline)  # ACK lost: last item re-sent
    assert again.seq == 2
    up.handle(wire.to_gcs(mavlink.MAVLink_mission_ack_message(255, 190, 0, 0)), up.deadline - 0.01)
    assert up.result is TransferResult.SUCCESS and up.total_retries == 7


def test_upload_gives_up_after_the_protocols_silence_however_many_resends():
    up = UploadTransfer(VEH, make_items(3))
    up.start(0.0)
    wire = Wire()
    up.handle(wire.to_gcs(mavlink.MAVLink_mission_request_int_message(255, 190, 0, 0)), 0.002)
    now = 0.002
    while not up.done:
        now = up.deadline
        up.poll(now)
        assert now < 100
    assert up.result is TransferResult.TIMEOUT and now == pytest.approx(0.002 + (RETRIES + 1) * TIMEOUT_S)


def test_upload_a_resent_item_the_vehicle_has_is_followed_by_the_next_one():
    """ArduPilot answers an item it already has with MISSION_ACK(INVALID_SEQUENCE): after our
    re-send, that says its request for the next item was lost; the next item goes at once."""
    wire = Wire()
    up = UploadTransfer(VEH, make_items(3))
    up.start(0.0)
    up.handle(wire.to_gcs(mavlink.MAVLink_mission_request_int_message(255, 190, 0, 0)), 0.002)
    (again,) = up.poll(up.deadline)
    assert again.seq == 0
    invalid = wire.to_gcs(mavlink.MAVLink_mission_ack_message(255, 190, mavlink.MAV_MISSION_INVALID_SEQUENCE, 0))
    (nxt,) = up.handle(invalid, up.deadline - 0.01)
    assert nxt.get_type() == "MISSION_ITEM_INT" and nxt.seq == 1 and up.retries_done == 0
    # a second INVALID_SEQUENCE (for our first copy, say) does not skip another item
    assert up.handle(invalid, up.deadline - 0.005) == []
    # without a re-send before it, INVALID_SEQUENCE moves nothing (the vehicle keeps requesting)
    up2 = UploadTransfer(VEH, make_items(3))
    up2.start(0.0)
    up2.handle(wire.to_gcs(mavlink.MAVLink_mission_request_int_message(255, 190, 0, 0)), 0.002)
    assert up2.handle(invalid, 0.003) == []


def test_upload_request_beyond_count_is_a_protocol_error_with_error_ack():
    wire = Wire()
    up = UploadTransfer(VEH, make_items(2))
    up.start(0.0)
    (ack,) = up.handle(wire.to_gcs(mavlink.MAVLink_mission_request_int_message(255, 190, 2, 0)), 0.1)
    assert ack.get_type() == "MISSION_ACK" and ack.type == mavlink.MAV_MISSION_INVALID_SEQUENCE
    assert up.result is TransferResult.PROTOCOL_ERROR


def test_upload_vehicle_error_ack_carries_mav_mission_result():
    wire = Wire()
    up = UploadTransfer(VEH, make_items(4))
    up.start(0.0)
    up.handle(wire.to_gcs(mavlink.MAVLink_mission_ack_message(255, 190, mavlink.MAV_MISSION_NO_SPACE, 0)), 0.1)
    assert up.result is TransferResult.VEHICLE_ERROR
    assert up.error.mav_result == mavlink.MAV_MISSION_NO_SPACE
    assert "MAV_MISSION_NO_SPACE" in str(up.error)


def test_upload_early_accept_is_protocol_error_and_invalid_sequence_mid_transfer_is_tolerated():
    wire = Wire()
    up = UploadTransfer(VEH, make_items(3))
    up.start(0.0)
    up.handle(wire.to_gcs(mavlink.MAVLink_mission_request_int_message(255, 190, 0, 0)), 0.1)
    up.handle(wire.to_gcs(mavlink.MAVLink_mission_ack_message(255, 190, mavlink.MAV_MISSION_INVALID_SEQUENCE, 0)), 0.2)
    assert not up.done and up.ignored == 1
    up.handle(wire.to_gcs(mavlink.MAVLink_mission_ack_message(255, 190, 0, 0)), 0.3)
    assert up.result is TransferResult.PROTOCOL_ERROR


def test_upload_ignores_other_systems_other_targets_and_other_mission_types():
    wire = Wire()
    up = UploadTransfer(VEH, make_items(2))
    up.start(0.0)
    assert up.handle(wire.from_other(mavlink.MAVLink_mission_request_int_message(255, 190, 0, 0)), 0.1) == []
    assert up.handle(wire.to_gcs(mavlink.MAVLink_mission_request_int_message(254, 190, 0, 0)), 0.1) == []
    assert up.handle(wire.to_gcs(mavlink.MAVLink_mission_request_int_message(
        255, 190, 0, mavlink.MAV_MISSION_TYPE_FENCE)), 0.1) == []
    assert up.handle(wire.from_other(mavlink.MAVLink_mission_ack_message(255, 190, 0, 0)), 0.1) == []
    assert up.ignored == 4 and up.step is Step.SEND_COUNT


def test_upload_validates_items():
    items = make_items(3)
    with pytest.raises(ValueError, match="expected seq 1"):
        UploadTransfer(VEH, [items[0], items[2]])
    with pytest.raises(ValueError, match="MissionItem"):
        UploadTransfer(VEH, [object()])
    with pytest.raises(ValueError, match="mission_type"):
        UploadTransfer(VEH, items, mission_type=mavlink.MAV_MISSION_TYPE_FENCE)
    with pytest.raises(ValueError, match="target_system"):
        UploadTransfer(0, items)


def test_empty_upload_succeeds_on_ack():
    v = RefVehicle(mission=make_items(2))
    up = UploadTransfer(VEH, [])
    run(up, v)
    assert up.result is TransferResult.SUCCESS and v.mission == []


def test_cancel_sends_operation_cancelled():
    up = UploadTransfer(VEH, make_items(2))
    assert up.cancel() == []  # not started: nothing to tell
    up = UploadTransfer(VEH, make_items(2))
    up.start(0.0)
    (ack,) = up.cancel()
    assert ack.type == mavlink.MAV_MISSION_OPERATION_CANCELLED and up.result is TransferResult.CANCELLED


# ------------------------------------------------------------------ download


def test_download_happy_path_and_final_ack():
    items = make_items(6, seed=3)
    v = RefVehicle(mission=items)
    dl = DownloadTransfer(VEH)
    t, counts = run(dl, v)
    assert dl.result is TransferResult.SUCCESS and dl.items == tuple(items) and t == 0.0
    # REQUEST_LIST + 6 requests + final ACK
    assert counts["g2v"] == 8 and counts["v2g"] == 7


def test_download_timeouts_list_then_item():
    wire = Wire()
    dl = DownloadTransfer(VEH)
    (rl,) = dl.start(0.0)
    assert rl.get_type() == "MISSION_REQUEST_LIST"
    # no round trip measured yet: the list is asked again after the item timeout, then twice that
    assert dl.poll(ITEM_TIMEOUT_S - 1e-6) == []
    (rl2,) = dl.poll(ITEM_TIMEOUT_S)
    assert rl2.get_type() == "MISSION_REQUEST_LIST"
    assert dl.deadline == pytest.approx(3 * ITEM_TIMEOUT_S)
    # the COUNT answers a re-sent request: no sample (Karn), items re-requested every item timeout
    (r0,) = dl.handle(wire.to_gcs(mavlink.MAVLink_mission_count_message(255, 190, 2, 0)), 2.0)
    assert r0.get_type() == "MISSION_REQUEST_INT" and r0.seq == 0 and dl.retries_done == 0
    assert dl.round_trip.srtt is None and dl.deadline == pytest.approx(2.0 + ITEM_TIMEOUT_S)
    # a duplicate COUNT (answer to the re-sent list request) is ignored
    assert dl.handle(wire.to_gcs(mavlink.MAVLink_mission_count_message(255, 190, 2, 0)), 2.01) == []
    now = 2.0
    for _ in range(RETRIES):
        now += ITEM_TIMEOUT_S
        (rr,) = dl.poll(now)
        assert rr.seq == 0
    assert dl.poll(now + ITEM_TIMEOUT_S) == [] and dl.result is TransferResult.TIMEOUT
    assert dl.error.step is Step.REQUEST_ITEMS
    with pytest.raises(RuntimeError):
        dl.items


def test_download_re_requests_after_the_measured_round_trip():
    from gcs.mission_transfer import MIN_RESEND_S

    wire = Wire()
    dl = DownloadTransfer(VEH, window=4)
    dl.start(0.0)
    reqs = dl.handle(wire.to_gcs(mavlink.MAVLink_mission_count_message(255, 190, 6, 0)), 0.003)
    assert [r.seq for r in reqs] == [0, 1, 2, 3]
    assert dl.round_trip.srtt == pytest.approx(0.003)
    first = max(MIN_RESEND_S, 0.003 + 4 * 0.0015)
    assert dl.deadline == pytest.approx(0.003 + first)
    items = make_items(6)
    dl.handle(wire.to_gcs(items[1].to_message(255, 190)), 0.004)  # item 0 lost, 1 arrives
    t = dl.deadline
    assert dl.poll(t - 1e-6) == []
    assert sorted(r.seq for r in dl.poll(t)) == [0, 2, 3]  # every one still missing, at once
    assert dl.deadline == pytest.approx(t + min(2 * first, ITEM_TIMEOUT_S))  # backing off


def test_download_ignores_duplicates_accepts_legacy_item_and_empty_mission():
    wire = Wire()
    items = make_items(3)
    dl = DownloadTransfer(VEH)
    dl.start(0.0)
    dl.handle(wire.to_gcs(mavlink.MAVLink_mission_count_message(255, 190, 3, 0)), 0.0)
    (r1,) = dl.handle(wire.to_gcs(items[0].to_message(255, 190)), 0.0)
    assert r1.seq == 1
    assert dl.handle(wire.to_gcs(items[0].to_message(255, 190)), 0.0) == []  # duplicate
    assert dl.handle(wire.to_gcs(items[2].to_message(255, 190)), 0.0) == []  # ahead of sequence
    legacy = mavlink.MAVLink_mission_item_message(255, 190, 1, items[1].frame, items[1].command, 0, 1, 0, 0, 0, 0,
                                                  items[1].lat_deg, items[1].lon_deg, items[1].z_m, 0)
    (r2,) = dl.handle(wire.to_gcs(legacy), 0.0)
    assert r2.seq == 2
    (ack,) = dl.handle(wire.to_gcs(items[2].to_message(255, 190)), 0.0)
    assert ack.get_type() == "MISSION_ACK" and ack.type == mavlink.MAV_MISSION_ACCEPTED
    got = dl.items
    assert got[0] == items[0] and got[2] == items[2]
    # legacy float degrees: float32 on the wire costs < 1e-5 deg
    assert abs(got[1].x_degE7 - items[1].x_degE7) < 100 and abs(got[1].y_degE7 - items[1].y_degE7) < 100
    empty = DownloadTransfer(VEH)
    run(empty, RefVehicle())
    assert empty.result is TransferResult.SUCCESS and empty.items == ()


def test_download_error_ack():
    wire = Wire()
    dl = DownloadTransfer(VEH)
    dl.start(0.0)
    dl.handle(wire.to_gcs(mavlink.MAVLink_mission_ack_message(255, 190, mavlink.MAV_MISSION_DENIED, 0)), 0.1)
    assert dl.result is TransferResult.VEHICLE_ERROR and dl.error.mav_result == mavlink.MAV_MISSION_DENIED


# ------------------------------------------------------------------ clear


def test_clear_success_and_timeout():
    """CLEAR_ALL is re-sent as COUNT is: after the item timeout (no round trip measured yet),
    backing off to the step timeout; TIMEOUT after RETRIES + 1 step timeouts of silence."""
    v = RefVehicle(mission=make_items(3))
    c = ClearTransfer(VEH)
    run(c, v)
    assert c.result is TransferResult.SUCCESS and v.mission == []
    c = ClearTransfer(VEH)
    assert [m.get_type() for m in c.start(0.0)] == ["MISSION_CLEAR_ALL"]
    give_up = (RETRIES + 1) * TIMEOUT_S
    expected = _resend_times(0.0, ITEM_TIMEOUT_S, TIMEOUT_S, give_up)
    got, now = _resent_while_silent(c, "MISSION_CLEAR_ALL")
    assert got == pytest.approx(expected) and len(got) >= RETRIES
    assert c.result is TransferResult.TIMEOUT and now == pytest.approx(give_up)
    assert c.error.step is Step.CLEAR and c.total_retries == len(expected)


def test_clear_measures_the_round_trip_of_a_clear_all_sent_once():
    """The ACK of a CLEAR_ALL sent once is a round-trip sample; one answering a re-sent one is
    not (Karn's rule)."""
    wire = Wire()
    ack = wire.to_gcs(mavlink.MAVLink_mission_ack_message(255, 190, mavlink.MAV_MISSION_ACCEPTED, 0))
    c = ClearTransfer(VEH)
    c.start(1.0)
    c.handle(ack, 1.006)
    assert c.result is TransferResult.SUCCESS and c.round_trip.srtt == pytest.approx(0.006)
    c = ClearTransfer(VEH)
    c.start(0.0)
    (again,) = c.poll(ITEM_TIMEOUT_S)
    assert again.get_type() == "MISSION_CLEAR_ALL"
    c.handle(ack, ITEM_TIMEOUT_S + 0.006)
    assert c.result is TransferResult.SUCCESS and c.round_trip.samples == 0


# ------------------------------------------------------------------ properties


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(0, 12), legacy=st.booleans(),
       drops=st.lists(st.tuples(st.booleans(), st.integers(0, 40)), max_size=RETRIES, unique_by=lambda d: d))
def test_property_upload_survives_any_loss_within_retry_budget(n, legacy, drops):
    """Up to RETRIES lost packets anywhere, either direction: the vehicle ends with exactly the items."""
    g2v = [False] * 41
    v2g = [False] * 41
    for to_vehicle, idx in drops:
        (g2v if to_vehicle else v2g)[idx] = True
    items = make_items(n)
    v = RefVehicle(mission=make_items(2, seed=9), legacy_requests=legacy)
    up = UploadTransfer(VEH, items)
    run(up, v, g2v, v2g)
    assert up.result is TransferResult.SUCCESS
    assert v.mission == items


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(0, 12),
       drops=st.lists(st.tuples(st.booleans(), st.integers(0, 40)), max_size=RETRIES, unique_by=lambda d: d))
def test_property_download_survives_any_loss_within_retry_budget(n, drops):
    g2v = [False] * 41
    v2g = [False] * 41
    for to_vehicle, idx in drops:
        (g2v if to_vehicle else v2g)[idx] = True
    items = make_items(n, seed=5)
    dl = DownloadTransfer(VEH)
    run(dl, RefVehicle(mission=items), g2v, v2g)
    assert dl.result is TransferResult.SUCCESS and dl.items == tuple(items)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(1, 10), g2v=st.lists(st.booleans(), max_size=80), v2g=st.lists(st.booleans(), max_size=80))
def test_property_any_loss_never_reports_success_with_a_wrong_mission(n, g2v, v2g):
    """Arbitrary loss: the transfer ends in bounded time, and SUCCESS implies the vehicle holds the items."""
    items = make_items(n, seed=1)
    old = make_items(3, seed=2)
    v = RefVehicle(mission=old)
    up = UploadTransfer(VEH, items)
    t, _ = run(up, v, g2v, v2g)
    assert t <= (n + 1) * (RETRIES + 1) * TIMEOUT_S
    if up.result is TransferResult.SUCCESS:
        assert v.mission == items
    else:
        assert up.result is TransferResult.TIMEOUT
        assert v.mission in (old, items)  # the mission in force is never a mix


def test_ack_retries_bounds_waiting_for_a_lost_final_ack():
    wire = Wire()
    up = UploadTransfer(VEH, make_items(1), ack_retries=1)
    up.start(0.0)
    up.handle(wire.to_gcs(mavlink.MAVLink_mission_request_int_message(255, 190, 0, 0)), 0.0)
    assert up.step is Step.WAIT_ACK
    (again,) = up.poll(TIMEOUT_S)
    assert again.seq == 0
    assert up.poll(2 * TIMEOUT_S) == [] and up.result is TransferResult.TIMEOUT
    assert up.all_items_sent and up.error.step is Step.WAIT_ACK
    with pytest.raises(ValueError):
        UploadTransfer(VEH, make_items(1), ack_retries=-1)


# ------------------------------------------------------------------ against mavlink_sim's vehicle side


def run_against_sim_vehicle(transfer, vehicle, g2v, v2g, t_max=600.0, t0=0.0):
    """Both sides' timers run: the GCS's deadline and the vehicle's re-request / give-up deadline;
    from ``t0`` (the vehicle's clock goes on from a previous run)."""
    wire = Wire()
    g2v, v2g = list(g2v), list(v2g)
    n = {"g2v": 0, "v2g": 0}

    def lost(way, seq):
        i = n[way]
        n[way] += 1
        return i < len(seq) and seq[i]

    def to_gcs(msgs, now):
        out = []
        for r in msgs:
            if not lost("v2g", v2g):
                out += transfer.handle(wire.to_gcs(r), now)
        return out

    while (vd := vehicle.next_deadline_s()) is not None and vd <= t0:
        vehicle.poll(vd)  # its timers up to t0 (what it sends then was for the previous transfer)
    now = t0
    out = transfer.start(now)
    while True:
        while out:
            replies = []
            for m in out:
                if not lost("g2v", g2v):
                    replies += vehicle.handle(wire.to_vehicle(m), now)
            out = to_gcs(replies, now)
        if transfer.done:
            return now
        vd = vehicle.next_deadline_s()
        now = min(transfer.deadline, vd if vd is not None else math.inf)
        assert now < t_max
        out = to_gcs(vehicle.poll(now), now) + transfer.poll(now)


def _our_fields(it):
    return (it.seq, it.frame, it.command, it.param1, it.param2, it.param3, it.param4, it.x_degE7, it.y_degE7, it.z_m)


_sim_fields = _our_fields  # the vehicle side holds the same mavwire.MissionItem


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(0, 15), g2v=st.lists(st.booleans(), max_size=120), v2g=st.lists(st.booleans(), max_size=120))
def test_property_interoperates_with_mavlink_sim_vehicle_under_any_loss(n, g2v, v2g):
    """Another team's vehicle-side machine, both timers live, arbitrary loss: SUCCESS means the vehicle
    holds exactly our items; otherwise it still holds its old mission (never a mix)."""
    from mavlink_sim.mission_protocol import VehicleMissionProtocol

    from mavlink_sim.mission_protocol import UPLOAD_TIMEOUT_S as UPLOAD_GIVE_UP_S
    from mavlink_sim.mission_store import stored

    veh = VehicleMissionProtocol(sysid=VEH)
    before = veh.items  # it presents as ArduPlane: item 0 is its home, whatever is sent as item 0
    items = make_items(n, seed=4)
    ours = [_our_fields(it) for it in ((veh.home,) + tuple(stored(it) for it in items[1:]) if items else ())]
    up = UploadTransfer(VEH, items)
    t_end = run_against_sim_vehicle(up, veh, g2v, v2g)
    if up.result is TransferResult.SUCCESS:
        assert [_sim_fields(h) for h in veh.items] == ours
    else:
        assert up.result in (TransferResult.TIMEOUT, TransferResult.VEHICLE_ERROR)
        if up.result is TransferResult.VEHICLE_ERROR:  # ArduPilot's answers: cancelled, or an error ending it
            assert up.error.mav_result in (mavlink.MAV_MISSION_OPERATION_CANCELLED, mavlink.MAV_MISSION_ERROR)
        # it still holds its old mission, or all of ours if only the final ACK got lost: never a mix
        assert veh.items == before or [_sim_fields(h) for h in veh.items] == ours
    # and a download afterwards (no loss) returns what the vehicle holds
    dl = DownloadTransfer(VEH)  # once the vehicle has given up any upload it was still waiting for
    run_against_sim_vehicle(dl, veh, [], [], t0=t_end + 2 * UPLOAD_GIVE_UP_S)
    assert [_our_fields(it) for it in dl.items] == [_sim_fields(h) for h in veh.items]


def test_lossless_upload_to_mavlink_sim_vehicle_needs_no_retry():
    from mavlink_sim.mission_protocol import VehicleMissionProtocol

    veh = VehicleMissionProtocol(sysid=VEH)
    up = UploadTransfer(VEH, make_items(30))
    assert run_against_sim_vehicle(up, veh, [], []) == 0.0
    assert up.result is TransferResult.SUCCESS and up.total_retries == 0 and veh.uploads_accepted == 1


def test_transfers_to_one_vehicle_share_its_measured_round_trip():
    """Given the vehicle's RoundTrip, a new transfer's first message is re-sent after the round
    trip the earlier transfers measured (RFC 2140's shared estimate), not after the default
    item timeout a transfer with nothing measured uses."""
    from gcs.round_trip import MIN_RESEND_S, RoundTrip

    wire = Wire()
    rt = RoundTrip()
    dl = DownloadTransfer(VEH, round_trip=rt)
    dl.start(0.0)
    dl.handle(wire.to_gcs(mavlink.MAVLink_mission_count_message(255, 190, 1, 0)), 0.003)
    assert rt.srtt == pytest.approx(0.003) and rt.samples == 1
    up = UploadTransfer(VEH, make_items(3), round_trip=rt)
    (count,) = up.start(10.0)
    assert count.get_type() == "MISSION_COUNT"
    assert up.deadline == pytest.approx(10.0 + max(MIN_RESEND_S, rt.srtt + 4 * rt.rttvar))
    (again,) = up.poll(up.deadline)
    assert again.get_type() == "MISSION_COUNT"
    alone = UploadTransfer(VEH, make_items(3))  # nothing measured: the item timeout
    alone.start(10.0)
    assert alone.deadline == pytest.approx(10.0 + ITEM_TIMEOUT_S)

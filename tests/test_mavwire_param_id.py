"""mavwire.param_id: a parameter's name in the 16-character ``param_id``, as GCS and simulated vehicle read it."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

import gcs.params
import mavlink_sim.params
from mavwire.param_id import decode_param_id, encode_param_id

REAL32 = mavlink.MAV_PARAM_TYPE_REAL32


def field_bytes(raw: bytes) -> bytes:
    """The 16 bytes of ``param_id`` in a PARAM_VALUE packed with ``raw`` as its field (pymavlink pads to 16)."""
    buf = mavlink.MAVLink_param_value_message(raw, 1.0, REAL32, 1, 0).pack(
        mavlink.MAVLink(None, srcSystem=1, srcComponent=1))
    assert buf[0] == 0xFD and buf[1] == 25  # MAVLink 2, untruncated payload (param_type is not 0)
    start = 10 + 8  # MAVLink 2 header, then param_value (float) + param_count, param_index (uint16 each)
    return bytes(buf[start:start + 16])


def parsed(raw: bytes):
    """A PARAM_VALUE with ``param_id`` field ``raw`` as pymavlink's parser hands it over."""
    buf = mavlink.MAVLink_param_value_message(raw, 1.0, REAL32, 1, 0).pack(
        mavlink.MAVLink(None, srcSystem=1, srcComponent=1))
    (m,) = mavlink.MAVLink(None, srcSystem=255, srcComponent=190).parse_buffer(buf)
    return m


@pytest.mark.parametrize("raw, name", [
    (b"ABCDEFGHIJKLMNOP", "ABCDEFGHIJKLMNOP"),  # 16 characters: the field is full, no NUL
    (b"AIRSPEED_MAX", "AIRSPEED_MAX"),  # shorter: NUL-terminated (pymavlink pads with NULs)
    (b"AIRSPEED_MAX\x00\x00\x00\x00", "AIRSPEED_MAX"),
    (b"WP_RADIUS\x00XYZ\x01\x02", "WP_RADIUS"),  # garbage after the NUL is not part of the name
    (b"A\x00BCDEFGHIJKLMNO", "A"),
    (b"\x00SIM_SPEEDUP", ""),
])
def test_cut_at_the_first_nul_in_bytes_and_in_str(raw, name):
    assert decode_param_id(raw) == name
    assert decode_param_id(bytearray(raw)) == name
    assert decode_param_id(raw.decode("ascii")) == name  # str, as pymavlink gives a parsed field


@pytest.mark.parametrize("raw", [b"ABCDEFGHIJKLMNOP", b"SIM_ENGINE_MUL", b"WP_RADIUS\x00XYZ\x01\x02"])
def test_what_came_over_the_wire(raw):
    """The field's 16 wire bytes (independent rule: bytes before the first NUL) and pymavlink's
    parsed message (str) both decode to the same name."""
    wire = field_bytes(raw)
    assert len(wire) == 16 and wire.startswith(raw)
    expected = wire[:wire.index(b"\x00")].decode() if b"\x00" in wire else wire.decode()
    assert decode_param_id(wire) == expected
    m = parsed(raw)
    assert isinstance(m.param_id, str)
    assert decode_param_id(m.param_id) == expected


def test_non_ascii_bytes_are_replaced_not_raised():
    assert decode_param_id(b"AB\xffC\x00") == "AB\ufffdC"


def test_encode():
    assert encode_param_id("ABCDEFGHIJKLMNOP") == b"ABCDEFGHIJKLMNOP"
    assert encode_param_id("WP_RADIUS") == b"WP_RADIUS"
    for bad in ("ABCDEFGHIJKLMNOPQ", "VITESSE_É", "", "A\x00B"):
        with pytest.raises(ValueError, match="at most 16"):
            encode_param_id(bad)


def test_gcs_and_vehicle_share_the_one_rule():
    assert gcs.params.decode_param_id is decode_param_id
    assert gcs.params.encode_param_id is encode_param_id
    assert mavlink_sim.params.ParamTable.decode_id is decode_param_id
    # the GCS used to strip trailing NULs only: garbage after the NUL must not reach a name
    assert gcs.params.decode_param_id(b"SENSOR_RANGE\x00\x7fjunk") == "SENSOR_RANGE"
    assert mavlink_sim.params.ParamTable.decode_id("SENSOR_RANGE\x00junk") == "SENSOR_RANGE"

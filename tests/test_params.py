"""gcs.params: the parameter exchanges under fake time (every timeout and re-request); param_id: tests/test_mavwire_param_id.py."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.params import ParamError, ParamExchange, ParamListExchange

REAL32 = mavlink.MAV_PARAM_TYPE_REAL32


def value(name, v, index=65535, count=3):
    """A PARAM_VALUE as the link hands it over (packed and parsed: param_id arrives as str)."""
    buf = mavlink.MAVLink_param_value_message(name.encode(), v, REAL32, count, index).pack(
        mavlink.MAVLink(None, srcSystem=1, srcComponent=1))
    (m,) = mavlink.MAVLink(None, srcSystem=255, srcComponent=190).parse_buffer(buf)
    return m


def test_read_answered_by_its_name_only():
    ex = ParamExchange.read(1, 1, "AIRSPEED_MAX", timeout_s=0.5, retries=1)
    (req,) = ex.start(0.0)
    assert req.get_type() == "PARAM_REQUEST_READ" and req.param_index == -1
    assert ex.handle(value("AIRSPEED_MIN", 89.0), 0.1) == [] and not ex.done
    ex.handle(value("AIRSPEED_MAX", 220.0), 0.2)
    assert ex.done and ex.value == 220.0 and ex.error is None


def test_set_resent_then_param_error():
    ex = ParamExchange.write(1, 1, "SIM_ENGINE_MUL", 0.5, timeout_s=0.5, retries=1)
    (req,) = ex.start(0.0)
    assert req.get_type() == "PARAM_SET" and req.param_value == 0.5 and req.param_type == REAL32
    assert ex.poll(0.49) == []
    assert [m.get_type() for m in ex.poll(0.5)] == ["PARAM_SET"]
    assert ex.poll(1.0) == [] and ex.done
    assert isinstance(ex.error, ParamError) and ex.error.name == "SIM_ENGINE_MUL"
    assert "after 2 requests" in str(ex.error)


def test_list_requests_what_is_missing_after_each_idle_window():
    ex = ParamListExchange(1, 1, timeout_s=10.0, idle_s=0.5)
    assert [m.get_type() for m in ex.start(0.0)] == ["PARAM_REQUEST_LIST"]
    assert [m.get_type() for m in ex.poll(0.5)] == ["PARAM_REQUEST_LIST"]  # nothing yet: list again
    ex.handle(value("A", 1.0, index=65535), 0.6)  # an answer by name: not part of the list
    assert ex.count is None and ex.deadline == 1.0
    ex.handle(value("A", 1.0, index=0), 0.7)
    assert ex.count == 3 and ex.deadline == pytest.approx(1.2)  # the idle window restarts on each value
    ex.handle(value("C", 3.0, index=2), 0.8)
    assert ex.poll(1.29) == []
    (req,) = ex.poll(1.3)
    assert req.get_type() == "PARAM_REQUEST_READ" and req.param_index == 1
    ex.handle(value("B", 2.0, index=1), 1.4)
    assert ex.done and ex.error is None and ex.values == {"A": 1.0, "B": 2.0, "C": 3.0}


def test_list_gives_up_after_timeout():
    ex = ParamListExchange(1, 1, timeout_s=1.0, idle_s=0.4)
    ex.start(0.0)
    ex.handle(value("A", 1.0, index=0, count=50), 0.1)
    assert len(ex.poll(0.5)) == 20  # missing indices, 20 at a time
    assert ex.deadline == pytest.approx(0.9)
    assert len(ex.poll(0.9)) == 20 and ex.deadline == pytest.approx(1.0)  # the last window ends at the limit
    ex.poll(1.0)
    assert ex.done and isinstance(ex.error, ParamError) and "got 1 of 50" in str(ex.error)

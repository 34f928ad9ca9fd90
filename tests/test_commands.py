"""gcs.commands: COMMAND_LONG -> COMMAND_ACK under fake time (every timeout and re-send), and the runner."""

from __future__ import annotations

import asyncio

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.commands import COMMAND_MESSAGES, CommandError, CommandExchange, CommandTimeout, command_params
from gcs.exchanges import ExchangeRunner

CMD = mavlink.MAV_CMD_DO_CHANGE_SPEED


def from_system(sysid, msg):
    """``msg`` as received from system ``sysid`` (packed and parsed, as the link hands it over)."""
    buf = msg.pack(mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1))
    (m,) = mavlink.MAVLink(None, srcSystem=255, srcComponent=190).parse_buffer(buf)
    return m


def ack(command=CMD, result=mavlink.MAV_RESULT_ACCEPTED, sysid=3):
    return from_system(sysid, mavlink.MAVLink_command_ack_message(command, result, 0, 0, 255, 190))


def test_command_params_pad_to_seven_and_reject_more():
    assert command_params([1, 2.5]) == (1.0, 2.5, 0.0, 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="at most 7"):
        command_params(range(8))


def test_accepted_on_the_first_ack():
    ex = CommandExchange(3, 1, CMD, (0, 101.0, -1), timeout_s=1.0, retries=2)
    (msg,) = ex.start(10.0)
    assert (msg.target_system, msg.target_component, msg.command, msg.confirmation) == (3, 1, CMD, 0)
    assert (msg.param1, msg.param2, msg.param3, msg.param7) == (0.0, 101.0, -1.0, 0.0)
    assert ex.deadline == 10.25 and not ex.done  # COMMAND_FIRST_RESEND_S
    assert ex.handle(ack(), 10.2) == [] and ex.done
    assert ex.result == mavlink.MAV_RESULT_ACCEPTED and ex.error is None and ex.deadline == float("inf")


def test_resent_with_growing_confirmation_then_timeout():
    """Re-sent after 0.25 s, then 0.5 s, then each timeout_s (1 s), with confirmation + 1 each
    time; CommandTimeout once the retries are sent and the last wait is over."""
    from gcs.commands import COMMAND_FIRST_RESEND_S

    assert COMMAND_FIRST_RESEND_S == 0.25
    ex = CommandExchange(3, 1, CMD, timeout_s=1.0, retries=3)
    ex.start(0.0)
    assert ex.poll(0.249) == []
    assert [m.confirmation for m in ex.poll(0.25)] == [1]
    assert ex.handle(ack(result=mavlink.MAV_RESULT_IN_PROGRESS), 0.3) == [] and not ex.done  # not an answer
    assert ex.handle(ack(command=mavlink.MAV_CMD_MISSION_START), 0.3) == [] and not ex.done  # another command
    assert ex.poll(0.749) == []
    assert [m.confirmation for m in ex.poll(0.75)] == [2]
    assert ex.poll(1.749) == []
    assert [m.confirmation for m in ex.poll(1.75)] == [3]
    assert ex.poll(2.749) == [] and not ex.done
    assert ex.poll(2.75) == [] and ex.done
    assert isinstance(ex.error, CommandTimeout) and ex.error.result is None and "after 4 sends" in str(ex.error)


def test_a_command_never_gives_up_before_its_budget():
    """However short the first waits, the give-up comes no sooner than (retries + 1) * timeout_s."""
    ex = CommandExchange(3, 1, CMD, timeout_s=0.2, retries=5)
    ex.start(0.0)
    t = 0.0
    while not ex.done:
        t = ex.deadline
        ex.poll(t)
    assert t == pytest.approx(6 * 0.2) and "after 6 sends" in str(ex.error)


def test_a_late_ack_of_an_earlier_send_still_answers():
    ex = CommandExchange(3, 1, CMD, timeout_s=1.0, retries=3)
    ex.start(0.0)
    ex.poll(1.0)
    ex.handle(ack(), 1.1)
    assert ex.done and ex.result == mavlink.MAV_RESULT_ACCEPTED


def test_refusal_is_a_command_error_unless_unchecked():
    ex = CommandExchange(3, 1, CMD)
    ex.start(0.0)
    ex.handle(ack(result=mavlink.MAV_RESULT_DENIED), 0.1)
    assert isinstance(ex.error, CommandError) and not isinstance(ex.error, CommandTimeout)
    assert ex.error.result == mavlink.MAV_RESULT_DENIED and "MAV_RESULT_DENIED" in str(ex.error)
    ex = CommandExchange(3, 1, CMD, check=False)
    ex.start(0.0)
    ex.handle(ack(result=mavlink.MAV_RESULT_DENIED), 0.1)
    assert ex.error is None and ex.result == mavlink.MAV_RESULT_DENIED


def test_runner_feeds_only_its_vehicles_messages_and_raises_the_error():
    async def main():
        sent = []
        runner = ExchangeRunner(lambda msgs, sysid: sent.extend((m.get_type(), sysid) for m in msgs), lambda: 0.0)
        ex = CommandExchange(3, 1, CMD, check=True)
        task = asyncio.create_task(runner.run(3, ex, COMMAND_MESSAGES))
        await asyncio.sleep(0)
        assert sent == [("COMMAND_LONG", 3)]
        runner.dispatch(ack(sysid=4))  # another vehicle
        await asyncio.sleep(0)
        assert not ex.done
        runner.dispatch(ack(result=mavlink.MAV_RESULT_UNSUPPORTED))
        with pytest.raises(CommandError) as err:
            await task
        assert err.value.result == mavlink.MAV_RESULT_UNSUPPORTED
        runner.dispatch(ack())  # nobody listens any more: dropped

    asyncio.run(main())


def test_a_message_showing_the_effect_answers_a_command_whose_ack_was_lost():
    """A set-current whose ACK is lost is not sent again once MISSION_CURRENT shows the item:
    a re-send after the vehicle flew on would send it back."""
    ex = CommandExchange(3, 1, mavlink.MAV_CMD_DO_SET_MISSION_CURRENT, (4,), effect=lambda m: m.seq == 4)
    ex.start(0.0)
    other = mavlink.MAVLink_mission_current_message(3)
    assert ex.handle(other, 0.1) == [] and not ex.done  # another item: not yet
    assert ex.handle(mavlink.MAVLink_mission_current_message(4), 0.2) == [] and ex.done
    assert ex.result == mavlink.MAV_RESULT_ACCEPTED and ex.error is None and ex.deadline == float("inf")
    assert ex.poll(5.0) == []  # never re-sent
    plain = CommandExchange(3, 1, mavlink.MAV_CMD_DO_SET_MISSION_CURRENT, (4,))
    plain.start(0.0)
    assert plain.handle(mavlink.MAVLink_mission_current_message(4), 0.2) == [] and not plain.done


def test_a_re_send_asks_for_its_params_anew():
    """A set-current lost on the link is re-sent at the item the vehicle should join by then
    (it flew on meanwhile), not at the one it should have joined when first sent."""
    item = {"now": 4}
    ex = CommandExchange(3, 1, mavlink.MAV_CMD_DO_SET_MISSION_CURRENT, (4,), timeout_s=1.0, retries=3,
                         params_of=lambda n: (item["now"],))
    (first,) = ex.start(0.0)
    assert (first.param1, first.confirmation) == (4.0, 0)
    item["now"] = 5  # the vehicle passed item 4 while the command was lost
    (again,) = ex.poll(0.25)
    assert (again.param1, again.confirmation) == (5.0, 1)
    (third,) = ex.poll(0.75)
    assert (third.param1, third.confirmation) == (5.0, 2)
    assert ex.handle(ack(mavlink.MAV_CMD_DO_SET_MISSION_CURRENT), 0.8) == [] and ex.done

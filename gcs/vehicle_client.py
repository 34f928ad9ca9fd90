"""High-level async API to a team of MAVLink vehicles, for the flight executive (SPEC 7, 10).

:class:`GcsClient` joins one :class:`gcs.links.MavlinkLink`, one
:class:`gcs.telemetry.TelemetryStore`, an :class:`gcs.event_streams.EventHub` and an
:class:`gcs.exchanges.ExchangeRunner` that drives the sans-I/O protocols of the GCS, and offers
per-vehicle coroutines addressed by system id:

- missions (:mod:`gcs.mission_upload`): ``upload_mission(sysid, items, verify=True)`` (read back
  and compared, whole upload attempted again on failure), ``upload_missions({sysid: items})``
  concurrently (FleetUploadError), ``download_mission``, ``clear_mission``;
- commands (:mod:`gcs.commands`): ``command_long`` -> COMMAND_ACK result, ``set_current``
  (MAV_CMD_DO_SET_MISSION_CURRENT), ``start_mission`` (MAV_CMD_MISSION_START), ``change_speed``
  (MAV_CMD_DO_CHANGE_SPEED, speed type 0 = airspeed), ``return_to_launch``;
- parameters (:mod:`gcs.params`): ``param_set`` / ``param_get`` / ``param_request_list``, values
  in the encoding of the vehicle's autopilot; the limit parameters its profile names are read
  when a vehicle is discovered or comes back (``fetch_limits``);
- what the autopilot is (:mod:`gcs.vehicle_facts`, :mod:`gcs.autopilot_version`): AUTOPILOT_VERSION asked for then too,
  kept in ``versions``; ``autopilot_version(sysid)`` waits for it, bounded (None: no answer);
- telemetry events (:mod:`gcs.telemetry_events`) through ``subscribe()`` (an async iterator
  with its own queue) or ``add_listener(callback)``, and ``state(sysid)`` snapshots
  (:class:`gcs.vehicle_telemetry.VehicleTelemetry`).

Callers always use plan seqs 0..N-1 (ArduPilot's home at item 0: :mod:`gcs.plan_seq`); a
mission is uploaded as the vehicle's autopilot takes it (:func:`gcs.plan_missions.for_autopilot`:
PX4 gets a landing after the plan's last item), and what follows the plan reads back with it.  One
mission transfer runs at a time per vehicle and one command per (vehicle, command); transfers
to different vehicles, commands and parameter requests run concurrently.  Everything runs on
the caller's event loop; ``close()`` cancels the background tasks and closes the sockets.
"""

from __future__ import annotations

import asyncio
import math
import time
from pathlib import Path
from typing import Callable, Iterable, Mapping, Sequence

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.autopilot import FlightMode
from gcs.autopilot_version import AutopilotVersion
from gcs.commands import COMMAND_MESSAGES, COMMAND_TIMEOUT_S, CommandExchange, command_params
from gcs.event_streams import EventHub, EventStream
from gcs.exchanges import ExchangeRunner
from gcs.links import GCS_COMPONENT_ID, GCS_SYSTEM_ID, MavlinkLink
from mavwire import MissionItem
from gcs.mission_transfer import RETRIES
from gcs.mission_upload import FleetUploadError, UploadReport, VehicleMissions
from gcs.params import PARAM_MESSAGES, PARAM_TIMEOUT_S, ParamExchange, ParamListExchange
from gcs.plan_missions import for_autopilot
from gcs.plan_seq import home_offset, wire_seq
from gcs.telemetry import LINK_LOST_S, TelemetryStore
from gcs.telemetry_events import LinkRegained, VehicleDiscovered
from gcs.tlog import TlogWriter
from gcs.vehicle_facts import VehicleFacts, VehicleNotFound
from gcs.vehicle_telemetry import VehicleTelemetry
from planner.scenario import Origin


__all__ = ["GcsClient", "VehicleNotFound"]


class GcsClient(VehicleFacts):
    """The GCS's view of its vehicles. ``async with GcsClient(listen="udpin:127.0.0.1:14550") as gcs:``."""

    def __init__(self, *, listen: str | None = "udpin:0.0.0.0:14550", connect: Sequence[str] = (),
                 origin: Origin | None = None, tlog: str | Path | TlogWriter | None = None,
                 signing_key: bytes | None = None, link_lost_s: float = LINK_LOST_S,
                 mission_retries: int = RETRIES, system_id: int = GCS_SYSTEM_ID,
                 component_id: int = GCS_COMPONENT_ID, poll_period_s: float = 0.05,
                 fetch_limits: bool = True, clock: Callable[[], float] = time.monotonic,
                 signing_clock: Callable[[], float] = time.time):
        self.clock = clock
        self.fetch_limits = fetch_limits
        self.poll_period_s = poll_period_s
        self._tasks: set[asyncio.Task] = set()
        self.link = MavlinkLink(listen=listen, connect=connect, tlog=tlog, signing_key=signing_key,
                                system_id=system_id, component_id=component_id, clock=clock,
                                signing_clock=signing_clock, pin_release_s=link_lost_s)
        self.telemetry = TelemetryStore(origin=origin, link_lost_s=link_lost_s, own_system=system_id)
        self.events = EventHub()
        self.exchanges = ExchangeRunner(self.link.send_many, clock)
        self.missions = VehicleMissions(self.exchanges.run, self.state, own_system=system_id,
                                        own_component=component_id, retries=mission_retries, clock=clock)
        self._cmd_locks: dict[tuple[int, int], asyncio.Lock] = {}
        self.missing_params: dict[int, set[str]] = {}  # parameters a vehicle did not answer for (asked once)
        self.versions: dict[int, AutopilotVersion] = {}  # each vehicle's AUTOPILOT_VERSION, once it answered
        self._version_tasks: dict[int, asyncio.Task] = {}
        self._poll_task: asyncio.Task | None = None
        self._remove_handler: Callable | None = None

    @property
    def mission_retries(self) -> int:
        return self.missions.retries

    @property
    def recent_events(self):
        """The latest events (a deque, oldest first)."""
        return self.events.recent

    # ------------------------------------------------------------------ lifecycle

    async def open(self) -> "GcsClient":
        await self.link.open()
        self._remove_handler = self.link.add_handler(self._on_message)
        self._poll_task = asyncio.create_task(self._poll_loop(), name="gcs-telemetry-poll")
        return self

    async def close(self) -> None:
        for t in list(self._tasks):
            t.cancel()
        for t in list(self._tasks):
            try:
                await t
            except (asyncio.CancelledError, Exception):
                pass
        self._tasks.clear()
        if self._poll_task is not None:
            self._poll_task.cancel()
            try:
                await self._poll_task
            except asyncio.CancelledError:
                pass
            self._poll_task = None
        if self._remove_handler is not None:
            self._remove_handler()
            self._remove_handler = None
        await self.link.close()

    async def __aenter__(self) -> "GcsClient":
        return await self.open()

    async def __aexit__(self, *exc) -> None:
        await self.close()

    async def _poll_loop(self) -> None:
        while True:
            self._emit(self.telemetry.poll(self.clock()))
            await asyncio.sleep(self.poll_period_s)

    # ------------------------------------------------------------------ events

    def subscribe(self, *, maxsize: int = 0) -> EventStream:
        """A new event stream receiving every telemetry event from now on."""
        return self.events.subscribe(maxsize=maxsize)

    def add_listener(self, callback: Callable[[object], None]) -> Callable[[], None]:
        """``callback(event)`` on the loop for every event (must not block); returns a remover."""
        return self.events.add_listener(callback)

    def _emit(self, events: list) -> None:
        if self.fetch_limits:
            for ev in events:
                if isinstance(ev, (VehicleDiscovered, LinkRegained)):
                    task = asyncio.get_running_loop().create_task(self._fetch_limits(ev.sysid))
                    self._tasks.add(task)
                    task.add_done_callback(self._tasks.discard)
                    if ev.sysid not in self.versions:  # asked once it answered (a regained link: not again)
                        self._ask_version(ev.sysid)
        self.events.publish(events)

    def _on_message(self, msg, now: float) -> None:
        self.exchanges.dispatch(msg)  # first: an exchange's answer is what the vehicle waits for
        if msg.get_type() == "AUTOPILOT_VERSION":
            self._keep_version(msg)
        events = self.telemetry.update(msg, now)
        if events:
            self._emit(events)

    # ------------------------------------------------------------------ vehicles

    @property
    def sysids(self) -> list[int]:
        return self.telemetry.sysids

    def state(self, sysid: int) -> VehicleTelemetry:
        if sysid not in self.telemetry:
            raise VehicleNotFound(f"no HEARTBEAT from system {sysid}")
        return self.telemetry.state(sysid, self.clock())

    def _require(self, sysid: int) -> int:
        """The vehicle's component id; VehicleNotFound before its first HEARTBEAT."""
        return self.state(sysid).component_id

    async def wait_for_vehicles(self, sysids: Iterable[int] | int, *, timeout_s: float = 10.0) -> list[int]:
        """Wait until these system ids (or this many vehicles) have sent a HEARTBEAT; all seen so far."""
        if not isinstance(sysids, int):
            sysids = sorted(set(sysids))
        deadline = self.clock() + timeout_s
        while True:
            have = self.telemetry.sysids
            if (len(have) >= sysids) if isinstance(sysids, int) else set(sysids) <= set(have):
                return have
            if self.clock() >= deadline:
                raise TimeoutError(f"vehicles {sysids} not all seen within {timeout_s} s (have {have})")
            await asyncio.sleep(0.02)

    def send(self, msg, sysid: int | None = None) -> int:
        """Send any pymavlink message to ``sysid`` (None: everyone); datagrams sent."""
        return self.link.send(msg, sysid)

    # ------------------------------------------------------------------ missions

    async def upload_mission(self, sysid: int, items: Sequence[MissionItem], *, verify: bool = True,
                             attempts: int = 3, on_accepted=None) -> UploadReport:
        """Upload ``items`` (seq 0..N-1); with ``verify`` read back and compare.

        Raises VehicleNotFound, ValueError (bad items), MissionTransferError (result TIMEOUT /
        VEHICLE_ERROR with mav_result / PROTOCOL_ERROR after ``attempts``; a definitive vehicle
        error such as MAV_MISSION_NO_SPACE at once) or MissionVerifyError.
        """
        told = []

        def accepted() -> None:
            told.append(True)
            self.telemetry.mission_replaced(sysid)
            if on_accepted is not None:
                on_accepted()

        report = await self.missions.upload(sysid, self._as_taken(sysid, items), verify=verify, attempts=attempts,
                                            on_accepted=accepted)
        if not told:  # its ACK lost, the read back verified it: replaced all the same (once: a set-current
            self.telemetry.mission_replaced(sysid)  # sent since the ACK must not be forgotten)
        return report

    async def upload_missions(self, missions: Mapping[int, Sequence[MissionItem]], *, verify: bool = True,
                              attempts: int = 3) -> dict[int, UploadReport]:
        """Concurrent ``upload_mission`` to several vehicles; FleetUploadError if any fails (after all finish)."""
        taken = {s: self._as_taken(s, items) for s, items in missions.items()}
        try:
            reports = await self.missions.upload_all(taken, verify=verify, attempts=attempts)
        except FleetUploadError as exc:
            for s in exc.reports:
                self.telemetry.mission_replaced(s)
            raise
        for s in reports:
            self.telemetry.mission_replaced(s)
        return reports

    def _as_taken(self, sysid: int, items: Sequence[MissionItem]) -> tuple[MissionItem, ...]:
        """The mission as the vehicle's autopilot takes it (a landing at home after it, on PX4)."""
        if sysid not in self.telemetry:
            return tuple(items)  # the upload says VehicleNotFound
        st = self.state(sysid)
        return for_autopilot(items, st.profile, st.home or st.position)

    async def download_mission(self, sysid: int, *, attempts: int = 3) -> tuple[MissionItem, ...]:
        """The vehicle's mission as plan items (ArduPilot's home stripped)."""
        return await self.missions.download(sysid, attempts=attempts)

    async def clear_mission(self, sysid: int, *, attempts: int = 3) -> None:
        await self.missions.clear(sysid, attempts=attempts)

    # ------------------------------------------------------------------ commands

    async def command_long(self, sysid: int, command: int, *params: float, timeout_s: float = COMMAND_TIMEOUT_S,
                           retries: int = RETRIES, check: bool = True, effect=None,
                           effect_messages: frozenset = frozenset(), params_of=None) -> int:
        """COMMAND_LONG with up to 7 params; returns the COMMAND_ACK's MAV_RESULT.

        Re-sent (``confirmation`` + 1) while no ACK comes (:class:`gcs.commands.CommandExchange`);
        CommandTimeout after ``retries`` re-sends; with ``check`` a result other than ACCEPTED
        raises CommandError. ``effect``: a test of the ``effect_messages`` that shows the command
        took effect, which answers it as an ACCEPTED ACK. ``params_of(n)``: the params of the n-th
        re-send, where they depend on a situation that moves on.
        """
        params = command_params(params)
        comp = self._require(sysid)
        exchange = CommandExchange(sysid, comp, command, params, timeout_s=timeout_s, retries=retries, check=check,
                                   effect=effect, params_of=params_of)
        async with self._cmd_locks.setdefault((sysid, command), asyncio.Lock()):
            await self.exchanges.run(sysid, exchange, COMMAND_MESSAGES | effect_messages)
        return exchange.result

    def _wire_seq(self, sysid: int, seq: int) -> int:
        return wire_seq(seq, home_offset(self.state(sysid).autopilot))

    async def set_current(self, sysid: int, seq: int, *, seq_now=None, **kw) -> int:
        """Plan item ``seq`` made the current one: MAV_CMD_DO_SET_MISSION_CURRENT, or, where the
        autopilot's profile says so (PX4 v1.15, which answers that command UNSUPPORTED),
        MAV_CMD_MISSION_START with param1 = the item (navigator_main.cpp sets the index from it;
        param2 is not read). ``seq_now()``: the item as it is when a lost command is re-sent (a
        vehicle joining a new mission flies on meanwhile: the item it joins at moves with it)."""
        if seq < 0:
            raise ValueError(f"seq: expected >= 0, got {seq}")
        wire = [self._wire_seq(sysid, seq)]  # the item of the latest send
        # MISSION_CURRENT at the item (or the next one, the item being a DO command done at once,
        # unless the vehicle was there already) says it was set though its ACK be lost: no re-send
        # then (one would send the vehicle back to the item after it had flown on)
        now_seq = self.state(sysid).mission_seq
        before = None if now_seq is None else self._wire_seq(sysid, now_seq)
        by_start = self.state(sysid).profile.set_current_by_start

        def effect(m) -> bool:
            return m.seq == wire[-1] or (m.seq == wire[-1] + 1 and before != wire[-1] + 1)

        def params_of(n: int):
            again = seq_now() if seq_now is not None else None
            if again is not None and again >= 0:
                wire.append(self._wire_seq(sysid, again))
                self.telemetry.expect_jump(sysid, wire[-1])
            return (wire[-1], 0) if by_start else (wire[-1],)

        self.telemetry.expect_jump(sysid, wire[0])  # MISSION_CURRENT moving there is this command, not progress

        kw = dict(kw, effect=effect, effect_messages=frozenset({"MISSION_CURRENT"}), params_of=params_of)
        if by_start:
            return await self.command_long(sysid, mavlink.MAV_CMD_MISSION_START, wire[0], 0, **kw)
        return await self.command_long(sysid, mavlink.MAV_CMD_DO_SET_MISSION_CURRENT, wire[0], **kw)

    async def start_mission(self, sysid: int, first_seq: int | None = None, last_seq: int | None = None, **kw) -> int:
        """MAV_CMD_MISSION_START (param1 first item, param2 last item). The whole mission (the
        default) is 0/0, the one form every autopilot takes (ArduPilot denies any other)."""
        first = 0 if first_seq is None else self._wire_seq(sysid, first_seq)
        last = 0 if last_seq is None else self._wire_seq(sysid, last_seq)
        return await self.command_long(sysid, mavlink.MAV_CMD_MISSION_START, first, last, **kw)

    async def arm(self, sysid: int, **kw) -> int:
        """MAV_CMD_COMPONENT_ARM_DISARM param1 = 1 (the autopilot's own pre-arm checks apply)."""
        return await self.command_long(sysid, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, **kw)

    async def set_mode(self, sysid: int, mode: FlightMode, **kw) -> int:
        """MAV_CMD_DO_SET_MODE with ``mode`` as the autopilot's profile encodes it (ArduPilot: the
        custom mode number in param2; PX4: main mode in param2, sub mode in param3)."""
        params = self.state(sysid).profile.set_mode_params(mode)
        if params is None:
            raise ValueError(f"system {sysid}: its autopilot has no {mode.value} mode")
        return await self.command_long(sysid, mavlink.MAV_CMD_DO_SET_MODE, *params, **kw)

    async def set_message_interval(self, sysid: int, msg_id: int, interval_s: float, **kw) -> int:
        """MAV_CMD_SET_MESSAGE_INTERVAL (the vehicle's own time; an autopilot may deny a message)."""
        return await self.command_long(sysid, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, interval_s * 1e6,
                                       check=False, **kw)

    async def change_speed(self, sysid: int, airspeed_mps: float, *, throttle_pct: float = -1.0, **kw) -> int:
        """MAV_CMD_DO_CHANGE_SPEED, speed type 0 (airspeed), m/s; throttle -1 = unchanged."""
        if not (math.isfinite(airspeed_mps) and airspeed_mps > 0):
            raise ValueError(f"airspeed_mps: expected a positive speed, got {airspeed_mps!r}")
        return await self.command_long(sysid, mavlink.MAV_CMD_DO_CHANGE_SPEED, 0, airspeed_mps, throttle_pct, **kw)

    async def return_to_launch(self, sysid: int, **kw) -> int:
        return await self.command_long(sysid, mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, **kw)

    # ------------------------------------------------------------------ parameters

    async def param_get(self, sysid: int, name: str, *, timeout_s: float = PARAM_TIMEOUT_S,
                        retries: int = RETRIES) -> float:
        """PARAM_REQUEST_READ by name -> value; ParamError without an answer."""
        exchange = ParamExchange.read(sysid, self._require(sysid), name, timeout_s=timeout_s, retries=retries,
                                      bytewise=self._bytewise(sysid))
        await self.exchanges.run(sysid, exchange, PARAM_MESSAGES)
        return exchange.value

    async def param_set(self, sysid: int, name: str, value: float, *,
                        param_type: int = mavlink.MAV_PARAM_TYPE_REAL32, timeout_s: float = PARAM_TIMEOUT_S,
                        retries: int = RETRIES) -> float:
        """PARAM_SET -> the value the vehicle reports back (it may clamp or refuse: compare if it matters)."""
        exchange = ParamExchange.write(sysid, self._require(sysid), name, value, param_type=param_type,
                                       timeout_s=timeout_s, retries=retries, bytewise=self._bytewise(sysid))
        await self.exchanges.run(sysid, exchange, PARAM_MESSAGES)
        return exchange.value

    async def param_request_list(self, sysid: int, *, timeout_s: float = 10.0, idle_s: float = 0.5) -> dict[str, float]:
        """All parameters: PARAM_REQUEST_LIST, then PARAM_REQUEST_READ by index for any missing."""
        exchange = ParamListExchange(sysid, self._require(sysid), timeout_s=timeout_s, idle_s=idle_s,
                                     bytewise=self._bytewise(sysid))
        await self.exchanges.run(sysid, exchange, PARAM_MESSAGES)
        return exchange.values

    def _bytewise(self, sysid: int) -> bool:
        """Does the vehicle's autopilot send integer parameters byte-wise (PX4)? (gcs.params)"""
        return sysid in self.telemetry and self.state(sysid).profile.params_bytewise

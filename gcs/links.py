"""MAVLink 2 over UDP and TCP for the GCS: listen and/or connect out, routes, .tlog.

:class:`MavlinkLink` owns the asyncio sockets; pymavlink is only a codec
(:mod:`gcs.mavlink_codec`: ``ardupilotmega.MAVLink(None, srcSystem=255, srcComponent=190)``,
``msg.pack``, ``parse_buffer``). Connection strings are those of :mod:`gcs.endpoints`:

- ``listen="udpin:HOST:PORT"`` binds one socket that any number of vehicles send to (the
  PX4-style udpout of each vehicle); ``connect=["udpout:HOST:PORT", ...]`` sends to fixed
  addresses from an ephemeral socket (a vehicle or a router that waits to be talked to).
- ``listen="tcpin:HOST:PORT"`` accepts TCP connections; ``connect=["tcp:HOST:PORT", ...]``
  connects to a TCP server (ArduPilot SITL's 5760, ``uavcoord sim --out tcpin:...``) and connects
  again whenever the connection is down (:mod:`gcs.tcp_links`). A TCP stream is cut into whole
  frames, and each frame is decoded, checked and routed exactly as a UDP datagram.
- UDP sockets are :class:`gcs.udp_socket.UdpSocket`: every waiting datagram is read at each
  wake-up of the loop, into a receive buffer enlarged for bursts.
- Every datagram is decoded by :class:`gcs.mavlink_codec.DatagramDecoder` (one parser per peer
  address, reset at every datagram); what it rejects is counted by reason in
  :class:`LinkStats` (:mod:`gcs.link_stats`), and nothing a peer sends raises out of the protocol.
- Routes and pins (:mod:`gcs.address_pins`): system S is believed only from the source (link
  and address) of its first accepted message; ``send(msg, sysid=S)`` goes there (or to the
  ``connect`` targets while S is unknown).  Another source claiming to be S is dropped,
  counted (``impostor_messages``) and reported once (``LinkStats.impostors``, a log warning);
  the pin moves only after S's source has been silent for ``pin_release_s``.
- MAVLink 2 signing (optional, :mod:`mavwire.signing`): with ``signing_key`` (32 bytes) every
  outgoing packet is signed with a timestamp from ``signing_clock``; unsigned, wrongly signed,
  replayed (from any address) and stale new-stream packets are rejected, each reason counted.
  The key is never logged or shown in ``repr``.
- Every accepted packet in and every packet out is appended to the .tlog (:mod:`gcs.tlog`).
  Rejected datagrams are counted, not logged: raw garbage would break .tlog readers.
- A GCS HEARTBEAT (MAV_TYPE_GCS) goes to every known peer and target once per second, so
  vehicles and routers that wait for a GCS learn our address.
"""

from __future__ import annotations

import asyncio
import dataclasses
import logging
import time
from pathlib import Path
from typing import Callable, Iterable, Sequence

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.address_pins import AddressPins, PinVerdict
from gcs.endpoints import EXPECTED_FORMS, Endpoint, EndpointMode, free_udp_port, parse_endpoint
from gcs.frame_codec import FramePacker
from gcs.link_stats import LINK_COUNTS, LinkStats
from gcs.mavlink_codec import DatagramDecoder, check_signing_key, new_codec
from gcs.tcp_links import RECONNECT_S, StreamConnection
from gcs.telemetry import LINK_LOST_S
from gcs.tlog import TlogWriter
from gcs.udp_socket import UdpSocket, open_udp
from mavwire.signing import MessageSigning

__all__ = [
    "EndpointMode",
    "Endpoint",
    "parse_endpoint",
    "free_udp_port",
    "LinkStats",
    "MavlinkLink",
    "GCS_SYSTEM_ID",
    "GCS_COMPONENT_ID",
]

log = logging.getLogger(__name__)

GCS_SYSTEM_ID = 255
GCS_COMPONENT_ID = mavlink.MAV_COMP_ID_MISSIONPLANNER  # 190

_BELIEVED = PinVerdict.BELIEVED

MessageHandler = Callable[[mavlink.MAVLink_message, float], None]


def _describe_source(source) -> str:
    """A pin's (protocol, address) source as the operator reads it: 'HOST:PORT via ENDPOINT'."""
    proto, addr = source
    return f"{addr[0]}:{addr[1]} via {proto.endpoint}"


class _Protocol:
    """Receives a UDP socket's datagrams (:mod:`gcs.udp_socket`) for the link."""

    def __init__(self, link: "MavlinkLink", endpoint: Endpoint):
        self.link = link
        self.endpoint = endpoint
        self.transport: UdpSocket | None = None

    def connection_made(self, transport):
        self.transport = transport

    def datagram_received(self, data: bytes, addr):
        self.link._on_datagram(self, data, addr)

    def error_received(self, exc):
        self.link._counts["socket_errors"] += 1


class MavlinkLink:
    """UDP / TCP MAVLink link of the GCS. Use ``async with MavlinkLink(listen=...) as link:``."""

    def __init__(self, *, listen: str | None = None, connect: Sequence[str] = (),
                 tlog: str | Path | TlogWriter | None = None, signing_key: bytes | None = None,
                 system_id: int = GCS_SYSTEM_ID, component_id: int = GCS_COMPONENT_ID,
                 heartbeat_period_s: float | None = 1.0, clock: Callable[[], float] = time.monotonic,
                 signing_clock: Callable[[], float] = time.time, pin_release_s: float = LINK_LOST_S):
        if listen is None and not connect:
            raise ValueError(f"expected listen= and/or connect=[...], each one of {EXPECTED_FORMS}")
        self.listen_endpoint = parse_endpoint(listen) if listen is not None else None
        if self.listen_endpoint is not None and not self.listen_endpoint.mode.listens:
            raise ValueError(f"listen: expected udpin:HOST:PORT or tcpin:HOST:PORT, got {listen!r}")
        self.connect_endpoints = tuple(parse_endpoint(c) for c in connect)
        for ep in self.connect_endpoints:
            if ep.mode.listens:
                raise ValueError(f"connect: expected udpout:HOST:PORT or tcp:HOST:PORT, got {ep}")
        self._signing_key = check_signing_key(signing_key)
        self.system_id = system_id
        self.component_id = component_id
        self.heartbeat_period_s = heartbeat_period_s
        self.clock = clock
        self._tlog_arg = tlog
        self.tlog: TlogWriter | None = None
        self._own_tlog = False
        self._signing = (MessageSigning(self._signing_key, wall_clock_s=signing_clock)
                         if self._signing_key is not None else None)
        self._encoder = new_codec(system_id, component_id, signing=self._signing)
        self._packer = FramePacker(system_id, component_id)  # unsigned frames, as the encoder packs them
        self._decoder = DatagramDecoder(system_id, component_id, signing=self._signing)
        self._pins = AddressPins(release_after_s=pin_release_s, describe=_describe_source)
        self._protocols: list[_Protocol] = []
        self._listen_proto: _Protocol | None = None
        self._server: asyncio.Server | None = None  # tcpin
        self._streams: list[StreamConnection] = []  # open TCP connections (accepted or made)
        self._tcp_tasks: list[asyncio.Task] = []  # one per tcp target: keeps it connected
        self._targets: list[tuple[_Protocol, tuple]] = []  # (protocol, (host, port)) of connect endpoints
        self._routes: dict[int, tuple[_Protocol, tuple]] = {}
        self._handlers: list[MessageHandler] = []
        self._heartbeat_task: asyncio.Task | None = None
        self._counts = dict.fromkeys(LINK_COUNTS, 0)
        self._open = False

    def __repr__(self) -> str:  # never shows the signing key
        eps = [str(e) for e in ((self.listen_endpoint,) if self.listen_endpoint else ()) + self.connect_endpoints]
        return f"MavlinkLink({', '.join(eps)}, signing={'on' if self._signing_key else 'off'})"

    # ------------------------------------------------------------------ lifecycle

    async def open(self) -> "MavlinkLink":
        if self._open:
            return self
        loop = asyncio.get_running_loop()
        try:
            ep = self.listen_endpoint
            if ep is not None and ep.mode is EndpointMode.TCPIN:
                self._server = await loop.create_server(lambda: self._stream(ep), ep.host, ep.port)
            elif ep is not None:
                _, proto = await open_udp(lambda: _Protocol(self, ep), (ep.host, ep.port))
                self._listen_proto = proto
                self._protocols.append(proto)
            for ep in self.connect_endpoints:
                if ep.mode is EndpointMode.TCP:
                    self._tcp_tasks.append(asyncio.create_task(self._keep_connected(ep), name=f"gcs-{ep}"))
                    continue
                bind_host = "127.0.0.1" if ep.host in ("127.0.0.1", "localhost") else "0.0.0.0"
                _, proto = await open_udp(lambda ep=ep: _Protocol(self, ep), (bind_host, 0))
                self._protocols.append(proto)
                self._targets.append((proto, (ep.host, ep.port)))
        except OSError:
            self._close_transports()
            raise
        if isinstance(self._tlog_arg, TlogWriter):
            self.tlog = self._tlog_arg
        elif self._tlog_arg is not None:
            self.tlog = TlogWriter(self._tlog_arg)
            self._own_tlog = True
        self._open = True
        if self.heartbeat_period_s:
            self._heartbeat_task = asyncio.create_task(self._heartbeat_loop(), name="gcs-heartbeat")
        return self

    def _close_transports(self) -> None:
        for t in self._tcp_tasks:
            t.cancel()
        self._tcp_tasks.clear()
        if self._server is not None:
            self._server.close()
            self._server = None
        for p in self._protocols + self._streams:
            if p.transport is not None:
                p.transport.close()
        self._protocols.clear()
        self._streams.clear()
        self._targets.clear()
        self._listen_proto = None

    # ------------------------------------------------------------------ TCP

    def _stream(self, endpoint: Endpoint) -> StreamConnection:
        return StreamConnection(endpoint, self._on_datagram, self._streams.append, self._stream_closed)

    def _stream_closed(self, conn: StreamConnection) -> None:
        if conn in self._streams:
            self._streams.remove(conn)

    async def _keep_connected(self, ep: Endpoint) -> None:
        """Connect to a ``tcp`` target, and again whenever it is not connected."""
        loop = asyncio.get_running_loop()
        while True:
            if not any(c.endpoint is ep for c in self._streams):
                try:
                    await loop.create_connection(lambda: self._stream(ep), ep.host, ep.port)
                except OSError:
                    self._counts["socket_errors"] += 1
            await asyncio.sleep(RECONNECT_S)

    async def wait_connected(self, timeout_s: float = 5.0) -> bool:
        """True once every ``tcp`` target is connected (at once for a link without any)."""
        want = [ep for ep in self.connect_endpoints if ep.mode is EndpointMode.TCP]
        end = asyncio.get_running_loop().time() + timeout_s
        while not all(any(c.endpoint is ep for c in self._streams) for ep in want):
            if asyncio.get_running_loop().time() > end:
                return False
            await asyncio.sleep(0.02)
        return True

    async def close(self) -> None:
        if self._heartbeat_task is not None:
            self._heartbeat_task.cancel()
            try:
                await self._heartbeat_task
            except asyncio.CancelledError:
                pass
            self._heartbeat_task = None
        self._close_transports()
        if self.tlog is not None:
            if self._own_tlog:
                self.tlog.close()
            else:
                self.tlog.flush()
        self._open = False

    async def __aenter__(self) -> "MavlinkLink":
        return await self.open()

    async def __aexit__(self, *exc) -> None:
        await self.close()

    async def _heartbeat_loop(self) -> None:
        hb = mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                                              mavlink.MAV_STATE_ACTIVE, 3)
        while self.heartbeat_period_s:
            self.send(hb)
            await asyncio.sleep(self.heartbeat_period_s)

    # ------------------------------------------------------------------ info

    @property
    def local_address(self) -> tuple[str, int] | None:
        """(host, port) the listen socket is bound to (useful with port 0)."""
        if self._server is not None and self._server.sockets:
            return self._server.sockets[0].getsockname()[:2]
        if self._listen_proto is None or self._listen_proto.transport is None:
            return None
        return self._listen_proto.transport.get_extra_info("sockname")[:2]

    @property
    def stats(self) -> LinkStats:
        return LinkStats(**self._counts, **dataclasses.asdict(self._decoder.counts),
                         impostors=self._pins.claimants)

    @property
    def signing(self) -> bool:
        return self._signing_key is not None

    def route(self, sysid: int) -> tuple[str, int] | None:
        r = self._routes.get(sysid)
        return None if r is None else r[1]

    @property
    def systems(self) -> list[int]:
        return sorted(self._routes)

    def add_handler(self, handler: MessageHandler) -> Callable[[], None]:
        """Call ``handler(msg, now)`` for every accepted message; returns a function that removes it."""
        self._handlers.append(handler)
        return lambda: self._handlers.remove(handler) if handler in self._handlers else None

    # ------------------------------------------------------------------ receive

    def _on_datagram(self, proto: _Protocol, data: bytes, addr) -> None:
        c = self._counts
        c["datagrams_in"] += 1
        now = self.clock()
        msgs = self._decoder.decode((id(proto), addr), data)
        if not msgs:
            c["bad_datagrams"] += 1
        source = (proto, addr)
        for m in msgs:
            sysid = m.get_srcSystem()
            verdict = self._pins.check(sysid, source, now)
            if verdict is not _BELIEVED and not self._pin_news(verdict, sysid, source):
                continue
            c["messages_in"] += 1
            if self.tlog is not None:
                self.tlog.write(bytes(m.get_msgbuf()))
            for h in tuple(self._handlers):
                try:
                    h(m, now)
                except Exception:
                    c["handler_errors"] += 1
                    log.exception("message handler failed on %s", m.get_type())

    def _pin_news(self, verdict: PinVerdict, sysid: int, source) -> bool:
        """Act on a pin verdict other than BELIEVED: route a new pin (True), count and report a claimant (False)."""
        if verdict is PinVerdict.PINNED:
            self._routes[sysid] = source
            return True
        self._counts["impostor_messages"] += 1
        for claimant in self._pins.news:
            log.warning("system %d claimed by %s, but it was discovered at %s: ignored",
                        claimant.sysid, claimant.source, claimant.pinned_source)
        self._pins.news.clear()
        return False

    # ------------------------------------------------------------------ send

    def pack(self, msg: mavlink.MAVLink_message) -> bytes:
        """Encode with the GCS's system/component id, sequence number and (optional) signature."""
        if self._signing is None:
            return self._packer.pack(msg)
        self._encoder.seq = self._packer.seq
        buf = self._signing.pack(msg, self._encoder)
        self._packer.seq = (self._packer.seq + 1) % 256
        return buf

    def _destinations(self, sysid: int | None) -> list[tuple[_Protocol, tuple]]:
        if sysid is None:
            streams = [(c, c.peer) for c in self._streams]
            seen, out = set(), []
            for proto, addr in list(self._routes.values()) + self._targets + streams:
                if (id(proto), addr) not in seen:
                    seen.add((id(proto), addr))
                    out.append((proto, addr))
            return out
        r = self._routes.get(sysid)
        if r is not None:
            return [r]
        return list(self._targets) + [(c, c.peer) for c in self._streams if c.endpoint.mode is EndpointMode.TCP]

    def send(self, msg: mavlink.MAVLink_message, sysid: int | None = None) -> int:
        """Send ``msg`` to system ``sysid`` (None: every known peer and connect target); datagrams sent."""
        dests = self._destinations(sysid)
        if not dests:
            if sysid is not None:
                self._counts["unroutable"] += 1
            return 0
        buf = self.pack(msg)
        if self.tlog is not None:
            self.tlog.write(buf)
        self._counts["messages_out"] += 1
        sent = 0
        for proto, addr in dests:
            if proto.transport is None or proto.transport.is_closing():
                continue
            try:
                proto.transport.sendto(buf, addr)
                sent += 1
            except OSError:
                self._counts["socket_errors"] += 1
        self._counts["datagrams_out"] += sent
        return sent

    def send_many(self, msgs: Iterable[mavlink.MAVLink_message], sysid: int | None = None) -> int:
        sent = 0
        for m in msgs:
            sent += self.send(m, sysid)
        return sent

"""One MAVLink 2 UDP endpoint per simulated vehicle.

pymavlink is used as a codec only: ``ardupilotmega.MAVLink(None, srcSystem=sysid,
srcComponent=1)`` packs outgoing messages and ``parse_buffer`` decodes each datagram.
The socket is non-blocking and owned by the simulator's selector loop.

Addressing (PX4-style "udpout"): everything unsolicited (telemetry, events) goes to the
GCS address given at construction *and* to every peer that sent this vehicle a valid
message in the last ``peer_timeout_s`` wall seconds; replies go to whoever asked. So any
number of vehicles can share one GCS port (MAVProxy, QGroundControl, MAVSDK style).
:meth:`UdpEndpoint.send_outgoing` sends a vehicle's outbox that way: a broadcast to those
receivers (plus an extra address when the destination names one), a reply to its address.

Robustness: every datagram is parsed on its own (parser state is reset between
datagrams, so a truncated datagram cannot spoil the next one). Datagrams from which no
valid message decodes -- random bytes, truncated or corrupted frames (bad CRC / length /
prefix), messages of unknown id -- are dropped and counted; nothing raises.

Signing (MAVLink 2, https://mavlink.io/en/guide/message_signing.html): with a 32-byte
key, every outgoing message is signed with a timestamp from ``signing_clock`` and every
incoming message must pass :meth:`mavwire.signing.MessageSigning.verify` (signature first,
then the replay and new-stream rules, per (link id, system, component)); the parser itself
never holds the key. Unsigned, wrongly signed, replayed and stale-stream messages are
rejected, each reason counted. The key is never logged or shown.

Who may talk to it (:mod:`mavlink_sim.sender_policy`, the vehicle's SYSID_MYGCS / SYSID_ENFORCE
as ArduPilot's): with SYSID_ENFORCE = 1 only its GCS's messages are handled; writes (mission,
parameters, commands, mode) only when they name this vehicle; the others are refused and
counted (``refused_not_gcs``, ``refused_broadcast``).
"""

from __future__ import annotations

import errno
import socket
import struct
import time
from dataclasses import dataclass
from typing import Callable

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from mavlink_sim.outbox import Outgoing
from mavlink_sim.sender_policy import Refusal, SenderPolicy
from mavwire.signing import SIGNING_EPOCH_UNIX_S, MessageSigning, Verdict, check_key

__all__ = ["LinkCounters", "UdpEndpoint", "open_endpoints", "SIGNING_EPOCH_UNIX_S"]
_MAX_DATAGRAM = 65535
_VERDICT_COUNTER = {Verdict.NO_SIGNATURE: "rejected_unsigned", Verdict.BAD_SIGNATURE: "rejected_bad_signature",
                    Verdict.REPLAY: "rejected_replay", Verdict.STALE_NEW_STREAM: "rejected_stale_stream"}
_REFUSAL_COUNTER = {Refusal.NOT_GCS: "refused_not_gcs", Refusal.NOT_ADDRESSED: "refused_broadcast"}


@dataclass(frozen=True)
class LinkCounters:
    """Counters of one vehicle endpoint (since construction)."""

    datagrams_in: int = 0  # datagrams received
    messages_in: int = 0  # valid messages decoded
    dropped_datagrams: int = 0  # datagrams from which no valid message decoded
    bad_frames: int = 0  # undecodable chunks: bad prefix / CRC / length / truncated
    unknown_messages: int = 0  # well-framed messages of an id the dialect does not know
    rejected_unsigned: int = 0  # signing on: unsigned messages rejected
    rejected_bad_signature: int = 0  # signing on: wrong key or altered bytes
    rejected_replay: int = 0  # signing on: genuine, but not later than its stream's last message
    rejected_stale_stream: int = 0  # signing on: genuine, a new stream over a minute behind
    refused_not_gcs: int = 0  # SYSID_ENFORCE = 1: not from SYSID_MYGCS; writes from system 0 (sender_policy)
    refused_broadcast: int = 0  # writes to every system (target 0) (sender_policy)
    messages_out: int = 0
    send_errors: int = 0  # socket errors, and messages that could not be packed (a bug)


class UdpEndpoint:
    """A vehicle's UDP socket and MAVLink codec."""

    def __init__(self, *, sysid: int, compid: int = mavlink.MAV_COMP_ID_AUTOPILOT1,
                 bind: tuple[str, int] = ("127.0.0.1", 0),
                 gcs_address: tuple[str, int] | None = ("127.0.0.1", 14550),
                 signing_key: bytes | None = None, peer_timeout_s: float = 10.0,
                 max_peers: int = 16, signing_clock: Callable[[], float] = time.time,
                 policy: SenderPolicy | None = None):
        self._signer = (MessageSigning(check_key(signing_key), wall_clock_s=signing_clock)
                        if signing_key is not None else None)
        self.sysid, self.compid = sysid, compid
        self.mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)  # the encoder
        self._parser = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)  # never holds the key
        self._parser.robust_parsing = True
        self.signing = self._signer is not None
        if self._signer is not None:
            self._signer.setup_encoder(self.mav)
        self.policy = policy if policy is not None else SenderPolicy(sysid)  # ArduPilot's defaults
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.setblocking(False)
            self.sock.bind(bind)
        except OSError:
            self.sock.close()
            raise
        self.gcs_address = _resolve(gcs_address) if gcs_address is not None else None
        self.peer_timeout_s = peer_timeout_s
        self.max_peers = max_peers
        self._peers: dict[tuple[str, int], float] = {}
        self._c = {f: 0 for f in LinkCounters.__dataclass_fields__}

    def __repr__(self) -> str:  # never shows the key
        return f"UdpEndpoint(sysid={self.sysid}, port={self.port}, signing={self.signing})"

    @property
    def port(self) -> int:
        return self.sock.getsockname()[1]

    @property
    def address(self) -> tuple[str, int]:
        return self.sock.getsockname()

    def counters(self) -> LinkCounters:
        return LinkCounters(**self._c)

    def fileno(self) -> int:
        return self.sock.fileno()

    def close(self) -> None:
        self.sock.close()

    # ------------------------------------------------------------------ receive
    def _reset_parser(self) -> None:
        m = self._parser
        m.buf = bytearray()
        m.buf_index = 0
        m.expected_length = mavlink.HEADER_LEN_V1 + 2
        m.have_prefix_error = False

    def decode_datagram(self, data: bytes) -> list:
        """All valid messages in one datagram (counting what is dropped)."""
        c = self._c
        c["datagrams_in"] += 1
        self._reset_parser()
        good = []
        try:
            msgs = self._parser.parse_buffer(data) or []
        except Exception:  # noqa: BLE001 - a peer's bytes must never crash the vehicle
            msgs = None
            c["bad_frames"] += 1
        for m in msgs or ():
            if isinstance(m, mavlink.MAVLink_bad_data):
                c["bad_frames"] += 1
            elif isinstance(m, mavlink.MAVLink_unknown):
                c["unknown_messages"] += 1
            elif self._genuine(m):
                good.append(m)
        if self._parser.buf_len() > 0:  # truncated frame at the end
            c["bad_frames"] += 1
        self._reset_parser()
        if not good:
            c["dropped_datagrams"] += 1
        c["messages_in"] += len(good)
        return good

    def _genuine(self, m) -> bool:
        """Signing off, or ``m``'s frame verified (else counted by reason); marked as signed."""
        if self._signer is None:
            return True
        verdict = self._signer.verify_message(m)
        if verdict is not Verdict.ACCEPTED:
            self._c[_VERDICT_COUNTER[verdict]] += 1
        return verdict is Verdict.ACCEPTED

    def _obeyed(self, m) -> bool:
        """The sender policy allows ``m`` (else counted by reason)."""
        refusal = self.policy.refusal(m)
        if refusal is not None:
            self._c[_REFUSAL_COUNTER[refusal]] += 1
        return refusal is None

    def receive(self, now_s: float, max_datagrams: int = 256) -> list[tuple[object, tuple[str, int]]]:
        """Drain the socket: [(message, sender address), ...]."""
        out = []
        for _ in range(max_datagrams):
            try:
                data, addr = self.sock.recvfrom(_MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                break
            except OSError as exc:  # e.g. ECONNREFUSED from an earlier send: ignore
                if exc.errno in (errno.ECONNREFUSED, errno.ECONNRESET):
                    continue
                break
            msgs = [m for m in self.decode_datagram(data) if self._obeyed(m)]
            if msgs:
                self._note_peer(addr, now_s)
                out.extend((m, addr) for m in msgs)
        return out

    def _note_peer(self, addr, now_s: float) -> None:
        if addr == self.gcs_address:
            return
        self._peers[addr] = now_s
        if len(self._peers) > self.max_peers:
            oldest = min(self._peers, key=self._peers.get)
            del self._peers[oldest]

    def destinations(self, now_s: float) -> list[tuple[str, int]]:
        """Where unsolicited messages go: the GCS address and live peers."""
        stale = [a for a, t in self._peers.items() if now_s - t > self.peer_timeout_s]
        for a in stale:
            del self._peers[a]
        dests = [self.gcs_address] if self.gcs_address is not None else []
        dests.extend(self._peers)
        return dests

    # ------------------------------------------------------------------ send
    def pack(self, msg) -> bytes:
        buf = self._signer.pack(msg, self.mav) if self._signer is not None else msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        return buf

    def send(self, msg, to: tuple[str, int] | list[tuple[str, int]], streams=None, all_streams: bool = False) -> None:
        """Pack once and send to one address or a list of addresses. ``streams``
        (:class:`mavlink_sim.tcp_link.TcpLinks`) takes the addresses it owns, and every
        connection with ``all_streams``."""
        try:
            buf = self.pack(msg)
        except (struct.error, OverflowError, ValueError, TypeError):  # a field out of its wire range
            self._c["send_errors"] += 1
            return
        if streams is not None and all_streams:
            streams.write(buf)
        for addr in ([to] if isinstance(to, tuple) else to):
            if streams is not None and streams.owns(addr):
                if not all_streams:
                    streams.write(buf, addr)
                continue
            try:
                self.sock.sendto(buf, addr)
                self._c["messages_out"] += 1
            except OSError:
                self._c["send_errors"] += 1

    def send_outgoing(self, sends: list[Outgoing], now_s: float, streams=None) -> None:
        """Send a vehicle's outbox in order, resolving each destination (see the module doc);
        broadcasts also go to every connection of ``streams`` (TCP)."""
        receivers = None
        for o in sends:
            d = o.destination
            if not d.broadcast:
                self.send(o.message, d.address, streams)
                continue
            if receivers is None:
                receivers = self.destinations(now_s)
            extra = d.address is not None and d.address not in receivers
            self.send(o.message, receivers + [d.address] if extra else receivers, streams, all_streams=True)


def open_endpoints(sysids, *, bind_host: str, ports=None, gcs_address: tuple[str, int] | None,
                   signing_key: bytes | None, signing_clock: Callable[[], float] = time.time,
                   policies=None) -> list[UdpEndpoint]:
    """One endpoint per sysid on ``bind_host`` (``ports[i]``, or ephemeral), each with its
    sender policy (``policies[i]``); none left open on failure."""
    links: list[UdpEndpoint] = []
    try:
        for i, sysid in enumerate(sysids):
            port = 0 if ports is None else int(ports[i])
            links.append(UdpEndpoint(sysid=sysid, bind=(bind_host, port), gcs_address=gcs_address,
                                     signing_key=signing_key, signing_clock=signing_clock,
                                     policy=None if policies is None else policies[i]))
    except BaseException:
        for link in links:
            link.close()
        raise
    return links


def _resolve(addr: tuple[str, int]) -> tuple[str, int]:
    host, port = addr
    if not 0 < int(port) < 65536:
        raise ValueError(f"gcs_address: expected a port in 1..65535, got {port}")
    return (socket.gethostbyname(host), int(port))

"""MAVLink 2 over TCP for every vehicle of a simulator: ``tcpin`` (listen) or ``tcp`` (connect out).

ArduPilot SITL serves MAVLink on TCP 5760 and most GCSs connect there; the simulator can do the
same. One :class:`TcpLinks` serves all the vehicles of a simulator, as a MAVLink router does:

- ``listen=(host, port)`` (tcpin): any number of GCSs connect; ``connect=(host, port)`` (tcp):
  the simulator connects to a GCS that listens, and connects again a second after losing it.
- Every connection carries every vehicle: what a vehicle broadcasts goes to every connection
  (as to its UDP receivers); a reply goes to the connection that asked. A message received is
  handed to every vehicle, each of which ignores what is addressed to another system.
- Framing and signing are those of UDP: each vehicle's endpoint packs (and signs) its messages
  (:meth:`mavlink_sim.endpoint.UdpEndpoint.pack`); incoming frames are parsed from the byte
  stream (a frame may span reads), checked by :meth:`mavwire.signing.MessageSigning.verify_message`
  when a key is set, and what every vehicle's sender policy refuses is dropped
  (:mod:`mavlink_sim.sender_policy`); each drop is counted in :class:`TcpCounters`. A message
  some vehicles refuse goes only to the others (:meth:`TcpLinks.admits`).
- A connection is known to the vehicles by a pseudo-address ``("tcp:HOST", PORT)`` of its peer
  (:func:`is_stream_address`), so replies find their way back.

Sockets are non-blocking and owned by the simulator's selector thread (:meth:`sockets` tells
which to watch, :meth:`on_readable` and :meth:`poll` do the work). What cannot be written at once
is kept and written on the next :meth:`poll`; a peer that lets more than :data:`MAX_PENDING_BYTES`
pile up is dropped. Nothing a peer sends raises.
"""

from __future__ import annotations

import errno
import socket
import time
from dataclasses import dataclass, field
from typing import Callable

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from mavlink_sim.sender_policy import SenderPolicy
from mavwire.signing import MessageSigning, Verdict, check_key

__all__ = ["TcpLinks", "TcpCounters", "is_stream_address", "STREAM_PREFIX", "MAX_PENDING_BYTES", "RECONNECT_S"]

STREAM_PREFIX = "tcp:"
MAX_PENDING_BYTES = 1 << 20
RECONNECT_S = 1.0
_READ_BYTES = 65536


def is_stream_address(addr) -> bool:
    """True for the pseudo-address of a TCP connection (``("tcp:HOST", PORT)``)."""
    return isinstance(addr, tuple) and isinstance(addr[0], str) and addr[0].startswith(STREAM_PREFIX)


@dataclass
class TcpCounters:
    """Counters of the TCP links of one simulator (since construction)."""

    connections: int = 0  # connections accepted or made
    bytes_in: int = 0
    messages_in: int = 0  # valid messages decoded
    bad_frames: int = 0  # undecodable frames in the stream
    rejected_signature: int = 0  # signing on: unsigned, wrongly signed, replayed or stale
    refused: int = 0  # messages every vehicle's sender policy refused
    messages_out: int = 0
    dropped_peers: int = 0  # peers closed for an error or for not reading


@dataclass
class _Conn:
    sock: socket.socket
    address: tuple[str, int]  # the pseudo-address the vehicles see
    parser: object
    pending: bytearray = field(default_factory=bytearray)


class TcpLinks:
    """The TCP side of a simulator (see the module doc). ``sysids``: its vehicles."""

    def __init__(self, *, sysids, listen: tuple[str, int] | None = None, connect: tuple[str, int] | None = None,
                 signing_key: bytes | None = None, signing_clock: Callable[[], float] = time.time,
                 policies=None):
        if (listen is None) == (connect is None):
            raise ValueError("expected listen=(host, port) or connect=(host, port)")
        self._signer = (MessageSigning(check_key(signing_key), wall_clock_s=signing_clock)
                        if signing_key is not None else None)
        self._policies = list(policies) if policies is not None else [SenderPolicy(s) for s in sysids]
        self._connect_to = connect
        self._next_connect_s = 0.0
        self._conns: dict[socket.socket, _Conn] = {}
        self.counters = TcpCounters()
        self._listener: socket.socket | None = None
        if listen is not None:
            self._listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            try:
                self._listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                self._listener.bind(listen)
                self._listener.listen(8)
                self._listener.setblocking(False)
            except OSError:
                self._listener.close()
                raise

    @property
    def address(self) -> tuple[str, int] | None:
        """(host, port) listened on (tcpin), else None."""
        return None if self._listener is None else self._listener.getsockname()[:2]

    @property
    def peers(self) -> list[tuple[str, int]]:
        return [c.address for c in self._conns.values()]

    def sockets(self) -> list[socket.socket]:
        """The sockets to watch for reading now."""
        return ([self._listener] if self._listener is not None else []) + list(self._conns)

    # ------------------------------------------------------------------ connections
    def _add(self, sock: socket.socket, peer) -> None:
        sock.setblocking(False)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        parser = mavlink.MAVLink(None)
        parser.robust_parsing = True
        self._conns[sock] = _Conn(sock, (STREAM_PREFIX + str(peer[0]), int(peer[1])), parser)
        self.counters.connections += 1

    def _drop(self, conn: _Conn) -> None:
        self._conns.pop(conn.sock, None)
        conn.sock.close()
        self.counters.dropped_peers += 1

    def _try_connect(self, now_s: float) -> None:
        if self._connect_to is None or self._conns or now_s < self._next_connect_s:
            return
        self._next_connect_s = now_s + RECONNECT_S
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        sock.settimeout(0.2)
        try:
            sock.connect(self._connect_to)
        except OSError:
            sock.close()
            return
        self._add(sock, sock.getpeername())

    # ------------------------------------------------------------------ receive
    def on_readable(self, sock: socket.socket) -> list[tuple[object, tuple[str, int]]]:
        """Accept, or read what a connection sent: [(message, pseudo-address), ...] to deliver."""
        if sock is self._listener:
            try:
                conn, peer = sock.accept()
            except OSError:
                return []
            self._add(conn, peer)
            return []
        conn = self._conns.get(sock)
        if conn is None:
            return []
        try:
            data = sock.recv(_READ_BYTES)
        except (BlockingIOError, InterruptedError):
            return []
        except OSError:
            data = b""
        if not data:
            self._drop(conn)
            return []
        self.counters.bytes_in += len(data)
        return [(m, conn.address) for m in self._decode(conn, data)]

    def _decode(self, conn: _Conn, data: bytes) -> list:
        try:
            msgs = conn.parser.parse_buffer(data) or []
        except Exception:  # noqa: BLE001 - a peer's bytes must never stop the simulator
            self.counters.bad_frames += 1
            return []
        good = []
        for m in msgs:
            if isinstance(m, (mavlink.MAVLink_bad_data, mavlink.MAVLink_unknown)):
                self.counters.bad_frames += 1
            elif self._signer is not None and self._signer.verify_message(m) is not Verdict.ACCEPTED:
                self.counters.rejected_signature += 1
            elif all(p.refusal(m) is not None for p in self._policies):
                self.counters.refused += 1
            else:
                good.append(m)
        self.counters.messages_in += len(good)
        return good

    def admits(self, index: int, msg) -> bool:
        """May vehicle ``index`` (of ``sysids``) handle ``msg``? (its sender policy)"""
        return self._policies[index].refusal(msg) is None

    # ------------------------------------------------------------------ send
    def owns(self, addr) -> bool:
        """Is ``addr`` one of these connections?"""
        return is_stream_address(addr)

    def write(self, buf: bytes, to: tuple[str, int] | None = None) -> None:
        """Queue a packed message for the connection ``to`` (None: every connection) and write."""
        for conn in list(self._conns.values()):
            if to is not None and conn.address != to:
                continue
            conn.pending += buf
            self.counters.messages_out += 1
            self._flush(conn)

    def _flush(self, conn: _Conn) -> None:
        if not conn.pending:
            return
        try:
            n = conn.sock.send(conn.pending)
        except (BlockingIOError, InterruptedError):
            n = 0
        except OSError as exc:
            if exc.errno not in (errno.EAGAIN, errno.EWOULDBLOCK):
                return self._drop(conn)
            n = 0
        del conn.pending[:n]
        if len(conn.pending) > MAX_PENDING_BYTES:
            self._drop(conn)

    def poll(self, now_s: float) -> None:
        """Write what is pending; connect (again) in ``tcp`` mode."""
        for conn in list(self._conns.values()):
            self._flush(conn)
        self._try_connect(now_s)

    def close(self) -> None:
        for conn in list(self._conns.values()):
            conn.sock.close()
        self._conns.clear()
        if self._listener is not None:
            self._listener.close()
            self._listener = None

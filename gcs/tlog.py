"""MAVLink telemetry log writer (SPEC 7 "Records").

The .tlog format of MAVProxy / QGroundControl / MAVExplorer: each record is an 8-byte
big-endian count of microseconds since the Unix epoch followed by one raw MAVLink packet
(pymavlink's ``mavutil.mavlink_connection(path)`` reads it).  One record per packet, never per
datagram: a datagram holding several packets is split so every packet has its own timestamp.
"""

from __future__ import annotations

import struct
import time
from pathlib import Path

__all__ = ["TlogWriter"]

_TS = struct.Struct(">Q")


class TlogWriter:
    """Append-only .tlog writer; ``write(packet)`` stamps with wall time unless ``t_us`` is given."""

    def __init__(self, path: str | Path, *, append: bool = False, flush_every: int = 256):
        self.path = Path(path)
        self._f = open(self.path, "ab" if append else "wb")
        self._flush_every = max(1, flush_every)
        self._pending = 0
        self.records = 0

    def write(self, packet: bytes, t_us: int | None = None) -> None:
        if self._f is None:
            raise ValueError("tlog is closed")
        if t_us is None:
            t_us = time.time_ns() // 1000
        self._f.write(_TS.pack(t_us))
        self._f.write(packet)
        self.records += 1
        self._pending += 1
        if self._pending >= self._flush_every:
            self.flush()

    def flush(self) -> None:
        if self._f is not None:
            self._f.flush()
            self._pending = 0

    def close(self) -> None:
        if self._f is not None:
            self._f.close()
            self._f = None

    @property
    def closed(self) -> bool:
        return self._f is None

    def __enter__(self) -> "TlogWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

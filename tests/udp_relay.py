"""A lossy UDP relay for tests (SPEC 10 "Lossy links"): vehicles <-> relay <-> GCS on 127.0.0.1.

Vehicles send to ``relay.address``; for each vehicle address the relay opens its own upstream
socket towards the GCS (so the GCS still sees one peer address per vehicle) and forwards the
GCS's answers back.  Each datagram is dropped with probability ``drop`` in each direction,
decided by a seeded RNG; ``paused`` drops everything (a link outage).  Runs one selector
thread; ``stop()`` joins it and closes every socket.
"""

from __future__ import annotations

import random
import selectors
import socket
import threading


class LossyRelay:
    def __init__(self, gcs_address: tuple[str, int], *, drop: float = 0.3, seed: int = 1):
        if not 0.0 <= drop < 1.0:
            raise ValueError("drop: expected 0 <= drop < 1")
        self.gcs_address = gcs_address
        self.drop = drop
        self.rng = random.Random(seed)
        self.paused = False
        self.forwarded = {"up": 0, "down": 0}
        self.dropped = {"up": 0, "down": 0}
        self._sel = selectors.DefaultSelector()
        self._front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._front.bind(("127.0.0.1", 0))
        self._front.setblocking(False)
        self._sel.register(self._front, selectors.EVENT_READ, None)
        self._up: dict[tuple, socket.socket] = {}
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def address(self) -> tuple[str, int]:
        return self._front.getsockname()

    def _lose(self, way: str) -> bool:
        if self.paused or self.rng.random() < self.drop:
            self.dropped[way] += 1
            return True
        self.forwarded[way] += 1
        return False

    def _run(self) -> None:
        while not self._stop.is_set():
            for key, _ in self._sel.select(timeout=0.05):
                sock, vehicle_addr = key.fileobj, key.data
                try:
                    data, src = sock.recvfrom(65535)
                except OSError:
                    continue
                if vehicle_addr is None:  # from a vehicle, towards the GCS
                    up = self._up.get(src)
                    if up is None:
                        up = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                        up.bind(("127.0.0.1", 0))
                        up.setblocking(False)
                        self._up[src] = up
                        self._sel.register(up, selectors.EVENT_READ, src)
                    if not self._lose("up"):
                        try:
                            up.sendto(data, self.gcs_address)
                        except OSError:
                            pass
                else:  # from the GCS, back to that vehicle
                    if not self._lose("down"):
                        try:
                            self._front.sendto(data, vehicle_addr)
                        except OSError:
                            pass

    def start(self) -> "LossyRelay":
        self._thread = threading.Thread(target=self._run, name="lossy-relay", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None
        for s in [self._front, *self._up.values()]:
            try:
                self._sel.unregister(s)
            except (KeyError, ValueError):
                pass
            s.close()
        self._sel.close()

    def __enter__(self) -> "LossyRelay":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

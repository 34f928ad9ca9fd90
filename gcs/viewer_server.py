"""The viewer's viser server on its TCP port: bound where asked, never elsewhere, freed on stop.

A :class:`ViewerServer` binds 127.0.0.1 unless told otherwise. viser moves to the next port
when the one asked for is taken; here that is an error (:class:`PortInUse`), never silently
another port (``port=0`` picks a free one: read it back from ``port`` / ``url``). Stopping
returns as soon as the listening socket is closed: viser's own ``stop()`` can take several
seconds while a browser holds idle connections (Chromium keeps pre-connected sockets open), so
it runs on a helper thread.
"""

from __future__ import annotations

import socket
import threading
import time

__all__ = ["PortInUse", "ViewerServer"]


class PortInUse(OSError):
    """The viewer's port is taken by another program (viser would have moved to the next one)."""


def _loopback(host: str) -> str:
    """Where to reach a server bound to ``host`` from this machine."""
    return "127.0.0.1" if host in ("0.0.0.0", "") else ("::1" if host == "::" else host)


class ViewerServer:
    """One viser server: :meth:`open` it once, :meth:`close` it once."""

    def __init__(self, host: str, port: int, title: str):
        if not (0 <= int(port) <= 65535):
            raise ValueError(f"port: expected 0..65535, got {port}")
        self.host = str(host)
        self.port_requested = int(port)
        self.title = title
        self.viser = None  # viser.ViserServer once open
        self._port: int | None = None

    def open(self):
        """Bind and light the scene; returns the ``viser.ViserServer`` (PortInUse: the port is taken)."""
        import viser  # local: `planner`-only users never pay for it

        self.viser = viser.ViserServer(host=self.host, port=self.port_requested, label=self.title, verbose=False)
        self._port = int(self.viser.get_port())
        if self.port_requested and self._port != self.port_requested:  # viser moved on: it was taken
            self.viser.stop()
            raise PortInUse(f"port {self.port_requested} on {self.host} is already in use")
        scene = self.viser.scene
        scene.set_up_direction("+z")
        # No shadows: a km-scale map does not need them and they double the render cost
        # (software WebGL in CI renders every frame on the CPU).
        scene.configure_default_lights(enabled=True, cast_shadow=False)
        scene.configure_environment_map(hdri=None)  # no HDR lighting to build
        scene.add_light_ambient("/lights/ambient", intensity=1.6)
        return self.viser

    def close(self, deadline: float) -> None:
        """Stop the server; returns once its port no longer listens or at ``deadline`` (time.monotonic)."""
        stopper = threading.Thread(target=self.viser.stop, name="uavcoord-viewer-stop", daemon=True)
        stopper.start()
        while stopper.is_alive() and time.monotonic() < deadline:
            stopper.join(0.02)
            if not self.listening():
                break

    def listening(self) -> bool:
        host = _loopback(self.host)
        with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_STREAM) as s:
            s.settimeout(0.2)
            return s.connect_ex((host, self.port)) == 0

    @property
    def port(self) -> int:
        """The bound TCP port (once open)."""
        if self._port is None:
            raise RuntimeError("MissionViewer.port: not started")
        return self._port

    @property
    def url(self) -> str:
        """``http://host:port`` of the running view (loopback when bound to 0.0.0.0)."""
        host = "127.0.0.1" if self.host in ("0.0.0.0", "") else self.host
        if ":" in host and not host.startswith("["):
            host = f"[{host}]"
        return f"http://{host}:{self.port}"

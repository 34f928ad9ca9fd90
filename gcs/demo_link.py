"""`uavcoord demo --link`: the link between the demo's GCS and its simulated vehicles.

One connection string, as the GCS sees it (the forms of :mod:`gcs.endpoints`); the vehicles take
the other end, as ``uavcoord sim --out`` would (:func:`gcs.cli_sim.link_kwargs` builds their
:class:`mavlink_sim.Simulator` endpoints):

- ``udpin:HOST:PORT`` (the default, on 127.0.0.1 and a free port, or ``--gcs-port``): the GCS
  listens on UDP, every vehicle sends to it (the vehicles' ``udpout``);
- ``tcpin:HOST:PORT``: the GCS is a TCP server, the simulator connects to it (``tcp``);
- ``udpout:HOST:PORT``: vehicle i listens on UDP PORT + i (in the scenario's order), the GCS
  sends to each (``udpin``);
- ``tcp:HOST:PORT``: the simulator serves every vehicle on one TCP port, the GCS connects
  (``tcpin``, as ArduPilot SITL's 5760).

PORT 0 where the GCS listens is a free port. HOST 0.0.0.0 binds every interface (e.g. for
MAVProxy on another machine); the other end then uses 127.0.0.1. Signing and framing are the
link's own, the same over every form.
"""

from __future__ import annotations

import socket
from dataclasses import dataclass

from gcs.endpoints import Endpoint, EndpointMode, free_tcp_port, free_udp_port, parse_endpoint
from gcs.errors import UsageError

__all__ = ["DemoLink", "demo_link", "DEFAULT_LINK_HOST"]

DEFAULT_LINK_HOST = "127.0.0.1"
#: the vehicles' form of each form of the GCS's end
_VEHICLE_MODE = {EndpointMode.UDPIN: EndpointMode.UDPOUT, EndpointMode.TCPIN: EndpointMode.TCP,
                 EndpointMode.UDPOUT: EndpointMode.UDPIN, EndpointMode.TCP: EndpointMode.TCPIN}
_ANY = "0.0.0.0"


@dataclass(frozen=True)
class DemoLink:
    """Both ends of the demo's link: the GCS's (``listen`` / ``connect`` of the runner) and the
    vehicles' (``vehicles``, as ``uavcoord sim --out``; ``simulator``: the Simulator's link arguments)."""

    gcs: Endpoint
    vehicles: Endpoint
    listen: str | None
    connect: tuple[str, ...]
    simulator: dict

    def __str__(self) -> str:
        return f"GCS {self.listen or ', '.join(self.connect)}, vehicles {self.vehicles}"


def _resolve(host: str, flag: str) -> str:
    try:
        return socket.gethostbyname(host)
    except OSError:
        raise UsageError(f"{flag}: cannot resolve host {host!r}") from None


def demo_link(text: str | None, gcs_port: int | None, n_vehicles: int) -> DemoLink:
    """``--link`` (or the default, ``udpin:127.0.0.1:`` ``gcs_port`` or a free port) for
    ``n_vehicles`` vehicles; UsageError (one line) if it is not one of the four forms."""
    from gcs.cli_sim import link_kwargs

    flag = "--link"
    if text is None:
        flag = "--gcs-port"
        text = f"udpin:{DEFAULT_LINK_HOST}:{gcs_port or 0}"
    try:
        ep = parse_endpoint(text.strip())
    except ValueError as exc:
        raise UsageError(f"{flag}: {exc}") from None
    host = _resolve(ep.host, flag)
    port = ep.port or (free_tcp_port if ep.mode.is_tcp else free_udp_port)(host)
    gcs = Endpoint(ep.mode, host, port)
    peer = Endpoint(_VEHICLE_MODE[ep.mode], DEFAULT_LINK_HOST if host == _ANY else host, port)
    if ep.mode.listens:  # the vehicles send or connect to the GCS
        bind = "127.0.0.1" if peer.host.startswith("127.") else _ANY
        vehicles, listen, connect = peer, str(gcs), ()
    else:  # the vehicles listen (on the GCS's HOST), the GCS sends or connects to them
        vehicles, listen = Endpoint(peer.mode, host, port), None
        bind = host
        if ep.mode is EndpointMode.UDPOUT:
            if port + n_vehicles - 1 > 65535:
                raise UsageError(f"{flag} {text}: {n_vehicles} vehicles need UDP ports {port}..{port + n_vehicles - 1}")
            connect = tuple(f"udpout:{peer.host}:{port + i}" for i in range(n_vehicles))
        else:
            connect = (str(Endpoint(ep.mode, peer.host, port)),)
    return DemoLink(gcs=gcs, vehicles=vehicles, listen=listen, connect=connect,
                    simulator=link_kwargs(vehicles, bind, n_vehicles))

"""The round-trip time estimate of a link to one vehicle, and the retransmission timeout from it.

RFC 6298 (Paxson et al., "Computing TCP's Retransmission Timer", 2011), Section 2: the first
sample R sets SRTT = R, RTTVAR = R / 2; each later one RTTVAR = 3/4 RTTVAR + 1/4 |SRTT - R|,
SRTT = 7/8 SRTT + 1/8 R; RTO = SRTT + 4 RTTVAR, here at least MIN_RESEND_S (the RFC's 1 s floor
is for the Internet; a MAVLink link's round trip is milliseconds to a few hundred). Samples
come only from messages sent once (Karn's rule, the caller's part). One estimate serves every
mission transfer to a vehicle, as TCP caches a host's RTT across connections (RFC 2140,
"TCP Control Block Interdependence"): a transfer's first messages are then re-sent after the
link's round trip instead of a default.
"""

from __future__ import annotations

__all__ = ["RoundTrip", "MIN_RESEND_S"]

MIN_RESEND_S = 0.02  # the shortest re-send timeout, however fast the link


class RoundTrip:
    """SRTT and RTTVAR of one link (seconds); ``rto(default)`` before the first sample is ``default``."""

    def __init__(self):
        self.srtt: float | None = None
        self.rttvar = 0.0
        self.samples = 0

    def sample(self, rtt: float) -> None:
        rtt = max(float(rtt), 0.0)
        self.samples += 1
        if self.srtt is None:
            self.srtt, self.rttvar = rtt, rtt / 2
        else:
            self.rttvar = 0.75 * self.rttvar + 0.25 * abs(self.srtt - rtt)
            self.srtt = 0.875 * self.srtt + 0.125 * rtt

    def rto(self, default: float) -> float:
        return default if self.srtt is None else max(MIN_RESEND_S, self.srtt + 4 * self.rttvar)

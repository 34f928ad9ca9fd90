"""What a MAVLink link counted: the decoder's drops by reason, and the link's own counts; no I/O.

Each counter has one home here.  :class:`DecodeCounts` is what
:class:`gcs.mavlink_codec.DatagramDecoder` rejected, by reason (malformed, unknown id, foreign,
and the four signing verdicts).  :class:`LinkStats` is the snapshot
:attr:`gcs.links.MavlinkLink.stats` returns: those counts (it extends :class:`DecodeCounts`, so
its fields stay flat -- ``stats.replay_rejected``, and a flat dict in a run's report), what the
link counts itself (:data:`LINK_COUNTS`: datagrams and messages in and out, impostors, handler and
socket errors, unroutable sends), and the claimants :class:`gcs.address_pins.AddressPins` reported.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from gcs.address_pins import Claimant

__all__ = ["DecodeCounts", "LinkStats", "LINK_COUNTS"]


@dataclass(frozen=True)
class DecodeCounts:
    """Packets the decoder dropped, by reason."""

    bad_packets: int = 0  # bad prefix / CRC / length / truncated
    unknown_messages: int = 0  # valid framing, message id not in the dialect
    foreign_messages: int = 0  # from our own system id, or addressed to another system
    unsigned_rejected: int = 0  # signing on, packet unsigned
    bad_signature_rejected: int = 0  # signing on, wrong key or altered bytes
    replay_rejected: int = 0  # signing on, genuine but not later than its stream's last packet
    stale_stream_rejected: int = 0  # signing on, genuine, a new stream over a minute behind our time

    @property
    def rejected(self) -> int:
        """Packets dropped for any of the reasons above."""
        return sum(getattr(self, f.name) for f in fields(DecodeCounts))


@dataclass(frozen=True)
class LinkStats(DecodeCounts):
    """A link's counts: the decoder's drops (inherited), the link's own, and the impostors."""

    datagrams_in: int = 0
    datagrams_out: int = 0
    messages_in: int = 0  # accepted packets
    messages_out: int = 0
    bad_datagrams: int = 0  # datagrams that yielded no accepted packet
    impostor_messages: int = 0  # claiming a system pinned at another source (gcs.address_pins)
    handler_errors: int = 0  # exceptions raised by message handlers (logged, swallowed)
    socket_errors: int = 0
    unroutable: int = 0  # send() to a system with no known address and no connect target
    impostors: tuple[Claimant, ...] = ()  # each source that claimed a system pinned elsewhere, once

    @property
    def dropped(self) -> int:
        """Packets received and not handed over: rejected by the decoder or from an impostor."""
        return self.rejected + self.impostor_messages


#: the counts the link keeps itself (the rest are the decoder's, and the pins' claimants)
LINK_COUNTS: tuple[str, ...] = tuple(f.name for f in fields(LinkStats)
                                     if f.name not in {g.name for g in fields(DecodeCounts)} | {"impostors"})

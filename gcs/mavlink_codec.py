"""pymavlink as a codec for the GCS: signed or plain codecs, and datagrams decoded with every drop counted.

No sockets here (STYLE 8): :func:`new_codec` makes a ``ardupilotmega.MAVLink(None, ...)``
encoder/parser; with a :class:`mavwire.signing.MessageSigning` the encoder signs what it packs
(timestamps from the clock, see that module and the MAVLink 2 signing specification,
https://mavlink.io/en/guide/message_signing.html).  The parsers never get the key: pymavlink's
own signature check records a stream's timestamp before verifying it, so the decoder checks
every frame itself with :meth:`MessageSigning.verify` -- signature first, then the stream's
timestamp, per (link id, system, component), shared by every peer address so that a packet
replayed from another address is rejected too.

:class:`DatagramDecoder` keeps one parser per peer, reset at every datagram (UDP carries whole
packets), so interleaved streams never corrupt each other and a truncated or random datagram
cannot swallow the next one.  A datagram of nothing but whole frames (every vehicle's) skips the
byte-wise parser: it is cut by the frames' lengths and each frame is decoded directly, with
the same checks (CRC, length, message id), by :mod:`gcs.frame_codec` for the messages of
scalar fields (the mission protocol's, most telemetry) and by pymavlink for the rest.
``decode(peer, data)`` returns the accepted messages; malformed, truncated, unknown-id, foreign
(from our own system id, or addressed to another system), unsigned, badly signed, replayed and
stale-stream packets are dropped and counted by reason in :class:`DecodeCounts` (:mod:`gcs.link_stats`).
Nothing a peer sends raises out of it.
"""

from __future__ import annotations

import hashlib
from dataclasses import fields

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.frame_codec import decode_frame
from gcs.link_stats import DecodeCounts
from mavwire.signing import KEY_LEN_BYTES, MessageSigning, Verdict

__all__ = ["MAX_PEERS", "signing_key_from_passphrase", "check_signing_key", "new_codec", "DecodeCounts",
           "DatagramDecoder", "whole_frames"]

MAX_PEERS = 1024  # per-peer parsers kept; the oldest is dropped beyond this


def signing_key_from_passphrase(passphrase: str) -> bytes:
    """32-byte MAVLink 2 signing key = SHA-256 of the passphrase (MAVProxy's ``signing setup``)."""
    return hashlib.sha256(passphrase.encode("utf-8")).digest()


def check_signing_key(key: bytes | None) -> bytes | None:
    """``key`` as bytes (None: no signing); ValueError unless it is 32 bytes."""
    if key is None:
        return None
    key = bytes(key)
    if len(key) != KEY_LEN_BYTES:
        raise ValueError("signing_key: expected 32 bytes (see signing_key_from_passphrase)")
    return key


def new_codec(system_id: int, component_id: int, *, signing: MessageSigning | None = None) -> mavlink.MAVLink:
    """A robust-parsing pymavlink codec; with ``signing`` it signs what it packs (pack with ``signing.pack``).

    The codec itself never checks signatures (it has no key to check them with in a parser).
    """
    mav = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
    mav.robust_parsing = True
    if signing is not None:
        signing.setup_encoder(mav)
    return mav


#: the count each rejecting signing verdict adds to
_VERDICT_COUNT = {Verdict.NO_SIGNATURE: "unsigned_rejected", Verdict.BAD_SIGNATURE: "bad_signature_rejected",
                  Verdict.REPLAY: "replay_rejected", Verdict.STALE_NEW_STREAM: "stale_stream_rejected"}


_V2, _V1, _SIGNED = mavlink.PROTOCOL_MARKER_V2, mavlink.PROTOCOL_MARKER_V1, mavlink.MAVLINK_IFLAG_SIGNED
_V2_FRAME = mavlink.HEADER_LEN_V2 + 2  # header + CRC; + MAVLINK_SIGNATURE_BLOCK_LEN when signed
_V1_FRAME = mavlink.HEADER_LEN_V1 + 2


def whole_frames(data: bytes) -> list[bytearray] | None:
    """``data`` cut into its MAVLink frames by their headers' lengths, or None unless it is
    nothing but whole frames with known incompat flags (then the parser has to look at it)."""
    buf = bytearray(data)
    n = len(buf)
    if n >= 3 and buf[0] == _V2 and not buf[2] & ~_SIGNED and n == buf[1] + _V2_FRAME + (
            mavlink.MAVLINK_SIGNATURE_BLOCK_LEN if buf[2] else 0):
        return [buf]  # one frame, the common datagram
    out, i = [], 0
    while i < n:
        magic = buf[i]
        if magic == _V2 and i + 3 <= n and not buf[i + 2] & ~_SIGNED:
            end = i + buf[i + 1] + _V2_FRAME + (mavlink.MAVLINK_SIGNATURE_BLOCK_LEN if buf[i + 2] else 0)
        elif magic == _V1 and i + 2 <= n:
            end = i + buf[i + 1] + _V1_FRAME
        else:
            return None
        if end > n:
            return None
        out.append(buf[i:end])
        i = end
    return out or None


def _reset(mav: mavlink.MAVLink) -> None:
    """Forget any partial packet: a datagram carries whole packets, leftovers of a bad one must not leak."""
    mav.buf = bytearray()
    mav.buf_index = 0
    mav.expected_length = mavlink.HEADER_LEN_V1 + 2
    mav.have_prefix_error = False


class DatagramDecoder:
    """Datagrams from peers -> accepted messages for ``system_id``, every rejection counted by reason."""

    def __init__(self, system_id: int, component_id: int, *, signing: MessageSigning | None = None,
                 max_peers: int = MAX_PEERS):
        self.system_id, self.component_id = system_id, component_id
        self.signing = signing  # shared by every peer's parser: streams are per (link, system, component)
        self._parsers: dict[object, mavlink.MAVLink] = {}
        self._codec = new_codec(system_id, component_id)  # decodes whole frames (it keeps no stream state)
        self.max_peers = max_peers
        self._counts = {f.name: 0 for f in fields(DecodeCounts)}

    @property
    def counts(self) -> DecodeCounts:
        return DecodeCounts(**self._counts)

    def _parser(self, peer) -> mavlink.MAVLink:
        mav = self._parsers.get(peer)
        if mav is None:
            if len(self._parsers) >= self.max_peers:
                self._parsers.pop(next(iter(self._parsers)))
            mav = new_codec(self.system_id, self.component_id)
            self._parsers[peer] = mav
        return mav

    def _parse(self, mav: mavlink.MAVLink, data: bytes) -> list:
        """What pymavlink decoded from one datagram (a truncated tail counted as a bad packet)."""
        try:
            msgs = mav.parse_buffer(data) or []
        except Exception:  # pymavlink raises on some malformed inputs even in robust mode
            msgs = []
            self._counts["bad_packets"] += 1
        if mav.buf_len() > 0:
            self._counts["bad_packets"] += 1  # truncated tail
        return msgs

    def _genuine(self, m) -> bool:
        """With signing on: ``m`` verified (else counted by verdict)."""
        verdict = self.signing.verify_message(m)
        if verdict is not Verdict.ACCEPTED:
            self._counts[_VERDICT_COUNT[verdict]] += 1
        return verdict is Verdict.ACCEPTED

    def _decode_frames(self, frames: list[bytearray]) -> list:
        """Each whole frame decoded as the parser would (CRC, length, id), a bad one as bad data
        (:func:`gcs.frame_codec.decode_frame` where it can, pymavlink's decode otherwise)."""
        out = []
        for f in frames:
            try:
                m = decode_frame(f)
                out.append(m if m is not None else self._codec.decode(f))
            except mavlink.MAVError as reason:
                out.append(mavlink.MAVLink_bad_data(f, reason.message))
            except Exception:  # as _parse: pymavlink raises on some malformed inputs
                self._counts["bad_packets"] += 1
        return out

    def decode(self, peer, data: bytes) -> list[mavlink.MAVLink_message]:
        """The messages of one datagram from ``peer`` (any hashable) that are for us.

        A datagram of whole frames (what a vehicle sends) is cut by the frames' headers and
        each frame decoded at once; anything else goes through the peer's robust parser.
        """
        c = self._counts
        frames = whole_frames(data)
        if frames is not None:
            msgs = self._decode_frames(frames)
        else:
            mav = self._parser(peer)
            _reset(mav)
            msgs = self._parse(mav, data)
        accepted = []
        for m in msgs:
            if isinstance(m, mavlink.MAVLink_bad_data):
                c["bad_packets"] += 1
            elif isinstance(m, mavlink.MAVLink_unknown):
                c["unknown_messages"] += 1
            elif self.signing is not None and not self._genuine(m):
                continue
            elif m.get_srcSystem() == self.system_id or getattr(m, "target_system", 0) not in (0, self.system_id):
                c["foreign_messages"] += 1
            else:
                accepted.append(m)
        return accepted

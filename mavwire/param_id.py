"""A parameter's name on the wire: the ``param_id`` of PARAM_VALUE, PARAM_SET and PARAM_REQUEST_READ; no I/O.

``param_id`` is a ``char[16]`` field: a name of 16 characters fills it and carries no NUL, a
shorter one is NUL-terminated (https://mavlink.io/en/services/parameter.html, "Parameter
names").  What follows the first NUL is not part of the name -- a sender need not zero it -- so
the name is cut at the first NUL, never merely stripped of trailing NULs.  pymavlink hands the
field over as ``str`` (already cut, in the dialects of this project) or as ``bytes`` (the raw
field, or an older pymavlink): :func:`decode_param_id` takes both.  Both sides use this module:
:mod:`gcs.params` (and through it :mod:`gcs.telemetry`) and :mod:`mavlink_sim.params`.
"""

from __future__ import annotations

__all__ = ["PARAM_ID_LEN", "decode_param_id", "encode_param_id"]

PARAM_ID_LEN = 16  # characters of a param_id on the wire


def decode_param_id(raw: bytes | bytearray | str) -> str:
    """A ``param_id`` field (bytes or str) -> the name: everything before the first NUL (bytes
    outside ASCII become U+FFFD)."""
    if isinstance(raw, (bytes, bytearray)):
        return bytes(raw).split(b"\x00", 1)[0].decode("ascii", "replace")
    return str(raw).split("\x00", 1)[0]


def encode_param_id(name: str) -> bytes:
    """The ``param_id`` bytes of ``name``; ValueError unless it is 1..16 ASCII characters without NUL."""
    raw = name.encode("ascii", "replace")
    if not 0 < len(raw) <= PARAM_ID_LEN or not name.isascii() or "\x00" in name:
        raise ValueError(f"parameter name {name!r}: expected at most {PARAM_ID_LEN} ASCII characters "
                         "(at least one, no NUL)")
    return raw

"""gcs.link_stats: one home for a link's counters; LinkStats stays flat (as the report stores it)."""

from __future__ import annotations

import dataclasses

from gcs.link_stats import LINK_COUNTS, DecodeCounts, LinkStats

DECODER = {"bad_packets", "unknown_messages", "foreign_messages", "unsigned_rejected", "bad_signature_rejected",
           "replay_rejected", "stale_stream_rejected"}
LINK = {"datagrams_in", "datagrams_out", "messages_in", "messages_out", "bad_datagrams", "impostor_messages",
        "handler_errors", "socket_errors", "unroutable"}


def test_each_counter_has_one_home():
    assert {f.name for f in dataclasses.fields(DecodeCounts)} == DECODER
    assert {f.name for f in dataclasses.fields(LinkStats)} == DECODER | LINK | {"impostors"}
    assert set(LINK_COUNTS) == LINK and len(LINK_COUNTS) == len(LINK)


def test_sums_and_flat_dict():
    counts = {name: i + 1 for i, name in enumerate(sorted(DECODER | LINK))}
    st = LinkStats(**counts)
    rejected = sum(v for k, v in counts.items() if k in DECODER)
    assert st.rejected == rejected
    assert st.dropped == rejected + counts["impostor_messages"]
    assert DecodeCounts(**{k: counts[k] for k in DECODER}).rejected == rejected
    assert dataclasses.asdict(st) == {**counts, "impostors": ()}  # flat: the run report's link_stats
    assert LinkStats().dropped == 0

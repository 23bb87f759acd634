#!/usr/bin/env python3
"""Reads a walkgen recording (`walkgen daemon --record FILE.mcap`) with the `mcap` package
from PyPI (`pip install mcap`), as any tool that is not walkgen would: prints the session
metadata, the attachments, the messages per topic with their schema, and checks that the
bytes each reference carries (`raw`, base64 of the 656-byte walkgen::WalkingReference,
docs/messages.md) say what its JSON fields say. The last line is a JSON summary.

Usage: scripts/recording.py FILE.mcap
"""
import base64
import collections
import json
import math
import struct
import sys

from mcap.reader import make_reader

# version, flags, seq, stamp_ns, tick, state_stamp_ns, state_seq, solve_us, com_position_m
REFERENCE_HEAD = struct.Struct("<IIQQQQQd3d")


def same(a, b):
    return (a is None and math.isnan(b)) or a == b


def main(path):
    topics = collections.Counter()
    schemas = {}
    raw_ok = True
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        attachments = sorted(a.name for a in reader.iter_attachments())
        for schema, channel, message in reader.iter_messages():
            topics[channel.topic] += 1
            schemas[channel.topic] = schema.name
            body = json.loads(message.data)
            if channel.topic == "/walkgen/reference":
                raw = base64.b64decode(body["raw"])
                head = REFERENCE_HEAD.unpack_from(raw)
                raw_ok &= len(raw) == 656 and head[4] == body["tick"]
                raw_ok &= all(same(a, b) for a, b in zip(body["com_position_m"], head[8:11]))
    print("metadata:", json.dumps(metadata.get("walkgen", {}), sort_keys=True))
    for topic in sorted(topics):
        print(f"  {topic}: {topics[topic]} messages ({schemas[topic]})")
    print(json.dumps({
        "messages": summary.statistics.message_count,
        "topics": topics,
        "schemas": schemas,
        "attachments": attachments,
        "raw_matches_fields": bool(raw_ok),
    }))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])

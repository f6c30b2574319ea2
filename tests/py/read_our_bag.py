#!/usr/bin/env python3
"""Read an MCAP bag written by geared_rotor_monitor with the independent
`rosbags` library and print what it sees as JSON (tests/bags/bag_write.rs checks it).

Usage: read_our_bag.py <bag path (directory or .mcap file)>

Types are taken only from the bag's own schema texts (no typestore of ours),
so this also checks that the written definitions parse and decode.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore


def plain(value):
    """Message object -> JSON-able value (NaN/Inf as strings)."""
    if hasattr(value, '__dataclass_fields__'):
        return {k: plain(getattr(value, k)) for k in value.__dataclass_fields__ if k != '__msgtype__'}
    if hasattr(value, 'tolist'):
        return plain(value.tolist())
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    return value


def main() -> int:
    path = Path(sys.argv[1])
    # An empty store: every type must come from the bag's schema text.
    store = get_typestore(Stores.EMPTY)
    out = {'topics': {}, 'messages': {}, 'fields': {}}
    with Reader(path) as reader:
        for conn in reader.connections:
            store.register(get_types_from_msg(conn.msgdef.data, conn.msgtype))
            out['topics'][conn.topic] = {
                'type': conn.msgtype,
                'count': conn.msgcount,
                'encoding': conn.msgdef.format.name,
                'qos': [
                    {
                        'reliability': q.reliability.name,
                        'durability': q.durability.name,
                        'history': q.history.name,
                        'depth': q.depth,
                    }
                    for q in conn.ext.offered_qos_profiles
                ],
            }
        # The type hash the bag records (metadata.yaml) and the one rosbags
        # computes from the bag's own definitions (REP 2011).
        for conn in reader.connections:
            out['topics'][conn.topic]['hash_in_bag'] = conn.digest
            out['topics'][conn.topic]['hash_by_rosbags'] = store.hash_rihs01(conn.msgtype)
        for name, fields in store.fielddefs.items():
            out['fields'][name] = [f[0] for f in fields[1]]
        out['start_time_ns'] = reader.start_time
        out['end_time_ns'] = reader.end_time
        for conn, timestamp, raw in reader.messages():
            msg = store.deserialize_cdr(raw, conn.msgtype)
            out['messages'].setdefault(conn.topic, []).append(
                {'log_time_ns': timestamp, 'msg': plain(msg)}
            )
    print(json.dumps(out))
    return 0


if __name__ == '__main__':
    sys.exit(main())

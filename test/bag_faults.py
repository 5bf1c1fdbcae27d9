"""Damaged copies of a flight bag for the unreadable-input tests (issue 4 item 7)."""

from __future__ import annotations

import shutil
from pathlib import Path

from hpcfoul_ros.bag import FlightBagWriter, McapFile, iter_bag_samples

DAMAGES = ('truncate', 'corrupt', 'missing_topic', 'wrong_type', 'unknown_storage', 'missing')

# What the readers must say about each damage (a substring of the one-line error).
EXPECTED_MESSAGE = {
    'truncate': 'truncated MCAP', 'corrupt': 'corrupt',
    'missing_topic': 'required topic(s) missing: n1',
    'wrong_type': 'altitude has type std_msgs/msg/String',
    'unknown_storage': "unknown storage_identifier 'parquet'",
    'missing': 'no such file or directory',
}


def damaged_copy(bag: Path, bad: Path, damage: str) -> Path:
    """Write ``bag`` damaged as ``damage`` (one of :data:`DAMAGES`) to ``bad``."""
    if damage == 'missing':
        return bad
    if damage in ('missing_topic', 'wrong_type'):
        with FlightBagWriter(bad) as w:
            for topic, t, v in iter_bag_samples(bag):
                if damage == 'missing_topic' and topic == 'n1':
                    continue
                if damage == 'wrong_type' and topic == 'altitude':
                    w.write_sample(topic, t, str(v), 'std_msgs/msg/String')
                else:
                    w.write_sample(topic, t, v)
        return bad
    shutil.copytree(bag, bad)
    mcap = next(bad.glob('*.mcap'))
    data = bytearray(mcap.read_bytes())
    if damage == 'truncate':
        mcap.write_bytes(bytes(data[:len(data) // 2]))
    elif damage == 'corrupt':
        # In the last chunk: after touchdowns a replaying node would have checkpointed.
        segments = McapFile(mcap).segments
        assert len(segments) >= 2
        at = segments[-1].offset + segments[-1].length // 2
        data[at:at + 256] = bytes((i * 97 + 13) % 256 for i in range(256))
        mcap.write_bytes(bytes(data))
    elif damage == 'unknown_storage':
        meta = bad / 'metadata.yaml'
        meta.write_text(meta.read_text().replace('storage_identifier: mcap',
                                                 'storage_identifier: parquet'))
    else:
        raise ValueError(f'damage: {damage!r} is not one of {", ".join(DAMAGES)}')
    return bad

"""A bag written message by message by rosbags' own Writer: the reference the block writer
(:mod:`hpcfoul_ros.bag.writer`) must equal byte for byte (test_bag_io) and is timed
against (bench/bench_writer.py)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any


def rosbags_message_by_message(path: Path, messages: Iterable[tuple[str, int, Any]],
                               names: Mapping[str, str], compress: bool) -> Path:
    """Write ``(logical topic, log time [ns], value)`` messages to the rosbag2 directory
    ``path`` with rosbags' Writer and MCAP storage, one ``write`` per message, topic
    ``names[logical]``, the Jazzy definitions and QoS of :mod:`hpcfoul_ros.bag` and its
    CDR encoders; ``compress``: zstd storage compression."""
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer

    from hpcfoul_ros.bag import TOPIC_TYPES, jazzy_msgdef, qos_profile
    from hpcfoul_ros.bag.cdr import ENCODERS

    w = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    if compress:
        w.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    w.open()
    conns = {}
    for logical, t, value in messages:
        typ = TOPIC_TYPES[logical]
        if logical not in conns:
            msgdef, rihs = jazzy_msgdef(typ)
            conns[logical] = w.add_connection(names[logical], typ, msgdef=msgdef, rihs01=rihs,
                                              offered_qos_profiles=[qos_profile()])
        w.write(conns[logical], t, ENCODERS[typ](value))
    w.close()
    return path

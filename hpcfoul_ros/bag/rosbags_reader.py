"""The generic read path: storages this package does not parse, through rosbags.

``sqlite3`` bags and bags with file-level compression are read with rosbags'
rosbag2 :class:`~rosbags.rosbag2.Reader`; payloads are decoded by :mod:`.cdr`.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator, Mapping
from typing import Any

from ..core.errors import BagError
from .cdr import decode_payload
from .layout import BagFiles
from .topics import check_topics

__all__ = ['open_rosbags', 'rosbags_raw_messages', 'rosbags_samples', 'rosbags_topic_types']


def open_rosbags(bag: BagFiles) -> Any:
    """An opened rosbags rosbag2 reader of ``bag``; :class:`BagError` if it cannot open."""
    from rosbags.rosbag2 import Reader

    try:
        reader = Reader(bag.root)
        reader.open()
    except Exception as err:  # noqa: BLE001 - rosbags raises several error types
        raise BagError(f'bag {bag.root}: cannot open ({err})') from err
    return reader


def rosbags_topic_types(bag: BagFiles) -> dict[str, str]:
    """Topic -> message type of a bag read through rosbags."""
    reader = open_rosbags(bag)
    try:
        return {c.topic: c.msgtype for c in reader.connections}
    finally:
        reader.close()


def rosbags_samples(bag: BagFiles, topic_map: Mapping[str, str],
                    ) -> Iterator[tuple[str, int, object]]:
    """``(logical_topic, log_time_ns, value)`` samples of ``bag`` through rosbags.

    Topics are checked by this call; read errors are raised when reached.
    """
    reader = open_rosbags(bag)
    found = {c.topic: (c.msgtype, getattr(c.ext, 'serialization_format', 'cdr'))
             for c in reader.connections}
    try:
        wanted = check_topics(bag.root, found, topic_map)
    except BagError:
        reader.close()
        raise
    conns = [c for c in reader.connections if c.topic in wanted]

    def gen() -> Iterator[tuple[str, int, object]]:
        try:
            for conn, t, raw in reader.messages(connections=conns):
                logical, kind = wanted[conn.topic]
                try:
                    value = decode_payload(kind, raw, 0, len(raw))
                except (ValueError, struct.error) as err:
                    raise BagError(f'bag {bag.root}: corrupt message on {conn.topic} at log '
                                   f'time {t} ns ({err})') from err
                yield logical, t, value
        except BagError:
            raise
        except Exception as err:  # noqa: BLE001
            raise BagError(f'bag {bag.root}: cannot read ({err})') from err
        finally:
            reader.close()

    return gen()


def rosbags_raw_messages(bag: BagFiles, wanted: set[str] | None,
                         ) -> Iterator[tuple[str, str, int, bytes]]:
    """``(topic, msgtype, log_time_ns, cdr_bytes)`` of ``bag`` through rosbags."""
    reader = open_rosbags(bag)

    def gen() -> Iterator[tuple[str, str, int, bytes]]:
        try:
            conns = [c for c in reader.connections
                     if wanted is None or c.topic.lstrip('/') in wanted]
            for conn, t, raw in reader.messages(connections=conns):
                yield conn.topic, conn.msgtype, t, bytes(raw)
        finally:
            reader.close()
    return gen()

"""Raw messages of any bag, for players: topic types and ``(topic, type, t, cdr)``."""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence

from ..core.errors import BagError, BagOSError
from .layout import resolve_bag
from .mcap_reader import McapFile
from .reader import mcap_structures
from .rosbags_reader import rosbags_raw_messages, rosbags_topic_types

__all__ = ['bag_topic_types', 'iter_raw_messages']


def bag_topic_types(path: str | os.PathLike[str]) -> dict[str, str]:
    """Topic -> message type of every topic in a bag (structure checked)."""
    bag = resolve_bag(path)
    if not bag.fast:
        return rosbags_topic_types(bag)
    _structures, found = mcap_structures(bag)
    return {topic: msgtype for topic, (msgtype, _enc) in found.items()}


def iter_raw_messages(path: str | os.PathLike[str], topics: Sequence[str] | None = None,
                      ) -> Iterator[tuple[str, str, int, bytes]]:
    """``(topic, msgtype, log_time_ns, cdr_bytes)`` of a bag in log-time order.

    The MCAP structure is checked first (truncated/corrupt files raise
    :class:`BagError`); decoding is left to the subscriber.
    """
    bag = resolve_bag(path)
    wanted = None if topics is None else {t.lstrip('/') for t in topics}
    if not bag.fast:
        return rosbags_raw_messages(bag, wanted)
    for f in bag.files:
        McapFile(f)  # structure check before anything is published
    from mcap.reader import make_reader

    def gen() -> Iterator[tuple[str, str, int, bytes]]:
        for f in bag.files:
            try:
                fh = f.open('rb')
            except OSError as err:
                raise BagOSError.wrap(f'bag {f}: cannot read ({err.strerror or err})',
                                      err) from err
            with fh:
                reader = make_reader(fh)
                try:
                    for schema, channel, message in reader.iter_messages(log_time_order=True):
                        if wanted is not None and channel.topic.lstrip('/') not in wanted:
                            continue
                        yield (channel.topic, schema.name if schema else '', message.log_time,
                               message.data)
                except BagError:
                    raise
                except Exception as err:  # noqa: BLE001 - mcap raises several types
                    raise BagError(f'bag {f}: cannot read ({err})') from err
    return gen()

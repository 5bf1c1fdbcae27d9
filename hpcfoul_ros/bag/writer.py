"""rosbag2 writers: flight-sample bags, single-file MCAP, Jazzy definitions and QoS.

Writing uses rosbags' :class:`~rosbags.rosbag2.Writer`: rosbag2 version 9, MCAP
storage, profile ``ros2``, ``ros2msg`` schemas with the Jazzy definitions, ``cdr``
messages, chunk and message indexes, QoS in both ``metadata.yaml`` and the MCAP
channel metadata.

Messages go to the MCAP file a block at a time: rosbags' MCAP storage writer with its
message write and chunk close done on numpy arrays (:class:`_BlockMcap`), the same
records, chunk boundaries (a chunk closes once it passes 1 MiB) and indexes byte for
byte as rosbags writes message by message (issue 21 item 6), in 1/4 to 1/8 of its CPU
time (``bench/bench_writer.py``, docs/performance.md). Every write of this module goes
through it, one message or a whole flight.
"""

from __future__ import annotations

import itertools
import os
import shutil
import tempfile
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..core.errors import BagError, BagOSError
from .cdr import byte_windows, encode_column
from .topics import DEFAULT_TOPIC_MAP, TOPIC_TYPES, norm_topic

__all__ = ['BagWriter', 'FlightBagWriter', 'jazzy_msgdef', 'qos_profile', 'single_mcap']

_TYPESTORE: Any = None


def _typestore() -> Any:
    global _TYPESTORE
    if _TYPESTORE is None:
        from rosbags.typesys import Stores, get_typestore
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


def jazzy_msgdef(msgtype: str) -> tuple[str, str]:
    """Jazzy ``ros2msg`` definition text and RIHS01 type hash of a message type."""
    ts = _typestore()
    if msgtype not in ts.types:
        raise BagError(f'message type {msgtype!r} is not a ROS 2 Jazzy type known to '
                           'rosbags')
    msgdef, _ = ts.generate_msgdef(msgtype, ros_version=2)
    return msgdef, ts.hash_rihs01(msgtype)


def qos_profile(*, transient_local: bool = False, depth: int = 10) -> Any:
    """Reliable keep-last QoS (rosbags :class:`Qos`), as the node offers and subscribes.

    Deadline, lifespan and lease are "infinite" as rosbag2 records them.
    """
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )
    inf = QosTime(9223372036, 854775807)
    return Qos(QosHistory.KEEP_LAST, depth, QosReliability.RELIABLE,
               QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
               inf, inf, QosLiveliness.AUTOMATIC, inf, False)


_BLOCK_STORAGE: Any = None
#: Message record header: opcode 0x05, record length, channel id, sequence, log and
#: publish time (MCAP spec, Message record), packed little-endian.
_MSG_HEADER = np.dtype([('op', 'u1'), ('length', '<u8'), ('channel', '<u2'), ('seq', '<u4'),
                        ('log_time', '<u8'), ('publish_time', '<u8')])
_CHUNK_LIMIT = 2**20  # rosbags closes a chunk after the message that passes 1 MiB
_INDEX_ENTRY = np.dtype([('log_time', '<u8'), ('offset', '<u8')])


def _records(stamp: np.ndarray, data: np.ndarray, start: np.ndarray, size: np.ndarray,
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """MCAP Message records of every message k, one after the other, and each one's byte
    offset in them and size: the header (channel id 0, set by
    :meth:`_BlockMcap.write_block`) then the payload ``data[start[k]:start[k] + size[k]]``.
    Built per payload size as numpy records (header and payload of one size are one record
    type), so no per-byte index is made."""
    hsize = _MSG_HEADER.itemsize
    rec = size.astype(np.int64) + hsize
    at = np.zeros(rec.size, dtype=np.int64)
    np.cumsum(rec[:-1], out=at[1:])
    out = np.empty(int(rec.sum()), dtype=np.uint8)
    for width in np.unique(size).tolist():
        pick = np.flatnonzero(size == width)
        one = np.dtype([('h', _MSG_HEADER), ('p', f'V{width}')] if width else
                       [('h', _MSG_HEADER)])
        r = np.zeros(pick.size, dtype=one)
        r['h']['op'] = 0x05
        r['h']['length'] = width + hsize - 9
        r['h']['log_time'] = stamp[pick]
        r['h']['publish_time'] = stamp[pick]
        if width:
            r['p'] = byte_windows(data, width)[start[pick]]
        byte_windows(out, width + hsize)[at[pick]] = r.view(f'V{width + hsize}')
    return out, at, rec


def _block_storage() -> Any:
    """rosbags' MCAP storage writer with block writes (module notes); made on first use."""
    global _BLOCK_STORAGE
    if _BLOCK_STORAGE is not None:
        return _BLOCK_STORAGE
    from io import BytesIO

    from rosbags.rosbag2.storage_mcap import (
        McapWriter,
        write_record,
        write_string,
        write_uint16,
        write_uint32,
        write_uint64,
    )

    class _BlockMcap(McapWriter):  # type: ignore[misc]
        """Per-channel message indexes held as numpy arrays; same bytes as the parent."""

        def write(self, connection: Any, timestamp: int, data: bytes | memoryview) -> None:
            buf = np.frombuffer(bytes(data), dtype=np.uint8)
            out, at, rec = _records(np.array([timestamp]), buf, np.zeros(1, np.int64),
                                    np.array([buf.size]))
            self.write_block(np.array([connection.id]), np.array([timestamp]), out, at, rec)

        def write_block(self, channel: np.ndarray, stamp: np.ndarray, out: np.ndarray,
                        at: np.ndarray, rec: np.ndarray) -> None:
            """Message k: channel ``channel[k]``, time ``stamp[k]``, its :func:`_records`
            record ``out[at[k]:at[k] + rec[k]]``, the records one after the other."""
            n = int(stamp.size)
            lo = int(at[0])
            out[at + 9] = channel & 0xFF  # the header's little-endian uint16 channel id
            out[at + 10] = channel >> 8
            end = at + rec - lo
            i = 0
            while i < n:
                base = int(end[i - 1]) if i else 0
                room = _CHUNK_LIMIT - self.chunk.bio.tell()
                # the first message whose record ends beyond the limit closes the chunk
                j = min(n, int(np.searchsorted(end, base + room, side='right')) + 1)
                self._append(channel[i:j], stamp[i:j], out[lo + base:lo + int(end[j - 1])],
                             at[i:j] - (lo + base))
                if self.chunk.bio.tell() > _CHUNK_LIMIT:
                    self.close_chunk()
                i = j

        def _append(self, channel: np.ndarray, stamp: np.ndarray, out: np.ndarray,
                    at: np.ndarray) -> None:
            """Records ``out`` (message k's at byte ``at[k]``) into the open chunk."""
            offset = self.chunk.bio.tell() + at
            self.chunk.bio.write(out)
            lo, hi = int(stamp.min()), int(stamp.max())
            self.message_start_time = min(lo, self.message_start_time)
            self.message_end_time = max(hi, self.message_end_time)
            self.chunk.message_start_time = min(lo, self.chunk.message_start_time)
            self.chunk.message_end_time = max(hi, self.chunk.message_end_time)
            ids, first = np.unique(channel, return_index=True)
            for cid in ids[np.argsort(first)].tolist():  # index order: first message
                pick = channel == cid
                entries = np.empty(int(pick.sum()), dtype=_INDEX_ENTRY)
                entries['log_time'] = stamp[pick]
                entries['offset'] = offset[pick]
                self.chunk.msgs[cid].append(entries)
                self.channel_stats[cid] += entries.size

        def close_chunk(self) -> None:
            chunk = self.chunk
            body = chunk.bio.getvalue()
            compressed = self.compressor(body)
            rec = BytesIO()
            write_uint64(rec, chunk.message_start_time)
            write_uint64(rec, chunk.message_end_time)
            write_uint64(rec, len(body))
            write_uint32(rec, 0)  # no CRC, as rosbags
            write_string(rec, self.compression)
            write_uint64(rec, len(compressed))
            rec.write(compressed)
            chunk_start = self.bio.tell()
            write_record(self.bio, 0x06, rec)
            chunk_end = self.bio.tell()
            offsets = []
            for cid, parts in chunk.msgs.items():
                entries = np.concatenate(parts)
                offsets.append((cid, self.bio.tell()))
                rec = BytesIO()
                write_uint16(rec, cid)
                write_uint32(rec, entries.nbytes)
                rec.write(entries.tobytes())
                write_record(self.bio, 0x07, rec)
            rec = BytesIO()
            write_uint64(rec, chunk.message_start_time)
            write_uint64(rec, chunk.message_end_time)
            write_uint64(rec, chunk_start)
            write_uint64(rec, chunk_end - chunk_start)
            write_uint32(rec, len(offsets) * 10)
            for cid, offset in offsets:
                write_uint16(rec, cid)
                write_uint64(rec, offset)
            write_uint64(rec, self.bio.tell() - chunk_end)
            write_string(rec, self.compression)
            write_uint64(rec, len(compressed))
            write_uint64(rec, len(body))
            self.chunks.append(rec)
            self.chunk = type(chunk)(2**63 - 1, 0, BytesIO(), type(chunk.msgs)(list))

    _BLOCK_STORAGE = _BlockMcap
    return _BLOCK_STORAGE


class BagWriter:
    """rosbags :class:`Writer` (v9, MCAP) with connections added on first use.

    Parameters
    ----------
    path : path-like
        The rosbag2 directory to create (must not exist).
    compress : bool
        zstd-compress the MCAP chunks (storage-level compression).

    Raises
    ------
    BagError
        ``path`` exists already.
    BagOSError
        The directory or storage file cannot be created.
    """

    def __init__(self, path: str | os.PathLike[str], *, compress: bool = False) -> None:
        from rosbags.rosbag2 import (
            CompressionFormat,
            CompressionMode,
            StoragePlugin,
            Writer,
            WriterError,
        )

        self.path = Path(path)
        if self.path.exists():
            raise BagError(f'bag output {self.path}: exists already; not overwriting')
        try:
            self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
            self._writer.STORAGE_PLUGINS = {**Writer.STORAGE_PLUGINS,
                                            StoragePlugin.MCAP: _block_storage()}
            if compress:  # zstd-compressed MCAP chunks (storage-level compression)
                self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
            self._writer.open()
        except OSError as err:
            raise BagOSError.wrap(f'bag output {self.path}: cannot create '
                                  f'({err.strerror or err})', err) from err
        except WriterError as err:
            cause = err.__cause__ or err.__context__
            if isinstance(cause, OSError):
                raise BagOSError.wrap(f'bag output {self.path}: cannot create ({err})',
                                      cause) from err
            raise BagError(f'bag output {self.path}: cannot create ({err})') from err
        self._connections: dict[str, Any] = {}
        self._types: dict[str, str] = {}
        self.closed = False

    def connection(self, topic: str, msgtype: str, *, transient_local: bool = False) -> Any:
        """The rosbags connection of ``topic`` (added with its Jazzy definition on first use)."""
        conn = self._connections.get(topic)
        if conn is not None:
            if self._types[topic] != msgtype:
                raise BagError(f'bag output {self.path}: topic {topic} already has type '
                                   f'{self._types[topic]}, not {msgtype}')
            return conn
        msgdef, rihs = jazzy_msgdef(msgtype)
        conn = self._writer.add_connection(
            topic, msgtype, msgdef=msgdef, rihs01=rihs, serialization_format='cdr',
            offered_qos_profiles=[qos_profile(transient_local=transient_local)])
        self._connections[topic] = conn
        self._types[topic] = msgtype
        return conn

    def write_raw(self, topic: str, msgtype: str, stamp_ns: int, data: bytes, *,
                  transient_local: bool = False) -> None:
        """Write one message's CDR bytes at log time ``stamp_ns`` [ns]."""
        if self.closed:
            raise BagError(f'bag output {self.path}: already closed')
        conn = self.connection(topic, msgtype, transient_local=transient_local)
        self._writer.write(conn, int(stamp_ns), data)

    def set_custom_data(self, key: str, value: str) -> None:
        """Store a string pair in ``metadata.yaml`` ``custom_data`` (rosbag2 v9)."""
        if not isinstance(key, str) or not isinstance(value, str):
            raise BagError(f'bag output {self.path}: custom_data {key!r}: expected strings')
        self._writer.set_custom_data(key, value)

    def close(self) -> None:
        """Write the summary and ``metadata.yaml`` (idempotent)."""
        if not self.closed:
            self.closed = True
            self._writer.close()

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class FlightBagWriter(BagWriter):
    """Writes flight-data samples (the std_msgs types of :data:`TOPIC_TYPES`)."""

    #: Samples :meth:`write_samples` takes from its iterable per block.
    BLOCK = 65536

    def write_sample(self, topic: str, stamp_ns: int, value: object,
                     msgtype: str | None = None) -> None:
        """Write one sample of a logical topic under the bag topic ``topic``."""
        msgtype = msgtype or TOPIC_TYPES[norm_topic(topic)]
        self.write_columns([(topic, msgtype)], np.zeros(1, np.int64),
                           np.array([stamp_ns], dtype=np.int64), [[value]])

    def write_columns(self, topics: list[tuple[str, str]], which: np.ndarray,
                      stamp_ns: np.ndarray, values: list[Any]) -> int:
        """Write messages in the order given; return how many.

        Message k is the next value of ``values[which[k]]`` (a column of bag topic and
        type ``topics[which[k]]``) at log time ``stamp_ns[k]`` [ns]. A topic's
        connection is added where its first message comes, as message-by-message writing
        does.
        """
        if self.closed:
            raise BagError(f'bag output {self.path}: already closed')
        n = int(stamp_ns.size)
        if n == 0:
            return 0
        which = np.asarray(which, dtype=np.int64)
        stamp = np.asarray(stamp_ns, dtype=np.int64)
        counts = np.bincount(which, minlength=len(topics))
        row = np.empty(n, dtype=np.int64)  # each message's row in its column
        order = np.argsort(which, kind='stable')
        row[order] = np.arange(n) - np.repeat(np.cumsum(counts) - counts, counts)
        parts, base = [], 0
        start = np.empty(n, dtype=np.int64)
        size = np.empty(n, dtype=np.int64)
        for w, (_topic, msgtype) in enumerate(topics):
            if not counts[w]:
                continue
            data, col_start, col_size = encode_column(msgtype, values[w])
            if col_size.size != counts[w]:
                raise BagError(f'bag output {self.path}: {counts[w]} messages of {_topic} '
                               f'but {col_size.size} values')
            pick = which == w
            start[pick] = base + col_start[row[pick]]
            size[pick] = col_size[row[pick]]
            parts.append(data)
            base += data.size
        out, at, rec = _records(stamp, np.concatenate(parts), start, size)
        ids, first = np.unique(which, return_index=True)
        cuts = sorted(zip(first.tolist(), ids.tolist()))
        conn_id = np.zeros(len(topics), dtype=np.int64)
        storage = self._writer.storage
        for k, (a, w) in enumerate(cuts):
            topic, msgtype = topics[w]
            conn_id[w] = self.connection(topic, msgtype).id
            b = cuts[k + 1][0] if k + 1 < len(cuts) else n
            storage.write_block(conn_id[which[a:b]], stamp[a:b], out, at[a:b], rec[a:b])
        for w in ids.tolist():
            self._writer.counts[int(conn_id[w])] += int(counts[w])
        self._writer.min_timestamp = min(int(stamp.min()), self._writer.min_timestamp)
        self._writer.max_timestamp = max(int(stamp.max()), self._writer.max_timestamp)
        return n

    def write_samples(self, samples: Iterable[tuple[str, int, object]],
                      topic_names: Mapping[str, str] | None = None) -> int:
        """Write ``(logical_topic, stamp_ns, value)`` samples; return how many."""
        names = dict(DEFAULT_TOPIC_MAP if topic_names is None else topic_names)
        logicals = list(names)
        slot = {t: i for i, t in enumerate(logicals)}
        topics = [(names[t], TOPIC_TYPES[t]) for t in logicals]
        it = iter(samples)
        n = 0
        while True:
            block = list(itertools.islice(it, self.BLOCK))
            if not block:
                return n
            which = np.fromiter((slot[s[0]] for s in block), dtype=np.int64, count=len(block))
            stamp = np.fromiter((s[1] for s in block), dtype=np.int64, count=len(block))
            values: list[list[object]] = [[] for _ in logicals]
            for s in block:
                values[slot[s[0]]].append(s[2])
            n += self.write_columns(topics, which, stamp, values)

    def write_streams(self, streams: Any, topic_names: Mapping[str, str] | None = None,
                      ) -> int:
        """Write a :class:`~hpcfoul_ros.core.data.flight_synthesis.FlightStreams` whole, in
        its :meth:`~hpcfoul_ros.core.data.flight_synthesis.FlightStreams.merge_order`
        (the order of its ``messages()``); return how many messages."""
        names = dict(DEFAULT_TOPIC_MAP if topic_names is None else topic_names)
        logicals, which, row = streams.merge_order()
        topics = [(names[t], TOPIC_TYPES[t]) for t in logicals]
        cols = [streams.topics[t] for t in logicals]
        n = 0
        for a in range(0, which.size, self.BLOCK):  # blocks bound the memory
            w, r = which[a:a + self.BLOCK], row[a:a + self.BLOCK]
            lo = np.full(len(cols), np.iinfo(np.int64).max)
            hi = np.zeros(len(cols), dtype=np.int64)
            np.minimum.at(lo, w, r)
            np.maximum.at(hi, w, r + 1)  # a topic's rows in a block are one range
            stamp = np.empty(w.size, dtype=np.int64)
            values = []
            for k, col in enumerate(cols):
                pick = w == k
                stamp[pick] = col.stamp_ns[r[pick]]
                values.append(col.value[lo[k]:hi[k]] if hi[k] else [])
            n += self.write_columns(topics, w, stamp, values)
        return n


def single_mcap(write: Any, out: Path) -> None:
    """Run ``write(bag_dir)`` into a temporary rosbag2 directory, keep only its ``.mcap``.

    The MCAP file carries the rosbag2 metadata record, so it stands alone.
    """
    if out.exists():
        raise BagError(f'bag output {out}: exists already; not overwriting')
    tmp = Path(tempfile.mkdtemp(prefix='.hpcfoul-bag-', dir=out.parent))
    try:
        bag_dir = tmp / out.stem
        write(bag_dir)
        shutil.move(str(bag_dir / f'{bag_dir.name}.mcap'), str(out))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

"""MCAP chunks decoded into numpy columns per topic: the columnar replay's reader.

:func:`iter_bag_columns` yields the samples of a flight bag as
:class:`~hpcfoul_ros.core.streaming.columnar.SampleColumns` (log times, topic codes,
numbers, strings), one MCAP chunk at a time, in the log-time order of
:func:`~hpcfoul_ros.bag.reader.iter_bag_samples` (equal log times keep their file order)
and with its errors, but without a Python step per message:

* record offsets come from the chunk's MCAP MessageIndex records and are *verified*
  against the chunk itself: every offset holds a message record, consecutive records
  tile the chunk exactly, and whatever lies between them is schema/channel records
  only -- which is the framing check of :func:`~hpcfoul_ros.bag.mcap_reader.count_records`,
  done on arrays;
* the fixed little-endian CDR layouts are read as arrays: std_msgs ``Float64`` (4-byte
  encapsulation header + float64), ``Float32`` (header + float32) and ``String``
  (header + uint32 length + bytes + NUL), the strings deduplicated before they are
  decoded (a chunk holds a handful of distinct phase names);
* anything else -- no message index, an index that does not tile, a big-endian or short
  payload, a string longer than 48 bytes, undecodable UTF-8 -- sends that one chunk
  through the per-message decoder (:func:`~hpcfoul_ros.bag.reader.segment_items`), so
  numbers and error messages are those of the sample reader.

Only one chunk (and its index) is in memory at a time. sqlite3 and file-compressed bags
come from rosbags' reader, batched into columns.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from ..core.errors import BagError, BagOSError
from ..core.streaming.columnar import TOPIC_CODES, SampleColumns
from .cdr import KIND_FLOAT32, KIND_FLOAT64, KIND_STRING, byte_windows
from .layout import resolve_bag
from .mcap_reader import RECORD_HEADER, McapFile, Segment, count_records, read_segment
from .reader import FlightBag, check_totals, mcap_structures, segment_items
from .rosbags_reader import rosbags_samples
from .topics import DEFAULT_TOPIC_MAP, check_topics

__all__ = ['check_bag_columns', 'flight_bag_columns', 'iter_bag_columns', 'segment_columns']

_OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_MESSAGE_INDEX = 0x03, 0x04, 0x05, 0x07
_MIN_MESSAGE = 22            # channel id, sequence, log time, publish time [bytes]
_STRING_WINDOW = 48          # longest string decoded on the array path [bytes]
_BATCH = 65536               # samples per column batch on the rosbags path


def _open(path: Path) -> BinaryIO:
    try:
        return path.open('rb')
    except OSError as err:
        raise BagOSError.wrap(f'bag {path}: cannot read ({err.strerror or err})', err) from err


def _pread(fh: BinaryIO, pos: int, size: int) -> bytes:
    try:
        fh.seek(pos)
        return fh.read(size)
    except OSError as err:
        raise BagOSError.wrap(f'bag {fh.name}: cannot read ({err.strerror or err})',
                              err) from err


def _index_offsets(fh: BinaryIO, seg: Segment) -> np.ndarray | None:
    """Message offsets listed by the MessageIndex records after a chunk (None: none)."""
    pos = seg.offset + seg.length
    parts = []
    while True:
        head = _pread(fh, pos, 9)
        if len(head) < 9:
            break
        op, length = RECORD_HEADER.unpack(head)
        if op != _OP_MESSAGE_INDEX or length < 6 or length > 1 << 32:
            break
        body = _pread(fh, pos + 9, length)
        if len(body) != length:
            return None
        n = struct.unpack_from('<I', body, 2)[0]
        if n % 16 or 6 + n > length:
            return None
        parts.append(np.frombuffer(body, dtype='<u8', count=n // 8, offset=6)[1::2])
        pos += 9 + length
    if not parts:
        return None
    # one sorted run per channel: a stable sort merges the runs; an offset listed twice
    # is one record
    offsets = np.sort(np.concatenate(parts), kind='stable')
    if offsets.size and int(offsets[-1]) >= seg.uncompressed_size:
        return None
    if offsets.size > 1:
        fresh = offsets[1:] != offsets[:-1]
        if not fresh.all():
            offsets = offsets[np.concatenate(([True], fresh))]
    return offsets


def _definitions_only(buf: bytes, pos: int, end: int) -> bool:
    """True if ``buf[pos:end]`` is exactly a run of schema/channel records."""
    while pos < end:
        if pos + 9 > end:
            return False
        op, length = RECORD_HEADER.unpack_from(buf, pos)
        if op != _OP_SCHEMA and op != _OP_CHANNEL:
            return False
        pos += 9 + length
    return pos == end


_ROW = 44        # record bytes read per message: header, ids, times, CDR header, value


def _rows(b: np.ndarray, at: np.ndarray, width: int) -> np.ndarray:
    """The ``width`` bytes from each byte offset ``at`` (``0 <= at < b.size``) of ``b``,
    zeros past its end: (len(at), width).

    One row copy per offset from the overlapping byte windows
    (:func:`~hpcfoul_ros.bag.cdr.byte_windows`, no per-byte index); only the last ``width``
    bytes are copied into a zero-padded tail, not the whole chunk.
    """
    lo = b.size - width + 1  # a window from here on runs off the end
    over = np.flatnonzero(at >= lo)
    if over.size == 0 and lo > 0:
        rows = byte_windows(b, width)[at]
    else:
        lo = max(lo, 0)
        tail = np.zeros(b.size - lo + width, dtype=np.uint8)
        tail[:b.size - lo] = b[lo:]
        if lo == 0:
            rows = byte_windows(tail, width)[at]
        else:
            rows = byte_windows(b, width)[np.minimum(at, lo - 1)]
            rows[over] = byte_windows(tail, width)[at[over] - lo]
    return rows.view(np.uint8).reshape(at.size, width)


#: A message record's fields at their byte offsets (after the 9-byte record header:
#: channel id, sequence, log time, publish time; then the CDR payload: encapsulation,
#: options, and the Float64/Float32 value or the String length).
_RECORD = np.dtype({
    'names': ['op', 'length', 'channel', 'log_time', 'enc0', 'enc1', 'f64', 'f32', 'u32'],
    'formats': ['u1', '<u8', '<u2', '<u8', 'u1', 'u1', '<f8', '<f4', '<u4'],
    'offsets': [0, 1, 9, 15, 31, 32, 35, 35, 35],
    'itemsize': _ROW})
_HEAD = np.dtype({'names': ['op', 'length'], 'formats': ['u1', '<u8'], 'offsets': [0, 1],
                  'itemsize': 9})


def _records(rows: np.ndarray, dtype: np.dtype = _RECORD) -> np.ndarray:
    """The rows viewed as records (fields are strided views, nothing copied)."""
    return rows.view(dtype).ravel()


def _verified(buf: bytes, b: np.ndarray, offsets: np.ndarray | None, width: int = _ROW,
              ) -> tuple[np.ndarray, np.ndarray] | None:
    """(offsets, their ``width``-byte record rows) if the offsets are all the message
    records of ``buf`` and tile it exactly (schema/channel records allowed between
    them), else None. ``b``: the bytes as an array."""
    n = len(buf)
    if offsets is None:
        return None
    if offsets.size == 0:
        return (offsets, np.zeros((0, width), dtype=np.uint8)) \
            if _definitions_only(buf, 0, n) else None
    if offsets[0] < 0 or offsets[-1] + 9 + _MIN_MESSAGE > n:
        return None
    rows = _rows(b, offsets, width)
    head = _records(rows[:, :9].copy() if width != 9 else rows, _HEAD)
    if not (head['op'] == _OP_MESSAGE).all():
        return None
    length = head['length']
    if (length < _MIN_MESSAGE).any() or (length > n).any():
        return None
    nxt = offsets + 9 + length.astype(np.int64)
    if nxt[-1] > n:
        return None
    gaps = np.flatnonzero(nxt[:-1] != offsets[1:])
    for i in gaps.tolist():
        if nxt[i] > offsets[i + 1] or not _definitions_only(buf, int(nxt[i]),
                                                             int(offsets[i + 1])):
            return None
    if not _definitions_only(buf, 0, int(offsets[0])) or \
            not _definitions_only(buf, int(nxt[-1]), n):
        return None
    return offsets, rows


def _from_items(items: list[tuple[int, str, object]]) -> SampleColumns:
    return SampleColumns.from_samples([(topic, t, v) for t, topic, v in items], unsigned=True)


def segment_columns(seg: Segment, buf: bytes, offsets: np.ndarray | None,
                    wanted: Mapping[int, tuple[str, int]]) -> tuple[SampleColumns, int]:
    """Decode one segment's wanted messages into columns, in file order.

    Parameters
    ----------
    seg : Segment
        The segment (for messages).
    buf : bytes
        Its decompressed records.
    offsets : numpy.ndarray or None
        Message offsets from its MessageIndex (verified here; None: not indexed).
    wanted : mapping
        channel id -> (logical topic, CDR kind).

    Returns
    -------
    tuple
        The columns (file order) and the number of message records in the segment.

    Raises
    ------
    BagError
        A corrupt record or payload (as :func:`~hpcfoul_ros.bag.reader.segment_items`).
    """
    b = np.frombuffer(buf, dtype=np.uint8)
    got = _verified(buf, b, offsets)
    if got is None:
        return _fallback(seg, buf, wanted)
    at, rows = got
    count = int(at.size)
    rec = _records(rows)
    cid = rec['channel']
    lut = np.zeros(65536, dtype=bool)
    lut[list(wanted)] = True
    keep = lut[cid]
    every = bool(keep.all())

    def column(name: str) -> np.ndarray:  # a field of the kept records (strided view first)
        return rec[name].copy() if every else rec[name][keep]

    if not every:
        at, cid = at[keep], cid[keep]
    m = at.size
    stamps = column('log_time')
    plen = column('length').astype(np.int64) - _MIN_MESSAGE
    header_ok = (column('enc0') == 0) & (column('enc1') == 1)
    payload = column('u32')  # Float32 bits or String length, at the same offset
    codes = np.empty(m, dtype=np.int8)
    number = np.full(m, np.nan)
    tix = np.full(m, -1, dtype=np.int32)
    text: list[str] = []
    for c, (topic, kind) in wanted.items():
        sel = np.flatnonzero(cid == c)
        if sel.size == 0:
            continue
        codes[sel] = TOPIC_CODES[topic]
        if kind == KIND_FLOAT64:
            if not (header_ok[sel] & (plen[sel] >= 12)).all():
                return _fallback(seg, buf, wanted)
            kept = np.flatnonzero(keep)[sel] if not every else sel
            number[sel] = rec['f64'][kept]
        elif kind == KIND_FLOAT32:
            if not (header_ok[sel] & (plen[sel] >= 8)).all():
                return _fallback(seg, buf, wanted)
            number[sel] = payload[sel].view('<f4')
        elif kind == KIND_STRING:
            k = payload[sel].astype(np.int64)
            if not (header_ok[sel] & (k >= 1) & (k <= plen[sel] - 8)
                    & (k - 1 <= _STRING_WINDOW)).all():
                return _fallback(seg, buf, wanted)
            width = max(int(k.max()) - 1, 1)
            window = _rows(b, at[sel] + 39, width)  # a copy: zeroed past each string
            window[np.arange(width) >= (k - 1)[:, None]] = 0
            key = np.concatenate([k.astype('<u4').view(np.uint8).reshape(-1, 4), window],
                                 axis=1)
            key = np.ascontiguousarray(key).view(f'V{key.shape[1]}').ravel()
            uniq, first, inverse = np.unique(key, return_index=True, return_inverse=True)
            base = len(text)
            for u in range(uniq.size):
                row = window[first[u]]
                try:
                    text.append(row[:int(k[first[u]]) - 1].tobytes().decode('utf-8'))
                except UnicodeDecodeError:
                    return _fallback(seg, buf, wanted)
            tix[sel] = base + inverse.ravel()
        else:
            return _fallback(seg, buf, wanted)
    return SampleColumns(stamps, codes, number, tix, text), count


def _fallback(seg: Segment, buf: bytes, wanted: Mapping[int, tuple[str, int]],
              ) -> tuple[SampleColumns, int]:
    items, _ordered, count = segment_items(seg, buf, dict(wanted))
    return _from_items(items), count


def _concat(parts: list[SampleColumns]) -> SampleColumns:
    if len(parts) == 1:
        return parts[0]
    text: list[str] = []
    tix = []
    for part in parts:
        t = part.text_index.copy()
        t[t >= 0] += len(text)
        tix.append(t)
        text.extend(part.text)
    return SampleColumns(np.concatenate([q.stamps_ns.astype(np.uint64) for q in parts]),
                         np.concatenate([q.topic_code for q in parts]),
                         np.concatenate([q.number for q in parts]), np.concatenate(tix), text)


def _take(cols: SampleColumns, index: np.ndarray | slice) -> SampleColumns:
    return SampleColumns(cols.stamps_ns[index], cols.topic_code[index], cols.number[index],
                         cols.text_index[index], cols.text)


def _file_columns(structures: list[McapFile], wanted_by_file: list[dict[int, tuple[str, int]]],
                  ) -> Iterator[SampleColumns]:
    segments = [(s, i) for i, mf in enumerate(structures) for s in mf.segments]
    future_min = [2**64] * (len(segments) + 1)
    for k in range(len(segments) - 1, -1, -1):
        future_min[k] = min(future_min[k + 1], segments[k][0].start_ns)
    totals = [0] * len(structures)
    handles: dict[Path, BinaryIO] = {}
    pending: SampleColumns | None = None
    try:
        for k, (seg, fi) in enumerate(segments):
            fh = handles.get(seg.file)
            if fh is None:
                fh = handles[seg.file] = _open(seg.file)
            buf = read_segment(fh, seg)
            cols, count = segment_columns(seg, buf, _index_offsets(fh, seg), wanted_by_file[fi])
            del buf
            totals[fi] += count
            s = cols.stamps_ns
            if s.size > 1 and (s[1:] < s[:-1]).any():
                cols = _take(cols, np.argsort(s, kind='stable'))
            bound = future_min[k + 1]
            if pending is None and (len(cols) == 0 or int(cols.stamps_ns[-1]) <= bound):
                if len(cols):
                    yield cols
                continue
            if pending is not None:
                cols = _concat([pending, cols])
                cols = _take(cols, np.argsort(cols.stamps_ns, kind='stable'))
            cut = int(np.searchsorted(cols.stamps_ns, np.uint64(min(bound, 2**64 - 1)),
                                      side='right'))
            if cut:
                yield _take(cols, slice(0, cut))
            pending = _take(cols, slice(cut, None)) if cut < len(cols) else None
        if pending is not None:
            yield pending
    finally:
        for fh in handles.values():
            fh.close()
    check_totals(structures, totals)


def _check_file(mf: McapFile) -> int:
    """Framing of every segment (index-verified where possible) and the statistics count."""
    count = 0
    with _open(mf.path) as fh:
        for seg in mf.segments:
            buf = read_segment(fh, seg)
            got = _verified(buf, np.frombuffer(buf, dtype=np.uint8), _index_offsets(fh, seg),
                            width=9)
            count += int(got[0].size) if got is not None else count_records(seg, buf)
    if mf.message_count is not None and count != mf.message_count:
        raise BagError(f'bag {mf.path}: corrupt MCAP: {count} message records, its '
                       f'statistics say {mf.message_count}')
    return count


def _rosbags_columns(samples: Iterator[tuple[str, int, object]]) -> Iterator[SampleColumns]:
    batch: list[tuple[str, int, object]] = []
    for item in samples:
        batch.append(item)
        if len(batch) >= _BATCH:
            yield SampleColumns.from_samples(batch, unsigned=True)
            batch = []
    if batch:
        yield SampleColumns.from_samples(batch, unsigned=True)


def flight_bag_columns(flight_bag: FlightBag, *, check: bool = True,
                       ) -> Iterator[SampleColumns]:
    """Column chunks of a bag opened by :func:`~hpcfoul_ros.bag.reader.open_bag`.

    Open it with ``check=False``: with ``check`` here, every chunk's framing (verified
    on arrays, :func:`check_bag_columns`), CRC and the message count are checked before
    the first chunk (a salvaged bag's kept chunks were verified by the salvage walk).
    Its samples, concatenated, are exactly :meth:`FlightBag.samples`; use one or the
    other, once.
    """
    if flight_bag.structures is None:
        return _rosbags_columns(flight_bag.samples())
    if check and flight_bag.salvage is None:
        for mf in flight_bag.structures:
            _check_file(mf)
    return _file_columns(flight_bag.structures, flight_bag.wanted_by_file)


def iter_bag_columns(path: str | os.PathLike[str], topic_map: Mapping[str, str] | None = None,
                     *, check: bool = True) -> Iterator[SampleColumns]:
    """Samples of a flight bag as column chunks, in log-time order.

    Parameters and errors are those of :func:`~hpcfoul_ros.bag.reader.iter_bag_samples`
    (``check``: every chunk's framing, CRC and the message count checked before the
    first chunk is yielded); the samples, concatenated, are exactly the ones it yields.

    Yields
    ------
    SampleColumns
        One MCAP chunk's wanted samples (log times [ns] as uint64), time-ordered.
    """
    topic_map = DEFAULT_TOPIC_MAP if topic_map is None else topic_map
    bag = resolve_bag(path)
    if not bag.fast:
        return _rosbags_columns(rosbags_samples(bag, topic_map))
    structures, found = mcap_structures(bag)
    wanted = check_topics(bag.root, found, topic_map)
    per_file = [{cid: wanted[topic] for cid, (topic, _t, _e) in mf.topic_types().items()
                 if topic in wanted} for mf in structures]
    if check:
        for mf in structures:
            _check_file(mf)
    return _file_columns(structures, per_file)


def check_bag_columns(path: str | os.PathLike[str], topic_map: Mapping[str, str] | None = None,
                      ) -> dict[str, Any]:
    """:func:`~hpcfoul_ros.bag.reader.check_bag` with the array framing check (same result)."""
    from .reader import check_bag

    topic_map = DEFAULT_TOPIC_MAP if topic_map is None else topic_map
    bag = resolve_bag(path)
    if not bag.fast:
        return check_bag(path, topic_map)
    structures, found = mcap_structures(bag)
    wanted = check_topics(bag.root, found, topic_map)
    total = sum(_check_file(mf) for mf in structures)
    return {'messages': total, 'topics': {k: v[0] for k, v in wanted.items()}}

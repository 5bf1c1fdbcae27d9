"""Flight bags: fast sample reader, bag identity, rosbag2/MCAP writers.

Reading (:func:`iter_bag_samples`) needs no ROS: a rosbag2 directory
(``metadata.yaml`` + MCAP storage) or a single ``.mcap`` file is parsed here
directly -- records walked with :mod:`struct`, chunks decompressed with
``zstandard``/``lz4`` when compressed -- and the tiny fixed CDR layouts of
std_msgs ``String``, ``Float64`` and ``Float32`` are decoded in place, so the
per-message cost is little more than the file read. Other storages that rosbags
understands (``sqlite3``, file-compressed bags) go through :mod:`rosbags`'
reader with the same CDR decoders. Writing uses rosbags' :class:`Writer`
(rosbag2 version 9, MCAP storage, profile ``ros2``, ``ros2msg`` schemas with
the Jazzy definitions, ``cdr`` messages, chunk and message indexes, QoS in both
``metadata.yaml`` and the MCAP channel metadata).

Topic matching: bag topic names and the keys of ``topic_map`` are compared
without their leading ``/``, so ``{'flight_phase': 'flight_phase'}`` matches a bag
recorded by ``ros2 bag record`` as ``/flight_phase``.
"""

from __future__ import annotations

import hashlib
import heapq
import mmap
import os
import shutil
import struct
import tempfile
import zlib
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from .core.errors import HpcFoulError

__all__ = [
    'DEFAULT_TOPIC_MAP',
    'LOGICAL_TOPICS',
    'REQUIRED_TOPICS',
    'TOPIC_TYPES',
    'BagTopic',
    'FlightBagWriter',
    'OutputRecorder',
    'ReplayCursor',
    'bag_identity',
    'bag_topics',
    'check_bag',
    'encode_float32',
    'encode_float64',
    'encode_string',
    'iter_bag_samples',
    'jazzy_msgdef',
    'qos_profile',
    'single_mcap',
]

LOGICAL_TOPICS: tuple[str, ...] = ('flight_phase', 'altitude', 'n1', 'mach', 'airport')
REQUIRED_TOPICS: tuple[str, ...] = ('flight_phase', 'altitude', 'n1')
DEFAULT_TOPIC_MAP: dict[str, str] = {t: t for t in LOGICAL_TOPICS}
#: Message type the node and make-bag use for each logical topic (DESIGN.md s.5).
TOPIC_TYPES: dict[str, str] = {
    'flight_phase': 'std_msgs/msg/String',
    'altitude': 'std_msgs/msg/Float64',
    'n1': 'std_msgs/msg/Float32',
    'mach': 'std_msgs/msg/Float32',
    'airport': 'std_msgs/msg/String',
}
_STRING, _FLOAT64, _FLOAT32 = 0, 1, 2
_KINDS = {'std_msgs/msg/String': _STRING, 'std_msgs/msg/Float64': _FLOAT64,
          'std_msgs/msg/Float32': _FLOAT32}
#: Types accepted on each logical topic (numeric topics take either float width).
_ACCEPTED = {'flight_phase': ('std_msgs/msg/String',), 'airport': ('std_msgs/msg/String',),
             'altitude': ('std_msgs/msg/Float64', 'std_msgs/msg/Float32'),
             'n1': ('std_msgs/msg/Float32', 'std_msgs/msg/Float64'),
             'mach': ('std_msgs/msg/Float32', 'std_msgs/msg/Float64')}

_MAGIC = b'\x89MCAP0\r\n'
_REC = struct.Struct('<BQ')          # opcode, record length
_MSG = struct.Struct('<BQHIQ')       # opcode, length, channel id, sequence, log time
_CHUNK = struct.Struct('<QQQI')      # start, end, uncompressed size, crc
_F64 = struct.Struct('<H2xd')        # encapsulation id, options, float64
_F32 = struct.Struct('<H2xf')
_STR = struct.Struct('<H2xI')
_F64_BE = struct.Struct('>2x2xd')
_F32_BE = struct.Struct('>2x2xf')
_STR_BE = struct.Struct('>2x2xI')
_CDR_LE = 0x0100  # bytes 00 01 read as little-endian uint16
_CDR_BE = 0x0000
_U16 = struct.Struct('<H')
_U32 = struct.Struct('<I')
_U64 = struct.Struct('<Q')


# --------------------------------------------------------------------------- CDR
def encode_string(text: str) -> bytes:
    """CDR (little-endian) bytes of a std_msgs/msg/String (no trailing padding, as rmw)."""
    raw = text.encode('utf-8')
    return b'\x00\x01\x00\x00' + _U32.pack(len(raw) + 1) + raw + b'\x00'


def encode_float64(value: float) -> bytes:
    """CDR (little-endian) bytes of a std_msgs/msg/Float64."""
    return _F64.pack(_CDR_LE, float(value))


def encode_float32(value: float) -> bytes:
    """CDR (little-endian) bytes of a std_msgs/msg/Float32."""
    return _F32.pack(_CDR_LE, float(value))


_ENCODERS = {'std_msgs/msg/String': encode_string, 'std_msgs/msg/Float64': encode_float64,
             'std_msgs/msg/Float32': encode_float32}


def _decode(kind: int, buf: bytes, start: int, end: int) -> object:
    """Decode one payload (either endianness); ValueError on a malformed one."""
    size = end - start
    if size < 8:
        raise ValueError(f'payload of {size} bytes is too short')
    enc = buf[start + 1]
    if buf[start] != 0 or enc not in (0, 1):
        raise ValueError(f'unsupported CDR encapsulation {bytes(buf[start:start + 2])!r}')
    little = enc == 1
    if kind == _FLOAT64:
        if size < 12:
            raise ValueError(f'Float64 payload of {size} bytes')
        return (_F64 if little else _F64_BE).unpack_from(buf, start)[-1]
    if kind == _FLOAT32:
        return (_F32 if little else _F32_BE).unpack_from(buf, start)[-1]
    n = (_STR if little else _STR_BE).unpack_from(buf, start)[-1]
    if n < 1 or start + 8 + n > end:
        raise ValueError(f'String length {n} does not fit the {size}-byte payload')
    return bytes(buf[start + 8:start + 7 + n]).decode('utf-8')


# ------------------------------------------------------------------ bag layout
@dataclass(frozen=True)
class BagTopic:
    """One topic of a bag: name, type and message count (None if not recorded)."""

    name: str
    msgtype: str
    message_count: int | None
    encoding: str = 'cdr'


def _norm(name: str) -> str:
    return name.lstrip('/')


def _load_metadata(meta: Path) -> dict[str, Any]:
    try:
        data = yaml.safe_load(meta.read_text(encoding='utf-8'))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as err:
        raise HpcFoulError(f'{meta}: cannot read rosbag2 metadata ({err})') from err
    info = data.get('rosbag2_bagfile_information') if isinstance(data, dict) else None
    if not isinstance(info, dict):
        raise HpcFoulError(f'{meta}: not rosbag2 metadata (no rosbag2_bagfile_information)')
    return info


@dataclass
class _BagFiles:
    root: Path
    storage: str            # 'mcap' for the fast path, else handled by rosbags
    files: list[Path]
    metadata: dict[str, Any] | None
    fast: bool


def _resolve(path: str | os.PathLike[str]) -> _BagFiles:
    p = Path(path)
    if not p.exists():
        raise HpcFoulError(f'bag {p}: no such file or directory')
    if p.is_file():
        try:
            with p.open('rb') as fh:
                head = fh.read(8)
        except OSError as err:
            raise HpcFoulError(f'bag {p}: cannot read ({err.strerror or err})') from err
        if head != _MAGIC:
            if head.startswith(b'SQLite format 3'[:8]):
                raise HpcFoulError(f'bag {p}: a bare sqlite3 file; give its rosbag2 directory '
                                   '(with metadata.yaml)')
            raise HpcFoulError(f'bag {p}: not an MCAP file (bad magic {head[:8]!r}); expected a '
                               'rosbag2 directory or a .mcap file')
        return _BagFiles(p, 'mcap', [p], None, True)
    meta = p / 'metadata.yaml'
    if not meta.is_file():
        mcaps = sorted(p.glob('*.mcap'))
        if len(mcaps) == 1:
            return _BagFiles(p, 'mcap', mcaps, None, True)
        raise HpcFoulError(f'bag {p}: not a rosbag2 directory (no metadata.yaml)')
    info = _load_metadata(meta)
    storage = str(info.get('storage_identifier', ''))
    if storage not in ('mcap', 'sqlite3'):
        raise HpcFoulError(f'{meta}: unknown storage_identifier {storage!r} (supported: mcap, '
                           'sqlite3)')
    rel = info.get('relative_file_paths') or []
    if not isinstance(rel, list) or not rel:
        raise HpcFoulError(f'{meta}: relative_file_paths: expected a non-empty list')
    files = [p / str(r) for r in rel]
    for f in files:
        if not f.is_file():
            raise HpcFoulError(f'{meta}: storage file {f.name} is missing')
    compression = str(info.get('compression_mode') or '')
    fast = storage == 'mcap' and compression in ('', 'none', 'NONE')
    return _BagFiles(p, storage, files, info, fast)


# ------------------------------------------------------------- MCAP structure
@dataclass
class _Segment:
    """A chunk (or a run of top-level records) of one MCAP file, in file order."""

    file: Path
    offset: int          # of the records (chunk body records, or top-level run)
    length: int          # compressed length of the records
    compression: str
    uncompressed_size: int
    crc: int
    start_ns: int
    end_ns: int


class _McapFile:
    """Structure of one MCAP file: schemas, channels, segments, statistics."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.schemas: dict[int, tuple[str, str]] = {}
        self.channels: dict[int, tuple[str, int, str]] = {}   # id -> topic, schema id, enc
        self.segments: list[_Segment] = []
        self.message_count: int | None = None
        self.channel_counts: dict[int, int] = {}
        self.has_summary = False
        self._scan()

    def _corrupt(self, what: str) -> HpcFoulError:
        return HpcFoulError(f'bag {self.path}: corrupt MCAP: {what}')

    def _scan(self) -> None:
        path = self.path
        try:
            with path.open('rb') as fh:
                size = os.fstat(fh.fileno()).st_size
                if size < 16:
                    raise HpcFoulError(f'bag {path}: not an MCAP file ({size} bytes)')
                data = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
        except OSError as err:
            raise HpcFoulError(f'bag {path}: cannot read ({err.strerror or err})') from err
        try:
            self._walk(data, size)
        finally:
            data.close()

    def _walk(self, data: Any, size: int) -> None:
        path = self.path
        if size < 16 or data[:8] != _MAGIC:
            raise HpcFoulError(f'bag {path}: not an MCAP file (bad magic)')
        if data[-8:] != _MAGIC or size < 8 + 9 + 20 + 8:
            raise HpcFoulError(f'bag {path}: truncated MCAP (no footer; the recording was cut '
                               'off or not closed)')
        foot = size - 8 - 29
        if data[foot] != 0x02:
            raise HpcFoulError(f'bag {path}: truncated MCAP (no footer record before the end '
                               'magic)')
        summary_start = _U64.unpack_from(data, foot + 9)[0]
        pos = 8
        data_end = summary_start if summary_start else foot
        run_start: int | None = None
        run_t0 = run_t1 = 0
        while pos < data_end:
            if pos + 9 > size:
                raise self._corrupt(f'record header at byte {pos} runs past the end')
            op, length = _REC.unpack_from(data, pos)
            body = pos + 9
            end = body + length
            if end > size or (op == 0 and pos > 8):
                raise self._corrupt(f'record at byte {pos} (opcode 0x{op:02x}, {length} bytes) '
                                    f'runs past the end of the {size}-byte file')
            if op == 0x05:
                if run_start is None:
                    run_start, run_t0, run_t1 = pos, 2**63, 0
                t = _U64.unpack_from(data, body + 6)[0]
                run_t0, run_t1 = min(run_t0, t), max(run_t1, t)
            elif run_start is not None and op not in (0x03, 0x04):
                self.segments.append(_Segment(path, run_start, pos - run_start, '',
                                              pos - run_start, 0, run_t0, run_t1))
                run_start = None
            if op == 0x06:
                t0, t1, usize, crc = _CHUNK.unpack_from(data, body)
                clen = _U32.unpack_from(data, body + 28)[0]
                comp = bytes(data[body + 32:body + 32 + clen]).decode('ascii', 'replace')
                rlen = _U64.unpack_from(data, body + 32 + clen)[0]
                roff = body + 40 + clen
                if roff + rlen > end:
                    raise self._corrupt(f'chunk at byte {pos} holds {rlen} bytes of records in '
                                        f'a {length}-byte record')
                self.segments.append(_Segment(path, roff, rlen, comp, usize, crc, t0, t1))
            elif op == 0x03 or op == 0x04:
                self._definition(op, data, body, end)
            elif op == 0x0F:
                break
            pos = end
        if run_start is not None:
            self.segments.append(_Segment(path, run_start, pos - run_start, '', pos - run_start,
                                          0, run_t0, run_t1))
        if summary_start:
            self.has_summary = True
            self._summary(data, summary_start, foot)

    def _definition(self, op: int, data: bytes, body: int, end: int) -> None:
        try:
            if op == 0x03:
                sid = _U16.unpack_from(data, body)[0]
                name, q = _string(data, body + 2)
                enc, q = _string(data, q)
                self.schemas[sid] = (name, enc)
            else:
                cid, sid = struct.unpack_from('<HH', data, body)
                topic, q = _string(data, body + 4)
                enc, q = _string(data, q)
                self.channels[cid] = (topic, sid, enc)
        except (struct.error, UnicodeDecodeError) as err:
            raise self._corrupt(f'bad schema/channel record at byte {body - 9}') from err
        if q > end:
            raise self._corrupt(f'schema/channel record at byte {body - 9} overruns itself')

    def _summary(self, data: bytes, pos: int, foot: int) -> None:
        while pos < foot:
            op, length = _REC.unpack_from(data, pos)
            body, end = pos + 9, pos + 9 + length
            if end > foot:
                raise self._corrupt(f'summary record at byte {pos} runs into the footer')
            if op in (0x03, 0x04):
                self._definition(op, data, body, end)
            elif op == 0x0B:
                count = _U64.unpack_from(data, body)[0]
                self.message_count = count
                n = _U32.unpack_from(data, body + 42)[0]
                q = body + 46
                for _ in range(n // 10):
                    cid, c = struct.unpack_from('<HQ', data, q)
                    self.channel_counts[cid] = c
                    q += 10
            pos = end

    def topic_types(self) -> dict[int, tuple[str, str, str]]:
        """channel id -> (topic, message type, message encoding)."""
        out = {}
        for cid, (topic, sid, enc) in self.channels.items():
            out[cid] = (topic, self.schemas.get(sid, ('', ''))[0], enc)
        return out


def _string(data: bytes, pos: int) -> tuple[str, int]:
    n = _U32.unpack_from(data, pos)[0]
    end = pos + 4 + n
    if end > len(data):
        raise struct.error('string overruns the buffer')
    return bytes(data[pos + 4:end]).decode('utf-8'), end


def _decompress(seg: _Segment, raw: bytes) -> bytes:
    comp = seg.compression
    try:
        if comp == '':
            out = raw
        elif comp == 'zstd':
            import zstandard
            out = zstandard.ZstdDecompressor().decompress(raw,
                                                          max_output_size=seg.uncompressed_size)
        elif comp == 'lz4':
            import lz4.frame
            out = lz4.frame.decompress(raw)
        else:
            raise HpcFoulError(f'bag {seg.file}: unsupported chunk compression {comp!r} '
                               '(supported: none, zstd, lz4)')
    except HpcFoulError:
        raise
    except Exception as err:  # noqa: BLE001 - any decompressor failure means corruption
        raise HpcFoulError(f'bag {seg.file}: corrupt MCAP: chunk at byte {seg.offset} does not '
                           f'decompress ({err})') from err
    if len(out) != seg.uncompressed_size:
        raise HpcFoulError(f'bag {seg.file}: corrupt MCAP: chunk at byte {seg.offset} has '
                           f'{len(out)} bytes, its header says {seg.uncompressed_size}')
    if seg.crc and zlib.crc32(out) != seg.crc:
        raise HpcFoulError(f'bag {seg.file}: corrupt MCAP: chunk at byte {seg.offset} fails its '
                           'CRC check')
    return out


def _segment_items(seg: _Segment, buf: bytes, wanted: dict[int, tuple[str, int]],
                   ) -> tuple[list[tuple[int, str, object]], bool, int]:
    """Decode the wanted messages of one segment: (items, sorted?, records seen)."""
    items: list[tuple[int, str, object]] = []
    append = items.append
    unpack_msg = _MSG.unpack_from
    unpack_rec = _REC.unpack_from
    f64 = _F64.unpack_from
    f32 = _F32.unpack_from
    st = _STR.unpack_from
    pos = 0
    n = len(buf)
    last = -1
    ordered = True
    count = 0
    get = wanted.get
    while pos < n:
        try:
            op, length, cid, _seq, t = unpack_msg(buf, pos)
        except struct.error:
            op, length = unpack_rec(buf, pos) if pos + 9 <= n else (0xFF, 0)
            cid = t = 0
        end = pos + 9 + length
        if end > n or op not in (0x03, 0x04, 0x05):
            raise HpcFoulError(
                f'bag {seg.file}: corrupt MCAP: bad record (opcode 0x{op:02x}, {length} bytes) '
                f'at byte {pos} of the chunk at byte {seg.offset}')
        if op == 0x05:
            count += 1
            ent = get(cid)
            if ent is not None:
                p = pos + 31
                topic, kind = ent
                try:
                    if kind == _FLOAT64:
                        enc, value = f64(buf, p)
                        if enc != _CDR_LE or end - p < 12:
                            value = _decode(kind, buf, p, end)
                    elif kind == _FLOAT32:
                        enc, value = f32(buf, p)
                        if enc != _CDR_LE or end - p < 8:
                            value = _decode(kind, buf, p, end)
                    else:
                        enc, k = st(buf, p)
                        if enc == _CDR_LE and 1 <= k <= end - p - 8:
                            value = buf[p + 8:p + 7 + k].decode()
                        else:
                            value = _decode(kind, buf, p, end)
                except (ValueError, struct.error) as err:
                    raise HpcFoulError(
                        f'bag {seg.file}: corrupt message on {topic} at log time {t} ns '
                        f'({err})') from err
                if t < last:
                    ordered = False
                last = t
                append((t, topic, value))
        pos = end
    return items, ordered, count


def _count_records(seg: _Segment, buf: bytes) -> int:
    """Walk the record framing of one segment; return its number of messages."""
    unpack_rec = _REC.unpack_from
    pos, n, count = 0, len(buf), 0
    try:
        while pos < n:
            op, length = unpack_rec(buf, pos)
            if op == 0x05:
                count += 1
            elif op != 0x03 and op != 0x04:
                break
            pos += 9 + length
    except struct.error:
        pass
    if pos != n:
        raise HpcFoulError(f'bag {seg.file}: corrupt MCAP: bad record framing at byte {pos} of '
                           f'the chunk at byte {seg.offset}')
    return count


def _mcap_samples(files: list[Path], structures: list[_McapFile],
                  wanted_by_file: list[dict[int, tuple[str, int]]],
                  ) -> Iterator[tuple[str, int, object]]:
    segments = [(s, i) for i, mf in enumerate(structures) for s in mf.segments]
    # Look-ahead bound: no later segment holds a message earlier than future_min[k].
    future_min = [2**64] * (len(segments) + 1)
    for k in range(len(segments) - 1, -1, -1):
        future_min[k] = min(future_min[k + 1], segments[k][0].start_ns)
    pending: list[tuple[int, str, object]] = []
    totals = [0] * len(structures)
    handles: dict[Path, Any] = {}
    try:
        for k, (seg, fi) in enumerate(segments):
            fh = handles.get(seg.file)
            if fh is None:
                fh = handles[seg.file] = seg.file.open('rb')
            fh.seek(seg.offset)
            raw = fh.read(seg.length)
            if len(raw) != seg.length:
                raise HpcFoulError(f'bag {seg.file}: truncated MCAP: chunk at byte {seg.offset}')
            buf = _decompress(seg, raw)
            items, ordered, count = _segment_items(seg, buf, wanted_by_file[fi])
            totals[fi] += count
            if not ordered:
                items.sort(key=_stamp)
            bound = future_min[k + 1]
            if not pending and (not items or items[-1][0] <= bound):
                for t, topic, value in items:
                    yield topic, t, value
                continue
            if items:
                pending = list(heapq.merge(pending, items, key=_stamp))
            cut = 0
            while cut < len(pending) and pending[cut][0] <= bound:
                cut += 1
            for t, topic, value in pending[:cut]:
                yield topic, t, value
            del pending[:cut]
        for t, topic, value in pending:
            yield topic, t, value
    finally:
        for fh in handles.values():
            fh.close()
    for mf, total in zip(structures, totals):
        if mf.message_count is not None and total != mf.message_count:
            raise HpcFoulError(f'bag {mf.path}: corrupt MCAP: {total} message records read, '
                               f'its statistics say {mf.message_count}')


def _stamp(item: tuple[int, str, object]) -> int:
    return item[0]


def _check_topics(where: Path, found: Mapping[str, tuple[str, str]],
                  topic_map: Mapping[str, str]) -> dict[str, tuple[str, int]]:
    """Map bag topic -> (logical, kind); raise on missing or mistyped topics.

    ``found``: bag topic name -> (message type, message encoding).
    """
    norm_map: dict[str, str] = {}
    for bag_topic, logical in topic_map.items():
        if logical not in LOGICAL_TOPICS:
            raise HpcFoulError(f'topic map: {logical!r} (for bag topic {bag_topic!r}) is not one '
                               f'of {", ".join(LOGICAL_TOPICS)}')
        norm_map[_norm(bag_topic)] = logical
    out: dict[str, tuple[str, int]] = {}
    seen: dict[str, str] = {}
    for name, (msgtype, enc) in found.items():
        logical = norm_map.get(_norm(name))
        if logical is None:
            continue
        if msgtype not in _ACCEPTED[logical]:
            raise HpcFoulError(f'bag {where}: topic {name} has type {msgtype or "(unknown)"}; '
                               f'{logical} expects {" or ".join(_ACCEPTED[logical])}')
        if enc != 'cdr':
            raise HpcFoulError(f'bag {where}: topic {name} uses message encoding {enc!r}; '
                               'expected cdr')
        if logical in seen and seen[logical] != name:
            raise HpcFoulError(f'bag {where}: topics {seen[logical]} and {name} both map to '
                               f'{logical}')
        seen[logical] = name
        out[name] = (logical, _KINDS[msgtype])
    missing = [t for t in REQUIRED_TOPICS if t not in seen]
    if missing:
        wanted = {v: k for k, v in norm_map.items()}
        names = ', '.join(f'{wanted.get(t, t)} ({t})' for t in missing)
        have = ', '.join(sorted(found)) or 'none'
        raise HpcFoulError(f'bag {where}: required topic(s) missing: {names}; the bag has: '
                           f'{have}')
    return out


def iter_bag_samples(path: str | os.PathLike[str], topic_map: Mapping[str, str] | None = None,
                     *, check: bool = True) -> Iterator[tuple[str, int, object]]:
    """Samples of a flight bag as ``(logical_topic, log_time_ns, value)`` in log-time order.

    Parameters
    ----------
    path : path-like
        rosbag2 directory (``metadata.yaml`` + storage) or a single ``.mcap`` file.
    topic_map : mapping, optional
        Bag topic name -> logical topic (flight_phase, altitude, n1, mach, airport);
        default: each logical topic under its own name. Leading ``/`` are ignored.
    check : bool
        Before the first sample, read every chunk and check its framing (and CRC,
        and the message count against the MCAP statistics), as :func:`check_bag`, so
        corruption deep in the file is raised before anything was consumed. Costs
        about a quarter of a replay; ``False`` defers each chunk's check to its turn.

    Yields
    ------
    tuple
        Logical topic, log time [ns], value (str for String, float for Float64/32).
        Messages with equal log times keep their file order.

    Raises
    ------
    HpcFoulError
        Missing path, unknown storage, truncated or corrupt MCAP, required topics
        (flight_phase, altitude, n1) missing, wrong message types: raised by this call,
        before any sample is yielded (with ``check=False`` corruption inside a chunk
        is raised when that chunk is reached). A payload that decodes to nonsense
        without breaking the framing (e.g. an invalid UTF-8 string) is raised when
        reached.
    """
    topic_map = DEFAULT_TOPIC_MAP if topic_map is None else topic_map
    bag = _resolve(path)
    if not bag.fast:
        return _rosbags_samples(bag, topic_map)
    structures = [_McapFile(f) for f in bag.files]
    found: dict[str, tuple[str, str]] = {}
    for mf in structures:
        if not mf.channels:
            _channels_from_chunks(mf)
        for _cid, (topic, msgtype, enc) in mf.topic_types().items():
            found.setdefault(topic, (msgtype, enc))
    where = bag.root
    wanted = _check_topics(where, found, topic_map)
    per_file = [{cid: wanted[topic] for cid, (topic, _t, _e) in mf.topic_types().items()
                 if topic in wanted} for mf in structures]
    if check:
        for mf in structures:
            _check_framing(mf)
    return _mcap_samples(bag.files, structures, per_file)


def check_bag(path: str | os.PathLike[str], topic_map: Mapping[str, str] | None = None,
              ) -> dict[str, Any]:
    """Fully check a bag before replaying it; raise :class:`HpcFoulError` if unreadable.

    Beyond what :func:`iter_bag_samples` checks up front (structure, footer, topics,
    types), every chunk is read, decompressed (CRC checked when present) and its
    record framing walked, and the message count compared with the MCAP statistics,
    so corruption deep inside the file is found before any state is changed. About a
    quarter of the cost of a replay.

    Returns
    -------
    dict
        ``messages`` (records in the bag) and ``topics`` (bag topic -> logical topic).
    """
    topic_map = DEFAULT_TOPIC_MAP if topic_map is None else topic_map
    bag = _resolve(path)
    if not bag.fast:
        n = 0
        gen = _rosbags_samples(bag, topic_map)
        for _ in gen:
            n += 1
        return {'messages': n, 'topics': {}}
    structures = [_McapFile(f) for f in bag.files]
    found: dict[str, tuple[str, str]] = {}
    for mf in structures:
        if not mf.channels:
            _channels_from_chunks(mf)
        for topic, msgtype, enc in mf.topic_types().values():
            found.setdefault(topic, (msgtype, enc))
    wanted = _check_topics(bag.root, found, topic_map)
    total = sum(_check_framing(mf) for mf in structures)
    return {'messages': total, 'topics': {k: v[0] for k, v in wanted.items()}}


def _check_framing(mf: _McapFile) -> int:
    """Read every segment of a file, check framing and statistics; return its messages."""
    count = 0
    with mf.path.open('rb') as fh:
        for seg in mf.segments:
            fh.seek(seg.offset)
            raw = fh.read(seg.length)
            if len(raw) != seg.length:
                raise HpcFoulError(f'bag {seg.file}: truncated MCAP: chunk at byte '
                                   f'{seg.offset}')
            count += _count_records(seg, _decompress(seg, raw))
    if mf.message_count is not None and count != mf.message_count:
        raise HpcFoulError(f'bag {mf.path}: corrupt MCAP: {count} message records, its '
                           f'statistics say {mf.message_count}')
    return count


def _channels_from_chunks(mf: _McapFile) -> None:
    """Collect schema/channel records kept only inside chunks (files without summary)."""
    with mf.path.open('rb') as fh:
        for seg in mf.segments:
            fh.seek(seg.offset)
            buf = _decompress(seg, fh.read(seg.length))
            pos, n = 0, len(buf)
            while pos + 9 <= n:
                op, length = _REC.unpack_from(buf, pos)
                if op in (0x03, 0x04):
                    mf._definition(op, buf, pos + 9, pos + 9 + length)
                pos += 9 + length


def _rosbags_samples(bag: _BagFiles, topic_map: Mapping[str, str],
                     ) -> Iterator[tuple[str, int, object]]:
    """Generic path (sqlite3, file compression) through rosbags' rosbag2 reader."""
    from rosbags.rosbag2 import Reader

    try:
        reader = Reader(bag.root)
        reader.open()
    except Exception as err:  # noqa: BLE001 - rosbags raises several error types
        raise HpcFoulError(f'bag {bag.root}: cannot open ({err})') from err
    found = {c.topic: (c.msgtype, getattr(c.ext, 'serialization_format', 'cdr'))
             for c in reader.connections}
    try:
        wanted = _check_topics(bag.root, found, topic_map)
    except HpcFoulError:
        reader.close()
        raise
    conns = [c for c in reader.connections if c.topic in wanted]

    def gen() -> Iterator[tuple[str, int, object]]:
        try:
            for conn, t, raw in reader.messages(connections=conns):
                logical, kind = wanted[conn.topic]
                try:
                    value = _decode(kind, raw, 0, len(raw))
                except (ValueError, struct.error) as err:
                    raise HpcFoulError(f'bag {bag.root}: corrupt message on {conn.topic} at log '
                                       f'time {t} ns ({err})') from err
                yield logical, t, value
        except HpcFoulError:
            raise
        except Exception as err:  # noqa: BLE001
            raise HpcFoulError(f'bag {bag.root}: cannot read ({err})') from err
        finally:
            reader.close()

    return gen()


def bag_topics(path: str | os.PathLike[str]) -> list[BagTopic]:
    """Topics of a bag with their types and message counts (MCAP statistics)."""
    bag = _resolve(path)
    if not bag.fast:
        info = bag.metadata or {}
        return [BagTopic(t['topic_metadata']['name'], t['topic_metadata']['type'],
                         t.get('message_count'),
                         t['topic_metadata'].get('serialization_format', 'cdr'))
                for t in info.get('topics_with_message_count', [])]
    counts: dict[str, int | None] = {}
    types: dict[str, tuple[str, str]] = {}
    for f in bag.files:
        mf = _McapFile(f)
        if not mf.channels:
            _channels_from_chunks(mf)
        for cid, (topic, msgtype, enc) in mf.topic_types().items():
            types.setdefault(topic, (msgtype, enc))
            c = mf.channel_counts.get(cid) if mf.channel_counts else None
            prev = counts.get(topic, 0)
            counts[topic] = None if c is None or prev is None else prev + c
    return [BagTopic(t, types[t][0], counts[t], types[t][1]) for t in sorted(types)]


def bag_identity(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Identity of a bag for replay-resume bookkeeping (cheap: no full read).

    Returns
    -------
    dict
        ``path`` (resolved), ``files`` (name, size, SHA-256 of the first and last
        64 KiB), ``metadata_sha256`` (or None), ``message_count`` (metadata or MCAP
        statistics; None if unknown) and ``digest``, a SHA-256 over all of that
        except the path -- equal digests mean the same recording, wherever it lies.
    """
    bag = _resolve(path)
    files = []
    for f in bag.files:
        size = f.stat().st_size
        with f.open('rb') as fh:
            head = fh.read(65536)
            fh.seek(max(0, size - 65536))
            tail = fh.read(65536)
        files.append({'name': f.name, 'size': size,
                      'head_sha256': hashlib.sha256(head).hexdigest(),
                      'tail_sha256': hashlib.sha256(tail).hexdigest()})
    meta_hash = None
    count = None
    if bag.metadata is not None:
        meta_hash = hashlib.sha256((bag.root / 'metadata.yaml').read_bytes()).hexdigest()
        count = bag.metadata.get('message_count')
    elif bag.fast:
        count = sum((_McapFile(f).message_count or 0) for f in bag.files) or None
    ident = {'files': files, 'metadata_sha256': meta_hash, 'message_count': count}
    digest = hashlib.sha256(repr(sorted(ident.items())).encode()).hexdigest()
    return {'path': str(bag.root.resolve()), **ident, 'digest': digest}


class ReplayCursor:
    """Replay position of one bag against a stored state: what to skip, what to record.

    Resume rule (the node's ``bag:=`` replay and ``hpcfoul replay --state-file``):

    * the state's ``replay`` record names this very bag (same :func:`bag_identity`
      digest): the first ``consumed`` samples were applied already and are skipped
      by count -- exact, even inside a group of samples with one time stamp (samples
      older than the state's last sample, e.g. after live data, are skipped too);
    * otherwise (another bag, a live state or no state): samples stamped at or before
      the tracker's last sample time are skipped (that stretch of time was absorbed;
      messages of the same instant were absorbed with it). A bag that overlaps what
      the state saw, fully or in part, thus adds only what is new.

    Skipped samples are not submitted, so they are neither integrated nor counted as
    rejected.

    Parameters
    ----------
    ident : dict
        :func:`bag_identity` of the bag.
    stored : dict or None
        The ``replay`` record of the state being resumed.
    last_stamp_ns : int or None
        The resumed tracker's last accepted sample time [ns].
    """

    def __init__(self, ident: Mapping[str, Any], stored: Mapping[str, Any] | None,
                 last_stamp_ns: int | None) -> None:
        self.ident = dict(ident)
        consumed = stored.get('consumed') if isinstance(stored, Mapping) else None
        self.same_bag = (isinstance(stored, Mapping) and stored.get('digest') == ident['digest']
                         and isinstance(consumed, int) and not isinstance(consumed, bool)
                         and consumed >= 0)
        self.skip_count = int(consumed) if self.same_bag else 0
        self.skip_until_ns = None if self.same_bag else last_stamp_ns
        # same bag: also skip anything older than the state (e.g. live data came after)
        self.skip_before_ns = last_stamp_ns if self.same_bag else None
        self.position = 0  # bag samples consumed (applied or skipped) so far
        self.skipped = 0

    def samples(self, samples: Iterable[tuple[str, int, object]],
                ) -> Iterator[tuple[str, int, object]]:
        """The samples still to apply; :attr:`position` counts every bag sample passed.

        ``position`` is advanced before a sample is yielded, so once the caller has
        applied it, :meth:`record` describes a position that includes it.
        """
        until = self.skip_until_ns
        before = self.skip_before_ns
        for item in samples:
            stamp = item[1]
            if (self.position < self.skip_count or (until is not None and stamp <= until)
                    or (before is not None and stamp < before)):
                self.position += 1
                self.skipped += 1
                continue
            self.position += 1
            yield item

    def record(self, complete: bool, last_stamp_ns: int | None) -> dict[str, Any]:
        """The state file's ``replay`` record at the current position.

        ``last_stamp_ns`` is the tracker's last sample time [ns] (kept for reference).
        """
        return {'bag': self.ident['path'], 'digest': self.ident['digest'],
                'message_count': self.ident.get('message_count'),
                'consumed': self.position, 'last_stamp_ns': last_stamp_ns,
                'complete': bool(complete)}


# --------------------------------------------------------------------- writing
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
        raise HpcFoulError(f'message type {msgtype!r} is not a ROS 2 Jazzy type known to '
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


class _BagWriter:
    """rosbags :class:`Writer` (v9, MCAP) with connections added on first use."""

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
            raise HpcFoulError(f'bag output {self.path}: exists already; not overwriting')
        try:
            self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
            if compress:  # zstd-compressed MCAP chunks (storage-level compression)
                self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
            self._writer.open()
        except (WriterError, OSError) as err:
            raise HpcFoulError(f'bag output {self.path}: cannot create ({err})') from err
        self._connections: dict[str, Any] = {}
        self._types: dict[str, str] = {}
        self.closed = False

    def connection(self, topic: str, msgtype: str, *, transient_local: bool = False) -> Any:
        conn = self._connections.get(topic)
        if conn is not None:
            if self._types[topic] != msgtype:
                raise HpcFoulError(f'bag output {self.path}: topic {topic} already has type '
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
        if self.closed:
            raise HpcFoulError(f'bag output {self.path}: already closed')
        conn = self.connection(topic, msgtype, transient_local=transient_local)
        self._writer.write(conn, int(stamp_ns), data)

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self._writer.close()

    def __enter__(self) -> _BagWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class FlightBagWriter(_BagWriter):
    """Writes flight-data samples (the std_msgs types of :data:`TOPIC_TYPES`)."""

    def write_sample(self, topic: str, stamp_ns: int, value: object,
                     msgtype: str | None = None) -> None:
        """Write one sample of a logical topic under the bag topic ``topic``."""
        msgtype = msgtype or TOPIC_TYPES[_norm(topic)]
        self.write_raw(topic, msgtype, stamp_ns, _ENCODERS[msgtype](value))

    def write_samples(self, samples: Iterable[tuple[str, int, object]],
                      topic_names: Mapping[str, str] | None = None) -> int:
        """Write ``(logical_topic, stamp_ns, value)`` samples; return how many."""
        names = dict(DEFAULT_TOPIC_MAP if topic_names is None else topic_names)
        conns = {}
        encs = {}
        for logical, bag_topic in names.items():
            conns[logical] = None
            encs[logical] = (bag_topic, TOPIC_TYPES[logical],
                             _ENCODERS[TOPIC_TYPES[logical]])
        write = self._writer.write
        n = 0
        for logical, stamp, value in samples:
            conn = conns[logical]
            bag_topic, msgtype, enc = encs[logical]
            if conn is None:
                conn = conns[logical] = self.connection(bag_topic, msgtype)
            write(conn, stamp, enc(value))
            n += 1
        return n


def single_mcap(write: Any, out: Path) -> None:
    """Run ``write(bag_dir)`` into a temporary rosbag2 directory, keep only its ``.mcap``.

    The MCAP file carries the rosbag2 metadata record, so it stands alone.
    """
    if out.exists():
        raise HpcFoulError(f'bag output {out}: exists already; not overwriting')
    tmp = Path(tempfile.mkdtemp(prefix='.hpcfoul-bag-', dir=out.parent))
    try:
        bag_dir = tmp / out.stem
        write(bag_dir)
        shutil.move(str(bag_dir / f'{bag_dir.name}.mcap'), str(out))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


class OutputRecorder(_BagWriter):
    """Records the node's output topics to a rosbag2 bag (v9, MCAP storage).

    Openable by Foxglove, readable by rosbags ``AnyReader`` and mcap-ros2-support.
    Messages are buffered in chunks of about 1 MiB; :meth:`close` writes the
    summary and ``metadata.yaml`` (a bag whose recorder was killed is unindexed).

    Parameters
    ----------
    path : path-like
        The rosbag2 directory to create (must not exist).
    """

    def write(self, topic_name: str, msg_type: str, stamp_ns: int, msg: Any, *,
              transient_local: bool = False) -> None:
        """Record one message.

        Parameters
        ----------
        topic_name : str
            Topic as published (e.g. ``/diagnostics``, ``/fouling_node/hpc_efficiency``).
        msg_type : str
            ROS 2 type name, ``pkg/msg/Name``.
        stamp_ns : int
            Log time [ns] (node clock).
        msg : rclpy message or bytes
            The message (serialised here with ``rclpy.serialization``) or its CDR bytes.
        transient_local : bool
            Offered durability recorded for the topic (latched topics).
        """
        if isinstance(msg, (bytes, bytearray, memoryview)):
            data = bytes(msg)
        else:
            from rclpy.serialization import serialize_message
            data = serialize_message(msg)
        self.write_raw(topic_name, msg_type, stamp_ns, data, transient_local=transient_local)

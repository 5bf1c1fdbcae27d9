"""MCAP structure and chunk access, parsed with :mod:`struct` (no ROS, no mcap library).

:class:`McapFile` walks one file's records once (record headers read through a
small buffer; chunk bodies skipped), collecting schemas, channels, statistics and the
:class:`Segment` list: every chunk, and every run of top-level message records,
in file order. :func:`read_segment` then reads and decompresses one segment at a
time (``zstandard``/``lz4``; CRC checked when the chunk has one), so a reader holds
one chunk in memory, whatever the size of the bag.

Record layouts: the MCAP specification (https://mcap.dev/spec), opcodes 0x01-0x0F.
"""

from __future__ import annotations

import os
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

from ..core.errors import BagError, BagOSError

__all__ = [
    'MCAP_MAGIC',
    'MESSAGE_HEADER',
    'OPCODE_NAMES',
    'RECORD_HEADER',
    'FileReader',
    'McapFile',
    'Segment',
    'check_framing',
    'count_records',
    'decompress_segment',
    'read_segment',
    'read_string',
]

MCAP_MAGIC = b'\x89MCAP0\r\n'
#: opcode, record length.
RECORD_HEADER = struct.Struct('<BQ')
#: opcode, record length, channel id, sequence, log time (publish time follows).
MESSAGE_HEADER = struct.Struct('<BQHIQ')
_CHUNK = struct.Struct('<QQQI')      # start, end, uncompressed size, crc
_U16 = struct.Struct('<H')
_U32 = struct.Struct('<I')
_U64 = struct.Struct('<Q')
_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 1, 2, 3, 4, 5, 6
_OP_STATISTICS, _OP_DATA_END = 0x0B, 0x0F
#: Opcode -> record name (for messages).
OPCODE_NAMES = {1: 'header', 2: 'footer', 3: 'schema', 4: 'channel', 5: 'message', 6: 'chunk',
                7: 'message index', 8: 'chunk index', 9: 'attachment', 0x0A: 'attachment index',
                0x0B: 'statistics', 0x0C: 'metadata', 0x0D: 'metadata index',
                0x0E: 'summary offset', 0x0F: 'data end'}


@dataclass
class Segment:
    """A chunk (or a run of top-level message records) of one MCAP file, in file order.

    Attributes
    ----------
    file : Path
        The MCAP file.
    offset, length : int
        Byte offset and (compressed) length of the records [bytes]: the chunk's
        records field, or the top-level run.
    compression : str
        ``''``, ``'zstd'`` or ``'lz4'``.
    uncompressed_size : int
        Length of the records once decompressed [bytes].
    crc : int
        CRC-32 of the uncompressed records (0: none recorded).
    start_ns, end_ns : int
        Earliest and latest message log time in the segment [ns].
    """

    file: Path
    offset: int
    length: int
    compression: str
    uncompressed_size: int
    crc: int
    start_ns: int
    end_ns: int


class FileReader:
    """Positional reads of an open file through its (small) read buffer.

    The structure walk reads record headers this way instead of memory-mapping the
    file: a mapped page that is touched counts in the process's resident set, and
    the kernel maps pages around each touched one, so walking the headers of a
    large bag through ``mmap`` raised the peak RSS by about a fifth of the file size.
    """

    def __init__(self, fh: BinaryIO) -> None:
        self._fh = fh

    def read(self, pos: int, n: int) -> bytes:
        """Up to ``n`` bytes at file offset ``pos`` (fewer at the end of the file)."""
        self._fh.seek(pos)
        return self._fh.read(n)


def read_string(data: Any, pos: int) -> tuple[str, int]:
    """An MCAP string (uint32 length + UTF-8) at ``pos``; returns it and the end offset."""
    n = _U32.unpack_from(data, pos)[0]
    end = pos + 4 + n
    if end > len(data):
        raise struct.error('string overruns the buffer')
    return bytes(data[pos + 4:end]).decode('utf-8'), end


class McapFile:
    """Structure of one MCAP file: schemas, channels, segments, statistics.

    Parameters
    ----------
    path : Path
        The ``.mcap`` file. It must end with a footer and the closing magic.
    scan : bool
        False: leave the structure empty for a caller to fill (the salvage walk of
        :mod:`.salvage`, which accepts files without a footer).

    Attributes
    ----------
    schemas : dict
        schema id -> (name, encoding).
    channels : dict
        channel id -> (topic, schema id, message encoding).
    segments : list of Segment
        Chunks and top-level message runs in file order.
    message_count : int or None
        Messages per the statistics record (None: no summary statistics).
    channel_counts : dict
        channel id -> messages per the statistics record.
    has_summary : bool
        The file has a summary section.

    Raises
    ------
    BagOSError
        The file cannot be opened or mapped.
    BagError
        Not MCAP, truncated (no footer), or a record overruns the file.
    """

    def __init__(self, path: Path, *, scan: bool = True) -> None:
        self.path = Path(path)
        self.schemas: dict[int, tuple[str, str]] = {}
        self.channels: dict[int, tuple[str, int, str]] = {}
        self.segments: list[Segment] = []
        self.message_count: int | None = None
        self.channel_counts: dict[int, int] = {}
        self.has_summary = False
        if scan:
            self._scan()

    def corrupt(self, what: str) -> BagError:
        """The error for a corrupt record of this file."""
        return BagError(f'bag {self.path}: corrupt MCAP: {what}')

    def _scan(self) -> None:
        path = self.path
        try:
            with path.open('rb') as fh:
                size = os.fstat(fh.fileno()).st_size
                if size < 16:
                    raise BagError(f'bag {path}: not an MCAP file ({size} bytes)')
                self._walk(FileReader(fh), size)
        except OSError as err:
            raise BagOSError.wrap(f'bag {path}: cannot read ({err.strerror or err})',
                                  err) from err

    def _walk(self, rd: FileReader, size: int) -> None:
        path = self.path
        if rd.read(0, 8) != MCAP_MAGIC:
            raise BagError(f'bag {path}: not an MCAP file (bad magic)')
        if rd.read(size - 8, 8) != MCAP_MAGIC or size < 8 + 9 + 20 + 8:
            raise BagError(f'bag {path}: truncated MCAP (no footer; the recording was cut '
                           'off or not closed)')
        foot = size - 8 - 29
        footer = rd.read(foot, 17)
        if footer[0] != _OP_FOOTER:
            raise BagError(f'bag {path}: truncated MCAP (no footer record before the end '
                           'magic)')
        summary_start = _U64.unpack_from(footer, 9)[0]
        pos = 8
        data_end = summary_start if summary_start else foot
        run_start: int | None = None
        run_t0 = run_t1 = 0
        while pos < data_end:
            head = rd.read(pos, 23)  # record header, and a message's channel/sequence/time
            if len(head) < 9:
                raise self.corrupt(f'record header at byte {pos} runs past the end')
            op, length = RECORD_HEADER.unpack_from(head)
            body = pos + 9
            end = body + length
            if end > size or (op == 0 and pos > 8) or (op == _OP_MESSAGE and len(head) < 23):
                raise self.corrupt(f'record at byte {pos} (opcode 0x{op:02x}, {length} bytes) '
                                   f'runs past the end of the {size}-byte file')
            if op == _OP_MESSAGE:
                if run_start is None:
                    run_start, run_t0, run_t1 = pos, 2**63, 0
                t = _U64.unpack_from(head, 15)[0]
                run_t0, run_t1 = min(run_t0, t), max(run_t1, t)
            elif run_start is not None and op not in (_OP_SCHEMA, _OP_CHANNEL):
                self.segments.append(Segment(path, run_start, pos - run_start, '',
                                             pos - run_start, 0, run_t0, run_t1))
                run_start = None
            if op == _OP_CHUNK:
                self.segments.append(self.chunk_segment(rd.read(body, min(length, 4096)),
                                                        pos, length))
            elif op in (_OP_SCHEMA, _OP_CHANNEL):
                self.definition(op, rd.read(body, length), 0, length, at=pos)
            elif op == _OP_DATA_END:
                break
            pos = end
        if run_start is not None:
            self.segments.append(Segment(path, run_start, pos - run_start, '', pos - run_start,
                                         0, run_t0, run_t1))
        if summary_start:
            self.has_summary = True
            self._summary(rd.read(summary_start, foot - summary_start), summary_start)

    def chunk_segment(self, head: bytes, pos: int, length: int) -> Segment:
        """The :class:`Segment` of the chunk record at byte ``pos`` of the file.

        ``head``: the first bytes of the record body (at least its 40-byte header and
        compression name); ``length``: the record's body length [bytes].
        """
        try:
            t0, t1, usize, crc = _CHUNK.unpack_from(head)
            clen = _U32.unpack_from(head, 28)[0]
            if 40 + clen > min(length, len(head)):
                raise struct.error('compression name overruns the chunk header')
            comp = head[32:32 + clen].decode('ascii', 'replace')
            rlen = _U64.unpack_from(head, 32 + clen)[0]
        except struct.error as err:
            raise self.corrupt(f'chunk at byte {pos} has a malformed header ({err})') from err
        if 40 + clen + rlen > length:
            raise self.corrupt(f'chunk at byte {pos} holds {rlen} bytes of records in '
                               f'a {length}-byte record')
        return Segment(self.path, pos + 9 + 40 + clen, rlen, comp, usize, crc, t0, t1)

    def definition(self, op: int, data: Any, body: int, end: int, *,
                   at: int | None = None) -> None:
        """Record a schema (0x03) or channel (0x04) record whose body is ``data[body:end]``.

        ``at``: the record's file offset, for messages (default ``body - 9``).
        """
        where = body - 9 if at is None else at
        try:
            if op == _OP_SCHEMA:
                sid = _U16.unpack_from(data, body)[0]
                name, q = read_string(data, body + 2)
                enc, q = read_string(data, q)
                self.schemas[sid] = (name, enc)
            else:
                cid, sid = struct.unpack_from('<HH', data, body)
                topic, q = read_string(data, body + 4)
                enc, q = read_string(data, q)
                self.channels[cid] = (topic, sid, enc)
        except (struct.error, UnicodeDecodeError) as err:
            raise self.corrupt(f'bad schema/channel record at byte {where}') from err
        if q > end:
            raise self.corrupt(f'schema/channel record at byte {where} overruns itself')

    def _summary(self, data: bytes, base: int) -> None:
        pos, foot = 0, len(data)
        while pos < foot:
            if pos + 9 > foot:
                raise self.corrupt(f'summary record at byte {base + pos} runs into the footer')
            op, length = RECORD_HEADER.unpack_from(data, pos)
            body, end = pos + 9, pos + 9 + length
            if end > foot:
                raise self.corrupt(f'summary record at byte {base + pos} runs into the footer')
            if op in (_OP_SCHEMA, _OP_CHANNEL):
                self.definition(op, data, body, end, at=base + pos)
            elif op == _OP_STATISTICS:
                self.message_count = _U64.unpack_from(data, body)[0]
                n = _U32.unpack_from(data, body + 42)[0]
                q = body + 46
                for _ in range(n // 10):
                    cid, c = struct.unpack_from('<HQ', data, q)
                    self.channel_counts[cid] = c
                    q += 10
            pos = end

    def load_chunk_channels(self) -> None:
        """Collect schema/channel records kept only inside chunks (files without summary)."""
        with self.path.open('rb') as fh:
            for seg in self.segments:
                buf = read_segment(fh, seg)
                pos, n = 0, len(buf)
                while pos + 9 <= n:
                    op, length = RECORD_HEADER.unpack_from(buf, pos)
                    if op in (_OP_SCHEMA, _OP_CHANNEL):
                        self.definition(op, buf, pos + 9, pos + 9 + length)
                    pos += 9 + length

    def topic_types(self) -> dict[int, tuple[str, str, str]]:
        """channel id -> (topic, message type, message encoding)."""
        out = {}
        for cid, (topic, sid, enc) in self.channels.items():
            out[cid] = (topic, self.schemas.get(sid, ('', ''))[0], enc)
        return out


def decompress_segment(seg: Segment, raw: bytes) -> bytes:
    """The records of ``seg`` from its raw bytes, decompressed and CRC-checked.

    Raises
    ------
    BagError
        Unsupported compression, decompression failure, size or CRC mismatch.
    """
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
            raise BagError(f'bag {seg.file}: unsupported chunk compression {comp!r} '
                           '(supported: none, zstd, lz4)')
    except BagError:
        raise
    except Exception as err:  # noqa: BLE001 - any decompressor failure means corruption
        raise BagError(f'bag {seg.file}: corrupt MCAP: chunk at byte {seg.offset} does not '
                       f'decompress ({err})') from err
    if len(out) != seg.uncompressed_size:
        raise BagError(f'bag {seg.file}: corrupt MCAP: chunk at byte {seg.offset} has '
                       f'{len(out)} bytes, its header says {seg.uncompressed_size}')
    if seg.crc and zlib.crc32(out) != seg.crc:
        raise BagError(f'bag {seg.file}: corrupt MCAP: chunk at byte {seg.offset} fails its '
                       'CRC check')
    return out


def read_segment(fh: BinaryIO, seg: Segment) -> bytes:
    """Read ``seg`` from the open file ``fh`` and return its decompressed records.

    Raises
    ------
    BagOSError
        The read failed.
    BagError
        The file ends inside the segment, or :func:`decompress_segment` fails.
    """
    try:
        fh.seek(seg.offset)
        raw = fh.read(seg.length)
    except OSError as err:
        raise BagOSError.wrap(f'bag {seg.file}: cannot read ({err.strerror or err})',
                              err) from err
    if len(raw) != seg.length:
        raise BagError(f'bag {seg.file}: truncated MCAP: chunk at byte {seg.offset}')
    return decompress_segment(seg, raw)


def count_records(seg: Segment, buf: bytes) -> int:
    """Walk the record framing of one segment's records; return its number of messages.

    Raises
    ------
    BagError
        A record that is not schema/channel/message, or one that overruns the segment.
    """
    unpack_rec = RECORD_HEADER.unpack_from
    pos, n, count = 0, len(buf), 0
    try:
        while pos < n:
            op, length = unpack_rec(buf, pos)
            if op == _OP_MESSAGE:
                count += 1
            elif op != _OP_SCHEMA and op != _OP_CHANNEL:
                break
            pos += 9 + length
    except struct.error:
        pass
    if pos != n:
        raise BagError(f'bag {seg.file}: corrupt MCAP: bad record framing at byte {pos} of '
                       f'the chunk at byte {seg.offset}')
    return count


def check_framing(mf: McapFile) -> int:
    """Read every segment of a file, check framing and statistics; return its messages."""
    count = 0
    try:
        fh = mf.path.open('rb')
    except OSError as err:
        raise BagOSError.wrap(f'bag {mf.path}: cannot read ({err.strerror or err})',
                              err) from err
    with fh:
        for seg in mf.segments:
            count += count_records(seg, read_segment(fh, seg))
    if mf.message_count is not None and count != mf.message_count:
        raise BagError(f'bag {mf.path}: corrupt MCAP: {count} message records, its '
                       f'statistics say {mf.message_count}')
    return count

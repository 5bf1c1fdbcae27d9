"""Salvage of a cut-off MCAP recording: every complete, verifiable chunk before the cut.

A recorder killed by a power loss leaves an MCAP file without its summary, footer
and closing magic, often ending inside a chunk. :func:`salvage_mcap` walks such a
file from its start, record by record, and keeps what can be verified:

- a record is kept only if it lies whole inside the file (record framing);
- a chunk is kept only if it decompresses to its stated size, matches its CRC-32
  when it has one, and its inner records frame exactly (schema, channel and message
  records only, each whole);
- top-level message records (unchunked files) are kept while they are whole.

The walk stops at the first record that fails, so what is kept is a prefix of the
recording (a cursor position into it stays meaningful when a longer copy of the
same recording is replayed later). The :class:`SalvageReport` says what was
recovered (messages, log-time span) and what was lost (bytes from where, the log
time the lost chunk started at, why).
"""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..core.errors import BagError, BagOSError
from .mcap_reader import (
    MCAP_MAGIC,
    MESSAGE_HEADER,
    OPCODE_NAMES,
    RECORD_HEADER,
    FileReader,
    McapFile,
    Segment,
    decompress_segment,
)

__all__ = ['FileSalvage', 'SalvageReport', 'merge_salvage', 'salvage_mcap']

_U64 = struct.Struct('<Q')
_MSG_MIN = MESSAGE_HEADER.size - 9 + 8   # channel, sequence, log time, publish time


@dataclass(frozen=True)
class FileSalvage:
    """What the salvage walk kept of one MCAP file.

    Attributes
    ----------
    path : Path
        The file.
    size : int
        File size [bytes].
    complete : bool
        The data section was whole (the walk reached its data-end record): nothing lost.
    messages : int
        Message records kept.
    span_ns : tuple of int or None
        (first, last) log time of the kept messages [ns]; None if none was kept.
    chunks : int
        Chunks kept.
    stop_byte : int
        Offset where the walk stopped: the first record not kept [bytes].
    lost_from_log_time_ns : int or None
        Start log time of the chunk that was lost at the cut, when its header survived [ns].
    reason : str or None
        Why the walk stopped before the data end (None when ``complete``).
    """

    path: Path
    size: int
    complete: bool
    messages: int
    span_ns: tuple[int, int] | None
    chunks: int
    stop_byte: int
    lost_from_log_time_ns: int | None
    reason: str | None


@dataclass(frozen=True)
class SalvageReport:
    """What a salvaged replay recovered from a bag and what it lost.

    Attributes
    ----------
    bag : str
        The bag path.
    complete : bool
        Every file was whole: the salvage dropped nothing.
    messages_recovered : int
        Message records (all topics) in the kept chunks.
    span_ns : tuple of int or None
        (first, last) log time recovered [ns].
    chunks_recovered : int
        Chunks kept.
    bytes_lost : int
        Bytes after the last kept record of each file (the cut-off tail) [bytes].
    lost_from_byte : int or None
        Offset of the first byte not kept (the first file that lost anything).
    lost_from_log_time_ns : int or None
        Start log time of the lost chunk, when its header survived [ns].
    reason : str or None
        Why the tail was not kept (None when ``complete``).
    """

    bag: str
    complete: bool
    messages_recovered: int
    span_ns: tuple[int, int] | None
    chunks_recovered: int
    bytes_lost: int
    lost_from_byte: int | None
    lost_from_log_time_ns: int | None
    reason: str | None

    def to_dict(self) -> dict[str, Any]:
        """JSON form (the ``salvage`` key of ``hpcfoul replay --salvage --json``)."""
        return {'complete': self.complete, 'messages_recovered': self.messages_recovered,
                'span_ns': None if self.span_ns is None else list(self.span_ns),
                'chunks_recovered': self.chunks_recovered,
                'lost': {'bytes': self.bytes_lost, 'from_byte': self.lost_from_byte,
                         'from_log_time_ns': self.lost_from_log_time_ns,
                         'reason': self.reason}}

    def summary(self) -> str:
        """One line for logs and diagnostics."""
        if self.complete:
            return f'salvage: bag complete, {self.messages_recovered} messages'
        span = ('no messages' if self.span_ns is None else
                f'log time {self.span_ns[0]}..{self.span_ns[1]} ns')
        return (f'salvage: recovered {self.messages_recovered} messages in '
                f'{self.chunks_recovered} chunks ({span}); lost {self.bytes_lost} bytes from '
                f'byte {self.lost_from_byte}: {self.reason}')


def merge_salvage(bag: Path, files: list[FileSalvage]) -> SalvageReport:
    """One :class:`SalvageReport` over the files of a bag."""
    spans = [f.span_ns for f in files if f.span_ns is not None]
    lost = [f for f in files if not f.complete]
    first = lost[0] if lost else None
    reason = None
    if lost:
        reason = '; '.join(f'{f.path.name}: {f.reason}' for f in lost) if len(files) > 1 \
            else first.reason
    return SalvageReport(
        str(bag), not lost, sum(f.messages for f in files),
        (min(s[0] for s in spans), max(s[1] for s in spans)) if spans else None,
        sum(f.chunks for f in files), sum(f.size - f.stop_byte for f in lost),
        None if first is None else first.stop_byte,
        None if first is None else first.lost_from_log_time_ns, reason)


def _chunk_records(mf: McapFile, seg: Segment, buf: bytes) -> tuple[int, int, int]:
    """Frame a chunk's records exactly; collect definitions; (messages, t_min, t_max)."""
    unpack_rec = RECORD_HEADER.unpack_from
    unpack_msg = MESSAGE_HEADER.unpack_from
    pos, n, count = 0, len(buf), 0
    t_min, t_max = 2**64, -1
    while pos < n:
        if pos + 9 > n:
            raise BagError(f'record header at byte {pos} of the chunk is cut')
        op, length = unpack_rec(buf, pos)
        end = pos + 9 + length
        if end > n or op not in (3, 4, 5) or (op == 5 and length < _MSG_MIN):
            raise BagError(f'bad record (opcode 0x{op:02x}, {length} bytes) at byte {pos} of '
                           'the chunk')
        if op == 5:
            t = unpack_msg(buf, pos)[4]
            t_min, t_max = min(t_min, t), max(t_max, t)
            count += 1
        else:
            mf.definition(op, buf, pos + 9, end)
        pos = end
    return count, t_min, t_max


def salvage_mcap(path: Path) -> tuple[McapFile, FileSalvage]:
    """Walk an MCAP file, complete or cut off, keeping its verifiable prefix.

    Returns
    -------
    tuple
        The :class:`McapFile` structure of the kept part (segments, schemas,
        channels; no statistics, so no count check) and its :class:`FileSalvage`.

    Raises
    ------
    BagOSError
        The file cannot be read.
    BagError
        Not an MCAP file (bad or missing magic).
    """
    path = Path(path)
    try:
        with path.open('rb') as fh:
            size = os.fstat(fh.fileno()).st_size
            rd = FileReader(fh)
            if size < 8 or rd.read(0, 8) != MCAP_MAGIC:
                raise BagError(f'bag {path}: not an MCAP file (bad magic)')
            return _walk(path, rd, size)
    except OSError as err:
        raise BagOSError.wrap(f'bag {path}: cannot read ({err.strerror or err})', err) from err


def _walk(path: Path, rd: FileReader, size: int) -> tuple[McapFile, FileSalvage]:
    mf = McapFile(path, scan=False)
    pos = 8
    messages = chunks = 0
    t_min, t_max = 2**64, -1
    run_start: int | None = None
    run_t0 = run_t1 = 0
    lost_t: int | None = None
    complete = False
    reason: str | None = None

    def close_run(at: int) -> None:
        nonlocal run_start
        if run_start is not None:
            mf.segments.append(Segment(path, run_start, at - run_start, '', at - run_start, 0,
                                       run_t0, run_t1))
            run_start = None

    while True:
        if pos == size:
            reason = f'the file ends at byte {size}, between records, before its data end'
            break
        head = rd.read(pos, 23)  # record header, and a message's channel/sequence/time
        if len(head) < 9:
            reason = f'cut inside the record header at byte {pos}'
            break
        op, length = RECORD_HEADER.unpack_from(head)
        body, end = pos + 9, pos + 9 + length
        name = OPCODE_NAMES.get(op, f'0x{op:02x}')
        if op == 0 or (op == 1 and pos != 8):
            reason = f'corrupt record (opcode 0x{op:02x}) at byte {pos}'
            break
        if end > size:
            if op == 6 and len(head) >= 17:
                lost_t = _U64.unpack_from(head, 9)[0]
            reason = (f'cut inside the {name} record at byte {pos} ({size - pos} of its '
                      f'{9 + length} bytes present)')
            break
        if op == 5:
            if length < _MSG_MIN:
                reason = f'corrupt message record at byte {pos}'
                break
            t = _U64.unpack_from(head, 15)[0]
            if run_start is None:
                run_start, run_t0, run_t1 = pos, t, t
            run_t0, run_t1 = min(run_t0, t), max(run_t1, t)
            t_min, t_max = min(t_min, t), max(t_max, t)
            messages += 1
        elif op not in (3, 4):
            close_run(pos)
        try:
            if op == 6:
                if len(head) >= 17:
                    lost_t = _U64.unpack_from(head, 9)[0]
                seg = mf.chunk_segment(rd.read(body, min(length, 4096)), pos, length)
                buf = decompress_segment(seg, rd.read(seg.offset, seg.length))
                n, c0, c1 = _chunk_records(mf, seg, buf)
                del buf
                mf.segments.append(Segment(path, seg.offset, seg.length, seg.compression,
                                           seg.uncompressed_size, seg.crc,
                                           min(c0, seg.start_ns), max(c1, seg.end_ns)))
                lost_t = None
                messages += n
                chunks += 1
                if n:
                    t_min, t_max = min(t_min, c0), max(t_max, c1)
            elif op in (3, 4):
                mf.definition(op, rd.read(body, length), 0, length, at=pos)
        except (BagError, struct.error) as err:
            reason = f'the {name} record at byte {pos} fails verification ({err})'
            break
        if op in (2, 0x0F):
            complete = True
            break
        pos = end
    close_run(pos)
    if complete:
        stop, reason, lost_t = size, None, None
    else:
        stop = pos
    span = (t_min, t_max) if t_max >= 0 else None
    return mf, FileSalvage(path, size, complete, messages, span, chunks, stop, lost_t, reason)

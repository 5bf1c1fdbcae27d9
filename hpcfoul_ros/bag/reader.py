"""Flight-bag samples without ROS: the MCAP fast path, checks, topics.

:func:`iter_bag_samples` reads a rosbag2 directory (``metadata.yaml`` + MCAP
storage) or a single ``.mcap`` file directly -- records walked by
:mod:`.mcap_reader`, one chunk in memory at a time -- and decodes the fixed CDR
layouts of std_msgs ``String``/``Float64``/``Float32`` in place (:mod:`.cdr`), so the
per-message cost is little more than the file read. Other storages (``sqlite3``,
file-compressed bags) go through rosbags (:mod:`.rosbags_reader`).
"""

from __future__ import annotations

import heapq
import os
import struct
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

from ..core.errors import BagError, BagOSError
from .cdr import CDR_LE, F32_LE, F64_LE, KIND_FLOAT32, KIND_FLOAT64, STR_LE, decode_payload
from .identity import bag_identity, files_identity
from .layout import BagFiles, resolve_bag
from .mcap_reader import (
    MESSAGE_HEADER,
    RECORD_HEADER,
    McapFile,
    Segment,
    check_framing,
    read_segment,
)
from .rosbags_reader import rosbags_samples
from .salvage import SalvageReport, merge_salvage, salvage_mcap
from .topics import DEFAULT_TOPIC_MAP, BagTopic, check_topics

__all__ = ['FlightBag', 'bag_topics', 'check_bag', 'iter_bag_samples', 'mcap_structures',
           'open_bag', 'segment_items']


def mcap_structures(bag: BagFiles) -> tuple[list[McapFile], dict[str, tuple[str, str]]]:
    """Structure of each MCAP file of ``bag`` and its topics (name -> (type, encoding))."""
    structures = [McapFile(f) for f in bag.files]
    for mf in structures:
        if not mf.channels:
            mf.load_chunk_channels()
    return structures, _found_topics(structures)


def _found_topics(structures: list[McapFile]) -> dict[str, tuple[str, str]]:
    found: dict[str, tuple[str, str]] = {}
    for mf in structures:
        for topic, msgtype, enc in mf.topic_types().values():
            found.setdefault(topic, (msgtype, enc))
    return found


def segment_items(seg: Segment, buf: bytes, wanted: dict[int, tuple[str, int]],
                  ) -> tuple[list[tuple[int, str, object]], bool, int]:
    """Decode the wanted messages of one segment's records.

    Parameters
    ----------
    seg : Segment
        The segment (for messages).
    buf : bytes
        Its decompressed records (:func:`~.mcap_reader.read_segment`).
    wanted : dict
        channel id -> (logical topic, CDR kind).

    Returns
    -------
    tuple
        ``(items, ordered, records)``: ``(log_time_ns, logical_topic, value)`` in
        file order, whether they are in log-time order, and the message records seen.
    """
    items: list[tuple[int, str, object]] = []
    append = items.append
    unpack_msg = MESSAGE_HEADER.unpack_from
    unpack_rec = RECORD_HEADER.unpack_from
    f64 = F64_LE.unpack_from
    f32 = F32_LE.unpack_from
    st = STR_LE.unpack_from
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
            raise BagError(
                f'bag {seg.file}: corrupt MCAP: bad record (opcode 0x{op:02x}, {length} bytes) '
                f'at byte {pos} of the chunk at byte {seg.offset}')
        if op == 0x05:
            count += 1
            ent = get(cid)
            if ent is not None:
                p = pos + 31
                topic, kind = ent
                try:
                    if kind == KIND_FLOAT64:
                        enc, value = f64(buf, p)
                        if enc != CDR_LE or end - p < 12:
                            value = decode_payload(kind, buf, p, end)
                    elif kind == KIND_FLOAT32:
                        enc, value = f32(buf, p)
                        if enc != CDR_LE or end - p < 8:
                            value = decode_payload(kind, buf, p, end)
                    else:
                        enc, k = st(buf, p)
                        if enc == CDR_LE and 1 <= k <= end - p - 8:
                            value = buf[p + 8:p + 7 + k].decode()
                        else:
                            value = decode_payload(kind, buf, p, end)
                except (ValueError, struct.error) as err:
                    raise BagError(
                        f'bag {seg.file}: corrupt message on {topic} at log time {t} ns '
                        f'({err})') from err
                if t < last:
                    ordered = False
                last = t
                append((t, topic, value))
        pos = end
    return items, ordered, count


def _stamp(item: tuple[int, str, object]) -> int:
    return item[0]


def _mcap_samples(structures: list[McapFile], wanted_by_file: list[dict[int, tuple[str, int]]],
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
                try:
                    fh = handles[seg.file] = seg.file.open('rb')
                except OSError as err:
                    raise BagOSError.wrap(f'bag {seg.file}: cannot read '
                                          f'({err.strerror or err})', err) from err
            items, ordered, count = segment_items(seg, read_segment(fh, seg),
                                                  wanted_by_file[fi])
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
    check_totals(structures, totals)


def check_totals(structures: list[McapFile], totals: list[int]) -> None:
    """Raise :class:`BagError` if a file's message records read differ from its statistics."""
    for mf, total in zip(structures, totals):
        if mf.message_count is not None and total != mf.message_count:
            raise BagError(f'bag {mf.path}: corrupt MCAP: {total} message records read, '
                           f'its statistics say {mf.message_count}')


class FlightBag:
    """A flight bag opened for replay: structure and topics checked, samples on demand.

    Built by :func:`open_bag`; iterate it (or call :meth:`samples`) for the
    ``(logical_topic, log_time_ns, value)`` samples, once.

    Attributes
    ----------
    path : Path
        The bag as given.
    salvage : SalvageReport or None
        With ``salvage=True``: what was recovered and what was lost; else None.
    structures : list of McapFile or None
        The MCAP files (None for a bag read through rosbags).
    wanted_by_file : list of dict or None
        Per file: channel id -> (logical topic, CDR kind) of the replayed topics.
    """

    def __init__(self, bag: BagFiles, samples: Iterator[tuple[str, int, object]],
                 message_count: int | None, salvage: SalvageReport | None,
                 structures: list[McapFile] | None = None,
                 wanted_by_file: list[dict[int, tuple[str, int]]] | None = None) -> None:
        self.path = bag.root
        self.salvage = salvage
        self.structures = structures
        self.wanted_by_file = wanted_by_file
        self._bag = bag
        self._samples = samples
        self._count = message_count

    def samples(self) -> Iterator[tuple[str, int, object]]:
        """The samples in log-time order (see :func:`iter_bag_samples`)."""
        return self._samples

    def __iter__(self) -> Iterator[tuple[str, int, object]]:
        return self._samples

    def identity(self) -> dict[str, Any]:
        """:func:`~.identity.bag_identity` of the bag; a salvaged cut-off bag's
        ``message_count`` is the number of messages recovered."""
        if self.salvage is not None and not self.salvage.complete:
            return files_identity(self._bag, self.salvage.messages_recovered)
        return bag_identity(self.path)


def open_bag(path: str | os.PathLike[str], topic_map: Mapping[str, str] | None = None,
             *, check: bool = True, salvage: bool = False) -> FlightBag:
    """Open a flight bag for replay; the API the replay driver, CLI and node use.

    Parameters
    ----------
    path : path-like
        rosbag2 directory (``metadata.yaml`` + storage) or a single ``.mcap`` file.
    topic_map : mapping, optional
        Bag topic name -> logical topic (flight_phase, altitude, n1, mach, airport);
        default: each logical topic under its own name. Leading ``/`` are ignored.
    check : bool
        Check every chunk before the first sample (see :func:`iter_bag_samples`).
    salvage : bool
        Accept a cut-off MCAP recording (no footer or summary, e.g. after a power
        loss; a rosbag2 directory or a single file): replay it up to its last
        complete, verifiable chunk (:mod:`.salvage`: record framing, decompression,
        CRC when present) and report in :attr:`FlightBag.salvage` how many messages
        and what log-time span were recovered and what was lost. The kept part is a
        prefix of the recording. Without it such a bag is refused (:class:`BagError`,
        ``truncated MCAP``). MCAP storage only.

    Raises
    ------
    BagOSError, BagError
        As :func:`iter_bag_samples`; with ``salvage``, also when nothing can be
        salvaged (no channel definition or required topic before the cut).
    """
    topic_map = DEFAULT_TOPIC_MAP if topic_map is None else topic_map
    bag = resolve_bag(path)
    if not bag.fast:
        if salvage:
            raise BagError(f'bag {bag.root}: salvage reads MCAP storage only (this bag is '
                           f'{bag.storage}, compression '
                           f'{(bag.metadata or {}).get("compression_mode") or "none"})')
        return FlightBag(bag, rosbags_samples(bag, topic_map), None, None)
    report = None
    if salvage:
        walked = [salvage_mcap(f) for f in bag.files]
        report = merge_salvage(bag.root, [w[1] for w in walked])
        structures = [w[0] for w in walked]
        found = _found_topics(structures)
        if not found:
            raise BagError(f'bag {bag.root}: nothing to salvage: no channel is defined before '
                           f'the cut ({report.reason})')
        check = False  # every kept chunk was verified by the salvage walk
    else:
        structures, found = mcap_structures(bag)
    try:
        wanted = check_topics(bag.root, found, topic_map)
    except BagError as err:
        if report is None:
            raise
        raise BagError(f'{err} (salvage: {report.summary()})') from err
    per_file = [{cid: wanted[topic] for cid, (topic, _t, _e) in mf.topic_types().items()
                 if topic in wanted} for mf in structures]
    if check:
        for mf in structures:
            check_framing(mf)
    count = None if report is None else report.messages_recovered
    return FlightBag(bag, _mcap_samples(structures, per_file), count, report, structures,
                     per_file)


def iter_bag_samples(path: str | os.PathLike[str], topic_map: Mapping[str, str] | None = None,
                     *, check: bool = True, salvage: bool = False,
                     ) -> Iterator[tuple[str, int, object]]:
    """Samples of a flight bag as ``(logical_topic, log_time_ns, value)`` in log-time order.

    Parameters
    ----------
    path, topic_map
        The bag and its topic map, as for :func:`open_bag`.
    check : bool
        Before the first sample, read every chunk and check its framing (and CRC,
        and the message count against the MCAP statistics), as :func:`check_bag`, so
        corruption deep in the file is raised before anything was consumed. Costs
        about a quarter of a replay; ``False`` defers each chunk's check to its turn.
    salvage : bool
        Replay a cut-off MCAP up to its last complete, verifiable chunk (see
        :func:`open_bag`, which also returns the salvage report).

    Yields
    ------
    tuple
        Logical topic, log time [ns], value (str for String, float for Float64/32).
        Messages with equal log times keep their file order.

    Raises
    ------
    BagOSError
        The bag or one of its files is missing or unreadable (also an :class:`OSError`).
    BagError
        Unknown storage, truncated or corrupt MCAP, required topics (flight_phase,
        altitude, n1) missing, wrong message types: raised by this call, before any
        sample is yielded (with ``check=False`` corruption inside a chunk is raised
        when that chunk is reached). A payload that decodes to nonsense without
        breaking the framing (e.g. an invalid UTF-8 string) is raised when reached.
    """
    return open_bag(path, topic_map, check=check, salvage=salvage).samples()


def check_bag(path: str | os.PathLike[str], topic_map: Mapping[str, str] | None = None,
              ) -> dict[str, Any]:
    """Fully check a bag before replaying it; raise :class:`BagError` if unreadable.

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
    bag = resolve_bag(path)
    if not bag.fast:
        n = 0
        for _ in rosbags_samples(bag, topic_map):
            n += 1
        return {'messages': n, 'topics': {}}
    structures, found = mcap_structures(bag)
    wanted = check_topics(bag.root, found, topic_map)
    total = sum(check_framing(mf) for mf in structures)
    return {'messages': total, 'topics': {k: v[0] for k, v in wanted.items()}}


def bag_topics(path: str | os.PathLike[str]) -> list[BagTopic]:
    """Topics of a bag with their types and message counts (MCAP statistics)."""
    bag = resolve_bag(path)
    if not bag.fast:
        info = bag.metadata or {}
        return [BagTopic(t['topic_metadata']['name'], t['topic_metadata']['type'],
                         t.get('message_count'),
                         t['topic_metadata'].get('serialization_format', 'cdr'))
                for t in info.get('topics_with_message_count', [])]
    counts: dict[str, int | None] = {}
    types: dict[str, tuple[str, str]] = {}
    structures, _found = mcap_structures(bag)
    for mf in structures:
        for cid, (topic, msgtype, enc) in mf.topic_types().items():
            types.setdefault(topic, (msgtype, enc))
            c = mf.channel_counts.get(cid) if mf.channel_counts else None
            prev = counts.get(topic, 0)
            counts[topic] = None if c is None or prev is None else prev + c
    return [BagTopic(t, types[t][0], counts[t], types[t][1]) for t in sorted(types)]

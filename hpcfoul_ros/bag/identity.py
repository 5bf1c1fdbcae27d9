"""Bag identity and the replay cursor: which samples of a bag a resumed state has seen.

:func:`bag_identity` names a recording by content (sizes and hashes of the first
and last 64 KiB of each storage file, metadata hash, message count), so the same
recording is recognised wherever it lies; :class:`ReplayCursor` applies the resume
rule of the node's bag replay and ``hpcfoul replay``.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Iterable, Iterator, Mapping
from typing import Any

import numpy as np

from ..core.errors import BagOSError
from .layout import BagFiles, resolve_bag
from .mcap_reader import McapFile

__all__ = ['ReplayCursor', 'bag_identity', 'files_identity']


def bag_identity(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Identity of a bag for replay-resume bookkeeping (cheap: no full read).

    Returns
    -------
    dict
        ``path`` (resolved), ``files`` (name, size, SHA-256 of the first and last
        64 KiB), ``metadata_sha256`` (or None), ``message_count`` (metadata or MCAP
        statistics; None if unknown) and ``digest``, a SHA-256 over all of that
        except the path -- equal digests mean the same recording, wherever it lies.

    Raises
    ------
    BagError
        As :class:`~.mcap_reader.McapFile` (e.g. a cut-off file: use
        :meth:`~.reader.FlightBag.identity` of a salvaged bag instead).
    """
    bag = resolve_bag(path)
    count = None
    if bag.metadata is not None:
        count = bag.metadata.get('message_count')
    elif bag.fast:
        count = sum((McapFile(f).message_count or 0) for f in bag.files) or None
    return files_identity(bag, count)


def files_identity(bag: BagFiles, message_count: int | None) -> dict[str, Any]:
    """:func:`bag_identity` of resolved bag files with a known ``message_count``."""
    files = []
    meta_hash = None
    try:
        if bag.metadata is not None:
            meta_hash = hashlib.sha256((bag.root / 'metadata.yaml').read_bytes()).hexdigest()
        for f in bag.files:
            size = f.stat().st_size
            with f.open('rb') as fh:
                head = fh.read(65536)
                fh.seek(max(0, size - 65536))
                tail = fh.read(65536)
            files.append({'name': f.name, 'size': size,
                          'head_sha256': hashlib.sha256(head).hexdigest(),
                          'tail_sha256': hashlib.sha256(tail).hexdigest()})
    except OSError as err:
        raise BagOSError.wrap(f'bag {bag.root}: cannot read ({err.strerror or err})',
                              err) from err
    ident = {'files': files, 'metadata_sha256': meta_hash, 'message_count': message_count}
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

    def skip_prefix(self, stamps_ns: Any) -> int:
        """Pass a chunk of time-ordered samples; return how many leading ones are skipped.

        The same rule as :meth:`samples` on a chunk's log times [ns] (non-decreasing, so
        what is skipped is a prefix); afterwards :attr:`position` counts the whole chunk
        (pass ``position`` to :meth:`record` for a point inside it).
        """
        stamps = np.asarray(stamps_ns)
        n = int(stamps.size)
        first = min(max(self.skip_count - self.position, 0), n)
        until, before = self.skip_until_ns, self.skip_before_ns
        if n and until is not None and (until >= 0 or stamps.dtype != np.uint64):
            first = max(first, int(np.searchsorted(stamps, stamps.dtype.type(until),
                                                   side='right')))
        if n and before is not None and (before >= 0 or stamps.dtype != np.uint64):
            first = max(first, int(np.searchsorted(stamps, stamps.dtype.type(before),
                                                   side='left')))
        self.position += n
        self.skipped += first
        return first

    def record(self, complete: bool, last_stamp_ns: int | None,
               position: int | None = None) -> dict[str, Any]:
        """The state file's ``replay`` record at the current position (or ``position``).

        ``last_stamp_ns`` is the tracker's last sample time [ns] (kept for reference).
        """
        return {'bag': self.ident['path'], 'digest': self.ident['digest'],
                'message_count': self.ident.get('message_count'),
                'consumed': self.position if position is None else position,
                'last_stamp_ns': last_stamp_ns,
                'complete': bool(complete)}


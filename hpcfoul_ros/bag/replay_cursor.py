"""The replay position of one recording against a stored state: the resume / skip rule.

:class:`ReplayCursor` is the one rule (used by :class:`hpcfoul_ros.bag.replay.ReplayDriver`
for the node's ``bag:=`` replay, ``hpcfoul replay`` and the fleet). In short: the same
recording as the stored record (equal digest) resumes by count; any other recording (a
re-recorded, repaired or salvaged copy of the same flights, a bag overlapping live data)
skips what the state has already absorbed by time: everything before the last absorbed
instant, and at that instant as many samples as were absorbed there. So no flight is ever
counted twice. The recording's identity is :func:`hpcfoul_ros.bag.bag_identity`.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from typing import Any

import numpy as np

__all__ = ['ReplayCursor', 'Sample']

Sample = tuple[str, int, Any]


class ReplayCursor:
    """Replay position of one recording against a stored state: what to skip, what to record.

    Resume rule (the node's ``bag:=`` replay, ``hpcfoul replay --state-file``, the fleet):

    * the state's ``replay`` record names this very recording (same identity digest): the
      first ``consumed`` samples were applied already and are skipped by count -- exact,
      even inside a group of samples with one time stamp (samples older than the state's
      last sample, e.g. after live data, are skipped too);
    * otherwise (another recording, a live state or no state): what the state absorbed
      is skipped by time. If the stored record still describes the state (its
      ``last_stamp_ns`` is the tracker's), samples before its ``tail_stamp_ns`` are skipped
      and, at that instant, the first ``tail_count`` (samples of one instant keep their
      recorded order), so a repaired or re-recorded copy of a salvaged recording continues
      exactly where the salvage stopped, even when the cut split an instant. Without such a
      record (live data came last, or an old state file) samples stamped at or before the
      tracker's last sample are skipped (messages of that instant were absorbed with it).
      A recording that overlaps what the state saw, fully or in part, thus adds only what
      is new and no flight is counted twice.

    Skipped samples are not submitted, so they are neither integrated nor counted as
    rejected. Within a time-ordered source the skipped samples are always a prefix.

    Parameters
    ----------
    ident : mapping or None
        Identity of the recording (``digest``, ``path``, optional ``message_count``).
    stored : mapping or None
        The ``replay`` record of the state being resumed.
    last_stamp_ns : int or None
        The resumed tracker's last accepted sample time [ns].
    """

    def __init__(self, ident: Mapping[str, Any] | None, stored: Mapping[str, Any] | None,
                 last_stamp_ns: int | None) -> None:
        self.ident = dict(ident or {})
        stored = stored if isinstance(stored, Mapping) else {}
        consumed = stored.get('consumed')
        digest = self.ident.get('digest')
        self.same_bag = (digest is not None and stored.get('digest') == digest
                         and _count(consumed))
        self.skip_count = int(consumed) if self.same_bag else 0
        # same bag: also skip anything older than the state (e.g. live data came after)
        self.skip_before_ns = last_stamp_ns if self.same_bag else None
        self.skip_until_ns: int | None = None  # skip stamp <= this
        self.tail_stamp_ns: int | None = None  # other bag: skip stamp < this, ...
        self.tail_skip = 0  # ... and this many at it
        if not self.same_bag and last_stamp_ns is not None:
            tail, count = stored.get('tail_stamp_ns'), stored.get('tail_count')
            if (stored.get('last_stamp_ns') == last_stamp_ns and _count(tail) and _count(count)
                    and tail >= last_stamp_ns):
                self.tail_stamp_ns, self.tail_skip = int(tail), int(count)
            else:
                self.skip_until_ns = last_stamp_ns
        self.position = 0  # samples consumed (applied or skipped) so far
        self.skipped = 0
        self._tail = (None, 0) if self.tail_stamp_ns is None else (self.tail_stamp_ns, 0)

    @property
    def tail(self) -> tuple[int | None, int]:
        """The last instant passed [ns] and how many samples of it were passed."""
        return self._tail

    def _skip(self, stamp: int) -> bool:
        if self.position < self.skip_count:
            return True
        if self.skip_until_ns is not None and stamp <= self.skip_until_ns:
            return True
        if self.skip_before_ns is not None and stamp < self.skip_before_ns:
            return True
        tail = self.tail_stamp_ns
        if tail is not None:
            if stamp < tail:
                return True
            if stamp == tail:
                seen = self._tail[1] if self._tail[0] == tail else 0
                if seen < self.tail_skip:
                    return True
            self.tail_stamp_ns = None  # past the absorbed prefix
        return False

    def _passed(self, stamp: int) -> None:
        self.position += 1
        last, n = self._tail
        self._tail = (stamp, n + 1) if stamp == last else (stamp, 1)

    def samples(self, samples: Iterable[Sample]) -> Iterator[Sample]:
        """The samples still to apply; :attr:`position` counts every sample passed.

        ``position`` is advanced before a sample is yielded, so once the caller has
        applied it, :meth:`record` describes a position that includes it.
        """
        it = iter(samples)
        for item in it:  # the skipped prefix
            stamp = item[1]
            skip = self._skip(stamp)
            self._passed(stamp)
            if not skip:
                yield item
                break
            self.skipped += 1
        last, n = self._tail
        pos = self.position
        for item in it:  # past the prefix nothing is skipped: just count
            stamp = item[1]
            pos += 1
            if stamp == last:
                n += 1
            else:
                last, n = stamp, 1
            self.position = pos
            self._tail = (last, n)
            yield item

    def skip_prefix(self, stamps_ns: Any) -> int:
        """Pass a chunk of time-ordered samples; return how many leading ones are skipped.

        The same rule as :meth:`samples` on the chunk's log times [ns] (non-decreasing,
        so what is skipped is a prefix), evaluated with binary searches; afterwards
        :attr:`position` counts the whole chunk (pass ``position`` and ``tail`` to
        :meth:`record` for a point inside it).
        """
        stamps = np.asarray(stamps_ns)
        n = int(stamps.size)
        if n == 0:
            return 0
        first = min(max(self.skip_count - self.position, 0), n)
        if self.skip_until_ns is not None:
            first = max(first, _search(stamps, self.skip_until_ns, 'right'))
        if self.skip_before_ns is not None:
            first = max(first, _search(stamps, self.skip_before_ns, 'left'))
        tail = self.tail_stamp_ns
        if tail is not None:
            lo, hi = _search(stamps, tail, 'left'), _search(stamps, tail, 'right')
            seen = self._tail[1] if self._tail[0] == tail else 0
            first = max(first, lo + min(hi - lo, max(self.tail_skip - seen, 0)))
            if first < n:
                self.tail_stamp_ns = None  # past the absorbed prefix
        last = int(stamps[-1])
        run = n - _search(stamps, last, 'left')
        if run == n and self._tail[0] == last:
            run += self._tail[1]
        self._tail = (last, run)
        self.position += n
        self.skipped += first
        return first

    def record(self, complete: bool, last_stamp_ns: int | None,
               position: int | None = None, tail: tuple[int | None, int] | None = None,
               ) -> dict[str, Any]:
        """The state file's ``replay`` record at the current position (or ``position``).

        ``last_stamp_ns`` is the tracker's last sample time [ns]; ``tail_stamp_ns`` /
        ``tail_count`` the last instant passed and how many samples of it were passed.
        """
        tail_stamp, tail_count = self._tail if tail is None else tail
        return {'bag': self.ident.get('path'), 'digest': self.ident.get('digest'),
                'message_count': self.ident.get('message_count'),
                'consumed': self.position if position is None else position,
                'last_stamp_ns': last_stamp_ns, 'tail_stamp_ns': tail_stamp,
                'tail_count': tail_count, 'complete': bool(complete)}


def _search(stamps: np.ndarray, value: int, side: str) -> int:
    """``searchsorted`` of an integer stamp in an int64 or uint64 column."""
    if value < 0 and stamps.dtype == np.uint64:
        return 0
    return int(np.searchsorted(stamps, stamps.dtype.type(value), side=side))


def _count(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0

"""Bag identity: which recording a replay position belongs to.

:func:`bag_identity` names a recording by content (sizes and hashes of the first
and last 64 KiB of each storage file, metadata hash, message count), so the same
recording is recognised wherever it lies; the resume rule that uses it is
:class:`hpcfoul_ros.bag.replay_cursor.ReplayCursor` (the replay driver's).
"""

from __future__ import annotations

import hashlib
import os
from typing import Any

from ..core.errors import BagOSError
from .layout import BagFiles, resolve_bag
from .mcap_reader import McapFile

__all__ = ['bag_identity', 'files_identity']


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

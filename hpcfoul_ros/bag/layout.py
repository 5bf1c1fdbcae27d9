"""Which files make up a bag: a rosbag2 directory (``metadata.yaml``) or one ``.mcap``."""

from __future__ import annotations

import errno
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from ..core.errors import BagError, BagOSError
from .mcap_reader import MCAP_MAGIC

__all__ = ['BagFiles', 'load_metadata', 'resolve_bag']


@dataclass
class BagFiles:
    """The storage of one bag.

    Attributes
    ----------
    root : Path
        The rosbag2 directory or the ``.mcap`` file given.
    storage : str
        ``'mcap'`` or ``'sqlite3'``.
    files : list of Path
        Storage files in recording order.
    metadata : dict or None
        ``rosbag2_bagfile_information`` of ``metadata.yaml`` (None without one).
    fast : bool
        True when this package's MCAP parser reads it (uncompressed-file MCAP);
        else rosbags' reader does (sqlite3, file-level compression).
    """

    root: Path
    storage: str
    files: list[Path]
    metadata: dict[str, Any] | None
    fast: bool


def load_metadata(meta: Path) -> dict[str, Any]:
    """``rosbag2_bagfile_information`` of a ``metadata.yaml``.

    Raises
    ------
    BagOSError
        The file cannot be read (``__cause__`` is the :class:`OSError`).
    BagError
        Not YAML, not UTF-8, or not rosbag2 metadata.
    """
    try:
        text = meta.read_text(encoding='utf-8')
    except OSError as err:
        raise BagOSError.wrap(f'{meta}: cannot read rosbag2 metadata '
                              f'({err.strerror or err})', err) from err
    try:
        data = yaml.safe_load(text)
    except (UnicodeDecodeError, yaml.YAMLError) as err:
        raise BagError(f'{meta}: cannot read rosbag2 metadata ({err})') from err
    info = data.get('rosbag2_bagfile_information') if isinstance(data, dict) else None
    if not isinstance(info, dict):
        raise BagError(f'{meta}: not rosbag2 metadata (no rosbag2_bagfile_information)')
    return info


def resolve_bag(path: str | os.PathLike[str]) -> BagFiles:
    """The storage files of the bag at ``path`` (rosbag2 directory or ``.mcap`` file).

    A directory without ``metadata.yaml`` but with exactly one ``.mcap`` is read as
    that file (a recorder killed before writing its metadata leaves that).

    Raises
    ------
    BagOSError
        ``path`` or a storage file is missing or unreadable.
    BagError
        Not an MCAP file or rosbag2 directory; unknown storage.
    """
    p = Path(path)
    if not p.exists():
        raise BagOSError.wrap(f'bag {p}: no such file or directory', errno=errno.ENOENT,
                              filename=p)
    if p.is_file():
        try:
            with p.open('rb') as fh:
                head = fh.read(8)
        except OSError as err:
            raise BagOSError.wrap(f'bag {p}: cannot read ({err.strerror or err})',
                                  err) from err
        if head != MCAP_MAGIC:
            if head.startswith(b'SQLite format 3'[:8]):
                raise BagError(f'bag {p}: a bare sqlite3 file; give its rosbag2 directory '
                               '(with metadata.yaml)')
            raise BagError(f'bag {p}: not an MCAP file (bad magic {head[:8]!r}); expected a '
                           'rosbag2 directory or a .mcap file')
        return BagFiles(p, 'mcap', [p], None, True)
    meta = p / 'metadata.yaml'
    if not meta.is_file():
        mcaps = sorted(p.glob('*.mcap'))
        if len(mcaps) == 1:
            return BagFiles(p, 'mcap', mcaps, None, True)
        raise BagError(f'bag {p}: not a rosbag2 directory (no metadata.yaml)')
    info = load_metadata(meta)
    storage = str(info.get('storage_identifier', ''))
    if storage not in ('mcap', 'sqlite3'):
        raise BagError(f'{meta}: unknown storage_identifier {storage!r} (supported: mcap, '
                       'sqlite3)')
    rel = info.get('relative_file_paths') or []
    if not isinstance(rel, list) or not rel:
        raise BagError(f'{meta}: relative_file_paths: expected a non-empty list')
    files = [p / str(r) for r in rel]
    for f in files:
        if not f.is_file():
            raise BagOSError.wrap(f'{meta}: storage file {f.name} is missing',
                                  errno=errno.ENOENT, filename=f)
    compression = str(info.get('compression_mode') or '')
    fast = storage == 'mcap' and compression in ('', 'none', 'NONE')
    return BagFiles(p, storage, files, info, fast)

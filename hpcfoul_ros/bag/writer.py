"""rosbag2 writers: flight-sample bags, single-file MCAP, Jazzy definitions and QoS.

Writing uses rosbags' :class:`~rosbags.rosbag2.Writer`: rosbag2 version 9, MCAP
storage, profile ``ros2``, ``ros2msg`` schemas with the Jazzy definitions, ``cdr``
messages, chunk and message indexes, QoS in both ``metadata.yaml`` and the MCAP
channel metadata.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from ..core.errors import BagError, BagOSError
from .cdr import ENCODERS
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

    def write_sample(self, topic: str, stamp_ns: int, value: object,
                     msgtype: str | None = None) -> None:
        """Write one sample of a logical topic under the bag topic ``topic``."""
        msgtype = msgtype or TOPIC_TYPES[norm_topic(topic)]
        self.write_raw(topic, msgtype, stamp_ns, ENCODERS[msgtype](value))

    def write_samples(self, samples: Iterable[tuple[str, int, object]],
                      topic_names: Mapping[str, str] | None = None) -> int:
        """Write ``(logical_topic, stamp_ns, value)`` samples; return how many."""
        names = dict(DEFAULT_TOPIC_MAP if topic_names is None else topic_names)
        conns = {}
        encs = {}
        for logical, bag_topic in names.items():
            conns[logical] = None
            encs[logical] = (bag_topic, TOPIC_TYPES[logical],
                             ENCODERS[TOPIC_TYPES[logical]])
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
        raise BagError(f'bag output {out}: exists already; not overwriting')
    tmp = Path(tempfile.mkdtemp(prefix='.hpcfoul-bag-', dir=out.parent))
    try:
        bag_dir = tmp / out.stem
        write(bag_dir)
        shutil.move(str(bag_dir / f'{bag_dir.name}.mcap'), str(out))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

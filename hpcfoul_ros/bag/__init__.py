"""Flight bags: reading without ROS, identity and resume, writers, the output recorder.

What lives here (one concern per module; only the names below are the API):

- :mod:`.cdr` -- CDR encode/decode of std_msgs String/Float64/Float32;
- :mod:`.mcap_reader` -- MCAP structure (:class:`McapFile`, :class:`Segment`) and
  per-chunk access; :mod:`.layout` -- which files make up a bag;
- :mod:`.reader` -- :func:`open_bag` (-> :class:`FlightBag`), :func:`iter_bag_samples`,
  :func:`check_bag`, :func:`bag_topics` (the MCAP fast path; :mod:`.rosbags_reader`
  for sqlite3/file-compressed bags);
- :mod:`.columns` -- :func:`iter_bag_columns`, :func:`flight_bag_columns`: each chunk's
  samples as numpy columns for the columnar replay, :func:`check_bag_columns`;
- :mod:`.salvage` -- ``open_bag(path, salvage=True)``: a cut-off MCAP up to its last
  complete, verifiable chunk, with a :class:`SalvageReport`;
- :mod:`.raw` -- raw ``(topic, type, t, cdr)`` streams for ``bag_player``;
- :mod:`.identity` -- :func:`bag_identity` (the resume rule using it is
  :class:`hpcfoul_ros.bag.replay_cursor.ReplayCursor`);
- :mod:`.replay` -- the one replay driver (``ReplayDriver``), its resume rule in
  :mod:`.replay_cursor`; :mod:`.bag_replay` -- ``replay_bag`` and the replay ``summary``
  (imported from their modules, not re-exported here);
- :mod:`.writer` -- :class:`FlightBagWriter`, :func:`single_mcap`, Jazzy definitions;
- :mod:`.recorder` -- :class:`OutputRecorder` (the node's ``record:=``).

Reading never imports rclpy (only :meth:`OutputRecorder.write` of a message object
does). Errors: :class:`~hpcfoul_ros.core.errors.BagError` for a bag that is not a
readable flight bag, :class:`~hpcfoul_ros.core.errors.BagOSError` (also an
:class:`OSError`, raised from it) when the operating system fails to read or write.
Importers: the CLI, the node and its replay driver, ``bag_player``, bench and tests;
nothing in ``core`` imports this package.
"""

from __future__ import annotations

from ..core.errors import BagError, BagOSError
from .cdr import encode_float32, encode_float64, encode_string
from .columns import check_bag_columns, flight_bag_columns, iter_bag_columns
from .identity import bag_identity
from .mcap_reader import McapFile, Segment
from .raw import bag_topic_types, iter_raw_messages
from .reader import FlightBag, bag_topics, check_bag, iter_bag_samples, open_bag
from .recorder import OutputRecorder
from .salvage import SalvageReport
from .topics import DEFAULT_TOPIC_MAP, LOGICAL_TOPICS, REQUIRED_TOPICS, TOPIC_TYPES, BagTopic
from .writer import BagWriter, FlightBagWriter, jazzy_msgdef, qos_profile, single_mcap

__all__ = [
    'DEFAULT_TOPIC_MAP',
    'LOGICAL_TOPICS',
    'REQUIRED_TOPICS',
    'TOPIC_TYPES',
    'BagError',
    'BagOSError',
    'BagTopic',
    'BagWriter',
    'FlightBag',
    'FlightBagWriter',
    'McapFile',
    'OutputRecorder',
    'SalvageReport',
    'Segment',
    'bag_identity',
    'bag_topic_types',
    'bag_topics',
    'check_bag_columns',
    'check_bag',
    'encode_float32',
    'encode_float64',
    'encode_string',
    'flight_bag_columns',
    'iter_bag_columns',
    'iter_bag_samples',
    'iter_raw_messages',
    'jazzy_msgdef',
    'open_bag',
    'qos_profile',
    'single_mcap',
]

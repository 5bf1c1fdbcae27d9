"""The node's output recorder: its published topics into a rosbag2 MCAP bag."""

from __future__ import annotations

from typing import Any

from .writer import BagWriter

__all__ = ['OutputRecorder']


class OutputRecorder(BagWriter):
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

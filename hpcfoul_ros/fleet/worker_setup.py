"""Dask worker preload of fleet-replay's LocalCluster (``dask worker --preload`` too).

Dask's ``Worker.close`` stops the heartbeat's periodic callback but does not wait for a
heartbeat already in flight, then closes its connection pool: on a loaded machine that
heartbeat fails with ``CommClosedError`` and the worker logs ``ERROR - Failed to
communicate with scheduler during heartbeat.`` with a traceback, although nothing is
wrong (the worker is closing on purpose). :func:`dask_setup` adds a filter to the
``distributed.worker`` logger that drops exactly that record while the worker is closing
or closed; the same failure while the worker runs is still logged, and so is every other
record.
"""

from __future__ import annotations

import logging
from typing import Any

__all__ = ['HEARTBEAT_MESSAGE', 'ClosingHeartbeatFilter', 'dask_setup']

#: The record Dask's ``Worker.heartbeat`` logs when its RPC fails (distributed 2026.8).
HEARTBEAT_MESSAGE = 'Failed to communicate with scheduler during heartbeat.'


class ClosingHeartbeatFilter(logging.Filter):
    """Drop :data:`HEARTBEAT_MESSAGE` records of ``worker`` once it is closing."""

    def __init__(self, worker: Any) -> None:
        super().__init__()
        self.worker = worker

    def filter(self, record: logging.LogRecord) -> bool:
        from distributed.core import Status

        closing = self.worker.status in (Status.closing, Status.closing_gracefully,
                                         Status.closed)
        return not (closing and record.getMessage() == HEARTBEAT_MESSAGE)


def dask_setup(worker: Any) -> None:
    """Dask preload hook: install :class:`ClosingHeartbeatFilter` for ``worker``."""
    logging.getLogger('distributed.worker').addFilter(ClosingHeartbeatFilter(worker))

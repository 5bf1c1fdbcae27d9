"""The one replay driver: recorded samples through an engine's tracker, resumable.

Used by the node's bag mode (``fouling_node -p bag:=PATH``), ``hpcfoul replay`` (bag or
``--table``), the fleet runner and anything else that feeds recorded samples to an
:class:`~hpcfoul_ros.core.streaming.tracker.EngineTracker`. It owns the replay position
(:class:`ReplayCursor`), the resume/skip rule, the checkpoint at every touchdown and the
per-flight results; callers add what is theirs through callbacks (the node publishes
diagnostics, the CLI prints JSON, the fleet writes its registry).

API
---
``ReplayDriver(tracker, ident, stored, checkpoint=..., on_touchdown=..., after=...,
pace=..., operators_units=...).run(samples)`` (or ``.run_chunks(chunks)``) ``-> ReplayOutcome``

* ``source``: for :meth:`ReplayDriver.run` an iterable of samples ``(logical_topic,
  stamp_ns, value)`` in time order (what :func:`hpcfoul_ros.bag.iter_bag_samples`
  yields, or rows of a table); for :meth:`ReplayDriver.run_chunks` an iterable of
  *chunks* in time order. A chunk is any object with equal-length sequences ``topics``,
  ``stamps_ns`` and ``values`` (lists or numpy arrays; :class:`SampleChunk`). If the
  tracker has ``submit_chunk(chunk, start) -> iterable of (index, FlightResult)`` (a
  columnar fast path: submit ``chunk[start:]``, report each touchdown by its index in
  the chunk), the driver uses it; otherwise it submits the chunk's samples one by one.
  The fast path must be lazy: when it yields a touchdown at ``index``, exactly
  ``chunk[start:index+1]`` has been applied (the driver checkpoints the state then).
* ``ident``: identity of the recording (:func:`hpcfoul_ros.bag.bag_identity`, or any
  mapping with ``digest`` and ``path``; ``None`` for a source without one, e.g. a live
  capture: then only the time rule below applies).
* ``stored``: the ``replay`` record of the state being resumed (or ``None``).
* ``checkpoint(record)``: after every touchdown, with the replay record of the position
  just after that flight; save the tracker state and the record in one atomic write.
* ``on_touchdown(result, stamp_ns)``: after the checkpoint, with the flight's
  :class:`~hpcfoul_ros.core.drivers.model.FlightResult` (``cycle``, ``dose_mg``,
  ``eta_hpc``, ``delta_eta``, ``d_overall``, per-stage masses).
* ``after(stamp_ns, touched)``: after every applied sample (once per chunk for chunks).
* ``pace(stamp_ns)``: before every applied sample (first sample of a chunk), e.g. to
  sleep for a real-time replay.
* ``operators_units(delta_eta)``: the setup's conversion to ``egt_margin_loss_K`` and
  ``fuel_burn_increase_pct`` (:meth:`hpcfoul_ros.core.model_setup.ModelSetup.operators_units`,
  docs/design.md s.11), applied to the completed flights' ``delta_eta`` as one array when
  the run ends (so the records carry them once ``run`` returns); None = NaN.

``ReplayOutcome``: ``flights`` (one :class:`FlightRecord` per flight completed in this run:
``cycle``, ``dose_mg``, ``touchdown_ns``, ``eta_hpc``, ``delta_eta``, ``egt_margin_loss_K``,
``fuel_burn_increase_pct``, ``d_overall``, ``airport``, ``season``), ``applied``,
``skipped``, ``record`` (the final ``replay`` record, ``complete`` true) and ``last_stamp_ns``.

The resume / skip rule is :class:`~hpcfoul_ros.bag.replay_cursor.ReplayCursor`, in its own
module. The whole replay of a bag through a fresh tracker (``hpcfoul replay``, the fleet)
is :func:`hpcfoul_ros.bag.bag_replay.replay_bag`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..core.drivers.model import FlightResult
from ..core.streaming.tracker import submit_each
from .replay_cursor import ReplayCursor, Sample

__all__ = ['FlightRecord', 'ReplayDriver', 'ReplayOutcome', 'SampleChunk']


@dataclass
class SampleChunk:
    """A run of samples as columns (time order): the chunk form of a replay source."""

    topics: Any
    stamps_ns: Any
    values: Any

    def __len__(self) -> int:
        return len(self.stamps_ns)


@dataclass(frozen=True)
class FlightRecord:
    """One flight completed during a replay, with the state it left."""

    cycle: int
    dose_mg: float
    touchdown_ns: int
    eta_hpc: float
    delta_eta: float
    d_overall: float
    airport: str | None
    season: str | None
    egt_margin_loss_K: float = math.nan
    fuel_burn_increase_pct: float = math.nan

    def as_dict(self) -> dict[str, Any]:
        return {'cycle': self.cycle, 'dose_mg': self.dose_mg, 'touchdown_ns': self.touchdown_ns,
                'eta_hpc': self.eta_hpc, 'delta_eta': self.delta_eta,
                'egt_margin_loss_K': self.egt_margin_loss_K,
                'fuel_burn_increase_pct': self.fuel_burn_increase_pct,
                'd_overall': self.d_overall, 'airport': self.airport, 'season': self.season}


@dataclass
class ReplayOutcome:
    """What one :meth:`ReplayDriver.run` did (see the module docstring)."""

    flights: list[FlightRecord] = field(default_factory=list)
    applied: int = 0
    skipped: int = 0
    record: dict[str, Any] = field(default_factory=dict)
    last_stamp_ns: int | None = None


class ReplayDriver:
    """Feed a recorded source through ``tracker`` with the resume rule and checkpoints.

    See the module docstring for the parameters and callbacks.
    """

    def __init__(self, tracker: Any, ident: Mapping[str, Any] | None,
                 stored: Mapping[str, Any] | None = None, *,
                 checkpoint: Callable[[dict[str, Any]], Any] | None = None,
                 on_touchdown: Callable[[FlightResult, int], Any] | None = None,
                 after: Callable[[int, bool], Any] | None = None,
                 pace: Callable[[int], Any] | None = None,
                 operators_units: Callable[[np.ndarray], Mapping[str, Any]] | None = None,
                 ) -> None:
        self.tracker = tracker
        self.operators_units = operators_units
        self.cursor = ReplayCursor(ident, stored, tracker.last_stamp_ns)
        self.checkpoint = checkpoint
        self.on_touchdown = on_touchdown
        self.after = after
        self.pace = pace
        self.outcome = ReplayOutcome()
        self._priced = 0  # flights whose operators' units are filled (at the run's end)

    # -------------------------------------------------------------- touchdown
    def _touched(self, result: FlightResult, stamp_ns: int, position: int | None = None,
                 tail: tuple[int | None, int] | None = None) -> None:
        tr = self.tracker
        last = tr.flights[-1]
        self.outcome.flights.append(FlightRecord(
            cycle=int(result.cycle), dose_mg=float(result.dose_mg), touchdown_ns=int(stamp_ns),
            eta_hpc=float(result.eta_hpc), delta_eta=float(result.delta_eta),
            d_overall=float(result.d_overall), airport=last.get('airport'),
            season=last.get('season')))
        if self.checkpoint is not None:
            self.checkpoint(self.cursor.record(False, tr.last_stamp_ns, position, tail))
        if self.on_touchdown is not None:
            self.on_touchdown(result, stamp_ns)

    # -------------------------------------------------------------------- run
    def run(self, samples: Iterable[Sample]) -> ReplayOutcome:
        """Apply a time-ordered source of samples; return the :class:`ReplayOutcome`."""
        submit, out = self.tracker.submit, self.outcome
        pace, after = self.pace, self.after
        applied = 0
        if pace is None and after is None:  # the offline path: nothing to call per sample
            for topic, stamp, value in self.cursor.samples(samples):
                applied += 1
                result = submit(topic, stamp, value)
                if result is not None:
                    self._touched(result, stamp)
        else:
            for topic, stamp, value in self.cursor.samples(samples):
                if pace is not None:
                    pace(stamp)
                applied += 1
                result = submit(topic, stamp, value)
                if result is not None:
                    self._touched(result, stamp)
                if after is not None:
                    after(stamp, result is not None)
        out.applied += applied
        return self._finish()

    def run_chunks(self, chunks: Iterable[Any]) -> ReplayOutcome:
        """Apply a time-ordered source of chunks (see the module docstring)."""
        for chunk in chunks:
            self._chunk(chunk)
        return self._finish()

    def _finish(self) -> ReplayOutcome:
        out = self.outcome
        self._price(out.flights)
        out.skipped = self.cursor.skipped
        out.last_stamp_ns = self.tracker.last_stamp_ns
        out.record = self.cursor.record(True, self.tracker.last_stamp_ns)
        return out

    def _price(self, flights: list[FlightRecord]) -> None:
        """Fill the operators' units of the flights not yet priced, in one array call."""
        start, self._priced = self._priced, len(flights)
        if self.operators_units is None or start >= len(flights):
            return
        units = self.operators_units(np.array([f.delta_eta for f in flights[start:]]))
        for k, f in enumerate(flights[start:], start):
            flights[k] = replace(f, **{name: float(v[k - start]) for name, v in units.items()})

    def _chunk(self, chunk: Any) -> None:
        cursor, out, tr = self.cursor, self.outcome, self.tracker
        base, before = cursor.position, cursor.tail
        stamps = chunk.stamps_ns
        n = len(stamps)
        first = cursor.skip_prefix(stamps)
        if first >= n:
            return
        if self.pace is not None:
            self.pace(int(stamps[first]))
        out.applied += n - first
        fast = getattr(tr, 'submit_chunk', None)
        touchdowns = fast(chunk, first) if fast is not None else \
            submit_each(tr.submit, chunk, first)
        touched = False
        for index, result in touchdowns:
            touched = True
            self._touched(result, int(stamps[index]), base + index + 1,
                          _tail_at(stamps, index, before))
        if self.after is not None:
            self.after(int(stamps[-1]), touched)



def _tail_at(stamps: Any, index: int, before: tuple[int | None, int]) -> tuple[int, int]:
    """(stamp, samples of that stamp passed up to and including ``index``) in a chunk.

    ``before`` is the cursor's tail before the chunk (a run of one instant may span
    chunks).
    """
    stamp = int(stamps[index])
    n = 1
    while index - n >= 0 and int(stamps[index - n]) == stamp:
        n += 1
    if n == index + 1 and before[0] == stamp:
        n += before[1]
    return stamp, n

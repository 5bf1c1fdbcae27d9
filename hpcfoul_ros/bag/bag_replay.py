"""A bag through a fresh tracker, and the ``hpcfoul replay`` summary of a replay.

:func:`replay_bag` is the whole replay of one bag (``hpcfoul replay``, the fleet): it
checks the bag, builds an :class:`~hpcfoul_ros.core.streaming.tracker.EngineTracker` from
the setup and runs the one replay driver (:class:`hpcfoul_ros.bag.replay.ReplayDriver`)
on the bag's columns, returning a :class:`BagReplay` (tracker, outcome, salvage report);
:func:`summary` gives the ``hpcfoul replay`` JSON keys of docs/design.md s.5.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .replay import ReplayDriver, ReplayOutcome

__all__ = ['BagReplay', 'replay_bag', 'summary']


@dataclass
class BagReplay:
    """What :func:`replay_bag` did: the tracker after the bag, the driver's outcome and,
    for a salvaged recording, the salvage report."""

    tracker: Any
    outcome: ReplayOutcome
    salvage: Any = None  # hpcfoul_ros.bag.SalvageReport of a salvage=True replay
    #: the setup's operators'-units conversion (docs/design.md s.11) for :meth:`summary`
    operators_units: Any = None

    @property
    def record(self) -> dict[str, Any]:
        """The final ``replay`` record (to store with the tracker state)."""
        return self.outcome.record

    @property
    def skipped_samples(self) -> int:
        """Samples the resume rule skipped (already absorbed by the stored state)."""
        return self.outcome.skipped

    def summary(self) -> dict[str, Any]:
        """The ``hpcfoul replay`` keys of docs/design.md s.5 (:func:`summary`)."""
        return summary(self.tracker, self.outcome, self.operators_units)


def replay_bag(bag: str | Path, setup: Any, config: Any, topic_map: Mapping[str, str] | None,
               state: dict | None = None, replay: dict | None = None,
               checkpoint: Callable[[Any, dict], Any] | None = None, *,
               salvage: bool = False) -> BagReplay:
    """Replay a bag through a new tracker built from ``setup``; return a :class:`BagReplay`.

    The bag is checked (structure, topics, types, every chunk's framing) before the first
    sample, so an unreadable bag raises before anything changes. ``salvage``: accept a
    cut-off MCAP recording up to its last complete, verifiable chunk
    (:func:`hpcfoul_ros.bag.open_bag`). ``state`` / ``replay``: the tracker state and
    ``replay`` record to resume (skip rule of :class:`ReplayCursor`).
    ``checkpoint(tracker, record)``, if given, is called after every touchdown.
    """
    from ..core.streaming.tracker import EngineTracker
    from . import flight_bag_columns, open_bag
    from .flight_import import environments_for_bag

    flight_bag = open_bag(bag, topic_map, check=False, salvage=salvage)
    # columnar replay: every chunk checked here, before the first one is applied; then one
    # MCAP chunk at a time as numpy columns through EngineTracker.submit_chunk
    chunks = flight_bag_columns(flight_bag)
    # an imported bag names the airports it uses that the environments file lacks
    environments = environments_for_bag(bag, setup.environments)
    tracker = EngineTracker(setup.engine, environments, setup.profile, setup.flow,
                            config, state=state)
    save = None if checkpoint is None else (lambda record: checkpoint(tracker, record))
    outcome = ReplayDriver(tracker, flight_bag.identity(), replay, checkpoint=save,
                           operators_units=setup.operators_units).run_chunks(chunks)
    return BagReplay(tracker, outcome, flight_bag.salvage, setup.operators_units)


def summary(tracker: Any, outcome: ReplayOutcome | None = None,
            operators_units: Callable[[Any], Mapping[str, Any]] | None = None,
            ) -> dict[str, Any]:
    """The docs/design.md s.5 keys of ``hpcfoul replay`` from a tracker after a replay.

    ``outcome``: that replay's, for ``skipped_samples`` (None = nothing skipped). With
    ``operators_units`` (the setup's conversion, docs/design.md s.11) the final state
    carries ``egt_margin_loss_K`` and ``fuel_burn_increase_pct`` beside ``delta_eta``
    (NaN without it), and so does each of ``flights`` after that flight, with its
    ``eta_hpc`` and ``delta_eta`` (from the tracker's flight list; None for a flight a
    state file written before they were kept holds).
    """
    res = tracker.result()
    units = (operators_units(res.delta_eta) if operators_units is not None
             else {'egt_margin_loss_K': math.nan, 'fuel_burn_increase_pct': math.nan})
    flights = [{'cycle': f['cycle'], 'dose_mg': f['dose_mg'], 'touchdown_ns': f['touchdown_ns'],
                'airport': f.get('airport'), 'season': f.get('season'),
                'eta_hpc': f.get('eta_hpc'), 'delta_eta': f.get('delta_eta')}
               for f in tracker.flights]
    known = [i for i, f in enumerate(flights) if f['delta_eta'] is not None]
    for key in units:
        for f in flights:
            f[key] = None
    if known and operators_units is not None:
        per_flight = operators_units(np.array([flights[i]['delta_eta'] for i in known]))
        for key, values in per_flight.items():
            for i, v in zip(known, values):
                flights[i][key] = float(v)
    stages = [{'stage': j + 1, 'stator_mg_per_blade': res.stator_mg[j],
               'rotor_mg_per_blade': res.rotor_mg[j], 'f': res.f[j], 'd': res.d[j]}
              for j in range(len(res.f))]
    return {'cycles': tracker.model.state.cycles, 'eta_hpc': res.eta_hpc,
            'delta_eta': res.delta_eta, **units, 'd_overall': res.d_overall, 'stages': stages,
            'rejected_samples': tracker.rejected_samples,
            'last_rejection': tracker.last_rejection, 'gaps': tracker.gaps,
            'samples': tracker.samples,
            'skipped_samples': 0 if outcome is None else outcome.skipped,
            'flights': flights,
            'in_flight_dose_mg': tracker.flight_dose_mg,
            'last_flight_dose_mg': tracker.last_flight_dose_mg}

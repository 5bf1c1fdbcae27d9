"""The tracker's resumable state as plain data: encoding and validation (docs/design.md s.5).

:class:`TrackerSnapshot` is everything an
:class:`~hpcfoul_ros.core.streaming.tracker.EngineTracker` needs to resume mid-flight:
the deposition state, the held input values, the in-flight dose, the flight list and
the counters. :meth:`TrackerSnapshot.to_dict` is the ``tracker`` mapping of the state
file (:mod:`.state_store`); :meth:`TrackerSnapshot.from_dict` validates such a mapping
and names the first bad field. The tracker builds and applies snapshots; this module
knows nothing of its internals.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..chain.flight_profile import PHASES
from ..drivers.model import ChainModel, EngineState
from ..errors import HpcFoulError, StateFileError, check_choice, check_range
from .settings import INPUT_LIMITS

__all__ = ['TRACKER_STATE_VERSION', 'HeldState', 'TrackerSnapshot', 'check_stamp']

#: Version of the ``tracker`` mapping (the state file has its own, :mod:`.state_store`).
TRACKER_STATE_VERSION = 1
_WHERE = 'tracker state'


def check_stamp(stamp_ns: Any) -> int:
    """Return ``stamp_ns`` as an int [ns]; :class:`HpcFoulError` unless an integer >= 0."""
    if (isinstance(stamp_ns, bool) or not isinstance(stamp_ns, (int, np.integer))
            or stamp_ns < 0):
        raise HpcFoulError(f'stamp_ns: expected an integer >= 0 [ns], got {stamp_ns!r}')
    return int(stamp_ns)


@dataclass(frozen=True)
class HeldState:
    """What a tracker holds between samples: the held inputs, the clock, the airborne
    stint and the auto season (the held part of :class:`TrackerSnapshot`, and the input
    and output of the columnar rules, :mod:`.rules`).

    Attributes
    ----------
    phase : str or None
        Held flight phase.
    altitude_m, n1_pct, mach : float or None
        Held altitude [m above the airport], N1 [% of reference], Mach [-].
    airport_topic : str or None
        Held ``airport`` sample.
    last_stamp_ns : int or None
        Time of the latest accepted sample [ns].
    airborne_since_ns : int or None
        Start of the current airborne stint [ns] (None on the ground).
    season_day : int or None
        ``last_stamp_ns // NS_PER_DAY`` when the auto season was last evaluated (None:
        not evaluated; a state file does not store it, the tracker re-evaluates it from
        ``last_stamp_ns``).
    season_auto : str or None
        The auto season of that day.
    """

    phase: str | None
    altitude_m: float | None
    n1_pct: float | None
    mach: float | None
    airport_topic: str | None
    last_stamp_ns: int | None
    airborne_since_ns: int | None
    season_day: int | None = None
    season_auto: str | None = None


@dataclass
class TrackerSnapshot:
    """One engine tracker's complete state (its buffered intervals flushed).

    Attributes
    ----------
    engine_state : EngineState
        Deposition state (masses per blade [kg], doses [kg], washes).
    held : HeldState
        Held input values (None = not received), the time of the last accepted sample
        and the start of the airborne stint (the season fields are not stored).
    flight_dose_mg : float
        Dose since the last touchdown [mg]; ``phase_dose_mg`` the same per phase.
    last_flight_dose_mg : float
        Dose of the last completed cycle [mg].
    flights : list of dict
        One mapping per cycle (``cycle``, ``dose_mg``, ``touchdown_ns``, ``airport``,
        ``season``).
    rejected_samples, last_rejection, gaps, samples
        The tracker's counters and the latest rejection reason.
    """

    engine_state: EngineState
    held: HeldState
    flight_dose_mg: float
    phase_dose_mg: dict[str, float]
    last_flight_dose_mg: float
    flights: list[dict[str, Any]]
    rejected_samples: int
    last_rejection: str | None
    gaps: int
    samples: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready plain data (the state file's ``tracker`` mapping); copies."""
        held = self.held
        return {
            'version': TRACKER_STATE_VERSION,
            'engine_state': self.engine_state.to_dict(),
            'held': {'flight_phase': held.phase, 'altitude': held.altitude_m,
                     'n1': held.n1_pct, 'mach': held.mach, 'airport': held.airport_topic},
            'last_stamp_ns': held.last_stamp_ns,
            'airborne_since_ns': held.airborne_since_ns,
            'flight_dose_mg': self.flight_dose_mg,
            'phase_dose_mg': dict(self.phase_dose_mg),
            'last_flight_dose_mg': self.last_flight_dose_mg,
            'flights': [dict(f) for f in self.flights],
            'rejected_samples': self.rejected_samples,
            'last_rejection': self.last_rejection,
            'gaps': self.gaps,
            'samples': self.samples,
        }

    @classmethod
    def from_dict(cls, data: Any, chain: ChainModel,
                  airport_codes: list[str] | tuple[str, ...]) -> TrackerSnapshot:
        """Validate a :meth:`to_dict` mapping and build the snapshot (copies).

        Parameters
        ----------
        data : dict
            The mapping (as read from a state file).
        chain : ChainModel
            Bounds the blade masses by saturation (:meth:`EngineState.from_dict`).
        airport_codes : sequence of str
            The configured airports (a held airport must be one of them).

        Raises
        ------
        StateFileError
            Naming the first missing or invalid field and its valid range.
        """
        where = _WHERE
        if not isinstance(data, dict):
            raise StateFileError(f'{where}: expected a mapping')
        if data.get('version') != TRACKER_STATE_VERSION:
            raise StateFileError(f'{where}.version: {data.get("version")!r} is not the supported '
                               f'version {TRACKER_STATE_VERSION}')
        try:
            state = EngineState.from_dict(data['engine_state'], chain)
            held = data['held']
            if not isinstance(held, dict):
                raise StateFileError(f'{where}.held: expected a mapping')
            phase = held.get('flight_phase')
            if phase is not None:
                check_choice(f'{where}.held.flight_phase', phase, PHASES)
            nums = {}
            for key in ('altitude', 'n1', 'mach'):
                v = held.get(key)
                lo, hi = INPUT_LIMITS[key]
                nums[key] = None if v is None else check_range(f'{where}.held.{key}', v, lo, hi)
            apt = held.get('airport')
            if apt is not None:
                check_choice(f'{where}.held.airport', apt, airport_codes)
            last = data['last_stamp_ns']
            last = None if last is None else check_stamp(last)
            since = data.get('airborne_since_ns')
            since = None if since is None else check_stamp(since)
            fd = check_range(f'{where}.flight_dose_mg', data['flight_dose_mg'], 0.0)
            pd_raw = data['phase_dose_mg']
            if not isinstance(pd_raw, dict) or set(pd_raw) - set(PHASES):
                raise StateFileError(f'{where}.phase_dose_mg: expected a mapping of phase names')
            pdose = {p: check_range(f'{where}.phase_dose_mg.{p}', pd_raw.get(p, 0.0), 0.0)
                     for p in PHASES}
            lfd = check_range(f'{where}.last_flight_dose_mg', data['last_flight_dose_mg'], 0.0)
            flights = data['flights']
            if not isinstance(flights, list) or not all(isinstance(f, dict) for f in flights):
                raise StateFileError(f'{where}.flights: expected a list of mappings')
            counters = {}
            for key in ('rejected_samples', 'gaps', 'samples'):
                v = data.get(key, 0)
                if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                    raise StateFileError(f'{where}.{key}: expected an integer >= 0, got {v!r}')
                counters[key] = v
            rej = data.get('last_rejection')
        except KeyError as err:
            raise StateFileError(f'{where}: missing field {err.args[0]}') from err
        except StateFileError:
            raise
        except HpcFoulError as err:  # a field's range check: the state file is what is wrong
            raise StateFileError(str(err)) from err
        held_state = HeldState(phase, nums['altitude'], nums['n1'], nums['mach'], apt, last, since)
        return cls(state, held_state, fd, pdose, lfd, [dict(f) for f in flights],
                   counters['rejected_samples'], rej if isinstance(rej, str) else None,
                   counters['gaps'], counters['samples'])

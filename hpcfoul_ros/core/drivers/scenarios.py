"""Scenarios (docs/design.md s.3): season windows, milestones, annualised and route studies.

A season window s is a sequence of flights starting in season s and cycling
DJF -> MAM -> JJA -> SON, ``flights_per_season`` flights each (default 360 =
4 cycles/day x 90 days). Annualised milestone = geometric mean over the four
windows of that window's milestone; annualised curves = geometric mean of the
four curves. N_n = first cycle with d_overall >= n/100.

Paper: "A Forward Model for Route- and Season-Dependent High-Pressure Compressor
Efficiency Deterioration in Turbofan Engines", Sec. 4 (Table cycle_milestones, the
route and season studies). This module is the only home of season windows
(:func:`window_season`, :func:`season_window_doses`, :func:`window_dose_table`,
:class:`SeasonWindowDoses`), milestone detection (:class:`MilestoneTracker`,
:func:`milestones`) and the geometric-mean annualisation (:func:`geometric_mean`).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..chain.dose import flight_dose
from ..chain.engine_flow import MassFlowModel
from ..chain.environment import SEASONS, EnvironmentSet, season_index
from ..chain.flight_profile import FlightProfile
from ..errors import HpcFoulError, check_finite_array, check_range
from ..units import MG_PER_KG
from .model import ChainModel

__all__ = [
    'MILESTONE_LEVELS',
    'REFERENCE_MILESTONES',
    'AnnualisedResult',
    'MilestoneTracker',
    'SeasonWindowDoses',
    'annualised',
    'geometric_mean',
    'milestones',
    'season_doses_kg',
    'season_window_doses',
    'window_dose_table',
    'window_season',
]

MILESTONE_LEVELS: tuple[int, ...] = (25, 50, 75, 90)
# Paper Table cycle_milestones: in-service reference samples (Richardson et al. 1979,
# doi:10.2514/6.1979-1234; Sallee 1978, NASA CR-135448).
REFERENCE_MILESTONES: dict[str, dict[str, int]] = {
    'Richardson et al. (1979)': {'N25': 96, 'N50': 232, 'N75': 463, 'N90': 769},
    'Sallee (1978)': {'N25': 136, 'N50': 327, 'N75': 653, 'N90': 1085},
}
DEFAULT_FLIGHTS_PER_SEASON = 360


class MilestoneTracker:
    """First crossings N_n of ``d_overall = n/100`` per engine, fed flight by flight.

    The one milestone detector (docs/design.md s.3): the fleet feeds it every flight,
    calibration feeds it blocks of flights, :func:`milestones` feeds it a whole history.

    Parameters
    ----------
    n_engines : int
        Number of engines E.
    levels : sequence of int
        Strictly increasing levels n in (0, 100] [%].
    fractional : bool
        Record fractional cycles, linearly interpolated between the two flights around the
        crossing (calibration's smooth objective), instead of the first whole cycle.

    Notes
    -----
    Each engine carries the threshold of its lowest level not yet reached, so a flight
    costs one comparison for all engines and the rare crossings are resolved for the few
    engines concerned. The levels increase, so the first crossing of a higher level can
    never come before that of a lower one; the result equals checking every level on the
    full history. A level never reached reads 0 (whole cycles) or nan (fractional).
    """

    def __init__(self, n_engines: int, levels: Sequence[int] = MILESTONE_LEVELS, *,
                 fractional: bool = False) -> None:
        lv = [int(check_range('levels', x, 0, 100, low_inclusive=False)) for x in levels]
        if lv != sorted(set(lv)):
            raise HpcFoulError(f'levels: expected strictly increasing values in (0, 100], '
                               f'got {list(levels)!r}')
        self.levels = tuple(lv)
        self.fractional = bool(fractional)
        self.cycles = 0
        self._thr = np.array([x / 100.0 for x in lv] + [np.inf])
        self._values = (np.full((n_engines, len(lv)), np.nan) if fractional
                        else np.zeros((n_engines, len(lv)), dtype=np.int64))
        self._next = np.zeros(n_engines, dtype=np.int64)  # lowest level not reached
        self._next_thr = np.full(n_engines, self._thr[0])
        self._prev = np.zeros(n_engines)  # d_overall before the next flight (fractional)

    @property
    def milestones(self) -> np.ndarray:
        """(E, L) first crossing per engine and level [flight cycles] (a copy)."""
        return self._values.copy()

    @property
    def complete(self) -> bool:
        """True when every engine has reached every level."""
        return bool(np.all(self._next == len(self.levels)))

    def observe(self, d_overall: np.ndarray) -> None:
        """Record levels already reached by the current state (at cycle ``self.cycles``)."""
        d = np.asarray(d_overall, dtype=float)
        self._record(d[:, None], self.cycles)
        self._prev[:] = d

    def update(self, d_overall: np.ndarray) -> None:
        """Feed d_overall after the next flight, (E,), or after the next nb flights, (E, nb)."""
        d = np.asarray(d_overall, dtype=float)
        block = d[:, None] if d.ndim == 1 else d
        self._record(block, self.cycles + 1)
        self.cycles += block.shape[1]
        if self.fractional:
            self._prev[:] = block[:, -1]

    def _record(self, block: np.ndarray, first_cycle: int) -> None:
        peak = block[:, 0] if block.shape[1] == 1 else block.max(axis=1)
        hit = peak >= self._next_thr
        if not hit.any():
            return
        idx = np.flatnonzero(hit)
        sub = block[idx]
        nxt = self._next[idx]
        while True:
            thr = self._thr[nxt]
            crossed = sub >= thr[:, None]
            reached = crossed.any(axis=1)
            if not reached.any():
                break
            i = np.argmax(crossed[reached], axis=1)
            if self.fractional:
                rows = np.flatnonzero(reached)
                hi = sub[rows, i]
                lo = np.where(i > 0, sub[rows, np.maximum(i - 1, 0)], self._prev[idx[rows]])
                level = thr[reached]
                frac = np.where(hi > lo, (level - lo) / np.where(hi > lo, hi - lo, 1.0), 1.0)
                value = (first_cycle - 1 + i) + frac
            else:
                value = first_cycle + i
            self._values[idx[reached], nxt[reached]] = value
            nxt[reached] += 1
        self._next[idx] = nxt
        self._next_thr[idx] = self._thr[nxt]


def milestones(d_overall: np.ndarray, levels: Sequence[int] = MILESTONE_LEVELS,
               ) -> np.ndarray:
    """First cycle (1-based) with ``d_overall >= n/100`` along the last axis; 0 if never.

    Parameters
    ----------
    d_overall : numpy.ndarray
        Normalised deterioration histories, shape (..., N) [-].
    levels : sequence of int
        Strictly increasing levels n [%].

    Returns
    -------
    numpy.ndarray
        Shape (..., L) [flight cycles].
    """
    d = np.asarray(d_overall, dtype=float)
    flat = d.reshape(-1, d.shape[-1])
    tracker = MilestoneTracker(flat.shape[0], levels)
    if flat.shape[1]:
        tracker.update(flat)
    return tracker.milestones.reshape(d.shape[:-1] + (len(tracker.levels),))


def window_season(start: np.ndarray | int, flight: np.ndarray | int,
                  flights_per_season: int = DEFAULT_FLIGHTS_PER_SEASON) -> np.ndarray:
    """SEASONS index of 0-based ``flight`` in the window starting in season ``start``.

    Parameters
    ----------
    start : int or numpy.ndarray
        SEASONS index of the window's first season.
    flight : int or numpy.ndarray
        0-based flight number(s) [-]; broadcasts against ``start``.
    flights_per_season : int
        Flights per season [-] (docs/design.md s.3: 360 = 4 cycles/day x 90 days).

    Returns
    -------
    numpy.ndarray
        SEASONS index per flight (DJF -> MAM -> JJA -> SON, then around again).
    """
    return (np.asarray(start) + np.asarray(flight) // int(flights_per_season)) % 4


def season_window_doses(dose_by_season: Mapping[str, float], start: str, n_flights: int,
                        flights_per_season: int = DEFAULT_FLIGHTS_PER_SEASON) -> np.ndarray:
    """Per-flight doses of the season window starting in ``start``.

    Parameters
    ----------
    dose_by_season : mapping
        Return-flight dose per season (SEASONS keys) [kg in core; any unit works].
    start : str
        First season of the window.
    n_flights, flights_per_season : int
        Horizon and season length [flights].

    Returns
    -------
    numpy.ndarray
        (n_flights,) dose of each flight, in the input's unit.
    """
    i0 = season_index(start)
    fps = int(check_range('flights_per_season', flights_per_season, 1, 1e7))
    order = np.array([dose_by_season[s] for s in SEASONS], float)
    return order[window_season(i0, np.arange(n_flights), fps)]


def window_dose_table(dose_by_season: Mapping[str, float]) -> np.ndarray:
    """Per-season doses of the distinct season windows.

    Parameters
    ----------
    dose_by_season : mapping
        Dose per season (SEASONS keys), any unit.

    Returns
    -------
    numpy.ndarray
        (W, 4), W = 4 or 1: row w lists the doses from window w's first season on (row
        w = the window starting in SEASONS[w]); one row when the airport has no season.
    """
    vals = np.array([dose_by_season[s] for s in SEASONS], float)
    if np.all(vals == vals[0]):
        return np.full((1, 4), vals[0])
    return np.stack([np.roll(vals, -i) for i in range(4)])


def geometric_mean(x: np.ndarray, axis: int = 0) -> np.ndarray:
    """Geometric mean along ``axis``: the annualisation over season windows (docs/design.md s.3).

    Parameters
    ----------
    x : numpy.ndarray
        Values >= 0 (a 0 makes the mean 0; nan propagates).
    axis : int
        Axis of the windows.

    Returns
    -------
    numpy.ndarray
        exp(mean(log x)) along ``axis``, in the unit of ``x``.
    """
    with np.errstate(divide='ignore'):
        return np.exp(np.mean(np.log(x), axis=axis))


class SeasonWindowDoses:
    """Per-flight inlet doses of engines each flying its own season window (docs/design.md s.3).

    Engine e starts in season ``start[e]`` and cycles DJF -> MAM -> JJA -> SON,
    ``flights_per_season`` flights each, with the return-flight dose of its airport
    in that season. Doses are produced one flight at a time, so a long horizon
    needs no (E, N) array.

    Parameters
    ----------
    dose_by_season_kg : array_like
        (E, 4) per-flight dose of each engine in each season, SEASONS order [kg].
    start : array_like of int
        (E,) index into SEASONS of each engine's first season.
    flights_per_season : int
        Flights per season (default 360 = 4 cycles/day x 90 days).
    """

    def __init__(self, dose_by_season_kg: np.ndarray, start: np.ndarray,
                 flights_per_season: int = DEFAULT_FLIGHTS_PER_SEASON) -> None:
        table = check_finite_array('dose_by_season_kg', dose_by_season_kg, 0.0)
        if table.ndim != 2 or table.shape[1] != 4:
            raise HpcFoulError(f'dose_by_season_kg: expected shape (E, 4), got {table.shape}')
        st = np.asarray(start)
        if st.shape != (table.shape[0],) or not np.issubdtype(st.dtype, np.integer) \
                or np.any((st < 0) | (st > 3)):
            raise HpcFoulError('start: expected one season index in 0..3 per engine')
        self.flights_per_season = int(check_range('flights_per_season', flights_per_season,
                                                  1, 1e7))
        self.table_kg = table
        self.start = st.astype(np.int64)
        self._rows = np.arange(table.shape[0])
        self._season = -1
        self._dose = np.empty(table.shape[0])

    @property
    def n_engines(self) -> int:
        """Number of engines E."""
        return self.table_kg.shape[0]

    def season_index(self, flight: int) -> np.ndarray:
        """(E,) SEASONS index of 0-based ``flight`` for every engine."""
        return window_season(self.start, flight, self.flights_per_season)

    def dose_kg(self, flight: int) -> np.ndarray:
        """(E,) inlet dose of 0-based ``flight`` [kg] (a reused buffer; copy to keep)."""
        block = flight // self.flights_per_season
        if block != self._season:
            self._dose[:] = self.table_kg[self._rows, window_season(self.start, flight,
                                                                    self.flights_per_season)]
            self._season = block
        return self._dose

    def flights(self, n_flights: int, first: int = 0) -> Iterator[np.ndarray]:
        """Per-flight dose arrays [kg] for flights ``first .. first + n_flights - 1``."""
        for n in range(first, first + int(n_flights)):
            yield self.dose_kg(n)


def season_doses_kg(engine, environments: EnvironmentSet, airport: str,
                    profile: FlightProfile, flow: MassFlowModel | None = None,
                    period_s: float = 1.0) -> dict[str, float]:
    """Return-flight dose [kg] at ``airport`` for each season (SEASONS keys)."""
    env = environments[airport]
    return {s: flight_dose(engine, env, s, profile, flow=flow, period_s=period_s).dose_kg
            for s in SEASONS}


@dataclass(frozen=True)
class AnnualisedResult:
    """Four season windows run together and their geometric-mean aggregates.

    Masses and doses in kg; the ``*_mg`` properties are the edges' milligram views.
    """

    dose_by_season_kg: dict[str, float]
    n_flights: int
    window_milestones: dict[str, dict[str, int]]  # season -> {'N25': ...}
    milestones: dict[str, float]  # annualised (geometric mean), 'N25'...
    d_overall: np.ndarray  # (4, N) per window, SEASONS order
    mean_deposit_kg: np.ndarray  # (4, N, 4) per window, per stage, kg per blade
    annual_d_overall: np.ndarray  # (N,) geometric mean of the curves
    annual_deposit_kg: np.ndarray  # (N, 4)
    delta_eta: np.ndarray  # (4, N)

    @property
    def dose_by_season_mg(self) -> dict[str, float]:
        """Return-flight dose per season [mg]."""
        return {k: v * MG_PER_KG for k, v in self.dose_by_season_kg.items()}

    @property
    def mean_deposit_mg(self) -> np.ndarray:
        """(4, N, 4) mean deposit per blade [mg]."""
        return self.mean_deposit_kg * MG_PER_KG

    @property
    def annual_deposit_mg(self) -> np.ndarray:
        """(N, 4) annualised deposit per blade [mg]."""
        return self.annual_deposit_kg * MG_PER_KG


def annualised(chain: ChainModel, dose_by_season_kg: Mapping[str, float],
               flights_per_season: int = DEFAULT_FLIGHTS_PER_SEASON,
               n_flights: int | None = None, max_flights: int = 200_000) -> AnnualisedResult:
    """Run the four season windows (one vectorised pass) and aggregate them.

    ``dose_by_season_kg``: return-flight dose per season [kg]. Without ``n_flights`` the
    horizon starts at one year and doubles until every window reaches N90 (or
    ``max_flights``).
    """
    for s in SEASONS:
        check_range(f'dose_by_season_kg[{s}]', dose_by_season_kg.get(s, math.nan), 0.0)
    n = n_flights or 4 * flights_per_season
    while True:
        doses = np.stack([season_window_doses(dose_by_season_kg, s, n, flights_per_season)
                          for s in SEASONS])
        run = chain.run(doses)
        ms = milestones(run['d_overall'])
        if n_flights is not None or np.all(ms > 0) or n >= max_flights:
            break
        n = min(2 * n, max_flights)
    k = chain.constants
    mean_dep = ((k.stator_count * run['stator_kg'] + k.rotor_count * run['rotor_kg'])
                / (k.stator_count + k.rotor_count))
    names = [f'N{lv}' for lv in MILESTONE_LEVELS]
    window = {s: {nm: int(v) for nm, v in zip(names, ms[i])} for i, s in enumerate(SEASONS)}
    annual = {}
    for j, nm in enumerate(names):
        vals = ms[:, j]
        annual[nm] = float(geometric_mean(vals.astype(float))) if np.all(vals > 0) else math.nan
    return AnnualisedResult(
        dict(dose_by_season_kg), n, window, annual, run['d_overall'], mean_dep,
        geometric_mean(np.maximum(run['d_overall'], 0.0)), geometric_mean(mean_dep),
        run['delta_eta'])

"""Scenarios (DESIGN.md s.3): season windows, milestones, annualised and route studies.

A season window s is a sequence of flights starting in season s and cycling
DJF -> MAM -> JJA -> SON, ``flights_per_season`` flights each (default 360 =
4 cycles/day x 90 days). Annualised milestone = geometric mean over the four
windows of that window's milestone; annualised curves = geometric mean of the
four curves. N_n = first cycle with d_overall >= n/100.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..chain.dose import flight_dose
from ..chain.engine_flow import MassFlowModel
from ..chain.environment import SEASONS, EnvironmentSet, season_index
from ..chain.flight_profile import FlightProfile
from ..errors import HpcFoulError, check_range
from .model import MG, ChainModel, EngineState

__all__ = [
    'MILESTONE_LEVELS',
    'REFERENCE_MILESTONES',
    'AnnualisedResult',
    'annualised',
    'cycles_to_threshold',
    'milestones',
    'season_doses_mg',
    'season_window_doses',
]

MILESTONE_LEVELS: tuple[int, ...] = (25, 50, 75, 90)
# Paper Table cycle_milestones: in-service reference samples (Richardson et al. 1979,
# doi:10.2514/6.1979-1234; Sallee 1978, NASA CR-135448).
REFERENCE_MILESTONES: dict[str, dict[str, int]] = {
    'Richardson et al. (1979)': {'N25': 96, 'N50': 232, 'N75': 463, 'N90': 769},
    'Sallee (1978)': {'N25': 136, 'N50': 327, 'N75': 653, 'N90': 1085},
}
DEFAULT_FLIGHTS_PER_SEASON = 360


def milestones(d_overall: np.ndarray, levels: Sequence[int] = MILESTONE_LEVELS,
               ) -> np.ndarray:
    """First cycle (1-based) with ``d_overall >= n/100`` along the last axis; 0 if never."""
    d = np.asarray(d_overall, dtype=float)
    out = []
    for n in levels:
        reached = d >= n / 100.0
        first = np.argmax(reached, axis=-1) + 1
        out.append(np.where(reached.any(axis=-1), first, 0))
    return np.stack(out, axis=-1)


def season_window_doses(dose_by_season_mg: Mapping[str, float], start: str, n_flights: int,
                        flights_per_season: int = DEFAULT_FLIGHTS_PER_SEASON) -> np.ndarray:
    """Per-flight doses [mg] of the season window starting in ``start``."""
    i0 = season_index(start)
    fps = int(check_range('flights_per_season', flights_per_season, 1, 1e7))
    order = np.array([dose_by_season_mg[SEASONS[(i0 + k) % 4]] for k in range(4)], float)
    idx = (np.arange(n_flights) // fps) % 4
    return order[idx]


def season_doses_mg(engine, environments: EnvironmentSet, airport: str,
                    profile: FlightProfile, flow: MassFlowModel | None = None,
                    period_s: float = 1.0) -> dict[str, float]:
    """Return-flight dose [mg] at ``airport`` for each season."""
    env = environments[airport]
    return {s: flight_dose(engine, env, s, profile, flow=flow, period_s=period_s).dose_mg
            for s in SEASONS}


@dataclass(frozen=True)
class AnnualisedResult:
    """Four season windows run together and their geometric-mean aggregates."""

    dose_by_season_mg: dict[str, float]
    n_flights: int
    window_milestones: dict[str, dict[str, int]]  # season -> {'N25': ...}
    milestones: dict[str, float]  # annualised (geometric mean), 'N25'...
    d_overall: np.ndarray  # (4, N) per window, SEASONS order
    mean_deposit_mg: np.ndarray  # (4, N, 4) per window, per stage, mg per blade
    annual_d_overall: np.ndarray  # (N,) geometric mean of the curves
    annual_deposit_mg: np.ndarray  # (N, 4)
    delta_eta: np.ndarray  # (4, N)


def _geomean(x: np.ndarray, axis: int = 0) -> np.ndarray:
    with np.errstate(divide='ignore'):
        return np.exp(np.mean(np.log(x), axis=axis))


def annualised(chain: ChainModel, dose_by_season_mg: Mapping[str, float],
               flights_per_season: int = DEFAULT_FLIGHTS_PER_SEASON,
               n_flights: int | None = None, max_flights: int = 200_000) -> AnnualisedResult:
    """Run the four season windows (one vectorised pass) and aggregate them.

    Without ``n_flights`` the horizon starts at one year and doubles until every
    window reaches N90 (or ``max_flights``).
    """
    for s in SEASONS:
        check_range(f'dose_by_season_mg[{s}]', dose_by_season_mg.get(s, math.nan), 0.0)
    n = n_flights or 4 * flights_per_season
    while True:
        doses = np.stack([season_window_doses(dose_by_season_mg, s, n, flights_per_season)
                          for s in SEASONS]) * MG
        run = chain.run(doses)
        ms = milestones(run['d_overall'])
        if n_flights is not None or np.all(ms > 0) or n >= max_flights:
            break
        n = min(2 * n, max_flights)
    k = chain.constants
    mean_dep = ((k.stator_count * run['stator_kg'] + k.rotor_count * run['rotor_kg'])
                / (k.stator_count + k.rotor_count) / MG)
    names = [f'N{lv}' for lv in MILESTONE_LEVELS]
    window = {s: {nm: int(v) for nm, v in zip(names, ms[i])} for i, s in enumerate(SEASONS)}
    annual = {}
    for j, nm in enumerate(names):
        vals = ms[:, j]
        annual[nm] = float(_geomean(vals.astype(float))) if np.all(vals > 0) else math.nan
    return AnnualisedResult(
        dict(dose_by_season_mg), n, window, annual, run['d_overall'], mean_dep,
        _geomean(np.maximum(run['d_overall'], 0.0)), _geomean(mean_dep), run['delta_eta'])


def cycles_to_threshold(chain: ChainModel, state: EngineState, dose_mg: float,
                        threshold_delta_eta: float, max_cycles: int = 10_000_000) -> float:
    """Flights left until the loss ``-delta_eta`` reaches ``threshold_delta_eta``.

    Assumes every future flight has inlet dose ``dose_mg``. 0 if already reached,
    ``inf`` if never (zero dose, or a threshold above the asymptotic loss, or beyond
    ``max_cycles``). When the Layer-2 clips cannot bind
    (:attr:`DepositionConstants.path_independent`) k flights of dose D equal one
    of dose kD, so the answer is found exactly by bisection; otherwise flights are
    simulated one by one.
    """
    dose_mg = check_range('dose_mg', dose_mg, 0.0)
    thr = check_range('wash_threshold_delta_eta', threshold_delta_eta, 0.0, 1.0,
                      low_inclusive=False)
    s0 = np.asarray([state.stator_kg], float)
    r0 = np.asarray([state.rotor_kg], float)

    def loss_after(k: np.ndarray) -> np.ndarray:
        k = np.asarray(k, dtype=float)
        st = chain.step(np.repeat(s0, k.size, 0), np.repeat(r0, k.size, 0), k * dose_mg * MG)
        return -chain.performance(st.stator_kg, st.rotor_kg).delta_eta

    if -chain.performance(s0, r0).delta_eta[0] >= thr:
        return 0.0
    if dose_mg == 0.0 or -chain.delta_eta_inf < thr:
        return math.inf
    if chain.constants.path_independent:
        if loss_after(np.array([max_cycles]))[0] < thr:
            return math.inf
        lo, hi = 0, 1
        while loss_after(np.array([hi]))[0] < thr:
            lo, hi = hi, hi * 2
        while hi - lo > 1:  # loss(lo) < thr <= loss(hi)
            mid = (lo + hi) // 2
            if loss_after(np.array([mid]))[0] >= thr:
                hi = mid
            else:
                lo = mid
        return float(hi)
    s, r = s0, r0
    for k in range(1, max_cycles + 1):
        st = chain.step(s, r, np.array([dose_mg * MG]))
        s, r = st.stator_kg, st.rotor_kg
        if -chain.performance(s, r).delta_eta[0] >= thr:
            return float(k)
    return math.inf


def validate_dose_sequence(doses_mg: Sequence[float]) -> np.ndarray:
    """Doses as an array, each finite and >= 0, else :class:`HpcFoulError` naming the row."""
    arr = np.asarray(doses_mg, dtype=float)
    bad = ~np.isfinite(arr) | (arr < 0)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise HpcFoulError(f'dose_mg: row {i + 1} = {float(arr[i])!r} is outside the valid range '
                           '[0, inf) (finite)')
    return arr

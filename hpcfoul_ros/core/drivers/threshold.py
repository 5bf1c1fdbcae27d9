"""The wash-due event and the one deterministic search for the flights to it (docs/design.md s.13).

:func:`wash_due` defines the event once (ProgPy's ``threshold_met`` of the prognostics
model tests it too). :func:`flights_to_threshold` is the only deterministic
flights-to-threshold search: vectorised over states, each row with its own dose per
flight (optionally times a schedule), one horizon (:data:`HORIZON_FLIGHTS` unless a
caller passes its own). The engine tracker's ``cycles_to_threshold`` (through
:func:`cycles_to_threshold`), the prognostics truths and the probabilistic forecast
with neither walk nor scatter all call it; only the forecast's random walk and
scatter step flight by flight on their own (each flight draws).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..chain.kernel import ChainKernel
from ..constants import N_DEPOSITION_STAGES
from ..errors import HpcFoulError, check_range
from .model import ChainModel, EngineState

__all__ = ['HORIZON_FLIGHTS', 'cycles_to_threshold', 'flights_to_threshold', 'schedule_array',
           'wash_due']

# Horizon of the deterministic search [flights]: beyond it the answer is ``inf``. At 4
# flights a day 10,000,000 flights are ~6,800 years, so ``inf`` means "never" in practice;
# the doubling-then-bracketing search costs a few kernel calls, not a walk.
HORIZON_FLIGHTS = 10_000_000
_SPLIT = 64  # each bracket step splits (lo, hi] at 63 points in one kernel call
_CHUNK = 1024  # columns searched together (x 63 points: ~65k kernel columns, ~4 MB a buffer)


def wash_due(delta_eta: np.ndarray | float, threshold_delta_eta: float) -> np.ndarray:
    """The wash-due event, defined once: ``delta_eta <= -threshold_delta_eta`` (elementwise).

    Every time-to-event search (:func:`flights_to_threshold`, the prognostics forecast)
    and ProgPy's ``threshold_met`` of the prognostics model test this predicate.
    """
    return np.asarray(delta_eta) <= -threshold_delta_eta


def schedule_array(name: str, schedule: Any) -> np.ndarray:
    """A dose schedule as a flat float array: at least one flight, each finite and >= 0.

    Raises
    ------
    HpcFoulError
        Naming ``name`` and the valid range.
    """
    sched = np.asarray(schedule, float).reshape(-1)
    if sched.size == 0 or not np.all(np.isfinite(sched) & (sched >= 0.0)):
        raise HpcFoulError(f'{name}: outside the valid range [0, inf) (finite, at least one '
                           'flight)')
    return sched


def flights_to_threshold(kernel: ChainKernel, stator_kg: np.ndarray, rotor_kg: np.ndarray,
                         dose_kg: np.ndarray | float, threshold_delta_eta: float, *,
                         horizon_flights: int = HORIZON_FLIGHTS,
                         schedule: np.ndarray | None = None) -> np.ndarray:
    """Flights from now until :func:`wash_due`, for every state column (deterministic).

    Parameters
    ----------
    kernel : ChainKernel
        The Layers 2-4 kernel (one engine's parameters, any number of columns).
    stator_kg, rotor_kg : numpy.ndarray
        Per-blade masses (4, R) [kg] (not modified).
    dose_kg : float or numpy.ndarray
        Inlet dose of every future flight [kg], one for all columns or one per column
        (R,), finite and >= 0.
    threshold_delta_eta : float
        Loss at which a wash is due, in (0, 1] [-].
    horizon_flights : int
        Horizon [flights], >= 0: a column not due after this many flights gets ``inf``.
    schedule : numpy.ndarray, optional
        (L,) factors of future flights 1..L [-] (a schedule's nominal doses when
        ``dose_kg`` is an exposure multiplier), the same for every column; flight k's
        dose is ``dose_kg * schedule[min(k, L) - 1]`` (the last value repeats).

    Returns
    -------
    numpy.ndarray
        (R,) flights [-]: 0 if already due, ``inf`` if never (zero dose, a threshold above
        the asymptotic loss, or beyond the horizon).

    Notes
    -----
    When the Layer-2 clips cannot bind (:attr:`DepositionConstants.path_independent`)
    k flights leave the state one flight of their summed dose leaves, so the first due
    flight is found exactly on the cumulative dose: doubling, then brackets split 64 ways
    (63 points per column in one kernel call, for all columns together; the same answer
    as a bisection, the event being monotone in the flight count); otherwise all columns
    fly one flight per kernel call to the horizon. Both through the kernel.
    """
    n_st = N_DEPOSITION_STAGES
    s0 = np.ascontiguousarray(np.asarray(stator_kg, float).reshape(n_st, -1))
    r0 = np.ascontiguousarray(np.asarray(rotor_kg, float).reshape(n_st, -1))
    n = s0.shape[1]
    try:
        dose = np.array(np.broadcast_to(np.asarray(dose_kg, float), (n,)))
    except ValueError as err:
        raise HpcFoulError(f'dose_kg: expected one dose or one per state column ({n}), got '
                           f'shape {np.shape(dose_kg)}') from err
    if not np.all(np.isfinite(dose) & (dose >= 0.0)):
        raise HpcFoulError('dose_kg: outside the valid range [0, inf) (finite)')
    thr = check_range('threshold_delta_eta', threshold_delta_eta, 0.0, 1.0,
                      low_inclusive=False)
    horizon = int(check_range('horizon_flights', horizon_flights, 0.0))
    sched = None if schedule is None else schedule_array('schedule', schedule)
    out = np.full(n, math.inf)
    now = wash_due(kernel.delta_eta(s0, r0), thr)
    out[now] = 0.0
    if not wash_due(kernel.delta_eta_inf, thr) or (sched is not None
                                                    and not np.any(sched > 0.0)):
        return out
    live = np.flatnonzero(~now & (dose > 0.0))
    if live.size == 0:
        return out
    search = _bracket if kernel.constants.path_independent else _walk
    for lo in range(0, live.size, _CHUNK):
        cols = live[lo:lo + _CHUNK]
        out[cols] = search(kernel, np.ascontiguousarray(s0[:, cols]),
                           np.ascontiguousarray(r0[:, cols]), dose[cols], thr, horizon, sched)
    return out


def _cumulative(sched: np.ndarray | None, csum: np.ndarray | None, k: np.ndarray,
                ) -> np.ndarray:
    """Summed schedule factor of flights 1..k (k itself without a schedule) [-];
    ``csum``: 0 then the running sum of ``sched``."""
    if sched is None or csum is None:
        return k.astype(float)
    size = sched.size
    return np.where(k <= size, csum[np.minimum(k, size)], csum[size] + (k - size) * sched[-1])


def _bracket(kernel: ChainKernel, s0: np.ndarray, r0: np.ndarray, dose: np.ndarray,
            thr: float, horizon: int, sched: np.ndarray | None) -> np.ndarray:
    n = dose.size
    csum = None if sched is None else np.concatenate(([0.0], np.cumsum(sched)))

    def due_after(rows: np.ndarray, k: np.ndarray) -> np.ndarray:
        """(len(rows), m) bool: row ``rows[i]`` due after ``k[i, j]`` flights."""
        m = k.shape[1]
        s = np.repeat(s0[:, rows], m, axis=1)
        r = np.repeat(r0[:, rows], m, axis=1)
        total = np.ascontiguousarray((dose[rows, None] * _cumulative(sched, csum, k))
                                     .reshape(-1))
        kernel.step(s, r, total)
        return wash_due(kernel.delta_eta(s, r), thr).reshape(rows.size, m)

    out = np.full(n, math.inf)
    rows = np.arange(n)
    powers = 1 << np.arange(horizon.bit_length() + 1)  # the last >= horizon
    first = due_after(rows, np.tile(np.r_[horizon, powers], (n, 1)))
    rows = rows[first[:, 0]]  # the others are not due within the horizon
    if rows.size == 0:
        return out
    hit = first[first[:, 0], 1:]
    j = np.argmax(hit, axis=1)
    hi = powers[j].astype(np.int64)
    lo = np.where(j > 0, hi // 2, 0)
    none = ~hit[np.arange(rows.size), j]  # not due at any power (rounding): keep doubling
    while none.any():
        lo[none], hi[none] = hi[none], hi[none] * 2
        none[none] = ~due_after(rows[none], hi[none, None])[:, 0]
    grid = np.arange(1, _SPLIT)
    while True:
        act = np.flatnonzero(hi - lo > 1)  # not due after lo flights, due after hi
        if act.size == 0:
            break
        a, width = lo[act, None], (hi - lo)[act, None]
        points = a + width * grid // _SPLIT  # lo <= point < hi, every integer if narrow
        due = due_after(rows[act], points)
        # due is monotone in the flight count: the first due point closes the bracket
        # from above, the last one not due from below.
        hi[act] = np.where(due, points, hi[act, None]).min(axis=1)
        lo[act] = np.where(due, a, points).max(axis=1)
    out[rows] = hi
    return out


def _walk(kernel: ChainKernel, s0: np.ndarray, r0: np.ndarray, dose: np.ndarray,
          thr: float, horizon: int, sched: np.ndarray | None) -> np.ndarray:
    out = np.full(dose.size, math.inf)
    s, r, idx = s0.copy(), r0.copy(), np.arange(dose.size)
    for k in range(1, horizon + 1):
        d = dose if sched is None else dose * sched[min(k, sched.size) - 1]
        kernel.step(s, r, np.ascontiguousarray(d))
        hit = wash_due(kernel.delta_eta(s, r), thr)
        if hit.any():
            out[idx[hit]] = float(k)
            keep = ~hit
            s, r = np.ascontiguousarray(s[:, keep]), np.ascontiguousarray(r[:, keep])
            idx, dose = idx[keep], dose[keep]
            if idx.size == 0:
                break
    return out


def cycles_to_threshold(chain: ChainModel, state: EngineState, dose_kg: float,
                        threshold_delta_eta: float,
                        max_cycles: int = HORIZON_FLIGHTS) -> float:
    """Flights left until the loss ``-delta_eta`` reaches ``threshold_delta_eta``.

    One engine state through :func:`flights_to_threshold` (the one search).

    Parameters
    ----------
    chain : ChainModel
        Parameter set and its kernel.
    state : EngineState
        Current deposition state (per-blade masses [kg]).
    dose_kg : float
        Inlet dose of every future flight [kg], >= 0.
    threshold_delta_eta : float
        Loss at which a wash is due, in (0, 1] [-].
    max_cycles : int
        Horizon [flights] (:data:`HORIZON_FLIGHTS`).

    Returns
    -------
    float
        Flights from now [-]: 0 if already reached, ``inf`` if never (zero dose, a
        threshold above the asymptotic loss, or beyond ``max_cycles``).
    """
    dose_kg = check_range('dose_kg', dose_kg, 0.0)
    thr = check_range('wash_threshold_delta_eta', threshold_delta_eta, 0.0, 1.0,
                      low_inclusive=False)
    return float(flights_to_threshold(chain.kernel, np.asarray(state.stator_kg, float),
                                      np.asarray(state.rotor_kg, float), dose_kg, thr,
                                      horizon_flights=max_cycles)[0])

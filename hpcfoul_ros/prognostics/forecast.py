"""Forecast of flights to the wash threshold, with bounds, on the vectorised kernel.

Uncertainty comes from three sources, all seeded:

- the posterior of the engine's state (samples of the 9 states from the estimator);
- the exposure random walk: ``log_exposure`` keeps walking after every flight with
  the model's process noise (as ProgPy's MonteCarlo applies it);
- exposure scatter: every future flight's dose is the nominal dose times a
  lognormal factor ``exp(s*eps - s**2/2)`` (mean 1, so the nominal dose stays the
  mean dose), independent flight to flight (:data:`DEFAULT_DOSE_SCATTER_SD`).

:func:`forecast_cycles` advances all (engine, sample) rows together, one kernel
pass per flight (each flight draws its walk and scatter), and drops rows as they cross
the threshold; with neither walk nor scatter it is deterministic and is the one search,
:func:`hpcfoul_ros.core.drivers.threshold.flights_to_threshold`.
:func:`progpy_forecast` runs ProgPy's ``MonteCarlo`` predictor on the same model
and the same three sources (the reference the vectorised path is tested against).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from ..core.chain.kernel import ChainKernel
from ..core.constants import N_DEPOSITION_STAGES
from ..core.drivers.threshold import flights_to_threshold, schedule_array, wash_due
from ..core.errors import HpcFoulError, check_range
from ..core.units import MG_PER_KG
from .engine_model import HpcFoulingPrognosticsModel

__all__ = ['DEFAULT_DOSE_SCATTER_SD', 'DEFAULT_MAX_FLIGHTS', 'ScatteredLoading', 'dose_factors',
           'fleet_forecast', 'future_dose_argument',
           'forecast_cycles', 'progpy_forecast', 'quantiles']

# Flight-to-flight lognormal dose factor, sd of its log [-]. Assumption with a basis:
# column aerosol optical depth at a site is close to lognormal day to day with a
# geometric sd of about 1.5-2 (O'Neill et al. 2000, Geophys. Res. Lett. 27, AERONET
# multi-site statistics), i.e. sd of the log 0.4-0.7; 0.5 is the middle. Along a
# flight the dose integrates over the 0-6 km column and two airports, which can only
# narrow the spread, so 0.5 is on the wide side. Range 0.3-0.8 (docs/prognostics.md).
DEFAULT_DOSE_SCATTER_SD = 0.5
# Horizon of the probabilistic walk [flights] (one kernel pass per flight, so it is
# walked, not bisected): rows not due by then count as ``inf``. The deterministic search
# has its own, core.drivers.threshold.HORIZON_FLIGHTS; forecast_cycles passes this one on
# when it routes a walk- and scatter-free call there.
DEFAULT_MAX_FLIGHTS = 100_000
_BLOCK = 65536


def dose_factors(rng: np.random.Generator, sd: float, n: int) -> np.ndarray:
    """n lognormal dose factors exp(sd*eps - sd**2/2) (mean 1) [-]."""
    if sd == 0.0:
        return np.ones(n)
    return np.exp(sd * rng.standard_normal(n) - 0.5 * sd * sd)


def forecast_cycles(kernel: ChainKernel, states: np.ndarray, future_dose_kg: float,
                    threshold_delta_eta: float, walk_sd: float, scatter_sd: float,
                    rng: np.random.Generator, max_flights: int = DEFAULT_MAX_FLIGHTS,
                    schedule_kg: np.ndarray | None = None) -> np.ndarray:
    """Flights until the wash-due event (:func:`~hpcfoul_ros.core.drivers.threshold.wash_due`)
    for every row of ``states``.

    Parameters
    ----------
    kernel : ChainKernel
        The in-place Layers 2-4 kernel.
    states : numpy.ndarray
        Shape (R, 9): per-blade stator (4), rotor (4) masses [kg] and log_exposure [-].
    future_dose_kg : float or numpy.ndarray
        Nominal dose of every future flight [kg], one for all rows or one per row (R,).
    threshold_delta_eta : float
        Loss at which a wash is due [-].
    walk_sd, scatter_sd : float
        Random-walk sd of log_exposure per flight and lognormal dose-factor sd [-].
    rng : numpy.random.Generator
        Source of the walk and scatter draws.
    max_flights : int
        Horizon [flights]; rows not crossing by then get ``inf`` (with ``walk_sd`` and
        ``scatter_sd`` both 0 it is the one search's ``horizon_flights``).
    schedule_kg : numpy.ndarray, optional
        (L,) nominal dose of future flights 1..L [kg] (a schedule: airports and seasons as
        they come, :mod:`.schedule`), the same for every row; when given it replaces
        ``future_dose_kg``; beyond flight L the last value repeats.

    Returns
    -------
    numpy.ndarray
        (R,) flights from now (0 if already at the threshold; ``inf`` if never).

    Notes
    -----
    With ``walk_sd == scatter_sd == 0`` nothing is drawn: each row flies
    ``future_dose_kg * exp(log_exposure)`` (times the schedule) through the one
    deterministic search, :func:`~hpcfoul_ros.core.drivers.threshold.flights_to_threshold`.
    """
    sched = None
    if schedule_kg is not None:
        sched = schedule_array('schedule_kg', schedule_kg)
        future_dose_kg = 1.0
    dose = np.broadcast_to(np.asarray(future_dose_kg, float), (np.shape(states)[0],))
    if not np.all(np.isfinite(dose) & (dose >= 0.0)):
        raise HpcFoulError('future_dose_kg: outside the valid range [0, inf) (finite)')
    thr = check_range('threshold_delta_eta', threshold_delta_eta, 0.0, 1.0,
                      low_inclusive=False)
    walk = check_range('walk_sd', walk_sd, 0.0, 1.0)
    scat = check_range('scatter_sd', scatter_sd, 0.0, 3.0)
    states = np.asarray(states, float)
    if walk == 0.0 and scat == 0.0:
        n_st = N_DEPOSITION_STAGES
        return flights_to_threshold(kernel, states[:, :n_st].T, states[:, n_st:2 * n_st].T,
                                    dose * np.exp(states[:, 2 * n_st]), thr,
                                    horizon_flights=int(max_flights), schedule=sched)
    out = np.full(states.shape[0], math.inf)
    for lo in range(0, states.shape[0], _BLOCK):
        block = states[lo:lo + _BLOCK]
        out[lo:lo + block.shape[0]] = _forecast_block(kernel, block, dose[lo:lo + _BLOCK], thr,
                                                      walk, scat, rng, int(max_flights),
                                                      sched)
    return out


def _forecast_block(kernel: ChainKernel, states: np.ndarray, dose: np.ndarray, thr: float,
                    walk: float, scat: float, rng: np.random.Generator, max_flights: int,
                    sched: np.ndarray | None = None) -> np.ndarray:
    n = states.shape[0]
    n_st = N_DEPOSITION_STAGES
    s = np.ascontiguousarray(states[:, :n_st].T)
    r = np.ascontiguousarray(states[:, n_st:2 * n_st].T)
    le = states[:, 2 * n_st].copy()
    dose = np.array(dose, float)
    idx = np.arange(n)
    out = np.full(n, math.inf)
    eta = np.empty(n)
    de = np.empty(n)
    kernel.performance(s, r, eta, delta_eta=de)
    done = wash_due(de, thr)
    out[done] = 0.0
    # A zero future dose (or an all-zero schedule) never reaches the threshold.
    keep = ~done & (dose > 0.0) & (sched is None or bool(np.any(sched > 0.0)))
    s, r = np.ascontiguousarray(s[:, keep]), np.ascontiguousarray(r[:, keep])
    le, idx, eta, de, dose = le[keep], idx[keep], eta[keep], de[keep], dose[keep]
    for k in range(1, max_flights + 1):
        if idx.size == 0:
            break
        m = idx.size
        d = dose * dose_factors(rng, scat, m) * np.exp(le)
        if sched is not None:
            d *= sched[min(k, sched.size) - 1]
        kernel.step(s, r, d)
        if walk:
            le += walk * rng.standard_normal(m)
        kernel.performance(s, r, eta, delta_eta=de)
        hit = wash_due(de, thr)
        if hit.any():
            out[idx[hit]] = float(k)
            keep = ~hit
            s, r = np.ascontiguousarray(s[:, keep]), np.ascontiguousarray(r[:, keep])
            le, idx, eta, de, dose = le[keep], idx[keep], eta[keep], de[keep], dose[keep]
    return out


def fleet_forecast(kernel: ChainKernel, states: np.ndarray, future_dose_kg: np.ndarray,
                   threshold_delta_eta: float, walk_sd: float, scatter_sd: float,
                   rng: np.random.Generator, max_flights: int = DEFAULT_MAX_FLIGHTS,
                   ) -> np.ndarray:
    """P5/P50/P95 flights to the threshold for each engine of a fleet.

    ``states`` has shape (E, S, 9): S posterior samples per engine; ``future_dose_kg``
    (E,) each engine's nominal future dose [kg]. All E*S rows advance together on the
    kernel. Returns (E, 3).
    """
    states = np.asarray(states, float)
    n_eng, n_smp, _ = states.shape
    dose = np.repeat(np.broadcast_to(np.asarray(future_dose_kg, float), (n_eng,)), n_smp)
    cyc = forecast_cycles(kernel, states.reshape(n_eng * n_smp, -1), dose, threshold_delta_eta,
                          walk_sd, scatter_sd, rng, max_flights).reshape(n_eng, n_smp)
    return np.quantile(cyc, [0.05, 0.5, 0.95], axis=1, method='inverted_cdf').T


def future_dose_argument(future_dose_mg: float | np.ndarray,
                         ) -> tuple[float, np.ndarray | None]:
    """``(representative dose [mg], schedule [kg] or None)`` of a future-dose argument.

    A number: every future flight's nominal dose (> 0); a 1-D array: the schedule's
    nominal dose of future flights 1..L [mg] (:mod:`.schedule`), its mean representative.
    """
    arr = np.asarray(future_dose_mg, float)
    if arr.ndim == 0:
        return check_range('future_dose_mg', float(arr), 0.0, low_inclusive=False), None
    if arr.size == 0 or not np.all(np.isfinite(arr) & (arr >= 0.0)) or not np.any(arr > 0):
        raise HpcFoulError('future_dose_mg: a schedule of finite doses >= 0 [mg] with at '
                           'least one above 0')
    return float(arr.mean()), arr / MG_PER_KG


def quantiles(cycles: np.ndarray, q: tuple[float, ...] = (0.05, 0.5, 0.95)) -> list[float]:
    """Quantiles of forecast cycles (``inf`` rows count as beyond the horizon)."""
    c = np.asarray(cycles, float)
    return [float(np.quantile(c, p, method='inverted_cdf')) for p in q]


class ScatteredLoading:
    """ProgPy future-loading function: nominal dose times a seeded lognormal factor."""

    def __init__(self, model: HpcFoulingPrognosticsModel, dose_kg: float, scatter_sd: float,
                 seed: int) -> None:
        self.model = model
        self.dose_kg = check_range('dose_kg', dose_kg, 0.0)
        self.scatter_sd = check_range('scatter_sd', scatter_sd, 0.0, 3.0)
        self.rng = np.random.default_rng(seed)

    def __call__(self, t: float, x: Any = None) -> Any:
        f = dose_factors(self.rng, self.scatter_sd, 1)[0]
        return self.model.InputContainer({'dose_kg': self.dose_kg * f})


def progpy_forecast(model: HpcFoulingPrognosticsModel, states: np.ndarray,
                    future_dose_kg: float, scatter_sd: float, seed: int,
                    horizon: float = DEFAULT_MAX_FLIGHTS,
                    loading: Callable[[float, Any], Any] | None = None) -> np.ndarray:
    """Flights to ``wash_due`` per state sample with ProgPy's MonteCarlo predictor.

    ``model``'s process noise supplies the exposure random walk (ProgPy draws it
    from numpy's global generator, seeded here with ``seed``).
    """
    import warnings

    from progpy.predictors import MonteCarlo
    from progpy.uncertain_data import UnweightedSamples

    states = np.asarray(states, float)
    np.random.seed(int(seed))
    samples = UnweightedSamples([model.StateContainer(row[:, None]) for row in states],
                                _type=model.StateContainer)
    load = loading or ScatteredLoading(model, future_dose_kg, scatter_sd, seed + 1)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        mc = MonteCarlo(model)
        res = mc.predict(samples, load, dt=1.0, save_freq=1e99, horizon=horizon,
                         n_samples=len(states))
    toe = [t.get('wash_due') for t in res.time_of_event]
    return np.array([math.inf if t is None else float(t) for t in toe])

"""Seeded validation of the estimator on synthetic engines (issue 11 item 6).

Each engine has a hidden exposure multiplier drawn uniformly in [0.5, 2], flies
``n_flights`` of an airport's annual season mix (the four season windows of
``core.drivers.scenarios``, one year = ``flights_per_year`` flights, the start
season cycling engine to engine), optionally washed mid-history, and is measured
after every flight with Gaussian noise. The filter sees only the nominal doses
and the measurements; its posterior and forecast are compared with the truth:
the multiplier, and the flights to the wash threshold of the noise-free hidden
engine flying on at the current season's nominal dose times its multiplier.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..core.chain.environment import SEASONS
from ..core.chain.kernel import ChainKernel
from ..core.drivers.threshold import HORIZON_FLIGHTS, flights_to_threshold
from ..core.units import MG_PER_KG
from .engine_model import HpcFoulingPrognosticsModel
from .estimator import DEFAULT_PRIOR_LOG_SD, Z90, EngineEstimator
from .forecast import DEFAULT_DOSE_SCATTER_SD, forecast_cycles, quantiles
from .synthetic import annual_mix_doses_mg, synthetic_engine

__all__ = ['EngineOutcome', 'P50Bound', 'p50_bound', 'validate']


@dataclass(frozen=True)
class EngineOutcome:
    """One synthetic engine's truth and the filter's answer after the last flight."""

    multiplier: float
    multiplier_mean: float
    multiplier_p05: float
    multiplier_p95: float
    truth_cycles: float
    cycles_p05: float
    cycles_p50: float
    cycles_p95: float

    @property
    def multiplier_error(self) -> float:
        return self.multiplier_mean / self.multiplier - 1.0

    @property
    def log_sd(self) -> float:
        """sd of log m implied by the 90 % interval (exact for the UKF's lognormal) [-]."""
        return (math.log(self.multiplier_p95) - math.log(self.multiplier_p05)) / (2 * Z90)

    @property
    def covered(self) -> bool:
        return self.multiplier_p05 <= self.multiplier <= self.multiplier_p95


def validate(dose_by_season_mg: Mapping[str, float], *, n_engines: int = 100,
             n_flights: int = 400, kind: str = 'ukf', noise_sd: float = 1e-3,
             seed: int = 0, wash_cycle: int | None = None, wash_recovery: float = 0.8,
             flights_per_year: int = 400, n_particles: int = 1000,
             forecast_samples: int = 1000, scatter_sd: float = DEFAULT_DOSE_SCATTER_SD,
             model: HpcFoulingPrognosticsModel | None = None,
             progress: Callable[[EngineOutcome], None] | None = None) -> list[EngineOutcome]:
    """Run the seeded synthetic-engine study; one :class:`EngineOutcome` per engine.

    ``progress``, if given, is called with each engine's outcome as it is done.
    """
    model = model or HpcFoulingPrognosticsModel(measurement_noise={'delta_eta': noise_sd})
    fleet = ChainKernel(model.kernel.chain.engine, block=forecast_samples)
    thr = float(model['wash_threshold_delta_eta'])
    walk = float(model['process_noise']['log_exposure'])
    rng = np.random.default_rng(seed)
    fps = max(1, flights_per_year // 4)
    out = []
    for e in range(n_engines):
        mult = float(rng.uniform(0.5, 2.0))
        start = SEASONS[e % 4]
        doses = annual_mix_doses_mg(dose_by_season_mg, n_flights, start, flights_per_year)
        washes = {wash_cycle: wash_recovery} if wash_cycle else {}
        eng = synthetic_engine(model.kernel, doses, mult, noise_sd, rng, washes)
        est = EngineEstimator(model, kind, seed=seed * 100_003 + e, n_particles=n_particles)
        for n in range(n_flights):
            est.flight(doses[n] / MG_PER_KG, float(eng.measured_delta_eta[n]))
            if n + 1 in washes:
                est.wash(washes[n + 1])
        s = est.summary(seed=e)
        future = dose_by_season_mg[SEASONS[(SEASONS.index(start) + n_flights // fps) % 4]]
        truth = flights_to_threshold(fleet, eng.stator_kg, eng.rotor_kg,
                                     mult * future / MG_PER_KG, thr)[0]
        samples = est.state_samples(forecast_samples, rng)
        cyc = forecast_cycles(fleet, samples, future / MG_PER_KG, thr, walk, scatter_sd, rng)
        p05, p50, p95 = quantiles(cyc)
        out.append(EngineOutcome(mult, s.multiplier_mean, s.multiplier_p05, s.multiplier_p95,
                                 float(truth), p05, p50, p95))
        if progress is not None:
            progress(out[-1])
    return out


# -- the Cramer-Rao bound of the cycles P50 target ---------------------------------------
@dataclass(frozen=True)
class P50Bound:
    """What any estimator can know about one synthetic engine (:func:`p50_bound`).

    ``log_sd_constant``: the Cramer-Rao lower bound on the sd of an unbiased estimate
    of the constant log multiplier (the truth's model: no walk, no prior) [-].
    ``log_sd_walk``: the Bayesian (Van Trees) bound on the sd of the final
    ``log_exposure`` under the filters' own model (prior sd and per-flight random
    walk) [-]. ``truth_cycles``: flights to the threshold of the noise-free engine,
    continuous (linear between flights) [-]; ``dcycles_dlog``: its derivative in
    log m [flights]. ``p_within_*``: probability that an efficient (Gaussian,
    bound-variance) estimate of log m gives flights within ``tolerance`` of the
    truth's (linearised) [-].
    """

    multiplier: float
    log_sd_constant: float
    log_sd_walk: float
    truth_cycles: float
    dcycles_dlog: float
    p_within_constant: float
    p_within_walk: float


def _fly(kernel: ChainKernel, dose_kg: np.ndarray, washes: Mapping[int, float],
         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fly each row's doses (R, N) from clean: delta_eta after each flight (R, N), masses."""
    rows, n_flights = dose_kg.shape
    s, r = kernel.clean_state(rows)
    de = np.empty((rows, n_flights))
    for n in range(n_flights):
        kernel.step(s, r, np.ascontiguousarray(dose_kg[:, n]))
        if n + 1 in washes:
            kernel.wash(s, r, washes[n + 1])
        kernel.delta_eta(s, r, de[:, n])
    return de, s, r


def _cycles_continuous(kernel: ChainKernel, s: np.ndarray, r: np.ndarray,
                       dose_kg: np.ndarray, thr: float, max_flights: int) -> np.ndarray:
    """Flights to the wash-due event per row, linear between flights (0 if already).

    The whole flight k is the one search's
    (:func:`~hpcfoul_ros.core.drivers.threshold.flights_to_threshold`); the crossing is
    then interpolated in the loss between flights k - 1 and k (a real-valued flight count
    for the finite-difference slope, which the whole-flight count cannot give).
    """
    k = flights_to_threshold(kernel, s, r, dose_kg, thr, horizon_flights=max_flights)
    out = k.copy()
    rows = np.flatnonzero(np.isfinite(k) & (k > 0))
    if rows.size == 0:
        return out
    s, r = np.ascontiguousarray(s[:, rows]), np.ascontiguousarray(r[:, rows])
    dose, n_before = dose_kg[rows], k[rows] - 1.0
    if kernel.constants.path_independent:  # k - 1 flights = one of their summed dose
        kernel.step(s, r, dose * n_before)
    else:
        for j in range(int(n_before.max())):
            kernel.step(s, r, np.where(j < n_before, dose, 0.0))
    before = -kernel.delta_eta(s, r)
    kernel.step(s, r, np.ascontiguousarray(dose))
    after = -kernel.delta_eta(s, r)
    out[rows] = n_before + (thr - before) / (after - before)
    return out


def p50_bound(dose_by_season_mg: Mapping[str, float], multipliers: Sequence[float], *,
              n_flights: int = 400, noise_sd: float = 1e-3, wash_cycle: int | None = None,
              wash_recovery: float = 0.8, flights_per_year: int = 400,
              tolerance: float = 0.10, model: HpcFoulingPrognosticsModel | None = None,
              prior_log_sd: float = DEFAULT_PRIOR_LOG_SD, step: float = 1e-3,
              walk: bool = True, max_flights: int = HORIZON_FLIGHTS) -> list[P50Bound]:
    """Best-case accuracy of ``cycles_to_threshold`` P50 for the engines of :func:`validate`.

    Engine ``e`` has multiplier ``multipliers[e]`` and starts in season ``e % 4``, flies
    the same doses and washes as in :func:`validate`, and is measured after every
    flight with sd ``noise_sd``. Sensitivities come from central finite differences
    (``step`` in log m) through the core kernel along the noise-free truth: s_n =
    d delta_eta_n / d log m for the whole history (constant multiplier; Fisher
    information sum_n s_n**2 / sigma**2), and G[n, k] = d delta_eta_n / d log m_k of
    every measurement to the log multiplier of every single flight (walk bound: the
    last diagonal element of (G^T G / sigma**2 + prior precision)^-1, the prior
    being the filters' path model: ``prior_log_sd`` at flight 1, the model's
    ``log_exposure`` process noise per flight after). Either sd times ``dcycles_dlog``
    is the sd of the flights forecast from an efficient estimate. ``walk=False`` skips
    the walk bound (N+1 kernel histories per engine; its fields are then NaN); with a
    zero walk the walk bound is its limit, one constant log m with the prior:
    (prior_log_sd**-2 + sum_n s_n**2 / sigma**2)**-1/2.

    Parameters
    ----------
    dose_by_season_mg : mapping
        Return-flight dose per season [mg] (edge unit, as :func:`validate`).
    multipliers : array_like
        Hidden exposure multiplier of each engine, in engine order [-].
    n_flights, flights_per_year, wash_cycle, wash_recovery, noise_sd
        As :func:`validate` [flights, flights, cycle, -, -].
    tolerance : float
        Relative band of the P50 target [-] (issue 11: 0.10).
    model : HpcFoulingPrognosticsModel, optional
        Threshold and ``log_exposure`` walk of the filters.
    prior_log_sd : float
        The filters' prior sd of log_exposure [-].
    step : float
        Finite-difference step in log m [-].

    Returns
    -------
    list of P50Bound
        One per engine.

    Notes
    -----
    The probability is for an efficient estimator, Gaussian with the bound's variance
    (what the UKF aims at, and the large-sample limit of any estimator); it is
    linearised in log m and ignores the forecast's rounding to whole flights. The
    forecast's dose scatter and future walk only add spread, so the figures are
    optimistic for the filters' P50. Eqs. (stator), (clip), (rotor), (throughdose)
    and (fprogress)-(etaHPC) through :class:`ChainKernel`, as everywhere.
    """
    from scipy.stats import norm

    model = model or HpcFoulingPrognosticsModel(measurement_noise={'delta_eta': noise_sd})
    kernel = ChainKernel(model.kernel.chain.engine)
    thr = float(model['wash_threshold_delta_eta'])
    # The walk as the model holds it now (EngineEstimator keeps it; ProgPy's own
    # UnscentedKalmanFilter run directly on a model sets it to 0 there, ProgPy 1.9).
    q = float(model['process_noise']['log_exposure']) ** 2
    washes = {wash_cycle: wash_recovery} if wash_cycle else {}
    fps = max(1, flights_per_year // 4)
    n = int(n_flights)
    mult = np.asarray(multipliers, float)
    starts = [SEASONS[e % 4] for e in range(mult.size)]
    doses = mult[:, None] * np.array([annual_mix_doses_mg(dose_by_season_mg, n, st,
                                                          flights_per_year)
                                      for st in starts]) / MG_PER_KG
    future = mult * np.array([dose_by_season_mg[SEASONS[(SEASONS.index(st) + n // fps) % 4]]
                              for st in starts]) / MG_PER_KG
    # Whole history at log m and log m +- step: the constant-multiplier sensitivity and
    # the truth's flights to the threshold with their slope.
    factor = np.repeat(np.exp([[0.0, step, -step]]), mult.size, axis=0).ravel()
    de3, s3, r3 = _fly(kernel, np.repeat(doses, 3, axis=0) * factor[:, None], washes)
    cyc = _cycles_continuous(kernel, s3, r3, np.repeat(future, 3) * factor, thr,
                             max_flights).reshape(-1, 3)
    sens = ((de3[1::3] - de3[2::3]) / (2 * step))  # (E, N)
    if walk and q > 0.0:
        # Prior precision of the filters' path phi_1..phi_N (phi_k: log m of flight k):
        # phi_1 ~ N(0, prior_log_sd^2), phi_{k+1} - phi_k ~ N(0, q).
        eye = np.eye(n)
        diff = eye - np.eye(n, k=-1)
        prec = diff.T @ np.diag([prior_log_sd ** -2] + [1.0 / q] * (n - 1)) @ diff
        pert = np.vstack([np.exp(step * eye), np.exp(-step * eye)])
    out = []
    for e in range(mult.size):
        sd_const = noise_sd / math.sqrt(float(sens[e] @ sens[e]))
        sd_walk = math.nan
        if walk and q > 0.0:
            de = _fly(kernel, doses[e] * pert, washes)[0]
            g = (de[:n] - de[n:]).T / (2 * step)  # G[n, k]
            info = prec + g.T @ g / noise_sd ** 2
            sd_walk = math.sqrt(float(np.linalg.inv(info)[-1, -1]) + q)
        elif walk:  # no walk: the path is one constant, known a priori to prior_log_sd
            sd_walk = 1.0 / math.sqrt(prior_log_sd ** -2 + sd_const ** -2)
        truth, plus, minus = cyc[e]
        slope = float(plus - minus) / (2 * step) if truth > 0 else 0.0
        p = [float(2 * norm.cdf(tolerance * truth / (abs(slope) * sd)) - 1)
             if truth > 0 and slope != 0 else 1.0 for sd in (sd_const, sd_walk)]
        p[1] = p[1] if walk else math.nan
        out.append(P50Bound(float(mult[e]), sd_const, sd_walk, float(truth), slope, *p))
    return out

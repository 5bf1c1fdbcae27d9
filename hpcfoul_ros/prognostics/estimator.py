"""Flight-by-flight state estimation of one engine with ProgPy's UKF or particle filter.

:class:`EngineEstimator` drives ``progpy.state_estimators.UnscentedKalmanFilter``
or ``ParticleFilter`` on :class:`HpcFoulingPrognosticsModel`, one call per flight:

- a flight with a measured ``delta_eta`` is one ProgPy ``estimate`` step (predict
  with the flight's nominal dose, update with the measurement and its sigma);
- a flight without a measurement (a gap) is a prediction only: the UKF's
  filterpy ``predict`` with the model's transition, or the particles advanced by
  the model's ``next_state`` and process noise (no weighting, no resampling);
- a wash is the model's state jump: for the UKF the exact linear map of mean and
  covariance (x -> A x, P -> A P A^T), for the particles the jump of each one.

ProgPy draws its noise from numpy's global generator; :class:`EngineEstimator`
seeds it (``seed``) so that a run is reproducible.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from filterpy.monte_carlo import systematic_resample
from progpy.state_estimators import ParticleFilter, UnscentedKalmanFilter
from progpy.uncertain_data import MultivariateNormalDist

from ..core.errors import HpcFoulError, check_choice, check_range
from .engine_model import MASS_STATES, N_STAGES, HpcFoulingPrognosticsModel

__all__ = ['DEFAULT_PRIOR_LOG_SD', 'EngineEstimator', 'EstimateSummary', 'FILTERS']

FILTERS = ('ukf', 'pf')
# Prior sd of log_exposure [-]: 0.5 puts the multipliers 0.5 and 2 (the spread the
# validation of issue 11 assumes for dust data vs real engines) at -+1.4 sd.
DEFAULT_PRIOR_LOG_SD = 0.5
Z90 = 1.6448536269514722  # standard normal 95 % quantile (two-sided 90 % interval)
# Mass-state jitter for the UKF [kg per blade, per flight]: keeps the 9x9 covariance
# positive definite (the masses are nearly functions of log_exposure and the dose
# history); 1e-10 kg is 1e-4 mg, six orders below a blade's saturation mass.
UKF_MASS_JITTER_KG = 1e-10


@dataclass(frozen=True)
class EstimateSummary:
    """Posterior of one engine after ``cycles`` flights (docs/design.md s.8 keys)."""

    cycles: int
    measurements: int
    multiplier_mean: float
    multiplier_sd: float
    multiplier_p05: float
    multiplier_p95: float
    delta_eta_mean: float
    delta_eta_sd: float

    def to_dict(self) -> dict[str, Any]:
        return {'cycles': self.cycles, 'measurements': self.measurements,
                'exposure_multiplier': {'mean': self.multiplier_mean, 'sd': self.multiplier_sd,
                                        'p05': self.multiplier_p05, 'p95': self.multiplier_p95},
                'delta_eta': {'mean': self.delta_eta_mean, 'sd': self.delta_eta_sd}}


class EngineEstimator:
    """One engine's posterior state, advanced flight by flight.

    Parameters
    ----------
    model : HpcFoulingPrognosticsModel
        The engine model (its process noise sets the exposure random walk).
    kind : {'ukf', 'pf'}
        ProgPy's UnscentedKalmanFilter or ParticleFilter.
    stator_kg, rotor_kg : array_like, optional
        Known per-blade masses at the start (default clean) [kg].
    prior_log_sd : float
        Prior sd of log_exposure around 0 (multiplier 1) [-].
    n_particles : int
        Particles of the particle filter.
    seed : int
        Seed of numpy's global generator that ProgPy draws from.
    cycles : int
        Flights already flown at the start (the time origin).
    """

    def __init__(self, model: HpcFoulingPrognosticsModel, kind: str = 'ukf', *,
                 stator_kg: Any = None, rotor_kg: Any = None,
                 prior_log_sd: float = DEFAULT_PRIOR_LOG_SD, prior_log_mean: float = 0.0,
                 n_particles: int = 1000, seed: int = 0, cycles: int = 0,
                 moments: tuple[Any, Any] | None = None) -> None:
        self.model = model
        self.kind = check_choice('filter', kind, FILTERS)
        sd = check_range('prior_log_sd', prior_log_sd, 0.0, 5.0, low_inclusive=False)
        np.random.seed(int(seed))
        x0 = model.initial_state(stator_kg, rotor_kg, prior_log_mean)
        mean = np.asarray(x0.matrix, float)[:, 0]
        cov = np.diag([UKF_MASS_JITTER_KG ** 2] * len(MASS_STATES) + [sd ** 2])
        if moments is not None:  # a stored posterior (mean (9,), covariance (9, 9))
            mean = np.asarray(moments[0], float).reshape(-1)
            cov = _sym(np.asarray(moments[1], float))
            if mean.shape != (len(model.states),) or cov.shape != (mean.size,) * 2 \
                    or not (np.all(np.isfinite(mean)) and np.all(np.isfinite(cov))):
                raise HpcFoulError('estimate moments: expected a finite mean of 9 values and '
                                   'a 9x9 covariance')
        prior = MultivariateNormalDist(model.states, mean, cov)
        self.cycles = int(cycles)
        self.measurements = 0
        walk = float(model['process_noise']['log_exposure'])
        self._sigma = float(model['measurement_noise']['delta_eta'])
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')
            if self.kind == 'ukf':
                q = np.diag([UKF_MASS_JITTER_KG ** 2] * len(MASS_STATES) + [walk ** 2])
                self.filter = UnscentedKalmanFilter(
                    model, prior, Q=q, R=np.array([[self._sigma ** 2]]), alpha=1.0,
                    beta=2.0, kappa=0.0, t0=float(self.cycles), dt=1.0)
            else:
                n = int(check_range('n_particles', n_particles, 10, 1e7))
                self.filter = ParticleFilter(
                    model, prior, num_particles=n, t0=float(self.cycles), dt=1.0,
                    measurement_noise={'delta_eta': self._sigma},
                    resample_fcn=systematic_resample)

    # -- one flight -------------------------------------------------------------------
    def flight(self, dose_kg: float, measured_delta_eta: float | None = None,
               sigma: float | None = None) -> None:
        """Advance by one flight of nominal dose ``dose_kg`` [kg]; update if measured.

        ``sigma`` is the measurement's sd [-] (default the model's measurement noise).
        """
        dose_kg = check_range('dose_kg', dose_kg, 0.0)
        u = self.model.InputContainer({'dose_kg': dose_kg})
        t = float(self.cycles + 1)
        if measured_delta_eta is None or (isinstance(measured_delta_eta, float)
                                          and math.isnan(measured_delta_eta)):
            self._predict(u, t)
        else:
            z = check_range('delta_eta', measured_delta_eta, -1.0, 1.0)
            sd = self._sigma if sigma is None else check_range(
                'sigma', sigma, 0.0, 1.0, low_inclusive=False)
            with warnings.catch_warnings():
                warnings.simplefilter('ignore')
                if self.kind == 'ukf':
                    self.filter.filter.R = np.array([[sd ** 2]])
                else:
                    self.filter.parameters['measurement_noise'] = {'delta_eta': sd}
                noise = dict(self.model['process_noise'])
                try:
                    self.filter.estimate(t, u, self.model.OutputContainer({'delta_eta': z}))
                finally:
                    # ProgPy 1.9's UnscentedKalmanFilter sets the model's process_noise to
                    # 0 for its state transition and never puts it back; the model is
                    # shared (the next estimator's Q, the forecast's walk), so restore it.
                    self.model.parameters['process_noise'] = noise
            self.measurements += 1
        self.cycles += 1

    def update_only(self, measured_delta_eta: float, sigma: float | None = None) -> float:
        """Update the UKF with a measurement of the current state (no prediction).

        Used when a measurement arrives after its flight was already predicted (the
        node's touchdown). Returns the normalised innovation y / sqrt(S) [-]: how many
        sd the measurement is from the model's prediction (model spread and noise).
        """
        if self.kind != 'ukf':
            raise HpcFoulError('update_only: only the ukf filter keeps moments to update')
        z = check_range('delta_eta', measured_delta_eta, -1.0, 1.0)
        sd = self._sigma if sigma is None else check_range('sigma', sigma, 0.0, 1.0,
                                                           low_inclusive=False)
        f = self.filter.filter
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')
            f.sigmas_f = f.points_fn.sigma_points(f.x, _sym(f.P))
            f.update(np.array([z]), R=np.array([[sd ** 2]]))
        self.measurements += 1
        return float(np.asarray(f.y).ravel()[0] / math.sqrt(float(np.asarray(f.S).ravel()[0])))

    def moments(self) -> tuple[list[float], list[list[float]]]:
        """UKF posterior mean (9,) and covariance (9, 9) as plain lists."""
        f = self.filter.filter
        return np.asarray(f.x, float).tolist(), _sym(f.P).tolist()

    def _predict(self, u: Any, t: float) -> None:
        m = self.model
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')
            if self.kind == 'ukf':
                def fx(x: np.ndarray, dt: float) -> np.ndarray:
                    xs = m.StateContainer(np.asarray(x, float)[:, None])
                    return np.asarray(m.next_state(xs, u, dt).matrix)[:, 0]
                self.filter.filter.predict(dt=1.0, fx=fx)
            else:
                p = m.next_state(self.filter.particles, u, 1.0)
                self.filter.particles = m.apply_limits(m.apply_process_noise(p, 1.0))
        self.filter.t = t

    def wash(self, recovery_fraction: float) -> None:
        """Apply a wash to the posterior (the model's state jump)."""
        m = self.model
        if self.kind == 'ukf':
            a = m.wash_matrix(recovery_fraction)
            f = self.filter.filter
            f.x = a @ f.x
            f.P = a @ f.P @ a.T + np.diag([UKF_MASS_JITTER_KG ** 2] * len(MASS_STATES) + [0.0])
        else:
            self.filter.particles = m.wash(self.filter.particles, recovery_fraction)

    # -- read-out ---------------------------------------------------------------------
    def state_samples(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` draws of the 9-state posterior, shape (n, 9) (masses clipped at 0)."""
        if self.kind == 'ukf':
            f = self.filter.filter
            x = rng.multivariate_normal(np.asarray(f.x, float), _sym(f.P), size=n,
                                        method='eigh')
        else:
            parts = np.asarray(self.filter.particles.matrix, float).T
            x = parts[rng.integers(0, parts.shape[0], size=n)]
        x[:, :len(MASS_STATES)] = np.maximum(x[:, :len(MASS_STATES)], 0.0)
        return x

    def log_exposure_moments(self) -> tuple[float, float]:
        """Posterior mean and sd of log_exposure [-]."""
        if self.kind == 'ukf':
            f = self.filter.filter
            return float(f.x[-1]), float(math.sqrt(max(f.P[-1, -1], 0.0)))
        le = np.asarray(self.filter.particles.matrix, float)[-1]
        return float(le.mean()), float(le.std())

    def summary(self, n_samples: int = 4000, seed: int = 0) -> EstimateSummary:
        """Posterior summary: multiplier and delta_eta (docs/design.md s.8)."""
        rng = np.random.default_rng(seed)
        x = self.state_samples(n_samples, rng)
        de = self.model.kernel.delta_eta(x[:, :N_STAGES], x[:, N_STAGES:2 * N_STAGES])
        if self.kind == 'ukf':
            mu, sd = self.log_exposure_moments()  # lognormal: exact moments and quantiles
            mean = math.exp(mu + sd * sd / 2)
            msd = mean * math.sqrt(math.expm1(sd * sd))
            p05, p95 = math.exp(mu - Z90 * sd), math.exp(mu + Z90 * sd)
        else:
            mult = np.exp(np.asarray(self.filter.particles.matrix, float)[-1])
            mean, msd = float(mult.mean()), float(mult.std())
            p05, p95 = (float(v) for v in np.quantile(mult, [0.05, 0.95]))
        return EstimateSummary(self.cycles, self.measurements, mean, msd, p05, p95,
                               float(de.mean()), float(de.std()))

    def predicted_delta_eta(self) -> tuple[float, float]:
        """Mean and sd of the model's delta_eta under the current posterior [-]."""
        s = self.summary(2000)
        return s.delta_eta_mean, s.delta_eta_sd


def _sym(p: np.ndarray) -> np.ndarray:
    p = np.asarray(p, float)
    return 0.5 * (p + p.T)


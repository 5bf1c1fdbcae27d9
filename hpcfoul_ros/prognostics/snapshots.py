"""Engine condition monitoring snapshots in: exposure, offsets, scatter, other wear (s.12).

An airline trends take-off and cruise snapshots: deltas of EGT [K], fuel flow [%] and N2
[%] against a baseline model. One snapshot channel (regime, parameter) is modelled as

    y_c = F(delta_eta_c(m, f)) + b + g * c / 1000 + s * sigma_c * u_c

- ``F`` is the fingerprint table (:func:`hpcfoul_ros.core.fingerprints.fingerprint`), the
  measurement model (docs/design.md s.11, s.12); ``delta_eta_c(m, f)`` the core kernel's
  loss after flight ``c`` of the nominal doses times the exposure multiplier ``m``, with
  washes removing the recovery fraction ``f`` of the deposit (estimated when a wash does
  not state its fraction; one ``f`` for all such washes of the engine);
- ``b`` a constant baseline offset (installation, sensor, baseline model);
- ``g`` a non-recoverable trend from other causes (wear, clearances) per 1,000 cycles,
  which washes do not reset (the sawtooth the washes cut into the data identifies the
  recoverable share);
- ``u_c`` a unit-variance AR(1) process per channel, coefficient ``rho`` per flight,
  scaled by the stated snapshot sd ``sigma_c`` times a scatter factor ``s``.

Given ``(m, f)`` and the hyper-parameters ``(rho, s)`` the model is linear-Gaussian in
the nuisance states ``(b, g, u)``: a Kalman filter gives the exact marginal likelihood of
the data with the nuisance integrated out under Gaussian priors. The estimator evaluates
it on a grid of ``log m`` x ``f`` x ``rho`` x ``s`` (the covariance recursion depends only
on ``(rho, s)``, so one recursion serves all ``(m, f)`` rows) and reads the posterior
from the grid. This is an exact Bayesian answer for the stated model (no linearisation
of the fingerprint or of the deposition), which is why it is used here instead of a UKF
on an augmented state: on data with AR(1) scatter near ``rho = 0.95`` and offsets the
UKF's Gaussian posterior of ``log m`` was over-confident (issue 20), while the grid gives
the posterior's true shape, including the flat one when the data hardly inform ``m``.

The Cramer-Rao bound on ``m`` is the inverse Fisher information of the same marginal
model (nuisance integrated out, ``f``, ``rho``, ``s`` at their posterior mode), from the
derivative of the innovations along the ``log m`` grid.

The snapshots themselves and their one validation are :mod:`.snapshot_records`; the
filter is :mod:`.snapshot_filter`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..core.chain.deposition import washed_deposit
from ..core.chain.kernel import ChainKernel
from ..core.errors import HpcFoulError, check_range
from ..core.fingerprints import FingerprintTable, fingerprint, operators_units
from ..core.units import MG_PER_KG
from .engine_model import DEFAULT_THRESHOLD_DELTA_ETA, KernelAdapter
from .estimator import DEFAULT_PRIOR_LOG_SD
from .forecast import DEFAULT_DOSE_SCATTER_SD, forecast_cycles, future_dose_argument, quantiles
from .snapshot_filter import FilterRun, FilterStep, run_kalman
from .snapshot_records import PARAMETERS, REGIMES, Snapshot

__all__ = ['SnapshotEstimate', 'SnapshotPriors', 'estimate_snapshots']

# Posterior grid of the AR(1) coefficient and the scatter factor (uniform prior on each).
RHO_GRID = (0.0, 0.5, 0.8, 0.9, 0.95)
SCALE_GRID = (0.8, 1.0, 1.4, 2.0, 2.8)
# Recovery-fraction grid for washes that do not state theirs (uniform prior).
RECOVERY_GRID = (0.2, 0.35, 0.5, 0.65, 0.8, 0.9, 1.0)
# log-multiplier grid: prior mean 0, +-4.5 prior sd around it, this many points.
N_LOG_MULTIPLIER = 41
NIS_FLAG = 1.5


@dataclass(frozen=True)
class SnapshotPriors:
    """Scatter defaults and the nuisance priors (zero-mean Gaussian), per parameter.

    ``sigma``: sd of one snapshot where the file gives none. EGT 2.5 K is the realistic
    per-snapshot scatter of docs/design.md s.12; fuel flow 0.5 % and N2 0.1 % are the
    same order relative to their fingerprints (assumptions; give ``sigma_*`` columns
    when the monitoring tool states its own). ``offset_sd``: prior sd of the constant
    baseline offset; ``trend_sd``: prior sd of the other-deterioration trend per 1,000
    cycles (EGT 10 K per 1,000 cycles is the order of a mature engine's margin
    deterioration; assumptions, wide on purpose so that the data decide).
    """

    sigma: Mapping[str, float] = field(default_factory=lambda: {
        'delta_egt_K': 2.5, 'delta_wf_pct': 0.5, 'delta_n2_pct': 0.1})
    offset_sd: Mapping[str, float] = field(default_factory=lambda: {
        'delta_egt_K': 10.0, 'delta_wf_pct': 2.0, 'delta_n2_pct': 0.5})
    trend_sd: Mapping[str, float] = field(default_factory=lambda: {
        'delta_egt_K': 10.0, 'delta_wf_pct': 1.0, 'delta_n2_pct': 0.3})


@dataclass(frozen=True)
class Moments:
    """Mean, sd and the 5/95 % quantiles of a posterior quantity."""

    mean: float
    sd: float
    p05: float
    p95: float

    def to_dict(self) -> dict[str, float]:
        return {'mean': self.mean, 'sd': self.sd, 'p05': self.p05, 'p95': self.p95}


@dataclass
class SnapshotEstimate:
    """The posterior of one engine from its snapshots, and its forecast."""

    cycles: int
    snapshots: int
    values: int
    multiplier: Moments
    delta_eta: Moments
    egt_margin_loss_K: Moments
    fuel_burn_increase_pct: Moments
    recovery_fraction: Moments | None
    offsets: dict[str, dict[str, dict[str, float]]]
    other_trend: dict[str, dict[str, dict[str, float]]]
    scatter: dict[str, float]
    consistency: dict[str, Any]
    cramer_rao: dict[str, float]
    cycles_to_threshold: tuple[float, float, float]
    threshold_delta_eta: float
    future_dose_mg: float
    prior_delta_eta: float
    grid: dict[str, np.ndarray] = field(repr=False, default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        m = self.multiplier.to_dict()
        p05, p50, p95 = self.cycles_to_threshold
        return {
            'cycles': self.cycles, 'measurements': self.values, 'snapshots': self.snapshots,
            'exposure_multiplier': m,
            'delta_eta': self.delta_eta.to_dict(),
            'egt_margin_loss_K': self.egt_margin_loss_K.to_dict(),
            'fuel_burn_increase_pct': self.fuel_burn_increase_pct.to_dict(),
            'recovery_fraction': (None if self.recovery_fraction is None
                                  else self.recovery_fraction.to_dict()),
            'offsets': self.offsets, 'other_trend': self.other_trend,
            'scatter': self.scatter, 'consistency': self.consistency,
            'cramer_rao': self.cramer_rao,
            'cycles_to_threshold': {'p05': p05, 'p50': p50, 'p95': p95},
            'threshold_delta_eta': self.threshold_delta_eta,
            'future_dose_mg': self.future_dose_mg,
            'prior_delta_eta': self.prior_delta_eta,
        }


def estimate_snapshots(*, doses_mg: Sequence[float] | np.ndarray, snapshots: Sequence[Snapshot],
                       table: FingerprintTable, washes: Mapping[int, float | None] | None = None,
                       future_dose_mg: float | np.ndarray, threshold_delta_eta: float =
                       DEFAULT_THRESHOLD_DELTA_ETA, samples: int = 1000, seed: int = 0,
                       scatter_sd: float = DEFAULT_DOSE_SCATTER_SD,
                       priors: SnapshotPriors | None = None,
                       prior_log_sd: float = DEFAULT_PRIOR_LOG_SD,
                       kernel: KernelAdapter | None = None,
                       max_flights: int = 100_000) -> SnapshotEstimate:
    """Posterior of exposure multiplier, nuisance states and flights to the threshold.

    Parameters
    ----------
    doses_mg : array_like
        Nominal HPC inlet dose of each flight 1..N [mg].
    snapshots : sequence of Snapshot
        From :func:`read_snapshots` (cycles in 1..N).
    table : FingerprintTable
        The measurement model.
    washes : mapping, optional
        cycle -> recovery fraction of a wash after that flight; ``None`` or NaN: unknown,
        estimated (one fraction for all such washes).
    future_dose_mg : float or array_like
        Nominal dose of every future flight [mg], > 0; or a schedule's nominal dose of
        future flights 1..L (:mod:`.schedule`, the last repeating).
    threshold_delta_eta, samples, seed, scatter_sd
        Wash threshold on the loss [-], forecast samples, seed, lognormal flight-to-flight
        dose scatter (sd of log) of the forecast.
    """
    doses = np.asarray(doses_mg, float)
    n = int(doses.size)
    if n == 0:
        raise HpcFoulError('doses_mg: no flights')
    samples = int(check_range('samples', samples, 1, 10_000_000))
    future, sched = future_dose_argument(future_dose_mg)
    thr = check_range('threshold_delta_eta', threshold_delta_eta, 0.0, 1.0,
                      low_inclusive=False)
    scatter = check_range('scatter_sd', scatter_sd, 0.0, 3.0)
    priors = priors or SnapshotPriors()
    kernel = kernel or KernelAdapter()
    if thr >= -kernel.delta_eta_inf:
        raise HpcFoulError(f'threshold_delta_eta: {thr:g} is outside the valid range '
                           f'(0, {-kernel.delta_eta_inf:g}) (the asymptotic loss)')
    washes = dict(washes or {})
    for c in [s.cycle for s in snapshots] + list(washes):
        if not 1 <= c <= n:
            raise HpcFoulError(f'cycle {c} is outside the valid range [1, {n}]')
    unknown = sorted(c for c, f in washes.items() if f is None or not math.isfinite(f))
    for c, f in washes.items():
        if c not in unknown:
            check_range(f'recovery_fraction (wash after cycle {c})', f, 0.0, 1.0)
    # -- the (f, m) grid: trajectories of delta_eta ----------------------------------
    rec_grid = np.array(RECOVERY_GRID if unknown else [math.nan])
    log_m = np.linspace(-4.5 * prior_log_sd, 4.5 * prior_log_sd, N_LOG_MULTIPLIER)
    n_f, n_m = rec_grid.size, log_m.size
    g_f = np.repeat(rec_grid, n_m)
    g_lm = np.tile(log_m, n_f)
    de_traj, s_end, r_end = _fly_grid(kernel, doses, np.exp(g_lm), washes, unknown, g_f)
    # -- channels and steps ------------------------------------------------------------
    channels = sorted({(s.regime, p) for s in snapshots for p in s.values},
                      key=lambda ch: (REGIMES.index(ch[0]), PARAMETERS.index(ch[1])))
    ch_index = {ch: i for i, ch in enumerate(channels)}
    steps = _steps(snapshots, ch_index, priors, table, de_traj)
    # -- the filter for every (rho, s) ---------------------------------------------------
    n_c = len(channels)
    p0 = np.diag(np.r_[[priors.offset_sd[p] ** 2 for _, p in channels],
                       [priors.trend_sd[p] ** 2 for _, p in channels], np.ones(n_c)])
    hyper = [(rho, sc) for rho in RHO_GRID for sc in SCALE_GRID]
    rho_h = np.array([h[0] for h in hyper])
    scale_h = np.array([h[1] for h in hyper])
    runs = run_kalman(steps, n_c, rho_h, scale_h, p0, de_traj.shape[0])
    loglik = runs.loglik  # (H, G)
    prior_m = -0.5 * (g_lm / prior_log_sd) ** 2
    logpost = loglik + prior_m[None, :]
    w = np.exp(logpost - logpost.max())
    w /= w.sum()
    w_g = w.sum(axis=0)  # over (f, m)
    w_h = w.sum(axis=1)
    # -- posterior summaries --------------------------------------------------------------
    mult = _moments(np.exp(g_lm), w_g)
    de_now = de_traj[:, -1]
    units = operators_units(de_now, table)
    egt = _moments(np.asarray(units.egt_margin_loss_K, float), w_g)
    fuel = _moments(np.asarray(units.fuel_burn_increase_pct, float), w_g)
    rec = _moments(g_f, w_g) if unknown else None
    offsets, trend = _nuisance(runs, w, channels)
    h_map, g_map = np.unravel_index(int(np.argmax(logpost)), logpost.shape)
    scatter_out = {'rho_mean': float(np.dot(w_h, [h[0] for h in hyper])),
                   'scale_mean': float(np.dot(w_h, [h[1] for h in hyper])),
                   'rho_map': float(hyper[h_map][0]), 'scale_map': float(hyper[h_map][1])}
    best = run_kalman(steps, n_c, rho_h[h_map:h_map + 1], scale_h[h_map:h_map + 1], p0,
                   de_traj.shape[0], keep=True)
    consistency = _consistency(best, g_map, hyper[h_map][1])
    crb = _cramer_rao(best, g_map, n_m, log_m)
    # -- forecast ---------------------------------------------------------------------------
    rng = np.random.default_rng(seed)
    pick = rng.choice(w_g.size, size=samples, p=w_g)
    states = np.c_[s_end[:, pick].T, r_end[:, pick].T, g_lm[pick]]
    fleet = ChainKernel(kernel.chain.engine, block=min(samples, 65536))
    cyc = forecast_cycles(fleet, states, future / MG_PER_KG, thr, 0.0, scatter, rng,
                          max_flights=max_flights, schedule_kg=sched)
    prior_de = float(_fly_grid(kernel, doses, np.ones(1), washes, unknown,
                               np.ones(1))[0][0, -1])
    return SnapshotEstimate(
        cycles=n, snapshots=len(snapshots), values=sum(len(s.values) for s in snapshots),
        multiplier=mult, delta_eta=_moments(de_now, w_g), egt_margin_loss_K=egt,
        fuel_burn_increase_pct=fuel, recovery_fraction=rec, offsets=offsets,
        other_trend=trend, scatter=scatter_out, consistency=consistency,
        cramer_rao={**crb, 'posterior_multiplier_sd': mult.sd},
        cycles_to_threshold=tuple(quantiles(cyc)), threshold_delta_eta=thr,
        future_dose_mg=future, prior_delta_eta=prior_de,
        grid={'log_multiplier': g_lm, 'recovery_fraction': g_f, 'weight': w_g})


# -- the grid trajectories ---------------------------------------------------------------
def _fly_grid(kernel: KernelAdapter, doses: np.ndarray, mult: np.ndarray,
              washes: Mapping[int, float | None], unknown: Sequence[int], g_f: np.ndarray,
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """delta_eta after every flight for each grid row (G, N) and the final masses (4, G)."""
    ck = kernel.chain.kernel
    g = mult.size
    s, r = ck.clean_state(g)
    out = np.empty((g, doses.size))
    de = np.empty(g)
    for i, d in enumerate(doses):
        ck.step(s, r, mult * (d / MG_PER_KG))
        c = i + 1
        if c in washes:
            frac = g_f if c in unknown else float(washes[c])
            s[...] = washed_deposit(s, frac)
            r[...] = washed_deposit(r, frac)
        out[:, i] = ck.delta_eta(s, r, de)
    return out, s, r


def _steps(snapshots: Sequence[Snapshot], ch_index: Mapping[tuple[str, str], int],
           priors: SnapshotPriors, table: FingerprintTable, de_traj: np.ndarray,
           ) -> list[FilterStep]:
    by_cycle: dict[int, list[tuple[int, float, float, str, str]]] = {}
    for s in snapshots:
        for p, (v, sd) in s.values.items():
            by_cycle.setdefault(s.cycle, []).append(
                (ch_index[(s.regime, p)], v, priors.sigma[p] if sd is None else sd,
                 s.regime, p))
    steps = []
    for c in sorted(by_cycle):
        rows = sorted(by_cycle[c])
        de = de_traj[:, c - 1]
        mu = np.stack([np.asarray(fingerprint(table, reg, p, de), float)
                       for _, _, _, reg, p in rows], axis=1)
        steps.append(FilterStep(c, np.array([r[0] for r in rows]),
                                np.array([r[1] for r in rows]), np.array([r[2] for r in rows]),
                                mu))
    return steps


def _moments(values: np.ndarray, weights: np.ndarray) -> Moments:
    """Weighted mean, sd and 5/95 % quantiles (CDF linear between sorted grid masses)."""
    v = np.asarray(values, float)
    w = np.asarray(weights, float)
    mean = float(np.dot(w, v))
    sd = float(math.sqrt(max(float(np.dot(w, (v - mean) ** 2)), 0.0)))
    order = np.argsort(v, kind='stable')
    vs, ws = v[order], w[order]
    cdf = np.cumsum(ws) - 0.5 * ws
    p05, p95 = (float(np.interp(q, cdf, vs)) for q in (0.05, 0.95))
    return Moments(mean, sd, p05, p95)


def _nuisance(runs: FilterRun, w: np.ndarray, channels: Sequence[tuple[str, str]],
              ) -> tuple[dict[str, dict[str, dict[str, float]]],
                         dict[str, dict[str, dict[str, float]]]]:
    """Mixture mean and sd of the offsets and trends, per regime and parameter."""
    n_c = len(channels)
    mean = np.zeros(3 * n_c)
    second = np.zeros(3 * n_c)
    for h in range(w.shape[0]):
        wh = w[h]
        mean += wh @ runs.mean[h]
        second += wh @ (runs.mean[h] ** 2) + wh.sum() * np.diag(runs.cov[h])
    sd = np.sqrt(np.maximum(second - mean ** 2, 0.0))
    offsets: dict[str, dict[str, dict[str, float]]] = {}
    trend: dict[str, dict[str, dict[str, float]]] = {}
    for i, (reg, p) in enumerate(channels):
        offsets.setdefault(reg, {})[p] = {'mean': float(mean[i]), 'sd': float(sd[i])}
        trend.setdefault(reg, {})[p] = {'mean': float(mean[n_c + i]),
                                        'sd': float(sd[n_c + i])}
    return offsets, trend


def _consistency(run: FilterRun, g: int, scale: float) -> dict[str, Any]:
    """Normalised innovation statistics at the posterior mode; flag if inexplicable."""
    from scipy.stats import chi2

    q = float(sum(step[0, g] for step in run.nis))
    dof = int(sum(z.shape[2] for z in run.white))
    z = np.concatenate([step[0, g] for step in run.white])
    beyond3 = float(np.mean(np.abs(z) > 3.0))
    p_high = float(chi2.sf(q, dof))
    at_edge = scale >= SCALE_GRID[-1]
    # The scatter grid's neighbours differ by up to 1.4x in sd, i.e. ~2x in variance:
    # a mean NIS up to NIS_FLAG is what its spacing leaves; beyond it, or more than 1 %
    # of whitened innovations beyond 3 sd (0.27 % for Gaussian data), or the scatter at
    # the top of its grid, the data are not what the model describes.
    flag = q / dof > NIS_FLAG or beyond3 > 0.01 or at_edge
    return {'nis_mean': q / dof, 'dof': dof, 'p_value': p_high,
            'fraction_beyond_3sd': beyond3, 'scatter_scale': scale,
            'flag': bool(flag),
            'message': ('the model does not explain the data (innovations too large or the '
                        'scatter at the top of its grid): another fault, a sensor or a '
                        'baseline change' if flag else 'innovations consistent with the model')}


def _cramer_rao(run: FilterRun, g: int, n_m: int, log_m: np.ndarray) -> dict[str, float]:
    """Inverse Fisher information on log m at grid row ``g`` (f, rho, s fixed there)."""
    i_m = g % n_m
    lo, hi = max(i_m - 1, 0), min(i_m + 1, n_m - 1)
    base = g - i_m
    dlm = log_m[hi] - log_m[lo]
    info = 0.0
    for z in run.white:
        dz = (z[0, base + hi] - z[0, base + lo]) / dlm
        info += float(np.dot(dz, dz))
    m = math.exp(log_m[i_m])
    sd_log = math.inf if info <= 0.0 else 1.0 / math.sqrt(info)
    return {'at_multiplier': m, 'log_multiplier_sd': sd_log,
            'multiplier_sd': m * sd_log, 'ratio_to_multiplier': sd_log}

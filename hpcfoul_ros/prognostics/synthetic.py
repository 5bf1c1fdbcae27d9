"""Synthetic engines for validation and the demo: a hidden exposure multiplier, noisy trend.

A synthetic engine flies nominal doses times a hidden constant multiplier through
the core kernel (noise-free: the truth), optionally washed after given cycles;
its measured ``delta_eta`` is the truth plus Gaussian noise. Everything is seeded.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..core.chain.environment import SEASONS
from ..core.constants import N_DEPOSITION_STAGES
from ..core.drivers.scenarios import season_window_doses
from ..core.errors import check_range
from ..core.units import MG_PER_KG
from .engine_model import KernelAdapter

__all__ = ['SyntheticEngine', 'SyntheticSnapshotEngine', 'annual_mix_doses_mg', 'synthetic_engine',
           'synthetic_snapshot_engine']


@dataclass(frozen=True)
class SyntheticEngine:
    """One hidden engine: its doses, truth and measurements."""

    multiplier: float
    doses_mg: np.ndarray  # nominal per-flight doses (N,)
    washes: dict[int, float]  # cycle after which -> recovery fraction
    truth_delta_eta: np.ndarray  # noise-free delta_eta after each flight (N,)
    measured_delta_eta: np.ndarray  # truth + noise (N,)
    stator_kg: np.ndarray  # final per-blade masses (4,)
    rotor_kg: np.ndarray  # (4,)


def annual_mix_doses_mg(dose_by_season_mg: Mapping[str, float], n_flights: int,
                        start_season: str = 'DJF', flights_per_year: int = 400) -> np.ndarray:
    """Nominal doses of ``n_flights`` cycling the four seasons once per ``flights_per_year``.

    The season windows of :func:`core.drivers.scenarios.season_window_doses` with
    ``flights_per_year / 4`` flights per season.
    """
    fps = max(1, int(flights_per_year) // len(SEASONS))
    return season_window_doses(dose_by_season_mg, start_season, int(n_flights), fps)


def synthetic_engine(kernel: KernelAdapter, doses_mg: np.ndarray, multiplier: float,
                     noise_sd: float, rng: np.random.Generator,
                     washes: Mapping[int, float] | None = None) -> SyntheticEngine:
    """Fly ``doses_mg * multiplier`` from clean; washes apply after the given cycles."""
    mult = check_range('multiplier', multiplier, 0.0, 100.0, low_inclusive=False)
    sd = check_range('noise_sd', noise_sd, 0.0, 1.0)
    doses = np.asarray(doses_mg, float)
    wash = dict(washes or {})
    s = np.zeros((1, N_DEPOSITION_STAGES))
    r = np.zeros((1, N_DEPOSITION_STAGES))
    truth = np.empty(doses.size)
    for n, d in enumerate(doses):
        s, r = kernel.step(s, r, np.array([d / MG_PER_KG * mult]))
        if n + 1 in wash:
            keep = 1.0 - wash[n + 1]
            s, r = s * keep, r * keep
        truth[n] = kernel.delta_eta(s, r)[0]
    meas = truth + sd * rng.standard_normal(doses.size)
    return SyntheticEngine(mult, doses, wash, truth, meas, s[0].copy(), r[0].copy())


@dataclass(frozen=True)
class SyntheticSnapshotEngine:
    """One hidden engine seen through ECM snapshots (docs/design.md s.12).

    ``truth_delta_eta`` is the noise-free loss after each flight; ``snapshots`` what the
    monitoring tool reports: fingerprint of the truth + offset + other-deterioration trend
    + AR(1) scatter, some values missing.
    """

    multiplier: float
    doses_mg: np.ndarray
    washes: dict[int, float]
    truth_delta_eta: np.ndarray
    snapshots: list[Any]
    offsets: dict[tuple[str, str], float]
    trend_per_1000: dict[tuple[str, str], float]
    rho: float
    scatter_scale: float
    stator_kg: np.ndarray
    rotor_kg: np.ndarray


def synthetic_snapshot_engine(kernel: KernelAdapter, table: Any, doses_mg: np.ndarray,
                              multiplier: float, rng: np.random.Generator, *,
                              washes: Mapping[int, float] | None = None,
                              offsets: Mapping[tuple[str, str], float] | None = None,
                              trend_per_1000: Mapping[tuple[str, str], float] | None = None,
                              rho: float = 0.0, scatter_scale: float = 1.0,
                              sigma: Mapping[str, float] | None = None,
                              channels: Sequence[tuple[str, str]] | None = None,
                              missing_fraction: float = 0.0) -> SyntheticSnapshotEngine:
    """Fly ``doses_mg * multiplier`` and report one snapshot per regime after every flight.

    Scatter of channel k: ``scatter_scale * sigma[parameter] * u`` with ``u`` a unit AR(1)
    per channel (coefficient ``rho`` per flight, stationary from flight 1).
    """
    from ..core.fingerprints import fingerprint
    from .snapshot_records import PARAMETERS, REGIMES, Snapshot
    from .snapshots import SnapshotPriors

    eng = synthetic_engine(kernel, doses_mg, multiplier, 0.0, rng, washes)
    sig = dict(sigma or SnapshotPriors().sigma)
    chans = list(channels or [(r, p) for r in REGIMES for p in PARAMETERS])
    off = dict(offsets or {})
    tr = dict(trend_per_1000 or {})
    n = eng.doses_mg.size
    rho = check_range('rho', rho, 0.0, 1.0, high_inclusive=False)
    values: dict[tuple[str, str], np.ndarray] = {}
    for ch in chans:
        u = np.empty(n)
        u[0] = rng.standard_normal()
        innov = math.sqrt(1.0 - rho * rho)
        for i in range(1, n):
            u[i] = rho * u[i - 1] + innov * rng.standard_normal()
        cyc = np.arange(1, n + 1)
        values[ch] = (np.asarray(fingerprint(table, ch[0], ch[1], eng.truth_delta_eta), float)
                      + off.get(ch, 0.0) + tr.get(ch, 0.0) * cyc / 1000.0
                      + scatter_scale * sig[ch[1]] * u)
    keep = rng.random((n, len(chans))) >= missing_fraction
    snaps = []
    for i in range(n):
        for regime in REGIMES:
            vals = {ch[1]: (float(values[ch][i]), None) for j, ch in enumerate(chans)
                    if ch[0] == regime and keep[i, j]}
            if vals:
                snaps.append(Snapshot(i + 1, regime, vals))
    return SyntheticSnapshotEngine(eng.multiplier, eng.doses_mg, eng.washes,
                                   eng.truth_delta_eta, snaps, off, tr, rho, scatter_scale,
                                   eng.stator_kg, eng.rotor_kg)

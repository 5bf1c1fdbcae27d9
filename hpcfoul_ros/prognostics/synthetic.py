"""Synthetic engines for validation and the demo: a hidden exposure multiplier, noisy trend.

A synthetic engine flies nominal doses times a hidden constant multiplier through
the core kernel (noise-free: the truth), optionally washed after given cycles;
its measured ``delta_eta`` is the truth plus Gaussian noise. Everything is seeded.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..core.chain.environment import SEASONS
from ..core.drivers.scenarios import season_window_doses
from ..core.errors import check_range
from ..core.units import MG_PER_KG
from .engine_model import KernelAdapter

__all__ = ['SyntheticEngine', 'annual_mix_doses_mg', 'synthetic_engine']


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
    s = np.zeros((1, 4))
    r = np.zeros((1, 4))
    truth = np.empty(doses.size)
    for n, d in enumerate(doses):
        s, r = kernel.step(s, r, np.array([d / MG_PER_KG * mult]))
        if n + 1 in wash:
            keep = 1.0 - wash[n + 1]
            s, r = s * keep, r * keep
        truth[n] = kernel.delta_eta(s, r)[0]
    meas = truth + sd * rng.standard_normal(doses.size)
    return SyntheticEngine(mult, doses, wash, truth, meas, s[0].copy(), r[0].copy())

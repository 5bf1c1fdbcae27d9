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

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from ..core.chain.environment import SEASONS
from ..core.chain.kernel import ChainKernel
from ..core.units import MG_PER_KG
from .engine_model import HpcFoulingPrognosticsModel
from .estimator import EngineEstimator
from .forecast import DEFAULT_DOSE_SCATTER_SD, forecast_cycles, quantiles
from .synthetic import annual_mix_doses_mg, synthetic_engine

__all__ = ['EngineOutcome', 'validate']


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
        truth_state = np.r_[eng.stator_kg, eng.rotor_kg, np.log(mult)][None, :]
        truth = forecast_cycles(fleet, truth_state, future / MG_PER_KG, thr, 0.0, 0.0, rng)[0]
        samples = est.state_samples(forecast_samples, rng)
        cyc = forecast_cycles(fleet, samples, future / MG_PER_KG, thr, walk, scatter_sd, rng)
        p05, p50, p95 = quantiles(cyc)
        out.append(EngineOutcome(mult, s.multiplier_mean, s.multiplier_p05, s.multiplier_p95,
                                 float(truth), p05, p50, p95))
        if progress is not None:
            progress(out[-1])
    return out

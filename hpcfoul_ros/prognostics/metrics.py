"""ProgPy prognostic metrics of the forecast: alpha-lambda and prognostic horizon.

A noise-free hidden engine with a known multiplier flies a constant nominal dose
(so the forecast's future-dose assumption is exact) until the wash threshold;
its truth time of event (ToE) is the crossing cycle. A filter fed its noisy
measurements predicts ToE samples every ``every`` flights; the predictions form
a ProgPy ``ToEPredictionProfile`` on which ``progpy.metrics.alpha_lambda`` and
``prognostic_horizon`` are evaluated.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from progpy.metrics import alpha_lambda, prognostic_horizon
from progpy.predictors import ToEPredictionProfile
from progpy.uncertain_data import UnweightedSamples

from ..core.chain.kernel import ChainKernel
from ..core.drivers.threshold import flights_to_threshold
from ..core.units import MG_PER_KG
from .engine_model import HpcFoulingPrognosticsModel
from .estimator import EngineEstimator
from .forecast import DEFAULT_DOSE_SCATTER_SD, forecast_cycles
from .synthetic import synthetic_engine

__all__ = ['forecast_metrics']


def forecast_metrics(dose_mg: float = 600.0, multiplier: float = 1.4, *, kind: str = 'ukf',
                     every: int = 25, samples: int = 500, seed: int = 0, alpha: float = 0.2,
                     beta: float = 0.5, noise_sd: float = 1e-3,
                     scatter_sd: float = DEFAULT_DOSE_SCATTER_SD) -> dict[str, Any]:
    """Alpha-lambda (at lambda = 0.5 of the truth ToE) and prognostic horizon [flights].

    The horizon criterion is ProgPy's alpha-bound: at least ``beta`` of the ToE samples
    within ``alpha`` x (truth ToE - prediction time) of the truth.
    """
    model = HpcFoulingPrognosticsModel(measurement_noise={'delta_eta': noise_sd})
    kern = ChainKernel(model.kernel.chain.engine, block=samples)
    thr = float(model['wash_threshold_delta_eta'])
    walk = float(model['process_noise']['log_exposure'])
    rng = np.random.default_rng(seed)
    clean = kern.clean_state(1)
    toe_true = float(flights_to_threshold(kern, *clean, multiplier * dose_mg / MG_PER_KG, thr)[0])
    n = int(toe_true)
    eng = synthetic_engine(model.kernel, np.full(n, dose_mg), multiplier, noise_sd, rng)
    est = EngineEstimator(model, kind, seed=seed)
    profile = ToEPredictionProfile()
    for c in range(1, n):
        est.flight(dose_mg / MG_PER_KG, float(eng.measured_delta_eta[c - 1]))
        if c % every == 0:
            x = est.state_samples(samples, rng)
            cyc = forecast_cycles(kern, x, dose_mg / MG_PER_KG, thr, walk, scatter_sd, rng)
            profile.add_prediction(float(c), UnweightedSamples(
                [{'wash_due': float(c + v)} for v in cyc]))
    gt = {'wash_due': toe_true}

    def criterion(tte: Any, gt_tte: dict[str, float]) -> dict[str, bool]:
        g = gt_tte['wash_due']
        pib = tte.percentage_in_bounds({'wash_due': [g * (1 - alpha), g * (1 + alpha)]})
        return {'wash_due': pib['wash_due'] >= beta}

    al = alpha_lambda(profile, gt, toe_true * 0.5, alpha, beta)
    ph = prognostic_horizon(profile, criterion, gt)
    return {'truth_toe_flights': toe_true, 'predictions': len(profile), 'alpha': alpha,
            'beta': beta, 'alpha_lambda_at_half_toe': bool(al['wash_due']),
            'prognostic_horizon_flights': ph['wash_due'], 'filter': kind,
            'multiplier': multiplier, 'dose_mg': dose_mg}

"""Forecast of flights to the wash threshold (issue 11 item 4): vectorised vs ProgPy."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hpcfoul_ros.core.chain.kernel import ChainKernel
from hpcfoul_ros.core.drivers.model import EngineState
from hpcfoul_ros.core.drivers.threshold import cycles_to_threshold
from hpcfoul_ros.core.units import MG_PER_KG
from hpcfoul_ros.prognostics.engine_model import HpcFoulingPrognosticsModel
from hpcfoul_ros.prognostics.forecast import (
    dose_factors,
    fleet_forecast,
    forecast_cycles,
    progpy_forecast,
)


@pytest.fixture(scope='module')
def model():
    return HpcFoulingPrognosticsModel()


def _state_after(model, n, dose_mg):
    s, r = np.zeros((1, 4)), np.zeros((1, 4))
    for _ in range(n):
        s, r = model.kernel.step(s, r, np.array([dose_mg / MG_PER_KG]))
    return s[0], r[0]


@pytest.mark.parametrize('n_done, dose_mg, mult', [(0, 1012.0, 1.0), (150, 600.0, 1.3),
                                                     (300, 188.0, 0.7)])
def test_noise_free_forecast_equals_core_cycles_to_threshold(model, n_done, dose_mg, mult):
    s, r = _state_after(model, n_done, dose_mg)
    row = np.r_[s, r, math.log(mult)][None, :]
    k = ChainKernel(model.kernel.chain.engine, block=4)
    got = forecast_cycles(k, row, dose_mg / MG_PER_KG, 0.0025, 0.0, 0.0, np.random.default_rng(0))
    st = EngineState(n_done, s.tolist(), r.tolist())
    want = cycles_to_threshold(model.kernel.chain, st, dose_mg * mult / MG_PER_KG, 0.0025)
    assert got[0] == want


def test_dose_factor_has_mean_one():
    f = dose_factors(np.random.default_rng(1), 0.5, 400_000)
    # Lognormal exp(s eps - s^2/2): E = 1, sd of log = s; 5 standard errors.
    assert abs(f.mean() - 1) < 5 * math.sqrt(math.expm1(0.25) / f.size)
    assert abs(np.log(f).std() - 0.5) < 5 * 0.5 / math.sqrt(2 * f.size)


def test_fleet_forecast_rows_match_single_engine(model):
    rng = np.random.default_rng(2)
    states = np.zeros((3, 50, 9))
    states[..., 8] = rng.normal(0, 0.1, (3, 50))
    k = ChainKernel(model.kernel.chain.engine, block=150)
    q = fleet_forecast(k, states, np.array([600, 1012, 188]) / MG_PER_KG, 0.0025, 0.0, 0.0, rng)
    for e, d in enumerate((600, 1012, 188)):
        one = forecast_cycles(k, states[e], d / MG_PER_KG, 0.0025, 0.0, 0.0, rng)
        np.testing.assert_array_equal(q[e], np.quantile(one, [0.05, 0.5, 0.95],
                                                        method='inverted_cdf'))
    assert q[1, 1] < q[0, 1] < q[2, 1]  # more dose, fewer flights


def test_progpy_montecarlo_gives_the_same_distribution(model):
    # Same engine, same three uncertainty sources; ProgPy's MonteCarlo (n=150) against
    # the vectorised kernel (n=20000). For each quantile p of the vectorised forecast,
    # ProgPy's empirical CDF must bracket p within 3.3 binomial standard errors
    # (two-sided 0.1 % per check) plus one sample for integer ties.
    s, r = _state_after(model, 250, 600.0)  # ~140 flights to go at 1012 mg
    rng = np.random.default_rng(7)
    n_mc, n_vec = 150, 20000
    le = rng.normal(math.log(1.1), 0.08, n_mc + n_vec)
    rows = np.column_stack([np.tile(np.r_[s, r], (le.size, 1)), le])
    k = ChainKernel(model.kernel.chain.engine, block=n_vec)
    vec = forecast_cycles(k, rows[n_mc:], 1012.0 / MG_PER_KG, 0.0025, 0.002, 0.5, rng)
    mc = progpy_forecast(model, rows[:n_mc], 1012.0 / MG_PER_KG, 0.5, seed=11, horizon=5000)
    assert np.all(np.isfinite(mc)) and np.all(np.isfinite(vec))
    assert _same_distribution(mc, vec)
    # The check has power: a forecast without the walk and with 3x the scatter fails it.
    wide = forecast_cycles(k, rows[n_mc:], 1012.0 / MG_PER_KG, 0.0025, 0.0, 1.5, rng)
    assert not _same_distribution(mc, wide)


def _same_distribution(mc, ref):
    n = mc.size
    for p in (0.05, 0.25, 0.5, 0.75, 0.95):
        q = np.quantile(ref, p, method='inverted_cdf')
        tol = 3.3 * math.sqrt(p * (1 - p) / n) + 1.0 / n
        if np.mean(mc < q) > p + tol or np.mean(mc <= q) < p - tol:
            return False
    return True

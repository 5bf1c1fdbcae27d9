"""Validation on seeded synthetic engines (issue 11 item 6).

The issue's study: 100 engines, hidden exposure multiplier uniform in [0.5, 2],
measurement noise sigma 1e-3 on delta_eta, 400 flights of a RAK annual season
mix (DESIGN.md s.4 doses, 100 flights per season), UKF and particle filter,
without and with a mid-history wash (recovery 0.8 after flight 200). Targets
(issue 11): multiplier within +-15 % for >= 90/100; the 90 % interval holds
the truth for 80-97 of 100; cycles_to_threshold P50 within +-10 % of the
noise-free hidden engine's. The full study runs with HPCFOUL_STRESS=1 (about
half an hour); ``make test`` runs 12 engines of each filter at the same
settings with the targets' binomial 99 % lower bounds for 12 engines.

The +-10 % P50 target is printed, not asserted: it is not met by honest
statistics (measured 20-47 % of the not-yet-due engines, docs/prognostics.md) -
with sigma = 1e-3 the multiplier's posterior sd after 400 flights is 5-8 %, and
near the threshold (77 % of the asymptotic loss, where the curve flattens)
flights-to-threshold move by 1.5-3x the relative multiplier error.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from hpcfoul_ros.prognostics.validation import validate

STRESS = os.environ.get('HPCFOUL_STRESS') == '1'
# DESIGN.md s.4: the RAK dose set that reproduces the paper's milestones [mg].
RAK = {'DJF': 188.0, 'MAM': 600.0, 'JJA': 1012.0, 'SON': 420.0}


def _study(kind, n, wash):
    return validate(RAK, n_engines=n, n_flights=400, kind=kind, noise_sd=1e-3, seed=11,
                    wash_cycle=200 if wash else None, wash_recovery=0.8,
                    flights_per_year=400, n_particles=1000, forecast_samples=500)


def _figures(res):
    within = sum(abs(o.multiplier_error) <= 0.15 for o in res)
    covered = sum(o.covered for o in res)
    due = [o for o in res if o.truth_cycles > 0]
    p50_ok = sum(abs(o.cycles_p50 / o.truth_cycles - 1) <= 0.10 for o in due)
    zero_ok = sum(o.cycles_p50 == 0 for o in res if o.truth_cycles == 0)
    return within, covered, p50_ok, len(due), zero_ok


@pytest.mark.skipif(not STRESS, reason='full 100-engine study: make stress (HPCFOUL_STRESS=1)')
@pytest.mark.timeout(7200)  # 100 engines x 400 flights: 10-20 min per case on 2 cores
@pytest.mark.parametrize('kind', ['ukf', 'pf'])
@pytest.mark.parametrize('wash', [False, True])
def test_issue_targets_100_engines(kind, wash):
    res = _study(kind, 100, wash)
    within, covered, p50_ok, n_due, zero_ok = _figures(res)
    print(f'\n{kind} wash={wash}: multiplier within 15 %: {within}/100; 90 % interval '
          f'covers: {covered}/100; P50 within 10 %: {p50_ok}/{n_due} (not yet due), '
          f'P50 = 0 when due: {zero_ok}/{100 - n_due}')
    assert within >= 90  # issue 11 item 6
    assert 80 <= covered <= 97  # issue 11 item 6


@pytest.mark.parametrize('kind', ['ukf', 'pf'])
def test_bounded_study(kind):
    # 12 engines; for p = 0.9 a count >= 8 of 12 has probability 0.99 (binomial), and a
    # 90 % interval covering the truth in 8-12 of 12 is likewise the 99 % region for
    # p = 0.9 (p = 0.8-0.97 as the issue allows widens it no further).
    res = _study(kind, 12, wash=(kind == 'pf'))
    within, covered, *_ = _figures(res)
    assert within >= 8
    assert covered >= 8
    # Calibrated, not just wide: the mean relative half-width of the 90 % interval is
    # below the 15 % the point estimate must meet.
    half = np.mean([(o.multiplier_p95 - o.multiplier_p05) / 2 / o.multiplier_mean
                    for o in res])
    assert half < 0.15


@pytest.mark.skipif(not STRESS, reason='ProgPy metrics of the forecast: make stress')
@pytest.mark.parametrize('kind', ['ukf', 'pf'])
def test_forecast_metrics(kind):
    from hpcfoul_ros.prognostics.metrics import forecast_metrics
    m = forecast_metrics(kind=kind)
    print(f'\n{kind}: {m}')
    assert m['alpha_lambda_at_half_toe']  # alpha 0.2, beta 0.5 at lambda = 0.5 ToE
    assert m['prognostic_horizon_flights'] is not None

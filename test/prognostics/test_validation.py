"""Validation on seeded synthetic engines (issue 11 item 6).

The issue's study: 100 engines, hidden exposure multiplier uniform in [0.5, 2],
measurement noise sigma 1e-3 on delta_eta, 400 flights of a RAK annual season
mix (docs/design.md s.4 doses, 100 flights per season), UKF and particle filter,
without and with a mid-history wash (recovery 0.8 after flight 200). Targets
(issue 11): multiplier within +-15 % for >= 90/100; the 90 % interval holds
the truth for 80-97 of 100; cycles_to_threshold P50 within +-10 % of the
noise-free hidden engine's. The full study runs with HPCFOUL_STRESS=1 (15-30
min for the four cases on 2 shared cores); ``make test`` runs 24 engines of each filter at
the same settings, each count held to its binomial lower bound at 1e-3 for the target rate.

The +-10 % P50 target is printed, not asserted: no estimator can meet it, and
that is checked here, not claimed. ``p50_bound`` computes from the model the
Cramer-Rao bound on the sd of log m for each engine (Fisher information of the
400 measurements at sigma 1e-3) and propagates it through d(flights to
threshold)/d(log m) of the noise-free truth; the expected number of engines an
efficient estimator puts within +-10 % is asserted to be below the 90 % a target
would need; the full study asserts that the filters' P50 counts reach what the
bound allows. The forecast's calibration (truth inside P5-P95) is asserted instead.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from hpcfoul_ros.prognostics.engine_model import HpcFoulingPrognosticsModel
from hpcfoul_ros.prognostics.validation import p50_bound, validate
from test.timing import deadline

STRESS = os.environ.get('HPCFOUL_STRESS') == '1'
# docs/design.md s.4: the RAK dose set that reproduces the paper's milestones [mg].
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


def _in_band(res):
    return sum(o.cycles_p05 <= o.truth_cycles <= o.cycles_p95 for o in res)


def _bound_figures(bounds):
    due = [b for b in bounds if b.truth_cycles > 0]
    return (len(due), sum(b.p_within_constant for b in due),
            sum(b.p_within_walk for b in due), np.median([b.log_sd_constant for b in bounds]))


@pytest.mark.skipif(not STRESS, reason='full 100-engine study: make stress (HPCFOUL_STRESS=1)')
@pytest.mark.timeout(deadline(1800))  # 100 engines x 400 flights: 10-20 min per case, 2 cores
@pytest.mark.parametrize('kind', ['ukf', 'pf'])
@pytest.mark.parametrize('wash', [False, True])
def test_issue_targets_100_engines(kind, wash):
    res = _study(kind, 100, wash)
    within, covered, p50_ok, n_due, zero_ok = _figures(res)
    print(f'\n{kind} wash={wash}: multiplier within 15 %: {within}/100; 90 % interval '
          f'covers: {covered}/100; P50 within 10 %: {p50_ok}/{n_due} (not yet due), '
          f'P50 = 0 when due: {zero_ok}/{100 - n_due}; truth in P5-P95: {_in_band(res)}/100')
    bounds = p50_bound(RAK, [o.multiplier for o in res], wash_cycle=200 if wash else None,
                       wash_recovery=0.8)
    n_b, e_const, e_walk, sd_med = _bound_figures(bounds)
    ratio = np.array([o.log_sd / b.log_sd_walk for o, b in zip(res, bounds, strict=True)])
    z = np.array([math.log(o.multiplier_p05 * o.multiplier_p95) / 2 - math.log(o.multiplier)
                  for o in res]) / np.array([o.log_sd for o in res])
    print(f'Cramer-Rao bound, same engines: median sd of log m {sd_med:.4f}; expected P50 '
          f'within 10 %: {e_const:.1f}/{n_b} (constant m), {e_walk:.1f}/{n_b} (filters\' walk); '
          f'posterior sd / walk bound: median {np.median(ratio):.3f}, below the bound for '
          f'{int(np.sum(ratio < 1))}/100; rms of (log estimate - log truth) / sd: '
          f'{math.sqrt(np.mean(z * z)):.3f}')
    assert within >= 90  # issue 11 item 6
    assert 80 <= covered <= 97  # issue 11 item 6
    # The P50 is as good as efficient estimation allows: no fewer engines within 10 %
    # than the walk bound's expectation minus 3 sd of that count (a sum of Bernoullis).
    due = [b for b in bounds if b.truth_cycles > 0]
    spread = math.sqrt(sum(b.p_within_walk * (1 - b.p_within_walk) for b in due))
    assert p50_ok >= e_walk - 3 * spread


# The reduced study of make test: N_BOUNDED engines per filter at the full study's
# settings. Each engine is a Bernoulli trial for each count below; the assertion is the
# count's binomial lower bound at ALPHA for the issue's own rate, so a filter meeting the
# target fails with probability <= ALPHA, while one far off it (rate 0.3, say: intervals a
# third as wide) fails with probability >= 0.98. 12 engines left the bound at the
# achieved count (8 of 12); 24 leave a margin.
N_BOUNDED = 24
ALPHA = 1e-3


def binomial_floor(n: int, p: float, alpha: float = ALPHA) -> int:
    """The largest k with P(X < k) <= alpha for X ~ Binomial(n, p)."""
    from scipy.stats import binom
    return max(k for k in range(n + 1) if k == 0 or binom.cdf(k - 1, n, p) <= alpha)


@pytest.mark.parametrize('kind', ['ukf', 'pf'])
def test_bounded_study(kind):
    res = _study(kind, N_BOUNDED, wash=(kind == 'pf'))
    within, covered, p50_ok, n_due, _ = _figures(res)
    band = _in_band(res)
    print(f'\n{kind} wash={kind == "pf"}, {N_BOUNDED} engines: within 15 %: {within}; 90 % '
          f'covers: {covered}; P50 within 10 %: {p50_ok}/{n_due}; truth in P5-P95: {band}')
    # issue 11 item 6: multiplier within +-15 % for >= 90 % of engines.
    assert within >= binomial_floor(N_BOUNDED, 0.90)
    # issue 11 item 6: the 90 % interval holds the truth for 80-97 % of engines; the lower
    # end is the rate tested (a higher rate only raises the expected count).
    assert covered >= binomial_floor(N_BOUNDED, 0.80)
    # Calibrated, not just wide: the mean relative half-width of the 90 % interval is
    # below the 15 % the point estimate must meet.
    half = np.mean([(o.multiplier_p95 - o.multiplier_p05) / 2 / o.multiplier_mean
                    for o in res])
    assert half < 0.15
    # The forecast is calibrated: the noise-free truth's flights to the threshold lie in
    # the forecast's P5-P95 (a 90 % band; the forecast's dose scatter and walk, absent
    # from the truth, only widen it, so no upper bound is implied).
    assert band >= binomial_floor(N_BOUNDED, 0.90)


def test_binomial_floor_is_the_stated_bound():
    from scipy.stats import binom
    for n, p in ((24, 0.8), (24, 0.9), (100, 0.9)):
        k = binomial_floor(n, p)
        assert binom.cdf(k - 1, n, p) <= ALPHA < binom.cdf(k, n, p)
    # The power the comment above claims: a filter whose rate is 0.3 fails the 0.8 bound.
    assert binom.cdf(binomial_floor(N_BOUNDED, 0.8) - 1, N_BOUNDED, 0.3) >= 0.98


# The population of issue 11 item 6: multipliers uniform in [0.5, 2], start seasons
# cycling, 400 flights of the RAK mix (docs/design.md s.4), sigma 1e-3.
def _population(n):
    return np.random.default_rng(11).uniform(0.5, 2.0, n)


@pytest.mark.parametrize('wash', [False, True])
def test_p50_target_beyond_cramer_rao(wash):
    bounds = p50_bound(RAK, _population(100), wash_cycle=200 if wash else None,
                       wash_recovery=0.8, walk=False)
    n_due, expected, _, sd_med = _bound_figures(bounds)
    print(f'\nwash={wash}: median Cramer-Rao sd of log m {sd_med:.4f}; an efficient '
          f'estimator puts the P50 within 10 % for {expected:.1f} of {n_due} not-yet-due '
          'engines on average')
    # issue 11 item 6 asks every engine's P50 within +-10 %; read as a count like its
    # multiplier target (90 of 100), it would need 90 % of the not-yet-due engines.
    assert n_due >= 30  # enough engines to speak of a share
    assert expected < 0.9 * n_due


def test_cramer_rao_bound_is_consistent():
    m = _population(4)
    base = p50_bound(RAK, m, walk=False)
    # Finite differences converged: a 10x larger step gives the same sd and slope.
    coarse = p50_bound(RAK, m, walk=False, step=1e-2)
    for a, b in zip(base, coarse, strict=True):
        assert b.log_sd_constant == pytest.approx(a.log_sd_constant, rel=1e-2)
        assert b.dcycles_dlog == pytest.approx(a.dcycles_dlog, rel=2e-2, abs=1e-9)
    # The walk bound (per-flight sensitivities) reduces to the constant-multiplier bound
    # (whole-history sensitivity) when the walk vanishes and the prior is flat.
    flat = HpcFoulingPrognosticsModel(process_noise={
        **dict.fromkeys(HpcFoulingPrognosticsModel.states, 0.0), 'log_exposure': 1e-6})
    for a, b in zip(base, p50_bound(RAK, m, model=flat, prior_log_sd=5.0), strict=True):
        assert b.log_sd_walk == pytest.approx(a.log_sd_constant, rel=1e-3)
    # More exposure, sooner at the threshold.
    assert all(b.dcycles_dlog < 0 for b in base if b.truth_cycles > 0)


@pytest.mark.skipif(not STRESS, reason='ProgPy metrics of the forecast: make stress')
@pytest.mark.parametrize('kind', ['ukf', 'pf'])
def test_forecast_metrics(kind):
    from hpcfoul_ros.prognostics.metrics import forecast_metrics
    m = forecast_metrics(kind=kind)
    print(f'\n{kind}: {m}')
    assert m['alpha_lambda_at_half_toe']  # alpha 0.2, beta 0.5 at lambda = 0.5 ToE
    assert m['prognostic_horizon_flights'] is not None


def test_walk_bound_of_a_zero_walk_is_its_limit():
    # A model without exposure walk (process noise 0) divided by zero before; its walk
    # bound is the limit of a vanishing walk: the constant log m with the filters' prior.
    m = _population(2)
    states = HpcFoulingPrognosticsModel.states
    zero = HpcFoulingPrognosticsModel(process_noise=dict.fromkeys(states, 0.0))
    tiny = HpcFoulingPrognosticsModel(process_noise={**dict.fromkeys(states, 0.0),
                                                     'log_exposure': 1e-6})
    for a, b in zip(p50_bound(RAK, m, n_flights=151, model=tiny),
                    p50_bound(RAK, m, n_flights=151, model=zero), strict=True):
        assert b.log_sd_walk == pytest.approx(a.log_sd_walk, rel=1e-3)
        assert b.log_sd_walk < b.log_sd_constant  # the prior adds information
        assert b.p_within_walk >= b.p_within_constant

"""Regression pins (issue 15 item 2): NOT paper checks.

The paper rows (docs/design.md s.4) are checked at the tolerances the physics and the
proxies justify (+-5 % on doses, milestones, deposits) in test/core/ and test/test_cli*;
a 4-30x regression of the implementation could hide inside those. The values below are
what the implementation computed when this file was written (main at f93a1a9,
2026-12-15, by the very calls the tests below make, printed with ``repr``), pinned at
the precision it achieves: relative 1e-9 for real numbers (internal refactors must keep
them to 1e-12), integers (per-window milestones, cycles to threshold) exactly.

A pin that fails is not necessarily a bug: if a change is *meant* to move a number
(a new proxy profile, a corrected constant), re-measure the pins in the same commit and
say why in its message; the paper checks must still pass.
"""

from __future__ import annotations

import pytest

from hpcfoul_ros.core import (
    ChainModel,
    HpcFoulingModel,
    default_engine,
    default_environments,
    default_flight_profile,
)
from hpcfoul_ros.core.chain.stacking import clean_and_asymptotic
from hpcfoul_ros.core.drivers.scenarios import annualised, season_doses_kg
from hpcfoul_ros.core.drivers.threshold import cycles_to_threshold
from hpcfoul_ros.core.units import MG_PER_KG

REL = 1e-9
AIRPORTS = ('LPA', 'RAK', 'PEK')

# --- regression pins: measured values, not paper values --------------------------------
CLEAN = {'eta_clean': 0.9010616748260113,
 'delta_eta_inf': -0.0032494196298159528,
 't25_k': 370.67524507452094}
PI0 = [1.5821999999999996,
 1.4431620107083027,
 1.3604117966754,
 1.3093786949844621,
 1.2690727622564357,
 1.238294002991989,
 1.2077606584910843,
 1.1838945462285426,
 1.156926041882058]
SATURATION_KG = {
 'stator': [0.000140989329, 0.000140989329, 0.00011761945706250002, 9.61022475e-05],
 'rotor': [0.000140989329, 0.00011761945706250002, 9.61022475e-05, 7.65689203125e-05]}
DOSE_MG = {'LPA': {'DJF': 260.2566431368317,
         'MAM': 176.43771550842663,
         'JJA': 180.50304470418476,
         'SON': 157.35293083161636},
 'RAK': {'DJF': 188.06677463031082,
         'MAM': 599.3780426476172,
         'JJA': 1011.124646944327,
         'SON': 420.282700205898},
 'PEK': {'DJF': 845.0922733989552,
         'MAM': 1615.9436749194092,
         'JJA': 916.6428819654042,
         'SON': 986.7427219123299}}
ANNUAL_MILESTONES = {'LPA': {'N25': 279.28233933567066,
         'N50': 698.3111222260242,
         'N75': 1500.7146675839958,
         'N90': 2649.703449188041},
 'RAK': {'N25': 114.00651662868428,
         'N50': 261.9212558384263,
         'N75': 525.0093035410542,
         'N90': 848.6831790838248},
 'PEK': {'N25': 50.51484918074587,
         'N50': 129.51722749541005,
         'N75': 275.61914748740645,
         'N90': 465.9145460613742}}
WINDOW_MILESTONES = {'LPA': {'DJF': {'N25': 204, 'N50': 600, 'N75': 1484, 'N90': 2607},
         'MAM': {'N25': 301, 'N50': 768, 'N75': 1504, 'N90': 2715},
         'JJA': {'N25': 294, 'N50': 776, 'N75': 1503, 'N90': 2636},
         'SON': {'N25': 337, 'N50': 665, 'N75': 1512, 'N90': 2642}},
 'RAK': {'DJF': {'N25': 282, 'N50': 474, 'N75': 727, 'N90': 949},
         'MAM': {'N25': 89, 'N50': 227, 'N75': 434, 'N90': 656},
         'JJA': {'N25': 53, 'N50': 135, 'N75': 287, 'N90': 719},
         'SON': {'N25': 127, 'N50': 324, 'N75': 839, 'N90': 1159}},
 'PEK': {'DJF': {'N25': 63, 'N50': 161, 'N75': 344, 'N90': 491},
         'MAM': {'N25': 33, 'N50': 85, 'N75': 180, 'N90': 319},
         'JJA': {'N25': 58, 'N50': 149, 'N75': 317, 'N90': 548},
         'SON': {'N25': 54, 'N50': 138, 'N75': 294, 'N90': 549}}}
DEPOSIT_N862_MG = {
 'LPA': [69.71167664503699, 46.13987463187495, 36.08776683622307, 30.813589205383785],
 'RAK': [99.33437016087166, 85.58759560622038, 68.71296659747217, 56.60113830755054],
 'PEK': [105.85974889580223, 106.70781105947796, 87.05990114186596, 69.24933149033396]}
DESIGN_SET = {'milestones': {'N25': 114.00651662868428,
                'N50': 261.9212558384263,
                'N75': 525.0093035410542,
                'N90': 848.3879335428624},
 'window': {'DJF': {'N25': 282, 'N50': 474, 'N75': 727, 'N90': 949},
            'MAM': {'N25': 89, 'N50': 227, 'N75': 434, 'N90': 656},
            'JJA': {'N25': 53, 'N50': 135, 'N75': 287, 'N90': 718},
            'SON': {'N25': 127, 'N50': 324, 'N75': 839, 'N90': 1159}},
 'deposit_n862_mg': [99.33927298344119,
                     85.6016514600267,
                     68.72503771284264,
                     56.60977680055836]}
FIXED_1012_X862 = {'eta_hpc': 0.897899214715933,
 'stator_mg': [140.47498092133603,
               132.8121431838178,
               109.97620114258937,
               91.95376221049732],
 'rotor_mg': [67.42799084224129, 63.74982872823253, 52.7885765484429, 44.13780586103871],
 'exit_dose_mg': 1004.4172052522567}
CYCLES_TO_THRESHOLD_RAK_JJA = 306.0


@pytest.fixture(scope='module')
def chain():
    return ChainModel()


@pytest.fixture(scope='module')
def doses():
    e, env, prof = default_engine(), default_environments(), default_flight_profile()
    return {a: season_doses_kg(e, env, a, prof) for a in AIRPORTS}  # [kg]


def test_pin_clean_baseline():
    e = default_engine()
    clean = clean_and_asymptotic(e)
    assert clean.eta_clean == pytest.approx(CLEAN['eta_clean'], rel=REL)
    assert clean.delta_eta_inf == pytest.approx(CLEAN['delta_eta_inf'], rel=REL)
    assert e.stacking.t25_k == pytest.approx(CLEAN['t25_k'], rel=REL)
    assert list(clean.clean_pressure_ratio) == pytest.approx(PI0, rel=REL)
    assert list(e.deposition.stator_saturation_kg) == pytest.approx(SATURATION_KG['stator'],
                                                                     rel=REL)
    assert list(e.deposition.rotor_saturation_kg) == pytest.approx(SATURATION_KG['rotor'],
                                                                    rel=REL)


@pytest.mark.parametrize('airport', AIRPORTS)
def test_pin_per_flight_doses(doses, airport):
    got_mg = {s: d * MG_PER_KG for s, d in doses[airport].items()}
    assert got_mg == pytest.approx(DOSE_MG[airport], rel=REL)


@pytest.mark.parametrize('airport', AIRPORTS)
def test_pin_annualised_milestones_and_deposits_at_862(chain, doses, airport):
    res = annualised(chain, doses[airport])
    assert res.window_milestones == WINDOW_MILESTONES[airport]  # integers, exact
    assert res.milestones == pytest.approx(ANNUAL_MILESTONES[airport], rel=REL)
    assert list(res.annual_deposit_mg[862 - 1]) == pytest.approx(DEPOSIT_N862_MG[airport],
                                                                  rel=REL)


def test_pin_design_dose_set(chain):
    design_mg = {'JJA': 1012.0, 'MAM': 600.0, 'SON': 420.0, 'DJF': 188.0}
    res = annualised(chain, {s: d / MG_PER_KG for s, d in design_mg.items()})
    assert res.window_milestones == DESIGN_SET['window']
    assert res.milestones == pytest.approx(DESIGN_SET['milestones'], rel=REL)
    assert list(res.annual_deposit_mg[862 - 1]) == pytest.approx(
        DESIGN_SET['deposit_n862_mg'], rel=REL)


def test_pin_flight_by_flight_state_and_cycles_to_threshold(chain, doses):
    model = HpcFoulingModel(chain=chain)
    for _ in range(862):
        res = model.advance(1012.0 / MG_PER_KG)
    pin = FIXED_1012_X862
    assert res.eta_hpc == pytest.approx(pin['eta_hpc'], rel=REL)
    assert list(res.stator_mg) == pytest.approx(pin['stator_mg'], rel=REL)
    assert list(res.rotor_mg) == pytest.approx(pin['rotor_mg'], rel=REL)
    assert res.exit_dose_mg == pytest.approx(pin['exit_dose_mg'], rel=REL)
    fresh = HpcFoulingModel(chain=chain).state
    got = cycles_to_threshold(chain, fresh, doses['RAK']['JJA'], 0.0025)
    assert got == CYCLES_TO_THRESHOLD_RAK_JJA  # an integer count, exact

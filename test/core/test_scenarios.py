"""Scenario-level numbers of the paper (docs/design.md s.4 rows) and cycles-to-threshold."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hpcfoul_ros.core import (
    ChainModel,
    EngineState,
    HpcFoulError,
    HpcFoulingModel,
    default_engine,
    default_environments,
    default_flight_profile,
)
from hpcfoul_ros.core.drivers.scenarios import (
    annualised,
    milestones,
    season_doses_kg,
    season_window_doses,
)
from hpcfoul_ros.core.drivers.threshold import cycles_to_threshold
from hpcfoul_ros.core.units import MG_PER_KG
from test import paper_tables as ref

NAMES = ('N25', 'N50', 'N75', 'N90')


@pytest.fixture(scope='module')
def chain():
    return ChainModel()


@pytest.fixture(scope='module')
def route_results(chain):
    e, env, prof = default_engine(), default_environments(), default_flight_profile()
    return {a: annualised(chain, season_doses_kg(e, env, a, prof)) for a in ('LPA', 'RAK', 'PEK')}


def test_calibration_rak_annualised_milestones_table_cycle_milestones(route_results):
    """Holds by construction: the RAK profile gives the paper's doses, and MAM/SON were
    back-calculated from this table (docs/design.md s.4). Guards that the calibration
    persists; not evidence of the paper."""
    got = route_results['RAK'].milestones
    paper = ref.table_cycle_milestones
    for n in NAMES:
        # Table cycle_milestones: within +-5 % of the paper's Marrakech row ...
        assert abs(got[n] / paper['Marrakech'][n] - 1) <= 0.05, n
        # ... and between the two in-service samples (Sec. 4.3).
        assert paper['Richardson'][n] < got[n] < paper['Sallee'][n], n


def test_pin_design_dose_set_milestones_and_deposits(chain):
    """docs/design.md s.4: doses 1012/600/420/188 mg give 114/262/525/848 and
    99.3/85.6/68.7/56.6.
    """
    res = annualised(chain, {s: d / MG_PER_KG for s, d in ref.fig_per_flight_dose_rak_mg.items()})
    assert [round(res.milestones[n]) for n in NAMES] == [114, 262, 525, 848]
    np.testing.assert_allclose(res.annual_deposit_mg[861], [99.3, 85.6, 68.7, 56.6], atol=0.05)


def test_paper_route_ordering_sec45(route_results):
    # Sec. 4.5: Beijing reaches every milestone first, then Marrakech, then the Canaries.
    for n in NAMES:
        assert (route_results['PEK'].milestones[n] < route_results['RAK'].milestones[n]
                < route_results['LPA'].milestones[n]), n


def test_paper_stage_ordering_at_every_cycle_sec44(route_results):
    dep = route_results['RAK'].annual_deposit_mg  # (N, 4)
    assert np.all(dep[:, 0] > dep[:, 1])
    assert np.all(dep[:, 1] > dep[:, 2])
    assert np.all(dep[:, 2] > dep[:, 3])


def test_paper_per_blade_deposit_at_862_sec44(route_results):
    dep = route_results['RAK'].annual_deposit_mg[862 - 1]
    # Sec. 4.4: 99.2, 85.5, 68.6, 56.5 mg per blade at N = 862, each +-5 %.
    np.testing.assert_allclose(dep, ref.sec44_deposit_n862_mg, rtol=0.05)


def test_paper_season_start_ordering_at_360_fig_seasonal(route_results):
    stage1 = dict(zip(('DJF', 'MAM', 'JJA', 'SON'),
                      route_results['RAK'].mean_deposit_mg[:, 360 - 1, 0]))
    # Fig. seasonal: JJA > MAM > SON > DJF at N = 360.
    assert stage1['JJA'] > stage1['MAM'] > stage1['SON'] > stage1['DJF']


def test_season_window_cycles_through_the_year():
    doses = {'DJF': 1.0, 'MAM': 2.0, 'JJA': 3.0, 'SON': 4.0}
    w = season_window_doses(doses, 'SON', 10, flights_per_season=3)
    assert w.tolist() == [4, 4, 4, 1, 1, 1, 2, 2, 2, 3]


def test_milestones_first_crossing_and_not_reached():
    d = np.array([[0.1, 0.3, 0.5, 0.8, 0.95], [0.0, 0.1, 0.2, 0.3, 0.4]])
    assert milestones(d).tolist() == [[2, 3, 4, 5], [4, 0, 0, 0]]


def test_consistency_cycles_to_threshold_bisection_vs_flight_by_flight(chain):
    model = HpcFoulingModel(chain=chain)
    for _ in range(37):
        model.advance(450.0 / MG_PER_KG)
    thr = 0.002
    got = cycles_to_threshold(chain, model.state, 700.0 / MG_PER_KG, thr)
    # Flight-by-flight check of the answer.
    k = int(got)
    sim = HpcFoulingModel(chain=chain, state=EngineState.from_dict(model.state.to_dict()))
    losses = [-sim.advance(700.0 / MG_PER_KG).delta_eta for _ in range(k)]
    assert losses[-1] >= thr and (k == 1 or losses[-2] < thr)


def test_cycles_to_threshold_edge_cases(chain):
    state = EngineState()
    # Above the asymptotic loss (Sec. 4.3: 0.00325) it is never reached.
    assert math.isinf(cycles_to_threshold(chain, state, 500.0 / MG_PER_KG, 0.004))
    assert math.isinf(cycles_to_threshold(chain, state, 0.0 / MG_PER_KG, 0.001))
    model = HpcFoulingModel(chain=chain)
    model.advance(1e9 / MG_PER_KG)
    assert cycles_to_threshold(chain, model.state, 500.0 / MG_PER_KG, 0.001) == 0.0
    with pytest.raises(HpcFoulError, match=r'wash_threshold_delta_eta: .*\(0, 1\]'):
        cycles_to_threshold(chain, state, 500.0 / MG_PER_KG, 0.0)


def test_cycles_to_threshold_decreases_as_engine_fouls(chain):
    model = HpcFoulingModel(chain=chain)
    prev = cycles_to_threshold(chain, model.state, 600.0 / MG_PER_KG, 0.0025)
    for _ in range(5):
        for _ in range(40):
            model.advance(600.0 / MG_PER_KG)
        now = cycles_to_threshold(chain, model.state, 600.0 / MG_PER_KG, 0.0025)
        assert now < prev
        prev = now


def test_state_round_trip_and_validation(chain):
    model = HpcFoulingModel(chain=chain)
    for _ in range(3):
        model.advance(800.0 / MG_PER_KG)
    model.wash(0.5)
    again = EngineState.from_dict(model.state.to_dict(), chain)
    assert again.to_dict() == model.state.to_dict()
    bad = model.state.to_dict()
    bad['stator_kg'][0] = 1.0
    with pytest.raises(HpcFoulError, match='exceeds its saturation mass'):
        EngineState.from_dict(bad, chain)
    bad = model.state.to_dict()
    bad['cycles'] = -1
    with pytest.raises(HpcFoulError, match='cycles: expected an integer >= 0'):
        EngineState.from_dict(bad)
    bad = model.state.to_dict()
    del bad['rotor_kg']
    with pytest.raises(HpcFoulError, match='missing field rotor_kg'):
        EngineState.from_dict(bad)

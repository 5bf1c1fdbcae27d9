"""The ProgPy model of one engine on the core kernel (issue 11 item 1, docs/design.md s.8)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from filterpy.monte_carlo import systematic_resample
from progpy.predictors import MonteCarlo
from progpy.state_estimators import ParticleFilter, UnscentedKalmanFilter
from progpy.uncertain_data import MultivariateNormalDist

from hpcfoul_ros.cli.model import chain_table
from hpcfoul_ros.core.drivers.model import HpcFoulingModel
from hpcfoul_ros.core.errors import HpcFoulError
from hpcfoul_ros.core.units import MG_PER_KG
from hpcfoul_ros.prognostics.engine_model import MASS_STATES, HpcFoulingPrognosticsModel
from hpcfoul_ros.prognostics.validation import p50_bound

# docs/design.md s.4: the RAK dose set that reproduces the paper's milestones [mg].
RAK = {'DJF': 188.0, 'MAM': 600.0, 'JJA': 1012.0, 'SON': 420.0}


@pytest.fixture(scope='module')
def model():
    return HpcFoulingPrognosticsModel(process_noise=0.0, measurement_noise=0.0)


def _doses(n=1200, seed=4):
    rng = np.random.default_rng(seed)
    return rng.choice(list(RAK.values()), size=n) * rng.lognormal(0.0, 0.5, size=n)


def test_interface_names(model):
    assert model.inputs == ['dose_kg']
    assert model.states == [*MASS_STATES, 'log_exposure']
    assert model.outputs == ['delta_eta'] and model.events == ['wash_due']


def test_deterministic_trajectory_equals_chain(model):
    # docs/design.md s.8 / issue 11: same doses -> same delta_eta as `hpcfoul chain` (1e-12).
    doses = _doses()

    def load(t, x=None):
        return model.InputContainer({'dose_kg': doses[min(int(t), doses.size - 1)] / MG_PER_KG})

    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        res = model.simulate_to(doses.size, load, dt=1.0, save_freq=1.0,
                                x=model.initial_state())
    de = np.array([z['delta_eta'] for z in res.outputs])[1:]
    ref = chain_table(model.kernel.chain, doses)
    assert de.size == doses.size
    np.testing.assert_allclose(de, ref['delta_eta'], rtol=0, atol=1e-12)
    last = res.states[-1]
    for j in range(4):
        assert abs(last[f'stator_kg_{j + 1}'] - ref[f'stator_mg_{j + 1}'][-1] / MG_PER_KG) <= 1e-15
        assert abs(last[f'rotor_kg_{j + 1}'] - ref[f'rotor_mg_{j + 1}'][-1] / MG_PER_KG) <= 1e-15


def test_simulate_to_threshold_stops_at_wash_due(model):
    dose = RAK['JJA'] / MG_PER_KG

    def load(t, x=None):
        return model.InputContainer({'dose_kg': dose})

    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        res = model.simulate_to_threshold(load, dt=1.0, save_freq=1.0, x=model.initial_state())
    de = np.array([z['delta_eta'] for z in res.outputs])
    assert de[-1] <= -model['wash_threshold_delta_eta'] < de[-2]
    ref = chain_table(model.kernel.chain, np.full(len(res.times) - 1, RAK['JJA']))
    n_ref = int(np.argmax(ref['delta_eta'] <= -0.0025)) + 1
    assert res.times[-1] == n_ref


def test_exposure_multiplies_the_dose(model):
    x = model.initial_state(log_exposure=np.log(1.7))
    u = model.InputContainer({'dose_kg': 500 / MG_PER_KG})
    a = model.next_state(x, u, 1.0)
    b = model.next_state(model.initial_state(),
                         model.InputContainer({'dose_kg': 850 / MG_PER_KG}), 1.0)
    np.testing.assert_allclose(a.matrix[:8], b.matrix[:8], rtol=1e-14)
    assert a['log_exposure'] == pytest.approx(np.log(1.7))


def test_vectorised_rows_equal_single_rows(model):
    rng = np.random.default_rng(0)
    rows = np.zeros((9, 5))
    rows[8] = rng.normal(0, 0.4, 5)
    x = model.StateContainer(rows)
    u = model.InputContainer({'dose_kg': 700 / MG_PER_KG})
    for _ in range(30):
        x = model.next_state(x, u, 1.0)
    out = model.output(x)['delta_eta']
    for i in range(5):
        xi = model.StateContainer(rows[:, i:i + 1].copy())
        for _ in range(30):
            xi = model.next_state(xi, u, 1.0)
        assert np.array_equal(xi.matrix[:, 0], x.matrix[:, i])
        assert model.output(xi)['delta_eta'] == out[i]


def test_wash_is_the_node_rule(model):
    eng = HpcFoulingModel()
    for _ in range(200):
        eng.advance(600.0 / MG_PER_KG)
    x = model.initial_state(eng.state.stator_kg, eng.state.rotor_kg, 0.3)
    eng.wash(0.8)
    y = model.wash(x, 0.8)
    np.testing.assert_allclose(y.matrix[:8, 0], eng.state.stator_kg + eng.state.rotor_kg,
                               rtol=1e-15)
    assert y['log_exposure'] == 0.3
    a = model.wash_matrix(0.8)
    np.testing.assert_allclose(a @ x.matrix[:, 0], y.matrix[:, 0], rtol=1e-15)
    with pytest.raises(HpcFoulError, match='wash_recovery_fraction'):
        model.wash(x, 1.5)


def test_bad_dt_and_threshold_refused(model):
    x = model.initial_state()
    u = model.InputContainer({'dose_kg': 1e-4})
    with pytest.raises(HpcFoulError, match='dt'):
        model.next_state(x, u, 0.5)
    with pytest.raises(HpcFoulError, match='wash_threshold_delta_eta'):
        HpcFoulingPrognosticsModel(wash_threshold_delta_eta=0.004)  # above the asymptote


def _prior(m):
    mean = np.zeros(9)
    cov = np.diag([1e-20] * 8 + [0.25])
    return MultivariateNormalDist(m.states, mean, cov)


def test_runs_unchanged_under_progpy_estimators_and_predictor():
    # ProgPy's own UKF, PF and MonteCarlo, called as their docs show.
    m = HpcFoulingPrognosticsModel()
    u = m.InputContainer({'dose_kg': 800 / MG_PER_KG})
    truth = m.initial_state(log_exposure=np.log(1.5))
    np.random.seed(3)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        ukf = UnscentedKalmanFilter(m, _prior(m), Q=np.diag([1e-20] * 8 + [4e-6]),
                                    R=np.array([[1e-6]]), alpha=1.0, beta=2.0, kappa=0.0,
                                    t0=0.0, dt=1.0)
        pf = ParticleFilter(m, _prior(m), num_particles=300, t0=0.0, dt=1.0,
                            measurement_noise={'delta_eta': 1e-3},
                            resample_fcn=systematic_resample)
        for k in range(1, 151):
            truth = m.next_state(truth, u, 1.0)
            z = m.OutputContainer({'delta_eta': m.output(truth)['delta_eta']
                                   + 1e-3 * np.random.standard_normal()})
            ukf.estimate(float(k), u, z)
            pf.estimate(float(k), u, z)
        mc = MonteCarlo(m)
        pred = mc.predict(ukf.x, lambda t, x=None: u, n_samples=20, dt=1.0, save_freq=1e9,
                          t0=150.0)
    # What any estimator can know here: the Cramer-Rao sd of log m for these 150
    # measurements (sigma 1e-3, 800 mg a flight), ~0.097. Over 20 seeds (0-19) the
    # filters achieve it: UKF rms error of log m 0.105, posterior sd 0.097-0.119 (PF
    # 0.054-0.119; 300 particles estimate their spread less well). So each estimate is
    # held to 3 bound-sd of the truth (a Gaussian efficient estimate misses that with
    # probability 0.003), and each filter's own sd to at most 1.5x the bound (measured
    # <= 1.23x; a filter that ignored the measurements would keep the prior's 0.5).
    (bound,) = p50_bound(dict.fromkeys(('DJF', 'MAM', 'JJA', 'SON'), 800.0), [1.5],
                         n_flights=151, noise_sd=1e-3, model=HpcFoulingPrognosticsModel(),
                         walk=False)
    sd_bound = bound.log_sd_constant
    for name, x in (('ukf', ukf.x), ('pf', pf.x)):
        err = x.mean['log_exposure'] - np.log(1.5)
        sd = float(np.sqrt(np.asarray(x.cov)[-1, -1]))
        assert abs(err) <= 3 * sd_bound, (name, err, sd_bound)
        assert sd <= 1.5 * sd_bound, (name, sd, sd_bound)
    # The forecast from t0 = 150: every sample reaches wash_due, and the noise-free truth's
    # flight (found by stepping the model) lies within 3 sd of the samples' median (20 seeds:
    # at most 2.0 sd; 258 flights for m = 1.5 against medians 215-318).
    x, due = m.initial_state(log_exposure=np.log(1.5)), 0
    while not m.threshold_met(x)['wash_due']:
        x, due = m.next_state(x, u, 1.0), due + 1
    toe = [t['wash_due'] for t in pred.time_of_event]
    assert all(t is not None for t in toe)
    toe = np.asarray(toe, float)
    assert abs(np.median(toe) - due) <= 3 * toe.std(ddof=1), (due, np.median(toe), toe.std())


@pytest.mark.parametrize('seed', range(6))
def test_one_event_for_every_search(model, seed):
    # The deterministic search (core cycles_to_threshold), the vectorised forecast with
    # no walk and no scatter, and ProgPy's threshold_met all use the one wash_due
    # predicate: the same flight count k, not due after k - 1 flights, due after k.
    from hpcfoul_ros.core.drivers.model import EngineState
    from hpcfoul_ros.core.drivers.threshold import cycles_to_threshold
    from hpcfoul_ros.prognostics.forecast import forecast_cycles

    rng = np.random.default_rng(seed)
    dose_kg = float(rng.uniform(50.0, 500.0)) / MG_PER_KG
    thr = float(model['wash_threshold_delta_eta'])
    chain = model.kernel.chain
    k = cycles_to_threshold(chain, EngineState(), dose_kg, thr)
    assert 1 <= k < np.inf
    row = np.zeros((1, len(MASS_STATES) + 1))
    fc = forecast_cycles(chain.kernel, row, dose_kg, thr, 0.0, 0.0, rng)[0]
    assert fc == k
    x0 = model.initialize()
    u = model.InputContainer({'dose_kg': dose_kg})
    before = model.next_state(x0, u, k - 1)
    assert not model.threshold_met(before)['wash_due']
    assert model.threshold_met(model.next_state(before, u, 1))['wash_due']


# -- one model object through ProgPy's filters and then the project's own tools ----------
def _run_progpy_ukf(m, flights=3):
    """ProgPy's own UnscentedKalmanFilter on ``m``, a few measured flights (as its docs)."""
    u = m.InputContainer({'dose_kg': 800 / MG_PER_KG})
    x = m.initial_state(log_exposure=np.log(1.5))
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        ukf = UnscentedKalmanFilter(m, _prior(m), Q=np.diag([1e-20] * 8 + [4e-6]),
                                    R=np.array([[1e-6]]), alpha=1.0, beta=2.0, kappa=0.0,
                                    t0=0.0, dt=1.0)
        for k in range(1, flights + 1):
            x = m.next_state(x, u, 1.0)
            ukf.estimate(float(k), u, m.OutputContainer({'delta_eta': m.output(x)['delta_eta']}))


def test_p50_bound_on_a_model_progpy_filters_ran_on():
    # ProgPy 1.9's UnscentedKalmanFilter zeroes the process_noise of the model it runs on
    # (its state transition sets it to 0 and never puts it back). p50_bound on that model
    # then divided by the zero walk variance even with walk=False (ZeroDivisionError);
    # the constant-multiplier bound needs no walk and must equal a fresh model's.
    fresh = p50_bound(dict.fromkeys(('DJF', 'MAM', 'JJA', 'SON'), 800.0), [1.5],
                      n_flights=151, noise_sd=1e-3, model=HpcFoulingPrognosticsModel(),
                      walk=False)
    m = HpcFoulingPrognosticsModel()
    _run_progpy_ukf(m)
    assert m['process_noise']['log_exposure'] == 0.0  # ProgPy's side effect, as described
    got = p50_bound(dict.fromkeys(('DJF', 'MAM', 'JJA', 'SON'), 800.0), [1.5],
                    n_flights=151, noise_sd=1e-3, model=m, walk=False)
    assert got == fresh


def test_engine_estimator_leaves_the_models_walk_alone():
    # The project's EngineEstimator drives the same ProgPy UKF; the model it is given keeps
    # its exposure walk afterwards, so a second estimator (validate's next engine, the
    # node's restart) and the forecast (history, live_estimate) read the configured walk.
    from hpcfoul_ros.prognostics.engine_model import DEFAULT_EXPOSURE_WALK_SD
    from hpcfoul_ros.prognostics.estimator import EngineEstimator

    m = HpcFoulingPrognosticsModel()
    est = EngineEstimator(m, 'ukf')
    for k in range(5):
        est.flight(800 / MG_PER_KG, -2e-4 * (k + 1))
    assert m['process_noise']['log_exposure'] == DEFAULT_EXPOSURE_WALK_SD
    assert all(m['process_noise'][s] == 0.0 for s in MASS_STATES)
    q_first = np.asarray(est.filter.filter.Q)
    second = EngineEstimator(m, 'ukf')
    np.testing.assert_array_equal(np.asarray(second.filter.filter.Q), q_first)

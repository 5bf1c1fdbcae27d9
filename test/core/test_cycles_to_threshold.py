"""cycles_to_threshold evaluates its search points in batches: same answers as one by one.

The reference below is the search as written before the batching (doubling, then
bisection, one kernel call per point; ``core.drivers.threshold`` Notes): the batched
version must return exactly the same flight count, over many seeded states, doses and
thresholds, the edge cases (0, inf, a small horizon) included.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hpcfoul_ros.core.chain.parameters import default_engine
from hpcfoul_ros.core.drivers.model import ChainModel, EngineState
from hpcfoul_ros.core.drivers.threshold import cycles_to_threshold, flights_to_threshold, wash_due
from hpcfoul_ros.core.units import MG_PER_KG

N_STAGES = 4


def one_by_one(chain: ChainModel, state: EngineState, dose_kg: float, thr: float,
               max_cycles: int = 10_000_000) -> float:
    kern = chain.kernel
    s0 = np.array(state.stator_kg, float).reshape(N_STAGES, 1)
    r0 = np.array(state.rotor_kg, float).reshape(N_STAGES, 1)

    def loss(k: int) -> float:
        s, r = s0.copy(), r0.copy()
        kern.step(s, r, np.array([k * dose_kg]))
        return float(-kern.delta_eta(s, r)[0])

    if -kern.delta_eta(s0, r0)[0] >= thr:
        return 0.0
    if dose_kg == 0.0 or -kern.delta_eta_inf < thr:
        return math.inf
    if loss(max_cycles) < thr:
        return math.inf
    lo, hi = 0, 1
    while loss(hi) < thr:
        lo, hi = hi, hi * 2
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if loss(mid) >= thr:
            hi = mid
        else:
            lo = mid
    return float(hi)


@pytest.fixture(scope='module')
def chain():
    return ChainModel(default_engine())


def test_path_independent_engine(chain):
    assert chain.kernel.constants.path_independent  # the batched branch is the one tested


@pytest.mark.parametrize('seed', range(12))
def test_same_flight_count_as_one_point_at_a_time(chain, seed):
    rng = np.random.default_rng(seed)
    k = chain.constants
    inf_loss = -chain.kernel.delta_eta_inf
    for _ in range(15):
        fill = rng.uniform(0.0, 0.6, size=2)
        state = EngineState(stator_kg=list(rng.uniform(0, fill[0], N_STAGES)
                                           * k.stator_saturation_kg),
                            rotor_kg=list(rng.uniform(0, fill[1], N_STAGES)
                                          * k.rotor_saturation_kg))
        dose = 0.0 if rng.random() < 0.05 else float(10 ** rng.uniform(-6.5, -3))  # [kg]
        pick = rng.random()
        thr = float(inf_loss * rng.uniform(0.02, 0.999) if pick < 0.85 else
                    inf_loss * 1.01 if pick < 0.9 else rng.uniform(1e-6, 0.01))
        horizon = 10_000_000 if rng.random() < 0.85 else int(rng.integers(1, 5000))
        want = one_by_one(chain, state, dose, thr, horizon)
        got = cycles_to_threshold(chain, state, dose, thr, horizon)
        assert got == want, (seed, state, dose, thr, horizon)


# -- the one search, vectorised over states (core/drivers/threshold.py) ------------------
def _states(rng, chain, n):
    k = chain.constants
    fill = rng.uniform(0.0, 0.6, size=(2, n))
    s = rng.uniform(0, 1, (N_STAGES, n)) * fill[0] * np.reshape(k.stator_saturation_kg, (-1, 1))
    r = rng.uniform(0, 1, (N_STAGES, n)) * fill[1] * np.reshape(k.rotor_saturation_kg, (-1, 1))
    return s, r


@pytest.mark.parametrize('seed', range(4))
def test_columns_equal_the_search_one_state_at_a_time(chain, seed):
    # Every column of one vectorised call gets the flight count the reference search
    # (above, one point per kernel call) gives its state alone: 0, finite and inf rows
    # mixed in one call, each with its own dose.
    rng = np.random.default_rng(100 + seed)
    n = 40
    s, r = _states(rng, chain, n)
    dose = 10 ** rng.uniform(-6.5, -3, n)
    dose[rng.random(n) < 0.1] = 0.0
    inf_loss = -chain.kernel.delta_eta_inf
    thr = float(inf_loss * rng.uniform(0.05, 0.9))
    horizon = 10_000_000 if seed % 2 == 0 else int(rng.integers(1, 5000))
    got = flights_to_threshold(chain.kernel, s, r, dose, thr, horizon_flights=horizon)
    for i in range(n):
        state = EngineState(stator_kg=list(s[:, i]), rotor_kg=list(r[:, i]))
        assert got[i] == one_by_one(chain, state, float(dose[i]), thr, horizon), (seed, i)
    assert np.isfinite(got).sum() >= n // 10  # finite counts drawn (else the test is idle)


def test_schedule_is_the_cumulative_dose(chain):
    # With a schedule, flight k's dose is dose * schedule[min(k, L) - 1]: the search on the
    # cumulative dose gives the first flight at which stepping the schedule flight by flight
    # is due (stepped here with the kernel, one flight at a time).
    rng = np.random.default_rng(7)
    thr = 0.0025
    sched = rng.uniform(0.0, 2.0, 300)
    mult = rng.uniform(0.5, 2.0, 12)
    base = 600.0 / MG_PER_KG
    got = flights_to_threshold(chain.kernel, np.zeros((N_STAGES, 12)),
                               np.zeros((N_STAGES, 12)), mult * base, thr,
                               schedule=sched)
    kern = chain.kernel
    for i in range(12):
        s, r = kern.clean_state(1)
        k = 0
        while not wash_due(kern.delta_eta(s, r), thr)[0]:
            k += 1
            kern.step(s, r, np.array([mult[i] * base * sched[min(k, sched.size) - 1]]))
        assert got[i] == k, (i, got[i], k)


def test_clipped_engine_walks_flight_by_flight():
    # When the clips can bind (tiny deposition constant: test_deposition) the search
    # steps every column flight by flight; it then equals stepping one state alone.
    from dataclasses import replace
    e = default_engine()
    chain = ChainModel(replace(e, deposition=replace(e.deposition,
                                                     deposition_constant_kg=2e-6)))
    assert not chain.kernel.constants.path_independent
    kern = chain.kernel
    thr = float(-kern.delta_eta_inf * 0.3)
    dose = np.array([300.0, 800.0, 0.0, 1500.0]) / MG_PER_KG
    got = flights_to_threshold(kern, np.zeros((N_STAGES, 4)), np.zeros((N_STAGES, 4)), dose,
                               thr, horizon_flights=20_000)
    for i, d in enumerate(dose):
        s, r = kern.clean_state(1)
        want = math.inf
        for k in range(1, 20_001 if d > 0 else 1):
            kern.step(s, r, np.array([d]))
            if wash_due(kern.delta_eta(s, r), thr)[0]:
                want = float(k)
                break
        assert got[i] == want, (i, got[i], want)
    assert np.isfinite(got).sum() == 3

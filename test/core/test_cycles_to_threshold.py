"""cycles_to_threshold evaluates its search points in batches: same answers as one by one.

The reference below is the search as written before the batching (doubling, then
bisection, one kernel call per point; ``core.drivers.scenarios`` Notes): the batched
version must return exactly the same flight count, over many seeded states, doses and
thresholds, the edge cases (0, inf, a small horizon) included.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hpcfoul_ros.core.chain.parameters import default_engine
from hpcfoul_ros.core.drivers.model import ChainModel, EngineState
from hpcfoul_ros.core.drivers.scenarios import cycles_to_threshold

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

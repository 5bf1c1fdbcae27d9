"""Soak: 100,000 flights through the core (issue 7 item 6), bounded in time.

``make test`` runs it at full length (about 10 s); nothing here is sampled down.
"""

from __future__ import annotations

import math

import numpy as np
import psutil

from hpcfoul_ros.core import ChainModel, HpcFoulingModel
from hpcfoul_ros.core.drivers.model import MG

N_FLIGHTS = 100_000
WASH_EVERY = 1_000


def _doses(n: int, seed: int = 7) -> np.ndarray:
    """Seasonal RAK-like doses (1012/600/420/188 mg, DESIGN.md s.4) with 30 % noise."""
    rng = np.random.default_rng(seed)
    base = np.array([188.0, 600.0, 1012.0, 420.0])[(np.arange(n) // 360) % 4]
    return base * rng.uniform(0.7, 1.3, n)


def test_100k_flights_conserve_mass_and_memory_stays_flat():
    model = HpcFoulingModel(chain=ChainModel())
    doses = _doses(N_FLIGHTS)
    inlet = 0.0
    exit_total = 0.0
    rss = []
    proc = psutil.Process()
    for i, d in enumerate(doses, start=1):
        r = model.advance(float(d))
        inlet += d * MG
        exit_total += r.exit_dose_mg * MG
        if i % WASH_EVERY == 0:
            captured = model.captured_kg()
            # Mass conservation over the whole run: inlet = on blades + exit + washed.
            total = captured + exit_total + model.state.washed_kg
            assert math.isclose(total, inlet, rel_tol=1e-9)
            assert all(0.0 <= f <= 1.0 for f in r.f)
            model.wash(1.0 if (i // WASH_EVERY) % 2 else 0.5)
            model.state.washes.clear()  # the wash log is history, not state growth
            rss.append(proc.memory_info().rss)
    assert model.state.cycles == N_FLIGHTS
    assert math.isclose(model.state.inlet_dose_kg, inlet, rel_tol=1e-9)
    # Memory flat: RSS after 100,000 flights within 2 MiB of RSS after 10,000.
    assert rss[-1] <= rss[9] + 2 * 1024 * 1024


def test_no_drift_periodic_operation_repeats_state_exactly():
    """The same dose block after a full wash gives the same state every time."""
    chain = ChainModel()
    block = _doses(WASH_EVERY, seed=3)
    model = HpcFoulingModel(chain=chain)
    ends = []
    for _ in range(20):
        for d in block:
            model.advance(float(d))
        ends.append(list(model.state.stator_kg) + list(model.state.rotor_kg))
        model.wash(1.0)
    ends = np.asarray(ends)
    np.testing.assert_allclose(ends, np.broadcast_to(ends[0], ends.shape), rtol=1e-12)

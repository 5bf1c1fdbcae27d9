"""Paper rows of DESIGN.md s.4 through independent oracles (issue 15 item 2).

The paper checks in test/core/ run the project's vectorised core. Here the same rows
are reached by code that shares nothing with it but the parameter set: the plain-Python
chain of bench/bench_chain.py (Eqs. stator .. etaHPC written out loop by loop; itself
held to the core at 1e-12 by test/test_bench_chain.py), fed season windows built here
from DESIGN.md s.3's definition (360 flights per season, calendar order from the
window's start season; annualised = geometric mean over the four windows). Tolerances
are DESIGN.md s.4's. The dose set is the paper's (Fig. per-flight dose and its
inversion, DESIGN.md s.4), so Layer 1 is not involved. (The per-flight dose row itself
has no independent oracle yet: test/core/test_streaming.py holds the streaming tracker
to the core's flight_dose, two paths sharing Eq. (dose)'s one implementation.)
"""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pytest

from hpcfoul_ros.core import default_engine
from test import paper_tables as ref

BENCH = Path(__file__).resolve().parents[1] / 'bench' / 'bench_chain.py'
CALENDAR = ('DJF', 'MAM', 'JJA', 'SON')
PER_SEASON = 360  # DESIGN.md s.3: 4 cycles/day x 90 days
MILESTONES = {'N25': 0.25, 'N50': 0.50, 'N75': 0.75, 'N90': 0.90}
N_FLIGHTS = 4 * PER_SEASON


@pytest.fixture(scope='module')
def oracle():
    """(constants, per-window run) of the plain-Python chain on the paper's dose set."""
    spec = importlib.util.spec_from_file_location('bench_chain_oracle', BENCH)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    k = bench.baseline_constants(default_engine())
    doses = ref.fig_per_flight_dose_rak_mg
    windows = []
    for start in CALENDAR:
        i0 = CALENDAR.index(start)
        windows.append([doses[CALENDAR[(i0 + n // PER_SEASON) % 4]] * 1e-6  # mg -> kg
                        for n in range(N_FLIGHTS)])
    return k, bench.baseline_run(k, windows)


def _geomean(values) -> float:
    return math.exp(sum(math.log(v) for v in values) / len(values))


def _first_crossing(d_overall: list[float], level: float) -> int:
    return next(n for n, d in enumerate(d_overall, start=1) if d >= level)


def _mean_deposit_mg(k, run, window: int, n: int) -> list[float]:
    """Blade-count weighted mean of stator and rotor deposit per blade at cycle n [mg]."""
    ms, mr = run['stator_kg'][window][n - 1], run['rotor_kg'][window][n - 1]
    return [(k['ns'][j] * ms[j] + k['nr'][j] * mr[j]) / (k['ns'][j] + k['nr'][j]) * 1e6
            for j in range(len(ms))]


def test_oracle_rak_annualised_milestones_table_cycle_milestones(oracle):
    _k, run = oracle
    for name, level in MILESTONES.items():
        got = _geomean([_first_crossing(run['d_overall'][w], level) for w in range(4)])
        paper = ref.table_cycle_milestones
        # Table cycle_milestones, DESIGN.md s.4: within +-5 % of the Marrakech row ...
        assert abs(got / paper['Marrakech'][name] - 1) <= 0.05, (name, got)
        # ... and between the two in-service samples (Sec. 4.3).
        assert paper['Richardson'][name] < got < paper['Sallee'][name], (name, got)


def test_oracle_per_blade_deposit_at_862_sec44_and_stage_ordering(oracle):
    k, run = oracle
    dep = [_geomean([_mean_deposit_mg(k, run, w, 862)[j] for w in range(4)])
           for j in range(4)]
    # Sec. 4.4: 99.2, 85.5, 68.6, 56.5 mg per blade at N = 862, each +-5 %.
    for got, paper in zip(dep, ref.sec44_deposit_n862_mg):
        assert abs(got / paper - 1) <= 0.05, (dep, ref.sec44_deposit_n862_mg)
    # Sec. 4.4: m1 > m2 > m3 > m4 at every N (every window, every cycle).
    for w in range(4):
        for n in range(1, N_FLIGHTS + 1):
            m = _mean_deposit_mg(k, run, w, n)
            assert m[0] > m[1] > m[2] > m[3], (w, n, m)


def test_oracle_season_start_ordering_at_360_fig_seasonal(oracle):
    k, run = oracle
    stage1 = {s: _mean_deposit_mg(k, run, CALENDAR.index(s), 360)[0] for s in CALENDAR}
    # Fig. seasonal (Sec. 4.5): JJA > MAM > SON > DJF at N = 360, stage 1.
    assert stage1['JJA'] > stage1['MAM'] > stage1['SON'] > stage1['DJF'], stage1


def test_oracle_clean_pressure_ratios_stages_2_to_9_table_cleanbaseline():
    """Eq. (Tout) and pi_j written out stage by stage from the clean coefficients.

    Stage 1 is left out: T_t25 is solved from the table's pi_0,1 (circular).
    """
    st = default_engine().stacking
    cp, g, t = st.cp_j_kg_k, st.gamma_a, st.t25_k
    pis = []
    for j in range(9):
        u = st.blade_speed_m_s[j]
        psi = st.zeta0[j] * st.eta0[j]
        pis.append((1 + psi * u * u / (2 * cp * t)) ** (g / (g - 1)))
        t += st.zeta0[j] * u * u / (2 * cp)
    for j in range(1, 9):
        assert abs(pis[j] - ref.table_cleanbaseline_pi0[j]) <= 2e-4, (j + 1, pis[j])

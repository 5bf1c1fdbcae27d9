"""Synthetic flight streams follow Table flight_profile and the airports' taxi times."""

from __future__ import annotations

import numpy as np
import pytest

from hpcfoul_ros.core.chain.dose import dose_rate_kg_s, flight_dose, integrate_held
from hpcfoul_ros.core.chain.engine_flow import SurrogateMassFlow
from hpcfoul_ros.core.chain.environment import default_environments, season_from_stamp_ns
from hpcfoul_ros.core.chain.flight_profile import default_flight_profile
from hpcfoul_ros.core.chain.parameters import default_engine
from hpcfoul_ros.core.data.flight_synthesis import parse_start, synthesize_flights
from hpcfoul_ros.core.errors import HpcFoulError
from hpcfoul_ros.core.units import MG_PER_KG

PROFILE = default_flight_profile()
ENVS = default_environments()
NS = 10**9


def synth(airport='RAK', start='2026-07-01T05:00:00Z', flights=1, **kw):
    return synthesize_flights(PROFILE, ENVS, airport, parse_start(start), flights, **kw)


def flight_slice(streams, topic, k):
    f = streams.flights[k]
    s = streams.topics[topic]
    m = (s.stamp_ns >= f.departure_ns) & (s.stamp_ns <= f.end_ns)
    vals = s.value if isinstance(s.value, np.ndarray) else np.asarray(s.value)
    return s.stamp_ns[m], vals[m]


def test_parse_start():
    assert parse_start('1970-01-02') == 86400 * NS
    assert parse_start('2026-07-01T05:00:00Z') == parse_start('2026-07-01T05:00:00')
    assert parse_start('2026-07-01T07:00:00+02:00') == parse_start('2026-07-01T05:00:00Z')
    with pytest.raises(HpcFoulError, match='start'):
        parse_start('July 1st')


def test_one_flight_is_the_profile_sample():
    s = synth('RAK', flights=1)
    env = ENVS['RAK']
    ref = PROFILE.sample(env, 1.0)
    t, phase = flight_slice(s, 'flight_phase', 0)
    dep = s.flights[0].departure_ns
    np.testing.assert_array_equal(t - dep, np.rint(ref.time_s * NS).astype(np.int64))
    assert list(phase) == ref.phase
    _, alt = flight_slice(s, 'altitude', 0)
    np.testing.assert_array_equal(alt, ref.altitude_m)
    _, n1 = flight_slice(s, 'n1', 0)
    np.testing.assert_array_equal(n1[:-1], ref.n1_pct[:-1])
    assert n1[-1] == 0.0  # engine shut down when parked
    _, mach = flight_slice(s, 'mach', 0)
    np.testing.assert_array_equal(mach, ref.mach)
    # Duration = taxi times of the airport + Table flight_profile phases.
    assert (s.flights[0].end_ns - dep) / NS == pytest.approx(PROFILE.duration_s(env))
    # Phase time in taxi-out equals RAK's taxi-out time (config/environments.yaml).
    assert np.count_nonzero(np.asarray(ref.phase) == 'taxi_out') == env.taxi_out_s


def test_consistency_stream_dose_vs_flight_dose():
    # Same samples, same hold rule as hpcfoul dose (core.dose.flight_dose).
    engine = default_engine()
    flow = SurrogateMassFlow(engine.mass_flow)
    s = synth('PEK', start='2026-04-10', flights=1)
    t, phase = flight_slice(s, 'flight_phase', 0)
    _, alt = flight_slice(s, 'altitude', 0)
    _, n1 = flight_slice(s, 'n1', 0)
    _, mach = flight_slice(s, 'mach', 0)
    season = season_from_stamp_ns(int(t[0]))
    assert season == 'MAM'
    rate = dose_rate_kg_s(engine, flow, ENVS['PEK'], season, alt, mach, n1)
    got = sum(integrate_held((t - t[0]) / NS, rate, list(phase)).values()) * MG_PER_KG
    ref = flight_dose(engine, ENVS['PEK'], 'MAM', PROFILE).dose_mg
    assert got == pytest.approx(ref, rel=1e-12)


def test_departures_and_parked_heartbeat():
    s = synth(flights=3, flights_per_day=4, parked_period_s=10.0)
    deps = [f.departure_ns for f in s.flights]
    assert np.all(np.diff(deps) == 6 * 3600 * NS)
    t = s.topics['flight_phase'].stamp_ns
    gap = np.diff(t)
    assert gap.max() <= 10 * NS
    _, ph = flight_slice(s, 'flight_phase', 0)
    assert ph[-1] == 'parked'
    # Without heartbeat the turnaround is one silent interval.
    quiet = synth(flights=2)
    assert np.count_nonzero(np.diff(quiet.topics['n1'].stamp_ns) > 10 * NS) == 1
    with pytest.raises(HpcFoulError, match='flights_per_day'):
        synth(flights=2, flights_per_day=40)


def test_rate_16hz():
    s1 = synth(flights=1)
    s16 = synth(flights=1, rate_hz=16.0)
    t = s16.topics['altitude'].stamp_ns
    assert set(np.diff(t).tolist()) == {62_500_000}
    assert len(s16.topics['altitude']) == 16 * (len(s1.topics['altitude']) - 1) + 1
    with pytest.raises(HpcFoulError, match='rate_hz'):
        synth(rate_hz=20.0)


def test_route_switches_airport_at_top_of_descent():
    s = synth(airport=None, route=('RAK', 'LPA'), flights=2)
    f0, f1 = s.flights
    assert (f0.origin, f0.destination, f1.origin, f1.destination) == ('RAK', 'LPA', 'LPA', 'RAK')
    apt = s.topics['airport']
    assert list(apt.value) == ['RAK', 'LPA', 'LPA', 'RAK']
    t, ph = flight_slice(s, 'flight_phase', 0)
    first_descent = t[list(ph).index('descent')]
    assert apt.stamp_ns[1] == first_descent == f0.top_of_descent_ns
    # Taxi-out from RAK, taxi-in at LPA (config/environments.yaml taxi times).
    assert np.count_nonzero(ph == 'taxi_out') == ENVS['RAK'].taxi_out_s
    assert np.count_nonzero(ph == 'taxi_in') == ENVS['LPA'].taxi_in_s
    with pytest.raises(HpcFoulError, match='airport'):
        synth(airport=None, route=('RAK', 'XXX'))


def test_noise_and_dropout_seeded():
    a = synth(flights=2, noise=1.0, dropout=0.05, noise_seed=11)
    b = synth(flights=2, noise=1.0, dropout=0.05, noise_seed=11)
    c = synth(flights=2, noise=1.0, dropout=0.05, noise_seed=12)
    clean = synth(flights=2)
    for topic in ('altitude', 'n1', 'mach'):
        np.testing.assert_array_equal(a.topics[topic].value, b.topics[topic].value)
        assert np.all(a.topics[topic].value >= 0.0)
    assert not np.array_equal(a.topics['n1'].stamp_ns, c.topics['n1'].stamp_ns)
    kept = len(a.topics['n1']) / len(clean.topics['n1'])
    assert 0.93 < kept < 0.97
    # Noise level 1: N1 residual std close to the documented 0.5 %.
    t_clean = clean.topics['n1'].stamp_ns
    idx = np.searchsorted(t_clean, a.topics['n1'].stamp_ns)
    resid = a.topics['n1'].value - clean.topics['n1'].value[idx]
    live = clean.topics['n1'].value[idx] > 0
    assert np.std(resid[live]) == pytest.approx(0.5, rel=0.1)
    # Engine-off parked samples stay noise-free.
    assert np.all(resid[~live] == 0.0)


def test_messages_in_stamp_order():
    s = synth(flights=2, route=None)
    msgs = list(s.messages())
    assert len(msgs) == s.message_count
    stamps = [t for _, t, _ in msgs]
    assert stamps == sorted(stamps)
    assert msgs[0][0] == 'airport' and msgs[1] == ('flight_phase', s.flights[0].departure_ns,
                                                   'taxi_out')


@pytest.mark.parametrize('kw, field', [({'flights': 0}, 'flights'), ({'noise': -1}, 'noise'),
                                       ({'dropout': 0.95}, 'dropout'),
                                       ({'parked_period_s': -1}, 'parked_period_s')])
def test_bad_arguments(kw, field):
    with pytest.raises(HpcFoulError, match=field):
        synth(**kw)

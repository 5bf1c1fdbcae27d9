"""Streaming Layer 1 and the touchdown rule (core.streaming; docs/design.md s.5)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from hpcfoul_ros.core import HpcFoulError, HpcFoulingModel
from hpcfoul_ros.core.chain.dose import dose_rate_kg_s, flight_dose, integrate_held
from hpcfoul_ros.core.chain.engine_flow import DeckMassFlow, SurrogateMassFlow
from hpcfoul_ros.core.chain.environment import SEASONS, default_environments
from hpcfoul_ros.core.chain.flight_profile import PHASES, default_flight_profile
from hpcfoul_ros.core.chain.parameters import default_engine
from hpcfoul_ros.core.drivers.threshold import cycles_to_threshold
from hpcfoul_ros.core.streaming.tracker import (
    EngineTracker,
    TrackerConfig,
    validate_node_settings,
    validate_tracker_config,
)
from hpcfoul_ros.core.units import MG_PER_KG
from test.core.test_dose import surrogate_deck

ENGINE = default_engine()
ENVS = default_environments()
PROFILE = default_flight_profile()
FLOW = SurrogateMassFlow(ENGINE.mass_flow)
T0 = 1_784_095_200 * 10**9  # 2026-07-15T06:00:00Z, JJA


def tracker(**cfg) -> EngineTracker:
    return EngineTracker(ENGINE, ENVS, PROFILE, FLOW, TrackerConfig(**cfg))


def profile_stream(airport='RAK', start_ns=T0, period_s=1.0, mach=True):
    """(topic, stamp_ns, value) of the shipped profile, all topics at every instant."""
    s = PROFILE.sample(ENVS[airport], period_s)
    out = []
    for i in range(s.time_s.size):
        ns = start_ns + int(round(float(s.time_s[i]) * 1e9))
        out.append(('flight_phase', ns, s.phase[i]))
        out.append(('altitude', ns, float(s.altitude_m[i])))
        if mach:
            out.append(('mach', ns, float(s.mach[i])))
        out.append(('n1', ns, float(s.n1_pct[i])))
    return s, out


def feed(tr, stream):
    return [r for r in (tr.submit(*x) for x in stream) if r is not None]


@pytest.mark.parametrize('airport', ['RAK', 'PEK', 'LPA', 'BCN'])
@pytest.mark.parametrize('season', SEASONS)
def test_consistency_profile_through_submit_vs_flight_dose(airport, season):
    # docs/design.md s.5: one integration rule for the node and core.dose.flight_dose.
    fd = flight_dose(ENGINE, ENVS[airport], season, PROFILE, flow=FLOW)
    tr = tracker(airport=airport, season=season)
    _, stream = profile_stream(airport)
    results = feed(tr, stream)
    assert len(results) == 1 and tr.model.state.cycles == 1
    # the cycle gets everything before touchdown; taxi-in waits for the next cycle
    before = sum(v for k, v in fd.phases_mg.items() if k != 'taxi_in')
    assert_allclose(results[0].dose_mg, before, rtol=1e-12)
    assert_allclose(tr.phase_dose_mg['taxi_in'], fd.phases_mg['taxi_in'], rtol=1e-12)
    assert_allclose(tr.last_flight_dose_mg + tr.flight_dose_mg, fd.dose_mg, rtol=1e-12)
    # the deposition state equals core's chain for the same cycle dose
    ref = HpcFoulingModel(ENGINE)
    want = ref.advance(before / MG_PER_KG)
    assert_allclose(tr.result().stator_mg, want.stator_mg, rtol=1e-12)
    assert_allclose(tr.result().rotor_mg, want.rotor_mg, rtol=1e-12)
    assert tr.flights == [{'cycle': 1, 'dose_mg': results[0].dose_mg,
                           'touchdown_ns': tr.flights[0]['touchdown_ns'],
                           'eta_hpc': results[0].eta_hpc, 'delta_eta': results[0].delta_eta,
                           'airport': airport, 'season': season}]


def test_steady_state_cycle_dose_is_the_return_flight_dose():
    # After the first cycle each cycle holds one taxi-in + one flight up to touchdown, i.e.
    # the whole return flight of core.dose.flight_dose (no dose dropped, docs/design.md s.5).
    fd = flight_dose(ENGINE, ENVS['RAK'], 'JJA', PROFILE, flow=FLOW)
    tr = tracker(season='JJA')
    dur = int(PROFILE.duration_s(ENVS['RAK']))  # next flight starts at the parked sample
    for k in range(3):
        _, stream = profile_stream(start_ns=T0 + k * dur * 10**9)
        feed(tr, stream)
    doses = [f['dose_mg'] for f in tr.flights]
    assert len(doses) == 3
    assert_allclose(doses[1:], [fd.dose_mg] * 2, rtol=1e-12)


def test_auto_season_from_stamp_date():
    # docs/design.md s.3: season from the UTC date of the data.
    dec = 1_796_256_000 * 10**9  # 2026-12-03T00:00Z, DJF
    for start, season in ((T0, 'JJA'), (dec, 'DJF')):
        tr = tracker()
        _, stream = profile_stream(start_ns=start)
        feed(tr, stream)
        fd = flight_dose(ENGINE, ENVS['RAK'], season, PROFILE, flow=FLOW)
        assert tr.season == season and tr.flights[0]['season'] == season
        assert_allclose(tr.last_flight_dose_mg + tr.flight_dose_mg, fd.dose_mg, rtol=1e-12)


def test_default_mach_used_without_mach_topic():
    s, stream = profile_stream(mach=False)
    tr = tracker(season='JJA')
    feed(tr, stream)
    mach = [PROFILE.default_mach(p, a) for p, a in zip(s.phase, s.altitude_m)]
    rate = dose_rate_kg_s(ENGINE, FLOW, ENVS['RAK'], 'JJA', s.altitude_m, mach, s.n1_pct)
    want = integrate_held(s.time_s, rate, s.phase)
    assert_allclose(tr.last_flight_dose_mg + tr.flight_dose_mg,
                    sum(want.values()) * MG_PER_KG, rtol=1e-12)


class ScaledSurrogate(SurrogateMassFlow):
    """A subclass: it must take the same (one) Layer 1 path as the surrogate."""

    def total_flow_kg_s(self, altitude_m, mach, n1_pct):
        return 1.25 * super().total_flow_kg_s(altitude_m, mach, n1_pct)


@pytest.mark.parametrize('flow_kind', ['surrogate', 'subclass', 'deck'])
def test_any_mass_flow_model_takes_the_vectorised_path(flow_kind, tmp_path):
    # Issue 10 item 2 / docs/design.md s.7: one Layer 1 for every mass-flow model. The tracker's
    # dose of the shipped profile equals the vectorised Eq. (dose) integrated by
    # core.dose.integrate_held with the same model (no scalar copy for the surrogate).
    if flow_kind == 'surrogate':
        flow = FLOW
    elif flow_kind == 'subclass':
        flow = ScaledSurrogate(ENGINE.mass_flow)
    else:
        flow = DeckMassFlow(surrogate_deck(tmp_path / 'deck.csv', np.linspace(0, 12000, 7),
                                           np.linspace(0, 0.9, 4), np.linspace(0, 110, 6), 0.9))
    s, stream = profile_stream()
    tr = EngineTracker(ENGINE, ENVS, PROFILE, flow, TrackerConfig(season='JJA'))
    feed(tr, stream)
    rate = dose_rate_kg_s(ENGINE, flow, ENVS['RAK'], 'JJA', s.altitude_m, s.mach, s.n1_pct)
    want = integrate_held(s.time_s, rate, s.phase)
    assert_allclose(tr.last_flight_dose_mg + tr.flight_dose_mg,
                    sum(want.values()) * MG_PER_KG, rtol=1e-12)
    assert_allclose(tr.phase_dose_mg['taxi_in'], want['taxi_in'] * MG_PER_KG, rtol=1e-12)
    if flow_kind == 'subclass':
        base = flight_dose(ENGINE, ENVS['RAK'], 'JJA', PROFILE, flow=FLOW).dose_mg
        assert_allclose(tr.last_flight_dose_mg + tr.flight_dose_mg, 1.25 * base, rtol=1e-12)


@settings(max_examples=60, deadline=None)
@given(cuts=st.lists(st.integers(0, 4000), max_size=12), reads=st.booleans())
def test_flush_points_never_change_a_bit(cuts, reads):
    # The buffer is flushed at touchdown, checkpoint, reads and when full (docs/design.md s.7);
    # increments are added in stream order, so results are identical wherever it is cut.
    _, stream = profile_stream()
    stream = stream + profile_stream(start_ns=T0 + int(PROFILE.duration_s(ENVS['RAK'])) * 10**9
                                     )[1]
    whole = tracker(season='JJA')
    feed(whole, stream)
    cut = tracker(season='JJA')
    marks = set(cuts)
    for i, x in enumerate(stream):
        cut.submit(*x)
        if i in marks:
            if reads:
                cut.phase_dose_mg  # noqa: B018 - a read flushes
            else:
                cut.to_dict()
    assert cut.to_dict() == whole.to_dict()


def test_gap_is_counted_and_not_integrated():
    tr = tracker(season='JJA', max_sample_gap_s=10.0)
    for topic, v in (('flight_phase', 'taxi_out'), ('altitude', 0.0), ('n1', 30.0)):
        tr.submit(topic, T0, v)
    tr.submit('n1', T0 + 5 * 10**9, 30.0)
    one = tr.flight_dose_mg
    rate = float(dose_rate_kg_s(ENGINE, FLOW, ENVS['RAK'], 'JJA', 0.0, 0.0, 30.0))
    assert_allclose(one, rate * 5.0 * MG_PER_KG, rtol=1e-14)
    tr.submit('n1', T0 + 16 * 10**9, 30.0)  # 11 s > 10 s: skipped
    assert tr.gaps == 1 and tr.flight_dose_mg == one
    tr.submit('n1', T0 + 26 * 10**9, 30.0)  # exactly 10 s: integrated
    assert tr.gaps == 1
    assert_allclose(tr.flight_dose_mg, one * 3.0, rtol=1e-14)


def _stint(tr, t_s, phase):
    return tr.submit('flight_phase', T0 + int(t_s * 1e9), phase)


def test_bounced_landing_is_one_cycle():
    # docs/design.md s.5: touchdown = first ground phase after an airborne stint >= min_airborne_s.
    tr = tracker(season='JJA', min_airborne_s=60.0)
    tr.submit('altitude', T0, 0.0)
    tr.submit('n1', T0, 30.0)
    assert _stint(tr, 0, 'taxi_out') is None
    assert _stint(tr, 100, 'takeoff') is None
    assert _stint(tr, 150, 'climb') is None
    assert _stint(tr, 900, 'landing') is None
    first = _stint(tr, 960, 'taxi_in')  # touchdown
    assert first is not None and first.cycle == 1
    assert _stint(tr, 962, 'landing') is None  # bounce: airborne again after 2 s on ground
    assert _stint(tr, 970, 'taxi_in') is None  # 8 s airborne < 60 s: same flight
    assert _stint(tr, 1000, 'parked') is None
    assert tr.model.state.cycles == 1 and len(tr.flights) == 1
    # a real next flight still counts
    _stint(tr, 2000, 'takeoff')
    assert _stint(tr, 2100, 'taxi_in').cycle == 2


def test_short_hop_below_min_airborne_is_no_cycle():
    tr = tracker(season='JJA', min_airborne_s=60.0)
    _stint(tr, 0, 'taxi_out')
    _stint(tr, 10, 'takeoff')
    assert _stint(tr, 69, 'taxi_in') is None
    assert tr.model.state.cycles == 0


@pytest.mark.parametrize('topic,value,why', [
    ('altitude', math.nan, 'altitude'),
    ('altitude', math.inf, 'altitude'),
    ('altitude', -501.0, '[-500, 15000]'),
    ('altitude', 15000.5, '[-500, 15000]'),
    ('n1', -0.1, 'n1'),
    ('n1', -math.inf, 'n1'),
    ('mach', math.nan, 'mach'),
    ('flight_phase', 'cruising', 'not one of'),
    ('flight_phase', 3.0, 'expected a string'),
    ('altitude', 'high', 'altitude'),
    ('altitude', True, 'altitude'),
    ('n1', None, 'n1'),
    ('airport', 'XXX', 'not one of'),
    ('speed', 1.0, 'unknown topic'),
])
def test_bad_samples_rejected_state_untouched(topic, value, why):
    tr = tracker(season='JJA')
    for t, v in (('flight_phase', 'climb'), ('altitude', 1000.0), ('n1', 90.0)):
        tr.submit(t, T0, v)
    tr.submit('n1', T0 + 10**9, 90.0)
    before = json.dumps(tr.to_dict(), sort_keys=True)
    assert tr.submit(topic, T0 + 2 * 10**9, value) is None
    assert tr.rejected_samples == 1 and why in tr.last_rejection
    after = tr.to_dict()
    assert after.pop('rejected_samples') == 1
    assert after.pop('last_rejection') == tr.last_rejection
    ref = json.loads(before)
    ref.pop('rejected_samples'), ref.pop('last_rejection')
    assert json.loads(json.dumps(after, sort_keys=True)) == ref


def test_time_going_backwards_rejected():
    tr = tracker(season='JJA')
    tr.submit('flight_phase', T0 + 10**9, 'climb')
    assert tr.submit('altitude', T0, 100.0) is None
    assert tr.rejected_samples == 1 and 'backwards' in tr.last_rejection
    assert tr.altitude_m is None
    for bad in (-1, 1.5, 'now', None):
        tr.submit('altitude', bad, 100.0)
    assert tr.rejected_samples == 5
    tr.submit('altitude', np.int64(T0 + 2 * 10**9), 100.0)  # numpy ints are fine
    assert tr.altitude_m == 100.0


def test_restart_mid_flight_resumes_exactly():
    # docs/design.md s.5: the state survives restarts; a resumed tracker continues bit for bit.
    _, stream = profile_stream()
    whole = tracker(season='JJA')
    feed(whole, stream)
    first = tracker(season='JJA')
    cut = len(stream) // 2 + 1  # mid-sample-group, in flight
    feed(first, stream[:cut])
    blob = json.loads(json.dumps(first.to_dict()))
    resumed = EngineTracker.from_dict(blob, ENGINE, ENVS, PROFILE, FLOW,
                                      TrackerConfig(season='JJA'))
    assert resumed.flight_dose_mg == first.flight_dose_mg and resumed.phase == first.phase
    feed(resumed, stream[cut:])
    assert resumed.to_dict() == whole.to_dict()


@pytest.mark.parametrize('mutate,field', [
    (lambda d: d.update(version=99), 'version'),
    (lambda d: d['held'].update(flight_phase='warp'), 'flight_phase'),
    (lambda d: d['held'].update(altitude=float('nan')), 'altitude'),
    (lambda d: d.update(flight_dose_mg=-1.0), 'flight_dose_mg'),
    (lambda d: d.pop('flights'), 'flights'),
    (lambda d: d['engine_state'].update(cycles=-2), 'cycles'),
    (lambda d: d.update(rejected_samples='x'), 'rejected_samples'),
])
def test_bad_tracker_state_rejected(mutate, field):
    tr = tracker(season='JJA')
    feed(tr, profile_stream()[1][:50])
    d = json.loads(json.dumps(tr.to_dict()))
    mutate(d)
    with pytest.raises(HpcFoulError, match=field):
        EngineTracker(ENGINE, ENVS, PROFILE, FLOW, TrackerConfig(season='JJA'), state=d)


def test_wash_then_next_touchdown_continues_from_washed_state():
    tr = tracker(season='JJA', wash_recovery_fraction=0.4)
    dur = int(PROFILE.duration_s(ENVS['RAK']))  # next flight starts at the parked sample
    feed(tr, profile_stream()[1])
    d1 = tr.flights[0]['dose_mg']
    before = tr.result()
    tr.wash(T0 + dur * 10**9)
    assert_allclose(tr.result().stator_mg, np.array(before.stator_mg) * 0.6, rtol=1e-14)
    assert tr.model.state.washes[0]['cycle'] == 1
    feed(tr, profile_stream(start_ns=T0 + dur * 10**9)[1])
    ref = HpcFoulingModel(ENGINE)
    ref.advance(d1 / MG_PER_KG)
    ref.wash(0.4)
    want = ref.advance(tr.flights[1]['dose_mg'] / MG_PER_KG)
    assert_allclose(tr.result().stator_mg, want.stator_mg, rtol=1e-12)
    assert_allclose(tr.result().rotor_mg, want.rotor_mg, rtol=1e-12)


def test_consistency_cycles_to_threshold_vs_scenarios_and_decreases():
    tr = tracker(season='JJA')
    ret = flight_dose(ENGINE, ENVS['RAK'], 'JJA', PROFILE, flow=FLOW).dose_mg
    assert tr.return_flight_dose_mg() == ret
    values = []
    dur = int(PROFILE.duration_s(ENVS['RAK']))  # next flight starts at the parked sample
    for k in range(4):
        want = cycles_to_threshold(tr.model.chain, tr.model.state, ret / MG_PER_KG, 0.0025)
        assert tr.cycles_to_threshold() == want
        values.append(want)
        feed(tr, profile_stream(start_ns=T0 + k * dur * 10**9)[1])
    assert all(a > b for a, b in zip(values, values[1:]))
    assert math.isnan(tracker().cycles_to_threshold())  # auto season, no data yet


def test_config_validation_names_field_and_range():
    for cfg, msg in ((TrackerConfig(airport='XYZ'), 'airport'),
                     (TrackerConfig(season='summer'), 'season'),
                     (TrackerConfig(max_sample_gap_s=0.0), r'max_sample_gap_s.*\(0, 86400\]'),
                     (TrackerConfig(min_airborne_s=-1.0), r'min_airborne_s.*\[0, 86400\]'),
                     (TrackerConfig(wash_recovery_fraction=1.5),
                      r'wash_recovery_fraction.*\[0, 1\]'),
                     (TrackerConfig(wash_threshold_delta_eta=0.0),
                      r'wash_threshold_delta_eta.*\(0, 1\]')):
        with pytest.raises(HpcFoulError, match=msg):
            validate_tracker_config(cfg, ENVS.codes())
    with pytest.raises(HpcFoulError, match=r'diagnostics_period_s.*\(0, 3600\]'):
        validate_node_settings({'diagnostics_period_s': 0.0})
    with pytest.raises(HpcFoulError, match=r'input_qos_depth.*\[1, 10000\]'):
        validate_node_settings({'input_qos_depth': 0})
    with pytest.raises(HpcFoulError, match='engine_id'):
        validate_node_settings({'engine_id': ' '})


# The per-sample cost of EngineTracker.submit (issue 3 brief: a few microseconds per
# sample) is a speed claim, so it is shown by bench/bench_replay.py (samples/s of the
# replay path against rosbags' raw iteration, measured in the same run), not by a timed
# test: a wall-clock bound here failed or passed with the machine's load (issue 15).


GOOD = {
    'flight_phase': st.sampled_from(PHASES),
    'altitude': st.floats(-500.0, 15000.0),
    'n1': st.floats(0.0, 150.0),
    'mach': st.floats(0.0, 1.5),
}
BAD = {
    'flight_phase': st.sampled_from(['', 'cruising', 'TAXI_IN']),
    'altitude': st.sampled_from([math.nan, math.inf, -600.0, 15001.0]),
    'n1': st.sampled_from([-1.0, math.nan, -math.inf, 151.0]),
    'mach': st.sampled_from([math.nan, -0.1, 2.0]),
}


@st.composite
def sample_streams(draw):
    out = []
    t = T0
    last_ok = None  # stamp of the last accepted sample
    for _ in range(draw(st.integers(1, 60))):
        topic = draw(st.sampled_from(sorted(GOOD)))
        kind = draw(st.sampled_from(['good'] * 6 + ['bad', 'back']))
        if kind == 'back' and last_ok is not None:
            out.append((topic, last_ok - draw(st.integers(1, 10**9)), draw(GOOD[topic]), False))
            continue
        t += draw(st.integers(0, 15)) * 10**9 // 2
        if kind == 'bad':
            out.append((topic, t, draw(BAD[topic]), False))
        else:
            out.append((topic, t, draw(GOOD[topic]), True))
            last_ok = t
    return out


@settings(max_examples=150, deadline=None)
@given(stream=sample_streams())
def test_no_dose_dropped_and_bad_samples_counted(stream):
    # Invariants of docs/design.md s.5 on arbitrary streams: every accepted interval's dose
    # lands in
    # exactly one cycle or the flight in progress; rejected samples change nothing.
    tr = tracker(season='JJA', max_sample_gap_s=5.0, min_airborne_s=3.0)
    for topic, ns, value, _ok in stream:
        tr.submit(topic, ns, value)
    # independent reference: zero-order hold with the vectorised Eq. (dose)
    held: dict[str, object] = {}
    last = None
    total = 0.0
    for topic, ns, value, ok in stream:
        if not ok:
            continue
        if last is not None and 0 < ns - last <= 5 * 10**9 and {'flight_phase', 'altitude',
                                                                 'n1'} <= set(held):
            mach = held.get('mach', PROFILE.default_mach(held['flight_phase'], held['altitude']))
            rate = float(dose_rate_kg_s(ENGINE, FLOW, ENVS['RAK'], 'JJA', held['altitude'], mach,
                                        held['n1']))
            total += rate * (ns - last) * 1e-9 * MG_PER_KG
        last = ns
        held[topic] = value
    assert tr.rejected_samples == sum(1 for *_, ok in stream if not ok)
    assert tr.samples == sum(1 for *_, ok in stream if ok)
    got = sum(f['dose_mg'] for f in tr.flights) + tr.flight_dose_mg
    assert got == pytest.approx(total, rel=1e-12, abs=1e-12)
    assert sum(tr.phase_dose_mg.values()) == pytest.approx(tr.flight_dose_mg, rel=1e-12,
                                                           abs=1e-12)
    assert tr.model.state.cycles == len(tr.flights)
    assert_allclose(tr.model.state.inlet_dose_kg * MG_PER_KG,
                    sum(f['dose_mg'] for f in tr.flights), rtol=1e-12, atol=1e-12)

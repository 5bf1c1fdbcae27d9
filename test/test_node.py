"""fouling_node on a real rclpy graph (issue 3 "Must show"; docs/design.md s.5).

Each test starts the node as a subprocess on loopback with its own ROS_DOMAIN_ID
(issue 3 range 11-19) and drives it from an in-process probe. Inputs are paced in
lockstep with the node's diagnostics (``diagnostics_period_s`` 5 ms), so every
sample is stamped with the ``/clock`` tick it belongs to and the node's numbers
can be compared with core's on exactly the same samples.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hpcfoul_ros.core.chain.dose import dose_rate_kg_s, integrate_held
from hpcfoul_ros.core.chain.engine_flow import SurrogateMassFlow
from hpcfoul_ros.core.chain.environment import default_environments
from hpcfoul_ros.core.chain.flight_profile import default_flight_profile
from hpcfoul_ros.core.chain.parameters import default_engine
from hpcfoul_ros.core.drivers.model import HpcFoulingModel
from hpcfoul_ros.core.drivers.threshold import cycles_to_threshold
from hpcfoul_ros.core.streaming.tracker import EngineTracker, TrackerConfig
from hpcfoul_ros.core.units import MG_PER_KG
from hpcfoul_ros.ros.flight_publisher import (
    DEFAULT_START_NS,
    FlightSample,
    flight_samples,
    publish_samples,
)

sys.path.insert(0, str(Path(__file__).parent))
from node_harness import NodeProcess, Probe, read_state, ros_domain, ros_env, run_node  # noqa: E402,E501
from timing import deadline  # noqa: E402

ENGINE = default_engine()
ENVS = default_environments()
PROFILE = default_flight_profile()
FLOW = SurrogateMassFlow(ENGINE.mass_flow)
EFF = 'fouling_node: HPC efficiency'
DOSE = 'fouling_node: flight dose'
REPO = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.timeout(deadline(75))


def stage(j: int, namespace: str = '') -> str:
    return f'{prefix(namespace)}: stage {j} deposition'


def prefix(namespace: str = '') -> str:
    """Status name prefix of a node in ``namespace`` (docs/design.md s.5: no leading slash)."""
    ns = namespace.strip('/')
    return f'{ns}/fouling_node' if ns else 'fouling_node'


def names(namespace: str = '') -> tuple[str, str]:
    """(HPC efficiency, flight dose) status names of a node in ``namespace``."""
    return f'{prefix(namespace)}: HPC efficiency', f'{prefix(namespace)}: flight dose'


def base_params(tmp_path: Path, engine_id: str = 'eng_a', **extra) -> dict:
    p = {'use_sim_time': True, 'engine_id': engine_id, 'season': 'JJA',
         'state_file': str(tmp_path / f'{engine_id}.json'), 'diagnostics_period_s': 0.005,
         'stale_warn_s': 0.0}
    p.update(extra)
    return p


def short_flight(start_ns: int, cruise_s: int = 0, bounce: bool = False) -> list[FlightSample]:
    """A few-minute flight at 1 Hz: ramps between knots, float32-rounded like the topics."""
    legs = [('taxi_out', 20, (0.0, 0.0), (30.0, 30.0), (0.0, 0.0)),
            ('takeoff', 40, (0.0, 1500.0), (92.0, 92.0), (0.0, 0.44)),
            ('climb', 60, (1500.0, 2500.0), (92.0, 95.0), (0.44, 0.6)),
            ('cruise', cruise_s, (2500.0, 2500.0), (88.0, 88.0), (0.6, 0.6)),
            ('descent', 40, (2500.0, 600.0), (60.0, 50.0), (0.6, 0.3)),
            ('landing', 30, (600.0, 0.0), (40.0, 25.0), (0.3, 0.2))]
    if bounce:
        legs += [('taxi_in', 2, (0.0, 0.0), (25.0, 25.0), (0.2, 0.2)),
                 ('landing', 6, (5.0, 0.0), (30.0, 25.0), (0.2, 0.18))]
    legs += [('taxi_in', 20, (0.0, 0.0), (30.0, 30.0), (0.0, 0.0)),
             ('parked', 1, (0.0, 0.0), (0.0, 0.0), (0.0, 0.0))]
    out = []
    t = 0
    f32 = np.float32
    for name, n, alt, n1, mach in legs:
        for k in range(n):
            w = k / max(n - 1, 1)
            out.append(FlightSample(start_ns + t * 10**9, name,
                                    float(alt[0] + w * (alt[1] - alt[0])),
                                    float(f32(mach[0] + w * (mach[1] - mach[0]))),
                                    float(f32(n1[0] + w * (n1[1] - n1[0])))))
            t += 1
    return out


def core_tracker(samples, state=None, **cfg) -> EngineTracker:
    """Core's streaming tracker fed the same samples in the node's per-step order."""
    cfg.setdefault('season', 'JJA')
    tr = EngineTracker(ENGINE, ENVS, PROFILE, FLOW, TrackerConfig(**cfg), state=state)
    for s in samples:
        for topic, v in (('flight_phase', s.phase), ('altitude', s.altitude_m),
                         ('mach', s.mach), ('n1', s.n1_pct)):
            tr.submit(topic, s.stamp_ns, v)
    return tr


def num(probe: Probe, hw: str, name: str, key: str) -> float:
    return float(probe.value(hw, name, key))


@pytest.fixture
def graph(request):
    """(probe, started nodes list) on the test's domain; everything stopped afterwards."""
    domain = request.param  # ROS_DOMAIN_ID, issue 3 range 11-19
    probe = Probe(domain)
    nodes: list[NodeProcess] = []
    yield probe, nodes, domain
    for n in nodes:
        n.kill() if n.alive() else None
    probe.close()


INPUT_TOPICS = ['/flight_phase', '/altitude', '/mach', '/n1', '/clock']


def restart(probe, nodes, tmp_path, domain, params, pubs, hw='eng_a'):
    """SIGKILL the last node and start it again on the same state file; return once
    every input publisher of ``pubs`` matched the new node."""
    before = probe.matched(pubs)
    nodes[-1].kill()
    state = read_state(params['state_file'])['tracker']
    start(probe, nodes, tmp_path, domain, params, hw=hw)
    probe.wait_matched(pubs, before)
    return state


def start(probe, nodes, tmp_path, domain, params, namespace='', hw='eng_a'):
    with probe._lock:  # forget what an earlier node with this hardware_id said
        for key in [k for k in probe.diagnostics if k[0] == hw]:
            del probe.diagnostics[key]
        probe.stamps.pop(hw, None)
    node = NodeProcess(tmp_path, domain, params, namespace=namespace, tag=hw)
    nodes.append(node)
    try:
        dose = names(namespace)[1]
        probe.wait_diag(lambda: probe.status(hw, dose), 40, f'{hw} diagnostics')
    except AssertionError:
        raise AssertionError(f'node did not come up:\n{node.log()}') from None
    return node


def drive(probe, samples, hw='eng_a', namespace='', rate=100.0, base=0, qos=None,
          publishers=None):
    drv = probe.publisher_node(namespace)
    pubs = publishers or probe.input_publishers(drv, qos)
    probe.wait_subscribed(pubs)
    with probe._lock:
        probe.stamps.pop(hw, None)
    publish_samples(drv, samples, rate, publishers=pubs, sync=probe.lockstep(hw, base=base))
    want = base + 4 * len(samples)
    probe.wait_diag(lambda: probe.samples(hw) == want, 20, f'{want} samples')
    return pubs


# --------------------------------------------------------------------------- tests
@pytest.mark.parametrize('graph', [11], indirect=True, ids=['domain11'])
def test_consistency_node_vs_core_full_rak_jja_return_flight(graph, tmp_path):
    probe, nodes, domain = graph
    start(probe, nodes, tmp_path, domain, base_params(tmp_path))
    ctt0 = num(probe, 'eng_a', EFF, 'cycles_to_threshold')
    samples = flight_samples('RAK', DEFAULT_START_NS)  # Table flight_profile at 1 Hz, JJA date
    drive(probe, samples)
    # core on the same samples: Eq. (dose) vectorised + the zero-order-hold rule
    t = (np.array([s.stamp_ns for s in samples]) - samples[0].stamp_ns) * 1e-9
    rate = dose_rate_kg_s(ENGINE, FLOW, ENVS['RAK'], 'JJA', [s.altitude_m for s in samples],
                          [s.mach for s in samples], [s.n1_pct for s in samples])
    phases = {k: v * MG_PER_KG for k, v in integrate_held(t, rate, [s.phase for s in samples])
              .items()}
    cycle_dose = sum(v for k, v in phases.items() if k != 'taxi_in')  # touchdown at taxi_in
    assert probe.value('eng_a', EFF, 'cycles') == '1'
    assert_allclose(num(probe, 'eng_a', DOSE, 'last_flight_dose_mg'), cycle_dose, rtol=1e-9)
    assert_allclose(num(probe, 'eng_a', DOSE, 'flight_dose_mg'), phases['taxi_in'], rtol=1e-9)
    assert_allclose(num(probe, 'eng_a', DOSE, 'dose_taxi_in_mg'), phases['taxi_in'], rtol=1e-9)
    assert probe.value('eng_a', DOSE, 'rejected_samples') == '0'
    assert probe.value('eng_a', DOSE, 'season') == 'JJA'
    assert probe.value('eng_a', DOSE, 'airport') == 'RAK'
    ref = HpcFoulingModel(ENGINE)
    res = ref.advance(cycle_dose / MG_PER_KG)
    for j in range(1, 5):
        got = {k: num(probe, 'eng_a', stage(j), k)
               for k in ('stator_mg_per_blade', 'rotor_mg_per_blade', 'f', 'd')}
        assert_allclose(got['stator_mg_per_blade'], res.stator_mg[j - 1], rtol=1e-12)
        assert_allclose(got['rotor_mg_per_blade'], res.rotor_mg[j - 1], rtol=1e-12)
        assert_allclose(got['f'], res.f[j - 1], rtol=1e-12)
        assert_allclose(got['d'], res.d[j - 1], rtol=1e-12)
        assert probe.status('eng_a', stage(j))['level'] == 0
    assert_allclose(num(probe, 'eng_a', EFF, 'eta_hpc'), res.eta_hpc, rtol=1e-12)
    ctt1 = num(probe, 'eng_a', EFF, 'cycles_to_threshold')
    ret = sum(phases.values())
    assert ctt1 == cycles_to_threshold(ref.chain, ref.state, ret / MG_PER_KG, 0.0025)
    assert ctt1 < ctt0
    # latched numeric topics (late joiner)
    from std_msgs.msg import Float64, Float64MultiArray

    eta = probe.latched('/fouling_node/hpc_efficiency', Float64)
    assert_allclose(eta.data, res.eta_hpc, rtol=1e-12)
    dep = probe.latched('/fouling_node/stage_deposition', Float64MultiArray)
    assert [d.label for d in dep.layout.dim] == ['stage', 'stator_rotor_mg_per_blade']
    assert_allclose(dep.data[0::2], res.stator_mg, rtol=1e-12)
    assert_allclose(dep.data[1::2], res.rotor_mg, rtol=1e-12)
    # the touchdown was checkpointed
    st = read_state(tmp_path / 'eng_a.json')
    assert st['engine_id'] == 'eng_a' and st['tracker']['engine_state']['cycles'] == 1
    assert st['tracker']['flights'][0]['touchdown_ns'] == next(
        s.stamp_ns for s in samples if s.phase == 'taxi_in')


@pytest.mark.parametrize('graph', [12], indirect=True, ids=['domain12'])
def test_sigkill_mid_flight_and_after_touchdown(graph, tmp_path):
    probe, nodes, domain = graph
    params = base_params(tmp_path, checkpoint_period_s=5.0)
    state_file = tmp_path / 'eng_a.json'
    flight = short_flight(DEFAULT_START_NS, cruise_s=30)
    cut = 100  # in flight (climb)
    start(probe, nodes, tmp_path, domain, params)
    pubs = drive(probe, flight[:cut])
    assert flight[cut - 1].phase not in ('taxi_out', 'taxi_in', 'parked')
    ckpt = restart(probe, nodes, tmp_path, domain, params, pubs)  # SIGKILL mid-flight
    assert ckpt['engine_state']['cycles'] == 0 and ckpt['flight_dose_mg'] > 0.0
    # every checkpoint_period_s (5 s of node clock) in flight: at most 5 s behind the kill
    assert flight[cut - 1].stamp_ns - ckpt['last_stamp_ns'] < 5 * 10**9
    assert num(probe, 'eng_a', DOSE, 'flight_dose_mg') == ckpt['flight_dose_mg']
    assert probe.value('eng_a', EFF, 'cycles') == '0'
    drive(probe, flight[cut:], base=ckpt['samples'], publishers=pubs)
    want = core_tracker(flight[cut:], state=ckpt)
    assert probe.value('eng_a', EFF, 'cycles') == '1'
    assert_allclose(num(probe, 'eng_a', DOSE, 'last_flight_dose_mg'), want.last_flight_dose_mg,
                    rtol=1e-9)
    assert_allclose(num(probe, 'eng_a', stage(1), 'stator_mg_per_blade'),
                    want.result().stator_mg[0], rtol=1e-12)
    # SIGKILL after touchdown (touchdown checkpoint on disk): no cycle lost or doubled
    after = restart(probe, nodes, tmp_path, domain, params, pubs)
    assert after['engine_state']['cycles'] == 1
    assert probe.value('eng_a', EFF, 'cycles') == '1'
    second = short_flight(flight[-1].stamp_ns + 10**9)
    drive(probe, second, base=after['samples'], publishers=pubs)
    want2 = core_tracker(second, state=after)
    assert probe.value('eng_a', EFF, 'cycles') == '2'
    assert_allclose(num(probe, 'eng_a', DOSE, 'last_flight_dose_mg'),
                    want2.last_flight_dose_mg, rtol=1e-9)
    nodes[-1].stop()
    flights = read_state(state_file)['tracker']['flights']
    assert [f['cycle'] for f in flights] == [1, 2]


@pytest.mark.parametrize('graph', [13], indirect=True, ids=['domain13'])
def test_hostile_messages_are_rejected_and_counted(graph, tmp_path):
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float32, Float64, String

    probe, nodes, domain = graph
    node = start(probe, nodes, tmp_path, domain, base_params(tmp_path))
    good = short_flight(DEFAULT_START_NS)[:30]
    pubs = drive(probe, good)
    t_last = good[-1].stamp_ns
    hostile = [('altitude', Float64(data=math.nan)), ('altitude', Float64(data=math.inf)),
               ('altitude', Float64(data=20000.0)), ('altitude', Float64(data=-600.0)),
               ('n1', Float32(data=-5.0)), ('n1', Float32(data=math.inf)),
               ('mach', Float32(data=math.nan)), ('flight_phase', String(data='warp_drive')),
               ('flight_phase', String(data='')), ('flight_phase', String(data='x' * 10000))]
    rounds = 20
    for r in range(rounds):
        for topic, msg in hostile:
            pubs[topic].publish(msg)
        want = (r + 1) * len(hostile)
        probe.wait_diag(lambda w=want: int(probe.value('eng_a', DOSE, 'rejected_samples')) >= w,
                        10, f'{want} rejections')
    # time going backwards: the node clock jumps back, samples before the last are refused
    back = Clock()
    back.clock.sec, back.clock.nanosec = divmod(t_last - 5 * 10**9, 10**9)
    pubs['/clock'].publish(back)
    probe.wait_diag(lambda: probe.stamps.get('eng_a', 0) < t_last, 10, 'clock jump back')
    pubs['altitude'].publish(Float64(data=100.0))
    n_bad = rounds * len(hostile) + 1
    probe.wait_diag(lambda: int(probe.value('eng_a', DOSE, 'rejected_samples')) == n_bad, 10,
                    'backwards rejection')
    assert node.alive()
    st = probe.wait_fresh('eng_a', DOSE)
    assert st['level'] == 1 and 'rejected input samples' in st['message']
    assert 'backwards' in st['message']
    assert probe.samples('eng_a') == 4 * len(good)  # nothing hostile was integrated
    assert_allclose(num(probe, 'eng_a', DOSE, 'flight_dose_mg'),
                    core_tracker(good).flight_dose_mg, rtol=1e-9)
    # and it keeps integrating good samples afterwards
    more = short_flight(DEFAULT_START_NS)[30:40]
    drive(probe, more, base=4 * len(good), publishers=pubs)
    assert node.alive()
    assert node.log().count('rejected input sample') < n_bad  # warnings are throttled


@pytest.mark.parametrize('graph', [14], indirect=True, ids=['domain14'])
def test_two_namespaced_nodes_no_crosstalk_reliable_and_best_effort(graph, tmp_path):
    from rclpy.qos import qos_profile_sensor_data

    probe, nodes, domain = graph
    eff1, dose1 = names('/eng1')
    eff2, dose2 = names('/eng2')
    start(probe, nodes, tmp_path, domain, base_params(tmp_path, 'E1'), '/eng1', hw='E1')
    start(probe, nodes, tmp_path, domain,
          base_params(tmp_path, 'E2', season='auto', airport='PEK'), '/eng2', hw='E2')
    start(probe, nodes, tmp_path, domain, base_params(tmp_path, 'E0'), '', hw='E0')
    f1 = short_flight(DEFAULT_START_NS)
    drive(probe, f1, hw='E1', namespace='/eng1')  # default reliable publishers
    assert probe.value('E1', eff1, 'cycles') == '1'
    assert probe.samples('E2') == 0 and probe.value('E2', eff2, 'cycles') == '0'
    f2 = short_flight(DEFAULT_START_NS + 10**12)[:50]
    drive(probe, f2, hw='E2', namespace='/eng2', qos=qos_profile_sensor_data)  # best effort
    assert probe.samples('E1') == 4 * len(f1)  # eng1 heard none of eng2's samples
    assert probe.samples('E0') == 0  # nor did the un-namespaced node
    assert probe.value('E1', dose1, 'airport') == 'RAK'
    assert probe.value('E2', dose2, 'airport') == 'PEK'
    assert_allclose(num(probe, 'E2', dose2, 'flight_dose_mg'),
                    core_tracker(f2, airport='PEK', season='auto').flight_dose_mg, rtol=1e-9)
    assert_allclose(num(probe, 'E1', dose1, 'last_flight_dose_mg'),
                    core_tracker(f1).last_flight_dose_mg, rtol=1e-9)
    for hw, ns in (('E1', '/eng1'), ('E2', '/eng2'), ('E0', '')):
        for name in (*names(ns), stage(1, ns), stage(4, ns)):
            assert probe.status(hw, name) is not None  # own hardware_id on every status
    # docs/design.md s.5 / ros/diagnostics issue 318: in everything /diagnostics carried, each
    # status name belongs to exactly one hardware_id (the aggregator keys by name).
    with probe._lock:
        seen = list(probe.diagnostics)
    by_name: dict[str, set[str]] = {}
    for hw, name in seen:
        by_name.setdefault(name, set()).add(hw)
    assert len(by_name) == 3 * 6  # 3 nodes x (efficiency, 4 stages, flight dose)
    assert all(len(hws) == 1 for hws in by_name.values()), by_name
    assert {next(iter(by_name[names(ns)[0]])) for ns in ('/eng1', '/eng2', '')} == \
        {'E1', 'E2', 'E0'}
    assert 'fouling_node: HPC efficiency' in by_name  # un-namespaced: unchanged
    assert (tmp_path / 'E1.json').exists() and (tmp_path / 'E2.json').exists()


@pytest.mark.parametrize('graph', [15], indirect=True, ids=['domain15'])
def test_bounced_landing_counts_one_cycle(graph, tmp_path):
    probe, nodes, domain = graph
    start(probe, nodes, tmp_path, domain, base_params(tmp_path))
    flight = short_flight(DEFAULT_START_NS, bounce=True)
    i = [s.phase for s in flight].index('taxi_in')
    assert flight[i + 2].phase == 'landing'  # ground 2 s, airborne again, ground
    drive(probe, flight)
    assert probe.value('eng_a', EFF, 'cycles') == '1'
    want = core_tracker(flight)
    assert want.model.state.cycles == 1
    assert_allclose(num(probe, 'eng_a', DOSE, 'last_flight_dose_mg'), want.last_flight_dose_mg,
                    rtol=1e-9)
    assert_allclose(num(probe, 'eng_a', DOSE, 'flight_dose_mg'), want.flight_dose_mg, rtol=1e-9)


@pytest.mark.parametrize('graph', [16], indirect=True, ids=['domain16'])
def test_record_wash_and_cycles_to_threshold(graph, tmp_path):
    probe, nodes, domain = graph
    start(probe, nodes, tmp_path, domain, base_params(tmp_path, wash_recovery_fraction=0.5))
    ctt = [num(probe, 'eng_a', EFF, 'cycles_to_threshold')]
    ref = HpcFoulingModel(ENGINE)
    ret = core_tracker([]).return_flight_dose_mg('RAK', 'JJA')
    assert ctt[0] == cycles_to_threshold(ref.chain, ref.state, ret / MG_PER_KG, 0.0025)
    t = DEFAULT_START_NS
    tracker_state = None
    pubs = None
    total = 0
    for _ in range(2):
        fl = short_flight(t, cruise_s=400)
        pubs = drive(probe, fl, base=total, publishers=pubs)
        total += 4 * len(fl)
        tr = core_tracker(fl, state=tracker_state)
        tracker_state = tr.to_dict()
        t = fl[-1].stamp_ns
        ctt.append(num(probe, 'eng_a', EFF, 'cycles_to_threshold'))
        assert ctt[-1] == cycles_to_threshold(tr.model.chain, tr.model.state, ret / MG_PER_KG,
                                              0.0025)
    doses = [f['dose_mg'] for f in tracker_state['flights']]
    assert sum(doses) >= ret  # two flights carry at least one return flight of dose ...
    assert ctt[2] < ctt[0] and ctt[1] <= ctt[0] and ctt[2] <= ctt[1]  # ... so it must drop
    before = [num(probe, 'eng_a', stage(j), 'stator_mg_per_blade') for j in range(1, 5)]
    resp = probe.call_trigger('/fouling_node/record_wash')
    assert resp.success, resp.message
    after = probe.wait_fresh('eng_a', stage(1))
    assert float(after['values']['stator_mg_per_blade']) == pytest.approx(before[0] * 0.5,
                                                                          rel=1e-15)
    ctt_w = num(probe, 'eng_a', EFF, 'cycles_to_threshold')
    washed = core_tracker([], state=tracker_state, wash_recovery_fraction=0.5)
    washed.wash()
    assert_allclose([num(probe, 'eng_a', stage(j), 'rotor_mg_per_blade') for j in (1, 2, 3, 4)],
                    washed.result().rotor_mg, rtol=1e-12)
    assert ctt_w == washed.cycles_to_threshold() and ctt_w >= ctt[2]  # washing never hurts
    st = read_state(tmp_path / 'eng_a.json')['tracker']['engine_state']
    assert st['washes'][0]['cycle'] == 2 and st['washes'][0]['recovery_fraction'] == 0.5
    fl = short_flight(t, cruise_s=400)
    drive(probe, fl, base=total, publishers=pubs)
    ref = HpcFoulingModel(ENGINE)
    for d in doses:
        ref.advance(d / MG_PER_KG)
    ref.wash(0.5)
    tr = core_tracker(fl, state=tracker_state)
    res = ref.advance(tr.last_flight_dose_mg / MG_PER_KG)
    assert probe.value('eng_a', EFF, 'cycles') == '3'
    for j in range(1, 5):
        assert_allclose(num(probe, 'eng_a', stage(j), 'stator_mg_per_blade'),
                        res.stator_mg[j - 1], rtol=1e-12)
        assert_allclose(num(probe, 'eng_a', stage(j), 'rotor_mg_per_blade'),
                        res.rotor_mg[j - 1], rtol=1e-12)
    ctt3 = num(probe, 'eng_a', EFF, 'cycles_to_threshold')
    assert ctt3 == cycles_to_threshold(ref.chain, ref.state, ret / MG_PER_KG,
                                       0.0025) and ctt3 <= ctt_w
    assert probe.call_trigger('/fouling_node/save_state').success


@pytest.mark.parametrize('graph', [17], indirect=True, ids=['domain17'])
def test_sim_time_50x_gives_the_real_time_dose(graph, tmp_path):
    """The node integrates on its clock (sim time from /clock), so 50x and 1x real time
    give the dose of the samples' own time stamps. Real time is simulated by driving
    the node's clock at 1 Hz, not by racing the wall: stamping at receipt on the system
    clock would make a 100 ms scheduling stall a 1e-2 error (issue 15 item 3)."""
    probe, nodes, domain = graph
    seg = short_flight(DEFAULT_START_NS)[40:52]  # climb: altitude, N1 and Mach all changing
    want = core_tracker(seg).flight_dose_mg
    for hw, ns, rate in (('eng_a', '', 50.0), ('eng_rt', '/rt', 1.0)):
        start(probe, nodes, tmp_path, domain, base_params(tmp_path, hw), ns, hw=hw)
        drive(probe, seg, hw=hw, namespace=ns, rate=rate)
        assert_allclose(num(probe, hw, names(ns)[1], 'flight_dose_mg'), want, rtol=1e-9)
        # the node's clock is the /clock it was driven with (the wall is months later)
        assert probe.stamps[hw] == seg[-1].stamp_ns


@pytest.mark.parametrize('graph', [18], indirect=True, ids=['domain18'])
def test_invalid_parameters_rejected_at_start_and_runtime(graph, tmp_path):
    probe, nodes, domain = graph
    for name, value, rng in (('wash_recovery_fraction', 1.5, '[0, 1]'),
                             ('diagnostics_period_s', 0.0, '(0, 3600]'),
                             ('min_airborne_s', -1.0, '[0, 86400]'),
                             ('season', 'summer', 'auto, DJF, MAM, JJA, SON'),
                             ('airport', 'XXX', 'BCN, LPA, PEK, RAK'),
                             ('input_qos_depth', 0, '[1, 10000]')):
        r = run_node(domain, {**base_params(tmp_path, 'bad'), name: value})
        assert r.returncode != 0
        assert name in r.stderr and rng in r.stderr, r.stderr
    assert not (tmp_path / 'bad.json').exists()
    start(probe, nodes, tmp_path, domain, base_params(tmp_path))
    fqn = '/fouling_node'
    # Outside a descriptor's range rclpy refuses first, in its own words (what ros2 param
    # set shows for any node with ranges); inside it, at an exclusive end or against a rule
    # between parameters, the node's validators give the reason.
    for name, value, rng in (('min_airborne_s', -1.0, 'out of range Min: 0.0, Max: 86400.0'),
                             ('wash_recovery_fraction', 2.0, 'out of range Min: 0.0, Max: 1.0'),
                             ('max_sample_gap_s', 0.0, '(0, 86400]'),
                             ('diagnostics_period_s', 3.0, '(0, 2.5]'),
                             ('efficiency_error_delta_eta', 0.001, 'efficiency_warn_delta_eta'),
                             ('season', 'winter', 'DJF')):
        (res,) = probe.set_parameters(fqn, {name: value})
        assert not res.successful and name in res.reason and rng in res.reason, res.reason
    (res,) = probe.set_parameters(fqn, {'engine_id': 'other'})
    assert not res.successful  # read-only after start
    results = probe.set_parameters(fqn, {'wash_recovery_fraction': 0.25, 'season': 'DJF'})
    assert [r.successful for r in results] == [True, True], [r.reason for r in results]
    probe.wait_diag(lambda: probe.value('eng_a', DOSE, 'season') == 'DJF', 10, 'season DJF')
    assert nodes[0].alive()


@pytest.mark.parametrize('graph', [19], indirect=True, ids=['domain19'])
def test_state_file_unreadable_reset_and_params_file(graph, tmp_path):
    probe, nodes, domain = graph
    state = tmp_path / 'eng_a.json'
    state.write_bytes(b'{"format": "hpcfoul_ros.state", "version": 1, "trunc')
    before = state.read_bytes()
    r = run_node(domain, base_params(tmp_path))
    assert r.returncode != 0
    assert str(state) in r.stderr and 'corrupt JSON' in r.stderr, r.stderr
    assert state.read_bytes() == before
    # the console script with the shipped params file; reset_state keeps the old file aside
    exe = Path(sys.executable).parent / 'fouling_node'
    cmd = [str(exe), '--ros-args', '--params-file', str(REPO / 'config' / 'fouling_node.yaml'),
           '-p', 'engine_id:=eng_a', '-p', f'state_file:={state}', '-p', 'reset_state:=true',
           '-p', 'diagnostics_period_s:=0.05']
    proc = subprocess.Popen(cmd, env=ros_env(domain), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        probe.wait_diag(lambda: probe.status('eng_a', EFF), 40, 'params-file node diagnostics')
        assert probe.value('eng_a', EFF, 'cycles') == '0'
        kept = list(tmp_path.glob('eng_a.json.reset-*'))
        assert len(kept) == 1 and kept[0].read_bytes() == before
        assert probe.call_trigger('/fouling_node/save_state').success
        assert read_state(state)['engine_id'] == 'eng_a'
    finally:
        proc.send_signal(2)
        out, _ = proc.communicate(timeout=deadline(20))
    assert proc.returncode == 0, out


def test_ros2_run_layout_after_make_setup():
    # Issue 3 deliverable 1 / docs/design.md s.6: `ros2 run hpcfoul_ros fouling_node` resolves via
    # <prefix>/share/ament_index/.../packages/hpcfoul_ros and <prefix>/lib/hpcfoul_ros/.
    prefix = REPO / 'install'
    if not (prefix / 'lib').is_dir():
        pytest.skip('install/ prefix not built (run make setup)')
    marker = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / 'hpcfoul_ros'
    exe = prefix / 'lib' / 'hpcfoul_ros' / 'fouling_node'
    assert marker.is_file() and exe.is_file() and os.access(exe, os.X_OK)
    r = subprocess.run([str(exe), '--ros-args', '-p', 'diagnostics_period_s:=-1.0'],
                       env=ros_env(19), capture_output=True, text=True, timeout=deadline(60))
    assert r.returncode == 2 and 'diagnostics_period_s' in r.stderr


def test_adapters_work_on_plain_objects():
    from types import SimpleNamespace

    from hpcfoul_ros.ros.fouling_node import number_of, text_of

    assert text_of(SimpleNamespace(data='climb')) == 'climb'
    assert number_of(SimpleNamespace(data=np.float32(91.5))) == 91.5
    assert number_of(SimpleNamespace(data=3)) == 3.0
    assert number_of(SimpleNamespace(data='x')) == 'x'  # left to core to reject
    assert json.dumps(number_of(SimpleNamespace(data=1.25))) == '1.25'


def test_publish_during_shutdown_is_not_an_error(tmp_path, monkeypatch):
    """A timer firing while SIGINT shuts the context down (seen in CI as a traceback and
    exit 1 on a clean stop) must be a no-op, not an RCLError."""
    import rclpy
    from rclpy.parameter import Parameter

    from hpcfoul_ros.ros.fouling_node import FoulingNode

    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    monkeypatch.setenv('ROS_DOMAIN_ID', str(ros_domain(19)))
    context = rclpy.Context()
    rclpy.init(context=context)
    node = FoulingNode(context=context, parameter_overrides=[
        Parameter('state_file', value=str(tmp_path / 's.json'))])
    published = []
    for pub in node.publishers:  # record every publish call of the node
        monkeypatch.setattr(pub, 'publish', lambda msg, p=pub, real=pub.publish: (
            published.append(p.topic_name), real(msg))[-1])
    try:
        node.publish_state()  # a live context publishes normally
        assert '/diagnostics' in published and '/fouling_node/hpc_efficiency' in published
        published.clear()
        context.shutdown()
        node.publish_state()  # shut down: skipped, no exception ...
        assert published == []  # ... and nothing published
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)

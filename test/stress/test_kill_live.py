"""Kill -9 live (issue 7 item 2): exact cycle count, in-flight loss within one checkpoint.

The live node (``use_sim_time:=true``) is driven by ``bag_player`` (``/clock`` from
the bag's log times). A 3-flight bag is cut at seeded random sample positions into
segments; each segment is played to a freshly started node, which is SIGKILLed right
after it took the segment's last sample (a kill at a random point of the data
stream: mid-taxi, mid-climb, mid-cruise ...), then restarted on the same state file
for the next segment.

Checked against the offline core replay of the whole bag (the same code path,
DESIGN.md s.2):

* the cycle count is exact, and so is every touchdown (each is checkpointed before
  it is reported);
* a flight loses at most ``checkpoint_period_s`` of dose per kill (DESIGN.md s.5,
  state file "every checkpoint_period_s in flight"), plus the one sample interval
  during which the node was down, at the highest dose rate of the bag; never more.
"""

from __future__ import annotations

import json
import random
import subprocess
import sys
import time

import pytest

from hpcfoul_ros.bag import FlightBagWriter, iter_bag_samples
from hpcfoul_ros.core.chain.dose import KG_TO_MG
from hpcfoul_ros.core.chain.engine_flow import SurrogateMassFlow
from hpcfoul_ros.core.chain.environment import default_environments
from hpcfoul_ros.core.chain.flight_profile import default_flight_profile
from hpcfoul_ros.core.chain.parameters import default_engine
from hpcfoul_ros.core.streaming.tracker import EngineTracker, TrackerConfig

from ._util import STRESS, NodeProcess, Probe, check_mass_conservation, make_bag, ros_env

DOMAIN = 55  # issue 7 range 51-59
FLIGHTS = 3
KILLS = 4 if not STRESS else 10
RATE_HZ = 0.2  # bag sample rate: one step = 5 s of flight
STEP_S = 1.0 / RATE_HZ
CHECKPOINT_S = 30.0
#: ``max_sample_gap_s`` of node and reference. At 200x real time a sample can reach
#: the node a /clock tick late on a loaded machine; with the default 10 s two late
#: samples in a row turn a 5 s step into a skipped "gap" (measured: 8 spurious gaps,
#: ~1.5 % of a flight's dose, with no kill at all). 30 s absorbs that jitter.
MAX_GAP_S = 30.0
PLAY_RATE = 200.0
#: Stamping jitter allowance, fraction of a flight's dose (measured < 0.1 % without
#: kills at MAX_GAP_S).
JITTER = 0.005
pytestmark = pytest.mark.timeout(600)


def reference(samples):
    """Offline twin: the tracker on every sample; per-flight doses, max dose rate."""
    tracker = EngineTracker(default_engine(), default_environments(),
                            default_flight_profile(),
                            SurrogateMassFlow(default_engine().mass_flow),
                            TrackerConfig(max_sample_gap_s=MAX_GAP_S))
    max_rate = 0.0
    for topic, stamp, value in samples:
        tracker.submit(topic, stamp, value)
        rate = tracker.rate_kg_s()
        if rate is not None:
            max_rate = max(max_rate, rate * KG_TO_MG)
    return tracker, max_rate


def _phase_at(samples, cut: int) -> str | None:
    for topic, _stamp, value in reversed(samples[:cut]):
        if topic == 'flight_phase':
            return value
    return None


def test_live_node_killed_at_random_points_exact_cycles_bounded_loss(tmp_path):
    bag = make_bag(tmp_path / 'bag', FLIGHTS, rate=RATE_HZ, start='2024-07-01')
    samples = list(iter_bag_samples(bag))
    ref, max_rate_mg_s = reference(samples)
    assert ref.model.state.cycles == FLIGHTS
    rng = random.Random(55)
    # cut points: random sample positions, each kill is after samples[:cut]
    cuts = sorted(rng.sample(range(50, len(samples) - 50), KILLS))
    segments = [samples[a:b] for a, b in zip([0, *cuts], [*cuts, len(samples)])]
    paths = []
    for i, seg in enumerate(segments):
        p = tmp_path / f'seg{i}'
        with FlightBagWriter(p) as w:
            w.write_samples(seg)
        paths.append(p)
    kill_phase = [_phase_at(samples, c) for c in cuts]  # for failure messages

    state = tmp_path / 'live.json'
    params = {'use_sim_time': True, 'engine_id': 'live', 'state_file': str(state),
              'checkpoint_period_s': CHECKPOINT_S, 'diagnostics_period_s': 0.05,
              'max_sample_gap_s': MAX_GAP_S,
              'stale_warn_s': 0.0}
    probe = Probe(DOMAIN)
    env = ros_env(DOMAIN)
    old = probe.subscriber_gids(['/flight_phase', '/altitude', '/n1'])
    log = []
    try:
        for i, seg in enumerate(segments):
            restored = 0
            if state.exists():
                doc = json.loads(state.read_text())
                check_mass_conservation(doc['tracker'])
                restored = doc['tracker']['samples'] + doc['tracker']['rejected_samples']
            node = NodeProcess(tmp_path, DOMAIN, params, tag=f'live{i}')
            probe.wait_new_subscribers(old)
            old = probe.subscriber_gids(list(old))
            player = subprocess.run(
                [sys.executable, '-m', 'hpcfoul_ros.bag_player', str(paths[i]), '--rate',
                 str(PLAY_RATE), '--max-idle', '0.2', '--wait', '20'],
                env=env, capture_output=True, text=True, timeout=300)
            assert player.returncode == 0, player.stderr
            want = restored + len(seg)

            def seen() -> int:
                st = probe.status('live', 'fouling_node: flight dose')
                if st is None:
                    return -1
                return int(st['values']['samples']) + int(st['values']['rejected_samples'])

            probe.wait_for(lambda w=want: seen() >= w, 30, f'{want} samples at the node')
            time.sleep(0.2)
            assert seen() == want, node.log()
            last = i == len(segments) - 1
            if last:
                assert node.stop() == 0, node.log()
            else:
                node.kill()  # SIGKILL: no chance to save anything
                node._log.close()
            log.append({'segment': i, 'samples': len(seg), 'restored': restored})
    finally:
        probe.close()

    doc = json.loads(state.read_text())
    tr = doc['tracker']
    check_mass_conservation(tr)
    assert tr['rejected_samples'] == 0, tr['last_rejection']
    # Cycle count exact; each touchdown at the bag's own touchdown time.
    assert tr['engine_state']['cycles'] == ref.model.state.cycles == FLIGHTS
    # (stamped from /clock: within one bag step of the bag's touchdown sample)
    for got, want in zip(tr['flights'], ref.flights):
        assert abs(got['touchdown_ns'] - want['touchdown_ns']) <= STEP_S * 1e9, (got, want)
    # Lost dose per flight: at most one checkpoint period (+ the down step) per kill.
    cut_ns = [samples[c - 1][1] for c in cuts]
    bounds = []
    starts = [0, *[f['touchdown_ns'] for f in ref.flights]]
    for k, (got, want) in enumerate(zip(tr['flights'], ref.flights)):
        kills_in = sum(starts[k] < t <= want['touchdown_ns'] for t in cut_ns)
        lost = want['dose_mg'] - got['dose_mg']
        bound = kills_in * max_rate_mg_s * (CHECKPOINT_S + STEP_S)
        bounds.append((k, kills_in, lost, bound))
        assert -JITTER * want['dose_mg'] <= lost <= bound + JITTER * want['dose_mg'], \
            (bounds, log, kill_phase)
    assert any(b[1] for b in bounds)  # the kills did fall inside flights
    print('flight, kills in it, lost dose [mg], bound [mg]:',
          [(k, n, round(lost, 3), round(b, 1)) for k, n, lost, b in bounds], kill_phase)

"""Kill -9 of the fusing node between measurements (issue 11 item 3, reliability).

The live node with ``measured_delta_eta`` on is fed a stream of measurements and
SIGKILLed at seeded random moments (after it reported at least one new measurement, with
a few more still arriving: no waiting for it to catch up), then restarted
on the same state file. Each measurement is checkpointed right after it is fused and
before the node reports it, so a kill never loses a measurement the node has reported:
after every kill the stored count is at least the count the node last reported and at
most what was sent (nothing counted twice), and the restarted node resumes from it.
How many are lost is not bounded here: measurements published just before the kill can
still be queued in DDS or in the node's subscription, and all of those are lost. The
stored state always loads (format version 2). ``make test`` runs 3 kills,
``HPCFOUL_STRESS=1`` 12.
"""

from __future__ import annotations

import random
import time

import pytest
from std_msgs.msg import Float64

from hpcfoul_ros.core.streaming.state_store import load_state
from test.prognostics.node_setup import resumed_state_file
from test.prognostics.test_node_fusion import EFF, _handshake

from ._util import STRESS, NodeProcess, Probe, deadline, read_state

DOMAIN = 59
HW = 'eng_f'
KILLS = 12 if STRESS else 3
UP_IDLE_S = 60.0  # start-up, handshake, first report: each at most [s, idle]
# The cap covers every wait of the test (3 per kill), so a hang reports which wait failed.
pytestmark = pytest.mark.timeout(deadline(KILLS * 3 * UP_IDLE_S + 30.0))


def test_kill_between_measurements_never_loses_a_reported_one(tmp_path):
    rng = random.Random(11)
    state = resumed_state_file(tmp_path, HW, 200)
    params = {'engine_id': HW, 'state_file': str(state), 'airport': 'RAK', 'season': 'MAM',
              'measured_delta_eta_topic': 'measured_delta_eta', 'stale_warn_s': 0.0}
    probe = Probe(DOMAIN)
    sent = 0
    try:
        drv = probe.publisher_node()
        pub = drv.create_publisher(Float64, '/measured_delta_eta', 100)
        for _kill in range(KILLS):
            with probe._lock:
                probe.diagnostics.pop((HW, EFF), None)
            node = NodeProcess(tmp_path, DOMAIN, params, tag=HW)
            stored = read_state(state).get('prognostics')
            base = 0 if stored is None else stored['measurements']
            probe.wait_for(lambda b=base: probe.value(HW, EFF, 'measurements') == str(b),
                           UP_IDLE_S,
                           f'node up at {base} measurements')
            _handshake(probe, pub)  # the restarted node hears this publisher
            reported = base

            def send(k: int) -> None:
                nonlocal sent, reported
                for _ in range(k):
                    pub.publish(Float64(data=-0.0016 + rng.gauss(0.0, 1e-3)))
                    sent += 1
                    time.sleep(rng.uniform(0.0, 0.15))
                    v = probe.value(HW, EFF, 'measurements')
                    reported = max(reported, int(v)) if v is not None else reported

            send(rng.randint(3, 12))
            # The check below must be exercised: wait until the node has reported at least
            # one of them (a run killed before any report would compare base with base),
            reported = max(reported, probe.wait_for(
                lambda b=base: (v := int(probe.value(HW, EFF, 'measurements') or 0)) > b
                and v, UP_IDLE_S, 'a fused measurement reported'))
            assert reported > base
            send(rng.randint(0, 4))  # ... then a few more, and the kill at a random moment
            node.kill()
            st = load_state(state, HW)
            assert st.version == 3
            got = st.prognostics['measurements']
            # checkpointed before reported: nothing the node reported is lost; and
            # nothing is counted twice or invented
            assert reported <= got <= sent, (reported, got, sent)
    finally:
        probe.close()

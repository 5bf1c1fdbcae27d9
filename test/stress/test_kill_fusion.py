"""Kill -9 of the fusing node between measurements (issue 11 item 3, reliability).

The live node with ``measured_delta_eta`` on is fed a stream of measurements and
SIGKILLed at seeded random moments (no waiting for it to catch up), then restarted
on the same state file. Each measurement is checkpointed right after it is fused,
so a kill loses at most the one measurement in flight: after every restart the
stored count is at least the count the node last reported and at most what was
sent, and the last restart's estimate continues from it. The stored state always
loads (format version 2). ``make test`` runs 3 kills, ``HPCFOUL_STRESS=1`` 12.
"""

from __future__ import annotations

import random
import time

from std_msgs.msg import Float64

from hpcfoul_ros.core.streaming.state_store import load_state
from test.prognostics.test_node_fusion import EFF, _handshake, _state_file

from ._util import STRESS, NodeProcess, Probe, read_state

DOMAIN = 59
HW = 'eng_f'


def test_kill_between_measurements_loses_at_most_one(tmp_path):
    rng = random.Random(11)
    state = _state_file(tmp_path)
    params = {'engine_id': HW, 'state_file': str(state), 'airport': 'RAK', 'season': 'MAM',
              'measured_delta_eta_topic': 'measured_delta_eta', 'stale_warn_s': 0.0}
    probe = Probe(DOMAIN)
    sent = 0
    try:
        drv = probe.publisher_node()
        pub = drv.create_publisher(Float64, '/measured_delta_eta', 100)
        for _kill in range(12 if STRESS else 3):
            with probe._lock:
                probe.diagnostics.pop((HW, EFF), None)
            node = NodeProcess(tmp_path, DOMAIN, params, tag=HW)
            stored = read_state(state).get('prognostics')
            base = 0 if stored is None else stored['measurements']
            probe.wait_for(lambda b=base: probe.value(HW, EFF, 'measurements') == str(b), 60,
                           f'node up at {base} measurements')
            _handshake(probe, pub)  # the restarted node hears this publisher
            reported = base
            for _ in range(rng.randint(3, 12)):
                pub.publish(Float64(data=-0.0016 + rng.gauss(0.0, 1e-3)))
                sent += 1
                time.sleep(rng.uniform(0.0, 0.15))
                v = probe.value(HW, EFF, 'measurements')
                reported = max(reported, int(v)) if v is not None else reported
            node.kill()
            st = load_state(state, HW)
            assert st.version == 2
            got = st.prognostics['measurements']
            assert reported <= got <= sent, (reported, got, sent)
    finally:
        probe.close()

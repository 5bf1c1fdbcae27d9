"""fouling_node fuses measured_delta_eta live (issue 11 item 3, docs/design.md s.8).

A real rclpy graph on loopback (domain 58 + HPCFOUL_TEST_DOMAIN_OFFSET): the node
resumes a state file of 200 flown RAK MAM flights, measurements arrive on
``measured_delta_eta``; each is fused for the latest completed flight and
checkpointed at once, so a kill -9 right after the node reported it loses nothing;
a fault (measurements far from the model for 3 flights in a row) raises WARN.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from std_msgs.msg import Float64

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from node_harness import NodeProcess, read_state  # noqa: E402
from timing import deadline  # noqa: E402

from test.prognostics import node_setup  # noqa: E402

DOMAIN = 58
HW = 'eng_f'
EFF = node_setup.EFF
KEYS = ('exposure_multiplier', 'exposure_multiplier_sd', 'cycles_to_threshold_p05',
        'cycles_to_threshold_p50', 'cycles_to_threshold_p95', 'measurements')  # docs/design.md s.8
# The cap covers the sum of the test's waits (idle seconds: start-up 60, handshake 60, 3 x 30,
# restart 60, handshake 60, 3 x 30, WARN 30), so a hang reports which wait failed.
pytestmark = pytest.mark.timeout(deadline(60 + 60 + 90 + 60 + 60 + 90 + 30 + 30))


def _handshake(probe, pub) -> None:
    """Re-send a bad measurement (NaN: rejected and counted, never fused) until the node's
    rejection count rises: from then on its subscription hears this publisher. A publisher's
    own match count says only that it found the subscription; on a loaded machine the
    node's best-effort reader can take longer to match the writer, and a real measurement
    published in between would be lost (and could not be re-sent: each one counts)."""
    before = int(probe.value(HW, EFF, 'rejected_measurements') or 0)

    def heard() -> bool:
        pub.publish(Float64(data=float('nan')))
        return int(probe.value(HW, EFF, 'rejected_measurements') or 0) > before

    probe.wait_for(heard, 60, 'the node to hear the measurement publisher')


probe = node_setup.probe_fixture(DOMAIN)


def test_node_fuses_measurements_and_survives_kill(tmp_path, probe):
    state, params, node = node_setup.start_resumed_node(
        tmp_path, probe, DOMAIN, HW, 200, 'measurements',
        measured_delta_eta_topic='measured_delta_eta')
    try:
        st = probe.status(HW, EFF)
        for k in KEYS:
            assert k in st['values'], k
        drv = probe.publisher_node()
        pub = drv.create_publisher(Float64, '/measured_delta_eta', 10)
        _handshake(probe, pub)
        de = float(probe.value(HW, EFF, 'delta_eta'))
        for i in range(1, 4):
            pub.publish(Float64(data=de))
            probe.wait_for(lambda i=i: probe.value(HW, EFF, 'measurements') == str(i), 30,
                           f'measurement {i}')
        st = probe.status(HW, EFF)
        assert st['level'] == 0, st['message']  # measurements agree with the model
        # Reported -> already in the state file: a kill -9 now loses nothing.
        node.kill()
        doc = read_state(state)
        assert doc['version'] == 3 and doc['prognostics']['measurements'] == 3
        node = NodeProcess(tmp_path, DOMAIN, params, tag=HW)
        probe.wait_for(lambda: probe.value(HW, EFF, 'measurements') == '3', 60,
                       'restarted node resumed 3 measurements')
        _handshake(probe, pub)  # the restarted node hears us; its bad message is counted
        assert probe.value(HW, EFF, 'measurements') == '3'
        for i in range(4, 7):  # damage: -0.012, far beyond 3 sigma, 3 flights... in a row
            pub.publish(Float64(data=-0.012))
            probe.wait_for(lambda i=i: probe.value(HW, EFF, 'measurements') == str(i), 30,
                           f'measurement {i}')
        st = probe.wait_for(lambda: (s := probe.status(HW, EFF)) and s['level'] == 1 and s,
                            30, 'residual WARN')
        assert 'in a row' in st['message']
        assert node.alive()
    finally:
        node.kill()

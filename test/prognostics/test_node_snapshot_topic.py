"""fouling_node takes ECM snapshots on a DiagnosticStatus topic (docs/design.md s.12; issue
20 item 4), on a real rclpy graph on loopback (nominal domain 67): a late snapshot names
its flight, a repeated one is refused and counted in ``HPC efficiency``, a reported one is
already in the state file (version 3), and a restarted node resumes it. The node's
fingerprint table is the shipped one (config/cycle_fingerprints.yaml).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from node_harness import NodeProcess, read_state  # noqa: E402
from timing import deadline  # noqa: E402

from test.prognostics import node_setup  # noqa: E402

DOMAIN = 67
HW = 'eng_s'
EFF = node_setup.EFF
# Idle seconds of the test's waits: start-up 60, handshake 60, 2 x 60, restart 60.
pytestmark = pytest.mark.timeout(deadline(60 + 60 + 120 + 60 + 60))


def _msg(**kv) -> DiagnosticStatus:
    return DiagnosticStatus(name='ecm', values=[KeyValue(key=k, value=str(v))
                                                for k, v in kv.items()])


probe = node_setup.probe_fixture(DOMAIN)


def test_node_snapshot_topic(tmp_path, probe):
    state, params, node = node_setup.start_resumed_node(
        tmp_path, probe, DOMAIN, HW, 30, 'snapshots', snapshot_topic='ecm_snapshots')
    try:
        pub = probe.publisher_node().create_publisher(DiagnosticStatus, '/ecm_snapshots', 10)

        def refused() -> int:
            return int(probe.value(HW, EFF, 'snapshots_refused') or 0)

        def heard() -> bool:  # a bad snapshot (unknown regime) until the node counts it
            pub.publish(_msg(cycle=1, regime='climb', delta_egt_K=1.0))
            return refused() > 0

        probe.wait_for(heard, 60, 'the node to hear the snapshot publisher')
        # A late snapshot for flight 12 of the 30 flown: stored for flight 12.
        pub.publish(_msg(cycle=12, regime='takeoff', delta_egt_K=0.4, stamp_ns=5))
        probe.wait_for(lambda: probe.value(HW, EFF, 'snapshots') == '1', 60, 'snapshot 1')
        assert probe.value(HW, EFF, 'snapshot_exposure_multiplier') is not None
        # The same flight and regime again: refused and counted, not stored twice.
        pub.publish(_msg(cycle=12, regime='takeoff', delta_egt_K=0.5))
        probe.wait_for(lambda: 'repeated' in (probe.value(HW, EFF, 'snapshot_last_refusal')
                                              or ''), 60, 'the repeat refused')
        assert probe.value(HW, EFF, 'snapshots') == '1'
        node.kill()
        doc = read_state(state)
        assert doc['version'] == 3
        assert [(s['cycle'], s['regime']) for s in doc['snapshots']['snapshots']] == \
            [(12, 'takeoff')]
        node = NodeProcess(tmp_path, DOMAIN, params, tag=HW)
        probe.wait_for(lambda: probe.value(HW, EFF, 'snapshots') == '1', 60,
                       'restarted node resumed the snapshot')
        assert node.alive()
    finally:
        node.kill()

"""The test harness itself (issue 15 item 3): one time scale, waits that can fail.

ROS domain 60 (this file's own; shifted by ``HPCFOUL_TEST_DOMAIN_OFFSET``).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from timing import DEFAULT_TIME_SCALE, TIME_SCALE_ENV, deadline, time_scale  # noqa: E402

DOMAIN = 60


def test_time_scale_default_value_and_bad_settings(monkeypatch):
    monkeypatch.delenv(TIME_SCALE_ENV, raising=False)
    assert time_scale() == DEFAULT_TIME_SCALE >= 1.0
    monkeypatch.setenv(TIME_SCALE_ENV, '2.5')
    assert time_scale() == 2.5 and deadline(10) == 25.0
    for bad in ('0.5', 'nan', 'inf', 'fast', '-3'):
        monkeypatch.setenv(TIME_SCALE_ENV, bad)
        with pytest.raises(ValueError, match=rf'{TIME_SCALE_ENV}=.*finite number >= 1'):
            deadline(1.0)


@pytest.fixture
def probe():
    from node_harness import Probe

    p = Probe(DOMAIN)
    yield p
    p.close()


def test_a_callback_error_in_the_spin_thread_fails_the_next_wait(probe):
    """A broken callback (the deliberately broken input) must surface as the error it
    is, not as a wait that silently times out (the old spin thread swallowed it)."""
    from std_msgs.msg import String

    def broken(_msg) -> None:
        raise RuntimeError('broken callback')

    probe.node.create_subscription(String, 'harness_boom', broken, 10)
    pub = probe.publisher_node().create_publisher(String, 'harness_boom', 10)
    probe.wait_subscribed({'harness_boom': pub}, 10)
    pub.publish(String(data='x'))
    with pytest.raises(AssertionError, match="spin thread died: RuntimeError.'broken callback"):
        probe.wait_for(lambda: False, 10, 'never')


def test_wait_matched_needs_a_new_subscription(probe, monkeypatch):
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float32, Float64, String

    pubs = probe.input_publishers(probe.publisher_node())
    before = probe.matched(pubs)
    assert set(before) == {'flight_phase', 'altitude', 'mach', 'n1', '/clock'}
    monkeypatch.setenv(TIME_SCALE_ENV, '1')
    with pytest.raises(AssertionError, match='timed out after 0.5 s'):
        probe.wait_matched(pubs, before, 0.5)  # nobody subscribed: must not pass
    for topic, cls in (('flight_phase', String), ('altitude', Float64), ('mach', Float32),
                       ('n1', Float32), ('/clock', Clock)):
        probe.node.create_subscription(cls, topic, lambda _m: None, 10)
    monkeypatch.delenv(TIME_SCALE_ENV)
    probe.wait_matched(pubs, before, 10)
    assert all(n == before[t] + 1 for t, n in probe.matched(pubs).items())

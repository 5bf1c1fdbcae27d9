"""``make demo``: the shipped default scenario end to end.

Prints the clean baseline and the Marrakech annualised milestones against the
in-service references (paper Table cycle_milestones), then runs ``fouling_node``
over one shipped RAK JJA return flight, driven live by
:mod:`hpcfoul_ros.flight_publisher` on simulated time (``/clock``, accelerated),
and prints the node's final diagnostics.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from .cli import main as cli_main

SPEEDUP = 100.0  # sim time over real time for the node demo


def run_node_demo(speedup: float = SPEEDUP) -> int:
    """Start ``fouling_node`` (sim time), publish one RAK JJA return flight, print diagnostics."""
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.setdefault('ROS_DOMAIN_ID', '41')
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor

    from .flight_publisher import (
        DEFAULT_START_NS,
        DiagnosticsLockstep,
        flight_samples,
        publish_samples,
    )

    tmp = Path(tempfile.mkdtemp(prefix='hpcfoul_demo_'))
    cmd = [sys.executable, '-m', 'hpcfoul_ros.node', '--ros-args',
           '-p', 'use_sim_time:=true', '-p', 'engine_id:=demo_engine',
           '-p', f'state_file:={tmp / "demo_engine.state.json"}', '-p', 'season:=auto',
           '-p', 'stale_warn_s:=0.0', '-p', 'diagnostics_period_s:=0.005']
    node_proc = subprocess.Popen(cmd, env=dict(os.environ))
    context = rclpy.Context()
    rclpy.init(context=context)
    probe = rclpy.create_node('hpcfoul_demo', context=context)
    latest: dict[str, object] = {}
    probe.create_subscription(DiagnosticArray, '/diagnostics',
                              lambda m: latest.__setitem__('msg', m), 10)
    lockstep = DiagnosticsLockstep(probe, 'demo_engine')
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(probe)
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)

    thread = threading.Thread(target=spin, daemon=True)
    thread.start()
    rc = 0
    try:
        samples = flight_samples('RAK', DEFAULT_START_NS)
        pubs = publish_samples(probe, [], speedup)
        end = time.monotonic() + 30.0
        while (any(p.get_subscription_count() == 0 for p in pubs.values())
               or not lockstep.wait_ready(0.05)):
            if node_proc.poll() is not None or time.monotonic() > end:
                print('fouling_node did not start', file=sys.stderr)
                return 1
            time.sleep(0.05)
        print(f'publishing {len(samples)} instants at 1 Hz of flight time, up to '
              f'{speedup:g}x real time, paced by the node ...', flush=True)
        t0 = time.monotonic()
        publish_samples(probe, samples, speedup, publishers=pubs, sync=lockstep)
        print(f'  ({len(samples)} s of flight in {time.monotonic() - t0:.1f} s)')
        time.sleep(0.5)
        msg = latest['msg']
        for st in msg.status:
            level = {0: 'OK', 1: 'WARN', 2: 'ERROR'}.get(st.level[0], str(st.level[0]))
            print(f'  [{level}] {st.name} (hardware_id {st.hardware_id}): {st.message}')
            for kv in st.values:
                print(f'      {kv.key:<22} {kv.value}')
        print(f'  state file: {tmp / "demo_engine.state.json"}')
    finally:
        stop.set()
        thread.join(2.0)
        executor.shutdown(timeout_sec=1.0)
        probe.destroy_node()
        rclpy.try_shutdown(context=context)
        if node_proc.poll() is None:
            node_proc.send_signal(signal.SIGINT)
            try:
                node_proc.wait(10)
            except subprocess.TimeoutExpired:
                node_proc.kill()
                node_proc.wait(5)
        rc = rc or (node_proc.returncode if node_proc.returncode not in (None, -2) else 0)
    return rc


def main() -> int:
    print('== hpcfoul baseline ==')
    rc = cli_main(['baseline'])
    print('\n== Marrakech (RAK) annualised milestones ==')
    rc = rc or cli_main(['milestones', '--airport', 'RAK', '--annualised'])
    print('\n== core: one RAK JJA return flight ==')
    rc = rc or cli_main(['dose', '--airport', 'RAK', '--season', 'JJA'])
    print('\n== fouling_node over one RAK JJA return flight (live topics, sim time) ==')
    rc = rc or run_node_demo()
    return rc


if __name__ == '__main__':
    sys.exit(main())

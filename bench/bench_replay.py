#!/usr/bin/env python3
"""Samples per second of the offline replay vs rosbags' raw message iteration.

Issue 6, item 4. On a one-engine-year bag at 1 Hz (1,500 Marrakech return
flights from ``hpcfoul make-bag``), in the same run:

- raw: rosbags ``AnyReader`` over every connection of the bag, each message
  deserialised (``reader.deserialize``): the floor any Python bag consumer pays;
- replay: the ``hpcfoul replay BAG`` command path in-process (bag identity
  digest, bag decoding, Layer 1 dose integration, touchdown logic, Layers 2-4,
  the JSON summary), i.e. all layers;
- node: ``fouling_node -p bag:=BAG`` as a subprocess (rclpy, diagnostics
  published as it goes, state file), on a 10-flight and the 1,500-flight bag.
  Its rate is the differential (messages_big - messages_small) / (wall_big -
  wall_small), so process start-up and the 0.5 s latch wait cancel. The big run's
  state file (written at every touchdown) is followed while it runs: RSS (/proc
  VmRSS) once it shows cycle 10 vs at the end (1,500 flights), and the peak (VmHWM).

Samples = bag messages on the input topics (one message is one sample of one
signal); both paths see the same messages. Bags are generated once into
``--work-dir`` and reused while their parameters match.

Usage: ``python bench/bench_replay.py [--quick] [--no-node]``; the last line of
stdout is one JSON object.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

TARGET_RATIO = 0.7  # issue 6
RSS_TOLERANCE = 0.10  # issue 6: RSS after 1,500 flights within 10 % of RSS after 10
MAKE_BAG = ['--airport', 'RAK', '--start', '2025-01-01', '--rate', '1']


def ensure_bag(work: Path, flights: int) -> Path:
    """A rosbag2 directory of ``flights`` RAK return flights at 1 Hz (generated once)."""
    from hpcfoul_ros.cli import main as hpcfoul

    bag = work / f'rak_{flights}_1hz'
    marker = work / f'rak_{flights}_1hz.json'
    want = {'make_bag': [*MAKE_BAG, '--flights', str(flights)]}
    if bag.is_dir() and marker.is_file():
        try:
            if json.loads(marker.read_text()) == want:
                return bag
        except ValueError:
            pass
    if bag.exists():
        import shutil
        shutil.rmtree(bag)
    t = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()):
        rc = hpcfoul(['make-bag', *want['make_bag'], '--out', str(bag), '--json'])
    if rc != 0:
        raise SystemExit(f'make-bag failed ({rc})')
    marker.write_text(json.dumps(want))
    print(f'generated {bag} in {time.perf_counter() - t:.1f} s', file=sys.stderr)
    return bag


def raw_iteration(bag: Path) -> tuple[int, float]:
    """Messages and seconds for rosbags AnyReader + deserialize over the whole bag."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    t = time.perf_counter()
    n = 0
    with AnyReader([bag], default_typestore=store) as reader:
        deserialize = reader.deserialize
        for conn, _stamp, raw in reader.messages(connections=reader.connections):
            deserialize(raw, conn.msgtype)
            n += 1
    return n, time.perf_counter() - t


def offline_replay(bag: Path) -> tuple[dict[str, Any], float]:
    """The ``hpcfoul replay BAG`` command path in-process; (its JSON object, seconds)."""
    from hpcfoul_ros.cli import build_parser

    args = build_parser().parse_args(['replay', str(bag), '--json'])
    t = time.perf_counter()
    out = args.func(args)
    json.dumps(out, default=str)  # the command prints this
    return out, time.perf_counter() - t


def _proc_status_mb(pid: int) -> dict[str, float]:
    """VmRSS / VmHWM of a live process [MB] from /proc (post-exec values only)."""
    out: dict[str, float] = {}
    try:
        with open(f'/proc/{pid}/status', encoding='ascii') as fh:
            for line in fh:
                if line.startswith(('VmRSS:', 'VmHWM:')):
                    key, val = line.split(':', 1)
                    out[key] = float(val.split()[0]) / 1024.0
    except OSError:
        pass
    return out


def node_replay(bag: Path, work: Path, domain_id: int, rss_at_cycle: int = 0,
                poll_s: float = 0.05) -> dict[str, Any]:
    """``fouling_node -p bag:=BAG`` in a subprocess: wall time, exit status, RSS.

    The node's state file (checkpointed at every touchdown) is followed while it runs:
    ``rss_at_cycle_mb`` is its RSS once the file shows cycle ``rss_at_cycle``,
    ``rss_end_mb`` its RSS at the last
    poll before exit, ``peak_rss_mb`` its VmHWM then. (``ru_maxrss`` of the child is not
    used: on Linux it includes the parent's pages at fork time.)
    """
    state = work / f'{bag.name}.state.json'
    state.unlink(missing_ok=True)
    cmd = [sys.executable, '-m', 'hpcfoul_ros.node', '--ros-args', '-p', f'bag:={bag}',
           '-p', f'state_file:={state}', '-p', 'engine_id:=bench']
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env.pop('ROS_STATIC_PEERS', None)
    env['RCUTILS_LOGGING_BUFFERED_STREAM'] = '0'  # touchdown lines reach the log at once
    env['PYTHONUNBUFFERED'] = '1'
    log = work / f'{bag.name}.node.log'
    rss_at = None
    last: dict[str, float] = {}
    cycle_seen = 0
    stamp = None
    with log.open('wb') as fh:
        t = time.perf_counter()
        proc = subprocess.Popen(cmd, env=env, stdout=fh, stderr=subprocess.STDOUT)
        while proc.poll() is None:
            now = _proc_status_mb(proc.pid)
            if now:
                last = now
            try:  # the node checkpoints the state file at every touchdown (atomic rename)
                st = state.stat()
                if (st.st_mtime_ns, st.st_ino) != stamp:
                    stamp = (st.st_mtime_ns, st.st_ino)
                    cycle_seen = max(cycle_seen, _find_cycles(json.loads(state.read_text()))
                                     or 0)
            except (OSError, ValueError):
                pass
            if rss_at is None and rss_at_cycle and cycle_seen >= rss_at_cycle and now:
                rss_at = now.get('VmRSS')
            time.sleep(poll_s)
        wall = time.perf_counter() - t
    cycles = None
    if state.is_file():
        try:
            cycles = _find_cycles(json.loads(state.read_text()))
        except ValueError:
            pass
    return {'wall_s': wall, 'exit': proc.returncode, 'rss_at_cycle': rss_at_cycle,
            'rss_at_cycle_mb': rss_at, 'rss_end_mb': last.get('VmRSS'),
            'peak_rss_mb': last.get('VmHWM'), 'cycles': cycles, 'log': str(log)}


def _find_cycles(data: Any) -> int | None:
    if isinstance(data, dict):
        if isinstance(data.get('cycles'), int):
            return data['cycles']
        for v in data.values():
            got = _find_cycles(v)
            if got is not None:
                return got
    return None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true',
                    help='short run (< 30 s): 20-flight bag, node on 2 and 6 flights')
    ap.add_argument('--flights', type=int, help='flights in the big bag (default 1500)')
    ap.add_argument('--small-flights', type=int,
                    help='flights of the small node run (RSS and rate reference; default 10, '
                         'quick 2)')
    ap.add_argument('--node-flights', type=int,
                    help='flights of the big node run (default --flights, quick 6)')
    ap.add_argument('--work-dir', default=str(Path(tempfile.gettempdir()) / 'hpcfoul_bench'),
                    help='where bags are generated and kept')
    ap.add_argument('--domain-id', type=int, default=int(os.environ.get('HPCFOUL_BENCH_DOMAIN',
                                                                        '31')),
                    help='ROS_DOMAIN_ID of the node runs (default 31)')
    ap.add_argument('--no-node', action='store_true', help='skip the fouling_node runs')
    args = ap.parse_args(argv)
    n_big = args.flights or (20 if args.quick else 1500)
    n_small = args.small_flights or (2 if args.quick else 10)
    n_node = args.node_flights or (6 if args.quick else n_big)
    work = Path(args.work_dir)
    work.mkdir(parents=True, exist_ok=True)
    big = ensure_bag(work, n_big)

    # Same run, alternating, best of the repeats (the machine is shared).
    repeats = 3 if args.quick else 2
    raw_s = rep_s = float('inf')
    n_raw = 0
    out: dict[str, Any] = {}
    for _ in range(repeats):
        n_raw, t = raw_iteration(big)
        raw_s = min(raw_s, t)
        out, t = offline_replay(big)
        rep_s = min(rep_s, t)
    n_msgs = int(out['bag']['message_count'])
    if n_msgs != n_raw:
        print(f'message counts differ: replay {n_msgs}, rosbags {n_raw}', file=sys.stderr)
    raw_rate = n_raw / raw_s
    rep_rate = n_msgs / rep_s
    print(f'raw rosbags: {n_raw} messages in {raw_s:.2f} s -> {raw_rate:.3g}/s; replay: '
          f'{rep_s:.2f} s -> {rep_rate:.3g}/s; {out["cycles"]} cycles', file=sys.stderr)
    result: dict[str, Any] = {
        'raw_samples_per_s': raw_rate, 'replay_samples_per_s': rep_rate,
        'ratio': rep_rate / raw_rate, 'node_samples_per_s': None,
        'rss_10_mb': None, 'rss_1500_mb': None,
        'messages': n_msgs, 'flights': n_big, 'replay_cycles': out['cycles'],
        'raw_seconds': raw_s, 'replay_seconds': rep_s,
        'replay_rejected_samples': out.get('rejected_samples'),
    }
    ok = out['cycles'] == n_big and n_msgs == n_raw
    if not args.no_node:
        small = ensure_bag(work, n_small)
        node_bag = ensure_bag(work, n_node)
        small_msgs = offline_replay(small)[0]['bag']['message_count']
        node_msgs = offline_replay(node_bag)[0]['bag']['message_count']
        ns = node_replay(small, work, args.domain_id)
        nb = node_replay(node_bag, work, args.domain_id, rss_at_cycle=n_small)
        dt = nb['wall_s'] - ns['wall_s']
        node_rate = (node_msgs - small_msgs) / dt if dt > 0 else None
        # Keys keep their issue names (10 / 1500 flights); the flights used are listed.
        r_a, r_b = nb['rss_at_cycle_mb'], nb['rss_end_mb']
        growth = r_b / r_a - 1.0 if r_a and r_b else None
        result.update({
            'node_samples_per_s': node_rate, 'rss_10_mb': r_a, 'rss_1500_mb': r_b,
            'rss_growth': growth, 'node_peak_rss_mb': nb['peak_rss_mb'],
            'node_small': ns, 'node_big': nb, 'node_small_flights': n_small,
            'node_big_flights': n_node,
        })
        print(f'node: {ns["wall_s"]:.1f} s ({n_small} flights) and {nb["wall_s"]:.1f} s '
              f'({n_node} flights) -> {node_rate and f"{node_rate:.3g}"}/s; RSS after '
              f'{n_small} flights {r_a} MB, after {n_node} {r_b} MB, peak '
              f'{nb["peak_rss_mb"]} MB', file=sys.stderr)
        ok = ok and ns['exit'] == 0 and nb['exit'] == 0 and nb['cycles'] == n_node
        result['rss_within_10pct'] = bool(growth is not None and growth <= RSS_TOLERANCE)
    result['meets_ratio_target'] = bool(result['ratio'] >= TARGET_RATIO)
    result['consistent'] = bool(ok)
    result['quick'] = bool(args.quick)
    print(json.dumps(result))
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())

#!/usr/bin/env python3
"""Messages per second of the offline and node bag replay vs rosbags' raw iteration and vs
a baseline tree, all in one run.

Issues 6 (item 4), 10 (item 2), 13 (item 1) and 22 (item 1: the replay no slower after
the streaming rules moved into ``core/streaming/rules.py``). On a one-engine-year bag at
1 Hz (1,500 Marrakech return flights from ``hpcfoul make-bag``, 14 M messages), in the
same run:

- raw: rosbags ``AnyReader`` over every connection of the bag, each message
  deserialised (``reader.deserialize``): the floor any Python bag consumer pays;
- per-sample: :func:`hpcfoul_ros.bag.iter_bag_samples` through
  :meth:`EngineTracker.submit` one message at a time (the live node's path; Layer 1
  buffered and evaluated per flight by the one vectorised dose-rate function);
- submit: the same samples read into blocks of 200,000 first, only the
  :meth:`EngineTracker.submit` calls timed (the tracker's own cost, without bag decoding);
- columnar: :func:`hpcfoul_ros.bag.columns.iter_bag_columns` chunks through
  :meth:`EngineTracker.submit_chunk` (same numbers, checked here: cycles, rejected
  samples and the doses to 1e-12);
- chunks: the same chunks decoded 20 at a time first, only the
  :meth:`EngineTracker.submit_chunk` calls timed (the columnar rules' own cost, without
  bag decoding: the code issue 22 item 1 changed);
- replay: the ``hpcfoul replay BAG`` command path in-process (bag identity digest, the
  full framing check, decoding, Layers 1-4, the JSON summary), i.e. all layers;
- node: ``fouling_node -p bag:=BAG`` as a subprocess (rclpy, diagnostics published as it
  goes, state file), on a 10-flight and the 1,500-flight bag, this tree only. Its rate is
  the differential (messages_big - messages_small) / (wall_big - wall_small), so process
  start-up and the 0.5 s latch wait cancel;
- RSS: the node and ``hpcfoul replay --state-file`` (both checkpoint the state file at
  every touchdown) are followed while they run: RSS (/proc VmRSS) once the state shows
  cycle 10, at the end (steady state) and the peak (VmHWM).

Baseline: ``--baseline REV`` (default ``764902d~1``, the tree just before
``core/streaming/rules.py``) is extracted with ``git archive`` into a temporary directory
(:mod:`baseline_tree`). The raw, per-sample, submit, columnar, chunks and replay paths run in a
fresh process per tree and repeat, interleaved (now, baseline, now, baseline, ...,
``--repeat N`` pairs); the best time of each is kept and the ratio now/baseline of the
rates printed per path. Both trees must give the same cycles, rejections, gaps, samples
and flight doses (to 1e-12).

Samples = bag messages on the input topics (one message is one sample of one signal);
every path sees the same messages. Bags are generated once into ``--work-dir`` and reused
while their parameters match.

Usage: ``python bench/bench_replay.py [--quick] [--no-node] [--repeat N] [--baseline REV]``;
the last line of stdout is one JSON object.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import itertools
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

TARGET_RATE = 3e6  # issue 13: offline replay >= 3e6 messages/s
TARGET_RATIO = 10.0  # issue 13: offline replay >= 10x rosbags' raw iteration
TARGET_NODE_RATE = 1e6  # issue 13: node bag replay >= 1e6 messages/s
RSS_TOLERANCE = 0.10  # issue 6: RSS after 1,500 flights within 10 % of RSS after 10
PEAK_TOLERANCE = 1.3  # issue 13: peak RSS within 1.3x of the steady state
MAKE_BAG = ['--airport', 'RAK', '--start', '2025-01-01', '--rate', '1']


def ensure_bag(work: Path, flights: int) -> Path:
    """A rosbag2 directory of ``flights`` RAK return flights at 1 Hz (generated once)."""
    from hpcfoul_ros.cli.main import main as hpcfoul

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


def _clock() -> tuple[float, float]:
    """(wall, CPU of this process) [s]: subtract two readings for an interval."""
    return time.perf_counter(), time.process_time()


def _since(start: tuple[float, float]) -> tuple[float, float]:
    now = _clock()
    return now[0] - start[0], now[1] - start[1]


def raw_iteration(bag: Path) -> tuple[int, tuple[float, float]]:
    """Messages and (wall, CPU) seconds for rosbags AnyReader + deserialize over the bag."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    t = _clock()
    n = 0
    with AnyReader([bag], default_typestore=store) as reader:
        deserialize = reader.deserialize
        for conn, _stamp, raw in reader.messages(connections=reader.connections):
            deserialize(raw, conn.msgtype)
            n += 1
    return n, _since(t)


def _tracker() -> Any:
    from hpcfoul_ros.core.chain.engine_flow import SurrogateMassFlow
    from hpcfoul_ros.core.chain.environment import default_environments
    from hpcfoul_ros.core.chain.flight_profile import default_flight_profile
    from hpcfoul_ros.core.chain.parameters import default_engine
    from hpcfoul_ros.core.streaming.tracker import EngineTracker, TrackerConfig

    engine = default_engine()
    return EngineTracker(engine, default_environments(), default_flight_profile(),
                         SurrogateMassFlow(engine.mass_flow), TrackerConfig())


def per_sample_replay(bag: Path) -> tuple[Any, int, tuple[float, float]]:
    """Every sample through ``EngineTracker.submit``; (tracker, messages, (wall, CPU) s)."""
    from hpcfoul_ros.bag import iter_bag_samples

    tracker = _tracker()
    t = _clock()
    submit = tracker.submit
    n = 0
    for topic, stamp, value in iter_bag_samples(bag):
        submit(topic, stamp, value)
        n += 1
    tracker.to_dict()
    return tracker, n, _since(t)


def submit_only(bag: Path, block: int = 200_000) -> tuple[Any, int, tuple[float, float]]:
    """``EngineTracker.submit`` alone: samples read ``block`` at a time, only the calls
    (and the final flush) timed; (tracker, messages, (wall, CPU) s)."""
    from hpcfoul_ros.bag import iter_bag_samples

    tracker = _tracker()
    submit = tracker.submit
    samples = iter_bag_samples(bag)
    n, wall, cpu = 0, 0.0, 0.0
    while rows := list(itertools.islice(samples, block)):
        t = _clock()
        for topic, stamp, value in rows:
            submit(topic, stamp, value)
        dt = _since(t)
        wall, cpu, n = wall + dt[0], cpu + dt[1], n + len(rows)
    t = _clock()
    tracker.to_dict()
    dt = _since(t)
    return tracker, n, (wall + dt[0], cpu + dt[1])


def columnar_replay(bag: Path) -> tuple[Any, int, tuple[float, float]]:
    """Chunks of columns through ``EngineTracker.submit_chunk``; (tracker, messages,
    (wall, CPU) s)."""
    from hpcfoul_ros.bag.columns import iter_bag_columns

    tracker = _tracker()
    t = _clock()
    n = 0
    for chunk in iter_bag_columns(bag):
        n += len(chunk)
        for _ in tracker.submit_chunk(chunk):
            pass
    tracker.to_dict()
    return tracker, n, _since(t)


def chunks_only(bag: Path, block: int = 20) -> tuple[Any, int, tuple[float, float]]:
    """``EngineTracker.submit_chunk`` alone: chunks decoded ``block`` at a time, only the
    calls (and the final state read) timed; (tracker, messages, (wall, CPU) s)."""
    from hpcfoul_ros.bag.columns import iter_bag_columns

    tracker = _tracker()
    chunks = iter_bag_columns(bag)
    n, wall, cpu = 0, 0.0, 0.0
    while batch := list(itertools.islice(chunks, block)):
        t = _clock()
        for chunk in batch:
            for _ in tracker.submit_chunk(chunk):
                pass
        dt = _since(t)
        wall, cpu, n = wall + dt[0], cpu + dt[1], n + sum(len(c) for c in batch)
    t = _clock()
    tracker.to_dict()
    dt = _since(t)
    return tracker, n, (wall + dt[0], cpu + dt[1])


def numbers(tracker: Any) -> dict[str, Any]:
    """What two runs must agree on: counters and every flight dose [mg]."""
    d = tracker.to_dict()
    return {'cycles': d['engine_state']['cycles'], 'rejected': d['rejected_samples'],
            'gaps': d['gaps'], 'samples': d['samples'],
            'doses_mg': [f['dose_mg'] for f in d['flights']] + [d['flight_dose_mg']]}


def same_numbers(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Cycles, rejections, gaps, samples equal and every flight dose equal to 1e-12
    (issue 13); ``a`` and ``b`` are :func:`numbers` results."""
    if any(a[k] != b[k] for k in ('cycles', 'rejected', 'gaps', 'samples')) or \
            len(a['doses_mg']) != len(b['doses_mg']):
        return False
    return all(abs(x - y) <= 1e-12 * abs(x) for x, y in zip(a['doses_mg'], b['doses_mg']))


def offline_replay(bag: Path) -> tuple[dict[str, Any], tuple[float, float]]:
    """The ``hpcfoul replay BAG`` command path in-process; (its JSON object, (wall, CPU) s)."""
    from hpcfoul_ros.cli.main import build_parser

    args = build_parser().parse_args(['replay', str(bag), '--json'])
    t = _clock()
    out = args.func(args)
    json.dumps(out, default=str)  # the command prints this
    return out, _since(t)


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
    """``fouling_node -p bag:=BAG`` in a subprocess: wall time, exit status, RSS."""
    state = work / f'{bag.name}.state.json'
    cmd = [sys.executable, '-m', 'hpcfoul_ros.ros.fouling_node', '--ros-args', '-p', f'bag:={bag}',
           '-p', f'state_file:={state}', '-p', 'engine_id:=bench']
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env.pop('ROS_STATIC_PEERS', None)
    env['RCUTILS_LOGGING_BUFFERED_STREAM'] = '0'
    env['PYTHONUNBUFFERED'] = '1'
    return follow_process(cmd, env, state, work / f'{bag.name}.node.log', rss_at_cycle, poll_s)


def cli_replay(bag: Path, work: Path, rss_at_cycle: int = 0,
               poll_s: float = 0.05) -> dict[str, Any]:
    """``hpcfoul replay BAG --state-file S`` in a subprocess: wall time, exit status, RSS."""
    state = work / f'{bag.name}.cli.state.json'
    cmd = [sys.executable, '-m', 'hpcfoul_ros.cli', 'replay', str(bag), '--state-file',
           str(state), '--json']
    return follow_process(cmd, dict(os.environ), state, work / f'{bag.name}.cli.log',
                          rss_at_cycle, poll_s)


def follow_process(cmd: list[str], env: dict[str, str], state: Path, log: Path,
                   rss_at_cycle: int, poll_s: float) -> dict[str, Any]:
    """Run ``cmd`` and follow it: wall time, exit status, RSS at a cycle, at the end, peak.

    The state file (checkpointed at every touchdown) is followed while it runs:
    ``rss_at_cycle_mb`` is its RSS once the file shows cycle ``rss_at_cycle``,
    ``rss_end_mb`` its RSS at the last poll before exit, ``peak_rss_mb`` its VmHWM then.
    (``ru_maxrss`` of the child is not used: on Linux it includes the parent's pages at
    fork time.)
    """
    state.unlink(missing_ok=True)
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
            try:  # the state file is checkpointed at every touchdown (atomic rename)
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


def _rss_summary(run: dict[str, Any]) -> dict[str, Any]:
    r_a, r_b, peak = run['rss_at_cycle_mb'], run['rss_end_mb'], run['peak_rss_mb']
    growth = r_b / r_a - 1.0 if r_a and r_b else None
    ratio = peak / r_b if peak and r_b else None
    return {'rss_10_mb': r_a, 'rss_end_mb': r_b, 'peak_rss_mb': peak, 'rss_growth': growth,
            'peak_over_steady': ratio,
            'rss_flat': bool(growth is not None and growth <= RSS_TOLERANCE),
            'peak_within_1_3x': bool(ratio is not None and ratio <= PEAK_TOLERANCE)}


def _find_cycles(data: Any) -> int | None:
    if isinstance(data, dict):
        if isinstance(data.get('cycles'), int):
            return data['cycles']
        for v in data.values():
            got = _find_cycles(v)
            if got is not None:
                return got
    return None


PATHS = ('raw', 'per_sample', 'submit', 'columnar', 'chunks', 'replay')


def child(bag: Path, paths: list[str]) -> dict[str, Any]:
    """One measurement process (``--child``): the given paths on the tree on PYTHONPATH."""
    import hpcfoul_ros

    res: dict[str, Any] = {'tree': str(Path(hpcfoul_ros.__file__).parents[1])}
    ref = None
    for name in paths:
        if name == 'raw':
            n, t = raw_iteration(bag)
        elif name == 'replay':
            out, t = offline_replay(bag)
            n = int(out['bag']['message_count'])
            res['replay_cycles'] = out['cycles']
            res['replay_rejected_samples'] = out.get('rejected_samples')
        else:
            run = {'per_sample': per_sample_replay, 'submit': submit_only,
                   'columnar': columnar_replay, 'chunks': chunks_only}[name]
            tracker, n, t = run(bag)
            got = numbers(tracker)
            del tracker
            if ref is None:
                ref = res['numbers'] = got
            res.setdefault('consistent', True)
            res['consistent'] = res['consistent'] and same_numbers(ref, got)
        res[name] = {'seconds': t[0], 'messages': n, 'cpu_seconds': t[1]}
    return res


def compare(big: Path, repeat: int, baseline_rev: str | None) -> dict[str, Any]:
    """The in-process paths in fresh processes, interleaved now / baseline, best kept."""
    import shutil

    from baseline_tree import ROOT, commit_of, extract_tree, run_json

    script = str(Path(__file__).resolve())
    trees = {'now': ROOT}
    tmp = None
    if baseline_rev:
        tmp = Path(tempfile.mkdtemp(prefix='bench-replay-'))
        trees['baseline'] = extract_tree(baseline_rev, tmp / 'baseline')
    runs: dict[str, list[dict[str, Any]]] = {k: [] for k in trees}
    raw: list[dict[str, Any]] = []
    tracked = ','.join(p for p in PATHS if p != 'raw')
    try:
        for r in range(repeat):
            raw.append(run_json(ROOT, [script, '--child', str(big), '--paths', 'raw'])['raw'])
            for name, tree in trees.items():
                t = time.perf_counter()
                runs[name].append(run_json(tree, [script, '--child', str(big),
                                                  '--paths', tracked]))
                print(f'  repeat {r + 1}/{repeat} {name}: {time.perf_counter() - t:.1f} s, '
                      f'load {os.getloadavg()[0]:.2f}', file=sys.stderr)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    for x, y in zip(runs['now'], raw):
        x['raw'] = y
    res: dict[str, Any] = {}
    for name, rs in runs.items():
        best = {p: min(x[p]['seconds'] for x in rs) for p in PATHS if p in rs[0]}
        cpu = {p: min(x[p]['cpu_seconds'] for x in rs) for p in best}
        msgs = {p: rs[0][p]['messages'] for p in best}
        res[name] = {'seconds': best, 'cpu_seconds': cpu, 'messages': msgs,
                     'rate': {p: msgs[p] / best[p] for p in best},
                     'cpu_rate': {p: msgs[p] / cpu[p] for p in best},
                     'numbers': rs[0]['numbers'],
                     'consistent': all(x['consistent'] and same_numbers(rs[0]['numbers'],
                                                                        x['numbers'])
                                       for x in rs),
                     'replay_cycles': rs[0]['replay_cycles'],
                     'replay_rejected_samples': rs[0]['replay_rejected_samples']}
    if baseline_rev:
        res['baseline']['rev'] = baseline_rev
        res['baseline']['commit'] = commit_of(baseline_rev)
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument('--quick', action='store_true',
                    help='short run: 20-flight bag, node on 2 and 6 flights')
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
    ap.add_argument('--repeat', '--repeats', dest='repeat', type=int, default=None,
                    help='interleaved now/baseline pairs of the in-process paths, best kept '
                         '(default 2, quick 3)')
    ap.add_argument('--baseline', default='764902d~1',
                    help='git revision to compare with (default 764902d~1: before '
                         'core/streaming/rules.py); "" for none')
    ap.add_argument('--child', metavar='BAG', help=argparse.SUPPRESS)
    ap.add_argument('--paths', default=','.join(PATHS), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(child(Path(args.child), args.paths.split(','))))
        return 0
    n_big = args.flights or (20 if args.quick else 1500)
    n_small = args.small_flights or (2 if args.quick else 10)
    n_node = args.node_flights or (6 if args.quick else n_big)
    work = Path(args.work_dir)
    work.mkdir(parents=True, exist_ok=True)
    big = ensure_bag(work, n_big)

    repeat = args.repeat or (3 if args.quick else 2)
    t_start, load_start = time.time(), os.getloadavg()[0]
    cmp = compare(big, repeat, args.baseline or None)
    now = cmp['now']
    rate = now['rate']
    n_msgs, n_raw = now['messages']['replay'], now['messages']['raw']
    if n_msgs != n_raw:
        print(f'message counts differ: replay {n_msgs}, rosbags {n_raw}', file=sys.stderr)
    print(f'raw rosbags {rate["raw"]:.3g}/s; per-sample {rate["per_sample"]:.3g}/s; submit '
          f'alone {rate["submit"]:.3g}/s; columnar {rate["columnar"]:.3g}/s (chunks alone '
          f'{rate["chunks"]:.3g}/s); hpcfoul replay '
          f'{rate["replay"]:.3g}/s ({rate["replay"] / rate["raw"]:.1f}x raw); '
          f'{now["replay_cycles"]} cycles', file=sys.stderr)
    result: dict[str, Any] = {
        'raw_samples_per_s': rate['raw'], 'per_sample_samples_per_s': rate['per_sample'],
        'submit_samples_per_s': rate['submit'],
        'columnar_samples_per_s': rate['columnar'], 'chunks_samples_per_s': rate['chunks'],
        'replay_samples_per_s': rate['replay'],
        'ratio': rate['replay'] / rate['raw'],
        'columnar_ratio': rate['columnar'] / rate['raw'],
        'replay_vs_per_sample': rate['replay'] / rate['per_sample'],
        'node_samples_per_s': None, 'messages': n_msgs, 'flights': n_big,
        'replay_cycles': now['replay_cycles'], 'seconds': now['seconds'],
        'replay_rejected_samples': now['replay_rejected_samples'],
        'columnar_equals_per_sample': bool(now['consistent']), 'repeat': repeat,
    }
    ok = now['replay_cycles'] == n_big and n_msgs == n_raw and now['consistent']
    if 'baseline' in cmp:
        base = cmp['baseline']
        ratios = {p: rate[p] / base['rate'][p] for p in base['rate']}
        cpu_ratios = {p: now['cpu_rate'][p] / base['cpu_rate'][p] for p in base['rate']}
        same = bool(base['consistent'] and same_numbers(now['numbers'], base['numbers']))
        result.update({'baseline_rev': base['rev'], 'baseline_commit': base['commit'],
                       'baseline_samples_per_s': base['rate'],
                       'baseline_seconds': base['seconds'],
                       'now_over_baseline': ratios, 'now_over_baseline_cpu': cpu_ratios,
                       'cpu_seconds': now['cpu_seconds'],
                       'baseline_cpu_seconds': base['cpu_seconds'],
                       'same_numbers_as_baseline': same})
        for p, x in ratios.items():
            print(f'  {p:<10} now {rate[p]:.4g}/s  baseline {base["rate"][p]:.4g}/s  '
                  f'now/baseline {x:.3f} (CPU time: {cpu_ratios[p]:.3f})', file=sys.stderr)
        print(f'  same numbers as {base["rev"]} ({base["commit"]}): {same}', file=sys.stderr)
        ok = ok and same
    if not args.no_node:
        small = ensure_bag(work, n_small)
        node_bag = ensure_bag(work, n_node)
        small_msgs = offline_replay(small)[0]['bag']['message_count']
        node_msgs = offline_replay(node_bag)[0]['bag']['message_count']
        ns = node_replay(small, work, args.domain_id)
        nb = node_replay(node_bag, work, args.domain_id, rss_at_cycle=n_small)
        cb = cli_replay(node_bag, work, rss_at_cycle=n_small)
        dt = nb['wall_s'] - ns['wall_s']
        node_rate = (node_msgs - small_msgs) / dt if dt > 0 else None
        node_rss, cli_rss = _rss_summary(nb), _rss_summary(cb)
        result.update({
            'node_samples_per_s': node_rate, 'node_rss': node_rss, 'cli_rss': cli_rss,
            'rss_10_mb': node_rss['rss_10_mb'], 'rss_1500_mb': node_rss['rss_end_mb'],
            'node_peak_rss_mb': node_rss['peak_rss_mb'], 'node_small': ns, 'node_big': nb,
            'cli_big': cb, 'node_small_flights': n_small, 'node_big_flights': n_node,
            'meets_node_rate_target': bool(node_rate and node_rate >= TARGET_NODE_RATE),
        })
        for name, run, rss in (('node', nb, node_rss), ('hpcfoul replay', cb, cli_rss)):
            over = rss['peak_over_steady']
            print(f'{name}: {run["wall_s"]:.1f} s ({n_node} flights); RSS after {n_small} '
                  f'flights {rss["rss_10_mb"]} MB, at the end {rss["rss_end_mb"]} MB, peak '
                  f'{rss["peak_rss_mb"]} MB ({over and round(over, 2)}x)', file=sys.stderr)
        print(f'node rate {node_rate and f"{node_rate:.3g}"}/s', file=sys.stderr)
        ok = ok and ns['exit'] == 0 and nb['exit'] == 0 and cb['exit'] == 0 \
            and nb['cycles'] == n_node and cb['cycles'] == n_node
    result['meets_rate_target'] = bool(rate['replay'] >= TARGET_RATE)
    result['meets_ratio_target'] = bool(result['ratio'] >= TARGET_RATIO)
    result['consistent'] = bool(ok)
    result['quick'] = bool(args.quick)
    result['started_utc'] = time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime(t_start))
    result['wall_s'] = time.time() - t_start
    result['load_start_end'] = [load_start, os.getloadavg()[0]]
    print(json.dumps(result))
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())

#!/usr/bin/env python3
"""The flight-bag block writer against rosbags' Writer message by message: same bytes,
CPU time of each, in one run.

Issue 21 item 6 routed every bag write through the block MCAP writer of
:mod:`hpcfoul_ros.bag.writer` (records, chunks and indexes built on numpy arrays). This
bench writes N RAK return flights at 1 Hz from 2025-01-01 (the streams ``hpcfoul make-bag``
synthesises; default 20 flights, ~190,000 messages) three ways, interleaved,
``--repeat`` times each, in this process:

- rosbags: :class:`rosbags.rosbag2.Writer` with its MCAP storage, one ``write`` per
  message of ``streams.messages()``, the payloads from the project's CDR encoders
  (``test/rosbags_reference.py``, the reference test_bag_io compares bytes with);
- samples: :meth:`hpcfoul_ros.bag.FlightBagWriter.write_samples` of the same message list
  (``(topic, stamp, value)`` tuples, as a recorder or converter holds them);
- streams: :meth:`~hpcfoul_ros.bag.FlightBagWriter.write_streams` of the streams (the
  ``make-bag`` and ``import`` path, no per-message Python object).

All three directories must hold the same ``metadata.yaml`` and ``.mcap`` bytes. Printed:
best CPU and wall seconds of each, messages/s and the ratios rosbags/samples and
rosbags/streams; ``--compress`` uses zstd storage compression for all. The last stdout
line is one JSON object.

Usage: ``python bench/bench_writer.py [--flights N] [--repeat N] [--compress]``.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # test.rosbags_reference


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--flights', type=int, default=20, help='RAK return flights (default 20)')
    ap.add_argument('--repeat', type=int, default=3, help='writes of each way, best kept')
    ap.add_argument('--compress', action='store_true', help='zstd storage compression')
    args = ap.parse_args(argv)

    from hpcfoul_ros.bag import DEFAULT_TOPIC_MAP, FlightBagWriter
    from hpcfoul_ros.core.chain.environment import default_environments
    from hpcfoul_ros.core.chain.flight_profile import default_flight_profile
    from hpcfoul_ros.core.data.flight_synthesis import parse_start, synthesize_flights
    from test.rosbags_reference import rosbags_message_by_message

    streams = synthesize_flights(default_flight_profile(), default_environments(), 'RAK',
                                 parse_start('2025-01-01'), args.flights)
    messages = list(streams.messages())
    names = dict(DEFAULT_TOPIC_MAP)

    def rosbags(path: Path) -> None:
        rosbags_message_by_message(path, messages, names, args.compress)

    def samples(path: Path) -> None:
        with FlightBagWriter(path, compress=args.compress) as w:
            w.write_samples(iter(messages), names)

    def whole_streams(path: Path) -> None:
        with FlightBagWriter(path, compress=args.compress) as w:
            w.write_streams(streams)

    ways = {'rosbags': rosbags, 'samples': samples, 'streams': whole_streams}
    best = {k: (float('inf'), float('inf')) for k in ways}
    tmp = Path(tempfile.mkdtemp(prefix='bench-writer-'))
    try:
        same = True
        for r in range(args.repeat):
            for name, write in ways.items():
                out = tmp / name / 'bag'  # one name: metadata.yaml names the .mcap
                shutil.rmtree(out.parent, ignore_errors=True)
                out.parent.mkdir()
                t0, c0 = time.perf_counter(), time.process_time()
                write(out)
                wall, cpu = time.perf_counter() - t0, time.process_time() - c0
                best[name] = (min(best[name][0], cpu), min(best[name][1], wall))
                print(f'  repeat {r + 1}/{args.repeat} {name}: CPU {cpu:.2f} s', file=sys.stderr)
            for way in ('samples', 'streams'):
                for f in ('metadata.yaml', 'bag.mcap'):
                    same = same and ((tmp / 'rosbags' / 'bag' / f).read_bytes()
                                     == (tmp / way / 'bag' / f).read_bytes())
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    n = len(messages)
    cpu = {k: v[0] for k, v in best.items()}
    ratio = {k: cpu['rosbags'] / cpu[k] for k in ('samples', 'streams')}
    print(f'{n} messages ({args.flights} flights{", zstd" if args.compress else ""}), CPU: '
          f'rosbags message by message {cpu["rosbags"]:.2f} s ({n / cpu["rosbags"]:.3g}/s); '
          f'write_samples {cpu["samples"]:.3f} s ({ratio["samples"]:.1f}x); write_streams '
          f'{cpu["streams"]:.3f} s ({ratio["streams"]:.1f}x); same bytes: {same}',
          file=sys.stderr)
    print(json.dumps({'messages': n, 'flights': args.flights, 'compress': args.compress,
                      'repeat': args.repeat, 'cpu_s': cpu,
                      'wall_s': {k: v[1] for k, v in best.items()},
                      'rosbags_over': ratio, 'same_bytes': same}))
    return 0 if same else 1


if __name__ == '__main__':
    raise SystemExit(main())

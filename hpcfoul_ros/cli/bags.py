"""``hpcfoul`` flight-bag commands: ``make-bag``, ``replay``, ``regen-sample-bags``.

``make-bag`` writes synthetic flights (:mod:`hpcfoul_ros.core.data.flight_synthesis`) to a
rosbag2 bag; ``replay`` is the offline twin of the node's bag replay: the same replay driver
(:mod:`hpcfoul_ros.bag.replay`) feeds the bag's samples through the same
:class:`~hpcfoul_ros.core.streaming.tracker.EngineTracker` as the live node, without a ROS
graph, and the final state is printed with the keys of docs/design.md s.5. ``replay --table
FILE`` replays a recorded trajectory or table file instead
(:func:`hpcfoul_ros.cli.flightdata.cmd_replay_table`).
"""

from __future__ import annotations

import argparse
import datetime as _dt
import shutil
from pathlib import Path
from typing import Any

from ..bag import (
    DEFAULT_TOPIC_MAP,
    FlightBagWriter,
    single_mcap,
)
from ..bag.bag_replay import replay_bag
from ..bag.flight_files import bag_marks
from ..core.chain.environment import SEASONS, season_from_stamp_ns
from ..core.data.flight_synthesis import FlightStreams, parse_start, synthesize_flights
from ..core.errors import HpcFoulError
from ..core.model_setup import ModelSetup
from .common import setup_options

__all__ = ['SAMPLE_BAGS', 'register', 'write_flight_bag']

#: The shipped sample bags in ``bags/`` (name -> make-bag settings), see docs/bags.md.
SAMPLE_BAGS: dict[str, dict[str, Any]] = {
    'rak_jja_day': {'airport': 'RAK', 'start': '2026-07-01T05:00:00Z', 'flights': 4,
                    'compress': True},
    'pek_mam_flight': {'airport': 'PEK', 'start': '2026-04-15T06:00:00Z', 'flights': 1,
                       'compress': True},
    'lpa_djf_flight': {'airport': 'LPA', 'start': '2026-01-15T08:00:00Z', 'flights': 1,
                       'compress': True},
    'rak_lpa_son_noisy': {'route': ('RAK', 'LPA'), 'start': '2026-10-10T06:00:00Z',
                          'flights': 2, 'noise': 1.0, 'dropout': 0.01, 'noise_seed': 7,
                          'compress': True},
}


def _iso(stamp_ns: int) -> str:
    return _dt.datetime.fromtimestamp(stamp_ns / 1e9, tz=_dt.UTC).isoformat()


def write_flight_bag(streams: FlightStreams, out: str | Path, *, single_file: bool = False,
                     compress: bool = False, custom_data: dict[str, str] | None = None) -> Path:
    """Write ``streams`` as a rosbag2 directory (or one ``.mcap`` file); return its path.

    ``compress``: zstd-compressed MCAP chunks; ``custom_data``: string pairs for
    ``metadata.yaml`` (e.g. where the samples came from).
    """
    out = Path(out)

    def write(bag_dir: Path) -> None:
        with FlightBagWriter(bag_dir, compress=compress) as w:
            for key, value in (custom_data or {}).items():
                w.set_custom_data(key, value)
            w.write_streams(streams)

    if single_file:
        if out.suffix != '.mcap':
            out = out.with_name(out.name + '.mcap')
        single_mcap(write, out)
    else:
        write(out)
    return out


def _route(text: str | None) -> tuple[str, str] | None:
    if text is None:
        return None
    parts = text.split(':')
    if len(parts) != 2 or not all(parts):
        raise HpcFoulError(f'--route: {text!r} is not ORIGIN:DESTINATION (e.g. RAK:LPA)')
    return parts[0], parts[1]


def _make(setup: Any, *, airport: str | None, start: str, flights: int, out: str | Path,
          rate: float = 1.0, route: tuple[str, str] | None = None, noise: float = 0.0,
          dropout: float = 0.0, noise_seed: int | None = None, flights_per_day: float = 4.0,
          parked_period: float = 0.0, mach: bool = True, airport_topic: bool = True,
          single_mcap_file: bool = False, compress: bool = False) -> dict[str, Any]:
    streams = synthesize_flights(
        setup.profile, setup.environments, airport, parse_start(start), flights, rate_hz=rate,
        route=route, flights_per_day=flights_per_day, parked_period_s=parked_period,
        noise=noise, dropout=dropout, noise_seed=noise_seed, include_mach=mach,
        include_airport=airport_topic)
    path = write_flight_bag(streams, out, single_file=single_mcap_file, compress=compress)
    first = streams.flights[0]
    return {'out': str(path), 'messages': streams.message_count,
            'topics': {t: len(s) for t, s in streams.topics.items()},
            'flights': [{'index': f.index, 'origin': f.origin, 'destination': f.destination,
                         'departure': _iso(f.departure_ns), 'departure_ns': f.departure_ns,
                         'touchdown_ns': f.touchdown_ns, 'end_ns': f.end_ns}
                        for f in streams.flights],
            'season': season_from_stamp_ns(first.departure_ns), 'rate_hz': rate}


def cmd_make_bag(args: argparse.Namespace) -> dict[str, Any]:

    route = _route(args.route)
    if route is None and not args.airport:
        raise HpcFoulError('make-bag: give --airport CODE or --route ORIGIN:DESTINATION')
    setup = ModelSetup.load(**setup_options(args))
    out = _make(setup, airport=args.airport, start=args.start, flights=args.flights,
                out=args.out, rate=args.rate, route=route, noise=args.noise,
                dropout=args.dropout, noise_seed=args.noise_seed,
                flights_per_day=args.flights_per_day, parked_period=args.parked_period,
                mach=not args.no_mach, airport_topic=not args.no_airport_topic,
                single_mcap_file=args.single_mcap, compress=args.compress)
    if not args.json:
        print(f'wrote {out["out"]}: {len(out["flights"])} flight(s), {out["messages"]} messages '
              f'({", ".join(f"{k} {v}" for k, v in out["topics"].items())}), season '
              f'{out["season"]}')
    return out


def cmd_regen(args: argparse.Namespace) -> dict[str, Any]:

    setup = ModelSetup.load(**setup_options(args))
    out_dir = Path(args.out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    done = {}
    for name, spec in SAMPLE_BAGS.items():
        target = out_dir / name
        if target.exists():
            if not args.force:
                raise HpcFoulError(f'{target}: exists; pass --force to regenerate the sample '
                                   'bags')
            if not (target / 'metadata.yaml').is_file():
                raise HpcFoulError(f'{target}: exists and is not a rosbag2 directory; not '
                                   'removing it')
            shutil.rmtree(target)
        kw = dict(spec)
        done[name] = _make(setup, airport=kw.pop('airport', None), out=target, **kw)
        if not args.json:
            print(f'{target}: {done[name]["messages"]} messages')
    return {'out_dir': str(out_dir), 'bags': done}


def _topic_map(args: argparse.Namespace) -> dict[str, str]:
    out = {}
    for logical in DEFAULT_TOPIC_MAP:
        out[getattr(args, f'{logical}_topic') or logical] = logical
    return out


def cmd_replay(args: argparse.Namespace) -> dict[str, Any]:
    from ..core.streaming.state_store import StateEncoder, carried_fields, load_state, save_state
    from ..core.streaming.tracker import TrackerConfig

    if args.table:
        from .flightdata import cmd_replay_table
        return cmd_replay_table(args)
    if not args.bag:
        raise HpcFoulError('replay: give a BAG (rosbag2 directory or .mcap) or --table FILE')
    if args.season not in ('auto', *SEASONS):
        raise HpcFoulError(f'--season: {args.season!r} is not auto or one of '
                           f'{", ".join(SEASONS)}')
    setup = ModelSetup.load(**setup_options(args))
    topic_map = _topic_map(args)
    kw: dict[str, Any] = {'season': args.season}
    if args.airport:
        kw['airport'] = args.airport
    if args.max_sample_gap is not None:
        kw['max_sample_gap_s'] = args.max_sample_gap
    if args.min_airborne is not None:
        kw['min_airborne_s'] = args.min_airborne
    config = TrackerConfig(**kw)
    stored = None
    engine_id = args.engine_id
    if args.state_file:
        stored = load_state(args.state_file, args.engine_id)
        if stored is not None:
            engine_id = stored.engine_id
    save = None
    kept = carried_fields(stored)  # replay owns tracker and replay; the rest goes on unchanged
    encoder = StateEncoder()  # checkpoints at every touchdown encode each flight once
    if args.state_file:
        def save(trk: Any, record: dict) -> None:
            save_state(args.state_file, engine_id or 'engine_1', trk.to_dict(), record,
                       encoder=encoder, **kept)

    run = replay_bag(args.bag, setup, config, topic_map,
                     stored.tracker if stored is not None else None,
                     stored.replay if stored is not None else None, checkpoint=save,
                     salvage=args.salvage)
    out = run.summary()
    out['bag'] = {'path': run.record['bag'], 'digest': run.record['digest'],
                  'message_count': run.record['message_count']}
    if args.salvage:
        out['salvage'] = run.salvage.to_dict()
    if args.state_file:
        save_state(args.state_file, engine_id or 'engine_1', run.tracker.to_dict(),
                   run.record, encoder=encoder, **kept)
        out['state_file'] = str(args.state_file)
        out['resumed'] = stored is not None
    marks = bag_marks(args.bag)  # an imported bag says what was estimated
    if marks:
        out.update(marks)
    if not args.json:
        print(f'{args.bag}: {out["cycles"]} cycles, eta_HPC {out["eta_hpc"]:.5f}, delta_eta '
              f'{out["delta_eta"]:.6f} (EGT margin -{out["egt_margin_loss_K"]:.2f} K, fuel '
              f'+{out["fuel_burn_increase_pct"]:.3f} %), d_overall {out["d_overall"]:.4f}, '
              f'rejected samples {out["rejected_samples"]}')
        if args.salvage:
            print(f'  {run.salvage.summary()}')
        for f in out['flights']:
            print(f'  cycle {f["cycle"]}: {f["dose_mg"]:.1f} mg, touchdown '
                  f'{_iso(f["touchdown_ns"])}')
        for s in out['stages']:
            print(f'  stage {s["stage"]}: stator {s["stator_mg_per_blade"]:.3f} mg/blade, rotor '
                  f'{s["rotor_mg_per_blade"]:.3f} mg/blade, f {s["f"]:.5f}')
        if marks and marks['n1_estimated']:
            print(f'  N1 estimated (imported from {marks["source"]}: flight-profile schedule)')
        for code, label in (marks.get('profiles') or {}).items():
            print(f'  dust profile {code}: {label}')
    return out


def register(sub: Any, common: argparse.ArgumentParser) -> None:
    """Add ``make-bag``, ``replay`` and ``regen-sample-bags`` to the ``hpcfoul`` parser."""
    from .flightdata import add_source_options

    p = sub.add_parser('make-bag', parents=[common],
                       help='write N synthetic return flights to a rosbag2 MCAP bag')
    p.set_defaults(func=cmd_make_bag)
    g = p.add_mutually_exclusive_group()
    g.add_argument('--airport', help='airport of every flight (e.g. RAK)')
    g.add_argument('--route', help='ORIGIN:DESTINATION, flights alternate (e.g. RAK:LPA)')
    p.add_argument('--start', required=True,
                   help='first departure, UTC: YYYY-MM-DD or ISO date-time (season follows)')
    p.add_argument('--flights', type=int, default=1, help='number of flights (default 1)')
    p.add_argument('--out', required=True, help='rosbag2 directory to create')
    p.add_argument('--rate', type=float, default=1.0, help='sample rate [Hz], up to 16')
    p.add_argument('--noise', type=float, default=0.0,
                   help='noise level: multiple of sigma altitude 10 m, N1 0.5 %%, Mach 0.005')
    p.add_argument('--noise-seed', type=int, default=None, help='seed of noise and dropouts')
    p.add_argument('--dropout', type=float, default=0.0,
                   help='probability that a message is dropped (0..0.9)')
    p.add_argument('--flights-per-day', type=float, default=4.0,
                   help='departures per day (default 4: one every 6 h)')
    p.add_argument('--parked-period', type=float, default=0.0,
                   help='parked heartbeat period between flights [s] (0 = none)')
    p.add_argument('--no-mach', action='store_true', help='omit the optional mach topic')
    p.add_argument('--no-airport-topic', action='store_true',
                   help='omit the optional airport topic')
    p.add_argument('--single-mcap', action='store_true',
                   help='write one .mcap file instead of a rosbag2 directory')
    p.add_argument('--compress', action='store_true', help='zstd-compressed MCAP chunks')

    p = sub.add_parser('replay', parents=[common],
                       help='offline twin of the node: replay a flight bag, print the state')
    p.set_defaults(func=cmd_replay)
    p.add_argument('bag', nargs='?', help='rosbag2 directory or .mcap file (or --table FILE)')
    p.add_argument('--state-file', help="resume from / save to the node's state file")
    p.add_argument('--salvage', action='store_true',
                   help='replay a cut-off MCAP recording (no footer/summary, e.g. after a '
                        'power loss) up to its last complete, verifiable chunk; the JSON '
                        'key salvage says what was recovered and lost')
    p.add_argument('--engine-id', default=None,
                   help='engine id of a new state file (default engine_1, as the node); '
                        'an existing file of another engine is refused')
    p.add_argument('--airport', help='airport while no airport sample is held (default RAK)')
    p.add_argument('--season', default='auto', help='auto (from the data date) or DJF/MAM/JJA/SON')
    p.add_argument('--max-sample-gap', type=float, default=None,
                   help='longest integrated interval [s] (default as the node)')
    p.add_argument('--min-airborne', type=float, default=None,
                   help='minimum airborne stint for a touchdown [s] (default as the node)')
    for logical in DEFAULT_TOPIC_MAP:
        p.add_argument(f'--{logical.replace("_", "-")}-topic', dest=f'{logical}_topic',
                       help=f'bag topic holding {logical} (default {logical})')
    p.add_argument('--table', help='replay a trajectory/table file (CSV or Parquet) directly '
                                   'instead of a bag')
    add_source_options(p, with_airport=False)

    p = sub.add_parser('regen-sample-bags', parents=[common],
                       help='regenerate the shipped sample bags (bags/)')
    p.set_defaults(func=cmd_regen)
    p.add_argument('--out-dir', default='bags', help='directory of the sample bags')
    p.add_argument('--force', action='store_true', help='replace existing sample bags')


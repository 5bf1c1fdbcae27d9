"""``hpcfoul import`` and the recorded-flight modes of other commands (docs/design.md s.9).

``import`` turns an ADS-B trajectory or a QAR/FDR table (CSV or Parquet) into a flight
bag with the node's input topics. The same loading serves three modes of commands
defined elsewhere, which call the handlers here: ``replay --table FILE``
(:func:`cmd_replay_table`, straight from the file, through the replay's tracker;
``replay`` is defined in :mod:`.bags`), ``dose --trajectory FILE``
(:func:`cmd_dose_trajectory`; :mod:`.model`) and ``routes --trajectories DIR``
(:func:`cmd_routes_trajectories`; :mod:`.research`): per-flight Layer 1 doses of recorded
flights instead of the generic profile, and a figure comparing them. Those commands add
the file options with :func:`add_source_options`. See docs/flightdata.md.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..bag.flight_files import FLIGHT_FILE_SUFFIXES, bag_custom_data
from ..bag.flight_import import FORMATS, FlightData, load_flight_data
from ..core.chain.environment import SEASONS
from ..core.data.flight_series import DEFAULT_RADIUS_KM, FlightSeries, series_doses
from ..core.errors import HpcFoulError
from ..core.model_setup import ModelSetup
from ..core.units import MG_PER_KG
from .bags import _iso
from .common import setup_options

__all__ = ['add_source_options', 'cmd_dose_trajectory', 'cmd_replay_table',
           'cmd_routes_trajectories', 'load_series', 'register', 'series_summary']

TRAJECTORY_SUFFIXES = FLIGHT_FILE_SUFFIXES


def load_data(path: str | Path, ctx: Any, *, single: bool = True,
              **kw: Any) -> FlightData:
    """The node input signals of every aircraft in a file, with the environments they use."""
    return load_flight_data(path, environments=ctx.environments, profile=ctx.profile,
                            single=single, **kw)


def load_series(path: str | Path, ctx: Any, *, single: bool = True,
                **kw: Any) -> list[FlightSeries]:
    """The node input signals of every aircraft in a file (one if ``single``)."""
    return load_data(path, ctx, single=single, **kw).series


def _source_kw(args: argparse.Namespace) -> dict[str, Any]:
    return {'fmt': args.format, 'airport': args.airport, 'icao24': args.icao24,
            'columns': args.columns, 'units': args.units, 'radius_km': args.airport_radius,
            'altitude_unit': args.altitude_unit}


def series_summary(series: FlightSeries) -> dict[str, Any]:
    """The docs/design.md s.9 keys of one imported series (plus detail)."""
    return {'flights': len(series.touchdowns), 'messages': series.messages(),
            'n1_estimated': series.n1_estimated, 'mach_estimated': series.mach_estimated,
            'phases_detected': series.phases_detected, 'airport': series.airports[0],
            'airports': series.airports, 'icao24': series.icao24,
            'callsign': series.callsign,
            'touchdowns_ns': [int(series.stamp_ns[i]) for i in series.touchdowns],
            'legs': series.legs, 'pending_flight': _pending(series),
            'profiles': {c: a.code if a.configured else 'default'
                         for c, a in series.airports_used.items()},
            'start': _iso(int(series.stamp_ns[0])), 'end': _iso(int(series.stamp_ns[-1])),
            **series.info}


def _pending(series: FlightSeries) -> bool:
    """Whether rows after the last touchdown hold an airborne phase (a partial flight)."""
    tail = series.phase[(series.touchdowns[-1] if series.touchdowns else 0):]
    return bool(any(p not in ('taxi_in', 'taxi_out', 'parked') for p in tail))


# ------------------------------------------------------------------- import
def _roll_line(series: FlightSeries) -> str:
    return ('  the recording ends on the landing roll: counted as a landing (touchdown '
            f'{_iso(int(series.stamp_ns[series.touchdowns[-1]]))})'
            if series.info.get('ended_on_landing_roll') and series.touchdowns else '')


def _profile_lines(profiles: dict[str, str]) -> list[str]:
    return [f'  dust profile {code}: {label}' for code, label in profiles.items()]


def _failure_lines(failures: list[dict[str, Any]]) -> list[str]:
    return [f'  not placed: {f["icao24"]} {f["start"]}..{f["end"]} ({f["rows"]} rows): '
            f'{f["why"]}' for f in failures]


def cmd_import_each(args: argparse.Namespace, ctx: Any) -> dict[str, Any]:
    """``import FILE --each-aircraft --out DIR``: one bag per aircraft placed, a fleet
    manifest of them, and the aircraft that could not be placed (the batch goes on)."""
    import csv

    from .bags import write_flight_bag

    if args.single_mcap:
        raise HpcFoulError('--each-aircraft: writes bag directories (they carry the airports '
                           'they use); drop --single-mcap')
    data = load_data(args.file, ctx, **_source_kw(args), single=False)
    root = Path(args.out)
    if root.exists() and any(root.iterdir()):
        raise HpcFoulError(f'--out {root}: exists and is not empty')
    root.mkdir(parents=True, exist_ok=True)
    bags = []
    for series in data.series:
        custom = {**bag_custom_data(series, Path(args.file).name), **data.custom_data(series)}
        path = write_flight_bag(series.streams(), root / series.icao24, compress=args.compress,
                                custom_data=custom)
        bags.append({'icao24': series.icao24, 'bag': str(path),
                     'flights': len(series.touchdowns), 'airports': series.airports,
                     'ended_on_landing_roll': bool(series.info.get('ended_on_landing_roll')),
                     'pending_flight': _pending(series)})
    manifest = root / 'manifest.csv'
    with manifest.open('w', newline='', encoding='utf-8') as fh:
        w = csv.writer(fh)
        w.writerow(['engine_serial', 'bag'])
        for b in bags:
            w.writerow([b['icao24'], Path(b['bag']).name])
    out = {'file': str(args.file), 'format': args.format, 'out': str(root),
           'manifest': str(manifest), 'aircraft': bags, 'failures': data.failures,
           'flights': sum(b['flights'] for b in bags), 'profiles': data.profiles}
    if not args.json:
        print(f'wrote {len(bags)} bag(s) under {root} ({out["flights"]} touchdown(s)), '
              f'manifest {manifest}; {len(data.failures)} aircraft not placed')
        for line in [*_profile_lines(data.profiles), *_failure_lines(data.failures)]:
            print(line)
    return out


def cmd_import(args: argparse.Namespace) -> dict[str, Any]:
    from .bags import write_flight_bag

    ctx = ModelSetup.load(**setup_options(args))
    if args.each_aircraft:
        return cmd_import_each(args, ctx)
    t0 = time.perf_counter()
    data = load_data(args.file, ctx, **_source_kw(args))
    series = data.series[0]
    t1 = time.perf_counter()
    custom = {**bag_custom_data(series, Path(args.file).name), **data.custom_data(series)}
    path = write_flight_bag(series.streams(), args.out, single_file=args.single_mcap,
                            compress=args.compress, custom_data=custom)
    t2 = time.perf_counter()
    out = {'file': str(args.file), 'format': args.format, 'out': str(path),
           **series_summary(series), 'profiles': data.profiles,
           'seconds': {'convert': t1 - t0, 'write': t2 - t1}}
    if not args.json:
        est = ' (N1 estimated from the flight-profile schedule)' if series.n1_estimated else ''
        print(f'wrote {path}: {out["messages"]} messages, {out["rows"]} rows of '
              f'{series.icao24}, {out["flights"]} touchdown(s), airports '
              f'{", ".join(series.airports)}{est}')
        for line in [_roll_line(series), *_profile_lines(data.profiles)]:
            if line:
                print(line)
        if out['pending_flight']:
            print('  the recording ends in flight: that partial flight stays pending')
    return out


# ------------------------------------------------------------------- replay --table
def cmd_replay_table(args: argparse.Namespace) -> dict[str, Any]:
    """``hpcfoul replay --table FILE``: the file's samples through the replay tracker."""
    from ..bag.bag_replay import summary
    from ..bag.replay import ReplayDriver
    from ..core.streaming.tracker import EngineTracker, TrackerConfig

    if args.bag:
        raise HpcFoulError('replay: give a BAG or --table FILE, not both')
    if args.state_file:
        raise HpcFoulError('replay --table: --state-file is for bags (import the file first)')
    ctx = ModelSetup.load(**setup_options(args))
    data = load_data(args.table, ctx, **_source_kw(args))
    series = data.series[0]
    kw: dict[str, Any] = {'season': args.season, 'airport': series.airports[0]}
    if args.max_sample_gap is not None:
        kw['max_sample_gap_s'] = args.max_sample_gap
    if args.min_airborne is not None:
        kw['min_airborne_s'] = args.min_airborne
    tracker = EngineTracker(ctx.engine, data.environments, ctx.profile, ctx.flow,
                            TrackerConfig(**kw))
    ReplayDriver(tracker, None).run(series.streams().messages())  # the one replay driver
    out = summary(tracker, operators_units=ctx.operators_units)
    out.update({'table': str(args.table), 'format': args.format,
                'n1_estimated': series.n1_estimated, 'mach_estimated': series.mach_estimated,
                'phases_detected': series.phases_detected, 'airport': series.airports[0],
                'airports': series.airports, 'messages': series.messages(),
                'profiles': data.profiles, 'import': series_summary(series)})
    if not args.json:
        est = '; N1 estimated (flight-profile schedule)' if series.n1_estimated else ''
        print(f'{args.table}: {out["cycles"]} cycles, eta_HPC {out["eta_hpc"]:.5f}, '
              f'delta_eta {out["delta_eta"]:.6f}, in-flight dose '
              f'{out["in_flight_dose_mg"]:.1f} mg{est}')
        for f in out['flights']:
            print(f'  cycle {f["cycle"]}: {f["dose_mg"]:.1f} mg, touchdown '
                  f'{_iso(f["touchdown_ns"])} {f["airport"]} {f["season"]}')
        if out['gaps']:
            print(f'  {out["gaps"]} gap(s) longer than the sample-gap limit not integrated')
        for line in [_roll_line(series), *_profile_lines(data.profiles)]:
            if line:
                print(line)
    return out


# ------------------------------------------------------------------- doses
def flight_doses(series: FlightSeries, ctx: Any, season: str = 'auto',
                 max_sample_gap_s: float | None = None, environments: Any = None,
                 ) -> dict[str, Any]:
    """Per-flight Layer 1 doses of a series (the node's rules), JSON-ready."""
    from ..core.streaming.tracker import TrackerConfig

    gap = TrackerConfig().max_sample_gap_s if max_sample_gap_s is None else max_sample_gap_s
    d = series_doses(series, ctx.engine, ctx.flow, environments or ctx.environments,
                     season=season, max_sample_gap_s=gap)
    flights = []
    for i, (dose, td, ph, s, gkg) in enumerate(zip(d.flights_mg, d.touchdown_ns, d.phases_mg,
                                                   d.seasons, d.flight_gap_dose_kg)):
        before = [g for g in series.legs if g['end_ns'] <= td]  # the flight that landed
        leg = before[-1] if before else {}
        flights.append({'flight': i + 1, 'dose_mg': dose, 'touchdown_ns': td,
                        'touchdown': _iso(td), 'season': s, 'origin': leg.get('origin'),
                        'destination': leg.get('destination'), 'phases_mg': ph,
                        'icao24': series.icao24, 'gap_dose_mg': gkg * MG_PER_KG})
    return {'icao24': series.icao24, 'flights': flights, 'pending_dose_mg': d.pending_mg,
            'gaps': d.gaps, 'gap_seconds': d.gap_seconds, 'gap_dose_mg': d.gap_dose_mg,
            'max_sample_gap_s': gap, 'n1_estimated': series.n1_estimated,
            'ended_on_landing_roll': bool(series.info.get('ended_on_landing_roll')),
            'phases_detected': series.phases_detected, 'airports': series.airports}


def cmd_dose_trajectory(args: argparse.Namespace) -> dict[str, Any]:
    """``hpcfoul dose --trajectory FILE``: per-flight doses of recorded flights."""

    season = 'auto' if args.season is None else args.season
    if season not in ('auto', *SEASONS):
        raise HpcFoulError(f'--season: {season!r} is not auto or one of {", ".join(SEASONS)}')
    ctx = ModelSetup.load(**setup_options(args))
    data = load_data(args.trajectory, ctx, **_source_kw(args))
    series = data.series[0]
    out = flight_doses(series, ctx, season, args.max_sample_gap, data.environments)
    out.update({'trajectory': str(args.trajectory), 'season': season,
                'dose_mg': [f['dose_mg'] for f in out['flights']],
                'airport': series.airports[0], 'profiles': data.profiles})
    if not args.json:
        est = ' (N1 estimated)' if series.n1_estimated else ''
        print(f'{args.trajectory}: {len(out["flights"])} flight(s) of {series.icao24}{est}')
        for f in out['flights']:
            print(f'  flight {f["flight"]}: {f["origin"]}->{f["destination"]} {f["season"]} '
                  f'{f["dose_mg"]:.1f} mg, touchdown {f["touchdown"]}')
        if out['pending_dose_mg'] > 0:
            print(f'  pending (no touchdown yet): {out["pending_dose_mg"]:.1f} mg')
        print(_gap_line(out))
        for line in [_roll_line(series), *_profile_lines(data.profiles)]:
            if line:
                print(line)
    return out


def _gap_line(d: dict[str, Any]) -> str:
    if not d['gaps']:
        return f'  gaps: none longer than {d["max_sample_gap_s"]:g} s'
    return (f'  gaps: {d["gaps"]} longer than {d["max_sample_gap_s"]:g} s, '
            f'{d["gap_seconds"]:.0f} s in all, not integrated: {d["gap_dose_mg"]:.1f} mg left '
            'out (the held rate over them; raise --max-sample-gap to count it)')


def cmd_routes_trajectories(args: argparse.Namespace) -> dict[str, Any]:
    """``hpcfoul routes --trajectories DIR``: recorded flights' doses against the profile."""
    from ..core.chain.dose import flight_dose
    from .route_figure import plot_route_doses

    root = Path(args.trajectories)
    if not root.is_dir():
        raise HpcFoulError(f'--trajectories {root}: not a directory')
    files = sorted(p for p in root.iterdir() if p.suffix.lower() in TRAJECTORY_SUFFIXES)
    if not files:
        raise HpcFoulError(f'--trajectories {root}: no {"/".join(TRAJECTORY_SUFFIXES)} file')
    ctx = ModelSetup.load(**setup_options(args))
    season = 'auto' if args.season is None else args.season
    flights: list[dict[str, Any]] = []
    per_file: dict[str, list[dict[str, Any]]] = {}
    failures: list[dict[str, Any]] = []
    profiles: dict[str, str] = {}
    env = ctx.environments
    gaps = {'gaps': 0, 'gap_seconds': 0.0, 'gap_dose_mg': 0.0}
    for f in files:
        try:
            data = load_data(f, ctx, **_source_kw(args), single=False)
        except HpcFoulError as err:  # a file that cannot be read: named, the batch goes on
            failures.append({'file': f.name, 'icao24': None, 'start': None, 'end': None,
                             'rows': 0, 'why': str(err)})
            continue
        failures += [{'file': f.name, **x} for x in data.failures]
        profiles.update(data.profiles)
        env = env.with_airports([(c, a.name, a.latitude_deg, a.longitude_deg, a.elevation_m)
                                 for s in data.series for c, a in s.airports_used.items()
                                 if not a.configured])
        for series in data.series:
            d = flight_doses(series, ctx, season, args.max_sample_gap, data.environments)
            for k in gaps:
                gaps[k] += d[k]
            for fl in d['flights']:
                flights.append({**fl, 'file': f.name})
            per_file.setdefault(f.name, []).append(
                {'icao24': series.icao24, 'flights': len(d['flights']),
                 'pending_dose_mg': d['pending_dose_mg'], 'n1_estimated': d['n1_estimated'],
                 'gaps': d['gaps'], 'gap_dose_mg': d['gap_dose_mg']})
    groups: dict[str, dict[str, Any]] = {}
    for fl in flights:
        g = groups.setdefault(fl['origin'], {'doses_mg': [], 'seasons': []})
        g['doses_mg'].append(fl['dose_mg'])
        g['seasons'].append(fl['season'])
    for code, g in groups.items():
        arr = np.asarray(g['doses_mg'])
        g.update({'flights': int(arr.size), 'median_mg': float(np.median(arr)),
                  'p10_mg': float(np.percentile(arr, 10)),
                  'p90_mg': float(np.percentile(arr, 90))})
        g['generic_mg'] = {s: flight_dose(ctx.engine, env[code], s, ctx.profile,
                                          flow=ctx.flow).dose_mg
                           for s in sorted(set(g['seasons']), key=SEASONS.index)}
        g['profile'] = env[code].profile_label
    out: dict[str, Any] = {'trajectories': str(root), 'files': per_file, 'flights': flights,
                           'airports': groups, 'grouping': 'departure airport',
                           'failures': failures, 'profiles': profiles, **gaps,
                           'n1_estimated': any(v['n1_estimated'] for fs in per_file.values()
                                               for v in fs)}
    if args.figure:
        out['figure'] = str(plot_route_doses(groups, args.figure))
    if not args.json:
        print(f'{len(flights)} recorded flight(s) from {len(files)} file(s) in {root}'
              f'{f"; {len(failures)} aircraft/file(s) not placed" if failures else ""}')
        print(f'  {"departure":<10}{"flights":>8}{"median":>10}{"p10":>9}{"p90":>9}  generic '
              'return flight [mg]')
        for code, g in sorted(groups.items()):
            gen = ', '.join(f'{s} {v:.0f}' for s, v in g['generic_mg'].items())
            print(f'  {code:<10}{g["flights"]:>8}{g["median_mg"]:>10.1f}{g["p10_mg"]:>9.1f}'
                  f'{g["p90_mg"]:>9.1f}  {gen}')
        if gaps['gaps']:
            print(f'  gaps: {gaps["gaps"]} not integrated, {gaps["gap_seconds"]:.0f} s in all: '
                  f'{gaps["gap_dose_mg"]:.1f} mg left out (raise --max-sample-gap to count it)')
        for line in [*_profile_lines(profiles), *_failure_lines(failures)]:
            print(line)
        if args.figure:
            print(f'  figure: {out["figure"]}')
    return out


# ------------------------------------------------------------------- parsers
def add_source_options(p: argparse.ArgumentParser, *, with_airport: bool = True) -> None:
    """Add the recorded-file options (format, aircraft, column map, units, radius) to ``p``.

    Called by each command that reads such a file, in its own definition.
    """
    p.add_argument('--format', choices=FORMATS, default='adsb',
                   help='adsb (OpenSky/traffic state vectors) or table (QAR/FDR export)')
    if with_airport:
        p.add_argument('--airport', help='airport of every row, ICAO or IATA code (default: '
                                         'the airports nearest each flight\'s ends)')
    p.add_argument('--icao24', help='aircraft to take from a multi-aircraft adsb file')
    p.add_argument('--columns', help='table: QUANTITY=COLUMN,... (time, altitude|height, '
                                     'groundspeed, vertical_rate, onground, n1, mach, cas, '
                                     'phase, latitude, longitude)')
    p.add_argument('--units', help='table: QUANTITY=UNIT,... (e.g. time=iso,altitude=ft,'
                                   'groundspeed=kt,vertical_rate=ft_min,n1=pct)')
    p.add_argument('--altitude-unit', choices=('ft', 'm'), default='ft',
                   help='adsb: unit of the altitude column (default ft, the layout\'s; checked '
                        'against vertical_rate either way)')
    p.add_argument('--airport-radius', type=float, default=DEFAULT_RADIUS_KM,
                   help=f'search radius for the airport of a fix [km] (default '
                        f'{DEFAULT_RADIUS_KM:g})')


def register(sub: Any, common: argparse.ArgumentParser) -> None:
    """Add ``import`` to the ``hpcfoul`` parser."""
    p = sub.add_parser('import', parents=[common],
                       help='ADS-B trajectory or QAR/FDR table -> flight bag (node topics)')
    p.set_defaults(func=cmd_import)
    p.add_argument('file', help='CSV, Parquet (.parquet, .pq), Feather or JSON (.json.gz) '
                                'file')
    p.add_argument('--out', required=True, help='rosbag2 directory (or .mcap) to create')
    p.add_argument('--single-mcap', action='store_true', help='write one .mcap file')
    p.add_argument('--compress', action='store_true', help='zstd-compressed MCAP chunks')
    p.add_argument('--each-aircraft', action='store_true',
                   help='every aircraft of the file: one bag each under --out DIR, a '
                        'fleet-replay manifest.csv, the aircraft that could not be placed')
    add_source_options(p)

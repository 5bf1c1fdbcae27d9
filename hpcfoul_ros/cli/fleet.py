"""``hpcfoul fleet``: many engines, many flights, per-engine milestones (issue 6).

Engines are assigned to the given airports in turn (engine e flies from
``airports[e % len(airports)]``), each starts its season window in a random
season (``--seed``) and flies that airport's return-flight dose of the current
season (``core.drivers.scenarios.season_doses_kg``), ``--flights-per-season`` flights per
season (docs/design.md s.3). All engines advance together, one numpy pass per
flight (:class:`hpcfoul_ros.core.drivers.engine_batch.Fleet`); the milestones N25..N90 are
found while stepping, so without ``--history`` memory does not grow with the
number of flights.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..core.chain.environment import SEASONS
from ..core.constants import N_DEPOSITION_STAGES
from ..core.drivers.engine_batch import MILESTONE_LEVELS, Fleet, FleetSummary
from ..core.drivers.scenarios import SeasonWindowDoses, season_doses_kg
from ..core.errors import HpcFoulError
from ..core.model_setup import ModelSetup
from ..core.units import MG_PER_KG
from .common import setup_options

__all__ = ['ENGINE_COLUMNS', 'HISTORY_COLUMNS', 'cmd_fleet', 'register']

MAX_ENGINES = 10_000_000
MAX_FLIGHTS = 10_000_000
NAMES = tuple(f'N{lv}' for lv in MILESTONE_LEVELS)
_STAGES = range(1, N_DEPOSITION_STAGES + 1)
ENGINE_COLUMNS = (['engine', 'airport', 'start_season', *NAMES, 'eta_hpc', 'delta_eta',
                   'd_overall']
                  + [f'stator_mg_{j}' for j in _STAGES]
                  + [f'rotor_mg_{j}' for j in _STAGES]
                  + ['inlet_dose_mg', 'exit_dose_mg'])
HISTORY_COLUMNS = (['engine', 'cycle', 'dose_mg', 'eta_hpc', 'delta_eta', 'd_overall']
                   + [f'stator_mg_{j}' for j in _STAGES]
                   + [f'rotor_mg_{j}' for j in _STAGES] + ['exit_dose_mg'])


def _count(name: str, value: int, high: int) -> int:
    if value < 1 or value > high:
        raise HpcFoulError(f'{name}: {value} is outside the valid range [1, {high}]')
    return value


def _progress(total: int, disable: bool) -> Any:
    from tqdm import tqdm
    return tqdm(total=total, file=sys.stderr, unit='flight', disable=disable,
                mininterval=0.5, desc='fleet', leave=False)


def _history_path(out: Path) -> Path:
    return out.with_name(f'{out.stem}_history{out.suffix or ".csv"}')


def cmd_fleet(args: argparse.Namespace) -> dict[str, Any]:
    """Run the fleet and return the JSON object (also writes ``--out``)."""

    n_eng = _count('--engines', args.engines, MAX_ENGINES)
    n_fl = _count('--flights', args.flights, MAX_FLIGHTS)
    _count('--flights-per-season', args.flights_per_season, MAX_FLIGHTS)
    if args.history and not args.out:
        raise HpcFoulError('--history: needs --out FILE (the history goes to '
                           'FILE_history.csv)')
    setup = ModelSetup.load(**setup_options(args))
    airports = list(dict.fromkeys(a.upper() for a in args.airports))
    for a in airports:
        if a not in setup.environments.codes():
            raise HpcFoulError(f'--airports: {a!r} is not one of '
                               f'{", ".join(setup.environments.codes())}')
    by_airport = {a: season_doses_kg(setup.engine, setup.environments, a, setup.profile,
                                     setup.flow)
                  for a in airports}
    rng = np.random.default_rng(args.seed)
    airport_idx = np.arange(n_eng) % len(airports)
    start = rng.integers(len(SEASONS), size=n_eng)
    table = np.array([[by_airport[a][s] for s in SEASONS] for a in airports])[airport_idx]
    schedule = SeasonWindowDoses(table, start, args.flights_per_season)
    fleet = Fleet(n_eng, chain=setup.chain, history=args.history)
    bar = _progress(n_fl, args.no_progress)
    t0 = time.perf_counter()
    try:
        summary = fleet.run(schedule.flights(n_fl), progress=bar)
    finally:
        bar.close()
    elapsed = time.perf_counter() - t0
    if args.out:
        _write_engines(Path(args.out), summary, airports, airport_idx, start)
        if args.history:
            _write_history(_history_path(Path(args.out)), fleet.history(), schedule)
    result = _result(summary, airports, airport_idx, start, by_airport, args)
    result['run_seconds'] = elapsed
    result['engine_flights_per_s'] = n_eng * n_fl / elapsed if elapsed > 0 else None
    if not args.json:
        _print_summary(result)
    return result


def _engine_rows(s: FleetSummary, airports: list[str], airport_idx: np.ndarray,
                 start: np.ndarray) -> list[dict[str, Any]]:
    rows = []
    ms = s.milestones.tolist()
    st = (s.stator_kg * MG_PER_KG).tolist()
    ro = (s.rotor_kg * MG_PER_KG).tolist()
    for e in range(s.eta_hpc.size):
        rows.append({
            'engine': e, 'airport': airports[airport_idx[e]], 'start_season': SEASONS[start[e]],
            'milestones': {nm: (v or None) for nm, v in zip(NAMES, ms[e])},
            'eta_hpc': float(s.eta_hpc[e]), 'delta_eta': float(s.delta_eta[e]),
            'd_overall': float(s.d_overall[e]),
            'stator_mg_per_blade': st[e], 'rotor_mg_per_blade': ro[e],
            'inlet_dose_mg': float(s.inlet_dose_kg[e] * MG_PER_KG),
            'exit_dose_mg': float(s.exit_dose_kg[e] * MG_PER_KG)})
    return rows


def _result(s: FleetSummary, airports: list[str], airport_idx: np.ndarray, start: np.ndarray,
            by_airport: dict[str, dict[str, float]], args: argparse.Namespace,
            ) -> dict[str, Any]:
    per_airport = {}
    for i, a in enumerate(airports):
        sel = airport_idx == i
        ms = s.milestones[sel]
        stats = {}
        for j, nm in enumerate(NAMES):
            got = ms[:, j][ms[:, j] > 0]
            stats[nm] = {'reached': int(got.size),
                         'median': float(np.median(got)) if got.size else None,
                         'min': int(got.min()) if got.size else None,
                         'max': int(got.max()) if got.size else None}
        per_airport[a] = {'engines': int(sel.sum()), 'dose_by_season_mg': by_airport[a],
                          'milestones': stats,
                          'mean_d_overall': float(np.mean(s.d_overall[sel]))}
    return {'engines': int(s.eta_hpc.size), 'flights': s.cycles, 'airports': airports,
            'seed': args.seed, 'flights_per_season': args.flights_per_season,
            'levels': list(s.levels), 'by_airport': per_airport,
            'engine_results': _engine_rows(s, airports, airport_idx, start),
            'out': args.out,
            'history_out': str(_history_path(Path(args.out))) if args.history else None}


def _write_engines(out: Path, s: FleetSummary, airports: list[str], airport_idx: np.ndarray,
                   start: np.ndarray) -> None:
    try:
        with out.open('w', newline='', encoding='utf-8') as fh:
            w = csv.writer(fh)
            w.writerow(ENGINE_COLUMNS)
            for row in _engine_rows(s, airports, airport_idx, start):
                w.writerow([row['engine'], row['airport'], row['start_season'],
                            *[row['milestones'][nm] or '' for nm in NAMES],
                            repr(row['eta_hpc']), repr(row['delta_eta']),
                            repr(row['d_overall']),
                            *map(repr, row['stator_mg_per_blade']),
                            *map(repr, row['rotor_mg_per_blade']),
                            repr(row['inlet_dose_mg']), repr(row['exit_dose_mg'])])
    except OSError as err:
        raise HpcFoulError(f'--out {out}: cannot write ({err.strerror or err})') from err


def _write_history(out: Path, hist: dict[str, np.ndarray], schedule: SeasonWindowDoses) -> None:
    n_eng, n_fl = hist['eta_hpc'].shape
    doses = np.stack([schedule.dose_kg(n).copy() for n in range(n_fl)], axis=1) * MG_PER_KG
    cycle = np.arange(1, n_fl + 1)
    try:
        with out.open('w', newline='', encoding='utf-8') as fh:
            w = csv.writer(fh)
            w.writerow(HISTORY_COLUMNS)
            for e in range(n_eng):
                block = np.column_stack([
                    np.full(n_fl, e), cycle, doses[e], hist['eta_hpc'][e],
                    hist['delta_eta'][e], hist['d_overall'][e], hist['stator_kg'][e] * MG_PER_KG,
                    hist['rotor_kg'][e] * MG_PER_KG, hist['exit_kg'][e] * MG_PER_KG])
                for row in block.tolist():
                    w.writerow([int(row[0]), int(row[1]), *map(repr, row[2:])])
    except OSError as err:
        raise HpcFoulError(f'--out {out}: cannot write ({err.strerror or err})') from err


def _print_summary(res: dict[str, Any]) -> None:
    print(f'{res["engines"]} engines x {res["flights"]} flights '
          f'({res["flights_per_season"]} flights per season, seed {res["seed"]}) in '
          f'{res["run_seconds"]:.2f} s')
    print(f'  {"airport":<8}{"engines":>8}' + ''.join(f'{nm + " med":>10}' for nm in NAMES)
          + f'{"mean d":>9}')
    for a, st in res['by_airport'].items():
        meds = ''.join(
            f'{st["milestones"][nm]["median"]:>10.0f}'
            if st['milestones'][nm]['median'] is not None
            and math.isfinite(st['milestones'][nm]['median']) else f'{"-":>10}'
            for nm in NAMES)
        print(f'  {a:<8}{st["engines"]:>8}{meds}{st["mean_d_overall"]:>9.3f}')
    if res['out']:
        print(f'  per-engine table: {res["out"]}')
    if res['history_out']:
        print(f'  per-flight history: {res["history_out"]}')


def register(sub: argparse._SubParsersAction, common: argparse.ArgumentParser) -> None:
    """Add ``hpcfoul fleet`` to the ``hpcfoul`` parser."""
    p = sub.add_parser('fleet', parents=[common], help='many engines at once: per-engine '
                                                       'milestones and final state')
    p.set_defaults(func=cmd_fleet)
    p.add_argument('--engines', type=int, required=True, help='number of engines E')
    p.add_argument('--flights', type=int, required=True, help='flights N per engine')
    p.add_argument('--airports', nargs='+', default=['RAK'],
                   help='airport codes; engines are assigned to them in turn (default RAK)')
    p.add_argument('--seed', type=int, default=0, help='random start seasons (default 0)')
    p.add_argument('--flights-per-season', type=int, default=360)
    p.add_argument('--out', help='write the per-engine table to this CSV')
    p.add_argument('--history', action='store_true',
                   help='keep every flight (memory grows with N) and write FILE_history.csv')
    p.add_argument('--no-progress', action='store_true', help='no progress bar on stderr')

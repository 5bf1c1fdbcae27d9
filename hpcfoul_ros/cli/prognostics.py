"""``hpcfoul estimate`` and ``hpcfoul wash-plan`` (docs/design.md s.8, issue 11).

``estimate`` fuses an engine's nominal dose history with its measured
``delta_eta`` trend (ProgPy UKF or particle filter on the core kernel) and
forecasts the flights to the wash threshold with bounds. ``wash-plan`` finds
the wash interval that minimises cost per flight for an airport's annual
season mix.
"""

from __future__ import annotations

import argparse
import math
from typing import Any

import numpy as np

from ..core.chain.deposition import washed_deposit
from ..core.errors import HpcFoulError, check_range
from ..core.model_setup import ModelSetup
from ..core.streaming.settings import TrackerConfig
from .common import season_option, setup_options
from .model import read_dose_csv

__all__ = ['cmd_estimate', 'cmd_wash_plan', 'register', 'wash_plan_lines']


def _future_dose_mg(args: argparse.Namespace, ctx: Any, doses: np.ndarray,
                    ) -> tuple[float | np.ndarray, str]:
    """The forecast's future loading: a dose [mg] or a schedule's per-flight doses."""
    given = [name for name, on in (('--future-dose-mg', args.future_dose_mg is not None),
                                   ('--airport/--season', bool(args.airport or args.season)),
                                   ('--schedule', args.schedule is not None)) if on]
    if len(given) > 1:
        raise HpcFoulError(f'{given[0]}: give only one of --future-dose-mg, --airport/--season '
                           'and --schedule')
    if args.future_dose_mg is not None:
        return (check_range('--future-dose-mg', args.future_dose_mg, 0.0, low_inclusive=False),
                'future-dose-mg')
    if args.airport or args.season:
        if not (args.airport and args.season):
            raise HpcFoulError('--airport/--season: give both (the return flight the engine '
                               'keeps flying)')
        season = season_option(args.season)
        return _return_flight_mg(ctx, args.airport, season, '--airport'), \
            f'{args.airport.upper()} {season} return flight'
    from ..prognostics.schedule import read_schedule
    if args.schedule is not None:
        sched = read_schedule(args.schedule)
        source = f'schedule {args.schedule}'
    else:
        sched = _history_schedule(args.doses) if args.doses else None
        if sched is None:
            return float(doses[-1]), 'last flight of the doses file'
        source = 'the history\'s airports and calendar continued'
    from ..prognostics.forecast import DEFAULT_MAX_FLIGHTS
    from ..prognostics.schedule import schedule_doses_mg
    future = schedule_doses_mg(sched, DEFAULT_MAX_FLIGHTS,
                               lambda a, s: _return_flight_mg(ctx, a, s, 'schedule airport'))
    return future, (f'{source}: {len(sched.rotation)} flights in rotation from '
                    f'{sched.start.isoformat()}, {sched.flights_per_day:.3g} per day')


def _return_flight_mg(ctx: Any, airport: str, season: str, field: str) -> float:
    from ..core.chain.dose import flight_dose
    code = airport.upper()
    if code not in ctx.environments.airports:
        raise HpcFoulError(f'{field} {airport!r}: no such airport in the environments file; '
                           f'valid: {", ".join(sorted(ctx.environments.airports))}')
    env = ctx.environments[code]
    return flight_dose(ctx.engine, env, season, ctx.profile, flow=ctx.flow).dose_mg


def _history_schedule(path: str) -> Any:
    """The doses file's own ``date``/``airport`` columns continued, or None without them."""
    import datetime as dt

    from ..core.configio import read_csv
    from ..prognostics.schedule import continue_history
    rows = read_csv(path, ('dose_mg',))
    if not {'date', 'airport'} <= set(rows[0][1]):
        return None
    dates, airports = [], []
    for line, rec in rows:
        raw = (rec.get('date') or '').strip()
        try:
            dates.append(dt.date.fromisoformat(raw))
        except ValueError as err:
            raise HpcFoulError(f'{path}: line {line}: date {raw!r} is not an ISO date '
                               '(YYYY-MM-DD)') from err
        airports.append((rec.get('airport') or '').strip().upper())
    return continue_history(airports, dates)


def _from_registry(args: argparse.Namespace, recovery: float,
                   ) -> tuple[np.ndarray | None, dict[int, float] | None]:
    """The engine ``--serial``'s doses and washes from the fleet registry ``--db``.

    Doses: the registry's flight history (cycles 1..N) unless ``--doses`` is given, which
    must then hold the engine's N flights; washes: the registry's unless ``--washes``.
    """
    from ..fleet.registry import Registry

    if not (args.db and args.serial is not None):
        raise HpcFoulError('--db/--serial: give both (the fleet registry and the engine whose '
                           'estimate it stores)')
    with Registry(args.db, readonly=True) as reg:
        row = reg.engine(args.serial)
        if row is None:
            raise HpcFoulError(f'--serial {args.serial!r}: no such engine in the fleet registry '
                               f'{args.db} (engines are registered by fleet-replay)')
        flights = reg.flights(args.serial) if args.doses is None else []
        stored_washes = reg.washes(args.serial)
    n = int(row['cycles'])
    if args.doses is None:
        if [f['cycle'] for f in flights] != list(range(1, n + 1)) or n == 0:
            raise HpcFoulError(f'--db {args.db}: engine {args.serial!r} has no complete flight '
                               f'history (cycles 1..{n}); give its doses with --doses')
        doses = np.array([f['dose_mg'] for f in flights], float)
    else:
        doses = read_dose_csv(args.doses)
        if doses.size != n:
            raise HpcFoulError(f'--doses {args.doses}: {doses.size} flights, but engine '
                               f'{args.serial!r} is at cycle {n} in {args.db} (the stored '
                               'estimate must be of the engine now; leave --doses out to use '
                               "the registry's flight history)")
    washes = None
    if not args.washes:
        washes = {}
        for w in stored_washes:  # a wash before the first flight removes nothing
            if w['cycle'] >= 1:
                f = recovery if w['recovery_fraction'] is None else w['recovery_fraction']
                kept = washed_deposit(1.0 - washes.get(w['cycle'], 0.0), f)
                washes[w['cycle']] = 1.0 - kept
    return doses, washes


def cmd_estimate(args: argparse.Namespace) -> dict[str, Any]:
    from ..prognostics.estimate import estimate_engine
    from ..prognostics.snapshot_records import read_snapshots

    if (args.measurements is None) == (args.snapshots is None):
        raise HpcFoulError('--measurements/--snapshots: give exactly one (gas-path delta_eta '
                           'or ECM snapshots)')
    snap = args.snapshots is not None
    if snap and args.plot:
        raise HpcFoulError('--plot: not available with --snapshots (docs/prognostics.md has '
                           'the study figures)')
    recovery = check_range('--wash-recovery', args.wash_recovery, 0.0, 1.0)
    check_range('--samples', args.samples, 1, 10_000_000)
    if args.future_dose_mg is not None:
        check_range('--future-dose-mg', args.future_dose_mg, 0.0, low_inclusive=False)
    # progpy (through prognostics.history) costs ~100 MB: imported by this command only
    from ..prognostics.measurements import read_measurements, read_washes

    registry = args.db is not None or args.serial is not None
    doses, washes = _from_registry(args, recovery) if registry else (None, None)
    if doses is None:
        if args.doses is None:
            raise HpcFoulError('--doses: required (or --db and --serial: the registry\'s '
                               'flight history)')
        doses = read_dose_csv(args.doses)
    meas = None if snap else read_measurements(args.measurements, doses.size)
    snaps = read_snapshots(args.snapshots, doses.size) if snap else None
    if washes is None:
        # Snapshots: a wash without a stated fraction has it estimated (NaN marks it).
        default = math.nan if snap else recovery
        washes = read_washes(args.washes, doses.size, default) if args.washes else {}
    ctx = ModelSetup.load(**setup_options(args))
    table = ctx.fingerprints if snap else None  # the setup's table (common --fingerprints)
    future, source = _future_dose_mg(args, ctx, doses)
    res = estimate_engine(
        doses_mg=doses, measurements=meas, snapshots=snaps, washes=washes,
        future_dose_mg=future, threshold_delta_eta=args.threshold, sigma=args.sigma,
        filter=args.filter, particles=args.particles, samples=args.samples, seed=args.seed,
        dose_scatter_sd=args.dose_scatter, chain=ctx.chain, fingerprints=table)
    out = res.to_dict()
    for key, value in _units_moments(ctx, out['delta_eta']).items():
        out.setdefault(key, value)  # the snapshot estimate gives its own EGT moments
    out.update({'filter': 'grid-kalman' if snap else args.filter,
                'future_dose_source': source, 'washes':
                [{'cycle': c, 'recovery_fraction': None if math.isnan(f) else f}
                 for c, f in sorted(washes.items())],
                'dose_scatter_sd': args.dose_scatter, 'seed': args.seed, 'plot': args.plot})
    if snap:
        out['fingerprints'] = table.source
    if args.plot and not snap:
        from ..prognostics.plots import plot_estimate
        plot_estimate(res, meas, washes, args.plot)
    out['registry'] = None
    if registry:
        from ..fleet.registry import Registry
        with Registry(args.db) as reg:
            reg.set_prognosis(args.serial, out, source='estimate', cycle=int(doses.size))
        out['registry'] = {'db': str(args.db), 'serial': args.serial, 'cycle': int(doses.size)}
    if not args.json:
        _print_estimate(out, args, res.threshold_delta_eta, out['future_dose_mg'], snap)
        if registry:
            print(f'  stored for engine {args.serial!r} (cycle {doses.size}) in {args.db}')
    return out


def _print_estimate(out: dict[str, Any], args: argparse.Namespace, thr: float, future: float,
                    snap: bool) -> None:
    m = out['exposure_multiplier']
    c = out['cycles_to_threshold']
    what = f'{out["snapshots"]} snapshots' if snap else f'{out["measurements"]} measurements'
    print(f'{out["cycles"]} flights, {what} ({out["filter"]})')
    print(f'  exposure multiplier {m["mean"]:.3f} (sd {m["sd"]:.3f}, 90 % '
          f'{m["p05"]:.3f}-{m["p95"]:.3f})')
    if snap:
        crb = out['cramer_rao']
        print(f'  Cramer-Rao bound on its sd {crb["multiplier_sd"]:.3f} at multiplier '
              f'{crb["at_multiplier"]:.3f} (posterior sd {m["sd"]:.3f})')
        print(f'  consistency: {out["consistency"]["message"]} (NIS mean '
              f'{out["consistency"]["nis_mean"]:.2f})')
    print(f'  delta_eta now {out["delta_eta"]["mean"]:.6f} (sd {out["delta_eta"]["sd"]:.6f})'
          f'; open-loop model {out["prior_delta_eta"]:.6f}')
    e, f = out['egt_margin_loss_K'], out['fuel_burn_increase_pct']
    band = f', 90 % {e["p05"]:.2f}-{e["p95"]:.2f}' if 'p05' in e else ''
    print(f'  EGT margin lost to fouling {e["mean"]:.2f} K (sd {e["sd"]:.2f}{band}), fuel '
          f'burn +{f["mean"]:.3f} %')
    at = (f'{future:.1f} mg per flight' if out['future_dose_source'] in
          ('future-dose-mg', 'last flight of the doses file') or 'return flight' in
          out['future_dose_source'] else f'a mean {future:.1f} mg per flight on the schedule')
    print(f'  flights to delta_eta <= -{thr:g} at {at}: P5 {c["p05"]:.0f}, '
          f'P50 {c["p50"]:.0f}, P95 {c["p95"]:.0f}')
    if args.plot and not snap:
        print(f'  plot: {args.plot}')


def _units_moments(ctx: Any, delta_eta: dict[str, float]) -> dict[str, dict[str, float]]:
    """``egt_margin_loss_K`` / ``fuel_burn_increase_pct`` {``mean``, ``sd``} (docs/design.md
    s.11): the setup's one conversion at the posterior mean ``delta_eta``; the sd carried
    through it by the central difference over mean +- sd (first order)."""
    mean, sd = delta_eta['mean'], delta_eta['sd']
    lo, mid, hi = (ctx.operators_units(mean + k * sd) for k in (-1.0, 0.0, 1.0))
    return {k: {'mean': mid[k], 'sd': abs(hi[k] - lo[k]) / 2.0} for k in mid}


def cmd_wash_plan(args: argparse.Namespace) -> dict[str, Any]:
    """``hpcfoul wash-plan``: parse, plan (:func:`hpcfoul_ros.prognostics.washplan.
    run_wash_plan`), format."""
    from ..prognostics.washplan import run_wash_plan

    plan = run_wash_plan(setup=ModelSetup.load(**setup_options(args)), airport=args.airport,
                         economics=args.economics, flights_per_year=args.flights_per_year,
                         route=args.route, max_interval=args.max_interval)
    out = plan.to_dict()
    if args.plot:
        from ..prognostics.plots import plot_wash_plan
        plot_wash_plan(out, args.plot)
    out['plot'] = args.plot
    if not args.json:
        print('\n'.join(wash_plan_lines(out)))
    return out


def wash_plan_lines(plan: dict[str, Any]) -> list[str]:
    """The text of ``hpcfoul wash-plan`` (one plan, its breakdown and sensitivities)."""
    cur = plan['currency']
    d = plan['derived']
    head = (f'{plan["airport"]} annual season mix, {plan["flights_per_year"]} flights/year, '
            f'route {plan["route"]} ({d["fuel_kg_per_flight"]:.0f} kg fuel per engine and '
            'flight): ')
    never = plan['never_wash_cost_per_flight']
    if plan['interval_flights'] is None:
        lines = [head + f'never washing is cheapest: {never:.2f} {cur} per flight; the '
                 f'cheapest interval, {plan["best_interval_flights"]} flights, costs '
                 f'{plan["best_interval_cost_per_flight"]:.2f} {cur} per flight']
    else:
        lines = [head + f'wash every {plan["interval_flights"]} flights, '
                 f'{plan["cost_per_flight"]:.2f} {cur} per flight (never washing: '
                 f'{never:.2f} {cur} per flight)']
    c = plan['chosen']
    lines.append(f'  per flight: wash {c["wash"]:.2f} + fuel {c["fuel"]:.2f} (+'
                 f'{c["mean_fuel_burn_increase_pct"]:.3f} % burn) + EGT margin '
                 f'{c["egt_margin"]:.2f} ({c["mean_egt_margin_loss_K"]:.2f} K lost at '
                 f'{d["egt_cost_per_K_flight"]:.2f} {cur} per K and flight)')
    for sens in plan['sensitivity']:
        choice = ('never wash' if sens['interval_flights'] is None
                  else f'every {sens["interval_flights"]} flights')
        lines.append(f'  {sens["parameter"]} = {sens["value"]:g}: {choice}, '
                     f'{sens["cost_per_flight"]:.2f} {cur} per flight')
    if plan.get('plot'):
        lines.append(f'  plot: {plan["plot"]}')
    return lines


def register(sub: Any, common: argparse.ArgumentParser) -> None:
    """Add ``estimate`` and ``wash-plan`` to the ``hpcfoul`` parser."""
    p = sub.add_parser('estimate', parents=[common],
                       help='fuse measured delta_eta with the model: exposure, forecast')
    p.set_defaults(func=cmd_estimate)
    p.add_argument('--doses', help='nominal doses CSV (dose_mg per flight); with --db: '
                                    "default the engine's registry flight history")
    p.add_argument('--measurements',
                   help='CSV cycle,delta_eta[,sigma]: measured after that cycle')
    p.add_argument('--snapshots',
                   help='ECM CSV cycle,regime[,delta_egt_K,delta_wf_pct,delta_n2_pct,sigma_*] '
                        '(docs/design.md s.12); instead of --measurements')
    p.add_argument('--washes', help='CSV cycle[,recovery_fraction]: wash after that cycle')
    p.add_argument('--wash-recovery', type=float, default=1.0,
                   help='recovery fraction of washes without one (default 1.0, as the node)')
    p.add_argument('--threshold', type=float, default=TrackerConfig.wash_threshold_delta_eta,
                   help='wash threshold on the loss -delta_eta (default '
                        f'{TrackerConfig.wash_threshold_delta_eta:g}, as the node)')
    p.add_argument('--airport', help='future flights: this airport\'s return flight ...')
    p.add_argument('--season', help='... in this season (DJF, MAM, JJA, SON)')
    p.add_argument('--future-dose-mg', type=float, help='future flights: this dose [mg]')
    p.add_argument('--schedule', help='future flights: CSV date,airport (ISO dates), the '
                                      'rotation continuing beyond its last row; default: '
                                      "the doses file's date/airport columns continued")
    p.add_argument('--sigma', type=float, default=1e-3,
                   help='measurement sd where the file has none (default 1e-3)')
    p.add_argument('--filter', choices=('ukf', 'pf'), default='ukf')
    p.add_argument('--particles', type=int, default=1000)
    p.add_argument('--samples', type=int, default=1000, help='forecast samples')
    p.add_argument('--dose-scatter', type=float, default=0.5,
                   help='flight-to-flight lognormal dose factor sd of log (default 0.5)')
    p.add_argument('--seed', type=int, default=0)
    p.add_argument('--plot', help='write a PNG: measurements, prior, posterior, forecast')
    p.add_argument('--db', help='fleet registry: store the estimate for --serial (fleet-status '
                                'shows its P5/P50/P95)')
    p.add_argument('--serial', help='engine serial in --db (verbatim; must be registered)')
    p = sub.add_parser('wash-plan', parents=[common],
                       help='wash interval minimising cost per flight for an airport')
    p.set_defaults(func=cmd_wash_plan)
    p.add_argument('--airport', required=True)
    p.add_argument('--economics', help='wash economics YAML (default config/wash_economics.yaml)')
    p.add_argument('--flights-per-year', type=int, default=None,
                   help='annual flights (default from the economics file)')
    p.add_argument('--route', help='route of the economics file (fuel per flight; default: '
                                   "the airport's typical route)")
    p.add_argument('--max-interval', type=int, default=3000,
                   help='longest interval on the curve [flights]')
    p.add_argument('--plot', help='write a PNG of cost per flight vs interval')

"""``hpcfoul`` model commands: baseline, chain, dose, milestones (docs/design.md s.5).

Each command parses its options, builds the setup with
``ModelSetup.load(**setup_options(args))``, calls the core and formats the result.
``dose --trajectory FILE`` gives the per-flight doses of recorded flights
(:func:`hpcfoul_ros.cli.flightdata.cmd_dose_trajectory`) instead of the generic profile.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path
from typing import Any

import numpy as np

from ..core.chain.dose import flight_dose
from ..core.chain.environment import SEASONS
from ..core.chain.stacking import clean_and_asymptotic
from ..core.configio import csv_number, read_csv
from ..core.constants import N_DEPOSITION_STAGES, N_HPC_STAGES
from ..core.drivers.model import ChainModel
from ..core.drivers.scenarios import (
    REFERENCE_MILESTONES,
    annualised,
    milestones,
    season_doses_kg,
)
from ..core.errors import HpcFoulError
from ..core.model_setup import ModelSetup
from ..core.units import MG_PER_KG
from .common import season_option, setup_options

__all__ = ['CHAIN_COLUMNS', 'chain_table', 'read_dose_csv', 'register']


def cmd_baseline(args: argparse.Namespace) -> dict[str, Any]:
    setup = ModelSetup.load(**setup_options(args))
    e = setup.engine
    ref = clean_and_asymptotic(e)
    dep = e.deposition
    stages = []
    for j in range(N_HPC_STAGES):
        st = {'stage': j + 1, 'blade_speed_m_s': e.stacking.blade_speed_m_s[j],
              'zeta0': e.stacking.zeta0[j], 'psi0': float(e.stacking.psi0[j]),
              'eta0': e.stacking.eta0[j], 'pi0': float(ref.clean_pressure_ratio[j]),
              'pi0_table': e.stacking.pi0_table[j],
              'chi_eta_inf': float(e.deterioration.chi_eta_inf[j]),
              'chi_zeta_inf': float(e.deterioration.chi_zeta_inf[j])}
        if j < 4:
            st.update({'stator_count': dep.stator_count[j], 'rotor_count': dep.rotor_count[j],
                       'stator_saturation_g': float(dep.stator_saturation_kg[j] * 1e3),
                       'rotor_saturation_g': float(dep.rotor_saturation_kg[j] * 1e3),
                       'model_saturation_g': float(dep.model_saturation_kg[j] * 1e3)})
        stages.append(st)
    kern = setup.chain.kernel  # the one Layers 2-4 evaluation: same eta_clean as every output
    out = {'engine': e.name, 'eta_clean': kern.eta_clean, 'eta_saturated': kern.eta_saturated,
           'delta_eta_inf': kern.delta_eta_inf, 't25_k': e.stacking.t25_k,
           'pressure_ratio_clean': float(np.prod(ref.clean_pressure_ratio)), 'stages': stages}
    if not args.json:
        print(f'{e.name}\n  clean eta_HPC      {kern.eta_clean:.4f}\n  saturated eta_HPC  '
              f'{kern.eta_saturated:.4f}\n  asymptotic loss    {-kern.delta_eta_inf:.5f} '
              f'({-kern.delta_eta_inf * 100:.3f} percentage points)\n  T_t25 (derived)    '
              f'{e.stacking.t25_k:.2f} K\n  clean HPC PR       {out["pressure_ratio_clean"]:.3f}')
        print('  stage  U[m/s]  zeta0   psi0    eta0    pi0     chi_eta  chi_zeta  M_inf s/r [g]')
        for s in stages:
            ms = (f'{s["stator_saturation_g"]:.4f}/{s["rotor_saturation_g"]:.4f}'
                  if 'stator_saturation_g' in s else '')
            print(f'  {s["stage"]:>5}  {s["blade_speed_m_s"]:6.2f}  {s["zeta0"]:.4f}  '
                  f'{s["psi0"]:.4f}  {s["eta0"]:.4f}  {s["pi0"]:.4f}  {s["chi_eta_inf"]:.5f}  '
                  f'{s["chi_zeta_inf"]:.5f}   {ms}')
    return out


def read_dose_csv(path: str | Path) -> np.ndarray:
    """Per-flight doses [mg] from a CSV with header ``dose_mg``, each finite and >= 0.

    An invalid row is an :class:`HpcFoulError` naming the file, the row and the range.
    """
    rows = read_csv(path, ('dose_mg',))
    arr = np.array([csv_number(str(path), line, 'dose_mg', rec) for line, rec in rows], float)
    bad = ~np.isfinite(arr) | (arr < 0)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise HpcFoulError(f'{path}: dose_mg: row {i + 1} = {float(arr[i])!r} is outside the '
                           'valid range [0, inf) (finite)')
    return arr


_STAGES = range(1, N_DEPOSITION_STAGES + 1)
CHAIN_COLUMNS = (['cycle', 'dose_mg', 'eta_hpc', 'delta_eta', 'd_overall']
                 + [f'stator_mg_{j}' for j in _STAGES] + [f'rotor_mg_{j}' for j in _STAGES]
                 + [f'f_{j}' for j in _STAGES] + [f'd_{j}' for j in _STAGES]
                 + ['exit_dose_mg'])


def chain_table(chain: ChainModel, doses_mg: np.ndarray) -> dict[str, np.ndarray]:
    """Per-flight chain output for one engine, columns of :data:`CHAIN_COLUMNS`."""
    run = chain.run(doses_mg[None, :] / MG_PER_KG)
    n = doses_mg.size
    cols: dict[str, np.ndarray] = {'cycle': np.arange(1, n + 1), 'dose_mg': doses_mg,
                                   'eta_hpc': run['eta_hpc'][0], 'delta_eta': run['delta_eta'][0],
                                   'd_overall': run['d_overall'][0]}
    for j in range(N_DEPOSITION_STAGES):
        cols[f'stator_mg_{j + 1}'] = run['stator_kg'][0, :, j] * MG_PER_KG
        cols[f'rotor_mg_{j + 1}'] = run['rotor_kg'][0, :, j] * MG_PER_KG
        cols[f'f_{j + 1}'] = run['f'][0, :, j]
        cols[f'd_{j + 1}'] = run['d'][0, :, j]
    cols['exit_dose_mg'] = run['exit_kg'][0] * MG_PER_KG
    return cols


def cmd_chain(args: argparse.Namespace) -> dict[str, Any]:
    doses = read_dose_csv(args.doses)
    setup = ModelSetup.load(**setup_options(args))
    cols = chain_table(setup.chain, doses)
    if args.out:
        out = Path(args.out)
        try:
            with out.open('w', newline='', encoding='utf-8') as fh:
                w = csv.writer(fh)
                w.writerow(CHAIN_COLUMNS)
                for i in range(doses.size):
                    w.writerow([int(cols['cycle'][i])]
                               + [repr(float(cols[c][i])) for c in CHAIN_COLUMNS[1:]])
        except OSError as err:
            raise HpcFoulError(f'--out {out}: cannot write ({err.strerror or err})') from err
    ms = milestones(cols['d_overall'])
    last = {c: cols[c][-1] for c in CHAIN_COLUMNS}
    result = {'cycles': int(doses.size), 'total_dose_mg': float(doses.sum()),
              'eta_hpc': last['eta_hpc'], 'delta_eta': last['delta_eta'],
              'd_overall': last['d_overall'],
              'milestones': {f'N{lv}': (int(v) or None) for lv, v in zip((25, 50, 75, 90), ms)},
              'final': last, 'out': args.out}
    if not args.json:
        print(f'{doses.size} flights, total inlet dose {doses.sum():.1f} mg')
        print(f'  eta_HPC {last["eta_hpc"]:.5f}  delta_eta {last["delta_eta"]:.6f}  '
              f'd_overall {last["d_overall"]:.4f}')
        for j in _STAGES:
            print(f'  stage {j}: stator {last[f"stator_mg_{j}"]:.2f} mg/blade, rotor '
                  f'{last[f"rotor_mg_{j}"]:.2f} mg/blade, f {last[f"f_{j}"]:.4f}')
        if args.out:
            print(f'  per-flight table: {args.out}')
    return result


def cmd_dose(args: argparse.Namespace) -> dict[str, Any]:
    if args.trajectory:
        from .flightdata import cmd_dose_trajectory
        return cmd_dose_trajectory(args)
    for name in ('airport', 'season'):
        if getattr(args, name) is None:
            raise HpcFoulError(f'dose: --{name} is required (or give --trajectory FILE)')
    setup = ModelSetup.load(**setup_options(args))
    env = setup.environments[args.airport]
    fd = flight_dose(setup.engine, env, season_option(args.season), setup.profile,
                     flow=setup.flow, period_s=args.sample_period)
    if not args.json:
        print(f'{env.code} {fd.season}: one return flight, HPC inlet dose {fd.dose_mg:.1f} mg')
        for k, v in fd.phases_mg.items():
            print(f'  {k:<9} {v:8.1f} mg')
    return {'airport': env.code, 'season': fd.season, 'dose_mg': fd.dose_mg,
            'phases': fd.phases_mg, 'sample_period_s': args.sample_period}


def cmd_milestones(args: argparse.Namespace) -> dict[str, Any]:
    setup = ModelSetup.load(**setup_options(args))
    doses = season_doses_kg(setup.engine, setup.environments, args.airport, setup.profile,
                            setup.flow)
    if args.season:
        season = season_option(args.season)
        const = {s: doses[season] for s in SEASONS}
        res = annualised(setup.chain, const, args.flights_per_season)
        ms = res.window_milestones[season]
        out: dict[str, Any] = {'airport': args.airport, 'mode': f'constant {season}',
                               'dose_mg': doses[season] * MG_PER_KG, **ms}
    else:
        res = annualised(setup.chain, doses, args.flights_per_season)
        out = {'airport': args.airport, 'mode': 'annualised', **res.milestones,
               'dose_by_season_mg': res.dose_by_season_mg, 'windows': res.window_milestones,
               'flights_per_season': args.flights_per_season,
               'references': REFERENCE_MILESTONES}
    if not args.json:
        names = ('N25', 'N50', 'N75', 'N90')
        print(f'{args.airport} {out["mode"]} milestones (flight cycles to n % of the '
              'asymptotic loss)')
        print(f'  {"sample":<28}' + ''.join(f'{n:>8}' for n in names))
        label = f'{args.airport} {out["mode"]} (model)'
        print(f'  {label:<28}' + ''.join(f'{out[n]:>8.0f}' for n in names))
        if not args.season:
            for ref, vals in REFERENCE_MILESTONES.items():
                print(f'  {ref:<28}' + ''.join(f'{vals[n]:>8}' for n in names))
            print('  per-flight dose [mg]: ' + ', '.join(f'{s} {doses[s]:.0f}' for s in SEASONS))
    return out


def register(sub: Any, common: argparse.ArgumentParser) -> None:
    """Add ``baseline``, ``chain``, ``dose`` and ``milestones`` to the ``hpcfoul`` parser."""
    from .flightdata import add_source_options

    p = sub.add_parser('baseline', parents=[common], help='clean baseline and asymptotic loss')
    p.set_defaults(func=cmd_baseline)
    p = sub.add_parser('chain', parents=[common], help='Layers 2-4 on a per-flight dose CSV')
    p.set_defaults(func=cmd_chain)
    p.add_argument('--doses', required=True, help='CSV with header dose_mg, one flight per row')
    p.add_argument('--out', help='write the per-flight table to this CSV')
    p = sub.add_parser('dose', parents=[common], help='per-flight dose of one return flight')
    p.set_defaults(func=cmd_dose)
    p.add_argument('--airport', help='airport code (with --trajectory: of every row)')
    p.add_argument('--season', help='DJF, MAM, JJA or SON (with --trajectory: default auto)')
    p.add_argument('--sample-period', type=float, default=1.0, help='profile sampling [s]')
    p.add_argument('--trajectory', help='per-flight doses of a recorded trajectory/table '
                                        '(CSV or Parquet) instead of the generic profile')
    p.add_argument('--max-sample-gap', type=float, default=None,
                   help='--trajectory: longest integrated interval [s] (default as the node)')
    add_source_options(p, with_airport=False)
    p = sub.add_parser('milestones', parents=[common], help='N25..N90 for an airport')
    p.set_defaults(func=cmd_milestones)
    p.add_argument('--airport', required=True)
    g = p.add_mutually_exclusive_group()
    g.add_argument('--annualised', action='store_true', help='geometric mean of the four '
                                                            'season windows (default)')
    g.add_argument('--season', help='every flight in this season')
    p.add_argument('--flights-per-season', type=int, default=360)

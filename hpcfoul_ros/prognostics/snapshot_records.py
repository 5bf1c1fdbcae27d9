"""Engine condition monitoring snapshots as records: the channels, one validation, the CSV.

A snapshot is one completed flight's trend deltas in one regime (take-off or cruise):
EGT [K], fuel flow [%] and N2 [%] against a baseline model, each with an optional stated
sd (docs/design.md s.12). :func:`parse_snapshot` is the one validation of a snapshot's
text fields, for the ``hpcfoul estimate --snapshots`` CSV (:func:`read_snapshots`) and
the node's snapshot topic; the estimator is :mod:`.snapshots`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from ..core.configio import read_csv
from ..core.errors import HpcFoulError

__all__ = ['PARAMETERS', 'REGIMES', 'Snapshot', 'parse_snapshot', 'read_snapshots']

REGIMES = ('takeoff', 'cruise')
PARAMETERS = ('delta_egt_K', 'delta_wf_pct', 'delta_n2_pct')
# A snapshot delta beyond these is not a trend value (a unit error, a sensor fault).
_VALUE_LIMITS = {'delta_egt_K': 200.0, 'delta_wf_pct': 50.0, 'delta_n2_pct': 20.0}


@dataclass(frozen=True)
class Snapshot:
    """One snapshot: the completed flight ``cycle`` (1-based), its regime and values.

    ``values`` maps parameter -> (value, sigma or None: the default) for the parameters
    present (a missing value is left out).
    """

    cycle: int
    regime: str
    values: Mapping[str, tuple[float, float | None]]


def read_snapshots(path: str | Path, n_doses: int | None) -> list[Snapshot]:
    """Rows ``cycle,regime,<any of PARAMETERS>[,sigma_<parameter>]`` of a snapshot CSV.

    Cycles must not decrease and lie in 1..``n_doses``; a (cycle, regime) pair once; an
    unknown regime or column is refused naming the line or the column.
    """
    src = str(path)
    rows = read_csv(path, ('cycle', 'regime'))
    header = list(rows[0][1].keys())
    known = {'cycle', 'regime', *PARAMETERS, *(f'sigma_{p}' for p in PARAMETERS)}
    for col in header:
        if col is None or col not in known:
            raise HpcFoulError(f'{src}: column {col!r} is not a snapshot parameter; valid: '
                               f'cycle, regime, {", ".join(PARAMETERS)} and sigma_<parameter>')
    if not any(p in header for p in PARAMETERS):
        raise HpcFoulError(f'{src}: no parameter column; expected at least one of '
                           f'{", ".join(PARAMETERS)}')
    out: list[Snapshot] = []
    seen: set[tuple[int, str]] = set()
    prev = 0
    for line, rec in rows:
        if None in rec:
            raise HpcFoulError(f'{src}: line {line}: more fields than the header has')
        snap = parse_snapshot(rec, f'{src}: line {line}', n_doses)
        if snap.cycle < prev:
            raise HpcFoulError(f'{src}: line {line}: cycle {snap.cycle} is before the '
                               f"previous row's cycle {prev} (cycles must not decrease)")
        prev = snap.cycle
        if (snap.cycle, snap.regime) in seen:
            raise HpcFoulError(f'{src}: line {line}: a second {snap.regime} snapshot for '
                               f'cycle {snap.cycle}')
        seen.add((snap.cycle, snap.regime))
        if snap.values:
            out.append(snap)
    if not out:
        raise HpcFoulError(f'{src}: no snapshot values (every parameter cell is empty)')
    return out


def parse_snapshot(record: Mapping[str, str | None], where: str,
                   n_cycles: int | None) -> Snapshot:
    """One snapshot from text fields (a CSV row or a DiagnosticStatus's key-values).

    ``record``: ``cycle``, ``regime`` and any of :data:`PARAMETERS` / ``sigma_<p>``
    (blank or absent = missing); ``where`` prefixes errors (file and line, or topic);
    ``n_cycles``: the latest completed flight (None: no upper bound). The one
    validation of a snapshot, for the command and the node.
    """
    raw = (record.get('cycle') or '').strip()
    try:
        c = float(raw)
    except ValueError as err:
        raise HpcFoulError(f'{where}: cycle {raw!r} is not a number') from err
    if not math.isfinite(c) or c != int(c) or c < 1:
        raise HpcFoulError(f'{where}: cycle {raw!r} is outside the valid range: an integer '
                           '>= 1')
    cycle = int(c)
    if n_cycles is not None and cycle > n_cycles:
        raise HpcFoulError(f'{where}: cycle {cycle} is after the latest flight ({n_cycles} '
                           f'flights); valid range [1, {n_cycles}]')
    regime = (record.get('regime') or '').strip()
    if regime not in REGIMES:
        raise HpcFoulError(f'{where}: regime {regime!r} is not one of {", ".join(REGIMES)}')
    values: dict[str, tuple[float, float | None]] = {}
    for p in PARAMETERS:
        if not (record.get(p) or '').strip():
            continue
        v = _number(record, p, where)
        lim = _VALUE_LIMITS[p]
        if not -lim <= v <= lim:
            raise HpcFoulError(f'{where}: {p} {v!r} is outside the valid range '
                               f'[{-lim:g}, {lim:g}]')
        sigma = None
        if (record.get(f'sigma_{p}') or '').strip():
            sigma = _number(record, f'sigma_{p}', where)
            if not 0.0 < sigma <= lim:
                raise HpcFoulError(f'{where}: sigma_{p} {sigma!r} is outside the valid range '
                                   f'(0, {lim:g}]')
        values[p] = (v, sigma)
    return Snapshot(cycle, regime, values)


def _number(record: Mapping[str, str | None], key: str, where: str) -> float:
    raw = (record.get(key) or '').strip()
    try:
        return float(raw)
    except ValueError as err:
        raise HpcFoulError(f'{where}: {key} {raw!r} is not a number') from err


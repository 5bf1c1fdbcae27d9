"""Recorded flights in: ADS-B state vectors and QAR/FDR tables as SI arrays (docs/design.md s.9).

Input is a mapping of column name -> values as a file reader hands them over: a list of
strings (CSV; an empty cell is a missing value), or a numpy array (Parquet: float with
NaN for nulls, bool, ``datetime64``), or a list with ``None`` for nulls. Output is one
:class:`Trajectory` per aircraft, in SI, sorted by time, one row per time stamp.

Two layouts:

``adsb``
    The OpenSky state-vector layout used by the ``traffic`` library: ``timestamp``
    (ISO-8601, UTC when no offset is given; or epoch numbers whose unit - seconds,
    milliseconds, microseconds or nanoseconds - is the one that puts the stamps between
    1995 and 2100: the four ranges do not overlap; stamps that fit none, or a column
    mixing units, are refused with the dates they would give), ``icao24``, ``callsign``,
    ``latitude``, ``longitude`` [deg], ``altitude`` [ft, barometric, above mean sea
    level; metres only with ``altitude_unit='m'``], ``groundspeed`` [kt],
    ``vertical_rate`` [ft/min], optional ``onground`` (bool) and ``track`` [deg]. Other
    columns are ignored. The altitude unit is checked, not assumed
    (:func:`altitude_unit_evidence`): over climbing and descending stretches the altitude
    must change as fast as ``vertical_rate`` says; altitude in metres read as feet
    changes 0.3048 times as fast and is refused with that evidence.
``table``
    A QAR/FDR export with the user's column names and units: a column map
    ``quantity -> column`` and a unit for every quantity that has one (:data:`UNITS`).
    Required: ``time`` and one of ``altitude`` (above mean sea level, barometric) or
    ``height`` (above the airport); optional ``groundspeed``, ``vertical_rate``,
    ``onground`` (air/ground discrete: true/1 = on the ground), ``n1``, ``mach``,
    ``cas``, ``phase`` (the node's phase names), ``latitude``, ``longitude``. Nothing
    is guessed: a missing required column, a mapped column absent from the file, an
    unknown quantity or unit, or a missing unit is refused with one line naming it.

Messy rows are not bad input: rows without a time, rows without an altitude (except
rows flagged ``onground``: OpenSky leaves the barometric altitude empty on the ground, and
such a row is at the airport's height), or with an altitude outside [-2000, 60000] ft,
are dropped and counted; rows out of time order are sorted; of rows with the same time
stamp the first is kept and the others counted. An airborne altitude that jumps away from
both neighbours faster than any aircraft climbs (:func:`altitude_jumps`) is rejected (the
row is dropped, or kept without altitude when it is flagged on the ground) and counted.
A value that is not a number in a numeric column is refused (one line naming column and
row).

The cell rules live in :mod:`.columns`, the altitude checks in :mod:`.altitude_checks`;
their public names are re-exported here.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..chain.flight_profile import PHASES
from ..constants import FT_M, KT_M_PER_S
from ..errors import HpcFoulError
from .altitude_checks import (
    AltitudeUnitEvidence,
    altitude_jumps,
    altitude_unit_evidence,
    check_altitude_unit,
)
from .columns import (
    TIME_UNITS,
    boolean_column,
    coded_column,
    epoch_unit,
    number_column,
    stamp_column,
    string_column,
)

__all__ = [
    'ADSB_COLUMNS',
    'FT',
    'KT',
    'TABLE_QUANTITIES',
    'UNITS',
    'AltitudeUnitEvidence',
    'Trajectory',
    'adsb_trajectories',
    'altitude_jumps',
    'altitude_unit_evidence',
    'epoch_unit',
    'parse_column_map',
    'table_trajectory',
]

FT = FT_M  # international foot [m] (core.constants)
KT = KT_M_PER_S  # knot [m/s] (core.constants)
#: Required (True) and optional (False) columns of the ``adsb`` layout.
ADSB_COLUMNS: dict[str, bool] = {
    'timestamp': True, 'icao24': True, 'callsign': True, 'latitude': True, 'longitude': True,
    'altitude': True, 'groundspeed': True, 'vertical_rate': True, 'onground': False,
    'track': False,
}
_LENGTH = {'ft': FT, 'm': 1.0}
_SPEED = {'kt': KT, 'm_s': 1.0, 'km_h': 1.0 / 3.6}
#: Units accepted per ``table`` quantity -> factor to SI (None: no unit is taken).
UNITS: dict[str, dict[str, float | str] | None] = {
    'time': TIME_UNITS,
    'altitude': _LENGTH,
    'height': _LENGTH,
    'groundspeed': _SPEED,
    'cas': _SPEED,
    'vertical_rate': {'ft_min': FT / 60.0, 'm_s': 1.0},
    'n1': {'pct': 1.0},
    'latitude': {'deg': 1.0},
    'longitude': {'deg': 1.0},
    'mach': None,
    'onground': None,
    'phase': None,
}
TABLE_QUANTITIES: tuple[str, ...] = tuple(UNITS)
_ALT_RANGE_M = (-2000.0 * FT, 60000.0 * FT)


@dataclass(frozen=True)
class Trajectory:
    """One aircraft's recording in SI, sorted by time, one row per stamp.

    Attributes
    ----------
    stamp_ns : numpy.ndarray
        int64 time stamps [ns since the Unix epoch, UTC], strictly increasing.
    altitude_m : numpy.ndarray or None
        Barometric altitude above mean sea level [m] (ADS-B, table ``altitude``).
    height_m : numpy.ndarray or None
        Height above the airport [m] (table ``height``).
    groundspeed_m_s, vertical_rate_m_s, cas_m_s : numpy.ndarray or None
        [m/s]; NaN where a row has no value.
    onground : numpy.ndarray or None
        1.0 on the ground, 0.0 airborne, NaN unknown.
    n1_pct, mach : numpy.ndarray or None
        [% of reference], [-].
    latitude_deg, longitude_deg : numpy.ndarray or None
        [deg].
    phase : list of str or None
        Recorded phase names (table ``phase``).
    rows_dropped, duplicates : int
        Rows dropped (no time/altitude, implausible altitude) and repeated stamps dropped.
    altitude_jumps : int
        Airborne altitudes rejected as impossible jumps (:func:`altitude_jumps`).
    reordered : bool
        Whether the rows were out of time order.
    """

    icao24: str
    callsign: str
    stamp_ns: np.ndarray
    altitude_m: np.ndarray | None = None
    height_m: np.ndarray | None = None
    groundspeed_m_s: np.ndarray | None = None
    vertical_rate_m_s: np.ndarray | None = None
    onground: np.ndarray | None = None
    n1_pct: np.ndarray | None = None
    mach: np.ndarray | None = None
    cas_m_s: np.ndarray | None = None
    latitude_deg: np.ndarray | None = None
    longitude_deg: np.ndarray | None = None
    phase: list[str] | None = None
    rows_dropped: int = 0
    duplicates: int = 0
    reordered: bool = False
    altitude_jumps: int = 0
    extra: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.stamp_ns.size)

    @property
    def time_s(self) -> np.ndarray:
        """Seconds since the first stamp [s]."""
        return (self.stamp_ns - self.stamp_ns[0]) * 1e-9 if len(self) else np.zeros(0)



# ---------------------------------------------------------------- assembly
def _finish(stamp: np.ndarray, cols: dict[str, Any], icao24: str, callsign: str,
            ) -> Trajectory:
    """Drop unusable rows, sort by time, drop repeated stamps, reject altitude jumps."""
    key = 'altitude_m' if cols.get('altitude_m') is not None else 'height_m'
    ref = cols[key]
    lo, hi = _ALT_RANGE_M
    on = cols.get('onground')
    ground = (on == 1.0) if on is not None else np.zeros(stamp.size, dtype=bool)
    has_alt = np.isfinite(ref) & (ref >= lo) & (ref <= hi)
    keep = (stamp >= 0) & (has_alt | ground)
    idx = np.flatnonzero(keep)
    order = idx[np.argsort(stamp[idx], kind='stable')]
    reordered = bool(np.any(np.diff(stamp[idx]) < 0))
    s = stamp[order]
    first = np.ones(s.size, dtype=bool)
    first[1:] = s[1:] != s[:-1]
    rows = order[first]
    alt = np.where(has_alt[rows], ref[rows], np.nan)
    airborne_alt = np.where(ground[rows], np.nan, alt)
    jump = altitude_jumps((stamp[rows] - stamp[rows][0]) * 1e-9 if rows.size else
                          np.zeros(0), airborne_alt)
    alt[jump] = np.nan
    rows_kept = ~jump | ground[rows]
    dropped = int(keep.size - keep.sum()) + int(np.sum(~rows_kept))
    sel = rows[rows_kept]
    out: dict[str, Any] = {}
    for name, v in cols.items():
        if v is None:
            out[name] = None
        elif name == key:
            out[name] = alt[rows_kept]
        elif isinstance(v, list):
            out[name] = [v[i] for i in sel]
        else:
            out[name] = v[sel]
    return Trajectory(icao24=icao24, callsign=callsign, stamp_ns=stamp[sel], **out,
                      rows_dropped=dropped, duplicates=int(s.size - rows.size),
                      reordered=reordered, altitude_jumps=int(jump.sum()))


def _column_lengths(columns: Mapping[str, Any]) -> int:
    sizes = {len(v) for v in columns.values()}
    if len(sizes) > 1:
        raise HpcFoulError('columns have different lengths')
    return sizes.pop() if sizes else 0


def adsb_trajectories(columns: Mapping[str, Any], icao24: str | None = None,
                      altitude_unit: str = 'ft') -> dict[str, Trajectory]:
    """Trajectories of the ``adsb`` layout, one per ``icao24`` (or only ``icao24``).

    ``altitude_unit``: ``'ft'`` (the layout's unit) or ``'m'`` (a file whose altitude is
    in metres, converted); either way checked against the vertical rate
    (:func:`altitude_unit_evidence`) and refused when the evidence says the other unit.
    """
    if altitude_unit not in _LENGTH:
        raise HpcFoulError(f'--altitude-unit: {altitude_unit!r} is not one of ft, m')
    for name, required in ADSB_COLUMNS.items():
        if required and name not in columns:
            raise HpcFoulError(f'adsb: missing required column {name} (the file has: '
                               f'{", ".join(list(columns)[:12])})')
    n = _column_lengths(columns)
    # aircraft and callsigns as codes into their distinct values (issue 21 item 6)
    ids, id_code = coded_column(columns['icao24'], str.lower)
    wanted = [i for i in ids if i]
    if icao24 is not None:
        key = icao24.strip().lower()
        if key not in wanted:
            raise HpcFoulError(f'--icao24: {icao24!r} is not in the file (it has: '
                               f'{", ".join(wanted[:10])}{" ..." if len(wanted) > 10 else ""})')
        wanted = [key]
    stamp = stamp_column('timestamp', columns['timestamp'], 'adsb')
    calls, call_code = coded_column(columns['callsign'])
    named = np.array([bool(c) for c in calls], dtype=bool)[call_code]
    base = {
        'altitude_m': number_column('altitude', columns['altitude']) * _LENGTH[altitude_unit],
        'groundspeed_m_s': number_column('groundspeed', columns['groundspeed']) * KT,
        'vertical_rate_m_s': (number_column('vertical_rate', columns['vertical_rate'])
                              * (FT / 60.0)),
        'latitude_deg': number_column('latitude', columns['latitude']),
        'longitude_deg': number_column('longitude', columns['longitude']),
        'onground': (boolean_column('onground', columns['onground']) if 'onground' in columns
                     else None),
    }
    order = np.argsort(id_code, kind='stable')  # rows of an aircraft stay in file order
    sorted_code = id_code[order]
    out = {}
    for key in wanted:
        k = ids.index(key)
        rows = order[np.searchsorted(sorted_code, k, 'left'):
                     np.searchsorted(sorted_code, k, 'right')]
        if rows.size == n:  # one aircraft: its columns as they are, not copied
            cols, its_stamp, its_named = base, stamp, np.flatnonzero(named)
        else:
            cols = {c: (None if v is None else v[rows]) for c, v in base.items()}
            its_stamp, its_named = stamp[rows], rows[named[rows]]
        call = calls[call_code[its_named[0]]] if its_named.size else ''
        out[key] = _finish(its_stamp, cols, key, call)
    if not out:
        raise HpcFoulError('adsb: no row has an icao24')
    check = check_altitude_unit(list(out.values()), altitude_unit,
                                 'give --altitude-unit {unit} to convert it')
    check['altitude_unit'] = altitude_unit
    return {k: replace(t, extra={'altitude_unit_check': check}) for k, t in out.items()}


def parse_column_map(text: str | None, what: str) -> dict[str, str]:
    """``'a=x,b=y'`` -> ``{'a': 'x', 'b': 'y'}`` (``what`` names the option in errors)."""
    out: dict[str, str] = {}
    for part in (text or '').split(','):
        if not part.strip():
            continue
        key, sep, value = part.partition('=')
        key, value = key.strip(), value.strip()
        if not sep or not key or not value:
            raise HpcFoulError(f'{what}: {part.strip()!r} is not QUANTITY=VALUE')
        if key in out:
            raise HpcFoulError(f'{what}: {key} given twice')
        out[key] = value
    return out


def table_trajectory(columns: Mapping[str, Any], column_map: Mapping[str, str],
                     units: Mapping[str, str], name: str = 'table') -> Trajectory:
    """The :class:`Trajectory` of a QAR/FDR table (column map and units: module notes)."""
    for q in column_map:
        if q not in UNITS:
            raise HpcFoulError(f'--columns: unknown quantity {q!r}; expected one of '
                               f'{", ".join(TABLE_QUANTITIES)}')
    for q in units:
        if q not in UNITS:
            raise HpcFoulError(f'--units: unknown quantity {q!r}; expected one of '
                               f'{", ".join(q for q, u in UNITS.items() if u)}')
        if q not in column_map:
            raise HpcFoulError(f'--units: {q} has a unit but no column in --columns')
    if 'time' not in column_map:
        raise HpcFoulError('--columns: missing required column time (map it: time=NAME)')
    if ('altitude' in column_map) == ('height' in column_map):
        raise HpcFoulError('--columns: map exactly one of altitude (above mean sea level) or '
                           'height (above the airport)')
    for q, col in column_map.items():
        if col not in columns:
            raise HpcFoulError(f'--columns {q}={col}: the file has no column {col!r} (it has: '
                               f'{", ".join(list(columns)[:12])})')
        accepted = UNITS[q]
        unit = units.get(q)
        if accepted is None:
            if unit is not None:
                raise HpcFoulError(f'--units {q}={unit}: {q} takes no unit')
        elif unit is None:
            raise HpcFoulError(f'--units: no unit for {q} (give {q}=' + '|'.join(accepted) + ')')
        elif unit not in accepted:
            raise HpcFoulError(f'--units {q}={unit}: unknown unit; {q} takes '
                               f'{", ".join(accepted)}')
    _column_lengths({c: columns[c] for c in column_map.values()})
    stamp = stamp_column(column_map['time'], columns[column_map['time']], units['time'])
    cols: dict[str, Any] = {}
    for q, key in (('altitude', 'altitude_m'), ('height', 'height_m'),
                   ('groundspeed', 'groundspeed_m_s'), ('vertical_rate', 'vertical_rate_m_s'),
                   ('cas', 'cas_m_s'), ('n1', 'n1_pct'), ('mach', 'mach'),
                   ('latitude', 'latitude_deg'), ('longitude', 'longitude_deg')):
        if q in column_map:
            factor = 1.0 if UNITS[q] is None else float(UNITS[q][units[q]])  # type: ignore
            cols[key] = number_column(column_map[q], columns[column_map[q]]) * factor
    if 'onground' in column_map:
        cols['onground'] = boolean_column(column_map['onground'], columns[column_map['onground']])
    if 'phase' in column_map:
        phases = string_column(columns[column_map['phase']])
        for i, p in enumerate(phases):
            if p and p not in PHASES:
                raise HpcFoulError(f'column {column_map["phase"]}: row {i + 1}: {p[:40]!r} is '
                                   f'not one of {", ".join(PHASES)}')
        stamp = np.where(np.array([not p for p in phases], dtype=bool), -1, stamp)
        cols['phase'] = phases
    traj = _finish(stamp, cols, name, name)
    check: dict[str, Any] = {}
    if 'vertical_rate' in column_map:
        q = 'altitude' if 'altitude' in column_map else 'height'
        check = check_altitude_unit([traj], units[q],
                                     f'give --units {q}={{unit}} if so')
    return replace(traj, extra={'columns': dict(column_map), 'units': dict(units),
                                'altitude_unit_check': check})

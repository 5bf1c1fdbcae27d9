"""Columns of a recorded-flight file as arrays: numbers, strings, booleans, time stamps.

The cell rules of :mod:`hpcfoul_ros.core.data.trajectory` (docs/design.md s.9): a column
is a list of strings (CSV; an empty cell, ``nan``, ``null`` or ``None`` is a missing
value), a numpy array (Parquet) or a list with ``None`` for nulls. Missing numbers are
NaN, missing stamps -1; a cell that is not a number, boolean or stamp is refused with one
line naming the column and the row. Epoch stamps are checked against plausible dates
(:func:`epoch_unit`); ISO stamps go through the one ISO-8601 parser
(:mod:`hpcfoul_ros.core.isotime`).
"""

from __future__ import annotations

import datetime as _dt
import math
from typing import Any

import numpy as np

from ..errors import HpcFoulError
from ..isotime import parse_iso_ns_array

__all__ = [
    'PLAUSIBLE_EPOCH_S',
    'TIME_UNITS',
    'boolean_column',
    'coded_column',
    'epoch_unit',
    'number_column',
    'stamp_column',
    'string_column',
]

#: Time units of a stamp column -> ns per unit (``iso``: ISO-8601 text).
TIME_UNITS: dict[str, float | str] = {
    'iso': 'iso', 'epoch_s': 1e9, 'epoch_ms': 1e6, 'epoch_us': 1e3, 'epoch_ns': 1.0}
_TRUE = frozenset({'1', 'true', 't', 'yes', 'y'})
_FALSE = frozenset({'0', 'false', 'f', 'no', 'n'})
_NULLS = frozenset({'', 'nan', 'NaN', 'null', 'NULL', 'None'})


def _missing(v: Any) -> bool:
    if v is None:
        return True
    if isinstance(v, str):
        return v.strip() in _NULLS
    return isinstance(v, float) and math.isnan(v)


def number_column(name: str, values: Any) -> np.ndarray:
    """Float array of a numeric column, NaN for missing cells; refuse non-numbers."""
    if isinstance(values, np.ndarray) and values.dtype.kind in 'fiub':
        return values.astype(float)
    try:  # fast path: every cell a number (or 'nan')
        return np.array(values, dtype=float)
    except (TypeError, ValueError):
        pass
    return _cells(name, values, _number_cell, 'a number')


def _number_cell(v: Any) -> float:
    return float(v)  # TypeError / ValueError: not a number


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _text_array(values: Any) -> np.ndarray:
    """A text column as a stripped numpy str array, missing cells ``''``."""
    if not (isinstance(values, np.ndarray) and values.dtype.kind in 'US'):
        return np.array(string_column(values), dtype=str)
    a = np.strings.strip(values)
    as_bytes = a.dtype.kind == 'S'
    blank = np.zeros(a.shape, dtype=bool)
    for null in _NULLS:
        blank |= a == (null.encode() if as_bytes else null)
    if blank.any():
        a[blank] = b'' if as_bytes else ''
    return a


def string_column(values: Any) -> list[str]:
    """A text column as stripped str, missing cells ``''`` (one str object per distinct
    value when given a numpy str array, as :mod:`hpcfoul_ros.bag.flight_files` reads)."""
    if isinstance(values, np.ndarray) and values.dtype.kind in 'US':
        distinct, inverse = np.unique(values, return_inverse=True)
        clean = string_column(distinct.astype(str).tolist())
        return [clean[k] for k in inverse.tolist()]
    if isinstance(values, list) and all(type(v) is str for v in values):  # ~6x faster
        nulls = _NULLS
        return ['' if t in nulls else t for t in [v.strip() for v in values]]
    out = []
    for v in values:
        if isinstance(v, str):
            text = v.strip()
            out.append('' if text in _NULLS else text)
        else:
            out.append('' if _missing(v) else str(v).strip())
    return out


def coded_column(values: Any, fold: Any = None) -> tuple[list[str], np.ndarray]:
    """The distinct values of a text column (:func:`string_column`'s rules, then ``fold``,
    e.g. ``str.lower``), sorted, and each row's index into them (int64)."""
    if isinstance(values, np.ndarray) and values.dtype.kind in 'US':
        distinct, inverse = np.unique(values, return_inverse=True)
        raw = string_column(distinct.astype(str).tolist())
    else:
        index: dict[str, int] = {}
        texts = string_column(values)
        inverse = np.fromiter((index.setdefault(s, len(index)) for s in texts),
                              dtype=np.int64, count=len(texts))
        raw = list(index)
    if fold is not None:
        raw = [fold(s) for s in raw]
    labels = sorted(set(raw))
    at = {s: i for i, s in enumerate(labels)}
    remap = np.array([at[s] for s in raw], dtype=np.int64)
    return labels, remap[inverse.ravel()] if remap.size else np.zeros(0, np.int64)


def boolean_column(name: str, values: Any) -> np.ndarray:
    """1.0 / 0.0 / NaN of an on-ground discrete (true/false, 1/0, yes/no)."""
    if isinstance(values, np.ndarray) and values.dtype.kind in 'fiub':
        arr = values.astype(float)
        bad = np.isfinite(arr) & (arr != 0.0) & (arr != 1.0)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise HpcFoulError(f'column {name}: row {i + 1}: {arr[i]!r} is not 0/1 or true/false')
        return arr
    return _cells(name, values, _boolean_cell, '0/1 or true/false')


def _boolean_cell(v: Any) -> float:
    text = str(v).strip().lower()
    if text in _TRUE:
        return 1.0
    if text in _FALSE:
        return 0.0
    return {1.0: 1.0, 0.0: 0.0}[float(text)]  # ValueError / KeyError: not a discrete


def _cells(name: str, values: Any, cell: Any, expected: str) -> np.ndarray:
    """A column parsed cell by cell: NaN for a missing cell, ``cell(v)`` otherwise; the
    first cell ``cell`` refuses is named with its row and ``expected``."""
    if isinstance(values, np.ndarray) and values.dtype.kind == 'S':
        values = values.astype(str)
    out = np.empty(len(values))
    for i, v in enumerate(values):
        if _missing(v):
            out[i] = np.nan
            continue
        try:
            out[i] = cell(v)
        except (TypeError, ValueError, KeyError):
            raise HpcFoulError(f'column {name}: row {i + 1}: {str(v)[:40]!r} is not '
                               f'{expected}') from None
    return out


def stamp_column(name: str, values: Any, unit: str) -> np.ndarray:
    """int64 stamps [ns]; missing cells -> -1 (dropped later).

    ``unit``: ``iso``, ``epoch_s``/``_ms``/``_us``/``_ns``, or ``adsb`` (ISO strings, or
    epoch seconds/milliseconds by magnitude, see the module notes).
    """
    if isinstance(values, np.ndarray) and values.dtype.kind == 'M':
        ns = values.astype('datetime64[ns]').astype(np.int64)
        return np.where(np.isnat(values), -1, ns)
    if isinstance(values, np.ndarray) and values.dtype.kind in 'fiu':
        if unit == 'iso':
            raise HpcFoulError(f'column {name}: numbers, but the unit is iso')
        nums = values.astype(float)
    else:
        texts = _text_array(values)
        nums = None
        filled = texts[np.strings.str_len(texts) > 0]
        if unit != 'iso' and (unit != 'adsb' or (filled.size and _is_number(str(
                filled[0].decode() if isinstance(filled[0], bytes) else filled[0])))):
            nums = np.full(texts.size, np.nan)
            for i, s in enumerate(texts.astype(str).tolist()):
                if not s:
                    continue
                try:
                    nums[i] = float(s)
                except ValueError:
                    if unit != 'adsb':
                        raise HpcFoulError(f'column {name}: row {i + 1}: {s[:40]!r} is not '
                                           f'a number ({unit})') from None
                    nums = None
                    break
        if nums is None:
            return parse_iso_ns_array(texts, f'column {name}', empty=-1)
    ok = np.isfinite(nums)
    if np.any(nums[ok] < 0):
        raise HpcFoulError(f'column {name}: negative epoch time (before 1970-01-01)')
    if unit == 'adsb':
        unit = epoch_unit(name, nums[ok])
    factor = float(TIME_UNITS[unit])  # type: ignore[index]
    _check_dates(name, unit, nums[ok])
    out = np.full(nums.size, -1, dtype=np.int64)
    v = nums[ok]
    if factor >= 1.0 and np.all(v == np.floor(v)):  # whole numbers: exact integer ns
        out[ok] = v.astype(np.int64) * int(factor)
    else:
        out[ok] = np.rint(v * factor).astype(np.int64)
    return out


#: Plausible stamps of a recorded flight [s since the epoch]: 1995-01-01 .. 2100-01-01.
PLAUSIBLE_EPOCH_S = (788_918_400.0, 4_102_444_800.0)
_EPOCH_FACTORS = (('epoch_s', 1.0), ('epoch_ms', 1e3), ('epoch_us', 1e6), ('epoch_ns', 1e9))


def _date(seconds: float) -> str:
    if not -6e10 < seconds < 2.5e11:
        return f'{seconds:.3g} s after 1970'
    when = _dt.datetime(1970, 1, 1, tzinfo=_dt.UTC) + _dt.timedelta(seconds=seconds)
    return when.strftime('%Y-%m-%dT%H:%M:%SZ')


def epoch_unit(name: str, values: np.ndarray) -> str:
    """The epoch unit (``epoch_s``/``_ms``/``_us``/``_ns``) putting ``values`` in 1995-2100.

    The four plausible ranges are disjoint (each is 1000 times the previous and spans a
    factor 5.2), so at most one unit fits; none fitting, or values fitting different
    units, is refused with one line giving the evidence.
    """
    v = np.asarray(values, float)
    if v.size == 0:
        return 'epoch_s'
    lo, hi = PLAUSIBLE_EPOCH_S
    fits = [(u, f) for u, f in _EPOCH_FACTORS if np.all((v >= lo * f) & (v <= hi * f))]
    if fits:
        return fits[0][0]
    per_row = {u for u, f in _EPOCH_FACTORS for x in (v.min(), v.max())
               if lo * f <= x <= hi * f}
    if len(per_row) > 1:
        raise HpcFoulError(f'column {name}: mixes epoch units ({" and ".join(sorted(per_row))}'
                           f' between {v.min():.0f} and {v.max():.0f})')
    raise HpcFoulError(f'column {name}: epoch numbers {v.min():.0f}..{v.max():.0f} are no '
                       'plausible date (1995-2100) in seconds, milliseconds, microseconds or '
                       'nanoseconds')


def _check_dates(name: str, unit: str, values: np.ndarray) -> None:
    """Refuse stamps that the given epoch unit puts outside 1995-2100 (one line)."""
    if values.size == 0:
        return
    factor = dict(_EPOCH_FACTORS)[unit]
    lo, hi = PLAUSIBLE_EPOCH_S
    first, last = float(values.min()) / factor, float(values.max()) / factor
    if first < lo or last > hi:
        hint = ''
        try:
            hint = f'; the numbers fit {epoch_unit(name, values)}'
        except HpcFoulError:
            pass
        raise HpcFoulError(f'column {name}: as {unit} the stamps run {_date(first)} .. '
                           f'{_date(last)}, outside 1995-2100{hint}')

"""The one ISO-8601 time parser: text -> integer nanoseconds since the Unix epoch (UTC).

Used wherever a date or date-time is read (recorded-flight stamps, ``make-bag --start``,
the flight publisher's ``--date``, ``fleet-wash --at``). The rules, one implementation
for a single text (:func:`parse_iso_ns`) and a column of them (:func:`parse_iso_ns_array`,
which the single form calls):

- ``YYYY-MM-DD``, then optionally ``T`` (or ``t`` or a space) and ``HH``, ``HH:MM``,
  ``HH:MM:SS`` or ``HH:MM:SS.fff`` (``.`` or ``,``; up to nine digits count, later
  ones are dropped), then optionally ``Z`` or an offset ``+HH``, ``+HHMM``, ``+HH:MM``
  (or ``-``); spaces around the text are ignored;
- a date alone is 00:00 UTC, a time without offset is UTC, an offset is kept (the
  instant is converted to UTC);
- the result is an exact integer (no float on the way: nanosecond stamps exceed a
  float's 53-bit mantissa), representable as int64 nanoseconds (years 1678-2261).

Vectorised over numpy character codes: a column of 200,000 stamps parses in a few tens
of milliseconds and no Python object per row.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np

from .errors import HpcFoulError

__all__ = ['parse_iso_ns', 'parse_iso_ns_array']

_NS_PER_S = 10**9
_WHY = 'is not an ISO-8601 date or date-time (UTC unless it carries an offset)'
# seconds since the epoch representable in int64 nanoseconds, with the fraction
_S_MAX = (2**63 - 1) // _NS_PER_S - 1
# The layout of a text whose digits are replaced by 0 (one per distinct layout, not per row)
_LAYOUT = re.compile(r'0000-(?P<month>00)-(?P<day>00)'
                     r'(?:[Tt ](?P<hour>00)(?::(?P<minute>00)(?::(?P<second>00)'
                     r'(?:[.,](?P<frac>0+))?)?)?'
                     r'(?P<zone>[Zz]|(?P<sign>[+-])(?P<off_h>00)(?::?(?P<off_m>00))?)?)?')


def _codes(texts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n, width) uint8 character codes (NUL-padded; a non-ASCII character becomes 1, which
    no layout has) and each text's layout with its digits as ``0``, as bytes."""
    a = np.ascontiguousarray(texts)
    n = a.size
    width = a.dtype.itemsize // (4 if a.dtype.kind == 'U' else 1)
    if n == 0 or width == 0:
        return np.zeros((n, 1), np.uint8), np.zeros(n, 'S1')
    raw = a.view(np.uint32 if a.dtype.kind == 'U' else np.uint8).reshape(n, width)
    over = raw > 127
    codes = (np.where(over, 1, raw) if over.any() else raw).astype(np.uint8)
    digit = (codes >= 48) & (codes <= 57)
    layout = np.where(digit, np.uint8(48), codes)
    return codes, layout.view(f'S{width}').reshape(n)


def _digits(codes: np.ndarray, span: tuple[int, int], keep: int | None = None) -> np.ndarray:
    lo, hi = span
    d = codes[:, lo:hi].astype(np.int64) - 48
    scale = 10 ** np.arange(hi - lo - 1, -1, -1, dtype=np.int64)
    if keep is not None:  # a fraction as ``keep`` digits (later ones dropped)
        d, scale = d[:, :keep], 10 ** np.arange(keep - 1, keep - 1 - min(keep, hi - lo), -1)
    return d @ scale


def _parse_layout(codes: np.ndarray, m: re.Match[str]) -> tuple[np.ndarray, ...]:
    """Seconds, ns of the second and validity of rows sharing the layout matched by ``m``."""
    n = codes.shape[0]
    zero = np.zeros(n, np.int64)

    def field(name: str) -> np.ndarray:
        return zero if m.group(name) is None else _digits(codes, m.span(name))

    year = _digits(codes, (0, 4))
    month, day, hour, minute, second = (field(k) for k in
                                        ('month', 'day', 'hour', 'minute', 'second'))
    off_h, off_m = field('off_h'), field('off_m')
    frac_ns = zero if m.group('frac') is None else _digits(codes, m.span('frac'), keep=9)
    sign = -1 if m.group('sign') == '-' else 1
    start = ((year - 1970) * 12 + np.clip(month, 1, 12) - 1).astype('datetime64[M]')
    first_day = start.astype('datetime64[D]')
    days_in = ((start + 1).astype('datetime64[D]') - first_day).astype(np.int64)
    ok = ((year >= 1) & (month >= 1) & (month <= 12) & (day >= 1) & (day <= days_in)
          & (hour < 24) & (minute < 60) & (second < 60) & (off_h < 24) & (off_m < 60))
    seconds = (first_day.astype(np.int64) + day - 1) * 86400 + hour * 3600 + minute * 60 \
        + second - sign * (off_h * 3600 + off_m * 60)
    ok &= np.abs(seconds) <= _S_MAX
    return seconds, frac_ns, ok


def _parse(texts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Seconds [int64] and nanoseconds of the second of each text, and where it is bad."""
    codes, layout = _codes(texts)
    n = codes.shape[0]
    seconds, frac_ns = np.zeros(n, np.int64), np.zeros(n, np.int64)
    bad = np.ones(n, dtype=bool)
    if n and bool((layout == layout[0]).all()):  # the usual file: one layout
        distinct, inverse = layout[:1], np.zeros(n, np.int64)
    else:
        distinct, inverse = np.unique(layout, return_inverse=True)
    for k, pattern in enumerate(distinct.tolist()):
        m = _LAYOUT.fullmatch(pattern.decode('ascii', 'replace'))
        if m is None:
            continue
        rows = slice(None) if distinct.size == 1 else np.flatnonzero(inverse == k)
        s, f, ok = _parse_layout(codes[rows], m)
        seconds[rows], frac_ns[rows], bad[rows] = np.where(ok, s, 0), np.where(ok, f, 0), ~ok
    return seconds, frac_ns, bad


def _text_array(texts: Any) -> np.ndarray:
    a = texts if isinstance(texts, np.ndarray) else np.asarray(list(texts), dtype=str)
    if a.dtype.kind not in 'US':
        a = a.astype(str)
    return np.strings.strip(a.ravel())


def parse_iso_ns_array(texts: Any, field: str = 'time', empty: int | None = None,
                       ) -> np.ndarray:
    """int64 ns since 1970-01-01 UTC of each ISO-8601 text (the rules in the module notes).

    ``texts``: a numpy str/bytes array or a sequence of str. ``empty``: the value of an
    empty text (a missing cell); None refuses it like any bad text. Raises
    :class:`HpcFoulError` naming ``field``, the first bad row (1-based) and its value.
    """
    a = _text_array(texts)
    seconds, frac_ns, bad = _parse(a)
    blank = np.strings.str_len(a) == 0
    if empty is not None:
        bad &= ~blank
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        value = a[i].decode('utf-8', 'replace') if a.dtype.kind == 'S' else str(a[i])
        raise HpcFoulError(f'{field}: row {i + 1}: {value[:40]!r} {_WHY}')
    out = seconds * _NS_PER_S + frac_ns
    if empty is not None:
        out[blank] = empty
    return out


def parse_iso_ns(text: str, field: str = 'time') -> int:
    """``text`` (ISO 8601 date or date-time) as integer ns since 1970-01-01 UTC.

    Raises :class:`HpcFoulError` naming ``field`` and the value if it is not one.
    """
    if not isinstance(text, str):
        raise HpcFoulError(f'{field}: {str(text)[:40]!r} {_WHY}')
    seconds, frac_ns, bad = _parse(_text_array([text]))
    if bad[0]:
        raise HpcFoulError(f'{field}: {text.strip()[:40]!r} {_WHY}')
    return int(seconds[0]) * _NS_PER_S + int(frac_ns[0])

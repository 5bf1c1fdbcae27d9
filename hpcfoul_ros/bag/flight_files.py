"""Flight-data files <-> columns, and the provenance an imported bag carries.

:func:`read_columns` hands a file's columns to :mod:`hpcfoul_ros.core.data.trajectory`,
which does all parsing, units and validation. Formats, by suffix:

- CSV (any other suffix): cells stay strings (an empty cell is a missing value);
- Parquet (``.parquet``, ``.pq``; as ``traffic``'s ``Flight.to_parquet()`` writes it,
  dictionary-encoded and tz-aware columns included) and Feather (``.feather``,
  ``.arrow``; ``to_feather()``): numpy arrays (numbers as float with NaN for nulls,
  booleans as float 1/0/NaN, time stamps as ``datetime64[ns]`` UTC) or lists of strings;
- JSON (``.json``, ``.json.gz``; the ``traffic`` sample files, pandas ``to_json``): a
  list of records or a mapping column -> {row: value}; numbers, booleans and nulls as
  above, time stamps as the numbers or strings the file holds;
- pickles (``.pkl``, ``.pkl.gz``, ``.pickle``) are refused by name: unpickling runs
  code from the file.

:func:`write_columns` writes columns back as CSV or Parquet (fixtures, tests).

An imported bag records in its ``metadata.yaml`` ``custom_data`` (:data:`CUSTOM_KEYS`) how
N1, Mach and the phase were obtained (:func:`bag_custom_data`); :func:`bag_marks` reads
that back, so ``hpcfoul replay BAG`` and the node's bag replay say when N1 was estimated.
"""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..core.errors import HpcFoulError

__all__ = ['CUSTOM_KEYS', 'FLIGHT_FILE_SUFFIXES', 'PARQUET_SUFFIXES', 'bag_custom_data',
           'bag_marks', 'read_columns', 'write_columns']

PARQUET_SUFFIXES = ('.parquet', '.pq')
FEATHER_SUFFIXES = ('.feather', '.arrow')
JSON_SUFFIXES = ('.json', '.json.gz')
PICKLE_SUFFIXES = ('.pkl', '.pkl.gz', '.pickle')
#: Every suffix :func:`read_columns` reads (CSV: ``.csv``, ``.csv.gz`` is not read).
FLIGHT_FILE_SUFFIXES = ('.csv', *PARQUET_SUFFIXES, *FEATHER_SUFFIXES, *JSON_SUFFIXES)
#: ``metadata.yaml`` ``custom_data`` keys of an imported bag: where each signal came from.
CUSTOM_KEYS = {'n1': 'hpcfoul_ros.n1', 'mach': 'hpcfoul_ros.mach',
               'flight_phase': 'hpcfoul_ros.flight_phase', 'source': 'hpcfoul_ros.source',
               'airports': 'hpcfoul_ros.airports'}


def _is_parquet(path: Path) -> bool:
    return path.suffix.lower() in PARQUET_SUFFIXES


def _read_csv(path: Path) -> dict[str, list[str]]:
    try:
        with path.open(newline='', encoding='utf-8-sig') as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            if not header:
                raise HpcFoulError(f'{path}: empty file (expected a header row)')
            names = [h.strip() for h in header]
            if len(set(names)) != len(names):
                dup = next(n for n in names if names.count(n) > 1)
                raise HpcFoulError(f'{path}: column {dup!r} appears twice in the header')
            cols: list[list[str]] = [[] for _ in names]
            width = len(names)
            for line, row in enumerate(reader, start=2):
                if not row:
                    continue
                if len(row) != width:
                    raise HpcFoulError(f'{path}: line {line}: {len(row)} cells, the header has '
                                       f'{width}')
                for c, cell in zip(cols, row):
                    c.append(cell)
    except UnicodeDecodeError as err:
        raise HpcFoulError(f'{path}: not UTF-8 text ({err.reason})') from err
    except csv.Error as err:
        raise HpcFoulError(f'{path}: not a CSV file ({err})') from err
    return dict(zip(names, cols))


def _suffix(path: Path) -> str:
    name = path.name.lower()
    for suffix in (*PICKLE_SUFFIXES, *JSON_SUFFIXES, *FEATHER_SUFFIXES, *PARQUET_SUFFIXES,
                   '.csv.gz', '.gz', '.zip', '.bz2', '.xz', '.7z', '.zst'):
        if name.endswith(suffix):
            return suffix
    return path.suffix.lower()


def _arrow_columns(table: Any) -> dict[str, Any]:
    return {name: _arrow_column(table.column(name)) for name in table.column_names}


def _arrow_numbers(col: Any, typ: Any, dtype: Any) -> tuple[np.ndarray, np.ndarray | None]:
    """A column cast to ``typ`` as numpy ``dtype`` values and its null mask (None: no null).

    Read from the Arrow buffers: pyarrow's ``to_numpy`` and ``fill_null`` import pandas
    (~0.3 s, ~50 MB), which nothing here needs.
    """
    import pyarrow as pa

    # numbers and booleans converted by numpy: an Arrow cast imports pyarrow.compute (~0.1 s)
    t = col.type
    native = None
    if pa.types.is_integer(t) or pa.types.is_floating(t):
        kind = 'f' if pa.types.is_floating(t) else 'i' if pa.types.is_signed_integer(t) else 'u'
        native = np.dtype(f'{kind}{t.bit_width // 8}')
    arr = (col if native is not None or pa.types.is_boolean(t) or t == typ
           else col.cast(typ)).combine_chunks()
    n, off = len(arr), arr.offset
    valid, data = arr.buffers()[:2]
    if pa.types.is_boolean(arr.type):
        vals = _bits(data, off, n).astype(dtype)
    else:
        vals = np.frombuffer(data, dtype=native or dtype, count=off + n)[off:].astype(dtype)
    if not arr.null_count:
        return vals, None
    return vals, ~_bits(valid, off, n)


def _bits(buffer: Any, offset: int, n: int) -> np.ndarray:
    """Bits ``offset .. offset + n - 1`` of an Arrow bitmap buffer (values of a boolean
    column, or validity: False for a null) as a bool array."""
    return np.unpackbits(np.frombuffer(buffer, dtype=np.uint8),
                         bitorder='little')[offset:offset + n].astype(bool)


def _arrow_column(col: Any) -> Any:
    import pyarrow as pa

    if pa.types.is_dictionary(col.type):  # pandas categoricals (traffic's icao24 ...)
        import pyarrow.compute as pc  # only here: its import costs ~0.1 s

        col = pc.cast(col, col.type.value_type)
    t = col.type
    if pa.types.is_timestamp(t):
        # stored as int64 since the epoch, UTC (naive stamps are UTC, docs/design.md s.9)
        ticks, null = _arrow_numbers(pa.chunked_array([col.combine_chunks().view(pa.int64())]),
                                     pa.int64(), np.int64)
        out = ticks.astype(f'datetime64[{t.unit}]').astype('datetime64[ns]')
        if null is not None:
            out[null] = np.datetime64('NaT')
        return out
    if pa.types.is_boolean(t) or pa.types.is_integer(t) or pa.types.is_floating(t):
        vals, null = _arrow_numbers(col, pa.float64(), np.float64)
        if null is not None:
            vals[null] = np.nan
        return vals
    return _arrow_text(col)


def _arrow_text(col: Any) -> np.ndarray:
    """A text column as a numpy bytes array if ASCII (else str; null -> empty), from the
    Arrow buffers: no Python object per row, one byte per character (issue 21 item 6)."""
    import pyarrow as pa

    wide = pa.types.is_large_string(col.type)
    arr = (col if wide or pa.types.is_string(col.type) else col.cast(pa.large_string())
           ).combine_chunks()
    wide = pa.types.is_large_string(arr.type)
    n = len(arr)
    _, offs, data = arr.buffers()
    offsets = np.frombuffer(offs, dtype=np.int64 if wide else np.int32,
                            count=arr.offset + n + 1)[arr.offset:].astype(np.int64)
    raw = (np.frombuffer(data, dtype=np.uint8, count=int(offsets[-1]))[offsets[0]:]
           if data is not None else np.zeros(0, np.uint8))
    if raw.size and raw.max() >= 128:
        return np.array(['' if v is None else v for v in arr.to_pylist()], dtype=str)
    lengths = np.diff(offsets)
    width = max(int(lengths.max()) if n else 0, 1)
    if n and np.all(lengths == width):
        chars = raw.reshape(n, width)
    else:
        chars = np.zeros((n, width), np.uint8)
        row = np.repeat(np.arange(n), lengths)
        chars[row, np.arange(raw.size) - np.repeat(offsets[:-1] - offsets[0], lengths)] = raw
    out = chars.view(f'S{width}').reshape(n)
    if arr.null_count:
        out[~_bits(arr.buffers()[0], arr.offset, n)] = b''
    return out


def _pyarrow(path: Path) -> Any:
    # Unless the user chose one: Arrow buffers from the C library's allocator, which gives
    # the read buffers back (pyarrow's default mimalloc pool keeps ~15-30 MB more of the
    # import's peak RSS, issue 21 item 6). Read when pyarrow loads, so set before.
    os.environ.setdefault('ARROW_DEFAULT_MEMORY_POOL', 'system')
    try:
        import pyarrow as pa
    except ModuleNotFoundError as err:  # requirements.txt installs it
        raise HpcFoulError(f'{path}: reading Parquet/Feather needs pyarrow (pip install '
                           'pyarrow)') from err
    return pa


def _read_parquet(path: Path) -> dict[str, Any]:
    pa = _pyarrow(path)
    import pyarrow.parquet as pq
    # A column at a time (the whole table's read buffers cost ~6x the table); each column
    # is copied into numpy, nothing Arrow is kept.
    try:
        pf = pq.ParquetFile(path, pre_buffer=False)
        return {name: _arrow_column(pf.read(columns=[name], use_threads=False).column(0))
                for name in pf.schema_arrow.names}
    except (pa.ArrowInvalid, pa.ArrowIOError) as err:
        if isinstance(err, OSError) and not isinstance(err, pa.ArrowInvalid):
            raise
        raise HpcFoulError(f'{path}: not a readable Parquet file ({err})') from err


def _read_feather(path: Path) -> dict[str, Any]:
    pa = _pyarrow(path)
    import pyarrow.feather as feather
    try:
        table = feather.read_table(path)
    except (pa.ArrowInvalid, pa.ArrowIOError) as err:
        if isinstance(err, OSError) and not isinstance(err, pa.ArrowInvalid):
            raise
        raise HpcFoulError(f'{path}: not a readable Feather file ({err})') from err
    return _arrow_columns(table)


def _json_column(name: str, values: list[Any]) -> Any:
    kinds = {type(v) for v in values if v is not None}
    if kinds <= {bool}:
        return np.array([np.nan if v is None else float(v) for v in values])
    if kinds <= {int, float}:
        return np.array([np.nan if v is None else v for v in values], dtype=float)
    return ['' if v is None else str(v) for v in values]


def _read_json(path: Path) -> dict[str, Any]:
    import gzip
    import json

    try:
        if path.name.lower().endswith('.gz'):
            with gzip.open(path, 'rt', encoding='utf-8') as fh:
                data = json.load(fh)
        else:
            with path.open(encoding='utf-8') as fh:
                data = json.load(fh)
    except (gzip.BadGzipFile, EOFError) as err:
        raise HpcFoulError(f'{path}: not a gzip file ({err})') from err
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise HpcFoulError(f'{path}: not a JSON file ({err})') from err
    if isinstance(data, dict) and all(isinstance(v, dict) for v in data.values()):
        keys = list(next(iter(data.values()), {}))  # pandas orient='columns'
        cols = {name: [col.get(k) for k in keys] for name, col in data.items()}
    elif isinstance(data, dict) and all(isinstance(v, list) for v in data.values()):
        cols = {str(k): v for k, v in data.items()}
    elif isinstance(data, list) and all(isinstance(r, dict) for r in data):
        names = list(dict.fromkeys(k for r in data for k in r))
        cols = {name: [r.get(name) for r in data] for name in names}
    else:
        raise HpcFoulError(f'{path}: JSON is neither a list of records nor a mapping of '
                           'columns')
    return {name: _json_column(name, v) for name, v in cols.items()}


def read_columns(path: str | Path) -> dict[str, Any]:
    """Columns of a flight-data file, by column name (formats in the module notes)."""
    p = Path(path)
    if not p.is_file():
        if not p.exists():
            raise HpcFoulError(f'{p}: no such file')
        raise HpcFoulError(f'{p}: not a file')
    suffix = _suffix(p)
    if suffix in PICKLE_SUFFIXES:
        raise HpcFoulError(f'{p}: a pickle ({suffix}) is not read (unpickling runs code from '
                           'the file); write it as Parquet, e.g. traffic Flight.to_parquet()')
    if suffix in PARQUET_SUFFIXES:
        return _read_parquet(p)
    if suffix in FEATHER_SUFFIXES:
        return _read_feather(p)
    if suffix in JSON_SUFFIXES:
        return _read_json(p)
    if suffix in ('.csv.gz', '.gz', '.zip', '.bz2', '.xz', '.7z', '.zst'):
        raise HpcFoulError(f'{p}: a compressed file ({suffix}) is not read; decompress it, '
                           'or use .json.gz, .parquet or .feather')
    return _read_csv(p)


def write_columns(columns: Mapping[str, Any], path: str | Path) -> Path:
    """Write columns as CSV or (by suffix) Parquet; numbers in CSV via ``str``."""
    p = Path(path)
    if _is_parquet(p):
        import pyarrow as pa
        import pyarrow.parquet as pq

        pq.write_table(pa.table({k: (v if isinstance(v, np.ndarray) else list(v))
                                 for k, v in columns.items()}), p)
        return p
    names = list(columns)
    with p.open('w', newline='', encoding='utf-8') as fh:
        w = csv.writer(fh)
        w.writerow(names)
        for row in zip(*(columns[n] for n in names)):
            w.writerow(row)
    return p


def bag_custom_data(series: Any, source: str) -> dict[str, str]:
    """The ``custom_data`` of a bag imported from a
    :class:`~hpcfoul_ros.core.data.flight_series.FlightSeries` read from file ``source``."""
    est = 'estimated: flight-profile schedule (config/flight_profile.yaml)'
    return {CUSTOM_KEYS['n1']: est if series.n1_estimated else 'recorded',
            CUSTOM_KEYS['mach']: ('estimated: flight profile or CAS' if series.mach_estimated
                                  else 'recorded'),
            CUSTOM_KEYS['flight_phase']: ('detected: docs/flightdata.md rules'
                                          if series.phases_detected else 'recorded'),
            CUSTOM_KEYS['source']: f'{source} ({series.icao24})'}


def bag_marks(bag: str | Path) -> dict[str, Any]:
    """``n1_estimated``/``mach_estimated``/``phases_detected`` of an imported bag ({} if none)."""
    from .layout import resolve_bag

    try:
        meta = resolve_bag(bag).metadata or {}
    except (HpcFoulError, OSError):
        return {}
    custom = meta.get('custom_data') or {}
    if not isinstance(custom, dict) or CUSTOM_KEYS['n1'] not in custom:
        return {}
    out = {'n1_estimated': str(custom[CUSTOM_KEYS['n1']]).startswith('estimated'),
           'mach_estimated': str(custom.get(CUSTOM_KEYS['mach'], '')).startswith('estimated'),
           'phases_detected': str(custom.get(CUSTOM_KEYS['flight_phase'], '')).startswith(
               'detected'),
           'source': custom.get(CUSTOM_KEYS['source'])}
    try:  # airports the bag records without a profile of their own (hpcfoul import)
        extra = json.loads(custom.get(CUSTOM_KEYS['airports']) or '{}')
    except ValueError:
        extra = {}
    if isinstance(extra, dict) and extra:
        out['profiles'] = {str(c): 'default (environments.yaml default_profile)'
                           for c in sorted(extra)}
    return out

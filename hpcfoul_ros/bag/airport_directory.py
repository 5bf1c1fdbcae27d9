"""The world's airports from the ``airportsdata`` package, as a core :class:`AirportDirectory`.

``airportsdata`` (PyPI, MIT licence) ships one CSV of about 28,000 airports and strips
with ICAO and IATA codes, name, aerodrome reference point and elevation (feet above mean
sea level). It is read once per process, only the six columns used, into arrays
(``airportsdata.load`` builds a dict of eleven fields per airport: ~35 MB and ~0.2 s an
import does not need, issue 21 item 6); elevations become metres. A row without an ICAO
code is left out and a repeated ICAO code keeps its last row, as ``airportsdata.load``
keyed by ICAO does.
"""

from __future__ import annotations

import csv
from array import array
from functools import lru_cache
from importlib import resources

import numpy as np

from ..core.constants import FT_M
from ..core.data.airports import AirportDirectory
from ..core.errors import HpcFoulError

__all__ = ['load_airport_directory']

_COLUMNS = ('icao', 'iata', 'name', 'elevation', 'lat', 'lon')


def _number(text: str) -> float:
    return float(text) if text.strip() else 0.0


@lru_cache(maxsize=1)
def load_airport_directory() -> AirportDirectory:
    """The ``airportsdata`` table (refused with one line when the package is missing)."""
    try:
        import airportsdata
    except ModuleNotFoundError as err:  # requirements.txt installs it
        raise HpcFoulError('airports: the airportsdata package is not installed '
                           '(pip install airportsdata)') from err
    table = resources.files(airportsdata).joinpath('airports.csv')
    with table.open(encoding='utf-8', newline='') as fh:
        reader = csv.reader(fh)
        header = next(reader, [])
        missing = [c for c in _COLUMNS if c not in header]
        if missing:
            raise HpcFoulError(f'airports: {table} has no column {missing[0]} (it has: '
                               f'{", ".join(header[:12])})')
        at = [header.index(c) for c in _COLUMNS]
        codes: tuple[list[str], list[str], list[str]] = ([], [], [])
        numbers = (array('d'), array('d'), array('d'))  # no float object kept per airport
        for row in reader:
            if len(row) == len(header) and row[at[0]]:
                for col, i in zip(codes, at):
                    col.append(row[i])
                for num, i in zip(numbers, at[3:]):
                    num.append(_number(row[i]))
    icao = np.array(codes[0], dtype=str)
    _, last = np.unique(icao[::-1], return_index=True)
    keep = np.sort(icao.size - 1 - last)  # a repeated ICAO code: its last row
    elevation_ft, lat, lon = (np.frombuffer(num, dtype=float)[keep] for num in numbers)
    version = getattr(airportsdata, '__version__', '')
    return AirportDirectory(
        icao=icao[keep],
        iata=np.array(codes[1], dtype=str)[keep],
        name=np.array(codes[2], dtype=object)[keep],
        latitude_deg=lat,
        longitude_deg=lon,
        elevation_m=elevation_ft * FT_M,
        source=f'airportsdata {version}'.strip())

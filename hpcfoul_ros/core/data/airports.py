"""Any airport of the world: a directory of positions and elevations, and the codes it gives.

:class:`AirportDirectory` holds a table of airports as arrays (ICAO and IATA codes, name,
aerodrome reference point, elevation) - the ``airportsdata`` package's table in practice
(loaded outside core by :func:`hpcfoul_ros.bag.airport_directory.load_airport_directory`).
:class:`AirportIndex` joins it to the configured environments: an airport that has an
entry in ``environments.yaml`` keeps that entry's code (``RAK``, ``BCN``, matched by its
IATA or ICAO code), its position and elevation; any other airport is known by its ICAO
code (``EHAM``) and gets the file's default profile
(:meth:`~hpcfoul_ros.core.chain.environment.EnvironmentSet.with_airports`).

Nearest airport to a fix: the nearest airport with an IATA code within the radius (the
airports airliners use; a helipad or strip beside a large airport never captures its
fixes), else the nearest of any kind; a configured airport with a position competes on
distance like the others.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..chain.environment import EnvironmentSet, great_circle_km
from ..errors import HpcFoulError

__all__ = ['Airport', 'AirportDirectory', 'AirportIndex']


@dataclass(frozen=True)
class Airport:
    """One airport as the data path uses it.

    Attributes
    ----------
    code : str
        The code outputs and the ``airport`` topic carry: the configured code when the
        environments file has the airport, else its ICAO code.
    name : str
    latitude_deg, longitude_deg : float or None
        Aerodrome reference point [deg, WGS-84].
    elevation_m : float or None
        Aerodrome elevation above mean sea level [m].
    configured : bool
        Whether the environments file has an entry (its own dust profile) for it.
    """

    code: str
    name: str
    latitude_deg: float | None
    longitude_deg: float | None
    elevation_m: float | None
    configured: bool


@dataclass(frozen=True)
class AirportDirectory:
    """A table of airports: arrays of equal length (codes ``''`` where none)."""

    icao: np.ndarray
    iata: np.ndarray
    name: np.ndarray
    latitude_deg: np.ndarray
    longitude_deg: np.ndarray
    elevation_m: np.ndarray
    source: str = ''

    def __post_init__(self) -> None:
        # codes upper-cased once, searched per call (a few look-ups per file: no dict of
        # the ~28,000 airports, issue 21 item 6)
        object.__setattr__(self, '_icao', np.strings.upper(self.icao.astype(str)))
        object.__setattr__(self, '_iata', np.strings.upper(self.iata.astype(str)))
        object.__setattr__(self, '_has_iata', self.iata != '')

    def __len__(self) -> int:
        return int(self.icao.size)

    def find(self, code: str) -> int | None:
        """Row of an ICAO or IATA code (case-insensitive), None when unknown.

        An ICAO code wins over a clashing IATA code; of rows sharing a code, the last
        ICAO row or the first IATA row.
        """
        key = code.strip().upper()
        if not key:
            return None
        hit = np.flatnonzero(self._icao == key)  # type: ignore[attr-defined]
        if hit.size:
            return int(hit[-1])
        hit = np.flatnonzero(self._iata == key)  # type: ignore[attr-defined]
        return int(hit[0]) if hit.size else None

    def nearest(self, latitude_deg: float, longitude_deg: float,
                radius_km: float) -> tuple[int, float] | None:
        """Row and distance [km] of the nearest airport within ``radius_km`` (module notes)."""
        d = great_circle_km(latitude_deg, longitude_deg, self.latitude_deg, self.longitude_deg)
        for pool in (self._has_iata, np.ones(d.size, dtype=bool)):  # type: ignore[attr-defined]
            dd = np.where(pool & (d <= radius_km), d, np.inf)
            i = int(np.argmin(dd)) if dd.size else 0
            if dd.size and np.isfinite(dd[i]):
                return i, float(dd[i])
        return None


class AirportIndex:
    """Configured environments plus an optional :class:`AirportDirectory` (module notes)."""

    def __init__(self, environments: EnvironmentSet,
                 directory: AirportDirectory | None = None) -> None:
        self.environments = environments
        self.directory = directory
        self._configured_row: dict[int, str] = {}
        if directory is not None:
            for code in environments.codes():
                row = directory.find(code)
                if row is not None:
                    self._configured_row[row] = code

    def _configured(self, code: str) -> Airport:
        a = self.environments.airports[code]
        return Airport(code, a.name, a.latitude_deg, a.longitude_deg, a.elevation_m, True)

    def _row(self, row: int) -> Airport:
        d = self.directory
        assert d is not None
        code = self._configured_row.get(row)
        if code is not None:
            own = self._configured(code)
            if own.elevation_m is None or own.latitude_deg is None:  # fill from the table
                return Airport(code, own.name,
                               own.latitude_deg if own.latitude_deg is not None
                               else float(d.latitude_deg[row]),
                               own.longitude_deg if own.longitude_deg is not None
                               else float(d.longitude_deg[row]),
                               own.elevation_m if own.elevation_m is not None
                               else float(d.elevation_m[row]), True)
            return own
        return Airport(str(d.icao[row] or d.iata[row]), str(d.name[row]),
                       float(d.latitude_deg[row]), float(d.longitude_deg[row]),
                       float(d.elevation_m[row]), False)

    def get(self, code: str) -> Airport:
        """The airport of a configured, ICAO or IATA code; refused (one line) when unknown."""
        key = code.strip()
        if key in self.environments.airports:
            row = self.directory.find(key) if self.directory is not None else None
            return self._row(row) if row is not None else self._configured(key)
        row = self.directory.find(key) if self.directory is not None else None
        if row is None:
            configured = ', '.join(self.environments.codes())
            table = (f' nor in the airport table ({self.directory.source})'
                     if self.directory is not None else '')
            raise HpcFoulError(f'airport: {code!r} is neither in the environments file '
                               f'({configured}){table}')
        return self._row(row)

    def nearest(self, latitude_deg: float, longitude_deg: float,
                radius_km: float) -> tuple[Airport, float] | None:
        """The nearest airport to a fix within ``radius_km`` and its distance [km]."""
        best: tuple[Airport, float] | None = None
        hit = self.environments.nearest(latitude_deg, longitude_deg, radius_km)
        if hit is not None:
            best = (self._configured(hit[0]), hit[1])
        if self.directory is not None:
            row = self.directory.nearest(latitude_deg, longitude_deg, radius_km)
            if row is not None and (best is None or row[1] < best[1] - 1.0):
                best = (self._row(row[0]), row[1])
        return best

    def environments_for(self, airports: list[Airport]) -> EnvironmentSet:
        """The environments with these airports added (default profile where needed)."""
        return self.environments.with_airports(
            [(a.code, a.name, a.latitude_deg, a.longitude_deg, a.elevation_m)
             for a in airports if not a.configured])

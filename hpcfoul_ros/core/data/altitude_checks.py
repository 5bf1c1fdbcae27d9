"""Altitude checks of a recorded flight: impossible jumps and the altitude unit
(docs/design.md s.9; used by :mod:`hpcfoul_ros.core.data.trajectory`).

:func:`altitude_jumps` flags airborne altitudes that jump away from their neighbours faster
than any aircraft climbs; :func:`altitude_unit_evidence` compares the altitude slope with
the reported vertical rate, which tells feet from metres.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import HpcFoulError

if TYPE_CHECKING:
    from .trajectory import Trajectory

__all__ = [
    'ALTITUDE_JUMP_M',
    'MAX_CLIMB_RATE_M_S',
    'AltitudeUnitEvidence',
    'altitude_jumps',
    'altitude_unit_evidence',
    'check_altitude_unit',
]

#: Altitude jump rule (:func:`altitude_jumps`): a deviation from the neighbours' median
#: larger than this plus :data:`MAX_CLIMB_RATE_M_S` times the neighbours' time span [m].
ALTITUDE_JUMP_M = 150.0
#: Faster than any airliner climbs or descends (50 m/s ~ 9,800 ft/min) [m/s].
MAX_CLIMB_RATE_M_S = 50.0
_JUMP_HALF_WINDOW = 3


def altitude_jumps(time_s: np.ndarray, altitude_m: np.ndarray) -> np.ndarray:
    """True where an altitude is an impossible jump away from its neighbours.

    Rule: over the finite altitudes, each is compared with the median of itself and its
    three neighbours on either side (reflected at the ends); it is a jump when it deviates
    by more than :data:`ALTITUDE_JUMP_M` plus :data:`MAX_CLIMB_RATE_M_S` times the longer
    of the times to the third neighbour before and after. A run of up to three bad
    values (a stale or corrupted altitude) is caught; a real climb, at any spacing, is
    not (it deviates from the median by at most the climb over the window).
    """
    t = np.asarray(time_s, float)
    h = np.asarray(altitude_m, float)
    out = np.zeros(h.size, dtype=bool)
    ok = np.flatnonzero(np.isfinite(h))
    w = _JUMP_HALF_WINDOW
    if ok.size <= w:
        return out
    hv, tv = h[ok], t[ok]
    hp = np.pad(hv, w, mode='reflect')
    tp = np.pad(tv, w, mode='reflect')
    med = np.median(np.lib.stride_tricks.sliding_window_view(hp, 2 * w + 1), axis=1)
    span = np.maximum(np.abs(tv - tp[:-2 * w]), np.abs(tp[2 * w:] - tv))
    out[ok] = np.abs(hv - med) > ALTITUDE_JUMP_M + MAX_CLIMB_RATE_M_S * span
    return out



@dataclass(frozen=True)
class AltitudeUnitEvidence:
    """How fast the altitude changes against what the vertical rate says.

    Attributes
    ----------
    stretches : int
        Climbing or descending 30-s stretches compared (vertical rate at least 4 m/s,
        no gap).
    ratio : float
        Median over them of altitude slope / mean vertical rate (NaN without stretches):
        1 when both columns are in the units assumed, 0.3048 when an altitude in metres
        was read as feet, 3.28 when feet were read as metres.
    """

    stretches: int
    ratio: float

    @property
    def verdict(self) -> str:
        """``'consistent'``, ``'metres read as feet'``, ``'feet read as metres'`` or
        ``'unchecked'`` (fewer than 5 stretches, or a ratio fitting no unit)."""
        if self.stretches < 5 or not np.isfinite(self.ratio):
            return 'unchecked'
        if 0.7 <= self.ratio <= 1.4:
            return 'consistent'
        if 0.2 <= self.ratio <= 0.5:
            return 'metres read as feet'
        if 2.3 <= self.ratio <= 4.5:
            return 'feet read as metres'
        return 'unchecked'

    def as_dict(self) -> dict[str, Any]:
        return {'stretches': self.stretches,
                'ratio': None if not np.isfinite(self.ratio) else round(self.ratio, 4),
                'verdict': self.verdict}


_UNIT_WINDOW_S = 30.0
_UNIT_MIN_RATE_M_S = 4.0


def _unit_ratios(traj: Trajectory) -> np.ndarray:
    h, v = traj.altitude_m, traj.vertical_rate_m_s
    if h is None:
        h = traj.height_m
    if h is None or v is None or len(traj) < 3:
        return np.zeros(0)
    t = traj.time_s
    air = np.isfinite(h) & np.isfinite(v)
    if traj.onground is not None:
        air &= traj.onground != 1.0
    k = np.flatnonzero(air)
    if k.size < 3:
        return np.zeros(0)
    t, h, v = t[k], h[k], v[k]
    j = np.searchsorted(t, t + _UNIT_WINDOW_S)
    good = (j < t.size)
    i, j = np.flatnonzero(good), j[good]
    good = t[j] - t[i] <= 2.0 * _UNIT_WINDOW_S
    i, j = i[good], j[good]
    cs = np.concatenate([[0.0], np.cumsum(v)])
    mean_v = (cs[j + 1] - cs[i]) / (j + 1 - i)
    slope = (h[j] - h[i]) / (t[j] - t[i])
    steep = np.abs(mean_v) >= _UNIT_MIN_RATE_M_S
    i, mean_v, slope = i[steep], mean_v[steep], slope[steep]
    _, first = np.unique(np.floor(t[i] / _UNIT_WINDOW_S), return_index=True)
    return slope[first] / mean_v[first]


def altitude_unit_evidence(trajectories: list[Trajectory]) -> AltitudeUnitEvidence:
    """Altitude slope against vertical rate over the airborne rows of ``trajectories``.

    Stretches: from each airborne row to the first row 30 s later (at most 60 s later:
    no gap), where the mean reported vertical rate is at least 4 m/s; one per 30 s of
    time. Their median ratio tells the altitude unit (:class:`AltitudeUnitEvidence`).
    """
    ratios = np.concatenate([np.zeros(0), *(_unit_ratios(t) for t in trajectories)])
    return AltitudeUnitEvidence(int(ratios.size),
                                float(np.median(ratios)) if ratios.size else float('nan'))


def check_altitude_unit(trajectories: list[Trajectory], assumed: str, hint: str,
                        ) -> dict[str, Any]:
    ev = altitude_unit_evidence(trajectories)
    verdict = ev.verdict
    if verdict in ('metres read as feet', 'feet read as metres'):
        other = 'm' if verdict.startswith('metres') else 'ft'
        raise HpcFoulError(
            f'altitude: looks like {"metres" if other == "m" else "feet"}, not {assumed}: over '
            f'{ev.stretches} climbing/descending 30-s stretches the altitude changes '
            f'{ev.ratio:.3f} times as fast as vertical_rate says (1 if it were in {assumed}); '
            f'{hint.format(unit=other)}')
    return ev.as_dict()

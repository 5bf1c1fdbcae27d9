"""Flight phases and the paper's return-flight profile (Table flight_profile)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ..configio import ConfigReader, load_yaml, package_config_dir
from ..errors import ConfigError, check_choice, check_range
from .environment import AirportEnvironment

__all__ = [
    'AIRBORNE_PHASES',
    'GROUND_PHASES',
    'PHASES',
    'FlightProfile',
    'PhaseSegment',
    'ProfileSamples',
    'default_flight_profile',
    'load_flight_profile',
]

PHASES: tuple[str, ...] = ('taxi_out', 'takeoff', 'climb', 'cruise', 'descent', 'approach',
                           'landing', 'taxi_in', 'parked')
GROUND_PHASES = frozenset({'taxi_out', 'taxi_in', 'parked'})
AIRBORNE_PHASES = frozenset(PHASES) - GROUND_PHASES


@dataclass(frozen=True)
class PhaseSegment:
    """One phase of the profile: knots relative to its start (``time_s`` None for taxi)."""

    name: str
    time_s: np.ndarray | None
    altitude_m: np.ndarray
    mach: np.ndarray
    n1_pct: np.ndarray
    taxi: str | None = None  # 'taxi_out' or 'taxi_in': duration from the airport

    def duration_s(self, airport: AirportEnvironment) -> float:
        if self.taxi == 'taxi_out':
            return airport.taxi_out_s
        if self.taxi == 'taxi_in':
            return airport.taxi_in_s
        return float(self.time_s[-1])

    def at(self, t_rel: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self.time_s is None:
            shape = np.shape(t_rel)
            return (np.full(shape, self.altitude_m[0]), np.full(shape, self.mach[0]),
                    np.full(shape, self.n1_pct[0]))
        return (np.interp(t_rel, self.time_s, self.altitude_m),
                np.interp(t_rel, self.time_s, self.mach),
                np.interp(t_rel, self.time_s, self.n1_pct))


@dataclass(frozen=True)
class ProfileSamples:
    """A flight profile sampled on a regular clock; ``phase[i]`` holds from ``time_s[i]``."""

    time_s: np.ndarray
    phase: list[str]
    altitude_m: np.ndarray
    mach: np.ndarray
    n1_pct: np.ndarray


@dataclass(frozen=True)
class FlightProfile:
    """Ordered phases of one return flight (Table flight_profile)."""

    segments: tuple[PhaseSegment, ...]
    cruise_mach: float = 0.78
    source: str = ''
    cruise_n1_pct: float = 85.0

    def duration_s(self, airport: AirportEnvironment) -> float:
        return float(sum(s.duration_s(airport) for s in self.segments))

    def default_mach(self, phase: str, altitude_m: ArrayLike) -> float | np.ndarray:
        """Mach [-] for a phase at an altitude [m] when no mach signal is given.

        Read off the phase's ramp (altitude is monotone inside each airborne phase);
        0 on the ground, ``cruise_mach`` in cruise. A float for a scalar altitude, an
        array of the same shape for an array.
        """
        h = np.asarray(altitude_m, dtype=float)
        if phase in GROUND_PHASES:
            out = np.zeros_like(h)
        else:
            out = np.full_like(h, self.cruise_mach)
            for seg in self.segments:
                if seg.name == phase and seg.time_s is not None:
                    order = np.argsort(seg.altitude_m)
                    out = np.interp(h, seg.altitude_m[order], seg.mach[order])
                    break
        return float(out) if out.ndim == 0 else out

    def sample(self, airport: AirportEnvironment, period_s: float = 1.0) -> ProfileSamples:
        """Sample the whole flight every ``period_s`` [s], plus each phase start and the end.

        The final sample (at the end of taxi-in) is ``parked``.
        """
        period_s = check_range('period_s', period_s, 1e-3, 60.0)
        times: list[np.ndarray] = []
        phases: list[str] = []
        alt: list[np.ndarray] = []
        mach: list[np.ndarray] = []
        n1: list[np.ndarray] = []
        start = 0.0
        for seg in self.segments:
            dur = seg.duration_s(airport)
            if dur <= 0.0:
                continue
            rel = np.arange(0.0, dur, period_s)
            a, m, n = seg.at(rel)
            times.append(start + rel)
            phases.extend([seg.name] * rel.size)
            alt.append(a)
            mach.append(m)
            n1.append(n)
            start += dur
        last = [s for s in self.segments if s.duration_s(airport) > 0.0][-1]
        a, m, n = last.at(np.array([last.duration_s(airport)]))
        times.append(np.array([start]))
        phases.append('parked')
        alt.append(a)
        mach.append(np.zeros(1))
        n1.append(n)
        return ProfileSamples(np.concatenate(times), phases, np.concatenate(alt),
                              np.concatenate(mach), np.concatenate(n1))


def load_flight_profile(path: str | Path | None = None) -> FlightProfile:
    """Load ``flight_profile.yaml`` (default: the shipped Table flight_profile)."""
    p = Path(path) if path is not None else package_config_dir() / 'flight_profile.yaml'
    root = ConfigReader(load_yaml(p), str(p))
    raw = root.raw('phases')
    if not isinstance(raw, list) or not raw:
        raise ConfigError(f'{p}: phases: expected a non-empty list')
    segments = []
    for i, item in enumerate(raw):
        r = ConfigReader(item, str(p), f'phases[{i}]')
        name = check_choice(f'{p}: phases[{i}].name', r.text('name'), PHASES, error=ConfigError)
        if r.has('duration'):
            taxi = check_choice(f'{p}: phases[{i}].duration', r.text('duration'),
                                ('taxi_out', 'taxi_in'), error=ConfigError)
            segments.append(PhaseSegment(
                name, None, np.array([r.number('altitude_m', -500.0, 15000.0)]),
                np.array([r.number('mach', 0.0, 1.0)]),
                np.array([r.number('n1_pct', 0.0, 120.0)]), taxi))
            continue
        t = np.asarray(r.numbers('time_s', None, 0.0, 1e5))
        if t.size < 2 or t[0] != 0.0 or np.any(np.diff(t) <= 0):
            raise ConfigError(f'{p}: phases[{i}].time_s: expected increasing times from 0 s')
        segments.append(PhaseSegment(
            name, t,
            np.asarray(r.numbers('altitude_m', t.size, -500.0, 15000.0)),
            np.asarray(r.numbers('mach', t.size, 0.0, 1.0)),
            np.asarray(r.numbers('n1_pct', t.size, 0.0, 120.0))))
    return FlightProfile(tuple(segments), root.number('cruise_mach', 0.0, 1.0, default=0.78),
                         str(p), root.number('cruise_n1_pct', 0.0, 120.0, default=85.0))


_DEFAULT: FlightProfile | None = None


def default_flight_profile() -> FlightProfile:
    """The shipped return-flight profile (loaded once)."""
    global _DEFAULT
    if _DEFAULT is None:
        _DEFAULT = load_flight_profile()
    return _DEFAULT

"""The streaming rules, once: sample validation, hold, gap, season, touchdown (docs/design.md s.5).

Pure functions of scalars or numpy arrays. The per-sample tracker
(:meth:`hpcfoul_ros.core.streaming.tracker.EngineTracker.submit`), the columnar replay
(:mod:`hpcfoul_ros.core.streaming.columnar`) and phase detection of recorded flights
(:mod:`hpcfoul_ros.core.data`) call them; none re-implements them.

* :func:`sample_rejection` -- why a sample is refused (unknown topic, wrong type,
  NaN/inf, out of :data:`~hpcfoul_ros.core.streaming.settings.INPUT_LIMITS`, unknown
  phase or airport, time going backwards), or None.
* hold -- every input is a held signal: a sample's value holds until the next sample of
  its topic; :func:`hold_index` is that rule on a column of samples.
* gap -- :func:`interval_rule`: an accepted sample closes the interval since the
  previous accepted one; an interval longer than ``max_sample_gap_s`` is not integrated
  and is counted.
* season -- ``auto`` is the meteorological season of the UTC date of the latest accepted
  sample, re-evaluated when the UTC day changes (:func:`season_day`,
  :func:`~hpcfoul_ros.core.chain.environment.season_from_stamp_ns`).
* touchdown -- :func:`touchdown_step`: the first ground phase after an airborne stint that
  lasted at least ``min_airborne_s`` ends the flight (a bounced landing is one cycle).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..chain.flight_profile import PHASES
from ..errors import HpcFoulError, check_range
from .settings import INPUT_LIMITS, TOPICS
from .tracker_state import HeldState, check_stamp

__all__ = ['NS_PER_DAY', 'HeldState', 'hold_index', 'interval_rule', 'next_day_ns',
           'sample_rejection', 'season_day', 'touchdown_step']

#: Nanoseconds per UTC day (the season is re-evaluated when ``stamp_ns // NS_PER_DAY``
#: changes).
NS_PER_DAY = 86_400 * 10**9
_PHASE_SET = frozenset(PHASES)
_limits_of = INPUT_LIMITS.get  # (lo, hi) of a numeric topic, None for the others


def sample_rejection(topic: str, stamp_ns: Any, value: Any, last_stamp_ns: int | None,
                     environments: Any) -> tuple[str | None, int, Any]:
    """Validate one sample: ``(reason, stamp_ns, value)``, reason None if it is accepted.

    Parameters
    ----------
    topic : str
        Logical topic (one of :data:`~hpcfoul_ros.core.streaming.settings.TOPICS`).
    stamp_ns : int
        Sample time [ns]; must not be before ``last_stamp_ns``.
    value : str or float
        Phase name or airport code (str), or altitude [m], N1 [%], Mach [-].
    last_stamp_ns : int or None
        Time of the latest accepted sample [ns].
    environments : EnvironmentSet
        The known airports.

    Returns
    -------
    tuple
        The reason (one line naming the field and the valid range) or None, the stamp as
        an ``int`` and the value normalised (``float`` for numbers).
    """
    if type(stamp_ns) is not int:
        try:
            stamp_ns = check_stamp(stamp_ns)
        except HpcFoulError as err:
            return f'{topic}: {err}', 0, value
    elif stamp_ns < 0:
        return f'{topic}: stamp_ns {stamp_ns} is negative', stamp_ns, value
    if last_stamp_ns is not None and stamp_ns < last_stamp_ns:
        return (f'{topic}: time went backwards ({stamp_ns} ns < last sample '
                f'{last_stamp_ns} ns)'), stamp_ns, value
    limits = _limits_of(topic)
    if limits is not None:  # a number: altitude, n1, mach (most samples; checked first)
        if type(value) is not float:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                try:
                    value = check_range(topic, value, *limits)
                except HpcFoulError as err:
                    return str(err), stamp_ns, value
            value = float(value)
        lo, hi = limits
        if lo <= value <= hi:  # false for NaN
            return None, stamp_ns, value
        return (f'{topic}: {value!r} is outside the valid range [{lo:g}, {hi:g}] (finite)',
                stamp_ns, value)
    if topic == 'flight_phase' or topic == 'airport':
        if not isinstance(value, str):
            return f'{topic}: expected a string, got {type(value).__name__}', stamp_ns, value
        if topic == 'flight_phase':
            if value not in _PHASE_SET:
                return (f'flight_phase: {value[:40]!r} is not one of {", ".join(PHASES)}',
                        stamp_ns, value)
        elif value not in environments.airports:
            return (f'airport: {value[:40]!r} is not one of '
                    f'{", ".join(environments.codes())}', stamp_ns, value)
        return None, stamp_ns, value
    return (f'unknown topic {str(topic)[:40]!r}; expected one of {", ".join(TOPICS)}',
            stamp_ns, value)


def hold_index(is_topic: np.ndarray) -> np.ndarray:
    """The hold rule on a column: for each sample, the index of the latest sample of the
    topic at or before it (-1 if none yet), so ``values[hold_index(mask)]`` is the held
    value after each sample."""
    pos = np.where(is_topic, np.arange(is_topic.size), -1)
    return np.maximum.accumulate(pos) if is_topic.size else pos


def interval_rule(previous_ns: Any, stamp_ns: Any, max_sample_gap_s: float) -> tuple[Any, Any]:
    """The gap rule: ``(dt_s, is_gap)`` of the interval a sample closes.

    ``dt_s = (stamp_ns - previous_ns) * 1e-9`` [s]; an interval with ``dt_s`` above
    ``max_sample_gap_s`` is a gap (counted, not integrated). Scalars or arrays.
    """
    dt_s = (stamp_ns - previous_ns) * 1e-9
    return dt_s, dt_s > max_sample_gap_s


def season_day(stamp_ns: Any) -> Any:
    """The UTC day of a stamp [ns] (the auto season is evaluated once per day)."""
    return stamp_ns // NS_PER_DAY


def next_day_ns(day: int) -> int:
    """The first stamp [ns] of the UTC day after ``day`` (a :func:`season_day` value):
    for stamps that never decrease, :func:`season_day` can change only from there on."""
    return (day + 1) * NS_PER_DAY


def touchdown_step(was_airborne: bool, is_airborne: bool, airborne_since_ns: int | None,
                   stamp_ns: int, min_airborne_s: float) -> tuple[bool, int | None]:
    """The touchdown rule at a phase change: ``(touchdown, airborne_since_ns after)``.

    An airborne phase starts a stint (or continues the current one); a ground phase
    ends it, and is a touchdown when the previous phase was airborne and the stint lasted
    at least ``min_airborne_s`` [s]. A shorter stint (a bounce, a low pass without ground
    contact counts as airborne throughout) is not a touchdown.
    """
    if is_airborne:
        return False, stamp_ns if airborne_since_ns is None else airborne_since_ns
    if airborne_since_ns is None or not was_airborne:
        return False, None
    return (stamp_ns - airborne_since_ns) * 1e-9 >= min_airborne_s, None

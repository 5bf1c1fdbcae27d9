"""Flight-phase detection for recordings without a phase signal (ADS-B, many QAR exports).

Pure numpy; every threshold is a field of :class:`PhaseRules`. The rules, in order:

0. **Stale values are recognised** (OpenSky keeps the last airborne ground speed and
   vertical rate on ground rows, and some recordings repeat them in flight too): a run of
   at least ``frozen_min_rows`` identical values lasting ``frozen_min_s`` is frozen on the
   rows where the quantity it measures says otherwise - a ground speed differing from
   the speed between the (moving) position fixes (:func:`position_speed`) by
   ``frozen_speed_tol_m_s``, a vertical rate differing from the altitude slope by
   ``frozen_rate_tol_m_s``. A frozen
   ground speed is replaced by the position speed; a frozen vertical rate is dropped (the
   altitude slope stands in). On rows flagged ``onground`` the vertical rate and the
   altitude are not used at all (stale air data at the gate: altitudes of 26-29 kft).
1. **Ground or air per sample.** Where the aircraft reports ``onground`` (the column
   exists and is true on at least one of its rows), the flag decides every row that has
   it. Other rows: ground speed below ``taxi_speed_m_s`` (50 kt: no airliner flies that
   slow) is ground, at or above it air; where a row has neither, the state of the
   previous row holds (the first known state for leading rows). Without ``onground`` the
   takeoff and landing rolls (on the runway, above 50 kt) therefore belong to the flight;
   with it, ground contact is the flag's.
2. **A ground run must be real.** A run of ground rows inside the recording that lasts
   less than ``min_ground_s`` is no ground contact, whatever marks it (a single
   ``onground`` row in flight is a glitch of real recordings; a real landing's roll and
   taxi last longer, a touch-and-go shorter than that is not a cycle), and a ground run
   that ``onground`` does not confirm and whose median
   smoothed vertical rate exceeds ``max_ground_vertical_rate_m_s`` is not one: a single
   bad ground-speed value in flight never lands the aircraft. Such an unconfirmed run is
   also a ground contact only at an airport: within the airport radius of one and at most
   ``max_ground_height_m`` (300 m: pressure altitude on the standard setting differs from
   the field's by up to ~250 m in deep lows and highs) above its elevation (applied in
   :func:`~.flight_series.build_series`, which knows the airports; not with a fixed
   ``--airport``).
3. **An air run must be a flight.** An air run between two ground runs whose altitude
   spans less than ``min_flight_climb_m`` (a rejected takeoff, a fast taxi) is ground.
   An air run at the start or the end of the recording is always a flight: the
   recording started airborne or ended in flight, and that partial flight is kept (it
   has no touchdown until a ground contact is recorded). **A recording that ends on the
   landing roll** is a landing: when its last rows are at most ``roll_height_m`` above
   the arrival airport and slower than ``roll_speed_m_s`` (airliners approach faster
   than 100 kt; applied in :func:`~.flight_series.build_series`, which knows the
   airport), those rows are ground and the output says the recording ended on the roll.
4. **Ground phases.** ``parked`` where N1 is below ``engine_off_n1_pct`` (where N1 is
   recorded), else where the aircraft stood still (below ``stopped_speed_m_s``) for at
   least ``park_after_s`` (ground speed averaged over 60 s, so receiver jitter of a
   standing aircraft does not break the stop). Ground rows after a flight are
   ``taxi_in`` up to the first parked row, rows before a flight ``taxi_out`` from the
   last parked row; a ground run between two flights with no parked row is split at
   its middle (in time).
5. **Airborne phases** from the height above the airport and the vertical rate
   (reported rate averaged over ``rate_window_s``, else the altitude slope over the same
   window): ``takeoff`` from the start of the roll until the height reaches
   ``takeoff_top_m``, the aircraft descends, or it flies level for ``level_off_s``;
   after that climbing (rate > ``climb_rate_m_s``) is ``climb``, descending is
   ``descent`` above ``approach_top_m``, ``approach`` above ``landing_top_m`` and
   ``landing`` below; level flight is ``cruise`` above ``approach_top_m`` and below it
   keeps the last sense (after a descent ``approach``/``landing``, else ``climb``). A
   go-around or a low pass thus goes approach/landing -> climb without a ground phase.
6. **Touchdowns** follow the node's rule on the labels (:func:`touchdown_indices`): the
   first ground phase after an airborne stint of at least ``min_airborne_s``. With rule
   1-3 a touchdown needs recorded ground contact: a low pass, a go-around or a
   recording that ends on final never produces one.

The default heights come from the flight profile's phase boundaries (Table
flight_profile: takeoff ends at 1600 m, approach starts at 1000 m, landing at 250 m),
so the estimated N1 schedule (:mod:`.n1_schedule`) reads the same ramps the paper uses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..chain.environment import great_circle_km
from ..chain.flight_profile import GROUND_PHASES, FlightProfile
from ..errors import HpcFoulError
from ..streaming.rules import touchdown_step
from .trajectory import KT

__all__ = [
    'FlightRun',
    'PhaseRules',
    'extend_landing_rolls',
    'frozen_runs',
    'ground_mask',
    'label_phases',
    'position_speed',
    'rules_from_profile',
    'reports_onground',
    'segment_flights',
    'smoothed_rate',
    'touchdown_indices',
    'true_runs',
    'window_mean',
]

@dataclass(frozen=True)
class PhaseRules:
    """Thresholds of the phase rules (module notes); SI units [m], [s], [m/s], [%]."""

    taxi_speed_m_s: float = 50.0 * KT
    stopped_speed_m_s: float = 5.0 * KT
    park_after_s: float = 600.0
    engine_off_n1_pct: float = 15.0
    min_ground_s: float = 20.0
    max_ground_vertical_rate_m_s: float = 2.5
    min_flight_climb_m: float = 150.0
    climb_rate_m_s: float = 1.5
    descent_rate_m_s: float = -1.5
    rate_window_s: float = 30.0
    level_off_s: float = 60.0
    takeoff_top_m: float = 1600.0
    approach_top_m: float = 1000.0
    landing_top_m: float = 250.0
    min_airborne_s: float = 60.0
    frozen_min_rows: int = 3
    frozen_min_s: float = 5.0
    frozen_speed_tol_m_s: float = 30.0 * KT
    frozen_rate_tol_m_s: float = 2.5
    roll_height_m: float = 15.0
    max_ground_height_m: float = 300.0
    roll_speed_m_s: float = 100.0 * KT


def rules_from_profile(profile: FlightProfile, **overrides: float) -> PhaseRules:
    """:class:`PhaseRules` whose phase heights are the profile's phase boundaries."""
    tops = {}
    for seg in profile.segments:
        if seg.time_s is None:
            continue
        if seg.name == 'takeoff':
            tops['takeoff_top_m'] = float(seg.altitude_m[-1])
        elif seg.name == 'approach':
            tops['approach_top_m'] = float(seg.altitude_m[0])
        elif seg.name == 'landing':
            tops['landing_top_m'] = float(seg.altitude_m[0])
    tops.update(overrides)
    return PhaseRules(**tops)


@dataclass(frozen=True)
class FlightRun:
    """Rows ``start..end`` (inclusive) of one flight; ``open_*``: at the recording's edge."""

    start: int
    end: int
    open_start: bool
    open_end: bool


def true_runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Inclusive (start, end) of the runs of True in ``mask``."""
    m = np.concatenate([[False], mask.astype(bool), [False]])
    d = np.flatnonzero(np.diff(m.astype(np.int8)))
    return [(int(a), int(b) - 1) for a, b in zip(d[::2], d[1::2])]


def window_mean(time_s: np.ndarray, values: np.ndarray, window_s: float) -> np.ndarray:
    """Mean of the finite ``values`` within ``time +- window_s/2`` (NaN where none)."""
    t = np.asarray(time_s, float)
    half = 0.5 * window_s
    lo = np.searchsorted(t, t - half, side='left')
    hi = np.searchsorted(t, t + half, side='right')
    v = np.asarray(values, float)
    ok = np.isfinite(v)
    cs = np.concatenate([[0.0], np.cumsum(np.where(ok, v, 0.0))])
    cn = np.concatenate([[0], np.cumsum(ok)])
    count = cn[hi] - cn[lo]
    with np.errstate(invalid='ignore', divide='ignore'):
        return np.where(count > 0, (cs[hi] - cs[lo]) / np.maximum(count, 1), np.nan)


def smoothed_rate(time_s: np.ndarray, vertical_rate_m_s: np.ndarray | None,
                  altitude_m: np.ndarray, window_s: float) -> np.ndarray:
    """Vertical rate averaged over ``time +- window_s/2`` [m/s] (spacing-independent).

    The mean of the reported rates in the window; where none is reported, the
    altitude slope over the window (altitude interpolated in time).
    """
    t = np.asarray(time_s, float)
    half = 0.5 * window_s
    if vertical_rate_m_s is not None:
        out = window_mean(t, vertical_rate_m_s, window_s)
    else:
        out = np.full(t.size, np.nan)
    need = ~np.isfinite(out)
    if need.any():
        ok = np.isfinite(altitude_m)
        if ok.sum() >= 2:
            ta, ha = t[ok], np.asarray(altitude_m, float)[ok]
            a = np.maximum(t[need] - half, ta[0])
            b = np.minimum(t[need] + half, ta[-1])
            span = b - a
            with np.errstate(invalid='ignore', divide='ignore'):
                slope = (np.interp(b, ta, ha) - np.interp(a, ta, ha)) / span
            out[need] = np.where(span > 0, slope, 0.0)
        else:
            out[need] = 0.0
    return out


def position_speed(time_s: np.ndarray, latitude_deg: np.ndarray | None,
                   longitude_deg: np.ndarray | None, window_s: float = 10.0) -> np.ndarray:
    """Ground speed from the position fixes [m/s].

    Only fixes that moved since the row before count (a repeated fix is a stale
    position, not a standing aircraft's proof); for each row, the great-circle distance
    between the first and last such fix within ``time +- window_s/2`` over their time
    difference; NaN where the window holds fewer than two.
    """
    t = np.asarray(time_s, float)
    out = np.full(t.size, np.nan)
    if latitude_deg is None or longitude_deg is None:
        return out
    lat, lon = np.asarray(latitude_deg, float), np.asarray(longitude_deg, float)
    fresh = np.isfinite(lat) & np.isfinite(lon)
    fresh[1:] &= (lat[1:] != lat[:-1]) | (lon[1:] != lon[:-1])
    ok = np.flatnonzero(fresh)
    if ok.size < 2:
        return out
    tv = t[ok]
    lo = np.searchsorted(tv, t - 0.5 * window_s, 'left')
    hi = np.searchsorted(tv, t + 0.5 * window_s, 'right') - 1
    valid = hi > lo
    a, b = ok[lo[valid]], ok[hi[valid]]
    dist_m = 1000.0 * great_circle_km(lat[a], lon[a], lat[b], lon[b])
    out[valid] = dist_m / (t[b] - t[a])
    return out


def frozen_runs(time_s: np.ndarray, values: np.ndarray | None, reference: np.ndarray,
                tolerance: float, rules: PhaseRules) -> np.ndarray:
    """Rule 0: True on rows of a run of identical ``values`` that ``reference`` contradicts.

    A run: at least ``rules.frozen_min_rows`` consecutive rows with the same finite
    value, lasting at least ``rules.frozen_min_s``; a row of it is frozen where the
    (finite) ``reference`` differs from the value by more than ``tolerance``.
    """
    t = np.asarray(time_s, float)
    out = np.zeros(t.size, dtype=bool)
    if values is None or t.size < rules.frozen_min_rows:
        return out
    v = np.asarray(values, float)
    same = np.concatenate([[False], (v[1:] == v[:-1]) & np.isfinite(v[1:])])
    starts = np.flatnonzero(~same)
    ends = np.concatenate([starts[1:], [t.size]]) - 1
    long = ((ends - starts + 1 >= rules.frozen_min_rows)
            & (t[ends] - t[starts] >= rules.frozen_min_s) & np.isfinite(v[starts]))
    in_run = np.zeros(t.size + 1, dtype=np.int64)
    np.add.at(in_run, starts[long], 1)
    np.add.at(in_run, ends[long] + 1, -1)
    in_run = np.cumsum(in_run[:-1]) > 0
    ref = np.asarray(reference, float)
    with np.errstate(invalid='ignore'):
        out = in_run & np.isfinite(ref) & (np.abs(ref - v) > tolerance)
    return out


def reports_onground(onground: np.ndarray | None) -> bool:
    """Whether an aircraft reports ``onground``: the column is true on one of its rows."""
    return onground is not None and bool(np.any(onground == 1.0))


def ground_mask(time_s: np.ndarray, groundspeed_m_s: np.ndarray | None,
                onground: np.ndarray | None, rate_m_s: np.ndarray,
                rules: PhaseRules) -> np.ndarray:
    """Rules 1 and 2: True where the aircraft is on the ground.

    ``groundspeed_m_s`` is the cleaned ground speed (rule 0, frozen values replaced);
    ``onground`` counts only when the aircraft reports it (:func:`reports_onground`).
    """
    n = len(time_s)
    g = np.full(n, np.nan)
    if groundspeed_m_s is not None:
        ok = np.isfinite(groundspeed_m_s)
        g[ok] = (groundspeed_m_s[ok] < rules.taxi_speed_m_s).astype(float)
    flag = onground if reports_onground(onground) else None
    if flag is not None:
        has = np.isfinite(flag)
        g[has] = flag[has]
    known = np.flatnonzero(np.isfinite(g))
    if known.size == 0:
        raise HpcFoulError('no row has a ground speed or an on-ground value: ground and air '
                           'cannot be told apart')
    idx = np.maximum.accumulate(np.where(np.isfinite(g), np.arange(n), -1))
    idx[idx < 0] = known[0]
    ground = g[idx] > 0.5
    for a, b in true_runs(ground):
        inner = a > 0 and b < n - 1
        short = time_s[b] - time_s[a] < rules.min_ground_s
        confirmed = flag is not None and bool(np.any(flag[a:b + 1] == 1.0))
        rates = rate_m_s[a:b + 1]
        rates = rates[np.isfinite(rates)]
        steep = (not confirmed and rates.size > 0
                 and float(np.median(np.abs(rates))) > rules.max_ground_vertical_rate_m_s)
        if steep or (inner and short):
            ground[a:b + 1] = False
    return ground


def extend_landing_rolls(ground: np.ndarray, altitude_m: np.ndarray,
                         onground: np.ndarray | None, rules: PhaseRules) -> np.ndarray:
    """Rule 2 (end): the landing roll before a ground run belongs to the ground.

    Without ``onground`` a ground run starts when the aircraft slows below 50 kt, 30-60 s
    after the wheels touched. The airborne rows right before such a run whose altitude is
    within ``roll_height_m`` of the run's median altitude (the field as this recording
    reads it) are the roll: they become ground, so the touchdown is the wheels-on row. A
    run that ``onground`` confirms starts at the flag already and is left as it is.
    """
    out = ground.copy()
    flag = onground if reports_onground(onground) else None
    for a, b in true_runs(ground):
        if a == 0 or (flag is not None and bool(np.any(flag[a:b + 1] == 1.0))):
            continue
        alts = altitude_m[a:b + 1]
        alts = alts[np.isfinite(alts)]
        if alts.size == 0:
            continue
        field = float(np.median(alts))
        k = a
        while k > 0 and not out[k - 1] and np.isfinite(altitude_m[k - 1]) and (
                altitude_m[k - 1] <= field + rules.roll_height_m):
            k -= 1
        out[k:a] = True
    return out


def segment_flights(time_s: np.ndarray, altitude_m: np.ndarray, ground: np.ndarray,
                    rules: PhaseRules) -> tuple[np.ndarray, list[FlightRun]]:
    """Rule 3: the final ground mask and the flights (air runs that are flights)."""
    ground = ground.copy()
    n = len(time_s)
    flights = []
    for a, b in true_runs(~ground):
        open_start, open_end = a == 0, b == n - 1
        if not (open_start or open_end):
            span = altitude_m[max(a - 1, 0):b + 2]
            span = span[np.isfinite(span)]
            if span.size == 0 or float(span.max() - span.min()) < rules.min_flight_climb_m:
                ground[a:b + 1] = True
                continue
        flights.append(FlightRun(a, b, open_start, open_end))
    return ground, flights


def _parked(time_s: np.ndarray, groundspeed_m_s: np.ndarray | None, n1_pct: np.ndarray | None,
            ground: np.ndarray, rules: PhaseRules) -> np.ndarray:
    n = len(time_s)
    parked = np.zeros(n, dtype=bool)
    if groundspeed_m_s is not None:  # ground speed averaged over a minute: receiver jitter
        speed = window_mean(time_s, np.where(ground, groundspeed_m_s, np.nan), 60.0)
        still = ground & (np.nan_to_num(speed, nan=np.inf) < rules.stopped_speed_m_s)
        for a, b in true_runs(still):
            if time_s[b] - time_s[a] >= rules.park_after_s:
                parked[a:b + 1] = True
    if n1_pct is not None:
        ok = np.isfinite(n1_pct) & ground
        parked[ok] = n1_pct[ok] < rules.engine_off_n1_pct
    return parked


def label_phases(time_s: np.ndarray, height_m: np.ndarray, rate_m_s: np.ndarray,
                 groundspeed_m_s: np.ndarray | None, n1_pct: np.ndarray | None,
                 ground: np.ndarray, flights: list[FlightRun],
                 rules: PhaseRules) -> np.ndarray:
    """Rules 4 and 5: one phase name per row (object array)."""
    n = len(time_s)
    labels = np.empty(n, dtype=object)
    parked = _parked(time_s, groundspeed_m_s, n1_pct, ground, rules)
    for a, b in true_runs(ground):
        after_flight, before_flight = a > 0, b < n - 1
        p = np.flatnonzero(parked[a:b + 1])
        if p.size:
            labels[a:b + 1] = 'parked'
            labels[a:a + p[0]] = 'taxi_in' if after_flight else 'taxi_out'
            labels[a + p[-1] + 1:b + 1] = 'taxi_out' if before_flight or not after_flight \
                else 'taxi_in'
        elif after_flight and before_flight:
            mid = np.searchsorted(time_s[a:b + 1], 0.5 * (time_s[a] + time_s[b]), 'right')
            labels[a:a + mid] = 'taxi_in'
            labels[a + mid:b + 1] = 'taxi_out'
        else:
            labels[a:b + 1] = 'taxi_in' if after_flight else 'taxi_out'
    up, down = rules.climb_rate_m_s, rules.descent_rate_m_s
    # the row loop on Python floats (the same values; numpy scalar indexing is ~3x slower)
    heights, rates, times = height_m.tolist(), rate_m_s.tolist(), time_s.tolist()
    for f in flights:
        takeoff = not f.open_start
        sense = 'down' if rates[f.start] < down else 'up'
        level_since = None
        for k in range(f.start, f.end + 1):
            h, v = heights[k], rates[k]
            climbing, descending = v > up, v < down
            if climbing:
                sense = 'up'
            elif descending:
                sense = 'down'
            if takeoff:
                if climbing or descending or h < 100.0:
                    level_since = None
                elif level_since is None:
                    level_since = times[k]
                if (h >= rules.takeoff_top_m or (descending and h >= 100.0)
                        or (level_since is not None
                            and times[k] - level_since >= rules.level_off_s)):
                    takeoff = False
                else:
                    labels[k] = 'takeoff'
                    continue
            if climbing:
                labels[k] = 'climb'
            elif descending or sense == 'down':
                if h >= rules.approach_top_m:
                    labels[k] = 'descent' if descending else 'cruise'
                else:
                    labels[k] = 'approach' if h >= rules.landing_top_m else 'landing'
            else:
                labels[k] = 'cruise' if h >= rules.approach_top_m else 'climb'
    return labels


def touchdown_indices(stamp_ns: np.ndarray, phases: np.ndarray | list[str],
                      min_airborne_s: float) -> list[int]:
    """Rows where the node's touchdown rule fires (docs/design.md s.5) on a phase sequence.

    The first ground phase after an airborne stint of at least ``min_airborne_s``
    [s]: :func:`hpcfoul_ros.core.streaming.rules.touchdown_step`, the rule
    :class:`~hpcfoul_ros.core.streaming.tracker.EngineTracker` applies, at each phase
    change of one phase sample per row.
    """
    out = []
    previous = None
    since = None
    for k, phase in enumerate(phases):
        if phase == previous:
            continue
        touchdown, since = touchdown_step(
            previous is not None and previous not in GROUND_PHASES,
            phase not in GROUND_PHASES, since, int(stamp_ns[k]), min_airborne_s)
        previous = phase
        if touchdown:
            out.append(k)
    return out

"""Columnar replay: what a chunk of recorded samples does to an engine tracker, at once.

A bag chunk decoded into numpy columns (:class:`SampleColumns`: log times, topic codes,
numbers, strings) goes through :func:`chunk_effects`, a pure function of the tracker's
held state (:class:`~hpcfoul_ros.core.streaming.rules.HeldState`), settings and Layer-1
integrator. It returns the chunk's effect up to each touchdown (:class:`ChunkEffect`);
:meth:`EngineTracker.submit_chunk
<hpcfoul_ros.core.streaming.tracker.EngineTracker.submit_chunk>` applies them, which leaves
the tracker in exactly the state that submitting the same samples one by one
(:meth:`EngineTracker.submit`) would. The rules are those of
:mod:`hpcfoul_ros.core.streaming.rules`, evaluated on whole arrays:

* rejection: a number outside ``INPUT_LIMITS`` (NaN included), a phase or airport that
  is not known, a time before the last accepted sample -- counted, the reason of the
  latest one kept (its text from :func:`~hpcfoul_ros.core.streaming.rules.sample_rejection`);
* held signals: each accepted sample closes the interval since the previous accepted
  one, integrated on the values held at its start (forward fill of every topic);
* gap rule: an interval longer than ``max_sample_gap_s`` is counted, not integrated;
* season: of the UTC date of the previous accepted sample (``auto``), or fixed;
* touchdown: the first ground phase after an airborne stint of at least
  ``min_airborne_s`` (the phase changes are few; they are walked in order);
* dose: the one vectorised Eq. (dose) over all the chunk's intervals
  (:class:`~hpcfoul_ros.core.streaming.held_dose.HeldDoseIntegrator`), increments added
  in stream order, so the numbers equal the per-sample path's.

The effects are cut at each touchdown, so the tracker yields a touchdown at chunk index
``i`` with exactly the samples up to and including ``i`` applied, and a checkpoint then
saves the state and the replay position of that flight. Anything the vectorised rules do
not cover (time not ordered within the chunk, log times beyond the int64 range) returns
None: the tracker submits those samples one by one.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..chain.environment import SEASONS, season_from_stamp_ns
from ..chain.flight_profile import AIRBORNE_PHASES, PHASES
from .held_dose import PHASE_INDEX
from .rules import (
    HeldState,
    hold_index,
    interval_rule,
    sample_rejection,
    season_day,
    touchdown_step,
)
from .settings import INPUT_LIMITS, SEASON_AUTO

__all__ = ['TOPIC_CODES', 'ChunkEffect', 'SampleColumns', 'chunk_effects']

#: Logical topic -> code in :attr:`SampleColumns.topic_code` (the order of ``TOPICS``).
TOPIC_CODES: dict[str, int] = {'flight_phase': 0, 'altitude': 1, 'n1': 2, 'mach': 3,
                               'airport': 4}
_NAMES = tuple(TOPIC_CODES)
_PHASE, _ALT, _N1, _MACH, _AIRPORT = range(5)
_INT64_MAX = 2**63 - 1
_AIRBORNE = np.array([p in AIRBORNE_PHASES for p in PHASES])


def _limits() -> tuple[np.ndarray, np.ndarray]:
    low = np.full(8, np.inf)
    high = np.full(8, -np.inf)
    for c, name in ((_ALT, 'altitude'), (_N1, 'n1'), (_MACH, 'mach')):
        low[c], high[c] = INPUT_LIMITS[name]
    return low, high


#: Valid range of the numeric topics by topic code (empty for the others).
_LOW, _HIGH = _limits()


@dataclass
class SampleColumns:
    """A run of samples as columns, in log-time order (the chunk form of a replay source).

    Attributes
    ----------
    stamps_ns : numpy.ndarray
        Log times [ns] (int64, or uint64 from a bag), non-decreasing.
    topic_code : numpy.ndarray
        :data:`TOPIC_CODES` value of each sample (int8).
    number : numpy.ndarray
        Value of numeric samples: altitude [m above the airport], N1 [% of reference],
        Mach [-] (float64; NaN for string samples).
    text_index : numpy.ndarray
        For string samples (flight_phase, airport) the index of the value in ``text``
        (int32; -1 for numeric samples).
    text : list of str
        The distinct strings of the chunk.
    """

    stamps_ns: np.ndarray
    topic_code: np.ndarray
    number: np.ndarray
    text_index: np.ndarray
    text: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return int(self.stamps_ns.size)

    @property
    def topics(self) -> list[str]:
        """Logical topic name of each sample (the replay driver's chunk protocol)."""
        return [_NAMES[c] for c in self.topic_code.tolist()]

    @property
    def values(self) -> list[Any]:
        """Python value of each sample (str or float), as the per-sample path takes it."""
        text = self.text
        return [text[t] if t >= 0 else v
                for v, t in zip(self.number.tolist(), self.text_index.tolist())]

    def samples(self) -> Iterator[tuple[str, int, Any]]:
        """The samples as ``(topic, stamp_ns, value)``, in order (the per-sample form)."""
        for i in range(len(self)):
            yield self.sample(i)

    def sample(self, i: int) -> tuple[str, int, Any]:
        """Sample ``i`` as ``(topic, stamp_ns, value)``."""
        t = int(self.text_index[i])
        value = self.text[t] if t >= 0 else float(self.number[i])
        return _NAMES[int(self.topic_code[i])], int(self.stamps_ns[i]), value

    @classmethod
    def from_samples(cls, samples: Sequence[tuple[str, int, Any]], *,
                     unsigned: bool = False) -> SampleColumns:
        """Columns of ``(topic, stamp_ns, value)`` samples (logical topics, str or float).

        ``unsigned``: keep the stamps as uint64 (bag log times), else int64.
        """
        text: list[str] = []
        where: dict[str, int] = {}
        n = len(samples)
        stamps = np.empty(n, dtype=np.uint64 if unsigned else np.int64)
        codes = np.empty(n, dtype=np.int8)
        number = np.full(n, np.nan)
        tix = np.full(n, -1, dtype=np.int32)
        for i, (topic, stamp, value) in enumerate(samples):
            stamps[i] = stamp
            codes[i] = TOPIC_CODES[topic]
            if isinstance(value, str):
                k = where.get(value)
                if k is None:
                    k = where[value] = len(text)
                    text.append(value)
                tix[i] = k
            else:
                number[i] = value
        return cls(stamps, codes, number, tix, text)


@dataclass(frozen=True)
class ChunkEffect:
    """What a run of a chunk's samples does to a tracker (applied by the tracker).

    Attributes
    ----------
    dose_mg : numpy.ndarray
        Dose increments of the closed intervals, in stream order [mg].
    dose_phase_index : numpy.ndarray
        Phase index (:data:`~hpcfoul_ros.core.streaming.held_dose.PHASE_INDEX`) of each.
    gaps : int
        Intervals longer than ``max_sample_gap_s`` (not integrated).
    rejected : int
        Samples refused; ``last_rejection`` the reason of the latest one.
    last_rejection : str or None
    samples : int
        Samples accepted; ``held`` the held state after the latest one (unused if 0).
    held : HeldState
    touchdown_index : int or None
        Chunk index of the touchdown sample that ends this run (None for the last run):
        the tracker applies the effect, then the touchdown at ``held.last_stamp_ns``.
    """

    dose_mg: np.ndarray
    dose_phase_index: np.ndarray
    gaps: int
    rejected: int
    last_rejection: str | None
    samples: int
    held: HeldState
    touchdown_index: int | None


def chunk_effects(held: HeldState, config: Any, layer1: Any, environments: Any,
                  chunk: SampleColumns, start: int = 0) -> list[ChunkEffect] | None:
    """The effect of ``chunk[start:]`` on a tracker holding ``held``, cut at touchdowns.

    Parameters
    ----------
    held : HeldState
        The tracker's held state (:meth:`EngineTracker.held_state`), its interval buffer
        flushed.
    config : TrackerConfig
        The tracker's settings (airport, season, gap and airborne rules).
    layer1 : HeldDoseIntegrator
        The tracker's Layer-1 integrator (Eq. (dose), airports by index).
    environments : EnvironmentSet
        The known airports (rejection reasons).
    chunk : SampleColumns
        Samples in log-time order.
    start : int
        First sample to apply (those before were skipped by the replay cursor).

    Returns
    -------
    list of ChunkEffect or None
        One effect per touchdown (``touchdown_index`` set) and a last one for the rest;
        None if the vectorised rules do not cover the chunk (submit it per sample).
    """
    stamps = chunk.stamps_ns[start:]
    m_all = stamps.size
    if m_all == 0:
        return []
    if stamps.dtype == np.uint64:
        if int(stamps.max()) > _INT64_MAX:
            return None
        stamps = stamps.astype(np.int64)
    if m_all > 1 and bool((stamps[1:] < stamps[:-1]).any()) or int(stamps[0]) < 0:
        return None
    code = chunk.topic_code[start:]
    number = chunk.number[start:]
    tix = chunk.text_index[start:]
    text = chunk.text
    # per distinct string: phase index / airport index (-1: not one); last entry: none
    phase_of = np.array([PHASE_INDEX.get(t, -1) for t in text] + [-1], dtype=np.intp)
    airport_of = np.array([layer1.airport_index.get(t, -1) for t in text] + [-1],
                          dtype=np.intp)
    # --- validation (sample_rejection's rules, on whole columns): a number within its
    # topic's range (False for NaN and strings), or a known phase or airport string on
    # its own topic: text_ok[code, 1 + text index], column 0 for "no string"
    with np.errstate(invalid='ignore'):
        ok = (number >= _LOW[code]) & (number <= _HIGH[code])
    width = len(text) + 1
    text_ok = np.zeros((_LOW.size, width), dtype=bool)
    text_ok[_PHASE, 1:] = phase_of[:-1] >= 0
    text_ok[_AIRPORT, 1:] = airport_of[:-1] >= 0
    ok |= text_ok.ravel()[code.astype(np.intp) * width + (tix + 1)]
    last0 = held.last_stamp_ns
    if last0 is not None and int(stamps[0]) < last0:
        ok &= stamps >= last0
    if ok.all():
        rejected_at = np.empty(0, dtype=np.intp)
        acc = None
        S, C, num, T = stamps, code, number, tix
    else:
        rejected_at = np.flatnonzero(~ok)
        acc = np.flatnonzero(ok)
        S, C, num, T = stamps[acc], code[acc], number[acc], tix[acc]
    m = S.size
    # --- hold rule: index of each topic's latest sample so far
    after = {c: hold_index(C == c) for c in (_PHASE, _ALT, _N1, _MACH, _AIRPORT)}
    ph0 = -1 if held.phase is None else PHASE_INDEX[held.phase]
    ap_topic0 = -1 if held.airport_topic is None else layer1.airport_index[held.airport_topic]
    ph_code = phase_of[T]            # -1 for non-phase samples (T == -1 -> last entry)
    ph_code = np.where(C == _PHASE, ph_code, -1)
    ap_code = np.where(C == _AIRPORT, airport_of[T], -1)
    prior = {_ALT: held.altitude_m, _N1: held.n1_pct, _MACH: held.mach}
    # --- season rule: the auto season after each accepted sample, evaluated per UTC day
    fixed = config.season != SEASON_AUTO
    day0, season0 = held.season_day, held.season_auto
    day = season_day(S)
    starts = np.empty(m, dtype=bool)
    if m:
        starts[0] = day0 is None or int(day[0]) != day0
        np.not_equal(day[1:], day[:-1], out=starts[1:])
    start_at = np.flatnonzero(starts)
    s_idx = np.full(start_at.size + 1, -1 if season0 is None else SEASONS.index(season0),
                    dtype=np.intp)
    for q, j in enumerate(start_at.tolist()):
        s_idx[q] = SEASONS.index(season_from_stamp_ns(int(S[j])))

    def season_after(j: np.ndarray | int) -> np.ndarray:
        """The auto season (index) after accepted sample(s) ``j``."""
        return s_idx[np.searchsorted(start_at, j, side='right') - 1]

    # --- gap rule: intervals that close with dt > 0 are the only ones that matter
    prev = np.empty(m, dtype=np.int64)
    if m:
        prev[0] = S[0] if last0 is None else last0
        prev[1:] = S[:-1]
    has = np.flatnonzero(S > prev)
    dt_s, gap = interval_rule(prev[has], S[has], config.max_sample_gap_s)
    gap_pos = has[gap]
    k = has[~gap]
    dt_k = dt_s[~gap]
    kb = k - 1  # the sample before the interval's end: its held values

    def held_at(c: int, values: np.ndarray, initial: float) -> np.ndarray:
        idx = np.where(kb >= 0, after[c][kb], -1)
        ext = np.append(values.astype(float), initial)
        return ext[idx]

    nan = np.nan
    h_phase = np.append(ph_code, ph0)[np.where(kb >= 0, after[_PHASE][kb], -1)]
    h_alt = held_at(_ALT, num, nan if prior[_ALT] is None else prior[_ALT])
    h_n1 = held_at(_N1, num, nan if prior[_N1] is None else prior[_N1])
    h_mach = held_at(_MACH, num, nan if prior[_MACH] is None else prior[_MACH])
    h_ap_topic = np.append(ap_code, ap_topic0)[np.where(kb >= 0, after[_AIRPORT][kb], -1)]
    h_ap = np.where(h_ap_topic >= 0, h_ap_topic, layer1.airport_index[config.airport])
    if fixed:
        h_season = np.full(k.size, SEASONS.index(config.season), dtype=np.intp)
    else:
        auto0 = -1 if season0 is None else SEASONS.index(season0)
        h_season = np.where(kb >= 0, season_after(kb), auto0)
    live = (h_phase >= 0) & ~np.isnan(h_alt) & ~np.isnan(h_n1) & (h_season >= 0)
    if not live.all():
        k, h_ap, h_season, h_phase = k[live], h_ap[live], h_season[live], h_phase[live]
        h_alt, h_mach, h_n1, dt_k = h_alt[live], h_mach[live], h_n1[live], dt_k[live]
    kpos = k
    inc = layer1.interval_doses_mg(h_ap, h_season, h_phase, h_alt, h_mach, h_n1, dt_k)
    inc_phase = h_phase
    # held phase before each phase sample (for the change/touchdown walk)
    jp = np.flatnonzero(C == _PHASE)
    pv = ph_code[jp]
    pv_before = np.empty(jp.size, dtype=np.intp)
    if jp.size:
        pv_before[0] = ph0
        pv_before[1:] = pv[:-1]
    changed = pv != pv_before
    # --- touchdown rule at each phase change, in order
    since = held.airborne_since_ns
    min_air = config.min_airborne_s
    touchdowns: list[int] = []
    for j, p in zip(jp[changed].tolist(), pv_before[changed].tolist()):
        touchdown, since = touchdown_step(p >= 0 and bool(_AIRBORNE[p]),
                                          bool(_AIRBORNE[int(ph_code[j])]), since,
                                          int(S[j]), min_air)
        if touchdown:
            touchdowns.append(j)
    since_final = since

    # --- the effects up to each touchdown, then the rest
    done_acc, done_inc, done_gap, done_rej = 0, 0, 0, 0
    effects: list[ChunkEffect] = []
    current = held

    def effect(upto: int, airborne_since: int | None, touchdown: int | None) -> None:
        """Accepted samples [done_acc, upto] and every sample before (all if the last)."""
        nonlocal done_acc, done_inc, done_gap, done_rej, current
        orig_end = m_all if touchdown is None else (upto if acc is None else int(acc[upto])) + 1
        k_end = int(np.searchsorted(kpos, upto, side='right'))
        g_end = int(np.searchsorted(gap_pos, upto, side='right'))
        r_end = int(np.searchsorted(rejected_at, orig_end))
        reason = None
        if r_end > done_rej:
            r = int(rejected_at[r_end - 1])
            k_before = int(np.searchsorted(acc, r)) - 1  # acc is set: there are rejections
            last_ns = int(S[k_before]) if k_before >= 0 else last0
            reason = sample_rejection(*chunk.sample(start + r), last_ns, environments)[0]
            if reason is None:  # the vectorised rule and the scalar one disagree: a bug
                raise AssertionError('columnar replay rejected a sample the rules accept: '
                                     f'{chunk.sample(start + r)!r}')
        n_acc = max(0, upto + 1 - done_acc)
        if n_acc:
            j = upto

            def latest(c: int, values: Any, initial: Any) -> Any:
                i = int(after[c][j])
                return values(i) if i >= 0 else initial

            current = HeldState(
                phase=latest(_PHASE, lambda i: PHASES[int(ph_code[i])], current.phase),
                altitude_m=latest(_ALT, lambda i: float(num[i]), current.altitude_m),
                n1_pct=latest(_N1, lambda i: float(num[i]), current.n1_pct),
                mach=latest(_MACH, lambda i: float(num[i]), current.mach),
                airport_topic=latest(_AIRPORT, lambda i: layer1.airports[int(ap_code[i])],
                                     current.airport_topic),
                last_stamp_ns=int(S[j]), airborne_since_ns=airborne_since,
                season_day=season_day(int(S[j])),
                season_auto=SEASONS[int(season_after(j))])
        effects.append(ChunkEffect(
            dose_mg=inc[done_inc:k_end], dose_phase_index=inc_phase[done_inc:k_end],
            gaps=g_end - done_gap, rejected=r_end - done_rej, last_rejection=reason,
            samples=n_acc, held=current,
            touchdown_index=None if touchdown is None else start + touchdown))
        done_acc, done_inc, done_gap, done_rej = max(done_acc, upto + 1), k_end, g_end, r_end

    for j in touchdowns:
        effect(j, None, j if acc is None else int(acc[j]))
    effect(m - 1, since_final, None)
    return effects

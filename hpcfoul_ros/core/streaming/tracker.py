"""Streaming Layer 1 and the touchdown rule: one engine's live fouling tracker.

:class:`EngineTracker` is the single code path shared by the live node, the
node's bag replay and the offline ``hpcfoul replay``: samples of the held input
signals (``flight_phase``, ``altitude``, ``n1`` and the optional ``mach`` and
``airport``) go in through :meth:`EngineTracker.submit`, flights come out.

Integration rule (the same as :func:`hpcfoul_ros.core.chain.dose.integrate_held`):
every input is a held signal; each accepted sample closes the interval since the
previous accepted sample, which is integrated at the dose rate of Eq. (dose)
evaluated on the values held at its start (zero-order hold, left end point) and
credited to the phase held at its start. An interval longer than
``max_sample_gap_s`` is not integrated and is counted in ``gaps``. Nothing is
integrated until phase, altitude and N1 have all been received.

Intervals are buffered (their held values and duration) and evaluated in batches by
the one vectorised dose-rate function through
:class:`~hpcfoul_ros.core.streaming.held_dose.HeldDoseIntegrator`; the buffer is flushed at
touchdown, at :meth:`EngineTracker.to_dict` (checkpoint), whenever ``flight_dose_mg`` or
``phase_dose_mg`` is read, and every :data:`MAX_PENDING_INTERVALS` intervals. Any
mass-flow model takes this path. Increments are added in stream order, so flush
points never change the result.

Touchdown rule (docs/design.md s.5): the first ground phase after an airborne stint
that lasted at least ``min_airborne_s`` ends the flight; its accumulated dose is
applied to the deposition state as one cycle. A bounced landing (a short ground
contact followed by a short airborne stint) therefore counts once. Dose collected
after the touchdown sample (taxi-in) belongs to the next cycle; no dose is dropped.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

import numpy as np

from ..chain.dose import flight_dose
from ..chain.engine_flow import MassFlowModel, SurrogateMassFlow
from ..chain.environment import SEASONS, EnvironmentSet, season_from_stamp_ns
from ..chain.flight_profile import AIRBORNE_PHASES, PHASES, FlightProfile
from ..chain.parameters import EngineParameters
from ..drivers.model import FlightResult, HpcFoulingModel
from ..drivers.threshold import cycles_to_threshold
from ..errors import HpcFoulError
from ..units import MG_PER_KG
from .held_dose import PHASE_INDEX, HeldDoseIntegrator, accumulate_mg, add_phase_doses
from .rules import (
    HeldState,
    interval_rule,
    next_day_ns,
    sample_rejection,
    season_day,
    touchdown_step,
)
from .settings import (
    INPUT_LIMITS,
    NODE_SETTING_RANGES,
    SEASON_AUTO,
    TOPICS,
    TRACKER_FIELDS,
    TrackerConfig,
    validate_node_settings,
    validate_tracker_config,
)
from .tracker_state import TrackerSnapshot

__all__ = [  # the settings names are re-exported from .settings
    'INPUT_LIMITS',
    'NODE_SETTING_RANGES',
    'TOPICS',
    'TRACKER_FIELDS',
    'EngineTracker',
    'TrackerConfig',
    'submit_each',
    'validate_node_settings',
    'validate_tracker_config',
]

#: Buffered intervals that force a flush (bounds the buffer's memory).
MAX_PENDING_INTERVALS = 8192
_SEASON_AUTO = SEASON_AUTO
_SEASON_INDEX = {s: i for i, s in enumerate(SEASONS)}  # SEASONS.index as a lookup


class EngineTracker:
    """One engine's streaming dose integrator, touchdown detector and fouling model.

    Parameters
    ----------
    engine, environments, profile, flow
        The model configuration (as
        :meth:`hpcfoul_ros.core.model_setup.ModelSetup.load` builds it).
    config : TrackerConfig
        Validated here against the configured airports.
    state : dict, optional
        A :meth:`to_dict` result to resume from (mid-flight included).

    Attributes
    ----------
    rejected_samples : int
        Samples refused by :meth:`submit` (bad value, type, topic or time).
    last_rejection : str or None
        Reason of the latest rejection.
    gaps : int
        Intervals longer than ``max_sample_gap_s`` that were not integrated.
    flight_dose_mg : float
        Dose accumulated since the last touchdown [mg].
    phase_dose_mg : dict
        The same, per phase [mg] (every phase of :data:`PHASES`).
    last_flight_dose_mg : float
        Dose of the last completed cycle [mg].
    flights : list of dict
        One entry per cycle: ``cycle``, ``dose_mg``, ``touchdown_ns``, ``airport``,
        ``season``.
    model : HpcFoulingModel
        The deposition state (``model.state``).
    """

    def __init__(self, engine: EngineParameters, environments: EnvironmentSet,
                 profile: FlightProfile, flow: MassFlowModel | None, config: TrackerConfig,
                 state: dict | None = None) -> None:
        self.engine = engine
        self.environments = environments
        self.profile = profile
        self.flow = flow or SurrogateMassFlow(engine.mass_flow)
        self.config = validate_tracker_config(config, environments.codes())
        self.layer1 = HeldDoseIntegrator(engine, environments, profile, self.flow)
        self.model = HpcFoulingModel(engine)
        self._return_dose_cache: dict[tuple[str, str], float] = {}
        self._ctt_cache: tuple[Any, float] | None = None
        self._reset_stream()
        if state is not None:
            self._load(state)

    # ------------------------------------------------------------------ state
    def _reset_stream(self) -> None:
        self.rejected_samples = 0
        self.last_rejection: str | None = None
        self.gaps = 0
        self.samples = 0
        self.phase: str | None = None
        self.altitude_m: float | None = None
        self.n1_pct: float | None = None
        self.mach: float | None = None
        self.airport_topic: str | None = None
        self.last_stamp_ns: int | None = None
        self.airborne_since_ns: int | None = None
        self._flight_dose_mg = 0.0
        self._phase_dose_mg: dict[str, float] = dict.fromkeys(PHASES, 0.0)
        self._pending: list[tuple[tuple[float, ...], float]] = []
        self.last_flight_dose_mg = 0.0
        self.flights: list[dict[str, Any]] = []
        self._season_day: int | None = None
        self._season_auto: str | None = None
        self._season_next_ns = -1  # the UTC day may change at this stamp [ns] (-1: unknown)
        self._held_key: tuple[float, ...] | None = None

    @property
    def airport(self) -> str:
        """Airport in use: the last ``airport`` sample, else the configured default."""
        return self.airport_topic or self.config.airport

    @property
    def season(self) -> str | None:
        """Season in use: fixed by config, or of the last sample's UTC date (None before)."""
        if self.config.season != _SEASON_AUTO:
            return self.config.season
        return self._season_auto

    @property
    def airborne(self) -> bool:
        return self.phase in AIRBORNE_PHASES

    def set_config(self, config: TrackerConfig) -> None:
        """Replace the settings (validated); held values and dose are kept."""
        self.flush()
        self.config = validate_tracker_config(config, self.environments.codes())
        self._held_key = None
        self._ctt_cache = None

    def to_dict(self) -> dict[str, Any]:
        """Complete state as JSON-ready plain data, in-flight integrator included.

        The mapping of :meth:`TrackerSnapshot.to_dict
        <hpcfoul_ros.core.streaming.tracker_state.TrackerSnapshot.to_dict>`.
        """
        return self.snapshot().to_dict()

    def snapshot(self) -> TrackerSnapshot:
        """The complete state (buffer flushed) as a :class:`TrackerSnapshot` (shares lists)."""
        self.flush()
        return TrackerSnapshot(
            self.model.state, self.held_state(), self._flight_dose_mg, self._phase_dose_mg,
            self.last_flight_dose_mg, self.flights, self.rejected_samples, self.last_rejection,
            self.gaps, self.samples)

    @classmethod
    def from_dict(cls, data: dict, engine: EngineParameters, environments: EnvironmentSet,
                  profile: FlightProfile, flow: MassFlowModel | None,
                  config: TrackerConfig) -> EngineTracker:
        """Rebuild a tracker from :meth:`to_dict` output (validated)."""
        return cls(engine, environments, profile, flow, config, state=data)

    def _load(self, data: Any) -> None:
        snap = TrackerSnapshot.from_dict(data, self.model.chain, self.environments.codes())
        self.model.state = snap.engine_state
        self._hold(snap.held)
        self._pending = []
        self._flight_dose_mg = snap.flight_dose_mg
        self._phase_dose_mg = snap.phase_dose_mg
        self.last_flight_dose_mg = snap.last_flight_dose_mg
        self.flights = snap.flights
        self.rejected_samples = snap.rejected_samples
        self.gaps = snap.gaps
        self.samples = snap.samples
        self.last_rejection = snap.last_rejection
        if snap.held.last_stamp_ns is not None and snap.held.season_day is None:
            self._update_season(snap.held.last_stamp_ns)

    # ---------------------------------------------------------------- samples
    def reject(self, reason: str) -> None:
        """Count a sample refused outside :meth:`submit` (e.g. no clock yet in the node)."""
        self.rejected_samples += 1
        self.last_rejection = reason

    _reject = reject

    def _update_season(self, stamp_ns: int) -> None:
        day = season_day(stamp_ns)
        if day != self._season_day:
            season = season_from_stamp_ns(stamp_ns)
            self._season_day = day
            self._season_next_ns = next_day_ns(day)
            if season != self._season_auto:
                self._season_auto = season
                self._held_key = None

    @property
    def flight_dose_mg(self) -> float:
        """Dose accumulated since the last touchdown [mg] (flushes the buffer)."""
        if self._pending:
            self.flush()
        return self._flight_dose_mg

    @property
    def phase_dose_mg(self) -> dict[str, float]:
        """The same per phase [mg], every phase of :data:`PHASES` (flushes the buffer)."""
        if self._pending:
            self.flush()
        return self._phase_dose_mg

    def _make_held_key(self) -> tuple[float, ...] | None:
        """(airport, season, phase indices, altitude, Mach or NaN, N1) of the held values."""
        phase, altitude_m, n1_pct = self.phase, self.altitude_m, self.n1_pct
        if phase is None or altitude_m is None or n1_pct is None:
            return None
        season = self.season
        if season is None:
            return None
        mach = self.mach
        key = (self.layer1.airport_index[self.airport], _SEASON_INDEX[season],
               PHASE_INDEX[phase], altitude_m, math.nan if mach is None else mach, n1_pct)
        self._held_key = key
        return key

    def flush(self) -> None:
        """Integrate the buffered intervals into the flight and phase doses (Eq. (dose)).

        One call of the vectorised dose-rate function per batch
        (:meth:`HeldDoseIntegrator.interval_doses_mg`); increments are added in stream
        order, so the result does not depend on when this is called.
        """
        rows = self._pending
        if not rows:
            return
        self._pending = []
        keys = np.array([r[0] for r in rows])
        dt_s = np.array([r[1] for r in rows])
        phase_idx = keys[:, 2].astype(np.intp)
        inc = self.layer1.interval_doses_mg(keys[:, 0].astype(np.intp),
                                            keys[:, 1].astype(np.intp), phase_idx,
                                            keys[:, 3], keys[:, 4], keys[:, 5], dt_s)
        self._flight_dose_mg = accumulate_mg(self._flight_dose_mg, inc)
        add_phase_doses(self._phase_dose_mg, phase_idx, inc)

    def rate_kg_s(self) -> float | None:
        """Dose rate of the held values [kg/s]; None until phase, altitude and N1 are held."""
        key = self._held_key or self._make_held_key()
        if key is None:
            return None
        k = np.array([key])
        return float(self.layer1.rates_kg_s(k[:, 0].astype(np.intp), k[:, 1].astype(np.intp),
                                            k[:, 2].astype(np.intp), k[:, 3], k[:, 4],
                                            k[:, 5])[0])

    def submit(self, topic: str, stamp_ns: int, value: Any) -> FlightResult | None:
        """Feed one sample; return the :class:`FlightResult` if it is a touchdown.

        Parameters
        ----------
        topic : str
            One of :data:`TOPICS`.
        stamp_ns : int
            Sample time [ns] (node clock live, log time in a bag); never decreasing.
        value : str or float
            Phase name or airport code (str), or altitude [m above the airport],
            N1 [% of reference], Mach [-] (float).

        Notes
        -----
        A bad sample (unknown topic, wrong type, NaN/inf, out of :data:`INPUT_LIMITS`,
        unknown phase or airport, time going backwards) is rejected: counted in
        ``rejected_samples``, its reason kept in ``last_rejection``, the state left
        untouched. This method never raises on sample content.
        """
        # --- validate (no state change before this passes)
        last = self.last_stamp_ns
        reason, stamp_ns, value = sample_rejection(topic, stamp_ns, value, last,
                                                   self.environments)
        if reason is not None:
            self._reject(reason)
            return None
        # --- close the interval [last, stamp) on the held values
        self.samples += 1
        if stamp_ns != last:  # a new instant (stamp_ns > last, or the first sample)
            if last is not None:
                dt_s, is_gap = interval_rule(last, stamp_ns, self.config.max_sample_gap_s)
                if is_gap:
                    self.gaps += 1
                else:
                    key = self._held_key
                    if key is None:
                        key = self._make_held_key()
                    if key is not None:
                        pending = self._pending
                        pending.append((key, dt_s))
                        if len(pending) >= MAX_PENDING_INTERVALS:
                            self.flush()
            self.last_stamp_ns = stamp_ns
            if stamp_ns >= self._season_next_ns:  # stamps never decrease: same day before
                self._update_season(stamp_ns)
        # --- hold the new value
        if topic == 'flight_phase':
            return None if value == self.phase else self._phase_sample(stamp_ns, value)
        if topic == 'altitude':
            if value != self.altitude_m:
                self.altitude_m = value
                self._held_key = None
        elif topic == 'n1':
            if value != self.n1_pct:
                self.n1_pct = value
                self._held_key = None
        elif topic == 'mach':
            if value != self.mach:
                self.mach = value
                self._held_key = None
        elif value != self.airport_topic:
            self.airport_topic = value
            self._held_key = None
        return None

    def held_state(self) -> HeldState:
        """What the tracker holds between samples (the columnar rules' input)."""
        return HeldState(self.phase, self.altitude_m, self.n1_pct, self.mach,
                         self.airport_topic, self.last_stamp_ns, self.airborne_since_ns,
                         self._season_day, self._season_auto)

    def submit_chunk(self, chunk: Any, start: int = 0) -> Iterator[tuple[int, FlightResult]]:
        """Feed ``chunk[start:]``; yield ``(index, FlightResult)`` at each touchdown.

        A :class:`~hpcfoul_ros.core.streaming.columnar.SampleColumns` chunk takes the
        columnar path: :func:`~hpcfoul_ros.core.streaming.columnar.chunk_effects` works
        out, on whole arrays and by the same rules as :meth:`submit`, what the samples do
        up to each touchdown (:class:`~hpcfoul_ros.core.streaming.columnar.ChunkEffect`);
        the tracker applies each effect, then the touchdown. Any other chunk with
        ``topics``, ``stamps_ns`` and ``values`` is submitted sample by sample. When a
        touchdown at ``index`` is yielded, ``chunk[start:index + 1]`` has been applied.
        """
        from .columnar import SampleColumns, chunk_effects

        effects = None
        if isinstance(chunk, SampleColumns):
            self.flush()
            effects = chunk_effects(self.held_state(), self.config, self.layer1,
                                    self.environments, chunk, start)
        if effects is not None:
            for effect in effects:
                self._apply(effect)
                if effect.touchdown_index is not None:
                    yield effect.touchdown_index, self._touchdown(self.last_stamp_ns)
            return
        yield from submit_each(self.submit, chunk, start)

    def _apply(self, effect: Any) -> None:
        """Apply a :class:`~hpcfoul_ros.core.streaming.columnar.ChunkEffect`."""
        self._flight_dose_mg = accumulate_mg(self._flight_dose_mg, effect.dose_mg)
        add_phase_doses(self._phase_dose_mg, effect.dose_phase_index, effect.dose_mg)
        self.gaps += effect.gaps
        if effect.rejected:
            self.rejected_samples += effect.rejected
            self.last_rejection = effect.last_rejection
        if effect.samples:
            self.samples += effect.samples
            self._hold(effect.held)

    def _hold(self, held: HeldState) -> None:
        """Take the held values of a snapshot or a chunk's effect."""
        self.phase = held.phase
        self.altitude_m, self.n1_pct, self.mach = held.altitude_m, held.n1_pct, held.mach
        self.airport_topic = held.airport_topic
        self.last_stamp_ns = held.last_stamp_ns
        self.airborne_since_ns = held.airborne_since_ns
        day = self._season_day = held.season_day
        self._season_auto = held.season_auto
        self._season_next_ns = -1 if day is None else next_day_ns(day)
        self._held_key = None

    def _phase_sample(self, stamp_ns: int, phase: str) -> FlightResult | None:
        previous = self.phase
        self.phase = phase
        self._held_key = None
        touchdown, self.airborne_since_ns = touchdown_step(
            previous in AIRBORNE_PHASES, phase in AIRBORNE_PHASES, self.airborne_since_ns,
            stamp_ns, self.config.min_airborne_s)
        return self._touchdown(stamp_ns) if touchdown else None

    def _touchdown(self, stamp_ns: int) -> FlightResult:
        self.flush()
        dose = self._flight_dose_mg
        result = self.model.advance(dose / MG_PER_KG)
        self.last_flight_dose_mg = dose
        self._flight_dose_mg = 0.0
        self._phase_dose_mg = dict.fromkeys(PHASES, 0.0)
        # eta_hpc/delta_eta after the flight: per-flight outputs of a resumed state
        # (replay JSON, operators' units, docs/design.md s.11) read them from here
        self.flights.append({'cycle': result.cycle, 'dose_mg': result.dose_mg,
                             'touchdown_ns': stamp_ns, 'eta_hpc': result.eta_hpc,
                             'delta_eta': result.delta_eta,
                             'airport': self.airport, 'season': self.season})
        self._ctt_cache = None
        return result

    # ------------------------------------------------------------ read-outs
    def result(self) -> FlightResult:
        """The current deposition state as a :class:`FlightResult` (last cycle's numbers)."""
        return self.model.result(self.last_flight_dose_mg / MG_PER_KG)

    def wash(self, stamp_ns: int | None = None) -> float:
        """Record a compressor wash (``wash_recovery_fraction``); mass removed [kg]."""
        removed = self.model.wash(self.config.wash_recovery_fraction, stamp_ns)
        self._ctt_cache = None
        return removed

    def return_flight_dose_mg(self, airport: str | None = None,
                              season: str | None = None) -> float:
        """Shipped return-flight dose at an airport and season [mg] (cached)."""
        airport = airport or self.airport
        season = season or self.season
        if season is None:
            raise HpcFoulError('season: unknown until the first sample (season is auto)')
        key = (airport, season)
        dose = self._return_dose_cache.get(key)
        if dose is None:
            env = self.environments[airport]
            dose = flight_dose(self.engine, env, season, self.profile, flow=self.flow).dose_mg
            self._return_dose_cache[key] = dose
        return dose

    def cycles_to_threshold(self) -> float:
        """Flights left until the loss reaches ``wash_threshold_delta_eta``.

        Assumes the current airport and season's return flight from now on
        (:func:`hpcfoul_ros.core.drivers.threshold.cycles_to_threshold`); ``inf`` if never,
        ``nan`` while the season is still unknown (auto, no sample yet).
        """
        season = self.season
        if season is None:
            return math.nan
        st = self.model.state
        key = (self.airport, season, st.cycles, len(st.washes), tuple(st.stator_kg),
               self.config.wash_threshold_delta_eta)
        if self._ctt_cache is not None and self._ctt_cache[0] == key:
            return self._ctt_cache[1]
        value = cycles_to_threshold(self.model.chain, st, self.return_flight_dose_mg() / MG_PER_KG,
                                    self.config.wash_threshold_delta_eta)
        self._ctt_cache = (key, value)
        return value


def submit_each(submit: Any, chunk: Any, start: int = 0,
                ) -> Iterator[tuple[int, FlightResult]]:
    """Feed ``chunk[start:]`` (``topics``, ``stamps_ns``, ``values``) to ``submit`` one
    sample at a time; yield ``(index, FlightResult)`` at each touchdown (the per-sample
    form of a chunk, numpy scalars as Python ones)."""
    topics, stamps, values = chunk.topics, chunk.stamps_ns, chunk.values
    for i in range(start, len(stamps)):
        value = values[i]
        item = getattr(value, 'item', None)  # numpy scalar -> Python scalar
        result = submit(str(topics[i]), int(stamps[i]), item() if callable(item) else value)
        if result is not None:
            yield i, result

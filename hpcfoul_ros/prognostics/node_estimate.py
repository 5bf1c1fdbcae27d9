"""The node's side of the fusion: parameters, events, diagnostics keys (no rclpy here).

``fouling_node`` holds a :class:`NodeFusion` when ``measured_delta_eta_topic`` is not
empty. The node calls :meth:`on_touchdown` after a flight was applied and
checkpointed, :meth:`on_measurement` for each ``measured_delta_eta`` value (then
checkpoints at once, so a kill -9 loses at most that measurement), :meth:`on_wash`
with a recorded wash; :meth:`to_state` goes into the state file (format version 2,
``prognostics``); :meth:`values` are the docs/design.md s.8 keys of ``HPC efficiency``
and :meth:`assessment` the residual alarm (WARN), merged with the efficiency level.
"""

from __future__ import annotations

import math
from typing import Any

from ..core.errors import HpcFoulError, check_range
from ..core.streaming.health import Assessment
from ..core.streaming.residual_health import ResidualAlarm, validate_residual_alarm

__all__ = ['FUSION_PARAMETERS', 'LIVE_SAMPLES', 'NodeFusion', 'NodeFuture', 'NodeSnapshots',
           'live_fusion', 'node_future_doses_mg', 'validate_fusion_parameters']

# name -> (default, description, read-only after start[, descriptor bounds (inclusive)[,
# further constraints]]); rows of the node's parameter table (ros/parameters.py).
FUSION_PARAMETERS: dict[str, tuple[Any, ...]] = {
    'measured_delta_eta_topic': ('', 'Input std_msgs/Float64 measured delta_eta (gas-path '
                                 'analysis) after the latest completed flight; fused with the '
                                 "model (docs/design.md s.8); '' = off.", True),
    'measured_delta_eta_sigma': (1e-3, 'sd of a measured delta_eta [-]. Range (0, 1].', True,
                                 (0.0, 1.0), '> 0'),
    'residual_sigma_limit': (3.0, 'Measured delta_eta beyond this many sd of the model ... '
                             '[-]. Range (0, 100].', True, (0.0, 100.0), '> 0'),
    'residual_flights': (3, '... for this many measured flights in a row raises WARN. Range '
                         '[1, 10000].', True, (1, 10000)),
    'snapshot_topic': ('', 'Input diagnostic_msgs/DiagnosticStatus ECM snapshots: key-values '
                       'cycle (the completed flight it belongs to), regime (takeoff|cruise), '
                       'any of delta_egt_K, delta_wf_pct, delta_n2_pct, sigma_<parameter>, '
                       "stamp_ns (docs/design.md s.12); '' = off.", True),
}


def validate_fusion_parameters(values: dict[str, Any]) -> ResidualAlarm:
    """Check the fusion parameters; :class:`HpcFoulError` naming the one out of range."""
    topic = values.get('measured_delta_eta_topic', '')
    if not isinstance(topic, str):
        raise HpcFoulError(f'measured_delta_eta_topic: expected a topic name or \'\', got '
                           f'{topic!r}')
    snap = values.get('snapshot_topic', '')
    if not isinstance(snap, str):
        raise HpcFoulError(f"snapshot_topic: expected a topic name or '', got {snap!r}")
    check_range('measured_delta_eta_sigma', values.get('measured_delta_eta_sigma', 1e-3), 0.0,
                1.0, low_inclusive=False)
    return validate_residual_alarm(ResidualAlarm(values.get('residual_sigma_limit', 3.0),
                                                 values.get('residual_flights', 3)))


#: Forecast samples of the live estimate's cycles_to_threshold quantiles.
LIVE_SAMPLES = 300


def live_fusion(params: dict[str, Any], engine: Any, stored: dict[str, Any] | None,
                engine_state: Any) -> Any:
    """The :class:`.fusion.LiveFusion` of ``params``: ``stored`` restored, or a new one.

    A new estimate starts from ``engine_state`` (deposits and cycles of the tracker's
    :class:`~hpcfoul_ros.core.drivers.model.EngineState`, or None: cycle 0).
    ``params``: ``wash_threshold_delta_eta`` and the :data:`FUSION_PARAMETERS` values.
    The node and ``fleet-replay`` (:mod:`hpcfoul_ros.fleet.engine_estimate`) both use it.
    """
    from .engine_model import HpcFoulingPrognosticsModel, KernelAdapter
    from .live_estimate import LiveFusion

    alarm = validate_fusion_parameters(params)
    model = HpcFoulingPrognosticsModel(
        kernel=KernelAdapter(engine),
        wash_threshold_delta_eta=params['wash_threshold_delta_eta'],
        measurement_noise={'delta_eta': params['measured_delta_eta_sigma']})
    if stored is not None:
        return LiveFusion.from_dict(stored, model, alarm, samples=LIVE_SAMPLES)
    fusion = LiveFusion(model, alarm, samples=LIVE_SAMPLES)
    if engine_state is not None:
        fusion.align(engine_state.stator_kg, engine_state.rotor_kg, engine_state.cycles)
    return fusion


class NodeFusion:
    """The live estimate of the node's engine (wraps :class:`.fusion.LiveFusion`)."""

    def __init__(self, params: dict[str, Any], engine: Any, stored: dict[str, Any] | None,
                 tracker: Any) -> None:
        self.fusion = live_fusion(params, engine, stored, tracker.model.state)
        self.rejected = 0
        self.last_rejection: str | None = None
        cyc = tracker.model.state.cycles
        if self.fusion.est.cycles > cyc:
            raise HpcFoulError(f'state file prognostics.cycles: {self.fusion.est.cycles} is '
                               f'after the tracker\'s {cyc} cycles')
        # Flights applied while the estimate was not kept (fusion turned on later, or a
        # kill between a touchdown's checkpoint and ours): predicted at the last dose.
        while self.fusion.est.cycles < cyc:
            self.fusion.flight(tracker.last_flight_dose_mg)

    def on_touchdown(self, dose_mg: float) -> None:
        self.fusion.flight(dose_mg)

    def on_wash(self, recovery_fraction: float) -> None:
        self.fusion.wash(recovery_fraction)

    def on_measurement(self, value: Any) -> str | None:
        """Fuse one measured delta_eta; returns the reason if it was rejected."""
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(float(value)):
            reason = f'measured_delta_eta: {value!r} is not a finite number'
        elif self.fusion.est.cycles == 0:
            reason = 'measured_delta_eta: no completed flight to attach it to yet'
        else:
            try:
                self.fusion.measurement(float(value))
                return None
            except HpcFoulError as err:
                reason = str(err)
        self.rejected += 1
        self.last_rejection = reason
        return reason

    def to_state(self) -> dict[str, Any]:
        return self.fusion.to_dict()

    def values(self, future_dose_mg: Any, future_key: Any = None) -> list[tuple[str, Any]]:
        """The fused keys of ``HPC efficiency``; ``future_dose_mg`` None while the season
        is unknown (forecast quantiles NaN)."""
        k = self.fusion.keys(future_dose_mg, future_key)
        return [(name, k[name]) for name in (
            'exposure_multiplier', 'exposure_multiplier_sd', 'cycles_to_threshold_p05',
            'cycles_to_threshold_p50', 'cycles_to_threshold_p95', 'measurements')] + [
            ('residual_sigma', '' if k['residual_sigma'] is None else k['residual_sigma']),
            ('residual_streak', k['residual_streak']),
            ('rejected_measurements', self.rejected)]

    def assessment(self) -> Assessment:
        return self.fusion.health()


# -- ECM snapshots on the node (docs/design.md s.12) ---------------------------------------
_SNAPSHOT_KEYS = frozenset({'cycle', 'regime', 'stamp_ns', 'delta_egt_K', 'delta_wf_pct',
                            'delta_n2_pct', 'sigma_delta_egt_K', 'sigma_delta_wf_pct',
                            'sigma_delta_n2_pct'})
SNAPSHOT_STATE_KEYS = ('doses_mg', 'washes', 'snapshots', 'refused')


class NodeSnapshots:
    """The node's snapshot estimate: dose history, washes and snapshots, kept and persisted.

    :meth:`on_touchdown` after each applied flight, :meth:`on_wash` after a recorded
    wash, :meth:`on_snapshot` for each message's key-values. A snapshot names its flight:
    a late one updates that flight (the estimate is recomputed over the whole history),
    a repeated (cycle, regime) is refused and counted, as is one for a flight not flown
    yet or with bad fields (the node never dies on a bad message). The estimate is
    recomputed lazily, when :meth:`values` is asked after a change.
    """

    def __init__(self, table: Any, stored: dict[str, Any] | None = None,
                 kernel: Any = None, samples: int = LIVE_SAMPLES) -> None:
        from .snapshot_records import Snapshot

        self.table = table
        self.kernel = kernel
        self.samples = samples
        self.doses_mg: list[float] = []
        self.washes: dict[int, float] = {}
        self.snapshots: dict[tuple[int, str], Any] = {}
        self.refused = 0
        self.last_refusal: str | None = None
        self._result: Any = None
        self._dirty = True
        self._future_key: Any = None
        if stored is not None:
            try:
                self.doses_mg = [float(d) for d in stored['doses_mg']]
                self.washes = {int(c): float(f) for c, f in stored['washes']}
                for row in stored['snapshots']:
                    snap = Snapshot(int(row['cycle']), str(row['regime']),
                                    {p: (float(v), None if sd is None else float(sd))
                                     for p, (v, sd) in row['values'].items()})
                    self.snapshots[(snap.cycle, snap.regime)] = snap
                self.refused = int(stored['refused'])
                self.last_refusal = stored.get('last_refusal')
            except (KeyError, TypeError, ValueError) as err:
                raise HpcFoulError(f'state file prognostics.snapshots: malformed ({err})') \
                    from err

    @property
    def cycles(self) -> int:
        return len(self.doses_mg)

    def align(self, tracker: Any) -> None:
        """Catch up with the tracker's flights (topic turned on later, or a kill between a
        touchdown's checkpoint and ours): each missing flight's dose from the tracker's
        flight records, else its last flight dose."""
        cyc = tracker.model.state.cycles
        if self.cycles > cyc:
            raise HpcFoulError(f'state file snapshots.doses_mg: {self.cycles} flights, after '
                               f"the tracker's {cyc} cycles")
        by_cycle = {int(f['cycle']): float(f['dose_mg']) for f in tracker.flights
                    if 'cycle' in f and 'dose_mg' in f}
        while self.cycles < cyc:
            self.doses_mg.append(by_cycle.get(self.cycles + 1, tracker.last_flight_dose_mg))
            self._dirty = True

    def on_touchdown(self, dose_mg: float) -> None:
        self.doses_mg.append(float(dose_mg))
        self._dirty = True

    def on_wash(self, recovery_fraction: float) -> None:
        if self.cycles:
            self.washes[self.cycles] = float(recovery_fraction)
            self._dirty = True

    def on_snapshot(self, key_values: Any) -> str | None:
        """Store one snapshot (``(key, value)`` string pairs); the reason if refused."""
        from .snapshot_records import parse_snapshot

        try:
            record: dict[str, str] = {}
            for key, value in key_values:
                if key not in _SNAPSHOT_KEYS:
                    raise HpcFoulError(f'snapshot: key {key!r} is not one of '
                                       f'{", ".join(sorted(_SNAPSHOT_KEYS))}')
                if key in record:
                    raise HpcFoulError(f'snapshot: key {key!r} given twice')
                record[key] = str(value)
            snap = parse_snapshot(record, 'snapshot', self.cycles)
            if not snap.values:
                raise HpcFoulError('snapshot: no parameter value (delta_egt_K, delta_wf_pct '
                                   'or delta_n2_pct)')
            if (snap.cycle, snap.regime) in self.snapshots:
                raise HpcFoulError(f'snapshot: a {snap.regime} snapshot for cycle '
                                   f'{snap.cycle} is already stored (repeated)')
        except HpcFoulError as err:
            self.refused += 1
            self.last_refusal = str(err)
            return self.last_refusal
        self.snapshots[(snap.cycle, snap.regime)] = snap
        self._dirty = True
        return None

    def estimate(self, future_dose_mg: Any, future_key: Any = None) -> Any:
        """The :class:`~.snapshots.SnapshotEstimate`, or None before a snapshot.

        Recomputed after a flight, wash or snapshot, or when ``future_key`` (what the
        future loading depends on, e.g. airport and date) changes.
        """
        from .snapshots import estimate_snapshots

        if not self.snapshots or not self.cycles:
            return None
        if self._dirty or self._result is None or future_key != self._future_key:
            self._future_key = future_key
            snaps = sorted(self.snapshots.values(), key=lambda s: (s.cycle, s.regime))
            self._result = estimate_snapshots(
                doses_mg=self.doses_mg, snapshots=snaps, table=self.table,
                washes=self.washes, future_dose_mg=future_dose_mg, samples=self.samples,
                kernel=self.kernel)
            self._dirty = False
        return self._result

    def values(self, future_dose_mg: Any, future_key: Any = None) -> list[tuple[str, Any]]:
        """Keys of ``HPC efficiency`` for the snapshot estimate.

        Counts only before a snapshot or while ``future_dose_mg`` is None (the node's
        season unknown); ``snapshot_error`` if the estimate cannot be made (the node
        never dies on it).
        """
        out: list[tuple[str, Any]] = [('snapshots', len(self.snapshots)),
                                      ('snapshots_refused', self.refused),
                                      ('snapshot_last_refusal', self.last_refusal or '')]
        if future_dose_mg is None:
            return out
        try:
            res = self.estimate(future_dose_mg, future_key)
        except HpcFoulError as err:
            return [*out, ('snapshot_error', str(err))]
        if res is None:
            return out
        p05, p50, p95 = res.cycles_to_threshold
        return out + [
            ('snapshot_exposure_multiplier', res.multiplier.mean),
            ('snapshot_exposure_multiplier_sd', res.multiplier.sd),
            ('snapshot_egt_margin_loss_K', res.egt_margin_loss_K.mean),
            ('snapshot_cycles_to_threshold_p05', p05),
            ('snapshot_cycles_to_threshold_p50', p50),
            ('snapshot_cycles_to_threshold_p95', p95),
            ('snapshot_consistency_flag', res.consistency['flag'])]

    def to_state(self) -> dict[str, Any]:
        return {'doses_mg': list(self.doses_mg),
                'washes': [[c, f] for c, f in sorted(self.washes.items())],
                'snapshots': [{'cycle': s.cycle, 'regime': s.regime,
                               'values': {p: [v, sd] for p, (v, sd) in s.values.items()}}
                              for s in sorted(self.snapshots.values(),
                                              key=lambda s: (s.cycle, s.regime))],
                'refused': self.refused, 'last_refusal': self.last_refusal}


class NodeFuture:
    """The node's future loading, rebuilt when its airport or the UTC date change.

    :meth:`doses` gives ``(per-flight nominal doses [mg], key)`` for the forecast of both
    node estimates (:func:`node_future_doses_mg`); the key identifies them in the caches.
    """

    def __init__(self) -> None:
        self._key: Any = None
        self._doses: Any = None

    def doses(self, tracker: Any, stamp_ns: int) -> tuple[Any, Any]:
        import datetime as dt

        today = dt.datetime.fromtimestamp(stamp_ns / 1e9, tz=dt.UTC).date()
        key = (tracker.airport, today.isoformat())
        if key != self._key:
            self._doses = node_future_doses_mg(tracker, today)
            self._key = key
        return self._doses, key


def node_future_doses_mg(tracker: Any, today: Any, n: int = 100_000) -> Any:
    """The node's future loading: its airport from ``today`` on, seasons as they come.

    The rate is the tracker's flights per day over its history (2 per day before two
    flights are recorded); each flight's nominal dose is the tracker's return-flight dose
    at the airport in that date's season (:mod:`.schedule`).
    """
    from .schedule import Schedule, schedule_doses_mg

    flights = [f for f in tracker.flights if f.get('touchdown_ns')]
    rate = 2.0
    if len(flights) >= 2:
        span_days = (flights[-1]['touchdown_ns'] - flights[0]['touchdown_ns']) / 86_400e9
        rate = min(max(len(flights) / max(span_days, 1.0), 0.01), 100.0)
    return schedule_doses_mg(Schedule((tracker.airport,), today, rate), n,
                             tracker.return_flight_dose_mg)

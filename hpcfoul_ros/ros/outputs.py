"""What ``fouling_node`` publishes, shared by the live node and its bag replay.

Message builders are free functions (:func:`build_diagnostics`, :func:`deposition_msg`);
:class:`StatePublisher` owns the publishers (``/diagnostics`` reliable depth 10, the
latched numeric topics reliable + transient-local depth 1) and the optional output
recorder. Beside ``delta_eta`` the ``HPC efficiency`` status and two latched topics carry
the operators' units of docs/design.md s.11 (``egt_margin_loss_K``,
``fuel_burn_increase_pct``), from the setup's one conversion
(:meth:`hpcfoul_ros.core.model_setup.ModelSetup.operators_units`). Status names carry
the node's fully qualified name without its leading slash (:func:`status_prefix`,
docs/design.md s.5), so engines in namespaces never share a name.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from typing import Any

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension

from ..core.chain.flight_profile import PHASES
from ..core.constants import N_DEPOSITION_STAGES
from ..core.streaming.health import format_value
from ..core.streaming.tracker import EngineTracker

__all__ = ['StatePublisher', 'build_diagnostics', 'deposition_msg', 'number_of',
           'status_prefix', 'text_of']


# ------------------------------------------------------------------ adapters
def text_of(msg: Any) -> Any:
    """Value of a std_msgs/String (rclpy or bag-decoded); ``data`` as is (the core checks it)."""
    return getattr(msg, 'data', None)


def number_of(msg: Any) -> Any:
    """Value of a std_msgs/Float64/Float32 (rclpy or bag-decoded) as a Python float."""
    data = getattr(msg, 'data', None)
    if isinstance(data, bool) or not isinstance(data, (int, float)):
        try:
            return float(data)  # numpy scalars from bag decoders
        except (TypeError, ValueError):
            return data
    return float(data)


# ------------------------------------------------------------------ messages
def status_prefix(fully_qualified_name: str) -> str:
    """Status name prefix: the node's fully qualified name without its leading slash.

    ``/eng1/fouling_node`` -> ``eng1/fouling_node``; ``/fouling_node`` -> ``fouling_node``.
    """
    return fully_qualified_name.lstrip('/')


def _stamp_msg(stamp_ns: int) -> Time:
    return Time(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)


def _status(level: int, name: str, message: str, hardware_id: str,
            values: Iterable[tuple[str, Any]]) -> DiagnosticStatus:
    return DiagnosticStatus(level=bytes([level]), name=name, message=message,
                            hardware_id=hardware_id,
                            values=[KeyValue(key=k, value=format_value(v)) for k, v in values])


def build_diagnostics(prefix: str, engine_id: str, tracker: EngineTracker, stamp_ns: int,
                      efficiency: Any, inputs: Any,
                      dose_extra: Iterable[tuple[str, Any]] = (),
                      efficiency_extra: Iterable[tuple[str, Any]] = (),
                      operators_units: Mapping[str, float] | None = None) -> DiagnosticArray:
    """The node's DiagnosticArray (status names and keys of docs/design.md s.5).

    ``prefix`` is :func:`status_prefix` of the node; ``efficiency`` and ``inputs`` are
    :class:`hpcfoul_ros.core.streaming.health.Assessment`; ``dose_extra`` are further
    (key, value) pairs of the ``flight dose`` status (e.g. what a salvage recovered),
    ``efficiency_extra`` those of ``HPC efficiency`` (the fused estimate, docs/design.md s.8);
    ``operators_units`` (``egt_margin_loss_K`` [K], ``fuel_burn_increase_pct`` [%] of the
    current ``delta_eta``, docs/design.md s.11) follow ``delta_eta`` in ``HPC efficiency``.
    """
    res = tracker.result()
    st = tracker.model.state
    statuses = [_status(efficiency.level, f'{prefix}: HPC efficiency', efficiency.message,
                        engine_id, [
                            ('eta_hpc', res.eta_hpc), ('delta_eta', res.delta_eta),
                            *(operators_units or {}).items(),
                            ('d_overall', res.d_overall), ('cycles', st.cycles),
                            ('cycles_to_threshold', tracker.cycles_to_threshold()),
                            ('washes', len(st.washes)), *efficiency_extra])]
    for j in range(N_DEPOSITION_STAGES):
        statuses.append(_status(0, f'{prefix}: stage {j + 1} deposition',
                                f'f = {res.f[j]:.4f}', engine_id, [
                                    ('stator_mg_per_blade', res.stator_mg[j]),
                                    ('rotor_mg_per_blade', res.rotor_mg[j]),
                                    ('f', res.f[j]), ('d', res.d[j])]))
    values: list[tuple[str, Any]] = [
        ('phase', tracker.phase or ''), ('airport', tracker.airport),
        ('season', tracker.season or ''), ('flight_dose_mg', tracker.flight_dose_mg),
        ('last_flight_dose_mg', tracker.last_flight_dose_mg)]
    values += [(f'dose_{p}_mg', tracker.phase_dose_mg[p]) for p in PHASES]
    values += [('rejected_samples', tracker.rejected_samples), ('gaps', tracker.gaps),
               ('samples', tracker.samples)]
    values += list(dose_extra)
    statuses.append(_status(inputs.level, f'{prefix}: flight dose', inputs.message,
                            engine_id, values))
    msg = DiagnosticArray(status=statuses)
    msg.header.stamp = _stamp_msg(stamp_ns)
    return msg


def deposition_msg(tracker: EngineTracker) -> Float64MultiArray:
    """``~/stage_deposition``: the fouled stages x (stator, rotor) [mg per blade], labelled."""
    res = tracker.result()
    n = N_DEPOSITION_STAGES
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label='stage', size=n, stride=2 * n),
                      MultiArrayDimension(label='stator_rotor_mg_per_blade', size=2, stride=2)]
    msg.data = [float(x) for j in range(n) for x in (res.stator_mg[j], res.rotor_mg[j])]
    return msg


class StatePublisher:
    """The node's outputs: ``/diagnostics``, the latched numeric topics, the recorder."""

    def __init__(self, node: Node, engine_id: str, record_output: str = '',
                 operators_units: Callable[[float], Mapping[str, float]] | None = None) -> None:
        self.node = node
        self.engine_id = engine_id
        #: ``delta_eta -> {'egt_margin_loss_K': ..., 'fuel_burn_increase_pct': ...}``
        self.operators_units = operators_units
        self.prefix = status_prefix(node.get_fully_qualified_name())
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL,
                             history=HistoryPolicy.KEEP_LAST)
        self._diag = node.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._eta = node.create_publisher(Float64, '~/hpc_efficiency', latched)
        self._dep = node.create_publisher(Float64MultiArray, '~/stage_deposition', latched)
        self._dose = node.create_publisher(Float64, '~/flight_dose_mg', latched)
        self._egt = node.create_publisher(Float64, '~/egt_margin_loss_k', latched)
        self._fuel = node.create_publisher(Float64, '~/fuel_burn_increase_pct', latched)
        self._recorder = None
        if record_output:
            from ..bag import OutputRecorder

            self._recorder = OutputRecorder(record_output)

    def publish(self, tracker: EngineTracker, stamp_ns: int, efficiency: Any, inputs: Any,
                dose_extra: Iterable[tuple[str, Any]] = (),
                efficiency_extra: Iterable[tuple[str, Any]] = ()) -> None:
        """Publish (and record) the state of ``tracker`` stamped ``stamp_ns`` [ns]."""
        res = tracker.result()
        units = (self.operators_units(res.delta_eta) if self.operators_units is not None
                 else {'egt_margin_loss_K': math.nan, 'fuel_burn_increase_pct': math.nan})
        diag = build_diagnostics(self.prefix, self.engine_id, tracker, stamp_ns, efficiency,
                                 inputs, dose_extra, efficiency_extra, units)
        eta = Float64(data=float(res.eta_hpc))
        dep = deposition_msg(tracker)
        dose = Float64(data=float(tracker.flight_dose_mg))
        egt = Float64(data=float(units['egt_margin_loss_K']))
        fuel = Float64(data=float(units['fuel_burn_increase_pct']))
        self._diag.publish(diag)
        self._eta.publish(eta)
        self._dep.publish(dep)
        self._dose.publish(dose)
        self._egt.publish(egt)
        self._fuel.publish(fuel)
        rec = self._recorder
        if rec is not None:
            base = self.node.get_fully_qualified_name()
            rec.write('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', stamp_ns, diag)
            rec.write(f'{base}/hpc_efficiency', 'std_msgs/msg/Float64', stamp_ns, eta,
                      transient_local=True)
            rec.write(f'{base}/stage_deposition', 'std_msgs/msg/Float64MultiArray', stamp_ns,
                      dep, transient_local=True)
            rec.write(f'{base}/flight_dose_mg', 'std_msgs/msg/Float64', stamp_ns, dose,
                      transient_local=True)
            rec.write(f'{base}/egt_margin_loss_k', 'std_msgs/msg/Float64', stamp_ns, egt,
                      transient_local=True)
            rec.write(f'{base}/fuel_burn_increase_pct', 'std_msgs/msg/Float64', stamp_ns, fuel,
                      transient_local=True)

    def close(self) -> None:
        if self._recorder is not None:
            try:
                self._recorder.close()
            finally:
                self._recorder = None

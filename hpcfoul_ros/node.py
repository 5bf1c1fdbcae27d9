"""``fouling_node``: live HPC fouling state of one engine (DESIGN.md s.5).

A thin rclpy layer over :class:`hpcfoul_ros.core.streaming.tracker.EngineTracker`:
each input callback adapts the message (free functions in :mod:`.node_output`, so
bag-decoded messages work the same), stamps it with the node clock (``use_sim_time``
honoured) and submits it; touchdowns, washes and periodic checkpoints are written to the
crash-safe state file; ``/diagnostics`` and the latched numeric topics report the state.

:class:`EngineNode` is what the live node and the bag replay share (parameters, the one
:class:`~hpcfoul_ros.core.model_setup.ModelSetup`, state file, publishing, services);
:class:`FoulingNode` is the live node; with ``-p bag:=PATH`` :func:`main` runs
:class:`hpcfoul_ros.node_replay.BagReplayNode` instead, which drives the bag through the
one replay driver (:mod:`hpcfoul_ros.replay`).

QoS: inputs are subscribed best-effort, keep-last ``input_qos_depth`` (default
100), volatile. A best-effort subscription matches both reliable (the rclpy
default) and best-effort (sensor-data) publishers; a reliable one would not hear
sensor-data publishers. The depth absorbs bursts (accelerated sim time, several
topics per instant) on loopback. ``/diagnostics`` is reliable depth 10 (the
diagnostic_updater convention); ``~/hpc_efficiency``, ``~/stage_deposition`` and
``~/flight_dose_mg`` are reliable, transient-local depth 1 so late joiners get
the latest value.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

import rclpy
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float32, Float64, String
from std_srvs.srv import Trigger

from .core.errors import HpcFoulError
from .core.model_setup import ModelSetup
from .core.streaming.health import combine, efficiency_health, input_health
from .core.streaming.state_store import load_state, reset_state, save_state
from .core.streaming.tracker import EngineTracker
from .node_output import StatePublisher, build_diagnostics, number_of, text_of
from .node_params import PARAMETERS, ParameterError, default_state_file, validate_parameters

__all__ = ['EngineNode', 'FoulingNode', 'build_diagnostics', 'main', 'number_of', 'text_of']

NODE_NAME = 'fouling_node'
#: Logical input -> (topic-name parameter, message type).
INPUTS: dict[str, tuple[str, type]] = {
    'flight_phase': ('flight_phase_topic', String),
    'altitude': ('altitude_topic', Float64),
    'n1': ('n1_topic', Float32),
    'mach': ('mach_topic', Float32),
    'airport': ('airport_topic', String),
}
ADAPTERS = {'flight_phase': text_of, 'airport': text_of, 'altitude': number_of,
            'n1': number_of, 'mach': number_of}


class EngineNode(Node):
    """One engine's fouling state on a ROS graph: what live and replay share.

    Declares and validates the parameters, builds the :class:`ModelSetup` once, resumes
    the state file, owns the tracker, the :class:`StatePublisher`, the services and
    runtime parameter changes. Subclasses say how old the inputs are
    (:meth:`input_ages`).

    Raises
    ------
    HpcFoulError
        From the constructor on invalid parameters (:class:`ParameterError`),
        configuration or state file.
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        for name, (default, desc, ro) in PARAMETERS.items():
            # Ranges are enforced by the core validators (clear reasons), not descriptors.
            self.declare_parameter(name, default,
                                   ParameterDescriptor(description=desc, read_only=ro))
        p = {name: self.get_parameter(name).value for name in PARAMETERS}
        self.params = p
        self.engine_id: str = p['engine_id']
        validate_parameters(p, None)
        self.setup = ModelSetup.from_parameters(p)
        self.thresholds, config = validate_parameters(p, self.setup.environments.codes())
        self.state_path = Path(p['state_file']) if p['state_file'] else default_state_file(
            self.engine_id)
        if p['reset_state']:
            moved = reset_state(self.state_path)
            if moved is not None:
                self.get_logger().info(f'reset_state: previous state kept as {moved}')
            stored = None
        else:
            stored = load_state(self.state_path, self.engine_id)
        s = self.setup
        self.tracker = EngineTracker(s.engine, s.environments, s.profile, s.flow, config,
                                     state=stored.tracker if stored else None)
        self.replay_info = stored.replay if stored else None
        self.prognostics_info = stored.prognostics if stored else None  # kept if fusion is off
        self.fusion = None
        if p['measured_delta_eta_topic'] and not p['bag']:
            from .prognostics.node_fusion import NodeFusion
            self.fusion = NodeFusion(p, s.engine, self.prognostics_info, self.tracker)
        if stored:
            self.get_logger().info(
                f'resumed {self.state_path}: {self.tracker.model.state.cycles} cycles, '
                f'in-flight dose {self.tracker.flight_dose_mg:.3f} mg')
        self.checkpoint_period_s: float = p['checkpoint_period_s']
        self.diagnostics_period_s: float = p['diagnostics_period_s']
        self._save_error: str | None = None
        self.outputs = StatePublisher(self, self.engine_id, p['record_output'])
        self.create_service(Trigger, '~/record_wash', self._on_record_wash)
        self.create_service(Trigger, '~/save_state', self._on_save_state)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.topic_names = {logical: p[param] for logical, (param, _t) in INPUTS.items()}

    # ------------------------------------------------------------- outputs
    def checkpoint(self, stamp_ns: int | None = None) -> bool:
        """Write the state file now; on failure keep running and report ERROR."""
        try:
            prog = self.fusion.to_state() if self.fusion is not None else self.prognostics_info
            save_state(self.state_path, self.engine_id, self.tracker.to_dict(), self.replay_info,
                       prog)
        except HpcFoulError as err:
            self._save_error = str(err)
            self.get_logger().error(str(err), throttle_duration_sec=10.0)
            return False
        self._save_error = None
        return True

    def input_ages(self) -> tuple[float | None, float | None]:
        """(seconds since the last accepted sample, since the last rejection); None = never."""
        raise NotImplementedError

    def dose_extra(self) -> list[tuple[str, Any]]:
        """Further keys of the ``flight dose`` status (none here)."""
        return []

    def efficiency_extra(self) -> list[tuple[str, Any]]:
        """The fused estimate's keys of ``HPC efficiency`` (DESIGN.md s.8), if fusion is on."""
        if self.fusion is None:
            return []
        return self.fusion.values(self.tracker.return_flight_dose_mg())

    def assess(self) -> tuple[Any, Any]:
        """(efficiency, inputs) :class:`~hpcfoul_ros.core.streaming.health.Assessment`."""
        res = self.tracker.result()
        eff = efficiency_health(res.delta_eta, self.thresholds, self._save_error)
        if self.fusion is not None:
            fa = self.fusion.assessment()
            eff = combine([(eff.level, eff.message), (fa.level, fa.message)], eff.message)
        since_sample, since_reject = self.input_ages()
        inp = input_health(self.thresholds, since_sample, since_reject,
                           self.tracker.rejected_samples, self.tracker.last_rejection,
                           self.tracker.gaps)
        return eff, inp

    def publish_state(self, stamp_ns: int | None = None) -> None:
        """Publish /diagnostics and the latched numeric topics.

        A timer that fires while SIGINT is shutting the context down must not turn a
        clean stop into a traceback: publishing is skipped once the context is invalid.
        """
        if not self.context.ok():
            return
        try:
            if stamp_ns is None:
                stamp_ns = self.get_clock().now().nanoseconds
            eff, inp = self.assess()
            self.outputs.publish(self.tracker, stamp_ns, eff, inp, self.dose_extra(),
                                 self.efficiency_extra())
        except _rclpy.RCLError:
            if self.context.ok():
                raise

    # ------------------------------------------------------------ services
    def _on_record_wash(self, _request: Trigger.Request, response: Trigger.Response):
        stamp = self.get_clock().now().nanoseconds
        removed_kg = self.tracker.wash(stamp)
        if self.fusion is not None:
            self.fusion.on_wash(self.tracker.config.wash_recovery_fraction)
        saved = self.checkpoint(stamp)
        self.publish_state(stamp)
        response.success = saved
        response.message = (f'wash recorded at cycle {self.tracker.model.state.cycles}: '
                            f'removed {removed_kg * 1e6:.3f} mg (recovery fraction '
                            f'{self.tracker.config.wash_recovery_fraction:g})'
                            + ('' if saved else f'; state save failed: {self._save_error}'))
        return response

    def _on_save_state(self, _request: Trigger.Request, response: Trigger.Response):
        response.success = self.checkpoint()
        response.message = (f'saved {self.state_path}' if response.success
                            else f'state save failed: {self._save_error}')
        return response

    # ---------------------------------------------------------- parameters
    def _on_set_parameters(self, params: list) -> SetParametersResult:
        values = {name: self.get_parameter(name).value for name in PARAMETERS}
        for prm in params:
            if prm.name in PARAMETERS:
                values[prm.name] = prm.value
        try:
            thresholds, config = validate_parameters(values, self.setup.environments.codes())
        except ParameterError as err:
            return SetParametersResult(successful=False, reason=str(err))
        self.thresholds = thresholds
        if config != self.tracker.config:
            self.tracker.set_config(config)
        self.checkpoint_period_s = values['checkpoint_period_s']
        self.parameters_applied(values)
        return SetParametersResult(successful=True)

    def parameters_applied(self, values: dict[str, Any]) -> None:
        """Hook after a validated runtime parameter change (``values``: all of them)."""
        self.diagnostics_period_s = values['diagnostics_period_s']

    def close(self) -> None:
        self.outputs.close()


class FoulingNode(EngineNode):
    """One engine's live fouling state; see the module docstring and DESIGN.md s.5."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        p = self.params
        self._last_checkpoint_ns = self.tracker.last_stamp_ns
        self._last_sample_mono: float | None = None
        self._last_reject_mono: float | None = None
        qos = QoSProfile(depth=p['input_qos_depth'], reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)
        for logical, (_param, mtype) in INPUTS.items():
            name = self.topic_names[logical]
            if name:
                self.create_subscription(mtype, name, self._make_callback(logical), qos)
        if self.fusion is not None:
            self.create_subscription(Float64, p['measured_delta_eta_topic'],
                                     self._on_measured_delta_eta, qos)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._diag_timer = self.create_timer(self.diagnostics_period_s, self.publish_state,
                                             clock=self._steady)
        self.publish_state()

    # -------------------------------------------------------------- inputs
    def _make_callback(self, logical: str):
        adapt = ADAPTERS[logical]

        def callback(msg: Any) -> None:
            self.on_sample(logical, self.get_clock().now().nanoseconds, adapt(msg))

        return callback

    def on_sample(self, logical: str, stamp_ns: int, value: Any) -> None:
        """Submit one adapted sample; checkpoint and publish as the tracker reports."""
        tracker = self.tracker
        rejected = tracker.rejected_samples
        if stamp_ns == 0 and self._use_sim_time():
            tracker.reject(f'{logical}: no /clock received yet (use_sim_time is true)')
            result = None
        else:
            result = tracker.submit(logical, stamp_ns, value)
        if tracker.rejected_samples != rejected:
            self._last_reject_mono = time.monotonic()
            self.get_logger().warning(
                f'rejected input sample ({tracker.rejected_samples} so far): '
                f'{tracker.last_rejection}', throttle_duration_sec=5.0)
            return
        self._last_sample_mono = time.monotonic()
        if result is not None:
            self.get_logger().info(
                f'touchdown: cycle {result.cycle}, flight dose {result.dose_mg:.3f} mg, '
                f'eta_hpc {result.eta_hpc:.6f}')
            if self.fusion is not None:
                self.fusion.on_touchdown(result.dose_mg)
            self.checkpoint(stamp_ns)  # saved before it is reported
            self.publish_state(stamp_ns)
        elif (self.checkpoint_period_s > 0.0 and tracker.flight_dose_mg > 0.0
              and (self._last_checkpoint_ns is None
                   or stamp_ns - self._last_checkpoint_ns >= self.checkpoint_period_s * 1e9)):
            self.checkpoint(stamp_ns)

    def _on_measured_delta_eta(self, msg: Any) -> None:
        """Fuse a measured delta_eta for the latest flight; checkpoint it at once."""
        reason = self.fusion.on_measurement(number_of(msg))
        if reason is not None:
            self.get_logger().warning(f'rejected measured_delta_eta '
                                      f'({self.fusion.rejected} so far): {reason}',
                                      throttle_duration_sec=5.0)
            return
        self.checkpoint()  # a kill -9 from here on loses nothing of it
        self.publish_state()

    def _use_sim_time(self) -> bool:
        return bool(self.get_parameter('use_sim_time').value)

    def checkpoint(self, stamp_ns: int | None = None) -> bool:
        # The attempt time paces the periodic checkpoints and, after a failure, the
        # retries (one per checkpoint_period_s, so a failing disk cannot stall the inputs).
        self._last_checkpoint_ns = stamp_ns if stamp_ns is not None else \
            self.tracker.last_stamp_ns
        return super().checkpoint(stamp_ns)

    def input_ages(self) -> tuple[float | None, float | None]:
        now = time.monotonic()
        since_sample = None if self._last_sample_mono is None else now - self._last_sample_mono
        since_reject = None if self._last_reject_mono is None else now - self._last_reject_mono
        return since_sample, since_reject

    def parameters_applied(self, values: dict[str, Any]) -> None:
        period = values['diagnostics_period_s']
        if period != self.diagnostics_period_s:
            self._diag_timer.cancel()
            self.destroy_timer(self._diag_timer)
            self._diag_timer = self.create_timer(period, self.publish_state, clock=self._steady)
        super().parameters_applied(values)


def _params_files(args: list[str] | None) -> list[str]:
    argv = sys.argv if args is None else list(args)
    return [argv[i + 1] for i, a in enumerate(argv[:-1]) if a == '--params-file']


def _rcl_reason(err: Exception) -> str:
    """First sentence of an rcl error without its C source locations."""
    text = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
    return text.split(', at /')[0].rstrip('.')


def _bag_requested() -> bool:
    """Whether this node's ``bag`` parameter (``-p`` or params file) is non-empty."""
    probe = Node(NODE_NAME, start_parameter_services=False)
    try:
        return bool(probe.declare_parameter('bag', '').value)
    finally:
        probe.destroy_node()


def main(args: list[str] | None = None) -> int:
    """Console script ``fouling_node``; returns the process exit status."""
    files = _params_files(args)
    source = f' (parameters from {", ".join(files)})' if files else ''
    try:
        rclpy.init(args=args)
    except Exception as err:  # noqa: BLE001 - rcl's RCLError: unparsable --ros-args/params
        print(f'{NODE_NAME}: error: cannot start: {_rcl_reason(err)}', file=sys.stderr)
        return 2
    node = None
    replaying = False
    status = 0
    try:
        replaying = _bag_requested()
        if replaying:
            from .node_replay import BagReplayNode

            node = BagReplayNode()
            node.run()
            end = time.monotonic() + 0.5  # let late joiners take the latched final state
            while time.monotonic() < end:
                rclpy.spin_once(node, timeout_sec=0.05)
        else:
            node = FoulingNode()
            rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        if node is not None and not replaying:
            node.checkpoint()  # clean shutdown: keep the in-flight dose
    except (ParameterError, ParameterException) as err:
        print(f'{NODE_NAME}: error: {err}{source}', file=sys.stderr)
        status = 2
    except HpcFoulError as err:
        print(f'{NODE_NAME}: error: {err}', file=sys.stderr)
        status = 2
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    return status


if __name__ == '__main__':
    sys.exit(main())

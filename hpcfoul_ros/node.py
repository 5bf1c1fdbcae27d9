"""``fouling_node``: live HPC fouling state of one engine (DESIGN.md s.5).

A thin rclpy layer over :class:`hpcfoul_ros.core.streaming.tracker.EngineTracker`:
each input callback adapts the message (free functions below, so bag-decoded
messages work the same), stamps it with the node clock (``use_sim_time``
honoured) and submits it; touchdowns, washes and periodic checkpoints are
written to the crash-safe state file; ``/diagnostics`` and the latched numeric
topics report the state.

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

import os
import sys
import time
from pathlib import Path
from typing import Any

import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float32, Float64, Float64MultiArray, MultiArrayDimension, String
from std_srvs.srv import Trigger

from .core.chain.engine_flow import load_mass_flow
from .core.chain.environment import load_environments
from .core.chain.flight_profile import PHASES, load_flight_profile
from .core.chain.parameters import load_engine
from .core.errors import HpcFoulError
from .core.streaming.health import (
    HealthThresholds,
    efficiency_health,
    format_value,
    input_health,
    validate_thresholds,
)
from .core.streaming.state_store import load_state, reset_state, save_state
from .core.streaming.tracker import (
    TRACKER_FIELDS,
    EngineTracker,
    TrackerConfig,
    validate_node_settings,
    validate_tracker_config,
)

__all__ = ['FoulingNode', 'build_diagnostics', 'main', 'number_of', 'text_of']

NODE_NAME = 'fouling_node'
#: Logical input -> (topic-name parameter, message type).
INPUTS: dict[str, tuple[str, type]] = {
    'flight_phase': ('flight_phase_topic', String),
    'altitude': ('altitude_topic', Float64),
    'n1': ('n1_topic', Float32),
    'mach': ('mach_topic', Float32),
    'airport': ('airport_topic', String),
}
THRESHOLD_FIELDS = ('efficiency_warn_delta_eta', 'efficiency_error_delta_eta', 'stale_warn_s',
                    'stale_error_s', 'rejected_hold_s')

# name -> (default, description, read-only after start)
PARAMETERS: dict[str, tuple[Any, str, bool]] = {
    'engine_id': ('engine_1', 'Engine identifier: diagnostics hardware_id and state file '
                  'owner.', True),
    'airport': ('RAK', 'Airport code used while no airport topic value is held (one of the '
                'environments file).', False),
    'season': ('auto', "'auto' (meteorological season of the sample's UTC date) or DJF, MAM, "
               'JJA, SON.', False),
    'state_file': ('', "State file path; '' = $ROS_HOME/hpcfoul/<engine_id>.state.json "
                   '(ROS_HOME defaults to ~/.ros).', True),
    'reset_state': (False, 'Start clean; an existing state file is moved to '
                    '<file>.reset-<stamp>.', True),
    'checkpoint_period_s': (60.0, 'In-flight checkpoint period of node-clock time [s]; 0 = '
                            'only at touchdown and wash. Range [0, 86400].', False),
    'diagnostics_period_s': (1.0, '/diagnostics publishing period [s] (wall clock). Range '
                             '(0, 3600].', False),
    'max_sample_gap_s': (10.0, 'Intervals between samples longer than this are not '
                         'integrated and are counted [s]. Range (0, 86400].', False),
    'min_airborne_s': (60.0, 'Minimum airborne stint before a ground phase is a touchdown '
                       '(bounce-safe) [s]. Range [0, 86400].', False),
    'wash_threshold_delta_eta': (0.0025, 'Efficiency loss at which a wash is due, for '
                                 'cycles_to_threshold [-]. Range (0, 1].', False),
    'wash_recovery_fraction': (1.0, 'Fraction of deposit removed by ~/record_wash [-]. Range '
                               '[0, 1].', False),
    'efficiency_warn_delta_eta': (0.0025, 'Efficiency loss raising WARN [-]. Range (0, 1].',
                                  False),
    'efficiency_error_delta_eta': (0.003, 'Efficiency loss raising ERROR [-]. Range '
                                   '[efficiency_warn_delta_eta, 1].', False),
    'stale_warn_s': (10.0, 'Wall time without an accepted input raising WARN [s]; 0 = off. '
                     'Range [0, 86400].', False),
    'stale_error_s': (0.0, 'Wall time without an accepted input raising ERROR [s]; 0 = off. '
                      'Range {0} or [stale_warn_s, 86400].', False),
    'rejected_hold_s': (60.0, 'A rejected input keeps the flight dose status at WARN this '
                        'long [s]. Range [0, 86400].', False),
    'engine_config': ('', "Engine parameter YAML; '' = shipped CFM56-7B-like.", True),
    'environments_config': ('', "Environments YAML; '' = shipped proxies.", True),
    'flight_profile_config': ('', "Flight profile YAML (default Mach per phase); '' = "
                              'shipped.', True),
    'engine_deck': ('', "Engine deck CSV altitude_m,mach,n1_pct,total_flow_kg_s; '' = "
                    'surrogate.', True),
    'flight_phase_topic': ('flight_phase', 'Input std_msgs/String flight phase topic.', True),
    'altitude_topic': ('altitude', 'Input std_msgs/Float64 altitude above the airport [m].',
                       True),
    'n1_topic': ('n1', 'Input std_msgs/Float32 N1 [% of reference].', True),
    'mach_topic': ('mach', "Input std_msgs/Float32 Mach (optional); '' = not subscribed.", True),
    'airport_topic': ('airport', "Input std_msgs/String airport code (optional); '' = not "
                      'subscribed.', True),
    'input_qos_depth': (100, 'Keep-last depth of the best-effort input subscriptions. Range '
                        '[1, 10000].', True),
    'bag': ('', "Replay this rosbag2 directory or .mcap file and exit; '' = live topics.", True),
    'replay_rate': (0.0, 'Replay speed factor over bag time; 0 = as fast as possible. Range '
                    '[0, 1e6].', True),
    'record_output': ('', "Record every published diagnostics/numeric message to this bag; '' "
                      '= off.', True),
}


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


ADAPTERS = {'flight_phase': text_of, 'airport': text_of, 'altitude': number_of,
            'n1': number_of, 'mach': number_of}


def _stamp_msg(stamp_ns: int) -> Time:
    return Time(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)


def _status(level: int, name: str, message: str, hardware_id: str,
            values: list[tuple[str, Any]]) -> DiagnosticStatus:
    return DiagnosticStatus(level=bytes([level]), name=name, message=message,
                            hardware_id=hardware_id,
                            values=[KeyValue(key=k, value=format_value(v)) for k, v in values])


def build_diagnostics(node_name: str, engine_id: str, tracker: EngineTracker, stamp_ns: int,
                      efficiency: Any, inputs: Any) -> DiagnosticArray:
    """The node's DiagnosticArray (status names and keys of DESIGN.md s.5).

    ``efficiency`` and ``inputs`` are :class:`hpcfoul_ros.core.streaming.health.Assessment`.
    """
    res = tracker.result()
    st = tracker.model.state
    statuses = [_status(efficiency.level, f'{node_name}: HPC efficiency', efficiency.message,
                        engine_id, [
                            ('eta_hpc', res.eta_hpc), ('delta_eta', res.delta_eta),
                            ('d_overall', res.d_overall), ('cycles', st.cycles),
                            ('cycles_to_threshold', tracker.cycles_to_threshold()),
                            ('washes', len(st.washes))])]
    for j in range(4):
        statuses.append(_status(0, f'{node_name}: stage {j + 1} deposition',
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
    statuses.append(_status(inputs.level, f'{node_name}: flight dose', inputs.message,
                            engine_id, values))
    msg = DiagnosticArray(status=statuses)
    msg.header.stamp = _stamp_msg(stamp_ns)
    return msg


def deposition_msg(tracker: EngineTracker) -> Float64MultiArray:
    """``~/stage_deposition``: 4 stages x (stator, rotor) [mg per blade], labelled layout."""
    res = tracker.result()
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label='stage', size=4, stride=8),
                      MultiArrayDimension(label='stator_rotor_mg_per_blade', size=2, stride=2)]
    msg.data = [float(x) for j in range(4) for x in (res.stator_mg[j], res.rotor_mg[j])]
    return msg


def default_state_file(engine_id: str) -> Path:
    home = os.environ.get('ROS_HOME') or os.path.join(os.path.expanduser('~'), '.ros')
    return Path(home) / 'hpcfoul' / f'{engine_id}.state.json'


class FoulingNode(Node):
    """One engine's live fouling state; see the module docstring and DESIGN.md s.5.

    Raises
    ------
    HpcFoulError
        From the constructor on invalid parameters, configuration or state file.
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        for name, (default, desc, ro) in PARAMETERS.items():
            # Ranges are enforced by the core validators (clear reasons), not descriptors.
            self.declare_parameter(name, default,
                                   ParameterDescriptor(description=desc, read_only=ro))
        p = {name: self.get_parameter(name).value for name in PARAMETERS}
        self.engine_id: str = p['engine_id']
        try:
            validate_node_settings(p)
            self.thresholds = validate_thresholds(
                HealthThresholds(**{k: p[k] for k in THRESHOLD_FIELDS}))
        except HpcFoulError as err:
            raise ParameterError(str(err)) from err
        self.engine = load_engine(p['engine_config'] or None)
        self.environments = load_environments(p['environments_config'] or None)
        self.profile = load_flight_profile(p['flight_profile_config'] or None)
        self.flow = load_mass_flow(p['engine_deck'] or None, self.engine.mass_flow)
        try:
            config = validate_tracker_config(
                TrackerConfig(**{k: p[k] for k in TRACKER_FIELDS}), self.environments.codes())
        except HpcFoulError as err:
            raise ParameterError(str(err)) from err
        self.state_path = Path(p['state_file']) if p['state_file'] else default_state_file(
            self.engine_id)
        if p['reset_state']:
            moved = reset_state(self.state_path)
            if moved is not None:
                self.get_logger().info(f'reset_state: previous state kept as {moved}')
            stored = None
        else:
            stored = load_state(self.state_path, self.engine_id)
        self.tracker = EngineTracker(self.engine, self.environments, self.profile, self.flow,
                                     config, state=stored.tracker if stored else None)
        self.replay_info = stored.replay if stored else None
        if stored:
            self.get_logger().info(
                f'resumed {self.state_path}: {self.tracker.model.state.cycles} cycles, '
                f'in-flight dose {self.tracker.flight_dose_mg:.3f} mg')
        self.checkpoint_period_s: float = p['checkpoint_period_s']
        self.diagnostics_period_s: float = p['diagnostics_period_s']
        self.bag: str = p['bag']
        self.replay_rate: float = p['replay_rate']
        self._last_checkpoint_ns = self.tracker.last_stamp_ns
        self._save_error: str | None = None
        self._last_sample_mono: float | None = None
        self._last_reject_mono: float | None = None
        self._recorder = None
        if p['record_output']:
            from hpcfoul_ros.bag import OutputRecorder

            self._recorder = OutputRecorder(p['record_output'])

        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL,
                             history=HistoryPolicy.KEEP_LAST)
        self._pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self._pub_eta = self.create_publisher(Float64, '~/hpc_efficiency', latched)
        self._pub_dep = self.create_publisher(Float64MultiArray, '~/stage_deposition', latched)
        self._pub_dose = self.create_publisher(Float64, '~/flight_dose_mg', latched)
        self.create_service(Trigger, '~/record_wash', self._on_record_wash)
        self.create_service(Trigger, '~/save_state', self._on_save_state)
        self.add_on_set_parameters_callback(self._on_set_parameters)

        self.topic_names = {logical: p[param] for logical, (param, _t) in INPUTS.items()}
        self._diag_timer = None
        if not self.bag:
            qos = QoSProfile(depth=p['input_qos_depth'],
                             reliability=ReliabilityPolicy.BEST_EFFORT,
                             durability=DurabilityPolicy.VOLATILE,
                             history=HistoryPolicy.KEEP_LAST)
            for logical, (_param, mtype) in INPUTS.items():
                name = self.topic_names[logical]
                if not name:
                    continue
                self.create_subscription(mtype, name, self._make_callback(logical), qos)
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
        if stamp_ns == 0 and not self.bag and self._use_sim_time():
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
            if not self.bag:
                self.get_logger().info(
                    f'touchdown: cycle {result.cycle}, flight dose {result.dose_mg:.3f} mg, '
                    f'eta_hpc {result.eta_hpc:.6f}')
                self.checkpoint(stamp_ns)  # saved before it is reported
            self.publish_state(stamp_ns)
        elif (not self.bag and self.checkpoint_period_s > 0.0 and tracker.flight_dose_mg > 0.0
              and (self._last_checkpoint_ns is None
                   or stamp_ns - self._last_checkpoint_ns >= self.checkpoint_period_s * 1e9)):
            self.checkpoint(stamp_ns)

    def _use_sim_time(self) -> bool:
        return bool(self.get_parameter('use_sim_time').value)

    # ------------------------------------------------------------- outputs
    def checkpoint(self, stamp_ns: int | None = None) -> bool:
        """Write the state file now; on failure keep running and report ERROR."""
        # The attempt time paces the periodic checkpoints and, after a failure, the
        # retries (one per checkpoint_period_s, so a failing disk cannot stall the inputs).
        self._last_checkpoint_ns = stamp_ns if stamp_ns is not None else \
            self.tracker.last_stamp_ns
        try:
            save_state(self.state_path, self.engine_id, self.tracker.to_dict(), self.replay_info)
        except HpcFoulError as err:
            self._save_error = str(err)
            self.get_logger().error(str(err), throttle_duration_sec=10.0)
            return False
        self._save_error = None
        return True

    def assess(self) -> tuple[Any, Any]:
        now = time.monotonic()
        res = self.tracker.result()
        eff = efficiency_health(res.delta_eta, self.thresholds, self._save_error)
        if self.bag:
            since_sample = 0.0 if self.tracker.samples else None
            since_reject = None
        else:
            since_sample = None if self._last_sample_mono is None else now - \
                self._last_sample_mono
            since_reject = None if self._last_reject_mono is None else now - \
                self._last_reject_mono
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
            self._publish_state(stamp_ns)
        except _rclpy.RCLError:
            if self.context.ok():
                raise

    def _publish_state(self, stamp_ns: int | None) -> None:
        if stamp_ns is None:
            stamp_ns = self.get_clock().now().nanoseconds
        eff, inp = self.assess()
        diag = build_diagnostics(self.get_name(), self.engine_id, self.tracker, stamp_ns, eff,
                                 inp)
        eta = Float64(data=float(self.tracker.result().eta_hpc))
        dep = deposition_msg(self.tracker)
        dose = Float64(data=float(self.tracker.flight_dose_mg))
        self._pub_diag.publish(diag)
        self._pub_eta.publish(eta)
        self._pub_dep.publish(dep)
        self._pub_dose.publish(dose)
        rec = self._recorder
        if rec is not None:
            ns = self.get_namespace().rstrip('/')
            base = f'{ns}/{self.get_name()}'
            rec.write('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', stamp_ns, diag)
            rec.write(f'{base}/hpc_efficiency', 'std_msgs/msg/Float64', stamp_ns, eta,
                      transient_local=True)
            rec.write(f'{base}/stage_deposition', 'std_msgs/msg/Float64MultiArray', stamp_ns,
                      dep, transient_local=True)
            rec.write(f'{base}/flight_dose_mg', 'std_msgs/msg/Float64', stamp_ns, dose,
                      transient_local=True)

    # ------------------------------------------------------------ services
    def _on_record_wash(self, _request: Trigger.Request, response: Trigger.Response):
        stamp = self.get_clock().now().nanoseconds
        removed_kg = self.tracker.wash(stamp)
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
            validate_node_settings(values)
            thresholds = validate_thresholds(
                HealthThresholds(**{k: values[k] for k in THRESHOLD_FIELDS}))
            config = validate_tracker_config(
                TrackerConfig(**{k: values[k] for k in TRACKER_FIELDS}),
                self.environments.codes())
        except (HpcFoulError, TypeError) as err:
            return SetParametersResult(successful=False, reason=str(err))
        self.thresholds = thresholds
        if config != self.tracker.config:
            self.tracker.set_config(config)
        self.checkpoint_period_s = values['checkpoint_period_s']
        period = values['diagnostics_period_s']
        if period != self.diagnostics_period_s and self._diag_timer is not None:
            self._diag_timer.cancel()
            self.destroy_timer(self._diag_timer)
            self._diag_timer = self.create_timer(period, self.publish_state, clock=self._steady)
        self.diagnostics_period_s = period
        return SetParametersResult(successful=True)

    # -------------------------------------------------------------- replay
    def topic_map(self) -> dict[str, str]:
        """Bag topic name -> logical input, from the topic-name parameters."""
        out: dict[str, str] = {}
        for logical, name in self.topic_names.items():
            if not name:
                continue
            out[self.resolve_topic_name(name)] = logical
            out.setdefault('/' + name.lstrip('/'), logical)
        return out

    def run_replay(self) -> None:
        """Replay ``bag`` through the tracker, publishing as it goes; final state saved.

        Crash-safe and idempotent (docs/reliability.md): the state file is checkpointed
        at every touchdown together with the replay position (bag identity digest and
        samples consumed, :class:`hpcfoul_ros.bag.ReplayCursor`), in one atomic write.
        A restart with the same state file and bag skips what was applied already, so a
        replay killed at any point and run again ends in the state of one uninterrupted
        replay, and replaying an absorbed bag (fully or in part) adds only what is new.

        Raises
        ------
        HpcFoulError
            Unreadable bag (checked in full before the first sample, so the state file
            is then left untouched) or the final save failed.
        """
        from hpcfoul_ros.bag import ReplayCursor, bag_identity, check_bag, iter_bag_samples

        topics = self.topic_map()
        check_bag(self.bag, topics)  # whole bag first: no state change if corrupt
        cursor = ReplayCursor(bag_identity(self.bag), self.replay_info,
                              self.tracker.last_stamp_ns)
        period_ns = int(self.diagnostics_period_s * 1e9)
        next_diag: int | None = None
        wall0 = bag0 = None
        last_ns = None
        tracker = self.tracker
        cycles0 = tracker.model.state.cycles
        samples = iter_bag_samples(self.bag, topics, check=False)
        for logical, stamp_ns, value in cursor.samples(samples):
            if self.replay_rate > 0.0:
                if wall0 is None:
                    wall0, bag0 = time.monotonic(), stamp_ns
                delay = wall0 + (stamp_ns - bag0) * 1e-9 / self.replay_rate - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            cycles = tracker.model.state.cycles
            self.on_sample(logical, stamp_ns, value)
            last_ns = stamp_ns
            touched = tracker.model.state.cycles != cycles
            if touched:
                # state + position in one atomic write; a failure is retried next touchdown
                self.replay_info = cursor.record(False, tracker.last_stamp_ns)
                self.checkpoint(stamp_ns)
            # Periodic diagnostics between touchdowns: every diagnostics_period_s of bag
            # time when paced (replay_rate > 0); as fast as possible, every
            # diagnostics_period_s of wall time (a per-bag-second publish would cost 90 %
            # of the replay, bench/bench_replay.py).
            clock = stamp_ns if self.replay_rate > 0.0 else time.monotonic_ns()
            if next_diag is None:
                next_diag = clock + period_ns
            elif clock >= next_diag and not touched:
                self.publish_state(stamp_ns)
                next_diag = clock + period_ns
        self.replay_info = cursor.record(True, tracker.last_stamp_ns)
        self.publish_state(last_ns if last_ns is not None else tracker.last_stamp_ns)
        if not self.checkpoint(last_ns):
            raise HpcFoulError(f'state file {self.state_path}: final save failed: '
                               f'{self._save_error}')
        self.get_logger().info(
            f'replayed {self.bag}: {tracker.model.state.cycles - cycles0} new cycles, '
            f'{cursor.skipped} samples skipped as already applied, '
            f'{tracker.rejected_samples} rejected samples')

    def close(self) -> None:
        if self._recorder is not None:
            try:
                self._recorder.close()
            finally:
                self._recorder = None


class ParameterError(HpcFoulError):
    """A node parameter out of its valid range (the message names it)."""


def _params_files(args: list[str] | None) -> list[str]:
    argv = sys.argv if args is None else list(args)
    return [argv[i + 1] for i, a in enumerate(argv[:-1]) if a == '--params-file']


def _rcl_reason(err: Exception) -> str:
    """First sentence of an rcl error without its C source locations."""
    text = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
    return text.split(', at /')[0].rstrip('.')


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
    status = 0
    try:
        node = FoulingNode()
        if node.bag:
            node.run_replay()
            end = time.monotonic() + 0.5  # let late joiners take the latched final state
            while time.monotonic() < end:
                rclpy.spin_once(node, timeout_sec=0.05)
        else:
            rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        if node is not None and not node.bag:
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

"""ROS 2 node ``stewart_feedforward``: inverse dynamic model feedforward of the Gough-Stewart platform.

Thin shell around the pure core: it turns setpoint messages into :class:`~stewart_dynamics.setpoint_checks.
Setpoint` objects (:mod:`.conversions`), joins the three setpoint topics by stamp (:mod:`.sync`), checks the
input and the output (:mod:`.setpoint_checks`), calls :meth:`PlatformModel.inverse_dynamics` and publishes
the leg lengths, rates and forces. Topics, parameters, QoS and the bad-input policy: docs/node.md.

Run::

    feedforward_node --ros-args --params-file config/stewart_platform.yaml

Frames: every setpoint is in the base frame R_b (frame id ``base_frame``; an empty frame_id counts as
``base_frame``). Units SI. Threading: one SingleThreadedExecutor runs every callback (setpoints, parameter
services, timers) one at a time, so a parameter change always takes effect between two setpoints.
"""

from __future__ import annotations

import array
import math
import sys
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import AccelStamped, PoseStamped, TwistStamped
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import MultiDOFJointTrajectory

from stewart_dynamics.ros import messages as conversions
from stewart_dynamics.core.model import PlatformModel
from stewart_dynamics.core.parameters import (
    NODE_NAME,
    PARAMETER_SPECS,
    ParameterError,
    PlatformParameters,
    format_range,
)
from stewart_dynamics.feedforward.checks import (
    CHECK_PARAMETER_SPECS,
    REJECT_MODEL_ERROR,
    REJECT_REASONS,
    OutputLimits,
    Setpoint,
    SetpointRejected,
    StampOrder,
    check_input,
    check_output,
)
from stewart_dynamics.feedforward.sync import DROP_REASONS, Drop, StampSynchronizer

__all__ = [
    'FeedforwardNode',
    'NodeParameter',
    'ALL_PARAMETERS',
    'ActiveConfig',
    'build_config',
    'FeedforwardStatistics',
    'parameter_table_markdown',
    'main',
]

# --- topics and constants ---------------------------------------------------------------------------
POSE_TOPIC = 'platform/pose_setpoint'
TWIST_TOPIC = 'platform/twist_setpoint'
ACCEL_TOPIC = 'platform/accel_setpoint'
TRAJECTORY_TOPIC = 'platform/trajectory_setpoint'
JOINT_STATE_TOPIC = 'legs/feedforward'
EFFORT_COMMAND_TOPIC = 'legs/effort_command'
DIAGNOSTICS_TOPIC = '/diagnostics'

#: Names of the parts of a setpoint joined by stamp, in topic order.
SETPOINT_PARTS = ('pose', 'twist', 'accel')
#: Period of the /diagnostics message [s] (diagnostic_updater's default).
DIAGNOSTICS_PERIOD_S = 1.0
#: Rounds of the setpoint-queue drain per executor callback (each round takes at most one message per topic).
MAX_DRAIN_PER_CALLBACK = 50
#: At most one warning per rejection/drop reason per this period [s]; the others are counted.
WARN_THROTTLE_S = 1.0
#: Depth of the /diagnostics publisher (KEEP_LAST).
DIAGNOSTICS_QOS_DEPTH = 10
#: Parameters whose overrides are handled by rclpy itself (not refused as unknown).
_RCLPY_PARAMETER_PREFIXES = ('use_sim_time', 'qos_overrides.', 'start_type_description_service')


# --- parameters -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class NodeParameter:
    """One declared parameter: name, kind, default, description (units, frame), range.

    ``kind``: ``double``, ``double_array``, ``string``, ``string_array``, ``integer``, ``bool``.
    ``min_value``/``max_value`` bound every element (inclusive unless ``exclusive_min``); ``length`` is the
    required array length. ``read_only``: fixed at start-up (e.g. a QoS depth). ``source``: ``core`` (the
    model's PARAMETER_SPECS), ``checks`` (setpoint_checks) or ``node``.
    """

    name: str
    kind: str
    default: Any
    description: str
    length: Optional[int] = None
    min_value: Optional[float] = None
    max_value: Optional[float] = None
    exclusive_min: bool = False
    read_only: bool = False
    source: str = 'node'

    @property
    def range_text(self) -> str:
        """The admissible range as text, e.g. ``(0, inf)`` or ``[1, 100000]``; empty if unbounded."""
        return format_range(self.min_value, self.max_value, self.exclusive_min)

    def descriptor(self) -> ParameterDescriptor:
        """The ParameterDescriptor: description with units, range (FloatingPointRange / IntegerRange for
        scalars, text in ``additional_constraints`` for arrays), read_only.

        Doubles are declared with ``dynamic_typing=True`` so that a YAML ``0`` (an integer) where a double
        is expected is accepted: the whole batch is then validated (and coerced) by the core's validator.
        """
        d = ParameterDescriptor(
            name=self.name,
            description=self.description,
            read_only=self.read_only,
            dynamic_typing=True,
        )
        constraints = []
        if self.length is not None:
            constraints.append(f'exactly {self.length} elements')
        if self.range_text:
            constraints.append(('each element in ' if self.length else 'in ') + self.range_text)
        if self.kind in ('double', 'double_array'):
            constraints.append('integers are accepted and converted to doubles')
        d.additional_constraints = '; '.join(constraints)
        if self.kind == 'double' and (self.min_value is not None or self.max_value is not None):
            d.floating_point_range = [
                FloatingPointRange(
                    from_value=-math.inf if self.min_value is None else float(self.min_value),
                    to_value=math.inf if self.max_value is None else float(self.max_value),
                    step=0.0,
                )
            ]
        if self.kind == 'integer' and (self.min_value is not None or self.max_value is not None):
            d.integer_range = [
                IntegerRange(
                    from_value=-(2**63) if self.min_value is None else int(self.min_value),
                    to_value=2**63 - 1 if self.max_value is None else int(self.max_value),
                    step=1,
                )
            ]
        return d


def _from_spec(spec: Any, source: str) -> NodeParameter:
    return NodeParameter(
        spec.name,
        spec.kind,
        spec.default,
        spec.description,
        spec.length,
        spec.min_value,
        spec.max_value,
        spec.exclusive_min,
        False,
        source,
    )


#: Defaults of the node-only parameters.
DEFAULT_SYNC_QUEUE_SIZE = 100
DEFAULT_SYNC_TIMEOUT_S = 0.5
DEFAULT_SETPOINT_QOS_DEPTH = 1000

NODE_PARAMETERS: Tuple[NodeParameter, ...] = (
    NodeParameter(
        'sync.queue_size',
        'integer',
        DEFAULT_SYNC_QUEUE_SIZE,
        'Maximum number of partial setpoints (stamps with some but not all of pose/twist/accel) '
        "buffered; beyond it the oldest stamp is dropped (counted as 'overflow') [-].",
        min_value=1,
        max_value=100000,
    ),
    NodeParameter(
        'sync.timeout',
        'double',
        DEFAULT_SYNC_TIMEOUT_S,
        'A partial setpoint whose first part arrived more than this long ago (receive time, '
        "steady clock) is dropped (counted as 'timeout') [s].",
        min_value=0.0,
        max_value=3600.0,
        exclusive_min=True,
    ),
    NodeParameter(
        'qos.setpoint_depth',
        'integer',
        DEFAULT_SETPOINT_QOS_DEPTH,
        'KEEP_LAST depth of the setpoint subscriptions and of the output publishers (RELIABLE, '
        'VOLATILE) [messages]; read-only (fixed when the topics are created).',
        min_value=1,
        max_value=100000,
        read_only=True,
    ),
    NodeParameter(
        'outputs.joint_state', 'bool', True, 'Publish legs/feedforward (sensor_msgs/JointState).'
    ),
    NodeParameter(
        'outputs.effort_command',
        'bool',
        True,
        'Publish legs/effort_command (std_msgs/Float64MultiArray, the six forces Gamma_i [N]).',
    ),
)

#: Every parameter the node declares: the core's model parameters, the output checks', the node's own.
ALL_PARAMETERS: Tuple[NodeParameter, ...] = (
    tuple(_from_spec(s, 'core') for s in PARAMETER_SPECS)
    + tuple(_from_spec(s, 'checks') for s in CHECK_PARAMETER_SPECS)
    + NODE_PARAMETERS
)
_PARAMETERS_BY_NAME = {p.name: p for p in ALL_PARAMETERS}
_CORE_NAMES = tuple(s.name for s in PARAMETER_SPECS)


def _plain(value: Any) -> Any:
    """rclpy parameter value -> plain Python (array.array / ndarray -> list)."""
    if isinstance(value, (array.array, np.ndarray, tuple)):
        return list(value)
    return value


def _integer(name: str, value: Any, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ParameterError(name, f'must be an integer, got {value!r}')
    if not lo <= int(value) <= hi:
        raise ParameterError(name, f'must be in [{lo}, {hi}], got {value}')
    return int(value)


def _positive_seconds(name: str, value: Any, hi: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParameterError(name, f'must be a number [s], got {value!r}')
    f = float(value)
    if not (math.isfinite(f) and 0.0 < f <= hi):
        raise ParameterError(name, f'must be in (0, {hi:g}] s, got {value!r}')
    return f


def _boolean(name: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ParameterError(name, f'must be true or false, got {value!r}')
    return value


@dataclass(frozen=True, eq=False)
class ActiveConfig:
    """Everything a setpoint needs, swapped as ONE reference on a parameter change (never half-applied).

    ``values``: the flat parameter dict it was built from; ``params``/``model``: the core;
    ``limits``: output checks; ``sync_capacity`` [-], ``sync_timeout_ns`` [ns]; output enable flags.
    """

    values: Dict[str, Any]
    params: PlatformParameters
    model: PlatformModel
    limits: OutputLimits
    sync_capacity: int
    sync_timeout_ns: int
    publish_joint_state: bool
    publish_effort_command: bool
    setpoint_qos_depth: int


def build_config(
    values: Mapping[str, Any], previous: Optional[ActiveConfig] = None, model_factory=PlatformModel
) -> ActiveConfig:
    """Validate a complete flat parameter dict as one batch and build the configuration.

    Raises ``ParameterError`` naming the first invalid parameter (core rules from
    :func:`~stewart_dynamics.parameters.validate_parameters`, output limits from
    :meth:`OutputLimits.from_parameters`, node rules here). The model is rebuilt (and its kernel warmed)
    only when a core parameter changed; otherwise the previous model is reused.
    """
    values = {k: _plain(v) for k, v in values.items()}
    params = PlatformParameters.from_flat_dict({k: values[k] for k in _CORE_NAMES if k in values})
    limits = OutputLimits.from_parameters(values)
    queue = _PARAMETERS_BY_NAME['sync.queue_size']
    capacity = _integer(
        queue.name,
        values.get(queue.name, queue.default),
        int(queue.min_value),
        int(queue.max_value),
    )
    depth = _PARAMETERS_BY_NAME['qos.setpoint_depth']
    qos_depth = _integer(
        depth.name,
        values.get(depth.name, depth.default),
        int(depth.min_value),
        int(depth.max_value),
    )
    timeout_spec = _PARAMETERS_BY_NAME['sync.timeout']
    timeout = _positive_seconds(
        timeout_spec.name,
        values.get(timeout_spec.name, timeout_spec.default),
        timeout_spec.max_value,
    )
    js, ec = (
        _PARAMETERS_BY_NAME['outputs.joint_state'],
        _PARAMETERS_BY_NAME['outputs.effort_command'],
    )
    pub_js = _boolean(js.name, values.get(js.name, js.default))
    pub_ec = _boolean(ec.name, values.get(ec.name, ec.default))
    if previous is not None and previous.params.to_flat_dict() == params.to_flat_dict():
        model = previous.model
    else:
        model = model_factory(params)
    return ActiveConfig(
        values=dict(values),
        params=params,
        model=model,
        limits=limits,
        sync_capacity=capacity,
        sync_timeout_ns=int(round(timeout * 1e9)),
        publish_joint_state=pub_js,
        publish_effort_command=pub_ec,
        setpoint_qos_depth=qos_depth,
    )


def parameter_table_markdown() -> str:
    """The parameters table of docs/node.md, generated from the declared descriptors."""
    rows = ['| name | type | default | range | description |', '|---|---|---|---|---|']
    for p in ALL_PARAMETERS:
        default = p.default
        if isinstance(default, list) and len(default) > 6:
            default = f'{len(default)} values (see config/stewart_platform.yaml)'
        elif isinstance(default, list):
            default = (
                '[' + ', '.join(repr(v) if isinstance(v, float) else str(v) for v in default) + ']'
            )
        elif isinstance(default, bool):
            default = str(default).lower()
        elif isinstance(default, float):
            default = repr(default)
        kind = (
            p.kind
            + (f'[{p.length}]' if p.length else '')
            + (' (read-only)' if p.read_only else '')
        )
        rng = p.range_text.replace('|', '\\|')
        rows.append(
            f'| `{p.name}` | {kind} | {default} | {rng} | {p.description.replace("|", "/")} |'
        )
    return '\n'.join(rows) + '\n'


# --- statistics (pure Python) ------------------------------------------------------------------------
@dataclass
class _Window:
    published: int = 0
    compute_ns_sum: int = 0
    compute_ns_max: int = 0
    latency_ns_sum: int = 0
    latency_ns_max: Optional[int] = None
    leg_min: float = math.inf
    leg_max: float = -math.inf
    worst_condition: float = -math.inf
    rejected: int = 0
    dropped: int = 0


@dataclass
class FeedforwardStatistics:
    """Counters of the node and the per-diagnostics-period window (pure Python, tested without DDS).

    Totals since start: ``published``, ``rejected[reason]`` (reasons of setpoint_checks.REJECT_REASONS),
    ``dropped[reason]`` (sync.DROP_REASONS plus ``middleware_lost``), ``parameter_updates`` and
    ``parameter_refusals``; ``last_error``. The window (reset by :meth:`report`) holds the rate, compute
    time [ns], stamp-to-publish latency [ns], leg length range [m] and worst conditioning.
    """

    published: int = 0
    rejected: Dict[str, int] = field(default_factory=lambda: {r: 0 for r in REJECT_REASONS})
    dropped: Dict[str, int] = field(
        default_factory=lambda: {r: 0 for r in DROP_REASONS + ('middleware_lost',)}
    )
    parameter_updates: int = 0
    parameter_refusals: int = 0
    last_error: str = 'none'
    window: _Window = field(default_factory=_Window)

    def record_published(
        self, compute_ns: int, latency_ns: int, lengths: np.ndarray, condition: float
    ) -> None:
        w = self.window
        self.published += 1
        w.published += 1
        w.compute_ns_sum += compute_ns
        w.compute_ns_max = max(w.compute_ns_max, compute_ns)
        w.latency_ns_sum += latency_ns
        w.latency_ns_max = (
            latency_ns if w.latency_ns_max is None else max(w.latency_ns_max, latency_ns)
        )
        w.leg_min = min(w.leg_min, float(np.min(lengths)))
        w.leg_max = max(w.leg_max, float(np.max(lengths)))
        w.worst_condition = max(w.worst_condition, float(condition))

    def record_rejected(self, reason: str, text: str) -> None:
        self.rejected[reason] = self.rejected.get(reason, 0) + 1
        self.window.rejected += 1
        self.last_error = f'{reason}: {text}'

    def record_dropped(self, reason: str, count: int, text: str) -> None:
        self.dropped[reason] = self.dropped.get(reason, 0) + count
        self.window.dropped += count
        self.last_error = f'dropped ({reason}): {text}'

    def report(self, period_s: float, pending: int) -> Tuple[bytes, str, List[Tuple[str, str]]]:
        """(level, message, key/values) of the last period; resets the window.

        Level: OK; WARN when a setpoint was rejected or dropped during the period.
        """
        w = self.window
        self.window = _Window()
        ms = 1e-6
        values: List[Tuple[str, str]] = [
            ('setpoint rate [Hz]', f'{w.published / period_s:.1f}'),
            ('published setpoints (total)', str(self.published)),
            (
                'compute time mean [ms]',
                f'{w.compute_ns_sum / w.published * ms:.4f}' if w.published else 'n/a',
            ),
            ('compute time max [ms]', f'{w.compute_ns_max * ms:.4f}' if w.published else 'n/a'),
            (
                'latency stamp to publish mean [ms]',
                f'{w.latency_ns_sum / w.published * ms:.3f}' if w.published else 'n/a',
            ),
            (
                'latency stamp to publish max [ms]',
                f'{w.latency_ns_max * ms:.3f}' if w.latency_ns_max is not None else 'n/a',
            ),
            ('leg length min [m]', f'{w.leg_min:.6f}' if w.published else 'n/a'),
            ('leg length max [m]', f'{w.leg_max:.6f}' if w.published else 'n/a'),
            ('worst conditioning [-]', f'{w.worst_condition:.4g}' if w.published else 'n/a'),
            ('rejected in period', str(w.rejected)),
            ('dropped partial setpoints in period', str(w.dropped)),
            ('pending partial setpoints', str(pending)),
        ]
        values += [(f'rejected.{r}', str(n)) for r, n in self.rejected.items()]
        values += [(f'dropped.{r}', str(n)) for r, n in self.dropped.items()]
        values += [
            ('parameter updates', str(self.parameter_updates)),
            ('parameter refusals', str(self.parameter_refusals)),
            ('last error', self.last_error),
        ]
        if w.rejected or w.dropped:
            level = DiagnosticStatus.WARN
            message = f'{w.rejected} setpoint(s) rejected, {w.dropped} partial setpoint(s) dropped'
        else:
            level = DiagnosticStatus.OK
            message = 'ok' if w.published else 'ok, no setpoints'
        return level, message, values


# --- the node ----------------------------------------------------------------------------------------
class StartupError(RuntimeError):
    """Invalid start-up configuration: the node logs it and exits non-zero."""


class FeedforwardNode(Node):
    """The ``stewart_feedforward`` node (see the module docstring and docs/node.md)."""

    def __init__(self, **kwargs: Any):
        super().__init__(NODE_NAME, **kwargs)
        self._log = self.get_logger()
        values = self._declare_parameters()
        try:
            self._config = build_config(values)
        except ValueError as exc:  # ParameterError, or the model refusing its warm-up pose
            raise StartupError(f'invalid parameters, not starting: {exc}') from None
        for warning in self._config.params.warnings:
            self._log.warning(warning)
        self._staged: Optional[ActiveConfig] = None
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._on_parameters_set)

        cfg = self._config
        self._sync = StampSynchronizer(SETPOINT_PARTS, cfg.sync_capacity, cfg.sync_timeout_ns)
        self._order = StampOrder()
        self._stats = FeedforwardStatistics()
        self._last_warning_ns: Dict[str, int] = {}
        self._suppressed: Dict[str, int] = {}

        # QoS (docs/node.md): setpoints RELIABLE so that no part of a triple is lost, KEEP_LAST deep enough
        # for 1 kHz x 3 topics between two executor passes, VOLATILE (a late joiner must not act on old
        # setpoints). Outputs: same profile (RELIABLE publishers also serve BEST_EFFORT subscribers).
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=cfg.setpoint_qos_depth,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.VOLATILE,
        )
        diag_qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=DIAGNOSTICS_QOS_DEPTH,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.VOLATILE,
        )
        self._joint_state_pub = self.create_publisher(JointState, JOINT_STATE_TOPIC, qos)
        self._effort_pub = self.create_publisher(Float64MultiArray, EFFORT_COMMAND_TOPIC, qos)
        self._diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, diag_qos)
        # (subscription, handler) of every setpoint input; the executor callback handles the message it was
        # given and then drains all four queues (see _drain_inputs).
        self._inputs = []
        for handler, msg_type, topic in (
            (lambda m: self._handle_part('pose', m), PoseStamped, POSE_TOPIC),
            (lambda m: self._handle_part('twist', m), TwistStamped, TWIST_TOPIC),
            (lambda m: self._handle_part('accel', m), AccelStamped, ACCEL_TOPIC),
            (self._handle_trajectory, MultiDOFJointTrajectory, TRAJECTORY_TOPIC),
        ):
            sub = self._subscribe(
                msg_type, topic, lambda m, handler=handler: self._on_input(handler, m), qos
            )
            self._inputs.append((sub, handler))
        self._diag_timer = self.create_timer(DIAGNOSTICS_PERIOD_S, self._on_diagnostics_timer)
        self._last_report_ns = time.monotonic_ns()
        self._log.info(
            f"ready: model backend '{cfg.model.backend}', base_frame '{cfg.params.base_frame}', "
            f'subscribed to {POSE_TOPIC} + {TWIST_TOPIC} + {ACCEL_TOPIC} and {TRAJECTORY_TOPIC}'
        )

    # parameters ------------------------------------------------------------------------------------
    def _declare_parameters(self) -> Dict[str, Any]:
        """Declare every parameter with its descriptor; return the flat values. Raises StartupError."""
        values: Dict[str, Any] = {}
        for p in ALL_PARAMETERS:
            try:
                param = self.declare_parameter(p.name, p.default, p.descriptor())
            except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
                raise StartupError(
                    f"invalid parameters, not starting: parameter '{p.name}': {exc}"
                ) from None
            values[p.name] = _plain(param.value)
        overrides = getattr(self, '_parameter_overrides', {})
        unknown = sorted(
            n
            for n in overrides
            if n not in _PARAMETERS_BY_NAME and not n.startswith(_RCLPY_PARAMETER_PREFIXES)
        )
        if unknown:
            raise StartupError(
                f"invalid parameters, not starting: parameter '{unknown[0]}': unknown parameter for {NODE_NAME} "
                f'(a typo?); known: {", ".join(_PARAMETERS_BY_NAME)}'
            )
        return values

    def _on_set_parameters(self, parameters: List[Any]) -> SetParametersResult:
        """The ONE validation callback: the proposed values, merged with the current ones, are validated as
        a whole (core validator + checks + node rules) and the new configuration (model included) is built
        and staged. Refused -> the reason names the parameter; the running configuration is untouched."""
        values = dict(self._config.values)
        ours = False
        for p in parameters:
            if p.name in _PARAMETERS_BY_NAME:
                values[p.name] = (
                    None if p.type_ == ParameterType.PARAMETER_NOT_SET else _plain(p.value)
                )
                ours = True
        if not ours:
            self._staged = None
            return SetParametersResult(successful=True)
        try:
            staged = build_config(values, self._config)
        except (ParameterError, ValueError) as exc:
            self._staged = None
            self._stats.parameter_refusals += 1
            self._log.warning(f'parameter change refused: {exc}')
            return SetParametersResult(successful=False, reason=str(exc))
        self._staged = staged
        return SetParametersResult(successful=True)

    def _on_parameters_set(self, parameters: List[Any]) -> None:
        """Post-set: the staged configuration becomes active in one assignment (between two setpoints)."""
        staged, self._staged = self._staged, None
        if staged is None:
            return
        model_changed = staged.model is not self._config.model
        self._config = staged
        for drop in self._sync.configure(staged.sync_capacity, staged.sync_timeout_ns):
            self._on_drop(drop)
        self._stats.parameter_updates += 1
        for warning in staged.params.warnings if model_changed else ():
            self._log.warning(warning)
        self._log.info(
            f'parameters updated: {", ".join(p.name for p in parameters)}'
            + ('; new model active' if model_changed else '')
        )

    # inputs ----------------------------------------------------------------------------------------
    def _subscribe(self, msg_type, topic, callback, qos):
        try:
            events = SubscriptionEventCallbacks(message_lost=self._on_message_lost)
            return self.create_subscription(msg_type, topic, callback, qos, event_callbacks=events)
        except Exception:  # noqa: BLE001 - message_lost is not supported by every RMW
            return self.create_subscription(msg_type, topic, callback, qos)

    def _on_message_lost(self, info: Any) -> None:
        count = int(getattr(info, 'total_count_change', 1)) or 1
        self._stats.record_dropped(
            'middleware_lost', count, f'{count} message(s) lost by the middleware'
        )
        self._warn(
            'middleware_lost', f'{count} setpoint message(s) lost by the middleware (flood?)'
        )

    def _on_input(self, handler: Callable[[Any], None], msg: Any) -> None:
        """Executor callback of the four setpoint inputs: handle the message, then drain the queues."""
        handler(msg)
        self._drain_inputs()

    def _drain_inputs(self) -> None:
        """Take the messages already queued on the four setpoint subscriptions, at most
        ``MAX_DRAIN_PER_CALLBACK`` rounds of one message per topic, before returning to the executor.

        rclpy's executor pays a wait-set rebuild (proportional to the node's entities) for every message it
        delivers. The three parts of a setpoint arrive together, so taking the other two here, with the
        same ``take_message`` call the executor uses, costs one executor pass per setpoint instead of
        three; after a stall, a backlog on any input is cleared in one pass (measured: docs/benchmarks.md).
        The bound keeps timers and parameter services served during a flood. Order within a topic is
        preserved; across topics it does not matter (parts are joined by stamp, stamps must increase).
        """
        for _ in range(MAX_DRAIN_PER_CALLBACK):
            took = False
            for sub, handler in self._inputs:
                with sub.handle:
                    taken = sub.handle.take_message(sub.msg_type, sub.raw)
                if taken is not None:
                    took = True
                    handler(taken[0])
            if not took:
                return

    def _handle_part(self, part: str, msg: Union[PoseStamped, TwistStamped, AccelStamped]) -> None:
        received_ns = time.monotonic_ns()
        stamp_ns = conversions.stamp_to_ns(msg.header.stamp)
        result = self._sync.add(part, stamp_ns, msg, received_ns)
        for drop in result.dropped:
            self._on_drop(drop)
        if result.rejected is not None:
            self._reject(
                SetpointRejected(
                    result.rejected,
                    f'{part} message with stamp {stamp_ns} ns: '
                    + (
                        'duplicate of an already received stamp'
                        if result.rejected == 'duplicate_stamp'
                        else 'older than the last completed setpoint'
                    ),
                )
            )
            return
        if result.complete is not None:
            _, parts = result.complete
            self._process(
                conversions.setpoint_from_messages(parts['pose'], parts['twist'], parts['accel'])
            )

    def _handle_trajectory(self, msg: MultiDOFJointTrajectory) -> None:
        start_ns = conversions.stamp_to_ns(msg.header.stamp)
        if start_ns == 0:  # trajectory_msgs convention: a zero stamp means "start now"
            start_ns = self.get_clock().now().nanoseconds
        for stamp_ns, item in conversions.setpoints_from_trajectory(msg, start_ns):
            if not isinstance(item, SetpointRejected):
                self._process(item)
            elif not conversions.stamp_representable(stamp_ns):
                self._reject(
                    item, stamp_ns
                )  # kept out of the stamp order: it would block every later stamp
            elif self._order_accept_or_reject(
                stamp_ns
            ):  # a malformed point still consumes its stamp
                self._reject(item, stamp_ns)

    def _order_accept_or_reject(self, stamp_ns: int) -> bool:
        try:
            self._order.check(stamp_ns)
        except SetpointRejected as rejection:
            self._reject(rejection)
            return False
        self._order.accept(stamp_ns)
        return True

    # processing ------------------------------------------------------------------------------------
    def _process(self, setpoint: Setpoint) -> None:
        """Check, compute, check, publish one setpoint. Nothing is published for a refused setpoint."""
        cfg = self._config  # one read: the configuration cannot change during this setpoint
        if not self._order_accept_or_reject(setpoint.stamp_ns):
            return
        try:
            sp = check_input(setpoint, cfg.params.base_frame)
            t0 = time.perf_counter_ns()
            try:
                r = cfg.model.inverse_dynamics(*sp.model_inputs())
            except ValueError as exc:
                raise SetpointRejected(REJECT_MODEL_ERROR, str(exc)) from None
            compute_ns = time.perf_counter_ns() - t0
            lengths, rates, forces, condition = (
                r.lengths[0],
                r.rates[0],
                r.forces[0],
                float(r.condition[0]),
            )
            check_output(lengths, rates, r.accelerations[0], forces, condition, cfg.limits)
        except SetpointRejected as rejection:
            self._reject(rejection, setpoint.stamp_ns)
            return
        if cfg.publish_joint_state:
            self._joint_state_pub.publish(
                conversions.joint_state(
                    sp.stamp_ns,
                    cfg.params.base_frame,
                    cfg.params.joint_names,
                    lengths,
                    rates,
                    forces,
                )
            )
        if cfg.publish_effort_command:
            self._effort_pub.publish(conversions.effort_command(forces))
        latency_ns = self.get_clock().now().nanoseconds - sp.stamp_ns
        self._stats.record_published(compute_ns, latency_ns, lengths, condition)

    def _reject(self, rejection: SetpointRejected, stamp_ns: Optional[int] = None) -> None:
        where = f' (stamp {stamp_ns} ns)' if stamp_ns is not None else ''
        self._stats.record_rejected(rejection.reason, rejection.detail + where)
        self._warn(
            rejection.reason, f'setpoint rejected, {rejection.reason}: {rejection.detail}{where}'
        )

    def _on_drop(self, drop: Drop) -> None:
        text = (
            f'partial setpoint stamp {drop.stamp_ns} ns with only {", ".join(drop.parts)} dropped '
            f'({drop.reason})'
        )
        self._stats.record_dropped(drop.reason, 1, text)
        self._warn(drop.reason, text)

    def _warn(self, key: str, text: str) -> None:
        """At most one warning per key per WARN_THROTTLE_S; suppressed ones are counted in the next one."""
        now = time.monotonic_ns()
        last = self._last_warning_ns.get(key)
        if last is not None and now - last < WARN_THROTTLE_S * 1e9:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return
        self._last_warning_ns[key] = now
        more = self._suppressed.pop(key, 0)
        self._log.warning(
            text + (f" [+{more} more '{key}' since the last warning]" if more else '')
        )

    # diagnostics -----------------------------------------------------------------------------------
    def _on_diagnostics_timer(self) -> None:
        for drop in self._sync.expire(time.monotonic_ns()):
            self._on_drop(drop)
        self._diag_pub.publish(self.diagnostics_message())

    def diagnostics_message(self) -> DiagnosticArray:
        """The /diagnostics message of the period since the last one (resets the period's statistics).

        The rate divides by the measured period, not the timer's nominal one: a timer can fire late."""
        now_ns = time.monotonic_ns()
        period_s = max(now_ns - self._last_report_ns, 1) * 1e-9
        self._last_report_ns = now_ns
        level, message, values = self._stats.report(period_s, self._sync.pending_count)
        cfg = self._config
        values = values + [
            ('model backend', cfg.model.backend),
            ('base_frame', cfg.params.base_frame),
            (
                'leg_length_limits [m]',
                f'[{cfg.limits.leg_length_min:g}, {cfg.limits.leg_length_max:g}]',
            ),
            ('max_condition_number', f'{cfg.limits.max_condition_number:g}'),
            ('parameter warnings', '; '.join(cfg.params.warnings) or 'none'),
        ]
        name = f'{self.get_fully_qualified_name()}: inverse dynamics feedforward'
        return conversions.diagnostic_array(
            self.get_clock().now().nanoseconds,
            [(name, level, message, cfg.params.base_frame, values)],
        )


def main(args: Optional[Sequence[str]] = None) -> int:
    """Console script ``feedforward_node``. Exit code 0 on SIGINT/SIGTERM, 1 on invalid parameters."""
    rclpy.init(args=args)
    node: Optional[FeedforwardNode] = None
    code = 0
    try:
        node = FeedforwardNode()
        rclpy.spin(node)
    except StartupError as exc:
        rclpy.logging.get_logger(NODE_NAME).fatal(str(exc))
        code = 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        # rclpy's SIGINT/SIGTERM handler shuts the context down from the signal; if that lands while the
        # executor builds its wait set, rcl raises RCLError (a RuntimeError) instead of
        # ExternalShutdownException. That is a shutdown, not a failure; anything else is re-raised.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())

"""
The node's configuration from the one parameter table (pure Python, no ROS import).

:data:`ALL_PARAMETERS` is the one table: the core's model parameters
(:data:`~stewart_dynamics.model.parameters.PARAMETER_SPECS`), the output checks'
(:data:`~stewart_dynamics.feedforward.checks.CHECK_PARAMETER_SPECS`) and the node's own
(:data:`NODE_PARAMETER_SPECS`: synchroniser, QoS, output switches), each name once. The same specs
drive the ROS descriptors (:mod:`stewart_dynamics.node.parameters`), the validation of a whole
batch (:meth:`FeedforwardConfig.from_values`), the YAML loader and the docs table
(:func:`parameter_table_markdown`).
"""

from __future__ import annotations

import array
from dataclasses import dataclass
from typing import Any, Callable, Dict, Iterable, List, Mapping, Optional, Tuple

import numpy as np

from stewart_dynamics.feedforward.checks import CHECK_PARAMETER_SPECS, OutputLimits
from stewart_dynamics.model.model import PlatformModel
from stewart_dynamics.model.parameters import (
    coerce_value,
    PARAMETER_SPECS,
    ParameterSpec,
    PlatformParameters,
)

__all__ = [
    'NODE_PARAMETER_SPECS',
    'ALL_PARAMETERS',
    'PARAMETERS_BY_NAME',
    'FeedforwardConfig',
    'plain_value',
    'parameter_table_markdown',
    'RCLPY_PARAMETER_PREFIXES',
    'unknown_overrides',
]

#: Defaults of the node-only parameters. The synchroniser holds as many partial setpoints as a
#: setpoint topic's DDS queue (KEEP_LAST ``qos.setpoint_depth``): under load the three
#: subscriptions are served up to a queue apart, and a smaller buffer dropped partial setpoints
#: (``overflow``) whose missing parts were still in the queues (issue 18, docs/benchmarks.md).
DEFAULT_SYNC_QUEUE_SIZE = 1000
DEFAULT_SYNC_TIMEOUT_S = 0.5
DEFAULT_SETPOINT_QOS_DEPTH = 1000
DEFAULT_SYNC_RESTART_THRESHOLD_S = 1.0
DEFAULT_MARKER_RATE_HZ = 10.0
DEFAULT_MARKER_FORCE_SCALE_N = 100.0

#: The node's own parameters (synchroniser, QoS, output switches).
NODE_PARAMETER_SPECS: Tuple[ParameterSpec, ...] = (
    ParameterSpec(
        'sync.queue_size',
        'integer',
        DEFAULT_SYNC_QUEUE_SIZE,
        'Maximum number of partial setpoints (stamps with some but not all of pose/twist/accel) '
        "buffered; beyond it the oldest stamp is dropped (counted as 'overflow') [-]. The default "
        'is the depth of the setpoint queues, so that no partial is dropped while its missing '
        'parts can still be in them.',
        min_value=1,
        max_value=100000,
    ),
    ParameterSpec(
        'sync.timeout',
        'double',
        DEFAULT_SYNC_TIMEOUT_S,
        'A partial setpoint whose first part arrived more than this long ago (receive time, '
        "steady clock; log time in replay) is dropped (counted as 'timeout') [s].",
        min_value=0.0,
        max_value=3600.0,
        exclusive_min=True,
    ),
    ParameterSpec(
        'sync.restart_threshold',
        'double',
        DEFAULT_SYNC_RESTART_THRESHOLD_S,
        'A setpoint stamp older than the last accepted one by more than this starts a new stream '
        '(stamp order, partial setpoints and held trajectory points forgotten, counted as '
        "'stream_restarts'); a smaller step back is refused as 'stamp_backwards' [s].",
        min_value=0.0,
        max_value=1.0e6,
        exclusive_min=True,
    ),
    ParameterSpec(
        'qos.setpoint_depth',
        'integer',
        DEFAULT_SETPOINT_QOS_DEPTH,
        'KEEP_LAST depth of the setpoint subscriptions and of the output publishers (RELIABLE, '
        'VOLATILE) [messages]; read-only (fixed when the topics are created).',
        min_value=1,
        max_value=100000,
        read_only=True,
    ),
    ParameterSpec(
        'commands.timeout',
        'double',
        0.0,
        'Policy of the unstamped commands (legs/effort_command, motors/effort_command, '
        'motors/current_command) when setpoints stop or are refused [s]: 0 holds the last '
        'command until the next answered setpoint; T > 0 holds it for T (steady clock), then '
        "publishes one command of zeros on each switched command topic (event 'zeroed_commands'); "
        'read-only.',
        min_value=0.0,
        max_value=3600.0,
        read_only=True,
    ),
    ParameterSpec(
        'diagnostics.latency_warn',
        'double',
        0.05,
        '/diagnostics warns when, in a period, a setpoint message waited longer than this from '
        "the middleware's receive time to the publish of its answer [s].",
        min_value=0.0,
        max_value=3600.0,
        exclusive_min=True,
    ),
    ParameterSpec(
        'diagnostics.backlog_warn',
        'integer',
        30,
        '/diagnostics warns when one executor callback took more than this many messages from '
        'the setpoint queues (the node was behind) [messages].',
        min_value=1,
        max_value=100000,
    ),
    ParameterSpec(
        'outputs.joint_state', 'bool', True, 'Publish legs/feedforward (sensor_msgs/JointState).'
    ),
    ParameterSpec(
        'outputs.effort_command',
        'bool',
        True,
        'Publish legs/effort_command (std_msgs/Float64MultiArray, the six forces Gamma_i [N]).',
    ),
    ParameterSpec(
        'outputs.motor_feedforward',
        'bool',
        False,
        'Publish motors/feedforward (sensor_msgs/JointState, names actuator.joint_names: '
        'position = motor angle theta [rad], velocity = omega [rad/s], effort = motor torque '
        'tau [N m]; the stamp of legs/feedforward).',
    ),
    ParameterSpec(
        'outputs.motor_effort_command',
        'bool',
        False,
        'Publish motors/effort_command (std_msgs/Float64MultiArray, the six motor torques tau '
        '[N m]).',
    ),
    ParameterSpec(
        'outputs.motor_current_command',
        'bool',
        False,
        'Publish motors/current_command (std_msgs/Float64MultiArray, the six motor currents '
        'tau / torque_constant [A]).',
    ),
    ParameterSpec(
        'outputs.setpoint_joint_states',
        'bool',
        False,
        'Publish setpoint/joint_states (sensor_msgs/JointState, the stamp of legs/feedforward, '
        'frame base_frame): the position of every movable joint of the URDF '
        '(stewart-dynamics urdf) at each answered setpoint: the six virtual platform joints '
        '(C in R_b [m], Bryan angles [rad]), per leg the U angles beta_i, gamma_i [rad] and the '
        'leg length l_i [m]; for robot_state_publisher.',
    ),
    ParameterSpec(
        'outputs.markers',
        'bool',
        False,
        'Publish legs/markers (visualization_msgs/MarkerArray in base_frame): each leg from A_i '
        'to B_i coloured by its force against markers.force_scale, its joints by the margin to '
        'the nearest limit, its force as text; a refused setpoint drawn grey with its reason. At '
        'most markers.rate arrays per second of setpoint time.',
    ),
    ParameterSpec(
        'markers.rate',
        'double',
        DEFAULT_MARKER_RATE_HZ,
        'Largest rate of legs/markers [Hz], counted in setpoint stamps: a setpoint less than '
        '1 / rate after the last one drawn is not drawn, unless it changes from answered to '
        'refused or back.',
        min_value=0.0,
        max_value=1000.0,
        exclusive_min=True,
    ),
    ParameterSpec(
        'markers.force_scale',
        'double',
        DEFAULT_MARKER_FORCE_SCALE_N,
        'Leg force |Gamma_i| [N] drawn fully red in legs/markers (0 N green); e.g. the peak '
        'force of the drive.',
        min_value=0.0,
        exclusive_min=True,
    ),
    ParameterSpec(
        'outputs.leg_trajectory',
        'bool',
        False,
        'Publish legs/joint_trajectory (trajectory_msgs/JointTrajectory for '
        'joint_trajectory_controller, names joint_names) for each platform/trajectory_setpoint, '
        'at once: positions = leg lengths l_i [m], velocities [m/s], accelerations [m/s^2], '
        'effort = Gamma_i [N]; the input header stamp and time_from_start; a refused point '
        'refuses the whole input.',
    ),
    ParameterSpec(
        'outputs.motor_trajectory',
        'bool',
        False,
        'Publish motors/joint_trajectory (trajectory_msgs/JointTrajectory, names '
        'actuator.joint_names) for each platform/trajectory_setpoint, at once: motor angle theta '
        '[rad], speed [rad/s], angular acceleration [rad/s^2], effort = motor torque tau [N m], '
        'with actuator.motor_signs and zero_offsets; as outputs.leg_trajectory otherwise.',
    ),
)

#: Every parameter the node declares, each name once.
ALL_PARAMETERS: Tuple[ParameterSpec, ...] = (
    PARAMETER_SPECS + CHECK_PARAMETER_SPECS + NODE_PARAMETER_SPECS
)
PARAMETERS_BY_NAME: Dict[str, ParameterSpec] = {p.name: p for p in ALL_PARAMETERS}
assert len(PARAMETERS_BY_NAME) == len(ALL_PARAMETERS), 'a parameter name is listed twice'
_CORE_NAMES = tuple(s.name for s in PARAMETER_SPECS)


#: Parameters rclpy declares or handles on every node (not in the table, never unknown).
RCLPY_PARAMETER_PREFIXES = ('use_sim_time', 'qos_overrides.', 'start_type_description_service')


def unknown_overrides(
    names: Iterable[str], known: Iterable[str] = PARAMETERS_BY_NAME
) -> List[str]:
    """Return the sorted ``names`` that are neither ``known`` (the table) nor handled by rclpy."""
    known = set(known)
    return sorted(
        n for n in names if n not in known and not n.startswith(RCLPY_PARAMETER_PREFIXES)
    )


def plain_value(value: Any) -> Any:
    """Return a parameter value as plain Python (array.array / ndarray / tuple -> list)."""
    if isinstance(value, (array.array, np.ndarray, tuple)):
        return list(value)
    return value


@dataclass(frozen=True, eq=False)
class FeedforwardConfig:
    """
    Everything a setpoint needs, swapped as ONE reference on a parameter change.

    ``values``: the flat parameter dict it was built from (every name of :data:`ALL_PARAMETERS`);
    ``params`` / ``model``: the core; ``limits``: output checks; ``sync_capacity`` [-],
    ``sync_timeout_ns`` [ns], ``restart_threshold_ns`` [ns]; ``publish_joint_state``,
    ``publish_effort_command``, ``publish_motor_feedforward``, ``publish_motor_effort_command``,
    ``publish_motor_current_command``, ``publish_setpoint_joint_states``, ``publish_markers``,
    ``publish_leg_trajectory``, ``publish_motor_trajectory``: output switches;
    ``setpoint_qos_depth`` [messages]; ``marker_rate`` [Hz] and ``marker_force_scale`` [N] of
    legs/markers; ``command_timeout_ns`` [ns] the stale command policy
    (:mod:`stewart_dynamics.feedforward.stale`); ``latency_warn_ns`` [ns], ``backlog_warn``
    [messages]: the /diagnostics thresholds. Never half-applied. :attr:`model_outputs` names the
    core outputs the switches and checks read.
    """

    values: Dict[str, Any]
    params: PlatformParameters
    model: PlatformModel
    limits: OutputLimits
    sync_capacity: int
    sync_timeout_ns: int
    restart_threshold_ns: int
    publish_joint_state: bool
    publish_effort_command: bool
    publish_motor_feedforward: bool
    publish_motor_effort_command: bool
    publish_motor_current_command: bool
    setpoint_qos_depth: int
    publish_setpoint_joint_states: bool = False
    publish_markers: bool = False
    marker_rate: float = DEFAULT_MARKER_RATE_HZ
    marker_force_scale: float = DEFAULT_MARKER_FORCE_SCALE_N
    publish_leg_trajectory: bool = False
    publish_motor_trajectory: bool = False
    command_timeout_ns: int = 0
    latency_warn_ns: int = 50_000_000
    backlog_warn: int = 30

    @property
    def model_outputs(self) -> Tuple[str, ...]:
        """
        Return the outputs of the core this configuration reads (``outputs=`` of the model).

        Always the joint-angle cosines (the joint-limit check and the worst angles of
        /diagnostics; no arctangent); the motor fields (positions, velocities, torques, currents)
        only while a motor output is on (the motor trajectory included), the joint angles while
        ``outputs.markers`` is on. The leg motion, forces and conditioning are always computed by
        the core.
        """
        names = ('base_joint_cosines', 'platform_joint_cosines')
        if (
            self.publish_motor_feedforward
            or self.publish_motor_effort_command
            or self.publish_motor_current_command
            or self.publish_motor_trajectory
        ):
            names += ('motor_positions', 'motor_velocities', 'motor_torques', 'motor_currents')
        if self.publish_markers:  # the joints coloured by their margin to the limits
            names += ('base_joint_angles', 'platform_joint_angles')
        return names

    @property
    def timed_outputs(self) -> bool:
        """
        Tell whether an output of the timed path is switched on (all but the trajectories).

        With only ``outputs.leg_trajectory`` / ``outputs.motor_trajectory`` on, nothing would
        publish the timed playout's answers, so the node and the replay skip it.
        """
        return (self.publish_joint_state or self.publish_effort_command
                or self.publish_motor_feedforward or self.publish_motor_effort_command
                or self.publish_motor_current_command or self.publish_setpoint_joint_states
                or self.publish_markers)

    @classmethod
    def from_values(
        cls,
        values: Mapping[str, Any],
        previous: Optional['FeedforwardConfig'] = None,
        model_factory: Callable[[PlatformParameters], PlatformModel] = PlatformModel,
    ) -> 'FeedforwardConfig':
        """
        Validate a flat parameter dict as one batch (missing names: defaults) and build the config.

        Raises ``ParameterError`` naming the first invalid parameter (core rules, output limits,
        node rules: the specs of :data:`ALL_PARAMETERS`); unknown names are refused by the core's
        validator when they look like model parameters and ignored otherwise (the caller filters
        what is not the node's). The model is rebuilt (and its kernel warmed) only when a core
        parameter changed; otherwise the previous model is reused.
        """
        values = {k: plain_value(v) for k, v in values.items()}
        params = PlatformParameters.from_flat_dict(
            {k: values[k] for k in _CORE_NAMES if k in values}
        )
        limits = OutputLimits.from_parameters(values)
        node = {
            s.name: coerce_value(s, values.get(s.name, s.default)) for s in NODE_PARAMETER_SPECS
        }
        if previous is not None and previous.params.to_flat_dict() == params.to_flat_dict():
            model = previous.model
        else:
            model = model_factory(params)
        merged = {s.name: values.get(s.name, s.default) for s in ALL_PARAMETERS}
        return cls(
            values=merged,
            params=params,
            model=model,
            limits=limits,
            sync_capacity=node['sync.queue_size'],
            sync_timeout_ns=int(round(node['sync.timeout'] * 1e9)),
            restart_threshold_ns=int(round(node['sync.restart_threshold'] * 1e9)),
            publish_joint_state=node['outputs.joint_state'],
            publish_effort_command=node['outputs.effort_command'],
            publish_motor_feedforward=node['outputs.motor_feedforward'],
            publish_motor_effort_command=node['outputs.motor_effort_command'],
            publish_motor_current_command=node['outputs.motor_current_command'],
            setpoint_qos_depth=node['qos.setpoint_depth'],
            publish_setpoint_joint_states=node['outputs.setpoint_joint_states'],
            publish_markers=node['outputs.markers'],
            marker_rate=node['markers.rate'],
            marker_force_scale=node['markers.force_scale'],
            publish_leg_trajectory=node['outputs.leg_trajectory'],
            publish_motor_trajectory=node['outputs.motor_trajectory'],
            command_timeout_ns=int(round(node['commands.timeout'] * 1e9)),
            latency_warn_ns=int(round(node['diagnostics.latency_warn'] * 1e9)),
            backlog_warn=node['diagnostics.backlog_warn'],
        )


def _format_default(default: Any) -> str:
    if isinstance(default, list) and len(default) > 6:
        return f'{len(default)} values (see config/stewart_platform.yaml)'
    if isinstance(default, list):
        return '[' + ', '.join(repr(v) if isinstance(v, float) else str(v) for v in default) + ']'
    if isinstance(default, bool):
        return str(default).lower()
    if isinstance(default, float):
        return repr(default)
    return str(default)


def parameter_table_markdown() -> str:
    """Return the parameters table of docs/node.md, generated from :data:`ALL_PARAMETERS`."""
    rows = ['| name | type | default | range | description |', '|---|---|---|---|---|']
    for p in ALL_PARAMETERS:
        kind = p.kind + (f'[{p.length}]' if p.length else '')
        kind += ' (read-only)' if p.read_only else ''
        rng = p.range_text.replace('|', '\\|')
        description = p.description.replace('|', '/')
        rows.append(
            f'| `{p.name}` | {kind} | {_format_default(p.default)} | {rng} | {description} |'
        )
    return '\n'.join(rows) + '\n'

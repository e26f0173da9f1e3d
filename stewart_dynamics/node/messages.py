"""
Conversions to and from ROS message types: the node's outputs, time stamps, test and tool inputs.

Reading setpoints from messages is not here: :mod:`stewart_dynamics.feedforward.setpoints` reads
rclpy and decoded-bag messages alike by attribute access. This module builds ROS objects only:

* stamps: :func:`ns_to_stamp` (builtin_interfaces/Time) and :func:`ns_to_duration`
  (builtin_interfaces/Duration), from the integer nanoseconds of the stamp codec
  (:mod:`stewart_dynamics.feedforward.stamps`, which also reads them back: ``stamps.to_ns``);
* outputs: :class:`OutputMessages` (legs/feedforward, legs/effort_command, motors/feedforward,
  motors/effort_command, motors/current_command for a batch of model results, one conversion per
  array), :func:`joint_trajectory` (legs/joint_trajectory, motors/joint_trajectory for one
  :class:`~stewart_dynamics.feedforward.pipeline.TrajectoryAnswer`) and :func:`diagnostic_array`
  (/diagnostics);
* inputs for tests and tools: :func:`setpoint_messages` (the three messages of a
  :class:`~stewart_dynamics.feedforward.setpoints.Setpoint`) and :func:`trajectory_message`.

Frames and units: every setpoint is in the base frame R_b, SI units, quaternions (x, y, z, w).
"""

from __future__ import annotations

import array
import importlib
from types import SimpleNamespace
from typing import Any, Iterable, Iterator, Sequence, Tuple, Union

from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import (
    AccelStamped,
    PoseStamped,
    Quaternion,
    Transform,
    Twist,
    TwistStamped,
    Vector3,
)
import numpy as np
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from stewart_dynamics.feedforward import stamps
from stewart_dynamics.feedforward.markers import fill_marker_array, LegMarkerBuilder
from stewart_dynamics.feedforward.pipeline import TrajectoryAnswer
from stewart_dynamics.feedforward.setpoints import Setpoint
from stewart_dynamics.model.model import InverseDynamicsResult
from stewart_dynamics.model.urdf import robot_joint_names, robot_joint_positions
from trajectory_msgs.msg import (
    JointTrajectory,
    JointTrajectoryPoint,
    MultiDOFJointTrajectory,
    MultiDOFJointTrajectoryPoint,
)

__all__ = [
    'ns_to_stamp',
    'ns_to_duration',
    'OutputMessages',
    'ros_message',
    'joint_trajectory',
    'joint_state',
    'effort_command',
    'diagnostic_array',
    'setpoint_messages',
    'trajectory_message',
]


def ns_to_stamp(stamp_ns: int) -> Time:
    """Return the builtin_interfaces/Time of ``stamp_ns`` [ns] (>= 0)."""
    sec, nanosec = stamps.split_ns(stamp_ns)
    return Time(sec=sec, nanosec=nanosec)


def ns_to_duration(duration_ns: int) -> Duration:
    """Return the builtin_interfaces/Duration of ``duration_ns`` [ns] (``sec`` may be < 0)."""
    sec, nanosec = stamps.split_ns(duration_ns)
    return Duration(sec=sec, nanosec=nanosec)


def _rows(values: np.ndarray) -> Iterator[array.array]:
    """
    Yield each row of an (M, 6) float array as an ``array.array('d')``.

    One ``tolist()`` for the batch; an ``array.array`` skips the element checks a list gets from
    the message's setters (it is already float64).
    """
    for row in values.tolist():
        yield array.array('d', row)


def _fill_joint_states(
    msg: JointState, stamps_ns: np.ndarray, position, velocity, effort
) -> Iterator[JointState]:
    """
    Yield ``msg`` refilled for each row: stamp [ns], position, velocity, effort (M, 6) rows.

    The same message object every time (its name and frame stay); the caller publishes it before
    asking for the next.
    """
    stamp = msg.header.stamp
    rows = zip(stamps_ns.tolist(), _rows(position), _rows(velocity), _rows(effort))
    for stamp_ns, p, v, e in rows:
        stamp.sec, stamp.nanosec = divmod(stamp_ns, stamps.NS_PER_S)
        msg.position = p
        msg.velocity = v
        msg.effort = e
        yield msg


_CLASSES: dict = {}


def ros_message(typename: str) -> Any:
    """Return a new default rclpy message of ``typename`` (``'visualization_msgs/msg/Marker'``)."""
    cls = _CLASSES.get(typename)
    if cls is None:
        package, _, name = typename.split('/')
        cls = _CLASSES[typename] = getattr(importlib.import_module(f'{package}.msg'), name)
    return cls()


class OutputMessages:
    """
    The output messages of the node, filled for each row of a batch of model results.

    ``frame_id``: the base frame (``header.frame_id`` of every JointState); ``names``: the six
    joint names (legs 1..6); ``motor_names``: the six motor joint names (``actuator.joint_names``,
    motors 1..6). Each method yields one message per row: the SAME message object each time,
    refilled (publish it before taking the next one; rclpy serialises it in ``publish``). Only the
    stamp and the values change per row; each array is an ``array.array('d')``, one conversion
    per result array. ``config`` (a FeedforwardConfig) is needed by the robot-state outputs only
    (:meth:`robot_joint_states`, :meth:`leg_markers`).
    """

    def __init__(
        self,
        frame_id: str,
        names: Sequence[str],
        motor_names: Sequence[str] = tuple(f'motor_{i}' for i in range(1, 7)),
        config: Any = None,
    ):
        self.frame_id = frame_id
        self._config = config
        if config is not None:
            self._markers = LegMarkerBuilder(
                config.params, config.limits, config.marker_force_scale, config.marker_rate
            )
            self._robot_state = JointState()
            self._robot_state.header.frame_id = frame_id
            self._robot_state.name = robot_joint_names(config.params)
        self.names = list(names)
        self.motor_names = list(motor_names)
        self._joint_state = JointState()
        self._joint_state.header.frame_id = frame_id
        self._joint_state.name = self.names
        self._effort_command = Float64MultiArray()
        self._effort_command.layout.dim = [MultiArrayDimension(label='legs', size=6, stride=6)]
        self._motor_state = JointState()
        self._motor_state.header.frame_id = frame_id
        self._motor_state.name = self.motor_names
        motors = [MultiArrayDimension(label='motors', size=6, stride=6)]
        self._motor_effort = Float64MultiArray()
        self._motor_effort.layout.dim = motors
        self._motor_current = Float64MultiArray()
        self._motor_current.layout.dim = list(motors)

    def joint_states(
        self, stamps_ns: np.ndarray, result: InverseDynamicsResult
    ) -> Iterator[JointState]:
        """
        Yield legs/feedforward for each row: the setpoint stamp, the base frame, the joint names.

        ``position`` = l_i [m], ``velocity`` = dl_i/dt [m/s], ``effort`` = Gamma_i [N] (> 0 extends
        the leg), legs 1..6.
        """
        return _fill_joint_states(
            self._joint_state, stamps_ns, result.lengths, result.rates, result.forces
        )

    def robot_joint_states(self, outputs: Any) -> Iterator[JointState]:
        """
        Yield setpoint/joint_states for each answered setpoint of ``outputs`` (its stamp).

        ``name`` every movable URDF joint (:func:`~stewart_dynamics.model.urdf.robot_joint_names`),
        ``position`` their values at the setpoint pose (m and rad), no velocity or effort.
        """
        values = outputs.values
        positions = robot_joint_positions(self._config.params, values[:, 0:3], values[:, 3:7])
        empty = np.zeros((len(outputs), 0))
        return _fill_joint_states(self._robot_state, outputs.stamps, positions, empty, empty)

    def leg_markers(self, outputs: Any) -> Iterator[Any]:
        """Yield legs/markers (MarkerArray) of the setpoints of ``outputs`` due at markers.rate."""
        for drawing in self._markers.build(outputs):
            yield fill_marker_array(ros_message, self.frame_id, drawing,
                                    ns_to_stamp(drawing.stamp_ns))

    def effort_commands(self, result: InverseDynamicsResult) -> Iterator[Float64MultiArray]:
        """
        Yield legs/effort_command for each row: Gamma_1..Gamma_6 [N].

        One layout dimension labelled ``legs`` (size 6), as ros2_control's
        forward_command_controller expects.
        """
        msg = self._effort_command
        for forces in _rows(result.forces):
            msg.data = forces
            yield msg

    def motor_states(
        self, stamps_ns: np.ndarray, result: InverseDynamicsResult
    ) -> Iterator[JointState]:
        """
        Yield motors/feedforward for each row: the setpoint stamp (that of legs/feedforward).

        ``name`` = the motor names, ``position`` = motor angle theta_m [rad], ``velocity`` =
        omega_m [rad/s], ``effort`` = motor torque tau_m [N m] (docs/drive.md), motors 1..6.
        """
        return _fill_joint_states(
            self._motor_state, stamps_ns, result.motor_positions, result.motor_velocities,
            result.motor_torques,
        )

    def motor_effort_commands(self, result: InverseDynamicsResult) -> Iterator[Float64MultiArray]:
        """Yield motors/effort_command for each row: tau_1..tau_6 [N m] (dimension ``motors``)."""
        msg = self._motor_effort
        for tau in _rows(result.motor_torques):
            msg.data = tau
            yield msg

    def motor_current_commands(
        self, result: InverseDynamicsResult
    ) -> Iterator[Float64MultiArray]:
        """Yield motors/current_command for each row: i_1..i_6 = tau / K_t [A] (``motors``)."""
        msg = self._motor_current
        for current in _rows(result.motor_currents):
            msg.data = current
            yield msg


def joint_trajectory(
    answer: TrajectoryAnswer, names: Sequence[str], space: str
) -> JointTrajectory:
    """
    Return the JointTrajectory of one answered MultiDOFJointTrajectory, for the given ``space``.

    ``header.stamp`` = the input's header stamp (zero stays zero: joint_trajectory_controller's
    "start now"), ``joint_names`` = ``names``, one point per input point with its
    ``time_from_start``. ``space='legs'``: positions = l_i [m], velocities = dl_i/dt [m/s],
    accelerations = d2l_i/dt2 [m/s^2], effort = Gamma_i [N]; ``space='motors'``: theta_m [rad],
    omega_m [rad/s], alpha_m [rad/s^2], tau_m [N m] (with the mounting signs and zero offsets).
    """
    r = answer.result
    if space == 'legs':
        columns = (r.lengths, r.rates, r.accelerations, r.forces)
    elif space == 'motors':
        columns = (r.motor_positions, r.motor_velocities, answer.motor_accelerations,
                   r.motor_torques)
    else:
        raise ValueError(f"space must be 'legs' or 'motors', got {space!r}")
    msg = JointTrajectory()
    msg.header.stamp = ns_to_stamp(answer.header_stamp_ns)
    msg.joint_names = list(names)
    rows = zip(answer.times_from_start_ns.tolist(), *(_rows(c) for c in columns))
    for tfs_ns, p, v, a, e in rows:
        msg.points.append(JointTrajectoryPoint(
            positions=p, velocities=v, accelerations=a, effort=e,
            time_from_start=ns_to_duration(tfs_ns),
        ))
    return msg


def joint_state(
    stamp_ns: int,
    frame_id: str,
    names: Sequence[str],
    lengths: np.ndarray,
    rates: np.ndarray,
    forces: np.ndarray,
) -> JointState:
    """Return one legs/feedforward message (the six values of each of l_i, dl_i/dt, Gamma_i)."""
    row = SimpleNamespace(  # the three fields joint_states() reads, as a one-row result
        lengths=np.reshape(lengths, (1, 6)),
        rates=np.reshape(rates, (1, 6)),
        forces=np.reshape(forces, (1, 6)),
    )
    (msg,) = OutputMessages(frame_id, names).joint_states(np.array([stamp_ns]), row)
    return msg


def effort_command(forces: np.ndarray) -> Float64MultiArray:
    """Return one legs/effort_command message of the six forces Gamma_i [N], legs 1..6."""
    row = SimpleNamespace(forces=np.reshape(forces, (1, 6)))  # the field effort_commands() reads
    (msg,) = OutputMessages('', ()).effort_commands(row)
    return msg


def diagnostic_array(
    stamp_ns: int,
    statuses: Iterable[Tuple[str, Union[bytes, int], str, str, Sequence[Tuple[str, str]]]],
) -> DiagnosticArray:
    """
    Return the /diagnostics message of ``(name, level, message, hardware_id, key/values)`` tuples.

    ``level``: DiagnosticStatus.OK / WARN / ERROR / STALE (bytes) or the same as an int 0..3 (the
    pure statistics report ints).
    """
    msg = DiagnosticArray()
    msg.header.stamp = ns_to_stamp(stamp_ns)
    for name, level, message, hardware_id, values in statuses:
        msg.status.append(
            DiagnosticStatus(
                level=level if isinstance(level, bytes) else bytes([int(level)]),
                name=name,
                message=message,
                hardware_id=hardware_id,
                values=[KeyValue(key=str(k), value=str(v)) for k, v in values],
            )
        )
    return msg


def _v3(x: Sequence[float]) -> Vector3:
    return Vector3(x=float(x[0]), y=float(x[1]), z=float(x[2]))


def _q4(q: Sequence[float]) -> Quaternion:
    return Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))


def setpoint_messages(
    setpoint: Setpoint, frame_id: str
) -> Tuple[PoseStamped, TwistStamped, AccelStamped]:
    """
    Return the three stamped messages of a setpoint (the inverse of ``part_values``).

    Header: the setpoint stamp and ``frame_id``; pose = (p_C, q), twist = (v_C, omega_p), accel =
    (a_C, alpha_p), in :data:`~stewart_dynamics.feedforward.setpoints.LAYOUT` order.
    """
    v = setpoint.values
    pose, twist, accel = PoseStamped(), TwistStamped(), AccelStamped()
    for msg in (pose, twist, accel):
        msg.header.stamp = ns_to_stamp(setpoint.stamp_ns)
        msg.header.frame_id = frame_id
    pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = map(float, v[0:3])
    pose.pose.orientation = _q4(v[3:7])
    twist.twist.linear, twist.twist.angular = _v3(v[7:10]), _v3(v[10:13])
    accel.accel.linear, accel.accel.angular = _v3(v[13:16]), _v3(v[16:19])
    return pose, twist, accel


def trajectory_message(
    setpoints: Iterable[Setpoint], frame_id: str, start_ns: int, joint_name: str = 'platform'
) -> MultiDOFJointTrajectory:
    """
    Return a MultiDOFJointTrajectory of the platform DOF (the inverse of trajectory_setpoints).

    ``header.stamp`` = ``start_ns`` [ns], ``header.frame_id`` = ``frame_id``; point k has
    ``time_from_start = setpoint.stamp_ns - start_ns``, one transform (p_C, q), one velocity twist
    and one acceleration twist.
    """
    msg = MultiDOFJointTrajectory()
    msg.header.stamp, msg.header.frame_id = ns_to_stamp(start_ns), frame_id
    msg.joint_names = [joint_name]
    for sp in setpoints:
        v = sp.values
        point = MultiDOFJointTrajectoryPoint()
        point.transforms = [Transform(translation=_v3(v[0:3]), rotation=_q4(v[3:7]))]
        point.velocities = [Twist(linear=_v3(v[7:10]), angular=_v3(v[10:13]))]
        point.accelerations = [Twist(linear=_v3(v[13:16]), angular=_v3(v[16:19]))]
        point.time_from_start = ns_to_duration(sp.stamp_ns - start_ns)
        msg.points.append(point)
    return msg

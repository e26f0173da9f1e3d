"""ROS message <-> NumPy conversions of the feedforward node (the only module besides the node that imports
message types).

Frames and units: every setpoint is in the base frame R_b (frame id ``base_frame``), SI units; quaternions
(x, y, z, w). A stamp is handled as an integer number of nanoseconds (``sec * 10**9 + nanosec``), so that
equal stamps compare equal exactly.

Inputs: :func:`setpoint_from_messages` (PoseStamped + TwistStamped + AccelStamped of one stamp) and
:func:`setpoints_from_trajectory` (MultiDOFJointTrajectory, one setpoint per point). Outputs:
:func:`joint_state` (legs/feedforward), :func:`effort_command` (legs/effort_command),
:func:`diagnostic_array` (/diagnostics). The inverse conversions (:func:`setpoint_messages`,
:func:`trajectory_message`) build inputs for tests and tools.
"""

from __future__ import annotations

from typing import Iterable, List, Sequence, Tuple, Union

import numpy as np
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
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from stewart_dynamics.feedforward.checks import REJECT_MALFORMED, Setpoint, SetpointRejected

__all__ = [
    'NS_PER_S',
    'STAMP_LIMIT_NS',
    'stamp_representable',
    'stamp_to_ns',
    'ns_to_stamp',
    'duration_to_ns',
    'ns_to_duration',
    'setpoint_from_messages',
    'setpoints_from_trajectory',
    'setpoint_messages',
    'trajectory_message',
    'joint_state',
    'effort_command',
    'diagnostic_array',
]

NS_PER_S = 1_000_000_000
#: builtin_interfaces/Time holds ``int32 sec``: stamps [ns] at or beyond this cannot be published.
STAMP_LIMIT_NS = 2**31 * NS_PER_S


def stamp_representable(stamp_ns: int) -> bool:
    """Whether ``stamp_ns`` fits a builtin_interfaces/Time (0 <= sec < 2**31)."""
    return 0 <= stamp_ns < STAMP_LIMIT_NS


def stamp_to_ns(stamp: Time) -> int:
    """builtin_interfaces/Time -> integer nanoseconds."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def ns_to_stamp(stamp_ns: int) -> Time:
    """Integer nanoseconds (>= 0) -> builtin_interfaces/Time."""
    sec, nanosec = divmod(int(stamp_ns), NS_PER_S)
    return Time(sec=sec, nanosec=nanosec)


def duration_to_ns(duration: Duration) -> int:
    """builtin_interfaces/Duration -> integer nanoseconds (may be negative)."""
    return int(duration.sec) * NS_PER_S + int(duration.nanosec)


def ns_to_duration(duration_ns: int) -> Duration:
    """Integer nanoseconds -> builtin_interfaces/Duration (nanosec in [0, 1e9), sec may be negative)."""
    sec, nanosec = divmod(int(duration_ns), NS_PER_S)
    return Duration(sec=sec, nanosec=nanosec)


def _vec(v: Vector3) -> np.ndarray:
    return np.array((v.x, v.y, v.z), dtype=float)


def _quat(q: Quaternion) -> np.ndarray:
    return np.array((q.x, q.y, q.z, q.w), dtype=float)


def setpoint_from_messages(
    pose: PoseStamped, twist: TwistStamped, accel: AccelStamped
) -> Setpoint:
    """One setpoint from the three messages of one stamp (the stamp is taken from ``pose``).

    pose.pose.position -> C in R_b [m]; pose.pose.orientation -> q (x, y, z, w) of R_p in R_b;
    twist.twist.linear/angular -> dC/dt [m/s], omega_p [rad/s]; accel.accel.linear/angular -> d2C/dt2
    [m/s^2], d omega_p/dt [rad/s^2], all in R_b. The three frame ids are kept for :func:`check_input`.
    """
    p = pose.pose.position
    return Setpoint(
        stamp_ns=stamp_to_ns(pose.header.stamp),
        position=np.array((p.x, p.y, p.z), dtype=float),
        orientation=_quat(pose.pose.orientation),
        linear_velocity=_vec(twist.twist.linear),
        angular_velocity=_vec(twist.twist.angular),
        linear_acceleration=_vec(accel.accel.linear),
        angular_acceleration=_vec(accel.accel.angular),
        frame_ids=(pose.header.frame_id, twist.header.frame_id, accel.header.frame_id),
    )


def setpoints_from_trajectory(
    msg: MultiDOFJointTrajectory, start_ns: int
) -> List[Tuple[int, Union[Setpoint, SetpointRejected]]]:
    """The points of a MultiDOFJointTrajectory of the single platform DOF, as setpoints.

    Point k is the setpoint at stamp ``start_ns + time_from_start`` [ns]; ``start_ns`` is the header stamp
    (the caller substitutes "now" for a zero stamp, the trajectory_msgs convention). Each point must carry
    exactly one transform (translation = C [m], rotation = q), one velocity twist and one acceleration twist
    (the platform DOF), in the frame ``msg.header.frame_id``; ``joint_names`` may be empty or hold the one
    platform DOF name. A point that does not have this shape, or whose stamp does not fit a
    builtin_interfaces/Time, gives a ``malformed`` rejection instead of a setpoint (no velocity or
    acceleration is assumed to be zero). Returns ``[(stamp_ns, setpoint or
    rejection), ...]`` in message order.
    """
    out: List[Tuple[int, Union[Setpoint, SetpointRejected]]] = []
    n_joints = len(msg.joint_names)
    for k, point in enumerate(msg.points):
        stamp_ns = int(start_ns) + duration_to_ns(point.time_from_start)
        if not stamp_representable(stamp_ns):
            out.append(
                (
                    stamp_ns,
                    SetpointRejected(
                        REJECT_MALFORMED,
                        f'trajectory point {k}: stamp header.stamp + time_from_start = {stamp_ns} ns '
                        'is outside the range of builtin_interfaces/Time',
                    ),
                )
            )
            continue
        shape = (len(point.transforms), len(point.velocities), len(point.accelerations))
        if n_joints > 1 or shape != (1, 1, 1):
            out.append(
                (
                    stamp_ns,
                    SetpointRejected(
                        REJECT_MALFORMED,
                        f'trajectory point {k} has (transforms, velocities, accelerations) = {shape} for '
                        f'{n_joints} joint name(s); exactly one of each (the platform DOF) is required',
                    ),
                )
            )
            continue
        t, v, a = point.transforms[0], point.velocities[0], point.accelerations[0]
        out.append(
            (
                stamp_ns,
                Setpoint(
                    stamp_ns=stamp_ns,
                    position=_vec(t.translation),
                    orientation=_quat(t.rotation),
                    linear_velocity=_vec(v.linear),
                    angular_velocity=_vec(v.angular),
                    linear_acceleration=_vec(a.linear),
                    angular_acceleration=_vec(a.angular),
                    frame_ids=(msg.header.frame_id,),
                ),
            )
        )
    return out


def _v3(x: Sequence[float]) -> Vector3:
    return Vector3(x=float(x[0]), y=float(x[1]), z=float(x[2]))


def _q4(q: Sequence[float]) -> Quaternion:
    return Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3]))


def setpoint_messages(
    setpoint: Setpoint, frame_id: str
) -> Tuple[PoseStamped, TwistStamped, AccelStamped]:
    """The three stamped messages of a setpoint (inverse of :func:`setpoint_from_messages`)."""
    stamp = ns_to_stamp(setpoint.stamp_ns)
    pose = PoseStamped()
    pose.header.stamp, pose.header.frame_id = stamp, frame_id
    pos = setpoint.position
    pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (
        float(pos[0]),
        float(pos[1]),
        float(pos[2]),
    )
    pose.pose.orientation = _q4(setpoint.orientation)
    twist = TwistStamped()
    twist.header.stamp, twist.header.frame_id = stamp, frame_id
    twist.twist.linear, twist.twist.angular = (
        _v3(setpoint.linear_velocity),
        _v3(setpoint.angular_velocity),
    )
    accel = AccelStamped()
    accel.header.stamp, accel.header.frame_id = stamp, frame_id
    accel.accel.linear = _v3(setpoint.linear_acceleration)
    accel.accel.angular = _v3(setpoint.angular_acceleration)
    return pose, twist, accel


def trajectory_message(
    setpoints: Iterable[Setpoint], frame_id: str, start_ns: int, joint_name: str = 'platform'
) -> MultiDOFJointTrajectory:
    """A MultiDOFJointTrajectory of the platform DOF: header.stamp = ``start_ns``, point k at
    ``time_from_start = setpoint.stamp_ns - start_ns`` (inverse of :func:`setpoints_from_trajectory`)."""
    msg = MultiDOFJointTrajectory()
    msg.header.stamp, msg.header.frame_id = ns_to_stamp(start_ns), frame_id
    msg.joint_names = [joint_name]
    for sp in setpoints:
        point = MultiDOFJointTrajectoryPoint()
        point.transforms = [Transform(translation=_v3(sp.position), rotation=_q4(sp.orientation))]
        point.velocities = [
            Twist(linear=_v3(sp.linear_velocity), angular=_v3(sp.angular_velocity))
        ]
        point.accelerations = [
            Twist(linear=_v3(sp.linear_acceleration), angular=_v3(sp.angular_acceleration))
        ]
        point.time_from_start = ns_to_duration(sp.stamp_ns - start_ns)
        msg.points.append(point)
    return msg


def joint_state(
    stamp_ns: int,
    frame_id: str,
    names: Sequence[str],
    lengths: np.ndarray,
    rates: np.ndarray,
    forces: np.ndarray,
) -> JointState:
    """legs/feedforward: name = joint names, position = l_i [m], velocity = dl_i/dt [m/s],
    effort = Gamma_i [N] (> 0 extends the leg), legs 1..6; header = (setpoint stamp, base frame)."""
    msg = JointState()
    msg.header.stamp, msg.header.frame_id = ns_to_stamp(stamp_ns), frame_id
    msg.name = list(names)
    msg.position = np.asarray(lengths, dtype=float).reshape(-1).tolist()
    msg.velocity = np.asarray(rates, dtype=float).reshape(-1).tolist()
    msg.effort = np.asarray(forces, dtype=float).reshape(-1).tolist()
    return msg


def effort_command(forces: np.ndarray) -> Float64MultiArray:
    """legs/effort_command: the six forces Gamma_i [N], legs 1..6, as ros2_control's
    forward_command_controller expects (one dimension labelled "legs")."""
    data = np.asarray(forces, dtype=float).reshape(-1).tolist()
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label='legs', size=len(data), stride=len(data))]
    msg.data = data
    return msg


def diagnostic_array(
    stamp_ns: int,
    statuses: Iterable[Tuple[str, Union[bytes, int], str, str, Sequence[Tuple[str, str]]]],
) -> DiagnosticArray:
    """/diagnostics message from ``(name, level, message, hardware_id, [(key, value), ...])`` tuples;
    ``level`` is DiagnosticStatus.OK / WARN / ERROR / STALE (bytes) or the same as an int 0..3."""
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

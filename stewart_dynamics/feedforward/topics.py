"""
The one table of the ROS graph: the node names, every topic's name, type and direction (no ROS).

The feedforward node :data:`FEEDFORWARD_NODE` and the plant node :data:`PLANT_NODE`, their
topics, ``/diagnostics`` and ``/clock``.

Names are relative (``platform/pose_setpoint``): the node resolves them in its namespace and with
its remappings; bags store absolute names, which :func:`absolute` builds for a namespace (``''`` is
the root namespace: ``/platform/pose_setpoint``; ``'/hexapod'`` gives
``/hexapod/platform/pose_setpoint``). Types are ROS 2 type names
(``geometry_msgs/msg/PoseStamped``) as bags record them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Tuple

__all__ = [
    'FEEDFORWARD_NODE',
    'PLANT_NODE',
    'Topic',
    'POSE',
    'TWIST',
    'ACCEL',
    'TRAJECTORY',
    'JOINT_STATE',
    'EFFORT_COMMAND',
    'MOTOR_FEEDFORWARD',
    'MOTOR_EFFORT_COMMAND',
    'MOTOR_CURRENT_COMMAND',
    'SETPOINT_JOINT_STATES',
    'MARKERS',
    'ROBOT_DESCRIPTION',
    'ROBOT_STATE_OUTPUTS',
    'LEG_TRAJECTORY',
    'MOTOR_TRAJECTORY',
    'DIAGNOSTICS',
    'SETPOINT_PARTS',
    'INPUTS',
    'OUTPUTS',
    'MOTOR_OUTPUTS',
    'TRAJECTORY_OUTPUTS',
    'absolute',
    'normalize_namespace',
]


#: The feedforward node's name (its parameter file's section: ``/**/stewart_feedforward``).
FEEDFORWARD_NODE = 'stewart_feedforward'
#: The plant node's name (``stewart_sim_node``).
PLANT_NODE = 'stewart_sim'


@dataclass(frozen=True)
class Topic:
    """
    One topic of the node: relative ``name``, ROS 2 ``type`` and ``direction`` (``in`` or ``out``).

    ``part`` names the setpoint part a three-topic input carries (``pose``, ``twist``, ``accel``),
    else ``''``.
    """

    name: str
    type: str  # noqa: A003 - the ROS 2 word for it (topic name and type)
    direction: str
    part: str = ''


POSE = Topic('platform/pose_setpoint', 'geometry_msgs/msg/PoseStamped', 'in', 'pose')
TWIST = Topic('platform/twist_setpoint', 'geometry_msgs/msg/TwistStamped', 'in', 'twist')
ACCEL = Topic('platform/accel_setpoint', 'geometry_msgs/msg/AccelStamped', 'in', 'accel')
TRAJECTORY = Topic(
    'platform/trajectory_setpoint', 'trajectory_msgs/msg/MultiDOFJointTrajectory', 'in'
)
JOINT_STATE = Topic('legs/feedforward', 'sensor_msgs/msg/JointState', 'out')
EFFORT_COMMAND = Topic('legs/effort_command', 'std_msgs/msg/Float64MultiArray', 'out')
#: The drive model's outputs (docs/drive.md): motor angle, speed, torque; torque and current.
MOTOR_FEEDFORWARD = Topic('motors/feedforward', 'sensor_msgs/msg/JointState', 'out')
MOTOR_EFFORT_COMMAND = Topic('motors/effort_command', 'std_msgs/msg/Float64MultiArray', 'out')
MOTOR_CURRENT_COMMAND = Topic('motors/current_command', 'std_msgs/msg/Float64MultiArray', 'out')
#: The robot state: every URDF joint at each answered setpoint, the legs as markers,
#: and the URDF itself (in bags; live, robot_state_publisher publishes it).
SETPOINT_JOINT_STATES = Topic('setpoint/joint_states', 'sensor_msgs/msg/JointState', 'out')
MARKERS = Topic('legs/markers', 'visualization_msgs/msg/MarkerArray', 'out')
ROBOT_DESCRIPTION = Topic('robot_description', 'std_msgs/msg/String', 'out')
#: joint_trajectory_controller inputs, one message per platform/trajectory_setpoint
#: (docs/ros2_control.md):
#: leg space (l, dl/dt, d2l/dt2, Gamma) and motor space (theta, omega, alpha_m, tau).
LEG_TRAJECTORY = Topic('legs/joint_trajectory', 'trajectory_msgs/msg/JointTrajectory', 'out')
MOTOR_TRAJECTORY = Topic('motors/joint_trajectory', 'trajectory_msgs/msg/JointTrajectory', 'out')
#: Absolute by convention (every node publishes on the one /diagnostics).
DIAGNOSTICS = Topic('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', 'out')

# --- the plant node (stewart_sim_node) and the log of `stewart-dynamics simulate`
#: The motor reference the plant's drives follow: names ``actuator.joint_names``, position theta
#: [rad], velocity omega [rad/s], effort tau [N m] (the feedforward node's ``motors/feedforward``).
PLANT_COMMAND = Topic(MOTOR_FEEDFORWARD.name, MOTOR_FEEDFORWARD.type, 'in')
#: The motors as measured: theta [rad], omega [rad/s], the applied tau [N m].
MOTOR_STATES = Topic('motors/joint_states', 'sensor_msgs/msg/JointState', 'out')
#: The legs as measured: l [m], dl/dt [m/s], the actuator force at the leg tau / r [N].
LEG_STATES = Topic('legs/joint_states', 'sensor_msgs/msg/JointState', 'out')
#: The platform's true pose (R_p in R_b).
PLATFORM_POSE = Topic('platform/pose', 'geometry_msgs/msg/PoseStamped', 'out')
#: What the plant publishes (and the simulation log holds), in this order.
PLANT_OUTPUTS: Tuple[Topic, ...] = (MOTOR_STATES, LEG_STATES, PLATFORM_POSE)
#: The plant's time, with ``publish_clock`` (absolute: the one /clock of a graph).
CLOCK = Topic('/clock', 'rosgraph_msgs/msg/Clock', 'out')

__all__ += ['PLANT_COMMAND', 'MOTOR_STATES', 'LEG_STATES', 'PLATFORM_POSE', 'PLANT_OUTPUTS',
            'CLOCK']

#: The three topics of one setpoint, in part order (pose, twist, accel).
SETPOINT_PARTS: Tuple[Topic, ...] = (POSE, TWIST, ACCEL)
INPUTS: Tuple[Topic, ...] = SETPOINT_PARTS + (TRAJECTORY,)
#: The leg outputs (published by default; what a replay always writes).
OUTPUTS: Tuple[Topic, ...] = (JOINT_STATE, EFFORT_COMMAND)
#: The motor outputs, each behind its ``outputs.motor_*`` flag (default off).
MOTOR_OUTPUTS: Tuple[Topic, ...] = (
    MOTOR_FEEDFORWARD,
    MOTOR_EFFORT_COMMAND,
    MOTOR_CURRENT_COMMAND,
)
#: The robot-state outputs, behind ``outputs.setpoint_joint_states`` and ``outputs.markers``.
ROBOT_STATE_OUTPUTS: Tuple[Topic, ...] = (SETPOINT_JOINT_STATES, MARKERS)
#: The trajectory outputs, behind ``outputs.leg_trajectory`` / ``outputs.motor_trajectory``.
TRAJECTORY_OUTPUTS: Tuple[Topic, ...] = (LEG_TRAJECTORY, MOTOR_TRAJECTORY)


def normalize_namespace(namespace: str) -> str:
    """
    Return ``namespace`` as ``''`` (root) or ``'/a/b'`` (leading slash, no trailing one).

    Raises ValueError for a name with empty segments or characters ROS does not allow in names.
    """
    ns = (namespace or '').strip()
    if ns in ('', '/'):
        return ''
    parts = ns.strip('/').split('/')
    for p in parts:
        if not p or not all(c.isalnum() or c == '_' for c in p) or p[0].isdigit():
            raise ValueError(
                f"namespace '{namespace}' is not a valid ROS namespace "
                '(segments of letters, digits and _, not starting with a digit)'
            )
    return '/' + '/'.join(parts)


def absolute(topic: Topic, namespace: str = '') -> str:
    """Return the absolute name of ``topic`` in ``namespace`` (``/diagnostics`` stays absolute)."""
    if topic.name.startswith('/'):
        return topic.name
    return f'{normalize_namespace(namespace)}/{topic.name}'


def table(namespace: str = '') -> Dict[str, str]:
    """Return ``{absolute name: type}`` of the inputs and outputs in ``namespace``."""
    every = INPUTS + OUTPUTS + MOTOR_OUTPUTS + TRAJECTORY_OUTPUTS
    return {absolute(t, namespace): t.type for t in every}

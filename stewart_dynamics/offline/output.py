"""
Where a replay's outputs go: the output bag, encoded in batches, and the rule that protects inputs.

:class:`OutputWriter` encodes what each ``compute()`` publishes with the vectorised codec
(:mod:`stewart_dynamics.bags.cdr`: ``sensor_msgs/JointState``, ``std_msgs/Float64MultiArray``,
``trajectory_msgs/JointTrajectory``)
and writes the payloads as they are (:meth:`~stewart_dynamics.bags.BagWriter.write_rows`),
one row per setpoint in stamp order, so that the output bag is written as the replay goes and
nothing accumulates. The writer replaces what is at its path when it closes: every verb checks its
output first with :func:`stewart_dynamics.paths.check_output_path`.
"""

from __future__ import annotations

from typing import List, Tuple

import numpy as np

from stewart_dynamics.bags import BagWriter
from stewart_dynamics.feedforward import topics
from stewart_dynamics.feedforward.config import FeedforwardConfig
from stewart_dynamics.feedforward.pipeline import Outputs, TrajectoryAnswer

__all__ = [
    'SWITCHED_OUTPUTS',
    'SWITCHED_TRAJECTORIES',
    'output_topics',
    'OutputWriter',
]


#: The outputs a replay writes, in row order, each with its ``outputs.NAME`` switch (as the node).
SWITCHED_OUTPUTS = (
    ('joint_state', topics.JOINT_STATE),
    ('effort_command', topics.EFFORT_COMMAND),
    ('motor_feedforward', topics.MOTOR_FEEDFORWARD),
    ('motor_effort_command', topics.MOTOR_EFFORT_COMMAND),
    ('motor_current_command', topics.MOTOR_CURRENT_COMMAND),
    ('setpoint_joint_states', topics.SETPOINT_JOINT_STATES),
    ('markers', topics.MARKERS),
)
#: The trajectory outputs (one message per answered input trajectory), with their switches.
SWITCHED_TRAJECTORIES = (
    ('leg_trajectory', topics.LEG_TRAJECTORY),
    ('motor_trajectory', topics.MOTOR_TRAJECTORY),
)


def output_topics(
    config: FeedforwardConfig,
    namespace: str = '',
    motor_feedforward: bool = False,
    robot_state: bool = False,
) -> List[Tuple[str, topics.Topic]]:
    """
    Return ``[(absolute name, Topic)]`` of the outputs a replay writes, in row order.

    Every output whose ``outputs.*`` switch the configuration turns on, as the node publishes
    them: the per-setpoint rows first (legs, motors, ``setpoint/joint_states``), then
    ``legs/markers``, the trajectory outputs and ``robot_description``. The command line adds to
    the file's switches, it never removes one: ``motor_feedforward=True`` adds
    motors/feedforward, ``robot_state=True`` the three robot-state topics.
    """
    on = [t for name, t in SWITCHED_OUTPUTS + SWITCHED_TRAJECTORIES
          if getattr(config, f'publish_{name}')
          or (motor_feedforward and t is topics.MOTOR_FEEDFORWARD)
          or (robot_state and t in topics.ROBOT_STATE_OUTPUTS)]
    if robot_state:
        on.append(topics.ROBOT_DESCRIPTION)
    return [(topics.absolute(t, namespace), t) for t in on]


class OutputWriter:
    """
    Encode and write the outputs of every ``compute()`` to a :class:`BagWriter` (a callable).

    Per published setpoint, as the node publishes: ``NS/legs/feedforward`` (JointState: header
    stamp = setpoint stamp, frame_id = ``base_frame``, name = ``joint_names``, position = l_i [m],
    velocity = dl_i/dt [m/s], effort = Gamma_i [N]) if ``outputs.joint_state``,
    ``NS/legs/effort_command`` (Float64MultiArray, the six forces, one dimension ``legs``) if
    ``outputs.effort_command``, ``NS/motors/feedforward`` (JointState: the same header, name =
    ``actuator.joint_names``, position = motor angles [rad], velocity [rad/s], effort = motor
    torques [N m]) if ``outputs.motor_feedforward`` or ``motor_feedforward``,
    ``NS/motors/effort_command`` and ``NS/motors/current_command`` (dimension ``motors``: tau
    [N m], i [A]) if switched on. Log time = the setpoint stamp (0 for a negative one). The robot
    state (``robot_state``, or the switches ``outputs.setpoint_joint_states`` and
    ``outputs.markers``): ``NS/setpoint/joint_states`` (every URDF joint,
    :func:`~stewart_dynamics.model.urdf.robot_joint_positions`), ``NS/legs/markers``
    (:class:`~stewart_dynamics.feedforward.markers.LegMarkerBuilder`, at most ``markers.rate``
    per second of stamps) and, once at the first output, ``NS/robot_description``
    (std_msgs/String, the URDF of ``stewart-dynamics urdf``). :meth:`trajectory` writes the
    JointTrajectory outputs of one answered trajectory.
    """

    def __init__(
        self,
        writer: BagWriter,
        config: FeedforwardConfig,
        namespace: str = '',
        motor_feedforward: bool = False,
        robot_state: bool = False,
    ):
        from stewart_dynamics.feedforward.markers import LegMarkerBuilder

        self.writer = writer
        self.config = config
        self.topics = output_topics(config, namespace, motor_feedforward, robot_state)
        self.bytes = 0
        self._markers = LegMarkerBuilder(
            config.params, config.limits, config.marker_force_scale, config.marker_rate
        )
        self._description_due = True

    def __call__(self, outputs: Outputs) -> None:
        """Encode the rows of one ``compute()`` and write them (one row per setpoint)."""
        from stewart_dynamics.bags import cdr
        from stewart_dynamics.model.urdf import robot_joint_names, robot_joint_positions

        if not len(outputs) and not len(outputs.refused_stamps):
            return
        r = outputs.result
        p = self.config.params
        st = outputs.stamps
        motors = (('motors', 6, 6),)
        columns = []
        for name, topic in self.topics:
            if topic is topics.MARKERS:
                self._write_markers(name, outputs)
                continue
            if topic is topics.ROBOT_DESCRIPTION:
                self._write_description(name, outputs)
                continue
            if not len(outputs):
                continue
            if topic is topics.JOINT_STATE:
                data = cdr.encode_joint_state(
                    st, p.base_frame, list(p.joint_names), r.lengths, r.rates, r.forces
                )
            elif topic is topics.EFFORT_COMMAND:
                data = cdr.encode_float64_multi_array(r.forces)
            elif topic is topics.SETPOINT_JOINT_STATES:
                values = outputs.values
                empty = np.zeros((len(st), 0))
                data = cdr.encode_joint_state(
                    st, p.base_frame, robot_joint_names(p),
                    robot_joint_positions(p, values[:, 0:3], values[:, 3:7]), empty, empty,
                )
            elif topic is topics.MOTOR_FEEDFORWARD:
                data = cdr.encode_joint_state(
                    st,
                    p.base_frame,
                    list(p.actuator_joint_names),
                    r.motor_positions,
                    r.motor_velocities,
                    r.motor_torques,
                )
            elif topic is topics.MOTOR_EFFORT_COMMAND:
                data = cdr.encode_float64_multi_array(r.motor_torques, motors)
            elif topic is topics.MOTOR_CURRENT_COMMAND:
                data = cdr.encode_float64_multi_array(r.motor_currents, motors)
            else:
                continue  # a trajectory output: written by trajectory()
            self.bytes += sum(map(len, data))
            columns.append((name, data))
        if columns:
            self.writer.write_rows(np.maximum(st, 0), columns)

    def _write_markers(self, name: str, outputs: Outputs) -> None:
        from stewart_dynamics.bags import cdr
        from stewart_dynamics.feedforward import stamps
        from stewart_dynamics.feedforward.markers import fill_marker_array

        drawings = self._markers.build(outputs)
        if not drawings:
            return

        def stamp(ns: int):
            t = cdr.new_message('builtin_interfaces/msg/Time')
            t.sec, t.nanosec = stamps.split_ns(ns)
            return t

        frame = self.config.params.base_frame
        msgs = [fill_marker_array(cdr.new_message, frame, d, stamp(d.stamp_ns)) for d in drawings]
        data = cdr.encode_messages(topics.MARKERS.type, msgs)
        self.bytes += sum(map(len, data))
        times = np.maximum([d.stamp_ns for d in drawings], 0)
        self.writer.write_rows(times, [(name, data)])

    def _write_description(self, name: str, outputs: Outputs) -> None:
        from stewart_dynamics.bags import cdr
        from stewart_dynamics.model.urdf import robot_description

        if not self._description_due:
            return
        self._description_due = False
        limits = self.config.limits
        msg = cdr.new_message(topics.ROBOT_DESCRIPTION.type)
        msg.data = robot_description(
            self.config.params, (limits.leg_length_min, limits.leg_length_max),
            limits.base_max_angle,
        )
        data = cdr.encode_messages(topics.ROBOT_DESCRIPTION.type, [msg])
        first = min(int(s) for s in list(outputs.stamps) + list(outputs.refused_stamps))
        self.writer.write_rows(np.array([max(first, 0)]), [(name, data)])

    def trajectory(self, log_time: int, answer: TrajectoryAnswer) -> None:
        """
        Write the JointTrajectory outputs of one answered trajectory at ``log_time`` [ns].

        As the node publishes them on receipt: header stamp = the input's (0 stays 0), one point
        per input point with its time_from_start; legs/joint_trajectory (names ``joint_names``:
        l, dl/dt, d2l/dt2, Gamma) and motors/joint_trajectory (``actuator.joint_names``: theta,
        omega, alpha_m, tau), each if switched on.
        """
        from stewart_dynamics.bags import cdr

        p, r = self.config.params, answer.result
        for name, topic in self.topics:
            if topic is topics.LEG_TRAJECTORY:
                names = p.joint_names
                columns = (r.lengths, r.rates, r.accelerations, r.forces)
            elif topic is topics.MOTOR_TRAJECTORY:
                names = p.actuator_joint_names
                columns = (r.motor_positions, r.motor_velocities, answer.motor_accelerations,
                           r.motor_torques)
            else:
                continue
            data = cdr.encode_joint_trajectory(
                answer.header_stamp_ns, list(names), answer.times_from_start_ns, *columns
            )
            self.bytes += len(data)
            self.writer.write_raw(name, max(int(log_time), 0), data)

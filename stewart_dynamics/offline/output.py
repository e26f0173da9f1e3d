"""
Where a replay's outputs go: the output bag, encoded in batches, and the rule that protects inputs.

:class:`OutputWriter` encodes what each ``compute()`` publishes with the vectorised codec
(:mod:`stewart_dynamics.bags.cdr`: ``sensor_msgs/JointState``, ``std_msgs/Float64MultiArray``)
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
from stewart_dynamics.feedforward.pipeline import Outputs

__all__ = [
    'MOTOR_FEEDFORWARD',
    'output_topics',
    'OutputWriter',
]

#: The motors' feedforward (``sensor_msgs/JointState``: names ``actuator.joint_names``, position =
#: motor angles [rad], velocity [rad/s], effort = motor torques [N m]), written by a replay with
#: ``motor_feedforward=True``: the node's topic of the topic table.
MOTOR_FEEDFORWARD = topics.MOTOR_FEEDFORWARD


def output_topics(
    config: FeedforwardConfig,
    namespace: str = '',
    motor_feedforward: bool = False,
    robot_state: bool = False,
) -> List[Tuple[str, topics.Topic]]:
    """
    Return ``[(absolute name, Topic)]`` of the outputs a replay writes.

    The per-setpoint rows first (legs, motors, ``setpoint/joint_states``), then ``legs/markers``
    and ``robot_description``; ``robot_state`` turns on the three robot-state topics whatever
    their switches.
    """
    out = []
    if config.publish_joint_state:
        out.append((topics.absolute(topics.JOINT_STATE, namespace), topics.JOINT_STATE))
    if config.publish_effort_command:
        out.append((topics.absolute(topics.EFFORT_COMMAND, namespace), topics.EFFORT_COMMAND))
    if motor_feedforward:
        out.append((topics.absolute(MOTOR_FEEDFORWARD, namespace), MOTOR_FEEDFORWARD))
    if robot_state or config.publish_setpoint_joint_states:
        out.append((topics.absolute(topics.SETPOINT_JOINT_STATES, namespace),
                    topics.SETPOINT_JOINT_STATES))
    if robot_state or config.publish_markers:
        out.append((topics.absolute(topics.MARKERS, namespace), topics.MARKERS))
    if robot_state:
        out.append((topics.absolute(topics.ROBOT_DESCRIPTION, namespace),
                    topics.ROBOT_DESCRIPTION))
    return out


class OutputWriter:
    """
    Encode and write the outputs of every ``compute()`` to a :class:`BagWriter` (a callable).

    Per published setpoint, as the node publishes: ``NS/legs/feedforward`` (JointState: header
    stamp = setpoint stamp, frame_id = ``base_frame``, name = ``joint_names``, position = l_i [m],
    velocity = dl_i/dt [m/s], effort = Gamma_i [N]) if ``outputs.joint_state``,
    ``NS/legs/effort_command`` (Float64MultiArray, the six forces, one dimension ``legs``) if
    ``outputs.effort_command``, and with ``motor_feedforward`` ``NS/motors/feedforward``
    (JointState: the same header, name = ``actuator.joint_names``, position = motor angles [rad],
    velocity [rad/s], effort = motor torques [N m]). Log time = the setpoint stamp (0 for a
    negative one). The robot state (``robot_state``, or the switches
    ``outputs.setpoint_joint_states`` and ``outputs.markers``): ``NS/setpoint/joint_states``
    (every URDF joint, :func:`~stewart_dynamics.model.urdf.robot_joint_positions`),
    ``NS/legs/markers`` (:class:`~stewart_dynamics.feedforward.markers.LegMarkerBuilder`, at most
    ``markers.rate`` per second of stamps) and, once at the first output, ``NS/robot_description``
    (std_msgs/String, the URDF of ``stewart-dynamics urdf``).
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
            else:
                data = cdr.encode_joint_state(
                    st,
                    p.base_frame,
                    list(p.actuator_joint_names),
                    r.motor_positions,
                    r.motor_velocities,
                    r.motor_torques,
                )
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

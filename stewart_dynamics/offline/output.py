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
    config: FeedforwardConfig, namespace: str = '', motor_feedforward: bool = False
) -> List[Tuple[str, topics.Topic]]:
    """Return ``[(absolute name, Topic)]`` of the outputs a replay writes, in row order."""
    out = []
    if config.publish_joint_state:
        out.append((topics.absolute(topics.JOINT_STATE, namespace), topics.JOINT_STATE))
    if config.publish_effort_command:
        out.append((topics.absolute(topics.EFFORT_COMMAND, namespace), topics.EFFORT_COMMAND))
    if motor_feedforward:
        out.append((topics.absolute(MOTOR_FEEDFORWARD, namespace), MOTOR_FEEDFORWARD))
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
    negative one).
    """

    def __init__(
        self,
        writer: BagWriter,
        config: FeedforwardConfig,
        namespace: str = '',
        motor_feedforward: bool = False,
    ):
        self.writer = writer
        self.config = config
        self.topics = output_topics(config, namespace, motor_feedforward)
        self.bytes = 0

    def __call__(self, outputs: Outputs) -> None:
        """Encode the rows of one ``compute()`` and write them (one row per setpoint)."""
        from stewart_dynamics.bags import cdr

        if not len(outputs):
            return
        r = outputs.result
        p = self.config.params
        st = outputs.stamps
        columns = []
        for name, topic in self.topics:
            if topic is topics.JOINT_STATE:
                data = cdr.encode_joint_state(
                    st, p.base_frame, list(p.joint_names), r.lengths, r.rates, r.forces
                )
            elif topic is topics.EFFORT_COMMAND:
                data = cdr.encode_float64_multi_array(r.forces)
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
        self.writer.write_rows(np.maximum(st, 0), columns)

"""
Setpoint bags: a setpoint batch written as the node's input messages (atomic, bounded memory).

The three setpoint topics (``PoseStamped``, ``TwistStamped``, ``AccelStamped``) or
``MultiDOFJointTrajectory`` messages of the topic table, in the base frame named by the batch's
``frame_id`` (SI units: m, rad, m/s, rad/s, m/s^2, rad/s^2), encoded with the vectorised codec.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Iterable

from stewart_dynamics.bags.messages import topic_map
from stewart_dynamics.bags.writer import BagWriter
from stewart_dynamics.feedforward import topics

__all__ = ['write_setpoint_bag', 'write_setpoint_blocks']


def write_setpoint_bag(
    output: Path, batch: Any, message: str = 'three-topics', points_per_message: int = 100
) -> Path:
    """
    Write a setpoint batch as a bag: the three setpoint topics, or trajectory messages.

    ``message``: ``three-topics`` (PoseStamped, TwistStamped, AccelStamped per setpoint) or
    ``trajectory`` (MultiDOFJointTrajectory of ``points_per_message`` points).
    """
    return write_setpoint_blocks(output, [batch], message, points_per_message)


def write_setpoint_blocks(
    output: Path,
    blocks: Iterable[Any],
    message: str = 'three-topics',
    points_per_message: int = 100,
    namespace: str = '',
) -> Path:
    """
    Write consecutive setpoint batches as one bag, block by block (atomic, bounded memory).

    The messages are those of :func:`write_setpoint_bag`, encoded with the vectorised codec: per
    setpoint a PoseStamped, TwistStamped and AccelStamped with its stamp (log time = stamp), or
    MultiDOFJointTrajectory messages of ``points_per_message`` points (header stamp = the first
    point's stamp = log time, ``time_from_start`` the offset of each point, one DOF ``platform``);
    a message never spans two blocks unless blocks are multiples of ``points_per_message``
    (:func:`~stewart_dynamics.trajectories.paper.paper_trajectory_blocks` with such a block).
    """
    from stewart_dynamics.bags import cdr

    table = (topics.TRAJECTORY,) if message == 'trajectory' else topics.SETPOINT_PARTS
    names = [topics.absolute(t, namespace) for t in table]
    with BagWriter(output, topic_map(table, namespace)) as w:
        for b in blocks:
            if message != 'trajectory':
                st, f = b.stamps, b.frame_id
                w.write_rows(
                    st,
                    [
                        (names[0], cdr.encode_pose_stamped(st, f, b.position, b.orientation)),
                        (names[1], cdr.encode_twist_stamped(
                            st, f, b.linear_velocity, b.angular_velocity)),
                        (names[2], cdr.encode_accel_stamped(
                            st, f, b.linear_acceleration, b.angular_acceleration)),
                    ],
                )  # fmt: skip
                continue
            p = points_per_message
            full = len(b) // p * p
            for lo, hi, k in ((0, full, p), (full, len(b), len(b) - full)):
                if hi <= lo:
                    continue
                st = b.stamps[lo:hi].reshape(-1, k)
                v = b.values[lo:hi].reshape(-1, k, 19)
                data = cdr.encode_multidof_joint_trajectory(
                    st[:, 0], b.frame_id, ['platform'], st - st[:, :1],
                    v[:, :, 0:7], v[:, :, 7:13], v[:, :, 13:19],
                )  # fmt: skip
                w.write_batch(names[0], st[:, 0], data)
    return w.path

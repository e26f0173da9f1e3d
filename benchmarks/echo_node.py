#!/usr/bin/env python3
"""
Baseline node of the node benchmark: same interface as ``stewart_feedforward``, no dynamics.

Same three setpoint subscriptions (``platform/pose_setpoint`` PoseStamped,
``platform/twist_setpoint`` TwistStamped, ``platform/accel_setpoint`` AccelStamped), same QoS
(RELIABLE, VOLATILE, KEEP_LAST ``qos.setpoint_depth``, default 1000, as the feedforward node), the
same pairing by stamp (minimal: a dict keyed by the integer stamp [ns]) and the same outputs:
``legs/feedforward`` sensor_msgs/JointState (6 names, 6 positions/velocities/efforts, header.stamp
= setpoint stamp, frame_id = base frame) and ``legs/effort_command`` std_msgs/Float64MultiArray (6
values, one "legs" dimension). The values are copied from the setpoint (no model): it measures the
cost of rclpy + DDS for this message pattern.

Run (from the repo root)::

    .venv/bin/python benchmarks/echo_node.py [--executor single|multi|events] --ros-args \
        [-p qos.setpoint_depth:=1000] [-r __node:=stewart_echo]

``--input chunks``: one trajectory_msgs/JointTrajectory on ``legs/joint_trajectory`` per
MultiDOFJointTrajectory of many points, one point per point (the node's outputs.leg_trajectory).
``--input trajectory``: subscribe to ``platform/trajectory_setpoint``
(trajectory_msgs/MultiDOFJointTrajectory, one point) instead of the three topics and echo one
JointState + Float64MultiArray per message. ``--mimic-entities``: the executor entities of the
feedforward node (see --help), to tell its model and pipeline from its wait sets.
``--executor``: SingleThreadedExecutor (default, as the feedforward node), MultiThreadedExecutor
(2 threads, the callbacks in one MutuallyExclusiveCallbackGroup, so the dict needs no lock) or
rclpy.experimental.EventsExecutor. Prints ``ready:`` once the topics
exist. Stops on SIGINT/SIGTERM.
"""

from __future__ import annotations

import argparse
import signal
import sys
from typing import Dict, List, Optional

from geometry_msgs.msg import AccelStamped, PoseStamped, TwistStamped
import rclpy
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.executors import (
    ExternalShutdownException,
    MultiThreadedExecutor,
    SingleThreadedExecutor,
)
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

NODE_NAME = 'stewart_echo'
JOINT_NAMES = [f'leg_{i}' for i in range(1, 7)]
BASE_FRAME = 'stewart_base'
NS_PER_S = 1_000_000_000
#: Partial stamps kept at most (the node's sync.queue_size default); the oldest dropped beyond.
MAX_PENDING = 100


class EchoNode(Node):
    """Pairs the three setpoint parts by stamp; publishes a JointState and a Float64MultiArray."""

    def __init__(self, mimic: bool = False, input_mode: str = 'three-topics') -> None:
        super().__init__(NODE_NAME)
        depth = int(self.declare_parameter('qos.setpoint_depth', 1000).value)
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=depth,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.VOLATILE,
        )
        self._pending: Dict[int, List[Optional[object]]] = {}
        self.published = 0
        self.dropped = 0
        kw, pub_kw = {}, {}
        if mimic:  # no event handler in the wait set, as in the feedforward node
            kw = {'event_callbacks': SubscriptionEventCallbacks(use_default_callbacks=False)}
            pub_kw = {'event_callbacks': PublisherEventCallbacks(use_default_callbacks=False)}
        self._js_pub = self.create_publisher(JointState, 'legs/feedforward', qos, **pub_kw)
        self._ec_pub = self.create_publisher(
            Float64MultiArray, 'legs/effort_command', qos, **pub_kw
        )
        if mimic:  # the feedforward node's other entities (callbacks that do nothing)
            from diagnostic_msgs.msg import DiagnosticArray
            from trajectory_msgs.msg import MultiDOFJointTrajectory

            self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10, **pub_kw)
            if input_mode == 'three-topics':
                self._traj_sub = self.create_subscription(
                    MultiDOFJointTrajectory,
                    'platform/trajectory_setpoint',
                    lambda m: None,
                    qos,
                    **kw,
                )
            self._timer = self.create_timer(1.0, lambda: None)
        if input_mode == 'chunks':
            from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory

            self._jt_pub = self.create_publisher(
                JointTrajectory, 'legs/joint_trajectory', qos, **pub_kw
            )
            self._traj_sub = self.create_subscription(
                MultiDOFJointTrajectory,
                'platform/trajectory_setpoint',
                self._on_chunk,
                qos,
                **kw,
            )
            parts = None
        elif input_mode == 'trajectory':
            from trajectory_msgs.msg import MultiDOFJointTrajectory

            self._traj_sub = self.create_subscription(
                MultiDOFJointTrajectory,
                'platform/trajectory_setpoint',
                self._on_trajectory,
                qos,
                **kw,
            )
            parts = (
                [(lambda m: None)] * 3 if mimic else None
            )  # mimic: the three part topics, callbacks empty
        else:
            parts = [
                lambda m: self._on_part(0, m),
                lambda m: self._on_part(1, m),
                lambda m: self._on_part(2, m),
            ]
        self._subs = (
            []
            if parts is None
            else [
                self.create_subscription(
                    PoseStamped, 'platform/pose_setpoint', parts[0], qos, **kw
                ),
                self.create_subscription(
                    TwistStamped, 'platform/twist_setpoint', parts[1], qos, **kw
                ),
                self.create_subscription(
                    AccelStamped, 'platform/accel_setpoint', parts[2], qos, **kw
                ),
            ]
        )
        self.get_logger().info(f'ready: echo baseline, input {input_mode}, qos depth {depth}')

    def _on_trajectory(self, msg) -> None:
        """One MultiDOFJointTrajectory (one point) -> one JointState + one Float64MultiArray."""
        if len(msg.points) != 1:
            self.dropped += 1
            return
        pt = msg.points[0]
        if len(pt.transforms) != 1 or len(pt.velocities) != 1 or len(pt.accelerations) != 1:
            self.dropped += 1
            return
        self._publish(
            msg.header.stamp,
            pt.transforms[0].translation,
            pt.velocities[0].linear,
            pt.accelerations[0].linear,
        )

    def _on_chunk(self, msg) -> None:
        """Answer a trajectory chunk with one JointTrajectory (legs/joint_trajectory)."""
        from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

        out = JointTrajectory()
        out.header.stamp = msg.header.stamp
        out.joint_names = JOINT_NAMES
        for pt in msg.points:
            p, v, a = (pt.transforms[0].translation, pt.velocities[0].linear,
                       pt.accelerations[0].linear)
            out.points.append(JointTrajectoryPoint(
                positions=[p.x, p.y, p.z, p.x, p.y, p.z],
                velocities=[v.x, v.y, v.z, v.x, v.y, v.z],
                accelerations=[a.x, a.y, a.z, a.x, a.y, a.z],
                effort=[a.x, a.y, a.z, a.x, a.y, a.z],
                time_from_start=pt.time_from_start,
            ))
        self._jt_pub.publish(out)
        self.published += 1

    def _on_part(self, index: int, msg) -> None:
        stamp = msg.header.stamp
        key = stamp.sec * NS_PER_S + stamp.nanosec
        parts = self._pending.get(key)
        if parts is None:
            parts = self._pending[key] = [None, None, None]
            if len(self._pending) > MAX_PENDING:
                del self._pending[min(self._pending)]
                self.dropped += 1
        parts[index] = msg
        if parts[0] is None or parts[1] is None or parts[2] is None:
            return
        del self._pending[key]
        pose, twist, accel = parts
        self._publish(stamp, pose.pose.position, twist.twist.linear, accel.accel.linear)

    def _publish(self, stamp, p, v, a) -> None:
        js = JointState()
        js.header.stamp = stamp
        js.header.frame_id = BASE_FRAME
        js.name = JOINT_NAMES
        js.position = [p.x, p.y, p.z, p.x, p.y, p.z]
        js.velocity = [v.x, v.y, v.z, v.x, v.y, v.z]
        js.effort = [a.x, a.y, a.z, a.x, a.y, a.z]
        self._js_pub.publish(js)
        ec = Float64MultiArray()
        ec.layout.dim = [MultiArrayDimension(label='legs', size=6, stride=6)]
        ec.data = js.effort
        self._ec_pub.publish(ec)
        self.published += 1


def make_executor(kind: str):
    """Return the executor named ``kind``: single, multi (2 threads) or events (experimental)."""
    if kind == 'single':
        return SingleThreadedExecutor()
    if kind == 'multi':
        return MultiThreadedExecutor(num_threads=2)
    if kind == 'events':
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    raise ValueError(f'unknown executor {kind!r}')


def spin(make_node, executor_kind: str) -> int:
    """
    Build the node with ``make_node()`` (after rclpy.init) and spin it on ``executor_kind``.

    Until SIGINT/SIGTERM; always destroys the node and shuts down. Returns the exit code 0.
    """
    # SIGTERM -> same clean path as SIGINT (rclpy installs its SIGINT handler at init)
    signal.signal(signal.SIGTERM, lambda *_: signal.raise_signal(signal.SIGINT))
    node = executor = None
    try:
        node = make_node()
        executor = make_executor(executor_kind)
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def main(argv: Optional[List[str]] = None) -> int:
    argv = sys.argv if argv is None else argv
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--executor', choices=('single', 'multi', 'events'), default='single')
    ap.add_argument(
        '--mimic-entities',
        action='store_true',
        help="the feedforward node's executor entities: trajectory subscription, /diagnostics "
        'publisher, 1 Hz timer (callbacks empty), no event handlers in the wait set',
    )
    ap.add_argument(
        '--input',
        choices=('three-topics', 'trajectory', 'chunks'),
        default='three-topics',
        help='three-topics: pose+twist+accel joined by stamp (default); trajectory: one 1-point '
        'MultiDOFJointTrajectory per setpoint on platform/trajectory_setpoint; chunks: one '
        'JointTrajectory on legs/joint_trajectory per MultiDOFJointTrajectory of many points',
    )
    args = ap.parse_args(rclpy.utilities.remove_ros_args(argv)[1:])
    rclpy.init(args=argv)
    return spin(lambda: EchoNode(mimic=args.mimic_entities, input_mode=args.input), args.executor)


if __name__ == '__main__':
    sys.exit(main())

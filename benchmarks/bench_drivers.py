#!/usr/bin/env python3
"""
Setpoint drivers of the node benchmark: the setpoint topics published on absolute deadlines.

:class:`Driver` publishes pose + twist + accel per setpoint, :class:`TrajectoryDriver` one
1-point MultiDOFJointTrajectory per setpoint; both patch pre-serialised CDR templates in place
(``raw``) so that the harness costs as little CPU as possible, from their own thread.
"""

from __future__ import annotations

import math
import struct
import threading
import time
from typing import Dict

from bench_common import _qos, BASE_FRAME, NS


class Driver:
    """
    Publishers of the setpoint topic(s) and the precise publishing loop (own thread).

    ``input_mode`` ``three-topics``: pose + twist + accel per setpoint; ``trajectory``: one 1-point
    MultiDOFJointTrajectory per setpoint on platform/trajectory_setpoint (see TrajectoryDriver).
    """

    def __init__(self, context, depth: int, raw: bool = True):
        import rclpy
        from geometry_msgs.msg import AccelStamped, PoseStamped, TwistStamped

        self.node = rclpy.create_node('bench_driver', context=context)
        q = _qos(depth)
        self._init_common(raw)
        self._init_topics(PoseStamped, TwistStamped, AccelStamped, q)

    def _init_common(self, raw: bool) -> None:
        self.sent: Dict[int, int] = {}  # stamp [ns] -> monotonic ns just before the last publish
        self.last_stamp = time.time_ns()
        self.stop_event = threading.Event()
        self.count = 0
        self.raw = raw

    def _init_topics(self, PoseStamped, TwistStamped, AccelStamped, q) -> None:
        raw = self.raw
        self.pubs = [
            self.node.create_publisher(PoseStamped, 'platform/pose_setpoint', q),
            self.node.create_publisher(TwistStamped, 'platform/twist_setpoint', q),
            self.node.create_publisher(AccelStamped, 'platform/accel_setpoint', q),
        ]
        self.msgs = [PoseStamped(), TwistStamped(), AccelStamped()]
        for m in self.msgs:
            m.header.frame_id = BASE_FRAME
        if raw:  # pre-serialized CDR templates; the varying fields are patched in place
            from rclpy.serialization import serialize_message

            pose, twist, accel = self.msgs
            pose.pose.position.z, pose.pose.orientation.z, pose.pose.orientation.w = (
                101.5,
                102.5,
                103.5,
            )
            twist.twist.linear.z, twist.twist.angular.z = 104.5, 105.5
            accel.accel.linear.z, accel.accel.angular.z = 106.5, 107.5
            self.bufs = [bytearray(serialize_message(m)) for m in self.msgs]
            off = lambda b, v: b.find(struct.pack('<d', v))  # noqa: E731
            self.offsets = [
                off(self.bufs[0], 101.5),
                off(self.bufs[0], 102.5),
                off(self.bufs[0], 103.5),
                off(self.bufs[1], 104.5),
                off(self.bufs[1], 105.5),
                off(self.bufs[2], 106.5),
                off(self.bufs[2], 107.5),
            ]
            assert min(self.offsets) > 12, self.offsets

    def wait_matched(self, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if all(p.get_subscription_count() >= 1 for p in self.pubs):
                return True
            time.sleep(0.05)
        return False

    def _setpoints(self, rate: float, n: int, out: dict):
        """
        Yield ``(stamp_ns, sec, nsec, values)`` of ``n`` setpoints at ``rate`` Hz, on deadlines.

        Absolute deadlines, sleep (no busy-wait); a deadline missed by more than a period counts in
        ``out['late']``, and ``out['elapsed_ns']`` is set when the generator ends. ``values``: the
        0.5 Hz sine (10 mm heave, 0.02 rad yaw, valid near home) as z [m], the quaternion's z and
        w, v_z [m/s], omega_z [rad/s], a_z [m/s^2], alpha_z [rad/s^2].
        """
        period = NS / rate
        mono, sleep = time.monotonic_ns, time.sleep
        w = 2 * math.pi * 0.5
        A, Y = 0.01, 0.02
        stamp0 = max(time.time_ns(), self.last_stamp + NS // 1000)
        t0 = mono() + 1_000_000
        late = 0
        try:
            for k in range(n):
                if self.stop_event.is_set():
                    break
                deadline = t0 + int(k * period)
                d = deadline - mono()
                if d > 0:
                    sleep(d / NS)
                elif -d > period:
                    late += 1
                stamp_ns = stamp0 + int(k * period)
                t = (stamp_ns - stamp0) / NS
                s, c = math.sin(w * t), math.cos(w * t)
                sec, nsec = divmod(stamp_ns, NS)
                yaw = Y * s
                yield stamp_ns, sec, nsec, (
                    0.78 + A * s,
                    math.sin(yaw / 2),
                    math.cos(yaw / 2),
                    A * w * c,
                    Y * w * c,
                    -A * w * w * s,
                    -Y * w * w * s,
                )
                self.last_stamp = stamp_ns
                self.count += 1
        finally:
            out['late'] = late
            out['elapsed_ns'] = mono() - t0

    def run(self, rate: float, n: int, record: bool, out: dict) -> None:
        """Publish ``n`` setpoints at ``rate`` Hz (:meth:`_setpoints`), three messages each."""
        pose, twist, accel = self.msgs
        pp, tp, ap = self.pubs
        mono = time.monotonic_ns
        pub_max = pub_slow = 0
        sent = self.sent
        raw = self.raw
        if raw:
            bufs = self.bufs
            b0, b1, b2 = bufs
            targets = list(zip((b0, b0, b0, b1, b1, b2, b2), self.offsets))
            pack_stamp = struct.Struct('<iI').pack_into
            pack_d = struct.Struct('<d').pack_into
        for stamp_ns, sec, nsec, vals in self._setpoints(rate, n, out):
            if raw:
                for b in bufs:
                    pack_stamp(b, 4, sec, nsec)
                for (b, o), v in zip(targets, vals):
                    pack_d(b, o, v)
                t_first = mono()
                pp.publish(bytes(b0))
                tp.publish(bytes(b1))
                t_last = mono()
                ap.publish(bytes(b2))
                t_end = mono()
                if t_end - t_first > pub_max:
                    pub_max = t_end - t_first
                if t_end - t_first > 2_000_000:
                    pub_slow += 1
            else:
                for m in self.msgs:
                    m.header.stamp.sec = sec
                    m.header.stamp.nanosec = nsec
                pose.pose.position.z = vals[0]
                pose.pose.orientation.z, pose.pose.orientation.w = vals[1], vals[2]
                twist.twist.linear.z, twist.twist.angular.z = vals[3], vals[4]
                accel.accel.linear.z, accel.accel.angular.z = vals[5], vals[6]
                pp.publish(pose)
                tp.publish(twist)
                t_last = mono()
                ap.publish(accel)
            if record:
                sent[stamp_ns] = t_last
        out['pub_max_ns'], out['pub_slow'] = pub_max, pub_slow

    def destroy(self) -> None:
        self.node.destroy_node()


class TrajectoryDriver(Driver):
    """
    One trajectory_msgs/MultiDOFJointTrajectory per setpoint on ``platform/trajectory_setpoint``.

    header.stamp = setpoint stamp, frame ``stewart_base``, joint_names ['platform'], one point with
    time_from_start 0, one transform (translation = position, rotation = quaternion), one velocity
    Twist and one acceleration Twist. Same 0.5 Hz sine, same deadlines as the three-topic driver;
    latency runs from just before the single publish. ``raw``: a pre-serialized CDR template
    patched in place.
    """

    def __init__(self, context, depth: int, raw: bool = True):
        import rclpy
        from geometry_msgs.msg import Transform, Twist
        from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

        self.node = rclpy.create_node('bench_driver', context=context)
        self._init_common(raw)
        self.pubs = [
            self.node.create_publisher(
                MultiDOFJointTrajectory, 'platform/trajectory_setpoint', _qos(depth)
            )
        ]
        msg = MultiDOFJointTrajectory()
        msg.header.frame_id = BASE_FRAME
        msg.joint_names = ['platform']
        pt = MultiDOFJointTrajectoryPoint()
        tf = Transform()
        tf.rotation.w = 1.0
        pt.transforms, pt.velocities, pt.accelerations = [tf], [Twist()], [Twist()]
        msg.points = [pt]
        self.msg = msg
        if raw:
            from rclpy.serialization import serialize_message

            tf.translation.z, tf.rotation.z, tf.rotation.w = 101.5, 102.5, 103.5
            pt.velocities[0].linear.z, pt.velocities[0].angular.z = 104.5, 105.5
            pt.accelerations[0].linear.z, pt.accelerations[0].angular.z = 106.5, 107.5
            self.buf = bytearray(serialize_message(msg))
            self.offsets = [
                self.buf.find(struct.pack('<d', v))
                for v in (101.5, 102.5, 103.5, 104.5, 105.5, 106.5, 107.5)
            ]
            assert min(self.offsets) > 12, self.offsets
            tf.rotation.z, tf.rotation.w = 0.0, 1.0

    def run(self, rate: float, n: int, record: bool, out: dict) -> None:
        """Publish ``n`` setpoints at ``rate`` Hz (:meth:`_setpoints`), one message each."""
        (pub,) = self.pubs
        msg = self.msg
        tf = msg.points[0].transforms[0]
        vel, acc = msg.points[0].velocities[0], msg.points[0].accelerations[0]
        mono = time.monotonic_ns
        pub_max = pub_slow = 0
        sent = self.sent
        raw = self.raw
        if raw:
            buf, offsets = self.buf, self.offsets
            pack_stamp = struct.Struct('<iI').pack_into
            pack_d = struct.Struct('<d').pack_into
        for stamp_ns, sec, nsec, vals in self._setpoints(rate, n, out):
            if raw:
                pack_stamp(buf, 4, sec, nsec)
                for o, v in zip(offsets, vals):
                    pack_d(buf, o, v)
                data = bytes(buf)
            else:
                msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
                tf.translation.z, tf.rotation.z, tf.rotation.w = vals[0], vals[1], vals[2]
                vel.linear.z, vel.angular.z = vals[3], vals[4]
                acc.linear.z, acc.angular.z = vals[5], vals[6]
                data = msg
            t_first = mono()
            pub.publish(data)
            t_end = mono()
            if t_end - t_first > pub_max:
                pub_max = t_end - t_first
            if t_end - t_first > 2_000_000:
                pub_slow += 1
            if record:
                sent[stamp_ns] = t_first
        out['pub_max_ns'], out['pub_slow'] = pub_max, pub_slow

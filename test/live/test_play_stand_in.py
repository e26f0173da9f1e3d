"""
The streaming player against a stand-in node: published, recorded, counted as offline replay.

The stand-in is an rclpy node in this process, named and namespaced as the feedforward node, that
runs the one pipeline (feedforward/pipeline.py) on what it receives, publishes legs/feedforward
and legs/effort_command and reports its counts on /diagnostics as the node does. It checks the
player's bag side (chunks, stamps, the recording written as it comes, the tallies) end to end over
DDS where the real node cannot run; test_cli_live.py checks the real node. Bounded waits only.
"""

import os
from pathlib import Path
import threading
import time

from bad_setpoints import bad_setpoint_bag, EXPECTED_COUNTS, nonzero
import numpy as np
import pytest

from stewart_dynamics import bags
from stewart_dynamics.feedforward import stamps, topics
from stewart_dynamics.feedforward.param_file import load_config
from stewart_dynamics.feedforward.pipeline import FeedforwardPipeline
from stewart_dynamics.feedforward.setpoints import part_values
from stewart_dynamics.feedforward.topics import FEEDFORWARD_NODE as NODE_NAME
from stewart_dynamics.offline.compare import compare_bags
from stewart_dynamics.offline.replay import replay_bag

PARAMS = Path(__file__).resolve().parents[2] / 'config' / 'stewart_platform.yaml'
NS = os.environ.get('STEWART_TEST_NAMESPACE', f'/stewart_test_{os.getpid()}') + '_stand_in'


class StandIn:
    """The pipeline behind the node's topics, in its own rclpy context and thread."""

    def __init__(self, config, namespace):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        from stewart_dynamics.live.player import message_type

        self.rclpy, self.config = rclpy, config
        self.pipeline = FeedforwardPipeline(config)
        self.lock = threading.Lock()
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(NODE_NAME, namespace=namespace, context=self.context)
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=1000,
            reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
        )  # fmt: skip
        self.types = {t: message_type(t.type) for t in topics.INPUTS + topics.OUTPUTS}
        self.types[topics.DIAGNOSTICS] = message_type(topics.DIAGNOSTICS.type)
        for t in topics.INPUTS:
            self.node.create_subscription(
                self.types[t], t.name, lambda msg, t=t: self.on_input(t, msg), qos
            )
        self.js = self.node.create_publisher(
            self.types[topics.JOINT_STATE], 'legs/feedforward', qos
        )
        self.ef = self.node.create_publisher(
            self.types[topics.EFFORT_COMMAND], 'legs/effort_command', qos
        )
        self.diag = self.node.create_publisher(self.types[topics.DIAGNOSTICS], '/diagnostics', qos)
        self.name = f'{namespace}/{NODE_NAME}'
        self.node.create_timer(0.1, self.on_timer)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def on_input(self, topic, msg):
        now = time.monotonic_ns()
        with self.lock:
            self.pipeline.release(time.time_ns())  # the node's playout timer, on ROS time
            if topic.part:
                self.pipeline.add_part(
                    topic.part, stamps.to_ns(msg.header.stamp), msg.header.frame_id,
                    part_values(topic.part, msg), now,
                )  # fmt: skip
            else:
                start = stamps.to_ns(msg.header.stamp) or time.time_ns()
                self.pipeline.expire(now)
                self.pipeline.add_trajectory(msg, start, time.time_ns())
            self.publish(self.pipeline.compute())

    def publish(self, out):
        from builtin_interfaces.msg import Time

        if not len(out):
            return
        p = self.config.params
        JointState = self.types[topics.JOINT_STATE]
        Effort = self.types[topics.EFFORT_COMMAND]
        for s, length, rate, force in zip(
            out.stamps.tolist(), out.result.lengths, out.result.rates, out.result.forces
        ):
            sec, nanosec = stamps.split_ns(s)
            m = JointState()
            m.header.stamp = Time(sec=sec, nanosec=nanosec)
            m.header.frame_id = p.base_frame
            m.name = list(p.joint_names)
            m.position, m.velocity, m.effort = length.tolist(), rate.tolist(), force.tolist()
            self.js.publish(m)
            e = Effort()
            e.data = force.tolist()
            self.ef.publish(e)

    def on_timer(self):
        from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

        with self.lock:
            self.pipeline.release(time.time_ns())
            self.pipeline.expire(time.monotonic_ns())
            self.publish(self.pipeline.compute())
            _, _, values = self.pipeline.statistics.report(0.1, self.pipeline.pending_count)
        arr = self.types[topics.DIAGNOSTICS]()
        sec, nanosec = stamps.split_ns(time.time_ns())
        arr.header.stamp.sec, arr.header.stamp.nanosec = sec, nanosec
        arr.status = [DiagnosticStatus(
            name=self.name, values=[KeyValue(key=k, value=v) for k, v in values]
        )]  # fmt: skip
        self.diag.publish(arr)

    def close(self):
        self.executor.shutdown(timeout_sec=2.0)
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)
        self.thread.join(timeout=2.0)


@pytest.fixture()
def stand_in(monkeypatch):
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    node = StandIn(load_config(PARAMS), NS)
    yield node
    node.close()


def test_play_records_as_it_goes_and_counts_as_replay(tmp_path, stand_in):
    from stewart_dynamics.live.player import play

    bag, answered = bad_setpoint_bag(tmp_path / 'bad')
    out = tmp_path / 'live'
    report = play(bag, out, discovery_timeout=20.0, grace=5.0, namespace=NS)
    assert report.settled, report.text()
    assert nonzero(report.totals.counts) == EXPECTED_COUNTS, report.text()
    live = bags.read_feedforward(out)
    assert sorted(live.stamps.tolist()) == answered and report.received == len(answered)
    assert isinstance(report.sent, np.ndarray) and report.messages > 0
    assert report.duplicates == [] and report.unexpected == []
    # latency from the last message carrying a stamp: a copy re-sent after the answer (the bag's
    # duplicates) gives a negative one, as the player always counted
    assert report.latencies_ns.size == len(answered) and np.median(report.latencies_ns) > 0
    replay_bag(bag, PARAMS, tmp_path / 'offline')
    res = compare_bags(out, tmp_path / 'offline', rtol=1e-12, atol=1e-15)
    assert res.ok, res

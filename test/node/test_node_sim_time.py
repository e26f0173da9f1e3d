"""
DDS tests of the node under use_sim_time: the playout follows /clock; a clock jump back resets.

The test publishes /clock itself (rosgraph_msgs/Clock, from a thread, every 10 ms, the time the
test sets: a paused simulation between two steps). ``sync.restart_threshold`` is large (1000 s) so
that only the clock jump, not a stream restart, can explain an answered setpoint after the jump.
Every wait is bounded; ROS_DOMAIN_ID is isolated by conftest.py.
"""

import threading

from node_helpers import make_setpoint, running_node
import pytest

MS = 1_000_000
S = 10**9


class SimClock:
    """Publish /clock = :attr:`ns` every 10 ms from a thread until :meth:`stop`."""

    def __init__(self, client, ns):
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        from stewart_dynamics.node.messages import ns_to_stamp

        self.ns = ns
        self._pub = client.node.create_publisher(
            Clock, '/clock', QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
        )
        self._stop = threading.Event()

        def run():
            while not self._stop.wait(0.01):
                self._pub.publish(Clock(clock=ns_to_stamp(self.ns)))

        self._thread = threading.Thread(target=run, daemon=True)
        self._thread.start()

    def stop(self):
        self._stop.set()
        self._thread.join(timeout=2.0)


@pytest.fixture(scope='module')
def system():
    with running_node('use_sim_time:=true', 'sync.restart_threshold:=1000.0') as (node, client):
        clock = SimClock(client, 100 * S)
        try:
            client.wait_for(lambda: clock._pub.get_subscription_count() >= 1, what='/clock')
            client.spin_for(0.3)
            yield node, client, clock
        finally:
            clock.stop()


def _advance_for_diagnostics(client, clock, predicate, what):
    """Step the simulated time 1.1 s at a time (the diagnostics timer is on ROS time too)."""
    for _ in range(20):
        clock.ns += 1100 * MS
        client.spin_for(0.1)
        d = client.latest_diagnostics()
        if d is not None and predicate(d):
            return d
    raise AssertionError(f'no diagnostics with {what}: {client.latest_diagnostics()}')


def test_trajectory_points_follow_the_simulated_clock(system):
    """Points at +200, +250.5 and +300 ms: each leaves when the clock reaches it, not before."""
    _, client, clock = system
    start = clock.ns
    due = [start + 200 * MS, start + 250 * MS + MS // 2, start + 300 * MS]
    sps = [make_setpoint(t, 0.2 * j) for j, t in enumerate(due)]
    client.publish_trajectory(sps, start)
    client.spin_for(0.4)  # wall time passes, simulated time does not
    assert client.joint_state_for(due[0]) is None
    clock.ns = start + 250 * MS  # the timer fires for the first point
    client.wait_joint_states([due[0]])
    client.spin_for(0.2)
    assert client.joint_state_for(due[1]) is None  # 0.5 ms ahead of the clock: held
    clock.ns = due[1]
    client.wait_joint_states([due[1]])
    client.spin_for(0.2)
    assert client.joint_state_for(due[2]) is None
    clock.ns = due[2]
    client.wait_joint_states([due[2]])


@pytest.mark.parametrize('jump', ['far', 'two_seconds'])
def test_a_clock_jump_back_starts_a_new_stream(system, jump):
    """
    A backward jump of /clock resets the stream: the bag loops (far back) or a 2 s jump.

    Any jump back counts, not only a long one: after the 2 s jump a setpoint 1 s older than the
    last is answered (refused as stamp_backwards without the reset; the threshold is 1000 s).
    """
    node, client, clock = system
    before = make_setpoint(clock.ns + 500 * MS, 0.1)
    client.publish_parts(before)
    client.wait_joint_states([before.stamp_ns])
    d = _advance_for_diagnostics(client, clock, lambda d: True, 'a report')
    jumps0, restarts0 = int(d['clock_jumps']), int(d['stream_restarts'])
    backwards0 = int(d['rejected.stamp_backwards'])
    if jump == 'far':
        clock.ns = 10 * S  # the bag loops: /clock goes back by more than 90 s
        again = make_setpoint(10 * S + 100 * MS, 0.2)  # far older than `before`
    else:
        clock.ns -= 2 * S
        again = make_setpoint(before.stamp_ns - S, 0.2)
    client.spin_for(0.3)
    client.publish_parts(again)
    client.wait_joint_states([again.stamp_ns])
    d = _advance_for_diagnostics(
        client, clock, lambda d: int(d['clock_jumps']) == jumps0 + 1, 'clock_jumps + 1'
    )
    assert int(d['stream_restarts']) == restarts0  # the jump, not the threshold
    assert int(d['rejected.stamp_backwards']) == backwards0
    assert node.log().count('ROS clock jumped') == jumps0 + 1  # logged once


def test_a_zero_stamp_trajectory_starts_at_the_node_clock_now(system):
    """trajectory_msgs convention: ``header.stamp`` 0 means "now" (the simulated clock here)."""
    _, client, clock = system
    start = clock.ns
    client.spin_for(0.2)  # the node has this /clock
    sps = [make_setpoint((200 + 100 * j) * MS, 0.5 + 0.2 * j) for j in range(2)]
    msg = client.publish_trajectory(sps, 0)  # time_from_start 0.2 s, 0.3 s
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (0, 0)
    client.spin_for(0.3)
    assert client.joint_state_for(start + 200 * MS) is None  # held: not yet due
    clock.ns = start + 350 * MS
    js = client.wait_joint_states([start + 200 * MS, start + 300 * MS])
    assert all(client.joint_state_for(sp.stamp_ns) is None for sp in sps)
    assert len(js[0].effort) == 6

"""
DDS tests of the node's trajectory playout and stream restarts (wall clock; sim time elsewhere).

One node subprocess for the module. Trajectory points are planned against the wall clock (the
node's ROS time without use_sim_time); each output is time-stamped on arrival in this process (the
same clock) and compared with its point's time: never more than 5 ms early on legs/feedforward and
on the unstamped legs/effort_command. Every wait is bounded; ROS_DOMAIN_ID is isolated by
conftest.py.
"""

import threading
import time

from node_helpers import core_result, make_setpoint, NODE_NAME, PARAMS_FILE, running_node
import numpy as np
import pytest

MS = 1_000_000
S = 10**9
#: A point must not leave the node earlier than this before its time [ns] (the issue's bound).
EARLY_NS = 5 * MS
#: Bound of the lateness of a timed point [ns]: "a few ms", with margin for a loaded 2-core box.
LATE_NS = 60 * MS


@pytest.fixture(scope='module')
def model():
    from stewart_dynamics import PlatformModel, PlatformParameters

    return PlatformModel(PlatformParameters.from_yaml(PARAMS_FILE, NODE_NAME))


class Arrivals:
    """Receive times [ns, wall clock] of every JointState (with its stamp) and effort command."""

    def __init__(self, client):
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray
        from stewart_dynamics.feedforward.stamps import to_ns

        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=1000,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.VOLATILE,
        )
        self.lock = threading.Lock()
        self.joint_states = []  # (receive ns, stamp ns, forces)
        self.efforts = []  # (receive ns, forces)

        def on_js(msg):
            self.joint_states.append((time.time_ns(), to_ns(msg.header.stamp), list(msg.effort)))

        def on_ef(msg):
            self.efforts.append((time.time_ns(), list(msg.data)))

        self.subs = [
            client.node.create_subscription(JointState, 'legs/feedforward', on_js, qos),
            client.node.create_subscription(Float64MultiArray, 'legs/effort_command', on_ef, qos),
        ]
        client.wait_for(
            lambda: all(s.get_publisher_count() >= 1 for s in self.subs), what='output matching'
        )
        client.spin_for(0.3)

    def mark(self):
        return len(self.joint_states), len(self.efforts)


@pytest.fixture(scope='module')
def system():
    with running_node('sync.restart_threshold:=1.0') as (node, client):
        yield node, client, Arrivals(client)


def _plan(first_ns, n, step_ns=100 * MS, k0=0.0):
    return [make_setpoint(first_ns + j * step_ns, k0 + 0.1 * j) for j in range(n)]


def _check_timing(arrivals, mark, expected):
    """Check the outputs after ``mark`` answer ``expected`` in order, none early on either."""
    js = arrivals.joint_states[mark[0]:]
    ef = arrivals.efforts[mark[1]:]
    assert [s for _, s, _ in js] == [sp.stamp_ns for sp in expected]
    assert len(ef) == len(expected)
    early_js = [s - t for t, s, _ in js]
    early_ef = [sp.stamp_ns - t for (t, _), sp in zip(ef, expected)]
    for (_, _, f_js), (_, f_ef) in zip(js, ef):
        assert f_js == f_ef  # the k-th effort command is the k-th point's
    assert max(early_js) <= EARLY_NS and max(early_ef) <= EARLY_NS, (early_js, early_ef)
    assert -min(early_js) <= LATE_NS and -min(early_ef) <= LATE_NS, (early_js, early_ef)
    return early_js, early_ef


def test_points_leave_at_their_time_on_both_outputs(system, model):
    _, client, arrivals = system
    mark = arrivals.mark()
    now = time.time_ns()
    sps = _plan(now + 300 * MS, 5)  # five points over 0.4 s
    client.publish_trajectory(sps, now)
    client.spin_for(0.15)
    assert arrivals.mark() == mark  # nothing before its time
    client.wait_for(lambda: len(arrivals.joint_states) >= mark[0] + 5, what='5 points')
    client.wait_for(lambda: len(arrivals.efforts) >= mark[1] + 5, what='5 effort commands')
    early_js, early_ef = _check_timing(arrivals, mark, sps)
    for (_, _, forces), sp in zip(arrivals.joint_states[mark[0]:], sps):
        np.testing.assert_allclose(forces, core_result(model, sp).forces[0], rtol=0, atol=1e-12)
    print(f'lateness [ms] js {[-e / MS for e in early_js]} effort {[-e / MS for e in early_ef]}')


def test_replanned_trajectories_publish_exactly_the_expected_points(system):
    """Three overlapping 1 s plans sent 0.2 s apart (the issue's case): 2 + 2 + 11 points."""
    _, client, arrivals = system
    d0 = client.counter('replaced_points')
    mark = arrivals.mark()
    t0 = time.time_ns() + 100 * MS
    plans = [_plan(t0 + k * 200 * MS + 50 * MS, 11, k0=k) for k in range(3)]
    for k, plan in enumerate(plans):
        while time.time_ns() < t0 + k * 200 * MS:
            client.spin_for(0.002)
        client.publish_trajectory(plan, t0 + k * 200 * MS)
    expected = plans[0][:2] + plans[1][:2] + plans[2]
    client.wait_for(lambda: len(arrivals.efforts) >= mark[1] + 15, timeout=10.0, what='15')
    client.spin_for(0.2)  # nothing more comes
    _check_timing(arrivals, mark, expected)
    client.wait_diagnostics(lambda d: int(d['replaced_points']) == d0 + 18, what='replaced 18')


def test_points_already_due_are_published_at_once_and_counted(system):
    _, client, arrivals = system
    late0 = client.counter('late_points')
    mark = arrivals.mark()
    now = time.time_ns()
    sps = _plan(now - 100 * MS, 3, step_ns=10 * MS)  # past, after the previous tests' points
    t_send = time.time_ns()
    client.publish_trajectory(sps, now - 100 * MS)
    client.wait_for(lambda: len(arrivals.efforts) >= mark[1] + 3, what='late points')
    js = arrivals.joint_states[mark[0]:]
    assert [s for _, s, _ in js] == [sp.stamp_ns for sp in sps]
    assert max(t for t, _, _ in js) - t_send < 500 * MS  # at once, not held
    client.wait_diagnostics(lambda d: int(d['late_points']) == late0 + 3, what='late_points')


def test_a_stamp_far_back_starts_a_new_stream(system):
    _, client, arrivals = system
    d = client.latest_diagnostics()
    restarts0, backwards0 = int(d['stream_restarts']), int(d['rejected.stamp_backwards'])
    base = time.time_ns() + 10 * S
    a = make_setpoint(base, 0.1)
    small = make_setpoint(base - 500 * MS, 0.2)  # 0.5 s back: refused
    far = make_setpoint(base - 5 * S, 0.3)  # 5 s back: a new stream
    after = make_setpoint(base - 5 * S + MS, 0.4)
    for sp in (a, small, far, after):
        client.publish_parts(sp)
        client.spin_for(0.05)
    client.wait_joint_states([a.stamp_ns, far.stamp_ns, after.stamp_ns])
    assert client.joint_state_for(small.stamp_ns) is None
    client.wait_diagnostics(
        lambda d: int(d['stream_restarts']) == restarts0 + 1
        and int(d['rejected.stamp_backwards']) == backwards0 + 3,
        what='one restart, three backward parts',
    )

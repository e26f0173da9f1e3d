"""
The node's ROS layer without DDS traffic: descriptors, docs table, messages, warnings, events.

Descriptors and the docs table from the one parameter table, the message conversions and the
polled middleware events.

The pure logic (config, statistics, pipeline) is tested in test_feedforward_config.py and
test_pipeline.py; here only what turns it into ROS objects.
"""

from pathlib import Path
from types import SimpleNamespace

from node_helpers import make_setpoint, NAMESPACE
import numpy as np
import pytest
from stewart_dynamics.feedforward import stamps
from stewart_dynamics.feedforward.config import (
    ALL_PARAMETERS,
    parameter_table_markdown,
    unknown_overrides,
)
from stewart_dynamics.feedforward.reasons import REJECT_MALFORMED, SetpointRejected
from stewart_dynamics.feedforward.setpoints import part_values, trajectory_setpoints
from stewart_dynamics.feedforward.statistics import ThrottledWarnings
from stewart_dynamics.model.model import InverseDynamicsResult
from stewart_dynamics.model.parameters import PARAMETER_SPECS
from stewart_dynamics.node import events, messages
from stewart_dynamics.node.events import EventPoll
from stewart_dynamics.node.parameters import descriptor, proposed_values

DOCS = Path(__file__).resolve().parents[2] / 'docs' / 'node.md'


def test_docs_parameter_table_matches_the_table():
    text = DOCS.read_text()
    begin = text.index('<!-- parameters:begin')
    begin = text.index('\n', begin) + 1
    end = text.index('<!-- parameters:end -->')
    assert text[begin:end] == parameter_table_markdown(), (
        'docs/node.md is out of date: regenerate the table with '
        'stewart_dynamics.feedforward.config.parameter_table_markdown()'
    )


def test_every_parameter_has_a_descriptor_with_units():
    assert {s.name for s in PARAMETER_SPECS} <= {p.name for p in ALL_PARAMETERS}
    for p in ALL_PARAMETERS:
        d = descriptor(p)
        assert d.name == p.name
        assert d.description == p.description and d.description
        assert d.read_only == p.read_only
        assert d.dynamic_typing == (p.kind in ('double', 'double_array')), p.name
        if p.kind == 'double' and (p.min_value is not None or p.max_value is not None):
            (r,) = d.floating_point_range
            assert r.from_value == (-np.inf if p.min_value is None else p.min_value)
            assert r.to_value == (np.inf if p.max_value is None else p.max_value)
        else:
            assert not d.floating_point_range
        if p.kind == 'integer':
            (r,) = d.integer_range
            assert (r.from_value, r.to_value, r.step) == (p.min_value, p.max_value, 1)
        else:
            assert not d.integer_range
        if p.length:
            assert f'exactly {p.length} elements' in d.additional_constraints
        if p.kind.startswith('double'):
            assert 'integers are accepted' in d.additional_constraints
    assert descriptor(next(p for p in ALL_PARAMETERS if p.read_only)).read_only


def test_unknown_overrides_and_proposed_values():
    from rclpy.parameter import Parameter

    names = ['piston.mas', 'use_sim_time', 'qos_overrides./x.depth', 'gravity']
    assert unknown_overrides(names) == ['piston.mas']
    current = {'piston.mass': 1.0, 'gravity': [0.0, 0.0, -9.81]}
    values, ours = proposed_values([Parameter('use_sim_time', value=True)], current)
    assert not ours and values == current
    values, ours = proposed_values(
        [Parameter('piston.mass', value=2), Parameter('gravity', Parameter.Type.NOT_SET)], current
    )
    assert ours and values == {'piston.mass': 2, 'gravity': None}
    assert current['piston.mass'] == 1.0  # not modified


def test_stamp_conversions():
    for ns in (0, 1, 999_999_999, 1_000_000_000, 1_700_000_000_123_456_789):
        assert stamps.to_ns(messages.ns_to_stamp(ns)) == ns
    for ns in (-1_500_000_000, -1, 0, 2_500_000_000):
        d = messages.ns_to_duration(ns)
        assert 0 <= d.nanosec < 10**9 and stamps.to_ns(d) == ns


def test_setpoint_messages_roundtrip():
    sp = make_setpoint(1_700_000_000_000_000_123, 0.5)
    msgs = messages.setpoint_messages(sp, 'stewart_base')
    values = ()
    for part, msg in zip(('pose', 'twist', 'accel'), msgs):
        assert stamps.to_ns(msg.header.stamp) == sp.stamp_ns
        assert msg.header.frame_id == 'stewart_base'
        values += part_values(part, msg)
    assert values == sp.values


def test_trajectory_roundtrip_and_malformed_point():
    start = 10 * 10**9
    sps = [make_setpoint(start + k * 10**7, k) for k in range(3)]
    msg = messages.trajectory_message(sps, 'stewart_base', start)
    assert msg.joint_names == ['platform']
    msg.points[1].accelerations = []
    out = trajectory_setpoints(msg, start)
    assert [s for s, _ in out] == [sp.stamp_ns for sp in sps]
    assert isinstance(out[1][1], SetpointRejected) and out[1][1].reason == REJECT_MALFORMED
    for k in (0, 2):
        assert out[k][1] == sps[k]._replace(frame_ids=('stewart_base',))
    assert trajectory_setpoints(msg, start + 5)[0][0] == start + 5


def result_of(rows):
    """Return a result whose lengths, rates, forces are f + 1, 2 f, f (other fields distinct)."""
    f = np.asarray(rows, dtype=float)
    return InverseDynamicsResult(
        f + 1, f * 2, f * 3, f, np.ones(f.shape[0]), *(f * (4 + k) for k in range(6))
    )


def test_output_messages_of_a_batch():
    f = np.arange(12.0).reshape(2, 6) - 2.5
    result = result_of(f)
    names = [f'leg_{i}' for i in range(1, 7)]
    out = messages.OutputMessages('stewart_base', names)
    # one message object, refilled per row: read each one before taking the next (as publish does)
    js = [
        (stamps.to_ns(m.header.stamp), m.header.frame_id, list(m.name))
        + (list(m.position), list(m.velocity), list(m.effort))
        for m in out.joint_states(np.array([42, 10**9 + 7]), result)
    ]
    ec = [
        (list(m.data), [(d.label, d.size, d.stride) for d in m.layout.dim])
        for m in out.effort_commands(result)
    ]
    assert [j[0] for j in js] == [42, 10**9 + 7]
    for k in range(2):
        assert js[k][1:3] == ('stewart_base', names)
        assert js[k][3:] == ((f[k] + 1).tolist(), (f[k] * 2).tolist(), f[k].tolist())
        assert ec[k] == (f[k].tolist(), [('legs', 6, 6)])


def test_single_output_messages_and_diagnostics():
    f = np.arange(6.0) - 2.5
    names = [f'leg_{i}' for i in range(1, 7)]
    js = messages.joint_state(42, 'stewart_base', names, f + 1, f * 2, f)
    assert stamps.to_ns(js.header.stamp) == 42 and js.header.frame_id == 'stewart_base'
    assert list(js.effort) == f.tolist() and list(js.position) == (f + 1).tolist()
    ec = messages.effort_command(f)
    assert list(ec.data) == f.tolist() and ec.layout.dim[0].size == 6
    statuses = [('n', b'\x01', 'm', 'hw', [('k', 1)]), ('o', 0, '', '', [])]
    arr = messages.diagnostic_array(5, statuses)
    assert arr.status[0].level == b'\x01' and arr.status[0].values[0].value == '1'
    assert arr.status[1].level == b'\x00' and stamps.to_ns(arr.header.stamp) == 5


class FakeEvent:
    """An rcl event handle: a context manager whose take_event gives the change since the last."""

    def __init__(self, changes, policy=None):
        self.changes = list(changes)
        self.policy = policy
        self.inside = False
        self.destroyed = False

    def __enter__(self):
        self.inside = True

    def __exit__(self, *exc):
        self.inside = False

    def take_event(self):
        assert self.inside, 'take_event outside the handle context'
        return SimpleNamespace(
            total_count_change=self.changes.pop(0) if self.changes else 0,
            last_policy_kind=self.policy,
        )

    def destroy_when_not_in_use(self):
        self.destroyed = True


def test_event_poll_reports_the_change_since_the_last_poll():
    pose, twist = FakeEvent([0, 3, 0]), FakeEvent([2, 0, 1])
    lost = events.MESSAGE_LOST
    poll = EventPoll([('/a/pose', True, lost, pose), ('/a/twist', True, lost, twist)])
    assert [(e.topic, e.count) for e in poll.poll()] == [('/a/twist', 2)]
    (event,) = poll.poll()
    assert (event.topic, event.kind, event.count) == ('/a/pose', events.MESSAGE_LOST, 3)
    assert event.warning() == '3 message(s) lost by the middleware on /a/pose (flood?)'
    assert [(e.topic, e.count) for e in poll.poll()] == [('/a/twist', 1)]
    assert poll.poll() == []
    poll.destroy()
    assert pose.destroyed and twist.destroyed and poll.poll() == []


def test_event_poll_warnings_are_rclpy_s():
    from rclpy.qos import QoSPolicyKind

    reliability = QoSPolicyKind.RELIABILITY.value
    poll = EventPoll(
        [
            ('/t', True, events.INCOMPATIBLE_QOS, FakeEvent([1], reliability)),
            ('/t', False, events.INCOMPATIBLE_QOS, FakeEvent([1], reliability)),
            ('/t', True, events.INCOMPATIBLE_TYPE, FakeEvent([1])),
        ]
    )
    assert [e.warning() for e in poll.poll()] == [
        "New publisher discovered on topic '/t', offering incompatible QoS. No messages will be "
        'received from it. Last incompatible policy: RELIABILITY',
        "New subscription discovered on topic '/t', requesting incompatible QoS. No messages will "
        'be sent to it. Last incompatible policy: RELIABILITY',
        "Incompatible type on topic '/t', no messages will be sent to it.",
    ]


def test_event_poll_on_real_endpoints_adds_nothing_to_the_wait_sets():
    """The poll reads rclpy's own event handles; endpoints without handlers add no waitables."""
    import rclpy
    from rclpy.qos import QoSProfile
    from std_msgs.msg import Float64MultiArray

    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = None
    try:
        node = rclpy.create_node('stewart_event_poll_test', context=context, namespace=NAMESPACE)
        waitables = len(list(node.waitables))
        qos = QoSProfile(depth=1)
        off = events.SUBSCRIPTION_EVENTS_OFF
        subs = [
            node.create_subscription(Float64MultiArray, f't{k}', print, qos, event_callbacks=off)
            for k in range(2)
        ]
        pub = node.create_publisher(
            Float64MultiArray, 'out', qos, event_callbacks=events.PUBLISHER_EVENTS_OFF
        )
        poll = EventPoll.for_endpoints(subs, [pub])
        assert len(list(node.waitables)) == waitables  # nothing added to the wait sets
        assert poll.size == 2 * 3 + 2  # lost, QoS, type per subscription; QoS, type per publisher
        assert poll.poll() == []
        poll.destroy()
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)


def test_the_node_counts_polled_losses_in_its_diagnostics():
    """A message-lost event read by the diagnostics timer becomes dropped.middleware_lost."""
    import rclpy
    from rclpy.qos import QoSPolicyKind
    from stewart_dynamics.node.node import FeedforwardNode

    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = None
    try:
        node = FeedforwardNode(context=context, namespace=f'{NAMESPACE}_events')
        # every endpoint's events: 4 readers, 10 writers
        assert node._events.size == 4 * 3 + 10 * 2
        node._events.destroy()
        logged = []
        node._log = SimpleNamespace(warning=logged.append)
        node._warn = ThrottledWarnings(logged.append, 10**9)
        qos = FakeEvent([1], QoSPolicyKind.RELIABILITY.value)
        node._events = EventPoll(
            [
                ('/ns/platform/pose_setpoint', True, events.MESSAGE_LOST, FakeEvent([3, 0])),
                ('/ns/platform/twist_setpoint', True, events.INCOMPATIBLE_QOS, qos),
            ]
        )
        node._on_diagnostics_timer()
        d = {kv.key: kv.value for kv in node.diagnostics_message().status[0].values}
        assert node._statistics.dropped['middleware_lost'] == 3
        assert d['dropped.middleware_lost'] == '3'
        assert d['last error'] == (
            'dropped (middleware_lost): 3 message(s) lost by the middleware on '
            '/ns/platform/pose_setpoint (flood?)'
        )
        assert logged[0] == (
            '3 message(s) lost by the middleware on /ns/platform/pose_setpoint (flood?)'
        )
        assert logged[1].startswith(
            "New publisher discovered on topic '/ns/platform/twist_setpoint'"
        )
        node._on_diagnostics_timer()  # nothing new
        assert node._statistics.dropped['middleware_lost'] == 3 and len(logged) == 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)


class FakeQueue:
    """A subscription handle whose take_message pops queued ``(message, received ns)`` pairs."""

    def __init__(self, items=()):
        self.items = list(items)
        self.takes = 0

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def take_message(self, msg_type, raw):
        self.takes += 1
        if not self.items:
            return None
        msg, received_ns = self.items.pop(0)
        return msg, {'received_timestamp': received_ns}


def _drain_node(context):
    from stewart_dynamics.node.node import FeedforwardNode

    node = FeedforwardNode(context=context, namespace=f'{NAMESPACE}_drain')
    published = []
    node._joint_state_pub = SimpleNamespace(
        publish=lambda m: published.append(stamps.to_ns(m.header.stamp))
    )
    node._effort_pub = SimpleNamespace(publish=lambda m: None)
    return node, published


@pytest.mark.parametrize('behind', [False, True])
def test_the_drain_takes_what_a_setpoint_lacks_and_clears_a_backlog(behind):
    """In time: one setpoint per callback, one empty take at most; behind: the whole backlog."""
    import time

    import rclpy

    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = None
    try:
        node, published = _drain_node(context)
        t0 = 1_700_000_000 * 10**9
        sps = [make_setpoint(t0 + k * 10**6, k) for k in range(5)]
        msgs = [
            dict(zip(('pose', 'twist', 'accel'), messages.setpoint_messages(sp, ''))) for sp in sps
        ]
        received = time.time_ns() - (10**9 if behind else 0)  # waited 1 s, or just now
        queues = {
            part: FakeQueue([(m[part], received) for m in msgs[1:]] if part == 'pose' else [])
            for part in ('pose', 'twist', 'accel')
        }
        for part in ('twist', 'accel'):
            queues[part].items = [(m[part], received) for m in msgs]
        node._takers = {part: (q, None) for part, q in queues.items()}
        # the executor hands over the first pose, with its message info
        node._on_part('pose', msgs[0]['pose'], {'received_timestamp': received})
        if behind:
            assert published == [sp.stamp_ns for sp in sps]  # one callback, every setpoint
            assert [q.takes for q in queues.values()] == [5, 5, 5]  # and one empty pose take
        else:
            assert published == [sps[0].stamp_ns]  # the executor delivers the next pose
            assert [q.takes for q in queues.values()] == [0, 1, 1]  # only what it lacked
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)

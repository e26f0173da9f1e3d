"""
The node's ROS layer without DDS traffic: descriptors, docs table, messages, warnings, losses.

Descriptors and the docs table from the one parameter table, the message conversions, the
throttled warnings and the message-lost poll.

The pure logic (config, statistics, pipeline) is tested in test_feedforward_config.py and
test_pipeline.py; here only what turns it into ROS objects.
"""

from pathlib import Path

from node_helpers import make_setpoint, NAMESPACE
import numpy as np
import pytest
from stewart_dynamics.core.model import InverseDynamicsResult
from stewart_dynamics.core.parameters import PARAMETER_SPECS
from stewart_dynamics.feedforward import stamps
from stewart_dynamics.feedforward.config import ALL_PARAMETERS, parameter_table_markdown
from stewart_dynamics.feedforward.reasons import REJECT_MALFORMED, SetpointRejected
from stewart_dynamics.feedforward.setpoints import part_values, trajectory_setpoints
from stewart_dynamics.ros import messages
from stewart_dynamics.ros.node import MessageLostPoll, ThrottledWarnings
from stewart_dynamics.ros.parameters import descriptor, proposed_values, unknown_overrides

DOCS = Path(__file__).resolve().parents[1] / 'docs' / 'node.md'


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
    f = np.asarray(rows, dtype=float)
    return InverseDynamicsResult(f + 1, f * 2, f * 3, f, np.ones(f.shape[0]))


def test_output_messages_of_a_batch():
    f = np.arange(12.0).reshape(2, 6) - 2.5
    result = result_of(f)
    names = [f'leg_{i}' for i in range(1, 7)]
    out = messages.OutputMessages('stewart_base', names)
    js = list(out.joint_states(np.array([42, 10**9 + 7]), result))
    ec = list(out.effort_commands(result))
    assert [stamps.to_ns(m.header.stamp) for m in js] == [42, 10**9 + 7]
    for k in range(2):
        assert js[k].header.frame_id == 'stewart_base' and list(js[k].name) == names
        assert list(js[k].position) == (f[k] + 1).tolist()
        assert list(js[k].velocity) == (f[k] * 2).tolist()
        assert list(js[k].effort) == f[k].tolist()
        assert list(ec[k].data) == f[k].tolist()
        assert [(d.label, d.size, d.stride) for d in ec[k].layout.dim] == [('legs', 6, 6)]
    assert js[0] is not js[1] and ec[0] is not ec[1]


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


def test_throttled_warnings():
    logged, now = [], [0]
    warn = ThrottledWarnings(logged.append, 1000, clock=lambda: now[0])
    warn('a', 'first a')
    warn('a', 'second a')  # suppressed
    warn('b', 'first b')  # another key is not throttled
    now[0] = 999
    warn('a', 'third a')  # still inside the period
    now[0] = 1000
    warn('a', 'fourth a')
    warn('a', 'fifth a')
    now[0] = 2000
    warn('a', 'sixth a')
    assert logged == [
        'first a',
        'first b',
        "fourth a [+2 more 'a' since the last warning]",
        "sixth a [+1 more 'a' since the last warning]",
    ]


class FakeEvent:
    """An event handle as rclpy has it: a context manager whose take_event gives the change."""

    def __init__(self, changes):
        self.changes = list(changes)
        self.inside = False
        self.destroyed = False

    def __enter__(self):
        self.inside = True

    def __exit__(self, *exc):
        self.inside = False

    def take_event(self):
        assert self.inside, 'take_event outside the handle context'

        class Status:
            total_count_change = self.changes.pop(0) if self.changes else 0

        return Status()

    def destroy_when_not_in_use(self):
        self.destroyed = True


def test_message_lost_poll_counts_the_change_since_the_last_poll():
    pose, twist = FakeEvent([0, 3, 0]), FakeEvent([2, 0, 1])
    poll = MessageLostPoll([('/a/pose', pose), ('/a/twist', twist)])
    assert poll.poll() == [('/a/twist', 2)]
    assert poll.poll() == [('/a/pose', 3)]
    assert poll.poll() == [('/a/twist', 1)]
    assert poll.poll() == []
    poll.destroy()
    assert pose.destroyed and twist.destroyed and poll.poll() == []


def test_message_lost_poll_on_real_subscriptions():
    """The poll reads rclpy's own event handles (outside every wait set) without error."""
    import rclpy
    from rclpy.qos import QoSProfile
    from std_msgs.msg import Float64MultiArray

    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = None
    try:
        node = rclpy.create_node('stewart_lost_poll_test', context=context, namespace=NAMESPACE)
        waitables = len(list(node.waitables))
        subs = [
            node.create_subscription(Float64MultiArray, f't{k}', print, QoSProfile(depth=1))
            for k in range(2)
        ]
        added = len(list(node.waitables)) - waitables
        poll = MessageLostPoll.for_subscriptions(subs)
        assert len(list(node.waitables)) - waitables == added  # nothing added to the wait sets
        assert len(poll._events) == 2
        assert poll.poll() == []
        poll.destroy()
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)


@pytest.mark.parametrize('count', [0, 5])
def test_message_lost_poll_ignores_a_status_without_a_change(count):
    event = FakeEvent([count])
    assert MessageLostPoll([('/t', event)]).poll() == ([('/t', 5)] if count else [])

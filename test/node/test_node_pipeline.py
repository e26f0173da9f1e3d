"""
DDS tests of the feedforward node: setpoints in, JointState/effort out, bad inputs, diagnostics.

One node subprocess for the whole module (params file + small sync buffer/timeout so that floods
and timeouts are quick to provoke); stamps strictly increase across the tests (StampClock). Every
wait is bounded. ROS_DOMAIN_ID is isolated by conftest.py.
"""

import math

from node_helpers import (
    assert_matches_core,
    core_result,
    make_setpoint,
    NAMESPACE,
    NODE_NAME,
    PARAMS_FILE,
    running_node,
    StampClock,
)
import numpy as np
import pytest

SYNC_TIMEOUT_S = 0.3
SYNC_QUEUE = 20


@pytest.fixture(scope='module')
def model():
    from stewart_dynamics import PlatformModel, PlatformParameters

    return PlatformModel(PlatformParameters.from_yaml(PARAMS_FILE, NODE_NAME))


@pytest.fixture(scope='module')
def system():
    with running_node(f'sync.timeout:={SYNC_TIMEOUT_S}', f'sync.queue_size:={SYNC_QUEUE}') as (
        node,
        client,
    ):
        yield node, client
        # never a non-finite effort, whatever the test sent
        assert all(np.all(np.isfinite(m.effort)) for m in client.joint_states)
        assert all(np.all(np.isfinite(m.data)) for m in client.efforts)


@pytest.fixture(scope='module')
def stamps():
    return StampClock()


def _params(model):
    return model.params.joint_names, model.params.base_frame


def test_setpoints_match_core(system, stamps, model):
    _, client = system
    n_eff = len(client.efforts)
    sps = [make_setpoint(s, k) for k, s in enumerate(stamps.take(5))]
    for sp in sps:
        client.publish_parts(sp)
    msgs = client.wait_joint_states([sp.stamp_ns for sp in sps])
    names, frame = _params(model)
    for sp, msg in zip(sps, msgs):
        assert_matches_core(msg, core_result(model, sp), names, frame)
    client.wait_for(lambda: len(client.efforts) >= n_eff + 5, what='effort commands')
    for sp, eff in zip(sps, client.efforts[n_eff:n_eff + 5]):
        assert len(eff.data) == 6
        np.testing.assert_allclose(eff.data, core_result(model, sp).forces[0], rtol=0, atol=1e-12)


@pytest.mark.parametrize(
    'order', [('accel', 'pose', 'twist'), ('twist', 'accel', 'pose'), ('pose', 'accel', 'twist')]
)
def test_out_of_order_parts(system, stamps, model, order):
    _, client = system
    (stamp,) = stamps.take(1)
    sp = make_setpoint(stamp, 0.7)
    client.publish_parts(
        sp, order, gap_s=0.03
    )  # gaps: the node really receives them in this order
    (msg,) = client.wait_joint_states([stamp])
    assert_matches_core(msg, core_result(model, sp), *_params(model))


def test_interleaved_stamps(system, stamps, model):
    _, client = system
    s1, s2 = stamps.take(2)
    a, b = make_setpoint(s1, 1.0), make_setpoint(s2, 2.0)
    client.publish_parts(a, ['accel'], gap_s=0.03)
    client.publish_parts(b, ['accel', 'pose'], gap_s=0.03)
    client.publish_parts(a, ['pose', 'twist'], gap_s=0.03)
    client.publish_parts(b, ['twist'], gap_s=0.03)
    m1, m2 = client.wait_joint_states([s1, s2])
    assert_matches_core(m1, core_result(model, a), *_params(model))
    assert_matches_core(m2, core_result(model, b), *_params(model))


def test_trajectory_input(system, stamps, model):
    _, client = system
    ts = stamps.take(8)
    start = ts[0] - 5_000_000  # header.stamp; points at start + time_from_start
    sps = [make_setpoint(s, 0.3 * k) for k, s in enumerate(ts)]
    client.publish_trajectory(sps, start)
    msgs = client.wait_joint_states(ts)
    for sp, msg in zip(sps, msgs):
        assert_matches_core(msg, core_result(model, sp), *_params(model))


def test_near_unit_quaternion_normalised_and_empty_frame_accepted(system, stamps, model):
    _, client = system
    s1, s2 = stamps.take(2)
    q = make_setpoint(s1).vector('orientation') * (1 + 5e-4)
    a = make_setpoint(s1, orientation=q)
    b = make_setpoint(s2, frame='')
    client.publish_parts(a)
    client.publish_parts(b)
    m1, m2 = client.wait_joint_states([s1, s2])
    assert_matches_core(m1, core_result(model, a), *_params(model))
    assert_matches_core(m2, core_result(model, b), *_params(model))


def _bad_cases():
    """Return ``{case: (reason, setpoint vectors, text the refusal must contain)}``."""
    nan = math.nan
    home_q = np.array([0.0, 0.0, 0.0, 1.0])
    return {
        'non_finite_position': (
            'non_finite',
            {'position': np.array([0.0, nan, 0.78])},
            'position [0.0, nan, 0.78] is not finite',
        ),
        'non_finite_accel': (
            'non_finite',
            {'angular_acceleration': np.array([math.inf, 0, 0])},
            'angular_acceleration [inf, 0.0, 0.0] is not finite',
        ),
        'zero_quaternion': ('bad_quaternion', {'orientation': np.zeros(4)}, 'has norm 0'),
        'far_quaternion': ('bad_quaternion', {'orientation': home_q * 1.01}, 'has norm 1.01'),
        'outside_leg_limits': (
            'leg_length_limits',
            {'position': np.array([0.0, 0.0, 1.6])},
            'is outside leg_length_limits [0.6, 1.1] m',
        ),
        # the twist's frame_id is set to "world" below
        'wrong_frame': ('wrong_frame', {}, "frame_id 'world' is not the base frame"),
    }


@pytest.mark.parametrize('case', list(_bad_cases()))
def test_bad_setpoint_refused_and_node_keeps_running(system, stamps, model, case):
    _, client = system
    reason, fields, text = _bad_cases()[case]
    bad_stamp, good_stamp = stamps.take(2)
    before = client.wait_diagnostics(lambda d: True, what='a first diagnostics message')
    bad = make_setpoint(bad_stamp, **fields)
    frames = (
        {'twist': 'world'} if case == 'wrong_frame' else None
    )  # one wrong frame among the three
    client.publish_parts(bad, frames=frames)
    good = make_setpoint(good_stamp)
    client.publish_parts(good)
    (msg,) = client.wait_joint_states([good_stamp])  # the node keeps running
    assert_matches_core(msg, core_result(model, good), *_params(model))
    assert client.joint_state_for(bad_stamp) is None  # nothing published for the bad one
    key = f'rejected.{reason}'
    d = client.wait_diagnostics(lambda d: int(d[key]) >= int(before[key]) + 1, what=key)
    # the refusal of THIS setpoint is the last error: its reason, its stamp, why
    assert d['last error'].startswith(f'{reason}: '), d['last error']
    assert f'(stamp {bad_stamp} ns)' in d['last error'], d['last error']
    assert text in d['last error'], d['last error']


def test_duplicate_and_backwards_stamps(system, stamps, model):
    _, client = system
    s_old, s1, s2 = stamps.take(3)
    before = client.wait_diagnostics(lambda d: True)
    sp = make_setpoint(s1)
    client.publish_parts(sp)
    client.wait_joint_states([s1])
    n = len(client.joint_states)
    client.publish_parts(make_setpoint(s1, 5.0))  # same stamp again (other values)
    client.publish_parts(make_setpoint(s_old))  # older stamp
    client.publish_parts(make_setpoint(s2))
    client.wait_joint_states([s2])
    assert len(client.joint_states) == n + 1  # only s2
    assert client.joint_state_for(s_old) is None
    assert_matches_core(client.joint_state_for(s1), core_result(model, sp), *_params(model))
    d = client.wait_diagnostics(
        lambda d: (
            int(d['rejected.duplicate_stamp']) >= int(before['rejected.duplicate_stamp']) + 3
            and int(d['rejected.stamp_backwards']) >= int(before['rejected.stamp_backwards']) + 3
        ),
        what='duplicate/backwards counters (one per message)',
    )
    assert d['_level'] in (b'\x00', b'\x01')


def test_partial_setpoint_times_out(system, stamps):
    _, client = system
    (s,) = stamps.take(1)
    before = client.wait_diagnostics(lambda d: True)
    client.publish_parts(make_setpoint(s), ['pose', 'twist'])  # accel never comes
    d = client.wait_diagnostics(
        lambda d: int(d['dropped.timeout']) >= int(before['dropped.timeout']) + 1,
        timeout=SYNC_TIMEOUT_S + 4.0,
        what='dropped.timeout',
    )
    assert d['last error'] == (
        f'dropped (timeout): partial setpoint stamp {s} ns with only pose, twist dropped (timeout)'
    )
    assert client.joint_state_for(s) is None


def test_newer_completion_supersedes_partial(system, stamps, model):
    _, client = system
    s1, s2 = stamps.take(2)
    before = client.wait_diagnostics(lambda d: True)
    client.publish_parts(make_setpoint(s1), ['pose'], gap_s=0.03)
    client.publish_parts(make_setpoint(s2))
    client.wait_joint_states([s2])
    client.wait_diagnostics(
        lambda d: int(d['dropped.superseded']) >= int(before['dropped.superseded']) + 1,
        what='dropped.superseded',
    )
    assert client.joint_state_for(s1) is None


def test_flood_beyond_capacity(system, stamps, model):
    _, client = system
    n = 3 * SYNC_QUEUE
    ts = stamps.take(n + 1)
    before = client.wait_diagnostics(lambda d: True)
    for s in ts[:n]:  # poses only: partials pile up beyond sync.queue_size
        client.publish_parts(make_setpoint(s), ['pose'])
    d = client.wait_diagnostics(
        lambda d: int(d['dropped.overflow']) >= int(before['dropped.overflow']) + n - SYNC_QUEUE,
        what='dropped.overflow',
    )
    assert int(d['pending partial setpoints']) <= SYNC_QUEUE
    good = make_setpoint(ts[n])
    client.publish_parts(good)  # still alive and correct
    (msg,) = client.wait_joint_states([ts[n]])
    assert_matches_core(msg, core_result(model, good), *_params(model))


@pytest.mark.parametrize('source', ['three_topics', 'trajectory'])
def test_a_burst_is_answered_completely_and_in_order(system, stamps, model, source):
    """
    Answer a burst completely, in order, each output equal to the core's.

    A burst queues many messages at once: the callbacks' queue drain must take every one of them,
    keep each topic's order, and not mix up parts of different stamps. The two inputs are burst
    separately: stamps must increase across them (one stamp order is shared).
    """
    _, client = system
    from stewart_dynamics.feedforward.stamps import to_ns

    n_before = len(client.joint_states)
    sps = [
        make_setpoint(s, 0.05 * k)
        for k, s in enumerate(stamps.take(SYNC_QUEUE // 2 if source == 'three_topics' else 60))
    ]
    for sp in sps:  # back to back, no spinning in between
        if source == 'three_topics':
            client.publish_parts(sp)
        else:
            client.publish_trajectory([sp], sp.stamp_ns)  # one one-point message per setpoint
    msgs = client.wait_joint_states([sp.stamp_ns for sp in sps])
    for sp, msg in zip(sps, msgs):
        assert_matches_core(msg, core_result(model, sp), *_params(model))
    received = [to_ns(m.header.stamp) for m in client.joint_states[n_before:]]
    assert received == [sp.stamp_ns for sp in sps], 'an output missing, repeated or out of order'


def test_malformed_trajectory_point(system, stamps, model):
    _, client = system
    from stewart_dynamics.node.messages import trajectory_message

    t1, t2 = stamps.take(2)
    before = client.wait_diagnostics(lambda d: True)
    msg = trajectory_message([make_setpoint(t1), make_setpoint(t2)], 'stewart_base', t1)
    msg.points[0].velocities = []  # no velocity: refused, not assumed zero
    client.pub['trajectory'].publish(msg)
    (out,) = client.wait_joint_states([t2])
    assert_matches_core(out, core_result(model, make_setpoint(t2)), *_params(model))
    assert client.joint_state_for(t1) is None
    client.wait_diagnostics(
        lambda d: int(d['rejected.malformed']) >= int(before['rejected.malformed']) + 1,
        what='rejected.malformed',
    )


def test_trajectory_point_beyond_the_time_range_is_refused_and_does_not_block(
    system, stamps, model
):
    """
    Refuse a point stamped beyond int32 seconds as malformed, outside the stamp order.

    header.stamp + time_from_start past int32 seconds cannot be published as a stamp: the point is
    refused as malformed and must not enter the stamp order (else every later setpoint is
    'backwards').
    """
    _, client = system
    from stewart_dynamics.feedforward.stamps import STAMP_LIMIT_NS
    from stewart_dynamics.node.messages import ns_to_duration, trajectory_message

    (t1,) = stamps.take(1)
    before = client.wait_diagnostics(lambda d: True)
    msg = trajectory_message([make_setpoint(t1)], 'stewart_base', t1)
    msg.points[0].time_from_start = ns_to_duration(STAMP_LIMIT_NS - t1 + 1_000_000_000)
    client.pub['trajectory'].publish(msg)
    client.wait_diagnostics(
        lambda d: int(d['rejected.malformed']) >= int(before['rejected.malformed']) + 1,
        what='rejected.malformed',
    )
    (t2,) = stamps.take(1)
    good = make_setpoint(t2)
    client.publish_parts(good)
    (out,) = client.wait_joint_states([t2])
    assert_matches_core(out, core_result(model, good), *_params(model))


def test_diagnostics_content(system, stamps, model):
    _, client = system
    ts = stamps.take(20)
    for k, s in enumerate(ts):
        client.publish_parts(make_setpoint(s, 0.1 * k))
    client.wait_joint_states(ts)
    n0 = len(client.diagnostics)
    client.wait_for(
        lambda: len(client.diagnostics) >= n0 + 2, timeout=4.0, what='two diagnostics messages'
    )
    arr = client.diagnostics[-1]
    assert arr.header.stamp.sec > 0
    d = client.latest_diagnostics()
    for key in [
        'setpoint rate [Hz]',
        'compute time mean [ms]',
        'compute time max [ms]',
        'latency stamp to publish mean [ms]',
        'leg length min [m]',
        'leg length max [m]',
        'worst conditioning [-]',
        'dropped.timeout',
        'dropped.overflow',
        'dropped.superseded',
        'rejected.non_finite',
        'rejected.bad_quaternion',
        'rejected.wrong_frame',
        'rejected.leg_length_limits',
        'rejected.conditioning',
        'rejected.duplicate_stamp',
        'rejected.stamp_backwards',
        'last error',
        'published setpoints (total)',
        'model backend',
    ]:
        assert key in d, key
    assert d['_hardware_id'] == 'stewart_base'
    assert int(d['published setpoints (total)']) >= 20
    # a period with the 20 setpoints: find it and check its window values against the core
    windows = []
    for a in client.diagnostics[max(n0 - 2, 0):]:
        for st in a.status:
            v = {kv.key: kv.value for kv in st.values}
            if v.get('leg length min [m]', 'n/a') != 'n/a':
                windows.append(v)
    assert windows, 'no diagnostics period with published setpoints'
    r = [core_result(model, make_setpoint(s, 0.1 * k)) for k, s in enumerate(ts)]
    lmin = min(float(x.lengths.min()) for x in r)
    lmax = max(float(x.lengths.max()) for x in r)
    assert any(float(w['leg length min [m]']) <= lmin + 1e-6 for w in windows)
    assert any(float(w['leg length max [m]']) >= lmax - 1e-6 for w in windows)
    assert all(float(w['worst conditioning [-]']) >= 1.0 for w in windows)
    assert all(float(w['compute time max [ms]']) > 0 for w in windows)


def test_an_incompatible_publisher_is_logged_from_the_polled_events(system, stamps, model):
    """The node's endpoints have no event handlers in the wait set; the 1 s poll still warns."""
    from geometry_msgs.msg import PoseStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    node, client = system
    topic = f'{NAMESPACE}/platform/pose_setpoint'
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    pub = client.node.create_publisher(PoseStamped, topic, qos)
    try:
        client.wait_for(
            lambda: f"New publisher discovered on topic '{topic}', offering incompatible QoS"
            in node.log(),
            what='the incompatible QoS warning of the node',
        )
        assert 'Last incompatible policy: RELIABILITY' in node.log()
    finally:
        client.node.destroy_publisher(pub)
    (s,) = stamps.take(1)
    sp = make_setpoint(s)
    client.publish_parts(sp)  # the reliable inputs still work
    (msg,) = client.wait_joint_states([s])
    assert_matches_core(msg, core_result(model, sp), *_params(model))

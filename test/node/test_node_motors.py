"""
DDS tests of the node's motor outputs, motor diagnostics and joint limits (one node subprocess).

motors/feedforward, motors/effort_command and motors/current_command carry the core's drive
outputs (rtol 1e-12 against PlatformModel) while their flags are on and nothing while they are off;
the joint limits refuse exactly the poses beyond them through the live node. Every wait is bounded;
ROS_DOMAIN_ID is isolated by conftest.py.
"""

import math

from joint_angles import EPS, independent_angles, node_values, random_poses
from node_helpers import (
    core_result,
    make_setpoint,
    NODE_NAME,
    PARAMS_FILE,
    running_node,
    StampClock,
)
import numpy as np
import pytest

FLAGS = (
    'outputs.motor_feedforward',
    'outputs.motor_effort_command',
    'outputs.motor_current_command',
)
RTOL = 1e-12


@pytest.fixture(scope='module')
def model():
    from stewart_dynamics import PlatformModel, PlatformParameters

    return PlatformModel(PlatformParameters.from_yaml(PARAMS_FILE, NODE_NAME))


@pytest.fixture(scope='module')
def system():
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    with running_node(*(f'{f}:=true' for f in FLAGS)) as (node, client):
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=1000,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.VOLATILE,
        )
        got = {'state': [], 'effort': [], 'current': []}
        for key, kind, topic in (
            ('state', JointState, 'motors/feedforward'),
            ('effort', Float64MultiArray, 'motors/effort_command'),
            ('current', Float64MultiArray, 'motors/current_command'),
        ):
            client.node.create_subscription(kind, topic, got[key].append, qos)
        client.wait_for(
            lambda: all(
                client.node.count_publishers(f'{client.node.get_namespace()}/{t}') >= 1
                for t in ('motors/feedforward', 'motors/effort_command', 'motors/current_command')
            ),
            what='the motor publishers',
        )
        client.spin_for(0.3)
        yield client, got


@pytest.fixture(scope='module')
def stamps():
    return StampClock()


def _stamp(msg):
    from stewart_dynamics.feedforward.stamps import to_ns

    return to_ns(msg.header.stamp)


def test_motor_outputs_match_the_model(system, stamps, model):
    client, got = system
    n0 = {k: len(v) for k, v in got.items()}
    sps = [make_setpoint(s, 0.7 * k) for k, s in enumerate(stamps.take(5))]
    for sp in sps:
        client.publish_parts(sp)
    legs = client.wait_joint_states([sp.stamp_ns for sp in sps])
    client.wait_for(
        lambda: all(len(got[k]) >= n0[k] + 5 for k in got), what='five messages on each motors/*'
    )
    names = list(model.params.actuator_joint_names)
    for k, sp in enumerate(sps):
        ref = core_result(model, sp)
        state = got['state'][n0['state'] + k]
        assert _stamp(state) == sp.stamp_ns == _stamp(legs[k])
        assert list(state.name) == names and state.header.frame_id == model.params.base_frame
        np.testing.assert_allclose(state.position, ref.motor_positions[0], rtol=RTOL, atol=0)
        np.testing.assert_allclose(state.velocity, ref.motor_velocities[0], rtol=RTOL, atol=0)
        np.testing.assert_allclose(state.effort, ref.motor_torques[0], rtol=RTOL, atol=0)
        effort, current = got['effort'][n0['effort'] + k], got['current'][n0['current'] + k]
        np.testing.assert_allclose(effort.data, ref.motor_torques[0], rtol=RTOL, atol=0)
        np.testing.assert_allclose(current.data, ref.motor_currents[0], rtol=RTOL, atol=0)
        assert [d.label for d in effort.layout.dim] == ['motors']
        assert [d.label for d in current.layout.dim] == ['motors']


def test_diagnostics_carry_the_worst_joint_angles_and_motor_peaks(system, stamps, model):
    """The maxima over the periods after a fresh one equal those of the setpoints sent in them."""
    client, _ = system
    n0 = len(client.diagnostics)
    client.wait_for(lambda: len(client.diagnostics) > n0, timeout=3.0, what='a new period')
    n1 = len(client.diagnostics)
    ts = stamps.take(10)
    sps = [make_setpoint(s, 0.3 * k) for k, s in enumerate(ts)]
    for sp in sps:
        client.publish_parts(sp)
    client.wait_joint_states(ts)
    client.wait_for(lambda: len(client.diagnostics) >= n1 + 2, timeout=4.0, what='two periods')
    refs = [core_result(model, sp) for sp in sps]
    deg, rpm = 180 / math.pi, 30 / math.pi
    expected = {
        'worst base joint angle [rad]': max(float(r.base_joint_angles.max()) for r in refs),
        'worst platform joint angle [rad]': max(
            float(r.platform_joint_angles.max()) for r in refs
        ),
        'peak motor torque [N m]': max(float(np.abs(r.motor_torques).max()) for r in refs),
        'peak motor speed [rad/s]': max(float(np.abs(r.motor_velocities).max()) for r in refs),
    }
    expected['worst base joint angle [deg]'] = expected['worst base joint angle [rad]'] * deg
    expected['worst platform joint angle [deg]'] = (
        expected['worst platform joint angle [rad]'] * deg
    )
    expected['peak motor speed [rpm]'] = expected['peak motor speed [rad/s]'] * rpm
    windows = [
        {kv.key: kv.value for kv in st.values}
        for arr in client.diagnostics[n1:]
        for st in arr.status
    ]
    windows = [w for w in windows if w.get('peak motor torque [N m]', 'n/a') != 'n/a']
    assert windows, 'no period with the setpoints'
    for key, value in expected.items():
        got = max(float(w[key]) for w in windows)
        assert got == pytest.approx(value, rel=1e-5), key  # printed with 6 significant digits
    assert windows[-1]['joint_limits base/platform [deg]'] == '45 / 60'


@pytest.mark.parametrize('joint', ['base', 'platform'])
def test_the_live_node_refuses_exactly_the_poses_beyond_the_joint_limit(system, stamps, joint):
    client, _ = system
    name = f'joint_limits.{joint}_max_angle'
    position, q = random_poses()[3]
    base, platform = independent_angles(node_values(), position, q)
    worst = float((base if joint == 'base' else platform).max())
    other = 'joint_limits.' + ('platform' if joint == 'base' else 'base') + '_max_angle'
    assert all(r.successful for r in client.set_parameters({other: math.pi}))
    for factor, published in ((1 + EPS, True), (1 - EPS, False)):
        assert all(r.successful for r in client.set_parameters({name: worst * factor}))
        before = client.counter('rejected.joint_limit')
        (stamp,) = stamps.take(1)
        client.publish_parts(make_setpoint(stamp, position=position, orientation=q))
        if published:
            client.wait_joint_states([stamp])
        else:
            client.wait_diagnostics(
                lambda d: int(d['rejected.joint_limit']) == before + 1,
                timeout=5.0,
                what='rejected.joint_limit + 1',
            )
            assert client.joint_state_for(stamp) is None
            assert 'joint_limit' in client.latest_diagnostics()['last error']
    defaults = {n: v for n, v in node_values().items() if n.startswith('joint_limits.')}
    assert all(r.successful for r in client.set_parameters(defaults))


def test_no_motor_message_while_the_flags_are_off(system, stamps):
    client, got = system
    assert all(r.successful for r in client.set_parameters({f: False for f in FLAGS}))
    n0 = {k: len(v) for k, v in got.items()}
    ts = stamps.take(5)
    for k, s in enumerate(ts):
        client.publish_parts(make_setpoint(s, 0.2 * k))
    client.wait_joint_states(ts)  # the legs are still published
    client.spin_for(0.5)
    assert {k: len(v) for k, v in got.items()} == n0
    assert all(r.successful for r in client.set_parameters({FLAGS[1]: True}))
    (s,) = stamps.take(1)
    client.publish_parts(make_setpoint(s))
    client.wait_joint_states([s])
    client.wait_for(lambda: len(got['effort']) == n0['effort'] + 1, what='one motor effort')
    client.spin_for(0.3)
    assert len(got['state']) == n0['state'] and len(got['current']) == n0['current']

"""
DDS tests of the joint_trajectory_controller outputs (issue 18): legs/ and motors/joint_trajectory.

One node subprocess with ``outputs.leg_trajectory`` and ``outputs.motor_trajectory`` on and
mirrored, offset motors. 50-point chunks of the hidden-style rotating trajectory (3 s figure of
eight with rotation, 1 kHz) go to platform/trajectory_setpoint; every JointTrajectory the node
emits must pass joint_trajectory_controller's validate_trajectory_msg (test/support/jtc_rules.py),
carry the input's stamp and times, equal the model within 1e-9, and leave before the chunk's first
point is due. A chunk with one refused point publishes nothing and is counted. Every wait is
bounded; ROS_DOMAIN_ID is isolated by conftest.py.
"""

import time

from jtc_rules import jtc_violations
from node_helpers import PARAMS_FILE, running_node
import numpy as np
import pytest

SIGNS = [1.0, -1.0, -1.0, 1.0, -1.0, 1.0]
OFFSETS = [0.5, 0.0, -2.0, 0.0, 1.25, 0.0]
CHUNK = 50
S = 1_000_000_000


@pytest.fixture(scope='module')
def model():
    from stewart_dynamics import PlatformModel, PlatformParameters
    from stewart_dynamics.feedforward.topics import FEEDFORWARD_NODE

    params = PlatformParameters.from_yaml(PARAMS_FILE, FEEDFORWARD_NODE).replace(
        actuator_motor_signs=SIGNS, actuator_zero_offsets=OFFSETS
    )
    return PlatformModel(params)


@pytest.fixture(scope='module')
def chunks():
    from stewart_dynamics.trajectories.rotating import rotating_trajectory

    points = list(rotating_trajectory(1000.0, 3.0))
    return [points[k:k + CHUNK] for k in range(0, 10 * CHUNK, CHUNK)]


@pytest.fixture(scope='module')
def system():
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from trajectory_msgs.msg import JointTrajectory

    overrides = (
        'outputs.leg_trajectory:=true',
        'outputs.motor_trajectory:=true',
        'actuator.motor_signs:=[' + ','.join(map(str, SIGNS)) + ']',
        'actuator.zero_offsets:=[' + ','.join(map(str, OFFSETS)) + ']',
    )
    with running_node(*overrides) as (node, client):
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=1000,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.VOLATILE,
        )
        got = {'legs': [], 'motors': []}
        for space in got:
            client.node.create_subscription(
                JointTrajectory, f'{space}/joint_trajectory',
                lambda m, s=space: got[s].append((time.time_ns(), m)), qos,
            )
        ns = client.node.get_namespace()
        client.wait_for(
            lambda: all(client.node.count_publishers(f'{ns}/{s}/joint_trajectory') >= 1
                        for s in got),
            what='the trajectory publishers',
        )
        client.spin_for(0.3)
        yield client, got


def _send(client, chunk, header_ns):
    """Publish ``chunk`` with header stamp ``header_ns`` (0: "start now") and times from 0."""
    from stewart_dynamics.node.messages import ns_to_stamp, trajectory_message

    msg = trajectory_message(chunk, 'stewart_base', chunk[0].stamp_ns)
    msg.header.stamp = ns_to_stamp(header_ns)
    client.pub['trajectory'].publish(msg)
    return msg


def _expected(model, chunk):
    v = np.array([sp.values for sp in chunk])
    return model.inverse_dynamics(v[:, 0:3], v[:, 3:7], v[:, 7:10], v[:, 10:13], v[:, 13:16],
                                  v[:, 16:19])


def test_every_chunk_gives_valid_trajectories_equal_to_the_model(system, model, chunks):
    from stewart_dynamics.feedforward.stamps import to_ns
    from stewart_dynamics.model.drive import transmission_ratio

    client, got = system
    p = model.params
    r = transmission_ratio(p.actuator_screw_lead, p.actuator_gear_ratio)
    for k, chunk in enumerate(chunks):
        before = {s: len(v) for s, v in got.items()}
        # half "start now", half stamped 2 s ahead (a margin for a loaded machine's stalls): the
        # answer must leave before its first point is due
        header = 0 if k % 2 else time.time_ns() + 2 * S
        _send(client, chunk, header)
        client.wait_for(lambda: all(len(v) > before[s] for s, v in got.items()),
                        what=f'the JointTrajectory pair of chunk {k}')
        ref = _expected(model, chunk)
        tfs = [sp.stamp_ns - chunk[0].stamp_ns for sp in chunk]
        for space, names, columns in (
            ('legs', p.joint_names, (ref.lengths, ref.rates, ref.accelerations, ref.forces)),
            ('motors', p.actuator_joint_names,
             (ref.motor_positions, ref.motor_velocities,
              np.array(SIGNS) * ref.accelerations / r, ref.motor_torques)),
        ):
            received_ns, msg = got[space][before[space]]
            assert len(got[space]) == before[space] + 1
            # JTC's clock when it receives the message: the receive time (system clock)
            assert jtc_violations(msg, list(names), now_ns=received_ns) == []
            assert list(msg.joint_names) == list(names)
            assert to_ns(msg.header.stamp) == header
            assert [to_ns(pt.time_from_start) for pt in msg.points] == tfs
            if header:
                assert received_ns < header + tfs[0], 'the output left after its first point'
            for field, want in zip(('positions', 'velocities', 'accelerations', 'effort'),
                                   columns):
                have = np.array([list(getattr(pt, field)) for pt in msg.points])
                np.testing.assert_allclose(have, want, rtol=1e-9, atol=1e-9,
                                           err_msg=f'{space} {field}')


def test_a_chunk_with_one_refused_point_publishes_nothing_and_is_counted(system, chunks):
    from stewart_dynamics.feedforward.setpoints import Setpoint

    client, got = system
    chunk = list(chunks[-1])
    bad = chunk[23]
    values = list(bad.values)
    values[2] += 1.0  # 1 m higher: beyond the default leg_length_limits
    chunk[23] = Setpoint(bad.stamp_ns, tuple(values), bad.frame_ids)
    before = {s: len(v) for s, v in got.items()}
    counted = client.counter('rejected.leg_length_limits')
    _send(client, chunk, 0)
    client.wait_diagnostics(
        lambda d: int(d.get('rejected.leg_length_limits', 0)) >= counted + CHUNK,
        what='the refused chunk counted under leg_length_limits',
    )
    client.spin_for(0.3)
    assert {s: len(v) for s, v in got.items()} == before  # nothing of it published

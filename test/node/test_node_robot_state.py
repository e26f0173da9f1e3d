"""
DDS test of the robot-state outputs: setpoint/joint_states and legs/markers (one node subprocess).

The node's setpoint/joint_states are the URDF's joint positions at each answered setpoint: fed to
Pinocchio with the generated URDF they put the platform frame at the setpoint pose and each J_tip
at B_i (1e-9); legs/markers draw each leg from A_i to B_i and a refused setpoint as refused; the
same setpoints replayed with ``robot_state=True`` give a bag that rosbags reads back with the same
joint states. Every wait is bounded; ROS_DOMAIN_ID is isolated by conftest.py.
"""

from pathlib import Path

from node_helpers import make_setpoint, PARAMS_FILE, running_node, StampClock
import numpy as np
import pinocchio as pin
import pytest

from stewart_dynamics.feedforward.config import FeedforwardConfig
from stewart_dynamics.feedforward.param_file import load_config
from stewart_dynamics.feedforward.setpoints import SetpointBatch
from stewart_dynamics.feedforward.stamps import to_ns
from stewart_dynamics.model.kinematics import inverse_kinematics, quaternion_to_rotation
from stewart_dynamics.model.urdf import robot_description, robot_joint_names, robot_joint_positions

FLAGS = ('outputs.setpoint_joint_states:=true', 'outputs.markers:=true', 'markers.rate:=1000.0')
TOL = 1e-9


@pytest.fixture(scope='module')
def config():
    base = load_config(PARAMS_FILE)
    return FeedforwardConfig.from_values({**base.values, 'markers.rate': 1000.0})


@pytest.fixture(scope='module')
def run(config):
    """Send five setpoints and one the leg limits refuse; return what the node published."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from visualization_msgs.msg import MarkerArray

    clock = StampClock()
    sps = [make_setpoint(s, 0.9 * k) for k, s in enumerate(clock.take(5))]
    bad = make_setpoint(clock.take()[0], position=[0.0, 0.0, 1.3])  # legs beyond 1.1 m
    with running_node(*FLAGS) as (node, client):
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
        states, markers = [], []
        client.node.create_subscription(JointState, 'setpoint/joint_states', states.append, qos)
        client.node.create_subscription(MarkerArray, 'legs/markers', markers.append, qos)
        ns = client.node.get_namespace()
        client.wait_for(
            lambda: all(client.node.count_publishers(f'{ns}/{t}') >= 1
                        for t in ('setpoint/joint_states', 'legs/markers')),
            what='the robot-state publishers',
        )
        client.spin_for(0.3)
        for sp in sps + [bad]:
            client.publish_parts(sp)
        client.wait_joint_states([sp.stamp_ns for sp in sps])
        client.wait_for(lambda: len(states) >= 5 and len(markers) >= 6,
                        what='5 setpoint/joint_states and 6 legs/markers')
    return sps, bad, states, markers


def test_joint_states_are_the_urdf_joints_at_each_setpoint(run, config):
    sps, _, states, _ = run
    params = config.params
    batch = SetpointBatch.from_setpoints(sps)
    expected = robot_joint_positions(params, batch.position, batch.orientation)
    assert [to_ns(m.header.stamp) for m in states] == [sp.stamp_ns for sp in sps]
    for k, m in enumerate(states):
        assert list(m.name) == robot_joint_names(params)
        assert m.header.frame_id == params.base_frame
        np.testing.assert_allclose(m.position, expected[k], rtol=0, atol=1e-12)
        assert len(m.velocity) == 0 and len(m.effort) == 0


def test_pinocchio_with_the_nodes_joint_states_finds_the_setpoint_pose(run, config):
    sps, _, states, _ = run
    params, limits = config.params, config.limits
    model = pin.buildModelFromXML(robot_description(
        params, (limits.leg_length_min, limits.leg_length_max), limits.base_max_angle))
    data = model.createData()
    for sp, m in zip(sps, states):
        q = np.zeros(model.nq)
        for name, value in zip(m.name, m.position):
            q[model.idx_qs[model.getJointId(name)]] = value
        pin.framesForwardKinematics(model, data, q)
        p = np.asarray(sp.values[0:3])
        R = quaternion_to_rotation(np.asarray(sp.values[3:7])[None])
        top = data.oMf[model.getFrameId(params.platform_frame)]
        np.testing.assert_allclose(top.translation, p, rtol=0, atol=TOL)
        np.testing.assert_allclose(top.rotation, R[0], rtol=0, atol=TOL)
        r_b, _, _ = inverse_kinematics(params.base_anchors, params.platform_anchors, p[None], R)
        for i, J in enumerate(params.joint_names):
            np.testing.assert_allclose(data.oMf[model.getFrameId(f'{J}_tip')].translation,
                                       p + r_b[0, i], rtol=0, atol=TOL)


def test_markers_draw_the_legs_and_the_refusal(run, config):
    sps, bad, _, markers = run
    params = config.params
    by_stamp = {to_ns(m.markers[0].header.stamp): m for m in markers}
    assert set(by_stamp) == {sp.stamp_ns for sp in sps} | {bad.stamp_ns}
    for sp in sps:
        legs, joints, *texts, note = by_stamp[sp.stamp_ns].markers
        pts = np.array([[p.x, p.y, p.z] for p in legs.points]).reshape(6, 2, 3)
        np.testing.assert_allclose(pts[:, 0], params.base_anchors, rtol=0, atol=1e-12)
        R = quaternion_to_rotation(np.asarray(sp.values[3:7])[None])
        B = sp.values[0:3] + (R[0] @ params.platform_anchors.T).T
        np.testing.assert_allclose(pts[:, 1], B, rtol=0, atol=1e-12)
        assert texts[0].text.startswith(f'{params.joint_names[0]} ')
        assert texts[0].text.endswith(' N')
        assert note.action == 2  # no refusal note
    note = by_stamp[bad.stamp_ns].markers[-1]
    assert note.action == 0 and note.text == 'setpoint refused: leg_length_limits'


def test_replayed_bag_has_the_nodes_joint_states(run, config, tmp_path):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import get_typestore, Stores

    from stewart_dynamics.bags.setpoints import write_setpoint_blocks
    from stewart_dynamics.offline.replay import replay_bag

    sps, bad, states, markers = run
    src = tmp_path / 'in.mcap'
    write_setpoint_blocks(src, iter([SetpointBatch.from_setpoints(sps + [bad])]),
                          'three-topics', 100)
    out = tmp_path / 'out'
    replay_bag(src, config, out, robot_state=True)
    got = {}
    with AnyReader([Path(out)], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        for conn, _, raw in reader.messages():
            got.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
    bag_states = got['/setpoint/joint_states']
    assert len(bag_states) == len(states) == 5
    for a, b in zip(bag_states, states):
        assert list(a.name) == list(b.name)
        assert a.header.stamp.sec == b.header.stamp.sec
        assert a.header.stamp.nanosec == b.header.stamp.nanosec
        np.testing.assert_array_equal(a.position, np.asarray(b.position))
    assert len(got['/legs/markers']) == len(markers) == 6
    assert got['/legs/markers'][-1].markers[-1].text == 'setpoint refused: leg_length_limits'
    (urdf,) = got['/robot_description']
    assert f'<link name="{config.params.platform_frame}">' in urdf.data

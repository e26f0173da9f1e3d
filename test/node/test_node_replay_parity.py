"""
Parity of outputs (issue 18): the node and ``replay`` of the same parameter file write the same.

One parameter file switches on every output, the JointTrajectory ones included, with mirrored and
offset motors. The node (over DDS) and the offline replay (a bag of the same messages) get the
same three 50-point trajectory chunks of the hidden-style rotating trajectory, stamped 0 ("start
now": the answer does not depend on either clock). The replay writes every output the file
switches on; its legs/ and motors/joint_trajectory equal the node's messages (names, stamp,
times, values to 1e-12). Every wait is bounded; ROS_DOMAIN_ID is isolated by conftest.py.
"""

from bag_messages import multidof_messages, write_bag
from jtc_rules import jtc_violations
from node_helpers import PARAMS_FILE, running_node
import numpy as np
import pytest
import yaml

CHUNK = 50
ALL_OUTPUTS = ('joint_state', 'effort_command', 'motor_feedforward', 'motor_effort_command',
               'motor_current_command', 'leg_trajectory', 'motor_trajectory')


@pytest.fixture(scope='module')
def params_file(tmp_path_factory):
    doc = yaml.safe_load(PARAMS_FILE.read_text())
    p = doc['/**/stewart_feedforward']['ros__parameters']
    p.setdefault('outputs', {}).update({name: True for name in ALL_OUTPUTS})
    p['actuator']['motor_signs'] = [1.0, -1.0, 1.0, -1.0, -1.0, 1.0]
    p['actuator']['zero_offsets'] = [0.0, 0.75, 0.0, -1.5, 0.0, 2.0]
    path = tmp_path_factory.mktemp('parity') / 'all_outputs.yaml'
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.fixture(scope='module')
def chunks():
    from stewart_dynamics.trajectories.rotating import rotating_trajectory

    batch = rotating_trajectory(1000.0, 0.15).select(slice(0, 3 * CHUNK))
    return batch, [list(batch)[k:k + CHUNK] for k in range(0, 3 * CHUNK, CHUNK)]


def _live(params_file, chunk_list):
    from stewart_dynamics.node.messages import ns_to_stamp, trajectory_message
    from trajectory_msgs.msg import JointTrajectory

    with running_node(params_file=params_file) as (node, client):
        out = client.subscribe_outputs(JointTrajectory, ['legs/joint_trajectory',
                                                         'motors/joint_trajectory'])
        got = {'legs': out['legs/joint_trajectory'], 'motors': out['motors/joint_trajectory']}
        for chunk in chunk_list:
            msg = trajectory_message(chunk, 'stewart_base', chunk[0].stamp_ns)
            msg.header.stamp = ns_to_stamp(0)
            client.pub['trajectory'].publish(msg)
        client.wait_for(lambda: all(len(v) == len(chunk_list) for v in got.values()),
                        what='a JointTrajectory per chunk and space')
    return got


def _offline(params_file, batch, tmp_path):
    from stewart_dynamics import bags
    from stewart_dynamics.feedforward import topics
    from stewart_dynamics.offline.replay import replay_bag

    entries = []
    for topic, t, msg in multidof_messages(batch, CHUNK):
        msg['header']['stamp'] = {'sec': 0, 'nanosec': 0}
        entries.append((topic, t, msg))
    inp = write_bag(tmp_path / 'in.mcap', bags.topic_map((topics.TRAJECTORY,)), entries)
    out = tmp_path / 'out'
    replay_bag(inp, params_file, out)
    return list(bags.read_messages(out))


def test_replay_writes_every_switched_output_as_the_node(params_file, chunks, tmp_path):
    from stewart_dynamics.feedforward import stamps, topics
    from stewart_dynamics.feedforward.param_file import load_config

    batch, chunk_list = chunks
    live = _live(params_file, chunk_list)
    offline = _offline(params_file, batch, tmp_path)
    by_topic = {}
    for m in offline:
        by_topic.setdefault(m.topic, []).append(m.msg)
    timed = (topics.JOINT_STATE, topics.EFFORT_COMMAND, topics.MOTOR_FEEDFORWARD,
             topics.MOTOR_EFFORT_COMMAND, topics.MOTOR_CURRENT_COMMAND)
    for t in timed:  # every point, through the timed playout (released at the bag's end)
        assert len(by_topic.get('/' + t.name, [])) == len(batch), t.name
    params = load_config(params_file).params
    for space, topic, names in (('legs', topics.LEG_TRAJECTORY, params.joint_names),
                                ('motors', topics.MOTOR_TRAJECTORY, params.actuator_joint_names)):
        written = by_topic['/' + topic.name]
        assert len(written) == len(live[space]) == len(chunk_list)
        for a, b in zip(live[space], written):
            assert jtc_violations(a, list(names), now_ns=0) == []
            assert jtc_violations(b, list(names), now_ns=0) == []
            assert list(a.joint_names) == list(b.joint_names) == list(names)
            assert stamps.to_ns(a.header.stamp) == stamps.to_ns(b.header.stamp) == 0
            assert ([stamps.to_ns(p.time_from_start) for p in a.points]
                    == [stamps.to_ns(p.time_from_start) for p in b.points])
            for field in ('positions', 'velocities', 'accelerations', 'effort'):
                np.testing.assert_allclose(
                    [list(getattr(p, field)) for p in a.points],
                    [list(getattr(p, field)) for p in b.points],
                    rtol=1e-12, atol=1e-12, err_msg=f'{space} {field}',
                )

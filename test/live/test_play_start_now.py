"""
``trajectory --message trajectory --start-now``: a bag whose chunks JTC and the live node accept.

The default trajectory bag is stamped from 1700000000 s (2023, reproducible): played live to a
node with ``outputs.leg_trajectory`` on, every chunk ends in the past of the node's clock and is
refused as ``trajectory_ended``, as joint_trajectory_controller refuses it. With ``--start-now``
the header stamp is 0 ("start now": points relative to the receipt): the node answers one
legs/joint_trajectory per chunk, and ``replay`` writes the same one per chunk (a zero stamp starts
at the log time). The DDS test runs in the session's own domain and namespace (test/conftest.py,
node_helpers), every wait bounded.
"""

import time

from node_helpers import NAMESPACE, PARAMS_FILE, running_node
import numpy as np
import pytest

from stewart_dynamics import bags, cli
from stewart_dynamics.feedforward import stamps
from stewart_dynamics.trajectories.paper import DEFAULT_START_NS

RATE_HZ, DURATION_S, POINTS = 200.0, 0.495, 20  # 100 setpoints: 5 chunks of 20
CHUNKS = 5


def _bag(path, *extra):
    argv = ['trajectory', '--message', 'trajectory', '--rate', str(RATE_HZ), '--duration',
            str(DURATION_S), '--points-per-message', str(POINTS), '--output', str(path)]
    assert cli.main(argv + list(extra)) == 0
    return path


@pytest.fixture(scope='module')
def start_now_bag(tmp_path_factory):
    return _bag(tmp_path_factory.mktemp('bags') / 'start_now.mcap', '--start-now')


@pytest.fixture(scope='module')
def stamped_bag(tmp_path_factory):
    return _bag(tmp_path_factory.mktemp('bags') / 'stamped.mcap')


def _messages(path, topic):
    from rosbags.highlevel import AnyReader

    with AnyReader([path]) as r:
        conns = [c for c in r.connections if c.topic == topic]
        return [(t, r.deserialize(raw, c.msgtype)) for c, t, raw in r.messages(connections=conns)]


def test_start_now_writes_zero_stamps_and_keeps_the_log_times(start_now_bag, stamped_bag):
    topic = '/platform/trajectory_setpoint'
    now, then = _messages(start_now_bag, topic), _messages(stamped_bag, topic)
    assert len(now) == len(then) == CHUNKS
    for (t_now, m_now), (t_then, m_then) in zip(now, then):
        assert stamps.to_ns(m_now.header.stamp) == 0
        assert t_now == t_then == stamps.to_ns(m_then.header.stamp) >= DEFAULT_START_NS
        assert [stamps.to_ns(p.time_from_start) for p in m_now.points] == [
            stamps.to_ns(p.time_from_start) for p in m_then.points]
    # replay reads both as the same setpoints (a zero stamp starts at its log time)
    a, b = bags.read_setpoints(start_now_bag), bags.read_setpoints(stamped_bag)
    np.testing.assert_array_equal(a.stamps, b.stamps)
    np.testing.assert_array_equal(a.values, b.values)


def test_start_now_is_refused_with_three_topics(tmp_path, capsys):
    argv = ['trajectory', '--start-now', '--duration', '0.1', '--output', str(tmp_path / 'x')]
    assert cli.main(argv) == 2
    assert '--start-now applies to --message trajectory only' in capsys.readouterr().err
    assert not (tmp_path / 'x').exists()


def test_replay_writes_one_leg_trajectory_per_start_now_chunk(start_now_bag, tmp_path):
    import yaml

    params = yaml.safe_load(PARAMS_FILE.read_text())
    params['/**/stewart_feedforward']['ros__parameters']['outputs'] = {'leg_trajectory': True}
    file = tmp_path / 'params.yaml'
    file.write_text(yaml.safe_dump(params))
    out = tmp_path / 'replayed.mcap'
    assert cli.main(['replay', str(start_now_bag), '--params', str(file), '-o', str(out)]) == 0
    inputs = _messages(start_now_bag, '/platform/trajectory_setpoint')
    answers = _messages(out, '/legs/joint_trajectory')
    assert len(answers) == CHUNKS
    for (t_in, m_in), (t_out, m_out) in zip(inputs, answers):
        assert t_out == t_in and stamps.to_ns(m_out.header.stamp) == 0  # zero stays zero
        assert [stamps.to_ns(p.time_from_start) for p in m_out.points] == [
            stamps.to_ns(p.time_from_start) for p in m_in.points]


def test_a_start_now_bag_played_live_gives_one_leg_trajectory_per_chunk(
    start_now_bag, stamped_bag, tmp_path
):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from trajectory_msgs.msg import JointTrajectory

    from stewart_dynamics.live.player import play

    with running_node('outputs.leg_trajectory:=true') as (node, client):
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
        got = []
        client.node.create_subscription(
            JointTrajectory, 'legs/joint_trajectory', lambda m: got.append(m), qos
        )
        client.wait_for(
            lambda: client.node.count_publishers(f'{NAMESPACE}/legs/joint_trajectory') >= 1,
            what='the legs/joint_trajectory publisher',
        )
        client.spin_for(0.3)

        # the 2023 stamps: every chunk ends in the node's past, refused as JTC would refuse it
        old = play(stamped_bag, tmp_path / 'old.mcap', discovery_timeout=30.0, grace=10.0,
                   namespace=NAMESPACE, node_process=node.proc)
        client.spin_for(0.5)
        assert got == []
        assert old.reasons().get('rejected.trajectory_ended') == len(old.sent) == CHUNKS * POINTS

        t0 = time.time_ns()
        report = play(start_now_bag, tmp_path / 'now.mcap', discovery_timeout=30.0, grace=10.0,
                      namespace=NAMESPACE, node_process=node.proc)
        client.wait_for(lambda: len(got) >= CHUNKS, what='one legs/joint_trajectory per chunk')
        client.spin_for(0.3)
        assert len(got) == CHUNKS
        inputs = _messages(start_now_bag, '/platform/trajectory_setpoint')
        for m_out, (_, m_in) in zip(got, inputs):
            assert stamps.to_ns(m_out.header.stamp) == 0
            assert [stamps.to_ns(p.time_from_start) for p in m_out.points] == [
                stamps.to_ns(p.time_from_start) for p in m_in.points]
        assert report.reasons().get('rejected.trajectory_ended') is None
        # zero-stamp points carry no stamp of their own: the player sends none it could match,
        # and the node's timed answers (stamped at its receipt) are reported as not in the bag
        assert len(report.sent) == 0 and report.unanswered == [] and not report.answered_none
        assert len(report.unexpected) == report.received == CHUNKS * POINTS
        assert min(report.unexpected) >= t0

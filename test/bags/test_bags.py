"""
rosbag2 MCAP reading and writing (stewart_dynamics.bags).

Checked against two independent readers: rosbags (AnyReader, reads metadata.yaml) and
mcap_ros2.reader. Topic names come from the one topic table.
"""

import os
from pathlib import Path
import warnings

from bag_messages import (
    feedforward_messages,
    multidof_messages,
    resolve_mcap,
    setpoint_messages,
    write_bag,
)
import numpy as np
import pytest
from stewart_dynamics import bags
from stewart_dynamics.bags import BagError
from stewart_dynamics.feedforward import topics
from stewart_dynamics.trajectories.paper import paper_trajectory
import yaml

SETPOINT_TOPICS = bags.topic_map(topics.SETPOINT_PARTS)
TRAJECTORY_TOPICS = bags.topic_map((topics.TRAJECTORY,))
OUTPUT_TOPICS = bags.topic_map(topics.OUTPUTS)
POSE, TWIST, ACCEL, TRAJECTORY, FEEDFORWARD, EFFORT = (
    topics.absolute(t) for t in topics.INPUTS + topics.OUTPUTS
)

with warnings.catch_warnings():
    warnings.simplefilter('ignore', DeprecationWarning)
    from mcap_ros2.reader import read_ros2_messages


def rosbags_read(path):
    """Every message of a bag through rosbags' AnyReader: [(topic, msgtype, log_time, msg)]."""
    from rosbags.highlevel import AnyReader

    out = []
    with AnyReader([Path(path)]) as r:
        for conn, t, raw in r.messages():
            out.append((conn.topic, conn.msgtype, t, r.deserialize(raw, conn.msgtype)))
    return out


def mcap_read(path):
    f = resolve_mcap(path)
    return [
        (m.channel.topic, m.schema.name, m.log_time_ns, m.ros_msg)
        for m in read_ros2_messages(str(f))
    ]


@pytest.fixture(scope='module')
def series():
    return paper_trajectory(100.0, 1.0)


@pytest.mark.parametrize('msgtype', sorted(bags.MSGDEFS))
def test_msgdefs_and_hashes_match_the_jazzy_typestore(msgtype):
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    text, _ = ts.generate_msgdef(msgtype, ros_version=2)
    assert bags.MSGDEFS[msgtype].strip() == text.strip()
    assert bags.TYPE_HASHES[msgtype] == ts.hash_rihs01(msgtype)


@pytest.mark.parametrize('name', ['sp', 'sp.mcap'])
def test_setpoint_bag_opens_with_both_readers(tmp_path, series, name):
    out = write_bag(tmp_path / name, SETPOINT_TOPICS, setpoint_messages(series))
    n = len(series)
    for read in (rosbags_read, mcap_read):
        msgs = read(out)
        assert len(msgs) == 3 * n
        poses = [m for m in msgs if m[0] == POSE]
        assert [m[1] for m in poses] == [topics.POSE.type] * n
        stamps = [m[3].header.stamp.sec * 10**9 + m[3].header.stamp.nanosec for m in poses]
        assert stamps == series.stamps.tolist()
        assert [m[2] for m in poses] == series.stamps.tolist()  # log time = stamp
        pos = np.array(
            [[m[3].pose.position.x, m[3].pose.position.y, m[3].pose.position.z] for m in poses]
        )
        np.testing.assert_array_equal(pos, series.position)
        acc = np.array(
            [
                [m[3].accel.linear.x, m[3].accel.linear.y, m[3].accel.linear.z]
                for m in msgs
                if m[0] == ACCEL
            ]
        )
        np.testing.assert_array_equal(acc, series.linear_acceleration)
        assert {m[3].header.frame_id for m in msgs} == {'stewart_base'}


def test_directory_layout_and_metadata(tmp_path, series):
    out = write_bag(tmp_path / 'bag', SETPOINT_TOPICS, setpoint_messages(series))
    assert sorted(os.listdir(out)) == ['bag_0.mcap', 'metadata.yaml']
    assert os.listdir(tmp_path) == ['bag']  # no temporary left behind
    info = yaml.safe_load((out / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['relative_file_paths'] == ['bag_0.mcap']
    assert info['message_count'] == 3 * len(series)
    assert info['starting_time']['nanoseconds_since_epoch'] == int(series.stamps[0])
    assert info['duration']['nanoseconds'] == int(series.stamps[-1] - series.stamps[0])
    counts = {
        t['topic_metadata']['name']: t['message_count'] for t in info['topics_with_message_count']
    }
    assert counts == {t: len(series) for t in SETPOINT_TOPICS}
    for t in info['topics_with_message_count']:
        assert t['topic_metadata']['serialization_format'] == 'cdr'
    from rosbags.highlevel import AnyReader

    with AnyReader([out]) as r:
        assert r.message_count == 3 * len(series)
        assert {c.topic: c.msgcount for c in r.connections} == counts


def test_output_messages_open_with_both_readers(tmp_path):
    stamps = np.array([10**18, 10**18 + 5], dtype=np.int64)
    L = np.arange(12, dtype=float).reshape(2, 6) / 10
    V, F = L + 1, L * 100 - 3
    out = write_bag(
        tmp_path / 'ff.mcap',
        OUTPUT_TOPICS,
        feedforward_messages(stamps, L, V, F, [f'leg_{i}' for i in range(1, 7)], 'base'),
    )
    for read in (rosbags_read, mcap_read):
        msgs = read(out)
        js = [m[3] for m in msgs if m[0] == FEEDFORWARD]
        ef = [m[3] for m in msgs if m[0] == EFFORT]
        assert len(js) == 2 and len(ef) == 2
        np.testing.assert_array_equal(np.array([list(m.position) for m in js]), L)
        np.testing.assert_array_equal(np.array([list(m.velocity) for m in js]), V)
        np.testing.assert_array_equal(np.array([list(m.effort) for m in js]), F)
        np.testing.assert_array_equal(np.array([list(m.data) for m in ef]), F)
        assert (
            list(js[0].name) == [f'leg_{i}' for i in range(1, 7)]
            and js[1].header.frame_id == 'base'
        )
        assert js[1].header.stamp.sec == 10**9 and js[1].header.stamp.nanosec == 5
    ff = bags.read_feedforward(out)
    np.testing.assert_array_equal(ff.stamps, stamps)
    np.testing.assert_array_equal(ff.forces, F)
    np.testing.assert_array_equal(ff.effort_commands, F)


def test_trajectory_message_form_reads_as_the_same_setpoints(tmp_path, series):
    a = write_bag(tmp_path / 'three', SETPOINT_TOPICS, setpoint_messages(series))
    b = write_bag(
        tmp_path / 'traj',
        TRAJECTORY_TOPICS,
        multidof_messages(series, points_per_message=7),
    )
    assert len(rosbags_read(b)) == -(-len(series) // 7)
    ra, rb = bags.read_setpoints(a), bags.read_setpoints(b)
    assert ra.frame_id == rb.frame_id == 'stewart_base'
    np.testing.assert_array_equal(ra.stamps, series.stamps)
    np.testing.assert_array_equal(rb.stamps, series.stamps)
    for name in (
        'position',
        'orientation',
        'linear_velocity',
        'angular_velocity',
        'linear_acceleration',
        'angular_acceleration',
    ):
        np.testing.assert_array_equal(getattr(ra, name), getattr(series, name))
        np.testing.assert_array_equal(getattr(rb, name), getattr(series, name))


def test_writer_is_atomic(tmp_path, series):
    target = tmp_path / 'bag'
    with pytest.raises(RuntimeError):
        with bags.BagWriter(target, SETPOINT_TOPICS) as w:
            for topic, t, msg in setpoint_messages(series):
                w.write(topic, t, msg)
            raise RuntimeError('boom')
    assert os.listdir(tmp_path) == []
    # an existing bag is replaced only on success
    write_bag(target, SETPOINT_TOPICS, setpoint_messages(series))
    before = (target / 'bag_0.mcap').read_bytes()
    with pytest.raises(RuntimeError):
        with bags.BagWriter(target, SETPOINT_TOPICS) as w:
            raise RuntimeError('boom')
    assert (target / 'bag_0.mcap').read_bytes() == before
    short = paper_trajectory(10.0, 1.0)
    write_bag(target, SETPOINT_TOPICS, setpoint_messages(short))
    assert len(bags.read_setpoints(target)) == len(short)
    assert sorted(os.listdir(tmp_path)) == ['bag']


def test_pairing_by_stamp(tmp_path):
    """Topics out of stamp order are read whole, sorted, and joined by stamp (once each)."""
    s = paper_trajectory(1e9 / 10, 2e-8, start_ns=10)  # stamps 10, 20, 30 ns
    assert s.stamps.tolist() == [10, 20, 30]
    by_part = {}
    for topic, _, msg in setpoint_messages(s):
        by_part.setdefault(topic, []).append(msg)
    P, T, A = (by_part[topics.absolute(t)] for t in topics.SETPOINT_PARTS)
    names = [topics.absolute(t) for t in topics.SETPOINT_PARTS]

    def bag(name, pose, twist, accel):
        entries = [(n, k, m) for n, msgs in zip(names, (pose, twist, accel))
                   for k, m in enumerate(msgs)]
        return write_bag(tmp_path / name, SETPOINT_TOPICS, entries)

    shuffled = bag('shuffled', [P[2], P[0], P[1]], T, [A[1], A[2], A[0]])
    got = bags.read_setpoints(shuffled)
    assert got.stamps.tolist() == [10, 20, 30]
    np.testing.assert_array_equal(got.values, s.values)
    assert got.frame_id == 'stewart_base'
    with pytest.raises(bags.Unsorted):
        list(bags.setpoint_chunks(shuffled))
    with pytest.raises(
        BagError,
        match=r'1 unpaired setpoint stamp\(s\); first at 0.000000020 s has pose\+accel but no '
        'twist',
    ):
        bags.read_setpoints(bag('unpaired', P, [T[0], T[2]], A))
    with pytest.raises(BagError, match='duplicate twist setpoint'):
        bags.read_setpoints(bag('dup', P, T + T[:1], A))


def test_bad_inputs_raise_one_line_bag_errors(tmp_path, series):
    good = write_bag(tmp_path / 'good', SETPOINT_TOPICS, setpoint_messages(series))
    mcap = good / 'good_0.mcap'
    data = mcap.read_bytes()

    def err(path):
        with pytest.raises(BagError) as e:
            bags.read_setpoints(path)
        msg = str(e.value)
        assert '\n' not in msg
        return msg

    assert 'no such file' in err(tmp_path / 'missing')
    from mcap.reader import make_reader

    with open(mcap, 'rb') as fh:
        chunk = min(c.chunk_start_offset for c in make_reader(fh).get_summary().chunk_indexes)
    # cut inside the first chunk: nothing to recover (a later cut recovers: test_replay_shapes.py)
    (tmp_path / 'trunc.mcap').write_bytes(data[:chunk + 100])
    assert 'corrupt or truncated' in err(tmp_path / 'trunc.mcap') or 'no summary' in err(
        tmp_path / 'trunc.mcap'
    )
    corrupt = bytearray(data)
    mid = len(data) // 3
    corrupt[mid:mid + 64] = bytes(64)
    (tmp_path / 'corrupt.mcap').write_bytes(bytes(corrupt))
    assert 'corrupt or truncated' in err(tmp_path / 'corrupt.mcap')
    (tmp_path / 'text.mcap').write_text('not a bag')
    assert 'not an MCAP file' in err(tmp_path / 'text.mcap')
    (tmp_path / 'emptydir').mkdir()
    assert 'no metadata.yaml' in err(tmp_path / 'emptydir')
    os.remove(mcap)
    assert 'missing' in err(good)
    other = write_bag(tmp_path / 'other.mcap', OUTPUT_TOPICS, [])
    assert 'no setpoint topics' in err(other)
    wrong = write_bag(
        tmp_path / 'wrong.mcap',
        {
            POSE: topics.TWIST.type,
            TWIST: topics.TWIST.type,
            ACCEL: topics.ACCEL.type,
        },
        [],
    )
    assert (
        'has type geometry_msgs/msg/TwistStamped, expected geometry_msgs/msg/PoseStamped'
        in err(wrong)
    )
    partial = write_bag(tmp_path / 'partial.mcap', {POSE: topics.POSE.type}, [])
    assert 'missing' in err(partial)
    empty = write_bag(tmp_path / 'empty.mcap', SETPOINT_TOPICS, [])
    assert 'hold no messages' in err(empty)


def test_input_topics_of_mixed_and_namespaced_bags(tmp_path, series):
    both = write_bag(
        tmp_path / 'both.mcap',
        dict(SETPOINT_TOPICS, **TRAJECTORY_TOPICS),
        list(setpoint_messages(series.select(slice(0, 50))))
        + list(multidof_messages(series.select(slice(50, None)), 7)),
    )
    assert set(bags.input_topics(both)) == {POSE, TWIST, ACCEL, TRAJECTORY}
    np.testing.assert_array_equal(bags.read_setpoints(both).values, series.values)
    assert bags.message_counts(both)[POSE] == 50
    ns = write_bag(
        tmp_path / 'ns',
        bags.topic_map(topics.SETPOINT_PARTS, '/hexapod'),
        setpoint_messages(series, namespace='/hexapod'),
    )
    assert set(bags.input_topics(ns, '/hexapod/')) == {
        '/hexapod/platform/pose_setpoint',
        '/hexapod/platform/twist_setpoint',
        '/hexapod/platform/accel_setpoint',
    }
    np.testing.assert_array_equal(bags.read_setpoints(ns, '/hexapod').stamps, series.stamps)
    with pytest.raises(BagError, match='no setpoint topics'):
        bags.input_topics(ns)


def test_messages_use_the_stamp_codec(tmp_path):
    assert bags.time_dict(1_000_000_005) == {'sec': 1, 'nanosec': 5}
    assert bags.time_dict(-1) == {'sec': -1, 'nanosec': 999_999_999}
    s = paper_trajectory(10.0, 1.0, start_ns=7)
    (_, _, msg), = multidof_messages(s, points_per_message=100)
    assert msg['header']['stamp'] == {'sec': 0, 'nanosec': 7}
    assert msg['points'][-1]['time_from_start'] == {'sec': 1, 'nanosec': 0}
    entries = list(
        feedforward_messages(
            np.array([-5, 3]), np.zeros((2, 6)), np.zeros((2, 6)), np.ones((2, 6)), 'abcdef', 'b',
            effort_command=False,
        )
    )  # fmt: skip
    assert [(t, log) for t, log, _ in entries] == [(FEEDFORWARD, 0), (FEEDFORWARD, 3)]
    assert entries[0][2]['header']['stamp'] == {'sec': -1, 'nanosec': 999_999_995}

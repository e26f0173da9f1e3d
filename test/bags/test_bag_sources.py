"""
Raw record sources of every bag shape (tools.bags.BagSource), decoded with the codec.

Each shape is generated in tmp_path with the libraries (test/support/bag_shapes.py:
tools.bags.BagWriter and mcap's Writer for MCAP with zstd/lz4/no chunk compression, rosbags' Writer
for sqlite3 and for the parts of split bags, a cut copy for an unfinished recording) and must give
back exactly the records that were written, in log-time order.
"""

import os
from pathlib import Path
import subprocess
import sys
import textwrap

from bag_messages import resolve_mcap
from bag_shapes import (
    check_setpoints,
    input_names,
    make_shape,
    read_all,
    records,
    series,
    SHAPES,
    T0,
    three_topics,
    write_bagwriter,
    write_mcap,
    write_split,
)
import numpy as np
import pytest

from stewart_dynamics import bags
from stewart_dynamics.bags import BagError, BagSource
from stewart_dynamics.bags import cdr
from stewart_dynamics.feedforward import topics

REPO = Path(__file__).resolve().parents[2]

N = 2500  # setpoints per generated bag: several MCAP chunks at the chunk sizes used here


@pytest.fixture(scope='module')
def sp():
    return series(N)


@pytest.mark.parametrize('shape', SHAPES)
def test_every_shape_gives_the_records_back(tmp_path, sp, shape):
    path = make_shape(shape, tmp_path, records(sp), three_topics())
    with BagSource(path, input_names()) as src:
        assert src.topics == three_topics()
        assert src.warnings == []
        got, sizes = read_all(src)
        if shape.startswith('split'):
            assert len(src.files) in (1, 2)
    assert sum(sizes) == 3 * N
    check_setpoints(got, sp)


def _interleaved_split(tmp_path, sp):
    """Write the even and the odd setpoints as the two files of a split bag (they overlap)."""
    recs = records(sp)
    by_k = [recs[3 * k:3 * k + 3] for k in range(N)]
    even = [r for k in range(0, N, 2) for r in by_k[k]]
    odd = [r for k in range(1, N, 2) for r in by_k[k]]
    return write_split(tmp_path / 'b', [even, odd], three_topics(), 'mcap')


def test_split_files_that_overlap_in_time_are_merged(tmp_path, sp):
    path = _interleaved_split(tmp_path, sp)
    with BagSource(path, input_names()) as src:
        assert len(src.files) == 2  # read file by file, merged
        got, sizes = read_all(src)
    check_setpoints(got, sp)


def test_split_files_without_time_ranges_are_merged(tmp_path, sp):
    """metadata.yaml without the files' durations: their order in time is unknown, so merged."""
    import yaml

    path = _interleaved_split(tmp_path, sp)
    meta = yaml.safe_load((path / 'metadata.yaml').read_text())
    for f in meta['rosbag2_bagfile_information']['files']:
        del f['duration']
    (path / 'metadata.yaml').write_text(yaml.safe_dump(meta))
    with BagSource(path, input_names()) as src:
        assert len(src.files) == 2  # read file by file, merged
        got, _ = read_all(src)
    check_setpoints(got, sp)


def test_split_files_that_touch_in_time_are_read_in_sequence(tmp_path, sp):
    """Part 2 starts at part 1's last log time (one setpoint's parts on both sides): no merge."""
    recs = records(sp)
    cut = 3 * (N // 2) + 1  # after the pose of setpoint N // 2, before its twist and accel
    assert recs[cut - 1][1] == recs[cut][1]
    path = write_split(tmp_path / 'b', [recs[:cut], recs[cut:]], three_topics(), 'mcap')
    with BagSource(path, input_names()) as src:
        assert src.files == [path]  # one rosbags reader of the directory, files in sequence
        got, _ = read_all(src)
    check_setpoints(got, sp)


def test_split_files_without_metadata_are_read_by_sequence_number(tmp_path, sp):
    """``rec_2`` before ``rec_10``: the number of the split, not the name, orders the files."""
    d = tmp_path / 'rec'
    d.mkdir()
    recs = records(sp)
    half = 3 * (N // 2)
    write_mcap(d / 'rec_10.mcap', recs[half:], three_topics(), 'zstd', 16 * 1024)
    write_mcap(d / 'rec_2.mcap', recs[:half], three_topics(), 'zstd', 16 * 1024)
    with BagSource(d, input_names()) as src:
        assert [p.name for p in src.files] == ['rec_2.mcap', 'rec_10.mcap']
        assert 'rec_2.mcap, rec_10.mcap' in str(src.warnings[0])
        got, _ = read_all(src)  # asserts log-time order within and across chunks
    check_setpoints(got, sp)


def test_unfinished_mcap_is_sorted_by_log_time_within_its_window(tmp_path, sp):
    """Setpoints written in swapped pairs (a recorder's threads) come back in log-time order."""
    recs = records(sp)
    swapped = []
    for k in range(0, N - 1, 2):
        swapped += recs[3 * k + 3:3 * k + 6] + recs[3 * k:3 * k + 3]
    full = write_mcap(tmp_path / 'full.mcap', swapped, three_topics(), 'zstd', 16 * 1024)
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(full.read_bytes()[:-3000])
    with BagSource(cut, input_names(), chunk_records=50) as src:  # not whole pairs
        assert src.kind == 'mcap-stream'
        got, sizes = read_all(src)  # asserts log-time order within and across chunks
    assert len(sizes) > 10 and max(sizes) <= 50
    for t in three_topics():
        lt = got[t][0]
        assert np.all(np.diff(lt) > 0) and set(lt.tolist()) <= set(sp['stamp'].tolist())
        assert len(lt) > N // 2


@pytest.mark.parametrize('keep', [0.31, 0.5, 0.77, 0.9])
def test_a_cut_mcap_warns_in_words(tmp_path, keep):
    """Wherever the cut falls (in a record's body, header or length), the warning says so."""
    from stewart_dynamics.bags.storage import CUT_RECORD

    s = series(300)
    full = write_mcap(tmp_path / 'full.mcap', records(s), three_topics(), '', 1024)
    data = full.read_bytes()
    reasons = set()
    for stop in range(int(len(data) * keep), int(len(data) * keep) + 40):
        cut = tmp_path / 'cut.mcap'
        cut.write_bytes(data[:stop])
        with BagSource(cut, input_names()) as src:
            read_all(src)
            (w,) = src.warnings
        reasons.add(w.reason)
        assert str(w).endswith(CUT_RECORD) and 'unpack' not in str(w) and 'Error' not in str(w)
    assert reasons == {CUT_RECORD}


def test_unfinished_mcap_recovers_what_it_can(tmp_path, sp):
    full = write_mcap(tmp_path / 'full.mcap', records(sp), three_topics(), 'zstd', 16 * 1024)
    cut = tmp_path / 'cut.mcap'
    data = full.read_bytes()
    cut.write_bytes(data[: int(len(data) * 0.6)])
    with BagSource(cut, input_names()) as src:
        assert src.kind == 'mcap-stream'
        assert src.topics == three_topics()  # found by reading the file (no summary)
        got, sizes = read_all(src)
        (w,) = src.warnings
    n = len(got[topics.absolute(topics.POSE)][1])
    assert 0 < n < N
    assert w.file_size == cut.stat().st_size
    assert w.records == sum(sizes) and 0 < w.stop_offset <= cut.stat().st_size
    assert w.last_log_time == int(sp['stamp'][n - 1])
    assert f'recovered {w.records} record(s)' in str(w) and f'byte {w.stop_offset}' in str(w)
    # whole setpoints only up to where the cut fell; the three topics each hold a prefix
    for t in three_topics():
        k = len(got[t][1])
        assert got[t][0].tolist() == sp['stamp'][:k].tolist()
    m = min(len(got[t][1]) for t in three_topics())
    trimmed = {t: (lt[:m], d[:m]) for t, (lt, d) in got.items()}
    check_setpoints(trimmed, sp, n=m)


def test_recorder_directory_without_metadata(tmp_path, sp):
    d = tmp_path / 'rec'
    d.mkdir()
    full = write_mcap(d / 'rec_0.mcap', records(sp), three_topics(), 'lz4', 16 * 1024)
    data = full.read_bytes()
    full.write_bytes(data[: len(data) // 2])
    with BagSource(d, input_names()) as src:
        got, sizes = read_all(src)
        kinds = [w.kind for w in src.warnings]
    assert kinds == ['no_metadata', 'unfinished']
    assert 0 < sum(sizes) < 3 * N


def test_split_bag_with_an_unfinished_last_file(tmp_path, sp):
    recs = records(sp)
    half = 3 * (N // 2)
    path = write_split(tmp_path / 'b', [recs[:half], recs[half:]], three_topics(), 'mcap')
    last = path / 'b_1.mcap'
    last.write_bytes(last.read_bytes()[:-2000])  # summary and footer gone
    with BagSource(path, input_names()) as src:
        got, sizes = read_all(src)
        (w,) = src.warnings
    assert w.path == last and w.kind == 'unfinished'
    assert half < sum(sizes) <= 3 * N  # the cut may fall after the last chunk
    m = min(len(got[t][1]) for t in three_topics())
    check_setpoints({t: (lt[:m], d[:m]) for t, (lt, d) in got.items()}, sp, n=m)


def test_chunk_decode_skips_types_without_a_codec(tmp_path):
    s = series(100)
    recs = records(s) + [('/chatter', T0 + k, b'\x00\x01\x00\x00\x02\x00\x00\x00a\x00')
                         for k in range(10)]
    recs.sort(key=lambda r: r[1])
    path = write_mcap(tmp_path / 'c.mcap', recs, {**three_topics(), '/chatter': 'x/msg/Y'}, 'zstd')
    with BagSource(path) as src:
        decoded, other = {}, 0
        for ch in src.chunks():
            for topic, (lt, batch) in ch.decode().items():
                decoded[topic] = decoded.get(topic, 0) + len(batch)
            other += len(ch.select('/chatter')[1])
    assert decoded == {t: 100 for t in three_topics()} and other == 10


def test_namespace_selects_its_topics_only(tmp_path):
    mine, other = series(300, seed=1), series(300, seed=2)
    recs = records(mine, 'hexapod') + records(other) + records(other, 'other_robot')
    js = cdr.encode_joint_state(
        other['stamp'], 'b', ['a'], np.zeros((300, 1)), np.zeros((300, 1)), np.zeros((300, 1))
    )
    recs += [('/hexapod/legs/feedforward', int(t), d) for t, d in zip(other['stamp'], js)]
    recs.sort(key=lambda r: r[1])
    names = {**three_topics('hexapod'), **three_topics(), **three_topics('/other_robot/')}
    names['/hexapod/legs/feedforward'] = topics.JOINT_STATE.type
    path = write_bagwriter(tmp_path / 'ns', recs, names)
    with BagSource(path, input_names('/hexapod')) as src:
        assert set(src.topics) == set(names)
        got, _ = read_all(src)
    check_setpoints(got, mine, 'hexapod')


def test_namespace_names():
    assert list(input_names('hexapod')) == [
        '/hexapod/platform/pose_setpoint',
        '/hexapod/platform/twist_setpoint',
        '/hexapod/platform/accel_setpoint',
        '/hexapod/platform/trajectory_setpoint',
    ]
    assert bags.topic_map(topics.OUTPUTS, '/hexapod') == {
        '/hexapod/legs/feedforward': 'sensor_msgs/msg/JointState',
        '/hexapod/legs/effort_command': 'std_msgs/msg/Float64MultiArray',
    }


def test_chunks_are_bounded(tmp_path, sp):
    path = write_bagwriter(tmp_path / 'b', records(sp), three_topics())
    with BagSource(path, chunk_records=1000) as src:
        _, sizes = read_all(src)
    assert max(sizes) <= 1000 and sum(sizes) == 3 * N
    # big messages: the byte bound shrinks the chunks
    n, p = 100, 200
    rng = np.random.default_rng(3)
    tr = cdr.encode_multidof_joint_trajectory(
        T0 + 10**8 * np.arange(n), 'b', ['platform'], 10**6 * np.tile(np.arange(p), (n, 1)),
        rng.normal(size=(n, p, 7)), rng.normal(size=(n, p, 6)), rng.normal(size=(n, p, 6)),
    )
    topic = topics.absolute(topics.TRAJECTORY)
    path = write_bagwriter(
        tmp_path / 't', [(topic, T0 + 10**8 * k, d) for k, d in enumerate(tr)],
        {topic: topics.TRAJECTORY.type},
    )
    with BagSource(path, chunk_bytes=len(tr[0]) * 5) as src:
        got, sizes = read_all(src)
    assert sizes[0] <= 64 and max(sizes[1:]) <= 5 and sum(sizes) == n
    batch = cdr.decode(topics.TRAJECTORY.type, got[topic][1])
    assert batch.time_from_start.to_dense(p).shape == (n, p)


@pytest.mark.parametrize('name', ['paper_trajectory', 'paper_feedforward'])
def test_repository_bags_match_mcap_ros2(name):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    path = REPO / 'bags' / name
    with BagSource(path) as src:
        got, _ = read_all(src)
        types = src.topics
    ref = {}
    with open(resolve_mcap(path), 'rb') as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            ref.setdefault(channel.topic, []).append((message, decoded))
    assert set(got) == set(ref)
    for topic, msgs in ref.items():
        lt, data = got[topic]
        assert lt.tolist() == [m.log_time for m, _ in msgs]
        assert list(data) == [bytes(m.data) for m, _ in msgs]
        batch = cdr.decode(types[topic], data)
        assert batch.fallback == 0
        if types[topic] == topics.JOINT_STATE.type:
            js = [d for _, d in msgs]
            np.testing.assert_array_equal(batch.effort.to_dense(6), [m.effort for m in js])
            np.testing.assert_array_equal(batch.position.to_dense(6), [m.position for m in js])
            assert list(batch.name) == [tuple(m.name) for m in js]
        elif types[topic] == topics.POSE.type:
            poses = [d.pose for _, d in msgs]
            np.testing.assert_array_equal(
                batch.orientation,
                [[p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w]
                 for p in poses],
            )


def test_written_outputs_read_back_with_both_libraries(tmp_path):
    n = 500
    rng = np.random.default_rng(4)
    stamps = T0 + 10**6 * np.arange(n)
    L, V, F = (rng.normal(size=(n, 6)) for _ in range(3))
    names = [f'leg_{i}' for i in range(1, 7)]
    js = cdr.encode_joint_state(stamps, 'stewart_base', names, L, V, F)
    ef = cdr.encode_float64_multi_array(F)
    js_topic, ef_topic = (topics.absolute(t) for t in topics.OUTPUTS)
    with bags.BagWriter(tmp_path / 'out', bags.topic_map(topics.OUTPUTS)) as w:
        w.write_batch(js_topic, stamps, js)
        w.write_batch(ef_topic, stamps, ef)
    ff = bags.read_feedforward(tmp_path / 'out')  # mcap + mcap_ros2
    assert ff.stamps.tolist() == stamps.tolist()
    np.testing.assert_array_equal(ff.lengths, L)
    np.testing.assert_array_equal(ff.rates, V)
    np.testing.assert_array_equal(ff.forces, F)
    np.testing.assert_array_equal(ff.effort_commands, F)
    assert ff.names == [tuple(names)] * n
    from rosbags.highlevel import AnyReader

    with AnyReader([tmp_path / 'out']) as r:
        msgs = [(c.topic, r.deserialize(d, c.msgtype)) for c, t, d in r.messages()]
    assert len(msgs) == 2 * n
    eff = np.array([m.data for t, m in msgs if t == ef_topic])
    np.testing.assert_array_equal(eff, F)


def test_bad_inputs_raise_bag_error(tmp_path):
    with pytest.raises(BagError, match='no such file'):
        BagSource(tmp_path / 'nope')
    (tmp_path / 'x.txt').write_text('hi')
    with pytest.raises(BagError, match='not a bag'):
        BagSource(tmp_path / 'x.txt')
    (tmp_path / 'junk.mcap').write_bytes(b'not an mcap file at all')
    with pytest.raises(BagError, match='not an MCAP file'):
        BagSource(tmp_path / 'junk.mcap')
    (tmp_path / 'empty').mkdir()
    with pytest.raises(BagError, match='not a rosbag2 directory'):
        BagSource(tmp_path / 'empty')
    d = write_bagwriter(tmp_path / 'b', records(series(10)), three_topics())
    os.remove(next(d.glob('*.mcap')))
    with pytest.raises(BagError, match='missing'):
        BagSource(d)


RSS_SCRIPT = textwrap.dedent(
    """
    import sys
    from stewart_dynamics.bags import cdr
    from stewart_dynamics.feedforward import topics
    from stewart_dynamics.bags import BagSource

    def status(key):
        for line in open('/proc/self/status'):
            if line.startswith(key):
                return int(line.split()[1]) * 1024

    n = 0
    with BagSource(sys.argv[1], [topics.absolute(t) for t in topics.INPUTS]) as src:
        for ch in src.chunks():
            for topic, (ty, lt, data) in ch.by_topic().items():
                n += len(cdr.decode(ty, data))
    print(n, status('VmHWM:'))
    """
)


def rss_bag(path, seconds):
    """Write a 1 kHz three-topic bag block by block (bounded memory here too)."""
    with bags.BagWriter(path, three_topics()) as w:
        for start in range(0, seconds * 1000, 5000):
            s = series(5000, seed=start, t0=T0 + start * 10**6)
            for topic, t, d in records(s):
                w.write_raw(topic, t, d)
    return path


def test_streaming_memory_is_flat_with_bag_length(tmp_path):
    peaks = {}
    for seconds in (20, 80):
        path = rss_bag(tmp_path / f'b{seconds}', seconds)
        out = subprocess.run(
            [sys.executable, '-c', RSS_SCRIPT, str(path)],
            capture_output=True, text=True, check=True, timeout=300,
        ).stdout.split()
        assert int(out[0]) == 3 * 1000 * seconds
        peaks[seconds] = int(out[1])
    growth = peaks[80] - peaks[20]
    print(f'peak RSS 20 s: {peaks[20] / 2**20:.1f} MiB, 80 s: {peaks[80] / 2**20:.1f} MiB')
    assert growth < 16 * 2**20, f'peak RSS grew by {growth / 2**20:.1f} MiB for 4x the records'

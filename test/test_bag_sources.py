"""
Raw record sources of every bag shape (stewart_dynamics.tools.bag_source), decoded with the codec.

Each shape is generated in tmp_path with the libraries (tools.bags.BagWriter and mcap's Writer
for MCAP with zstd/lz4/no chunk compression, rosbags' Writer for sqlite3 and for the parts of
split bags, a cut copy for an unfinished recording) and must give back exactly the records that
were written, in log-time order.
"""

import os
from pathlib import Path
import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from stewart_dynamics.tools import bag_source, bags, cdr
from stewart_dynamics.tools.bag_source import BagSource, input_topics, output_topics
from stewart_dynamics.tools.bags import BagError
import yaml

T0 = 1_700_000_000 * 10**9
REPO = Path(__file__).resolve().parents[1]


def series(n, seed=0, t0=T0, dt=10**6):
    """Return setpoint arrays of n stamps (values random: the sources do not interpret them)."""
    rng = np.random.default_rng(seed)
    return {
        'stamp': t0 + dt * np.arange(n, dtype=np.int64),
        'position': rng.normal(size=(n, 3)),
        'orientation': rng.normal(size=(n, 4)),
        'linear_velocity': rng.normal(size=(n, 3)),
        'angular_velocity': rng.normal(size=(n, 3)),
        'linear_acceleration': rng.normal(size=(n, 3)),
        'angular_acceleration': rng.normal(size=(n, 3)),
    }


def records(s, namespace='', frame='stewart_base'):
    """Return the (topic, log_time, payload) records of the three setpoint topics, time-ordered."""
    topics = list(input_topics(namespace))
    st = s['stamp']
    pose = cdr.encode_pose_stamped(st, frame, s['position'], s['orientation'])
    twist = cdr.encode_twist_stamped(st, frame, s['linear_velocity'], s['angular_velocity'])
    accel = cdr.encode_accel_stamped(
        st, frame, s['linear_acceleration'], s['angular_acceleration']
    )
    out = []
    for k, t in enumerate(st.tolist()):
        out += [(topics[0], t, pose[k]), (topics[1], t, twist[k]), (topics[2], t, accel[k])]
    return out


def three_topics(namespace=''):
    return dict(list(input_topics(namespace).items())[:3])


def write_bagwriter(path, recs, topics, compress=True):
    with bags.BagWriter(path, topics, compress=compress) as w:
        for topic, t, d in recs:
            w.write_raw(topic, t, d)
    return Path(path)


def write_mcap(path, recs, topics, compression, chunk_size=64 * 1024, chunking=True):
    from mcap.writer import CompressionType, Writer

    kind = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4, '': CompressionType.NONE}
    with open(path, 'wb') as fh:
        w = Writer(fh, compression=kind[compression], chunk_size=chunk_size, use_chunking=chunking)
        w.start(profile='ros2', library='test')
        ids = {}
        for topic, ty in topics.items():
            sid = w.register_schema(ty, 'ros2msg', bags.MSGDEFS.get(ty, 'string data\n').encode())
            ids[topic] = w.register_channel(topic, 'cdr', sid, {})
        for seq, (topic, t, d) in enumerate(recs):
            w.add_message(ids[topic], t, d, t, seq)
        w.finish()
    return Path(path)


def write_rosbags(path, recs, topics, storage='sqlite3', message_compression=False):
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores

    ts = get_typestore(Stores.ROS2_JAZZY)
    plugin = {'sqlite3': StoragePlugin.SQLITE3, 'mcap': StoragePlugin.MCAP}[storage]
    w = Writer(path, version=9, storage_plugin=plugin)
    if message_compression:
        w.set_compression(CompressionMode.MESSAGE, CompressionFormat.ZSTD)
    with w:
        conns = {t: w.add_connection(t, ty, typestore=ts) for t, ty in topics.items()}
        for topic, t, d in recs:
            w.write(conns[topic], t, d)
    return Path(path)


def write_split(path, parts, topics, storage):
    """Write each part as its own rosbags bag and join them in one directory, one metadata.yaml."""
    path.mkdir()
    metas = []
    for i, recs in enumerate(parts):
        tmp = path.parent / f'{path.name}_part{i}'
        write_rosbags(tmp, recs, topics, storage)
        meta = yaml.safe_load((tmp / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
        (f,) = meta['relative_file_paths']
        new = f'{path.name}_{i}{Path(f).suffix}'
        shutil.move(tmp / f, path / new)
        shutil.rmtree(tmp)
        meta['files'][0]['path'] = new
        metas.append(meta)
    info = metas[0]
    info['relative_file_paths'] = [m['files'][0]['path'] for m in metas]
    info['files'] = [m['files'][0] for m in metas]
    info['message_count'] = sum(m['message_count'] for m in metas)
    for k, entry in enumerate(info['topics_with_message_count']):
        entry['message_count'] = sum(
            m['topics_with_message_count'][k]['message_count'] for m in metas
        )
    starts = [m['starting_time']['nanoseconds_since_epoch'] for m in metas]
    start = min(starts)
    end = max(s + m['duration']['nanoseconds'] for s, m in zip(starts, metas))
    info['starting_time'] = {'nanoseconds_since_epoch': start}
    info['duration'] = {'nanoseconds': end - start}
    (path / 'metadata.yaml').write_text(yaml.safe_dump({'rosbag2_bagfile_information': info}))
    return path


def read_all(src):
    """Return ``{topic: (log_times, payloads)}`` of every chunk, and the chunk sizes."""
    got, sizes, last = {}, [], None
    for ch in src.chunks():
        sizes.append(len(ch))
        if len(ch):
            assert np.all(np.diff(ch.log_time) >= 0)
            assert last is None or ch.log_time[0] >= last
            last = int(ch.log_time[-1])
        for topic, (ty, lt, data) in ch.by_topic().items():
            t0, d0 = got.setdefault(topic, ([], []))
            t0.append(lt)
            d0.extend(data)
    return {t: (np.concatenate(v[0]), v[1]) for t, v in got.items()}, sizes


def check_setpoints(got, s, namespace='', n=None):
    """Check decoded records of the three topics against the first n setpoints of the series."""
    n = len(s['stamp']) if n is None else n
    pose_t, twist_t, accel_t = list(input_topics(namespace))[:3]
    assert set(got) == {pose_t, twist_t, accel_t}
    pose = cdr.decode(bags.POSE_TYPE, got[pose_t][1])
    twist = cdr.decode(bags.TWIST_TYPE, got[twist_t][1])
    accel = cdr.decode(bags.ACCEL_TYPE, got[accel_t][1])
    for b, (lt, _) in ((pose, got[pose_t]), (twist, got[twist_t]), (accel, got[accel_t])):
        assert len(b) == n and b.fallback == 0
        assert b.stamp.tolist() == s['stamp'][:n].tolist() == lt.tolist()
    np.testing.assert_array_equal(pose.position, s['position'][:n])
    np.testing.assert_array_equal(pose.orientation, s['orientation'][:n])
    np.testing.assert_array_equal(twist.linear, s['linear_velocity'][:n])
    np.testing.assert_array_equal(twist.angular, s['angular_velocity'][:n])
    np.testing.assert_array_equal(accel.linear, s['linear_acceleration'][:n])
    np.testing.assert_array_equal(accel.angular, s['angular_acceleration'][:n])
    assert set(pose.frame_id.tolist()) == {'stewart_base'}


N = 2500  # setpoints per generated bag: several MCAP chunks at the chunk sizes used here


@pytest.fixture(scope='module')
def sp():
    return series(N)


SHAPES = [
    'rosbag2-mcap-zstd',
    'rosbag2-mcap-uncompressed',
    'bare-mcap-zstd',
    'bare-mcap-lz4',
    'bare-mcap-unchunked',
    'rosbag2-sqlite3',
    'bare-db3',
    'rosbag2-mcap-message-compressed',
    'split-mcap',
    'split-sqlite3',
]


def make_shape(shape, tmp_path, recs, topics):
    if shape == 'rosbag2-mcap-zstd':
        return write_bagwriter(tmp_path / 'b', recs, topics)
    if shape == 'rosbag2-mcap-uncompressed':
        return write_bagwriter(tmp_path / 'b', recs, topics, compress=False)
    if shape == 'bare-mcap-zstd':
        return write_mcap(tmp_path / 'b.mcap', recs, topics, 'zstd')
    if shape == 'bare-mcap-lz4':
        return write_mcap(tmp_path / 'b.mcap', recs, topics, 'lz4')
    if shape == 'bare-mcap-unchunked':
        return write_mcap(tmp_path / 'b.mcap', recs, topics, '', chunking=False)
    if shape == 'rosbag2-sqlite3':
        return write_rosbags(tmp_path / 'b', recs, topics)
    if shape == 'bare-db3':
        d = write_rosbags(tmp_path / 'b', recs, topics)
        return next(d.glob('*.db3'))
    if shape == 'rosbag2-mcap-message-compressed':
        return write_rosbags(tmp_path / 'b', recs, topics, 'mcap', message_compression=True)
    storage = shape.split('-')[1]
    half = 3 * (len(recs) // 6)
    return write_split(tmp_path / 'b', [recs[:half], recs[half:]], topics, storage)


@pytest.mark.parametrize('shape', SHAPES)
def test_every_shape_gives_the_records_back(tmp_path, sp, shape):
    path = make_shape(shape, tmp_path, records(sp), three_topics())
    with BagSource(path, input_topics()) as src:
        assert src.topics == three_topics()
        assert src.warnings == []
        got, sizes = read_all(src)
        if shape.startswith('split'):
            assert len(src.files) in (1, 2)
    assert sum(sizes) == 3 * N
    check_setpoints(got, sp)


def test_split_files_that_overlap_in_time_are_merged(tmp_path, sp):
    recs = records(sp)
    by_k = [recs[3 * k:3 * k + 3] for k in range(N)]
    even = [r for k in range(0, N, 2) for r in by_k[k]]
    odd = [r for k in range(1, N, 2) for r in by_k[k]]
    path = write_split(tmp_path / 'b', [even, odd], three_topics(), 'mcap')
    with BagSource(path, input_topics()) as src:
        assert len(src.files) == 2  # read file by file, merged
        got, sizes = read_all(src)
    check_setpoints(got, sp)


def test_unfinished_mcap_recovers_what_it_can(tmp_path, sp):
    full = write_mcap(tmp_path / 'full.mcap', records(sp), three_topics(), 'zstd', 16 * 1024)
    cut = tmp_path / 'cut.mcap'
    data = full.read_bytes()
    cut.write_bytes(data[: int(len(data) * 0.6)])
    with BagSource(cut, input_topics()) as src:
        assert src.kind == 'mcap-stream'
        assert src.topics == three_topics()  # found by reading the file (no summary)
        got, sizes = read_all(src)
        (w,) = src.warnings
    n = len(got[bags.POSE_TOPIC][1])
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
    with BagSource(d, input_topics()) as src:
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
    with BagSource(path, input_topics()) as src:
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
    topics = {**three_topics('hexapod'), **three_topics(), **three_topics('/other_robot/')}
    topics['/hexapod/legs/feedforward'] = bags.JOINT_STATE_TYPE
    path = write_bagwriter(tmp_path / 'ns', recs, topics)
    with BagSource(path, input_topics('/hexapod')) as src:
        assert set(src.topics) == set(topics)
        got, _ = read_all(src)
    check_setpoints(got, mine, 'hexapod')


def test_namespace_names():
    assert bag_source.normalize_namespace(None) == ''
    assert bag_source.normalize_namespace('/') == ''
    assert bag_source.normalize_namespace('hexapod/') == '/hexapod'
    assert bag_source.normalize_namespace('/a/b_2') == '/a/b_2'
    for bad in ('a//b', '1abc', 'a b', '~/x'):
        with pytest.raises(ValueError):
            bag_source.normalize_namespace(bad)
    assert list(input_topics('hexapod')) == [
        '/hexapod/platform/pose_setpoint',
        '/hexapod/platform/twist_setpoint',
        '/hexapod/platform/accel_setpoint',
        '/hexapod/platform/trajectory_setpoint',
    ]
    assert output_topics('/hexapod') == {
        '/hexapod/legs/feedforward': bags.JOINT_STATE_TYPE,
        '/hexapod/legs/effort_command': bags.FLOAT64_ARRAY_TYPE,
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
    topic = bags.TRAJECTORY_TOPIC
    path = write_bagwriter(
        tmp_path / 't', [(topic, T0 + 10**8 * k, d) for k, d in enumerate(tr)],
        {topic: bags.TRAJECTORY_TYPE},
    )
    with BagSource(path, chunk_bytes=len(tr[0]) * 5) as src:
        got, sizes = read_all(src)
    assert sizes[0] <= 64 and max(sizes[1:]) <= 5 and sum(sizes) == n
    batch = cdr.decode(bags.TRAJECTORY_TYPE, got[topic][1])
    assert batch.time_from_start.to_dense(p).shape == (n, p)


@pytest.mark.parametrize('name', ['paper_trajectory', 'paper_feedforward'])
def test_repository_bags_match_mcap_ros2(name):
    path = REPO / 'bags' / name
    with BagSource(path) as src:
        got, _ = read_all(src)
        types = src.topics
    ref = {}
    for m in bags.read_messages(path):
        ref.setdefault(m.topic, []).append(m)
    assert set(got) == set(ref)
    for topic, msgs in ref.items():
        lt, data = got[topic]
        assert lt.tolist() == [m.log_time for m in msgs]
        assert list(data) == [m.data for m in msgs]
        batch = cdr.decode(types[topic], data)
        assert batch.fallback == 0
        if types[topic] == bags.TRAJECTORY_TYPE:
            raw = bags.unpack_trajectories(msgs)
            tfs = batch.time_from_start
            stamps = np.repeat(batch.stamp, tfs.lengths) + tfs.values
            assert stamps.tolist() == raw.stamps.tolist()
            np.testing.assert_array_equal(batch.transforms.values[:, :3], raw.position)
            np.testing.assert_array_equal(batch.transforms.values[:, 3:], raw.orientation)
            np.testing.assert_array_equal(batch.accelerations.values[:, 3:],
                                          raw.angular_acceleration)
        elif types[topic] == bags.JOINT_STATE_TYPE:
            ff = bags.feedforward_arrays(msgs, [])
            np.testing.assert_array_equal(batch.effort.to_dense(6), ff.forces)
            np.testing.assert_array_equal(batch.position.to_dense(6), ff.lengths)
            assert list(batch.name) == ff.names


def test_written_outputs_read_back_with_both_libraries(tmp_path):
    n = 500
    rng = np.random.default_rng(4)
    stamps = T0 + 10**6 * np.arange(n)
    L, V, F = (rng.normal(size=(n, 6)) for _ in range(3))
    names = [f'leg_{i}' for i in range(1, 7)]
    js = cdr.encode_joint_state(stamps, 'stewart_base', names, L, V, F)
    ef = cdr.encode_float64_multi_array(F)
    with bags.BagWriter(tmp_path / 'out', output_topics()) as w:
        bag_source.write_raw_batch(w, bags.FEEDFORWARD_TOPIC, stamps, js)
        bag_source.write_raw_batch(w, bags.EFFORT_TOPIC, stamps, ef)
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
    eff = np.array([m.data for t, m in msgs if t == bags.EFFORT_TOPIC])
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
    from stewart_dynamics.tools import cdr
    from stewart_dynamics.tools.bag_source import BagSource, input_topics

    def status(key):
        for line in open('/proc/self/status'):
            if line.startswith(key):
                return int(line.split()[1]) * 1024

    n = 0
    with BagSource(sys.argv[1], input_topics()) as src:
        for ch in src.chunks():
            for topic, (ty, lt, data) in ch.by_topic().items():
                n += len(cdr.decode(ty, data))
    print(n, status('VmHWM:'))
    """
)


def rss_bag(path, seconds):
    """Write a 1 kHz three-topic bag block by block (bounded memory here too)."""
    topics = three_topics()
    with bags.BagWriter(path, topics) as w:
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

"""
Bags of every shape for the tests, written with the libraries (never by hand).

tools.bags.BagWriter and mcap's Writer for MCAP with zstd, lz4 or no chunk compression (chunked or
not), rosbags' Writer for sqlite3, message-compressed MCAP and the parts of split bags. Records are
``(topic, log_time, CDR payload)`` encoded with the fast codec (test_cdr.py checks it against
rosbags byte for byte).
"""

from pathlib import Path
import shutil

import numpy as np
from stewart_dynamics import bags
from stewart_dynamics.bags import cdr
from stewart_dynamics.feedforward import topics
import yaml

T0 = 1_700_000_000 * 10**9
REPO = Path(__file__).resolve().parents[2]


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


def as_series(batch):
    """Return a SetpointBatch as the dict of arrays records() takes (the keys of series())."""
    return {
        'stamp': batch.stamps,
        'position': batch.position,
        'orientation': batch.orientation,
        'linear_velocity': batch.linear_velocity,
        'angular_velocity': batch.angular_velocity,
        'linear_acceleration': batch.linear_acceleration,
        'angular_acceleration': batch.angular_acceleration,
    }


def records(s, namespace='', frame='stewart_base'):
    """Return the (topic, log_time, payload) records of the three setpoint topics, time-ordered."""
    names = list(input_names(namespace))
    st = s['stamp']
    pose = cdr.encode_pose_stamped(st, frame, s['position'], s['orientation'])
    twist = cdr.encode_twist_stamped(st, frame, s['linear_velocity'], s['angular_velocity'])
    accel = cdr.encode_accel_stamped(
        st, frame, s['linear_acceleration'], s['angular_acceleration']
    )
    out = []
    for k, t in enumerate(st.tolist()):
        out += [(names[0], t, pose[k]), (names[1], t, twist[k]), (names[2], t, accel[k])]
    return out


def input_names(namespace=''):
    """Return ``{absolute name: type}`` of the four inputs in ``namespace`` (topic table order)."""
    return bags.topic_map(topics.INPUTS, topics.normalize_namespace(namespace))


def three_topics(namespace=''):
    """Return ``{absolute name: type}`` of the three setpoint topics in ``namespace``."""
    return bags.topic_map(topics.SETPOINT_PARTS, topics.normalize_namespace(namespace))


def write_bagwriter(path, recs, names, compress=True):
    with bags.BagWriter(path, names, compress=compress) as w:
        for topic, t, d in recs:
            w.write_raw(topic, t, d)
    return Path(path)


def write_mcap(path, recs, names, compression, chunk_size=64 * 1024, chunking=True):
    from mcap.writer import CompressionType, Writer

    kind = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4, '': CompressionType.NONE}
    with open(path, 'wb') as fh:
        w = Writer(fh, compression=kind[compression], chunk_size=chunk_size, use_chunking=chunking)
        w.start(profile='ros2', library='test')
        ids = {}
        for topic, ty in names.items():
            sid = w.register_schema(ty, 'ros2msg', bags.MSGDEFS.get(ty, 'string data\n').encode())
            ids[topic] = w.register_channel(topic, 'cdr', sid, {})
        for seq, (topic, t, d) in enumerate(recs):
            w.add_message(ids[topic], t, d, t, seq)
        w.finish()
    return Path(path)


def write_rosbags(path, recs, names, storage='sqlite3', message_compression=False):
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
    from rosbags.typesys import get_typestore, Stores

    ts = get_typestore(Stores.ROS2_JAZZY)
    plugin = {'sqlite3': StoragePlugin.SQLITE3, 'mcap': StoragePlugin.MCAP}[storage]
    w = Writer(path, version=9, storage_plugin=plugin)
    if message_compression:
        w.set_compression(CompressionMode.MESSAGE, CompressionFormat.ZSTD)
    with w:
        conns = {t: w.add_connection(t, ty, typestore=ts) for t, ty in names.items()}
        for topic, t, d in recs:
            w.write(conns[topic], t, d)
    return Path(path)


def write_split(path, parts, names, storage):
    """Write each part as its own rosbags bag and join them in one directory, one metadata.yaml."""
    path.mkdir()
    metas = []
    for i, recs in enumerate(parts):
        tmp = path.parent / f'{path.name}_part{i}'
        write_rosbags(tmp, recs, names, storage)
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
    pose_t, twist_t, accel_t = list(three_topics(namespace))
    assert set(got) == {pose_t, twist_t, accel_t}
    pose = cdr.decode(topics.POSE.type, got[pose_t][1])
    twist = cdr.decode(topics.TWIST.type, got[twist_t][1])
    accel = cdr.decode(topics.ACCEL.type, got[accel_t][1])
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


def make_shape(shape, tmp_path, recs, names):
    if shape == 'rosbag2-mcap-zstd':
        return write_bagwriter(tmp_path / 'b', recs, names)
    if shape == 'rosbag2-mcap-uncompressed':
        return write_bagwriter(tmp_path / 'b', recs, names, compress=False)
    if shape == 'bare-mcap-zstd':
        return write_mcap(tmp_path / 'b.mcap', recs, names, 'zstd')
    if shape == 'bare-mcap-lz4':
        return write_mcap(tmp_path / 'b.mcap', recs, names, 'lz4')
    if shape == 'bare-mcap-unchunked':
        return write_mcap(tmp_path / 'b.mcap', recs, names, '', chunking=False)
    if shape == 'rosbag2-sqlite3':
        return write_rosbags(tmp_path / 'b', recs, names)
    if shape == 'bare-db3':
        d = write_rosbags(tmp_path / 'b', recs, names)
        return next(d.glob('*.db3'))
    if shape == 'rosbag2-mcap-message-compressed':
        return write_rosbags(tmp_path / 'b', recs, names, 'mcap', message_compression=True)
    storage = shape.split('-')[1]
    half = 3 * (len(recs) // 6)
    return write_split(tmp_path / 'b', [recs[:half], recs[half:]], names, storage)

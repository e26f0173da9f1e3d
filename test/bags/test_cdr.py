"""
The vectorised CDR codec (stewart_dynamics.bags.cdr) against rosbags' serializer/deserializer.

Random messages (seeded) of every fast type are serialised by rosbags (Jazzy type store); the fast
decoder must give exactly the numbers rosbags' deserialize_cdr gives (compared as bit patterns),
and the fast encoder must give rosbags' bytes back, byte for byte. Frame ids of 0, 1, 2, 3, 5 and 7
characters (and multi-byte UTF-8) move every later field across alignment boundaries; one batch
mixes all of them.
"""

import numpy as np
import pytest

from stewart_dynamics.bags import cdr

FRAME_LENGTHS = (0, 1, 2, 3, 5, 7)
POSE = 'geometry_msgs/msg/PoseStamped'
TWIST = 'geometry_msgs/msg/TwistStamped'
ACCEL = 'geometry_msgs/msg/AccelStamped'
JS = 'sensor_msgs/msg/JointState'
F64A = 'std_msgs/msg/Float64MultiArray'
TRAJ = 'trajectory_msgs/msg/MultiDOFJointTrajectory'

#: Bit patterns that must survive: NaNs with payloads (quiet, signalling, negative), infinities,
#: negative zero, the smallest subnormal, the largest finite.
SPECIAL_BITS = np.array(
    [
        0x7FF8000000000000,
        0x7FF0000000000001,
        0x7FF4DEADBEEF0001,
        0xFFF8000000000123,
        0x7FF0000000000000,
        0xFFF0000000000000,
        0x8000000000000000,
        0x0000000000000001,
        0x7FEFFFFFFFFFFFFF,
    ],
    dtype=np.uint64,
)


@pytest.fixture(scope='module')
def ts():
    from rosbags.typesys import get_typestore, Stores

    return get_typestore(Stores.ROS2_JAZZY)


def floats(rng, k):
    """K float64: normal values with ~30 % special bit patterns mixed in."""
    v = rng.normal(size=k) * 10.0 ** rng.integers(-5, 6, size=k)
    special = rng.random(k) < 0.3
    v[special] = SPECIAL_BITS[rng.integers(0, SPECIAL_BITS.size, special.sum())].view(np.float64)
    return v


def text(rng, n):
    """Return a string of n characters, sometimes with a 2-byte UTF-8 character."""
    alphabet = list('abcxyz_/019') + (['\u00e9'] if rng.random() < 0.3 else [])
    return ''.join(rng.choice(alphabet, size=n)) if n else ''


def stamp(ts, rng):
    T = ts.types
    return T['builtin_interfaces/msg/Time'](
        sec=int(rng.integers(-(2**31), 2**31)), nanosec=int(rng.integers(0, 10**9))
    )


def header(ts, rng, frame_len=None):
    n = int(rng.choice(FRAME_LENGTHS)) if frame_len is None else frame_len
    return ts.types['std_msgs/msg/Header'](stamp=stamp(ts, rng), frame_id=text(rng, n))


def vec(ts, v):
    return ts.types['geometry_msgs/msg/Vector3'](x=float(v[0]), y=float(v[1]), z=float(v[2]))


def quat(ts, v):
    return ts.types['geometry_msgs/msg/Quaternion'](
        x=float(v[0]), y=float(v[1]), z=float(v[2]), w=float(v[3])
    )


def random_message(ts, rng, msgtype, frame_len=None):
    T = ts.types
    if msgtype == POSE:
        v = floats(rng, 7)
        pose = T['geometry_msgs/msg/Pose'](
            position=T['geometry_msgs/msg/Point'](x=float(v[0]), y=float(v[1]), z=float(v[2])),
            orientation=quat(ts, v[3:]),
        )
        return T[POSE](header=header(ts, rng, frame_len), pose=pose)
    if msgtype in (TWIST, ACCEL):
        v = floats(rng, 6)
        inner, field = (
            ('geometry_msgs/msg/Twist', 'twist')
            if msgtype == TWIST
            else ('geometry_msgs/msg/Accel', 'accel')
        )
        body = T[inner](linear=vec(ts, v[:3]), angular=vec(ts, v[3:]))
        return T[msgtype](header=header(ts, rng, frame_len), **{field: body})
    if msgtype == JS:
        k = int(rng.choice([0, 1, 6, 7]))
        return T[JS](
            header=header(ts, rng, frame_len),
            name=[text(rng, int(rng.integers(0, 8))) for _ in range(int(rng.integers(0, 7)))],
            position=floats(rng, int(rng.choice([0, k]))),
            velocity=floats(rng, int(rng.choice([0, k, 3]))),
            effort=floats(rng, k),
        )
    if msgtype == F64A:
        dims = [
            T['std_msgs/msg/MultiArrayDimension'](
                label=text(rng, int(rng.integers(0, 6))),
                size=int(rng.integers(0, 2**32)),
                stride=int(rng.integers(0, 2**32)),
            )
            for _ in range(int(rng.integers(0, 3)))
        ]
        layout = T['std_msgs/msg/MultiArrayLayout'](
            dim=dims, data_offset=int(rng.integers(0, 2**32))
        )
        return T[F64A](layout=layout, data=floats(rng, int(rng.choice([0, 1, 6, 9]))))
    assert msgtype == TRAJ
    points = []
    for _ in range(int(rng.integers(0, 5))):
        points.append(
            T['trajectory_msgs/msg/MultiDOFJointTrajectoryPoint'](
                transforms=[
                    T['geometry_msgs/msg/Transform'](
                        translation=vec(ts, floats(rng, 3)), rotation=quat(ts, floats(rng, 4))
                    )
                    for _ in range(int(rng.integers(0, 3)))
                ],
                velocities=[
                    T['geometry_msgs/msg/Twist'](
                        linear=vec(ts, floats(rng, 3)), angular=vec(ts, floats(rng, 3))
                    )
                    for _ in range(int(rng.integers(0, 3)))
                ],
                accelerations=[
                    T['geometry_msgs/msg/Twist'](
                        linear=vec(ts, floats(rng, 3)), angular=vec(ts, floats(rng, 3))
                    )
                    for _ in range(int(rng.integers(0, 3)))
                ],
                time_from_start=T['builtin_interfaces/msg/Duration'](
                    sec=int(rng.integers(-5, 5)), nanosec=int(rng.integers(0, 10**9))
                ),
            )
        )
    return T[TRAJ](
        header=header(ts, rng, frame_len),
        joint_names=[text(rng, int(rng.integers(0, 9))) for _ in range(int(rng.integers(0, 3)))],
        points=points,
    )


def ns(t):
    return int(t.sec) * 10**9 + int(t.nanosec)


def bits(a):
    return np.ascontiguousarray(np.asarray(a, dtype=np.float64)).view(np.uint64)


def xyz(v):
    return [v.x, v.y, v.z]


def xyzw(q):
    return [q.x, q.y, q.z, q.w]


def check_batch(msgtype, batch, msgs):
    """Check that the fast batch holds what rosbags decoded (floats compared as bit patterns)."""
    assert len(batch) == len(msgs)
    if msgtype in (POSE, TWIST, ACCEL, JS, TRAJ):
        assert batch.stamp.tolist() == [ns(m.header.stamp) for m in msgs]
        assert list(batch.frame_id) == [m.header.frame_id for m in msgs]
    if msgtype == POSE:
        np.testing.assert_array_equal(
            bits(batch.position), bits([xyz(m.pose.position) for m in msgs]).reshape(-1, 3)
        )
        np.testing.assert_array_equal(
            bits(batch.orientation), bits([xyzw(m.pose.orientation) for m in msgs]).reshape(-1, 4)
        )
    elif msgtype in (TWIST, ACCEL):
        body = [m.twist if msgtype == TWIST else m.accel for m in msgs]
        np.testing.assert_array_equal(
            bits(batch.linear), bits([xyz(b.linear) for b in body]).reshape(-1, 3)
        )
        np.testing.assert_array_equal(
            bits(batch.angular), bits([xyz(b.angular) for b in body]).reshape(-1, 3)
        )
    elif msgtype == JS:
        assert list(batch.name) == [tuple(m.name) for m in msgs]
        for f in ('position', 'velocity', 'effort'):
            r = getattr(batch, f)
            assert r.lengths.tolist() == [len(getattr(m, f)) for m in msgs]
            for i, m in enumerate(msgs):
                np.testing.assert_array_equal(bits(r.row(i)), bits(getattr(m, f)))
    elif msgtype == F64A:
        assert list(batch.dim) == [
            tuple((d.label, d.size, d.stride) for d in m.layout.dim) for m in msgs
        ]
        assert batch.data_offset.tolist() == [m.layout.data_offset for m in msgs]
        for i, m in enumerate(msgs):
            np.testing.assert_array_equal(bits(batch.data.row(i)), bits(m.data))
    else:
        assert list(batch.joint_names) == [tuple(m.joint_names) for m in msgs]
        assert batch.time_from_start.lengths.tolist() == [len(m.points) for m in msgs]
        pts = [p for m in msgs for p in m.points]
        assert batch.time_from_start.values.tolist() == [ns(p.time_from_start) for p in pts]
        for f in ('transforms', 'velocities', 'accelerations'):
            r = getattr(batch, f)
            assert r.lengths.tolist() == [len(getattr(p, f)) for p in pts]
        want_tf = [xyz(t.translation) + xyzw(t.rotation) for p in pts for t in p.transforms]
        np.testing.assert_array_equal(
            bits(batch.transforms.values), bits(want_tf).reshape(-1, 7)
        )
        for f in ('velocities', 'accelerations'):
            want = [xyz(t.linear) + xyz(t.angular) for p in pts for t in getattr(p, f)]
            np.testing.assert_array_equal(
                bits(getattr(batch, f).values), bits(want).reshape(-1, 6)
            )


ALL_TYPES = [POSE, TWIST, ACCEL, JS, F64A, TRAJ]


def make(ts, msgtype, n, seed):
    rng = np.random.default_rng(seed)
    msgs = [random_message(ts, rng, msgtype) for _ in range(n)]
    raw = [bytes(ts.serialize_cdr(m, msgtype)) for m in msgs]
    return msgs, raw


@pytest.mark.parametrize('msgtype', ALL_TYPES)
def test_decode_matches_rosbags_on_random_mixed_batches(ts, msgtype):
    msgs, raw = make(ts, msgtype, 300, seed=ALL_TYPES.index(msgtype))
    assert len({len(r) for r in raw}) > 1  # lengths (and so layouts) are mixed in the batch
    batch = cdr.decode(msgtype, raw)
    assert batch.fallback == 0  # all of them took the fast path
    check_batch(msgtype, batch, [ts.deserialize_cdr(r, msgtype) for r in raw])


@pytest.mark.parametrize('msgtype', ALL_TYPES)
def test_encode_gives_rosbags_bytes(ts, msgtype):
    msgs, raw = make(ts, msgtype, 300, seed=100 + ALL_TYPES.index(msgtype))
    batch = cdr.decode(msgtype, raw)
    out = cdr.encode(batch)
    assert [len(b) for b in out] == [len(r) for r in raw]
    assert out == raw


@pytest.mark.parametrize('msgtype', [POSE, TWIST, ACCEL])
@pytest.mark.parametrize('frame_len', FRAME_LENGTHS)
def test_each_frame_id_length_alone(ts, msgtype, frame_len):
    rng = np.random.default_rng(frame_len)
    msgs = [random_message(ts, rng, msgtype, frame_len) for _ in range(20)]
    raw = [bytes(ts.serialize_cdr(m, msgtype)) for m in msgs]
    batch = cdr.decode(msgtype, raw)
    check_batch(msgtype, batch, msgs)
    assert cdr.encode(batch) == raw


def test_concatenated_buffer_with_offsets(ts):
    msgs, raw = make(ts, JS, 50, seed=7)
    offsets = np.concatenate([[0], np.cumsum([len(r) for r in raw])])
    batch = cdr.decode(JS, b''.join(raw), offsets)
    check_batch(JS, batch, msgs)


def test_big_endian_and_padded_payloads_take_the_library_path(ts):
    msgs, raw = make(ts, POSE, 40, seed=8)
    big = [bytes(ts.serialize_cdr(m, POSE, little_endian=False)) for m in msgs[:10]]
    padded = [r + b'\0' * (i % 4) for i, r in enumerate(raw[10:20])]  # up to 3 pad bytes: fast
    mixed = big + padded + raw[20:]
    batch = cdr.decode(POSE, mixed)
    assert batch.fallback == 10
    check_batch(POSE, batch, msgs)


def test_undecodable_payload_raises(ts):
    _, raw = make(ts, TWIST, 3, seed=9)
    with pytest.raises(cdr.CdrError, match='message 1'):
        cdr.decode(TWIST, [raw[0], raw[1][:-9], raw[2]])
    with pytest.raises(cdr.CdrError):
        cdr.decode(TWIST, [raw[0] + b'\0' * 4])  # more trailing bytes than padding can be
    with pytest.raises(KeyError):
        cdr.decode('std_msgs/msg/String', raw)


def test_joint_state_encoder_from_arrays(ts):
    rng = np.random.default_rng(10)
    n = 64
    stamps = rng.integers(0, 2**31 * 10**9, n)
    names = [f'leg{i}' for i in range(1, 7)]
    pos, vel, eff = floats(rng, n * 6).reshape(n, 6), np.zeros((n, 0)), floats(rng, n * 6)
    eff = eff.reshape(n, 6)
    out = cdr.encode_joint_state(stamps, 'stewart_base', names, pos, vel, eff)
    T = ts.types
    for i in range(n):
        want = T[JS](
            header=T['std_msgs/msg/Header'](
                stamp=T['builtin_interfaces/msg/Time'](
                    sec=int(stamps[i]) // 10**9, nanosec=int(stamps[i]) % 10**9
                ),
                frame_id='stewart_base',
            ),
            name=names,
            position=pos[i],
            velocity=np.zeros(0),
            effort=eff[i],
        )
        assert out[i] == bytes(ts.serialize_cdr(want, JS))
    back = cdr.decode(JS, out)
    assert back.velocity.width() == 0
    np.testing.assert_array_equal(bits(back.position.to_dense(6)), bits(pos))
    np.testing.assert_array_equal(bits(back.effort.to_dense(6)), bits(eff))


def test_float64_multi_array_and_setpoint_encoders(ts):
    rng = np.random.default_rng(11)
    n = 32
    data = floats(rng, n * 6).reshape(n, 6)
    out = cdr.encode_float64_multi_array(data)
    T = ts.types
    layout = T['std_msgs/msg/MultiArrayLayout'](
        dim=[T['std_msgs/msg/MultiArrayDimension'](label='legs', size=6, stride=6)], data_offset=0
    )
    assert out == [bytes(ts.serialize_cdr(T[F64A](layout=layout, data=d), F64A)) for d in data]
    stamps = rng.integers(0, 2**31 * 10**9, n)
    frames = [text(rng, int(k)) for k in rng.choice(FRAME_LENGTHS, n)]
    p, q = floats(rng, 3 * n).reshape(n, 3), floats(rng, 4 * n).reshape(n, 4)
    poses = cdr.encode_pose_stamped(stamps, frames, p, q)
    back = cdr.decode(POSE, poses)
    assert back.stamp.tolist() == stamps.tolist() and list(back.frame_id) == frames
    np.testing.assert_array_equal(bits(back.position), bits(p))
    np.testing.assert_array_equal(bits(back.orientation), bits(q))
    lin, ang = floats(rng, 3 * n).reshape(n, 3), floats(rng, 3 * n).reshape(n, 3)
    for enc, msgtype in ((cdr.encode_twist_stamped, TWIST), (cdr.encode_accel_stamped, ACCEL)):
        back = cdr.decode(msgtype, enc(stamps, 'b', lin, ang))
        np.testing.assert_array_equal(bits(back.linear), bits(lin))
        np.testing.assert_array_equal(bits(back.angular), bits(ang))


def test_trajectory_with_several_points(ts):
    rng = np.random.default_rng(12)
    n, p = 5, 4
    stamps = rng.integers(0, 2**31 * 10**9, n)
    tfs = rng.integers(0, 10**10, (n, p))
    tf, v, a = (floats(rng, n * p * w).reshape(n, p, w) for w in (7, 6, 6))
    out = cdr.encode_multidof_joint_trajectory(stamps, 'base', ['platform'], tfs, tf, v, a)
    msgs = [ts.deserialize_cdr(b, TRAJ) for b in out]
    assert [len(m.points) for m in msgs] == [p] * n
    assert [bytes(ts.serialize_cdr(m, TRAJ)) for m in msgs] == out
    batch = cdr.decode(TRAJ, out)
    check_batch(TRAJ, batch, msgs)
    assert batch.time_from_start.to_dense(p).tolist() == tfs.tolist()
    np.testing.assert_array_equal(bits(batch.transforms.to_dense(1).reshape(n, p, 7)), bits(tf))


def test_stamp_out_of_int32_seconds_is_refused():
    with pytest.raises(ValueError, match='int32'):
        cdr.encode_twist_stamped([2**31 * 10**9], 'b', np.zeros((1, 3)), np.zeros((1, 3)))


def test_ragged_helpers():
    r = cdr.Ragged.from_rows([[1.0, 2.0], [], [3.0]])
    assert len(r) == 3 and r.lengths.tolist() == [2, 0, 1] and r.width() is None
    assert r.row(2).tolist() == [3.0]
    with pytest.raises(ValueError):
        r.to_dense()
    d = cdr.Ragged.from_dense(np.arange(12.0).reshape(4, 3))
    assert d.width() == 3 and d.to_dense(3).shape == (4, 3)
    empty = cdr.decode(POSE, [])
    assert len(empty) == 0 and empty.position.shape == (0, 3)

"""
Encoding: arrays of N messages to N canonical CDR payloads (rosbags templates filled with NumPy).

One template per layout (string lengths, sequence counts) is serialised by ``rosbags``; the numbers
of every message of that layout are written into copies of it with NumPy.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from stewart_dynamics.bags.cdr.batches import (
    ACCEL_TYPE, AccelStampedBatch, FLOAT64_ARRAY_TYPE, Float64MultiArrayBatch, JOINT_STATE_TYPE,
    JointStateBatch, MultiDOFJointTrajectoryBatch, POSE_TYPE, PoseStampedBatch, Ragged,
    TRAJECTORY_TYPE, TWIST_TYPE, TwistStampedBatch,
)
from stewart_dynamics.bags.cdr.layout import (
    CdrError, INT32, Layout, layout_of, NS, put, split_rows, TIME, typestore,
)

__all__ = [
    'encode',
    'encode_pose_stamped',
    'encode_twist_stamped',
    'encode_accel_stamped',
    'encode_joint_state',
    'encode_float64_multi_array',
    'encode_multidof_joint_trajectory',
    'new_message',
    'encode_messages',
    'encode_joint_trajectory',
    'JOINT_TRAJECTORY_TYPE',
]

#: The joint_trajectory_controller input (legs/joint_trajectory, motors/joint_trajectory).
JOINT_TRAJECTORY_TYPE = 'trajectory_msgs/msg/JointTrajectory'


def _codes(values: Any, n: int, what: str) -> tuple[np.ndarray, list]:
    """Integer code per message of a per-message value (or one value for all) and the uniques."""
    if isinstance(values, (str, tuple)) or values is None:
        return np.zeros(n, dtype=np.int64), [values]
    seq = list(values)
    if len(seq) != n:
        raise ValueError(f'{what}: {len(seq)} values for {n} messages')
    table: dict = {}
    codes = np.fromiter(
        (table.setdefault(v, len(table)) for v in seq), dtype=np.int64, count=n
    )
    return codes, list(table)


def _names(value: Any, n: int, what: str) -> tuple[np.ndarray, list]:
    """Codes of a per-message tuple of strings: one sequence of str for all, or N of them."""
    if value is None:
        return np.zeros(n, dtype=np.int64), [()]
    seq = list(value)
    if all(isinstance(v, str) for v in seq):
        return np.zeros(n, dtype=np.int64), [tuple(seq)]
    return _codes([tuple(v) for v in seq], n, what)


def _stamp_parts(stamp: Any, n: int, what: str = 'stamp') -> np.ndarray:
    ns = np.asarray(stamp, dtype=np.int64).reshape(-1)
    if ns.shape[0] != n:
        raise ValueError(f'{what}: {ns.shape[0]} values for {n} messages')
    t = np.empty(n, dtype=TIME)
    sec = np.floor_divide(ns, NS)
    if n and (sec.min() < INT32[0] or sec.max() > INT32[1]):
        raise ValueError(f'{what}: seconds outside int32')
    t['sec'] = sec
    t['nanosec'] = ns - sec * NS
    return t


def _encode(
    msgtype: str,
    keys: list[np.ndarray],
    template: Callable[[int], Any],
    fill: Callable[[np.ndarray, Layout, np.ndarray], None],
    n: int,
) -> list[bytes]:
    """Group messages by layout key, build one template per group with rosbags, fill with NumPy."""
    if n == 0:
        return []
    key = np.stack(keys, axis=1) if keys else np.zeros((n, 1), dtype=np.int64)
    if bool(np.all(key == key[0])):
        parts = [np.arange(n)]
    else:
        _, inverse = np.unique(key, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        order = np.argsort(inverse, kind='stable')
        parts = np.split(order, np.flatnonzero(np.diff(inverse[order])) + 1)
    ts = typestore()
    out: list = [None] * n if len(parts) > 1 else []
    for idx in parts:
        first = int(idx[0])
        tmpl = bytes(ts.serialize_cdr(template(first), msgtype, little_endian=True))
        lay = layout_of(msgtype, tmpl)
        if lay is None:  # pragma: no cover - rosbags output always fits
            raise CdrError(f'{msgtype}: template does not fit the fast layout')
        # broadcast_to(...).copy() is a block copy; `rows[:] = row` runs a per-byte inner loop
        rows = np.broadcast_to(np.frombuffer(tmpl, dtype=np.uint8), (idx.size, len(tmpl))).copy()
        fill(rows, lay, idx)
        blobs = split_rows(rows)
        if len(parts) == 1:
            return blobs
        for i, b in zip(idx.tolist(), blobs):
            out[i] = b
    return out


def _as_ragged(values: Any, n: int, what: str) -> Ragged:
    if isinstance(values, Ragged):
        r = values
    else:
        a = np.asarray(values, dtype=np.float64)
        if a.ndim != 2:
            raise ValueError(f'{what}: expected shape (N, k) or a Ragged, got {a.shape}')
        r = Ragged.from_dense(a)
    if len(r) != n:
        raise ValueError(f'{what}: {len(r)} rows for {n} messages')
    return r


def _take(r: Ragged, idx: np.ndarray) -> np.ndarray:
    """Rows ``idx`` of a ragged field whose rows all have one length here, (g, k, *item)."""
    k = int(r.offsets[idx[0] + 1] - r.offsets[idx[0]])
    n = len(r)
    if r.offsets[-1] == n * k and bool(np.all(np.diff(r.offsets) == k)):  # dense: no gather
        dense = r.values.reshape((n, k) + r.values.shape[1:])
        if idx.size == n and (n < 2 or bool(np.all(np.diff(idx) == 1))):
            return dense
        return dense[idx]
    return r.values[r.offsets[idx][:, None] + np.arange(k)]


def _header_msg(frame: str) -> Any:
    T = typestore().types
    return T['std_msgs/msg/Header'](
        stamp=T['builtin_interfaces/msg/Time'](sec=0, nanosec=0), frame_id=frame
    )


def _encode_stamped(msgtype: str, stamp: Any, frame_id: Any, values: np.ndarray) -> list[bytes]:
    n = values.shape[0]
    fcodes, frames = _codes(frame_id, n, 'frame_id')
    times = _stamp_parts(stamp, n)
    T = typestore().types
    V = T['geometry_msgs/msg/Vector3']

    def template(i: int) -> Any:
        header = _header_msg(frames[fcodes[i]])
        if msgtype == POSE_TYPE:
            pose = T['geometry_msgs/msg/Pose'](
                position=T['geometry_msgs/msg/Point'](x=0.0, y=0.0, z=0.0),
                orientation=T['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=0.0),
            )
            return T[msgtype](header=header, pose=pose)
        inner = {'geometry_msgs/msg/TwistStamped': ('twist', 'geometry_msgs/msg/Twist'),
                 'geometry_msgs/msg/AccelStamped': ('accel', 'geometry_msgs/msg/Accel')}
        field, sub = inner[msgtype]
        zero = V(x=0.0, y=0.0, z=0.0)
        return T[msgtype](header=header, **{field: T[sub](linear=zero, angular=zero)})

    def fill(rows: np.ndarray, lay: Layout, idx: np.ndarray) -> None:
        put(rows, lay, 'stamp', times[idx])
        put(rows, lay, 'values', values[idx])

    return _encode(msgtype, [fcodes], template, fill, n)


def _vec(a: Any, n: int, w: int, what: str) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    if a.shape != (n, w):
        raise ValueError(f'{what}: expected shape ({n}, {w}), got {a.shape}')
    return a


def encode_pose_stamped(
    stamp: Any, frame_id: Any, position: Any, orientation: Any
) -> list[bytes]:
    """
    Encode N ``geometry_msgs/PoseStamped`` to CDR payloads (list of N bytes).

    ``stamp`` (N,) int [ns]; ``frame_id`` one str or N of them; ``position`` (N, 3),
    ``orientation`` (N, 4) (x, y, z, w) float64, written as given (bit for bit).
    """
    n = np.asarray(stamp).reshape(-1).shape[0]
    values = np.concatenate(
        [_vec(position, n, 3, 'position'), _vec(orientation, n, 4, 'orientation')], axis=1
    )
    return _encode_stamped(POSE_TYPE, stamp, frame_id, values)


def encode_twist_stamped(stamp: Any, frame_id: Any, linear: Any, angular: Any) -> list[bytes]:
    """Encode N ``geometry_msgs/TwistStamped``: ``linear``, ``angular`` (N, 3) float64 as given."""
    n = np.asarray(stamp).reshape(-1).shape[0]
    values = np.concatenate([_vec(linear, n, 3, 'linear'), _vec(angular, n, 3, 'angular')], axis=1)
    return _encode_stamped(TWIST_TYPE, stamp, frame_id, values)


def encode_accel_stamped(stamp: Any, frame_id: Any, linear: Any, angular: Any) -> list[bytes]:
    """Encode N ``geometry_msgs/AccelStamped``: ``linear``, ``angular`` (N, 3) float64 as given."""
    n = np.asarray(stamp).reshape(-1).shape[0]
    values = np.concatenate([_vec(linear, n, 3, 'linear'), _vec(angular, n, 3, 'angular')], axis=1)
    return _encode_stamped(ACCEL_TYPE, stamp, frame_id, values)


def encode_joint_state(
    stamp: Any,
    frame_id: Any,
    name: Any,
    position: Any,
    velocity: Any,
    effort: Any,
) -> list[bytes]:
    """
    Encode N ``sensor_msgs/JointState`` to CDR payloads (list of N bytes).

    ``stamp`` (N,) int [ns]; ``frame_id`` one str or N; ``name`` one sequence of str for all or
    N of them; ``position``/``velocity``/``effort``: (N, k) float64 (k may be 0) or :class:`Ragged`
    with N rows. Values are written as given.
    """
    n = np.asarray(stamp).reshape(-1).shape[0]
    times = _stamp_parts(stamp, n)
    fcodes, frames = _codes(frame_id, n, 'frame_id')
    ncodes, names = _names(name, n, 'name')
    arrays = {
        'position': _as_ragged(position, n, 'position'),
        'velocity': _as_ragged(velocity, n, 'velocity'),
        'effort': _as_ragged(effort, n, 'effort'),
    }
    T = typestore().types

    def template(i: int) -> Any:
        z = {f: np.zeros(int(r.offsets[i + 1] - r.offsets[i])) for f, r in arrays.items()}
        return T[JOINT_STATE_TYPE](
            header=_header_msg(frames[fcodes[i]]), name=list(names[ncodes[i]]), **z
        )

    def fill(rows: np.ndarray, lay: Layout, idx: np.ndarray) -> None:
        put(rows, lay, 'stamp', times[idx])
        for f, r in arrays.items():
            put(rows, lay, f, _take(r, idx))

    keys = [fcodes, ncodes] + [r.lengths for r in arrays.values()]
    return _encode(JOINT_STATE_TYPE, keys, template, fill, n)


def encode_float64_multi_array(
    data: Any, dim: Any = (('legs', 6, 6),), data_offset: Any = 0
) -> list[bytes]:
    """
    Encode N ``std_msgs/Float64MultiArray`` to CDR payloads (list of N bytes).

    ``data``: (N, k) float64 or :class:`Ragged`; ``dim``: one tuple of ``(label, size, stride)``
    for all (default one dimension "legs" of 6, as the node publishes) or N of them;
    ``data_offset``: one int or (N,). Nothing is checked against the data length.
    """
    r = data if isinstance(data, Ragged) else None
    n = len(r) if r is not None else np.asarray(data).shape[0]
    r = _as_ragged(data, n, 'data')
    dims = list(dim)
    if all(isinstance(d, (tuple, list)) and len(d) == 3 and isinstance(d[0], str) for d in dims):
        dcodes, dtable = np.zeros(n, dtype=np.int64), [tuple(tuple(d) for d in dims)]
    else:
        dcodes, dtable = _codes([tuple(tuple(x) for x in d) for d in dims], n, 'dim')
    offs = np.broadcast_to(np.asarray(data_offset, dtype=np.int64), (n,))
    T = typestore().types

    def template(i: int) -> Any:
        dm = [
            T['std_msgs/msg/MultiArrayDimension'](label=lb, size=int(s), stride=int(st))
            for lb, s, st in dtable[dcodes[i]]
        ]
        return T[FLOAT64_ARRAY_TYPE](
            layout=T['std_msgs/msg/MultiArrayLayout'](dim=dm, data_offset=int(offs[i])),
            data=np.zeros(int(r.offsets[i + 1] - r.offsets[i])),
        )

    def fill(rows: np.ndarray, lay: Layout, idx: np.ndarray) -> None:
        put(rows, lay, 'data', _take(r, idx))

    return _encode(FLOAT64_ARRAY_TYPE, [dcodes, offs, r.lengths], template, fill, n)


def _encode_trajectory(batch: MultiDOFJointTrajectoryBatch) -> list[bytes]:
    n = len(batch)
    times = _stamp_parts(batch.stamp, n)
    fcodes, frames = _codes(batch.frame_id, n, 'frame_id')
    ncodes, names = _codes([tuple(v) for v in batch.joint_names], n, 'joint_names')
    po = batch.time_from_start.offsets
    if len(batch.transforms) != po[-1] or len(batch.velocities) != po[-1] or len(
        batch.accelerations
    ) != po[-1]:
        raise ValueError('transforms/velocities/accelerations must have one row per point')
    per_point = np.stack(
        [batch.transforms.lengths, batch.velocities.lengths, batch.accelerations.lengths], axis=1
    )
    scodes, shapes = _codes(
        [per_point[po[i]:po[i + 1]].tobytes() for i in range(n)], n, 'points'
    )
    tfs_parts = _stamp_parts(batch.time_from_start.values, int(po[-1]), 'time_from_start')
    T = typestore().types
    V = T['geometry_msgs/msg/Vector3']
    zero_v = V(x=0.0, y=0.0, z=0.0)
    zero_tw = T['geometry_msgs/msg/Twist'](linear=zero_v, angular=zero_v)
    zero_tf = T['geometry_msgs/msg/Transform'](
        translation=zero_v, rotation=T['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=0.0, w=0.0)
    )
    Duration = T['builtin_interfaces/msg/Duration']
    Point = T['trajectory_msgs/msg/MultiDOFJointTrajectoryPoint']

    def template(i: int) -> Any:
        counts = np.frombuffer(shapes[scodes[i]], dtype=per_point.dtype).reshape(-1, 3)
        points = [
            Point(
                transforms=[zero_tf] * int(c[0]),
                velocities=[zero_tw] * int(c[1]),
                accelerations=[zero_tw] * int(c[2]),
                time_from_start=Duration(sec=0, nanosec=0),
            )
            for c in counts
        ]
        return T[TRAJECTORY_TYPE](
            header=_header_msg(frames[fcodes[i]]),
            joint_names=list(names[ncodes[i]]),
            points=points,
        )

    def fill(rows: np.ndarray, lay: Layout, idx: np.ndarray) -> None:
        put(rows, lay, 'stamp', times[idx])
        k = int(po[idx[0] + 1] - po[idx[0]])
        pts = po[idx][:, None] + np.arange(k)  # (g, k) point indices
        put(rows, lay, 'time_from_start', tfs_parts[pts])
        for f in ('transforms', 'velocities', 'accelerations'):
            r = getattr(batch, f)
            m = int(r.offsets[pts[0, -1] + 1] - r.offsets[pts[0, 0]]) if k else 0
            if m:
                start = r.offsets[pts[:, 0]]
                put(rows, lay, f, r.values[start[:, None] + np.arange(m)])

    return _encode(TRAJECTORY_TYPE, [fcodes, ncodes, scodes], template, fill, n)


def encode_multidof_joint_trajectory(
    stamp: Any,
    frame_id: Any,
    joint_names: Any,
    time_from_start: Any,
    transforms: Any,
    velocities: Any,
    accelerations: Any,
) -> list[bytes]:
    """
    Encode N ``trajectory_msgs/MultiDOFJointTrajectory`` of P points each, one DOF per point.

    ``stamp`` (N,) int [ns]; ``frame_id`` one str or N; ``joint_names`` one sequence of str or N;
    ``time_from_start`` (N, P) int [ns]; ``transforms`` (N, P, 7) (translation, rotation x, y, z,
    w); ``velocities``, ``accelerations`` (N, P, 6) (linear, angular), as given. Other shapes
    (ragged points, several or no transforms per point): build a
    :class:`MultiDOFJointTrajectoryBatch` and use :func:`encode`.
    """
    tfs = np.asarray(time_from_start, dtype=np.int64)
    n, p = tfs.shape
    ncodes, names = _names(joint_names, n, 'joint_names')
    jn = np.empty(n, dtype=object)
    for i in range(n):
        jn[i] = names[ncodes[i]]
    point_offs = np.arange(n * p + 1, dtype=np.int64)
    batch = MultiDOFJointTrajectoryBatch(
        stamp=np.asarray(stamp, dtype=np.int64),
        frame_id=np.asarray([frame_id] * n if isinstance(frame_id, str) else frame_id, object),
        joint_names=jn,
        time_from_start=Ragged.from_dense(tfs),
        transforms=Ragged(np.asarray(transforms, np.float64).reshape(n * p, 7), point_offs),
        velocities=Ragged(np.asarray(velocities, np.float64).reshape(n * p, 6), point_offs),
        accelerations=Ragged(np.asarray(accelerations, np.float64).reshape(n * p, 6), point_offs),
    )
    return _encode_trajectory(batch)


def encode_joint_trajectory(
    stamp: int,
    joint_names: Any,
    time_from_start: Any,
    positions: Any,
    velocities: Any,
    accelerations: Any,
    effort: Any,
    frame_id: str = '',
) -> bytes:
    """
    Encode one ``trajectory_msgs/JointTrajectory`` of P points and k joints to a CDR payload.

    ``stamp`` [ns] (header; 0 is "start now"); ``joint_names`` k str; ``time_from_start`` (P,)
    int [ns]; ``positions``, ``velocities``, ``accelerations``, ``effort`` (P, k) float64, written
    as given. One message per trajectory (tens of them per second), so this is the ``rosbags``
    serialiser itself, the reference the vectorised encoders are tested against.
    """
    T = typestore().types
    Duration = T['builtin_interfaces/msg/Duration']
    Point = T['trajectory_msgs/msg/JointTrajectoryPoint']
    tfs = np.asarray(time_from_start, dtype=np.int64).reshape(-1)
    arrays = [np.asarray(a, dtype=np.float64).reshape(tfs.shape[0], -1)
              for a in (positions, velocities, accelerations, effort)]
    points = []
    for k, t in enumerate(tfs.tolist()):
        sec, nanosec = divmod(t, NS)
        p, v, a, e = (np.ascontiguousarray(x[k]) for x in arrays)
        points.append(Point(positions=p, velocities=v, accelerations=a, effort=e,
                            time_from_start=Duration(sec=int(sec), nanosec=int(nanosec))))
    times = _stamp_parts(stamp, 1)
    header = T['std_msgs/msg/Header'](
        stamp=T['builtin_interfaces/msg/Time'](
            sec=int(times['sec'][0]), nanosec=int(times['nanosec'][0])
        ),
        frame_id=frame_id,
    )
    msg = T[JOINT_TRAJECTORY_TYPE](header=header, joint_names=list(joint_names), points=points)
    return bytes(typestore().serialize_cdr(msg, JOINT_TRAJECTORY_TYPE, little_endian=True))


def encode(batch: Any) -> list[bytes]:
    """
    Encode a ``*Batch`` (as :func:`decode` returns) back to N CDR payloads (list of bytes).

    Canonical CDR as ``rosbags`` writes it (no trailing padding); for payloads that were canonical
    and whose ``nanosec`` fields were below 10**9 this gives the input bytes back.
    """
    if isinstance(batch, PoseStampedBatch):
        return encode_pose_stamped(batch.stamp, batch.frame_id, batch.position, batch.orientation)
    if isinstance(batch, TwistStampedBatch):
        return encode_twist_stamped(batch.stamp, batch.frame_id, batch.linear, batch.angular)
    if isinstance(batch, AccelStampedBatch):
        return encode_accel_stamped(batch.stamp, batch.frame_id, batch.linear, batch.angular)
    if isinstance(batch, JointStateBatch):
        return encode_joint_state(
            batch.stamp, batch.frame_id, batch.name, batch.position, batch.velocity, batch.effort
        )
    if isinstance(batch, Float64MultiArrayBatch):
        return encode_float64_multi_array(batch.data, batch.dim, batch.data_offset)
    if isinstance(batch, MultiDOFJointTrajectoryBatch):
        return _encode_trajectory(batch)
    raise TypeError(f'cannot encode {type(batch).__name__}')


# ------------------------------------------------------- the fallback: any type, one at a time

_BASE_DEFAULTS = {'string': '', 'bool': False, 'float32': 0.0, 'float64': 0.0}


def _default(node: Any) -> Any:
    kind, spec = node
    ts = typestore()
    if kind.name == 'BASE':
        name = spec[0]
        return _BASE_DEFAULTS.get(name, 0)
    if kind.name == 'NAME':
        return new_message(spec)
    if kind.name == 'SEQUENCE':
        inner = spec[0]
        if inner[0].name == 'BASE' and inner[1][0] not in ('string', 'bool'):
            return np.zeros(0, dtype=ts.types.get(inner[1][0], inner[1][0]))
        return []
    # ARRAY: a fixed-length array
    inner, length = spec
    if inner[0].name == 'BASE' and inner[1][0] not in ('string', 'bool'):
        return np.zeros(length, dtype=inner[1][0])
    return [_default(inner) for _ in range(length)]


def new_message(msgtype: str) -> Any:
    """
    Return a rosbags message object of ``msgtype`` with every field at its default.

    Numbers 0, strings empty, sequences empty (NumPy arrays for numbers, as rosbags holds them),
    nested messages default-valued; the fields are then set by attribute, as on rclpy messages.
    """
    ts = typestore()
    _, fields = ts.fielddefs[msgtype]
    return ts.types[msgtype](**{name: _default(node) for name, node in fields})


def encode_messages(msgtype: str, messages: Any) -> list[bytes]:
    """
    Encode message objects of any type (e.g. from :func:`new_message`) with rosbags, one by one.

    The fallback of this codec for the types it has no vectorised layout for
    (``visualization_msgs/msg/MarkerArray``, ``std_msgs/msg/String``); canonical CDR as rosbags
    writes it.
    """
    ts = typestore()
    return [bytes(ts.serialize_cdr(m, msgtype, little_endian=True)) for m in messages]

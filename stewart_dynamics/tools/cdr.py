"""
Vectorised CDR codec for the fixed-layout messages of the bag tools (NumPy, many messages at once).

The format is ROS 2 Jazzy's serialised message as rosbag2 stores it and Fast DDS puts it on the
wire: a 4-byte encapsulation header (``00 01 00 00``: plain CDR, XCDR1, little endian) followed by
the fields, every primitive aligned to its own size (8 at most) counted from the end of the header;
strings are a uint32 length that includes the terminating NUL, the bytes and the NUL; sequences a
uint32 count and the elements (a float64 sequence is 8-aligned only when it is not empty); up to 3
padding bytes may follow the last field.

Decoding groups the messages of a batch by byte length and then by *layout* (every string length
and sequence count, and so every field offset). Inside a group the offsets are the same for all
messages, so each field is one strided NumPy copy over the group; strings (frame ids, joint names)
are decoded once per distinct value. A message that does not fit (big endian, a malformed or
unusual layout, more than ``_MAX_LAYOUTS`` layouts of one length) goes to the library:
``rosbags``' ``deserialize_cdr`` (Jazzy type store) decodes it, its ``serialize_cdr`` writes it
back canonically and that is read by the same layout code, so the arrays are the same either way.
Encoding builds one template per layout with ``rosbags``' serializer (zeros in the numbers) and
fills the numbers of all messages of the layout with NumPy.

Shapes are batch first (N messages). Stamps and durations become int64 nanoseconds
(``sec * 10**9 + nanosec``; on encoding ``sec = ns // 10**9`` and ``nanosec = ns % 10**9``, so
``sec`` must fit int32). The codec moves numbers and does not interpret them: no frames, units,
quaternion normalisation or finiteness checks; NaN and inf (any bit pattern) are carried bit for
bit. Strings are UTF-8 and returned as ``str`` in object arrays (one shared object per distinct
value).
"""

from __future__ import annotations

from dataclasses import dataclass
import functools
from typing import Any, Callable, Sequence

import numpy as np

__all__ = [
    'CdrError',
    'Ragged',
    'PoseStampedBatch',
    'TwistStampedBatch',
    'AccelStampedBatch',
    'JointStateBatch',
    'Float64MultiArrayBatch',
    'MultiDOFJointTrajectoryBatch',
    'FAST_TYPES',
    'decode',
    'encode',
    'encode_pose_stamped',
    'encode_twist_stamped',
    'encode_accel_stamped',
    'encode_joint_state',
    'encode_float64_multi_array',
    'encode_multidof_joint_trajectory',
    'split_rows',
]

POSE_TYPE = 'geometry_msgs/msg/PoseStamped'
TWIST_TYPE = 'geometry_msgs/msg/TwistStamped'
ACCEL_TYPE = 'geometry_msgs/msg/AccelStamped'
JOINT_STATE_TYPE = 'sensor_msgs/msg/JointState'
FLOAT64_ARRAY_TYPE = 'std_msgs/msg/Float64MultiArray'
TRAJECTORY_TYPE = 'trajectory_msgs/msg/MultiDOFJointTrajectory'

_NS = 1_000_000_000
_INT32 = (-(2**31), 2**31 - 1)
#: Distinct layouts tried per byte length before the rest of that length goes to the library.
_MAX_LAYOUTS = 64
_TIME = np.dtype([('sec', '<i4'), ('nanosec', '<u4')])
_ITEM_BYTES = {'f8': 8, 'time': 8, 'u4': 4}
_ITEM_ALIGN = {'f8': 8, 'time': 4, 'u4': 4}  # a Time/Duration is int32 + uint32


class CdrError(ValueError):
    """A payload that neither the fast path nor the library decodes (one-line message)."""


@functools.lru_cache(maxsize=1)
def _typestore() -> Any:
    from rosbags.typesys import get_typestore, Stores

    return get_typestore(Stores.ROS2_JAZZY)


# ------------------------------------------------------------------------------------ containers


@dataclass(frozen=True, eq=False)
class Ragged:
    """
    Rows of varying length, batch first: row ``i`` is ``values[offsets[i]:offsets[i + 1]]``.

    ``values`` has shape (M, *item) (item () for a float64[] field, (7,) for transforms, ...),
    ``offsets`` shape (N + 1,) int64 with ``offsets[0] == 0`` and ``offsets[-1] == M``.
    """

    values: np.ndarray
    offsets: np.ndarray

    def __len__(self) -> int:
        return int(self.offsets.shape[0]) - 1

    @property
    def lengths(self) -> np.ndarray:
        """Return the row lengths, shape (N,) int64."""
        return np.diff(self.offsets)

    def width(self) -> int | None:
        """Return the common row length, or None when rows differ (0 for an empty batch)."""
        lengths = self.lengths
        if lengths.size == 0:
            return 0
        return int(lengths[0]) if bool(np.all(lengths == lengths[0])) else None

    def row(self, i: int) -> np.ndarray:
        """Return row ``i`` (a view), shape (length, *item)."""
        return self.values[self.offsets[i]:self.offsets[i + 1]]

    def to_dense(self, width: int | None = None) -> np.ndarray:
        """
        Return the rows as one array of shape (N, width, *item) (a view of ``values``).

        Raises ValueError if the rows are not all of length ``width`` (of one common length when
        ``width`` is None).
        """
        w = self.width()
        if w is None or (width is not None and len(self) and w != width):
            raise ValueError(
                f'rows of lengths {sorted(set(self.lengths.tolist()))[:8]} are not all '
                f'{width if width is not None else "of one length"}'
            )
        if width is not None:
            w = width
        return self.values.reshape((len(self), w) + self.values.shape[1:])

    @classmethod
    def from_dense(cls, array: Any) -> 'Ragged':
        """Wrap an array of shape (N, W, *item) as N rows of length W (no copy when possible)."""
        a = np.asarray(array)
        if a.ndim < 2:
            raise ValueError(f'expected an array of shape (N, W, ...), got {a.shape}')
        n, w = a.shape[0], a.shape[1]
        return cls(a.reshape((n * w,) + a.shape[2:]), np.arange(n + 1, dtype=np.int64) * w)

    @classmethod
    def from_rows(cls, rows: Sequence[Any], item_shape: tuple = ()) -> 'Ragged':
        """Build from a sequence of N arrays of shape (length_i, *item_shape) (copies)."""
        arrs = [np.asarray(r, dtype=np.float64).reshape((-1,) + item_shape) for r in rows]
        offsets = np.zeros(len(arrs) + 1, dtype=np.int64)
        if arrs:
            offsets[1:] = np.cumsum([a.shape[0] for a in arrs])
            values = np.concatenate(arrs)
        else:
            values = np.empty((0,) + item_shape)
        return cls(values, offsets)


@dataclass(frozen=True, eq=False)
class PoseStampedBatch:
    """
    N ``geometry_msgs/PoseStamped``.

    ``stamp`` (N,) int64 [ns], ``frame_id`` (N,) object (str), ``position`` (N, 3) and
    ``orientation`` (N, 4) float64 (x, y, z, w) as stored: no frame, unit or norm is implied or
    checked. ``fallback``: how many of the N messages were decoded by the library.
    """

    stamp: np.ndarray
    frame_id: np.ndarray
    position: np.ndarray
    orientation: np.ndarray
    fallback: int = 0

    def __len__(self) -> int:
        return int(self.stamp.shape[0])


@dataclass(frozen=True, eq=False)
class TwistStampedBatch:
    """
    N ``geometry_msgs/TwistStamped``.

    ``stamp`` (N,) int64 [ns], ``frame_id`` (N,) object, ``linear`` (N, 3), ``angular`` (N, 3)
    float64, not interpreted. ``fallback``: messages decoded by the library.
    """

    stamp: np.ndarray
    frame_id: np.ndarray
    linear: np.ndarray
    angular: np.ndarray
    fallback: int = 0

    def __len__(self) -> int:
        return int(self.stamp.shape[0])


@dataclass(frozen=True, eq=False)
class AccelStampedBatch:
    """
    N ``geometry_msgs/AccelStamped``.

    ``stamp`` (N,) int64 [ns], ``frame_id`` (N,) object, ``linear`` (N, 3), ``angular`` (N, 3)
    float64, not interpreted. ``fallback``: messages decoded by the library.
    """

    stamp: np.ndarray
    frame_id: np.ndarray
    linear: np.ndarray
    angular: np.ndarray
    fallback: int = 0

    def __len__(self) -> int:
        return int(self.stamp.shape[0])


@dataclass(frozen=True, eq=False)
class JointStateBatch:
    """
    N ``sensor_msgs/JointState``.

    ``stamp`` (N,) int64 [ns], ``frame_id`` (N,) object (str), ``name`` (N,) object (tuple of
    str), ``position``/``velocity``/``effort``: :class:`Ragged` float64 (lengths may differ per
    message and per field, 0 included; ``.to_dense(6)`` gives (N, 6)). Not interpreted.
    ``fallback``: messages decoded by the library.
    """

    stamp: np.ndarray
    frame_id: np.ndarray
    name: np.ndarray
    position: Ragged
    velocity: Ragged
    effort: Ragged
    fallback: int = 0

    def __len__(self) -> int:
        return int(self.stamp.shape[0])


@dataclass(frozen=True, eq=False)
class Float64MultiArrayBatch:
    """
    N ``std_msgs/Float64MultiArray``.

    ``dim`` (N,) object: per message the tuple of ``(label, size, stride)`` of ``layout.dim``;
    ``data_offset`` (N,) int64; ``data`` :class:`Ragged` float64. Not interpreted.
    ``fallback``: messages decoded by the library.
    """

    dim: np.ndarray
    data_offset: np.ndarray
    data: Ragged
    fallback: int = 0

    def __len__(self) -> int:
        return int(self.data_offset.shape[0])


@dataclass(frozen=True, eq=False)
class MultiDOFJointTrajectoryBatch:
    """
    N ``trajectory_msgs/MultiDOFJointTrajectory`` with P points in all.

    ``stamp`` (N,) int64 [ns], ``frame_id`` (N,) object, ``joint_names`` (N,) object (tuple of
    str). ``time_from_start``: :class:`Ragged` over messages, values (P,) int64 [ns] (its offsets
    say which points belong to which message). Over the P points: ``transforms`` :class:`Ragged`
    values (T, 7) (translation x, y, z, rotation x, y, z, w), ``velocities`` and ``accelerations``
    :class:`Ragged` values (V, 6) / (A, 6) (linear x, y, z, angular x, y, z). Not interpreted.
    ``fallback``: messages decoded by the library.
    """

    stamp: np.ndarray
    frame_id: np.ndarray
    joint_names: np.ndarray
    time_from_start: Ragged
    transforms: Ragged
    velocities: Ragged
    accelerations: Ragged
    fallback: int = 0

    def __len__(self) -> int:
        return int(self.stamp.shape[0])


# ------------------------------------------------------------------------------- layout walking


class _Misfit(Exception):
    """The message does not fit the fast layout (internal)."""


class _Layout:
    """Offsets of one message's fields; valid for every message with the same ``keys`` bytes."""

    __slots__ = ('end', 'keys', 'num', 'obj', 'counts')

    def __init__(self) -> None:
        self.end = 0
        self.keys: list[int] = [0, 1]  # encapsulation id, then every length/count byte
        self.num: dict[str, tuple[str, list[tuple[int, int]]]] = {}
        self.obj: dict[str, list[tuple[str, int, int]]] = {}
        self.counts: dict[str, list[int]] = {}


class _Cursor:
    """Walk one message (bytes) and record its layout; alignment counts from byte 4."""

    __slots__ = ('b', 'pos', 'size', 'lay')

    def __init__(self, b: bytes, lay: _Layout) -> None:
        self.b = b
        self.pos = 4
        self.size = len(b)
        self.lay = lay

    def _align(self, a: int) -> None:
        self.pos += -(self.pos - 4) % a

    def _need(self, k: int) -> None:
        if self.pos + k > self.size:
            raise _Misfit

    def count(self, name: str | None = None, item: int = 1) -> int:
        """Read a uint32 length or element count, a layout key; ``item``: least element size."""
        self._align(4)
        self._need(4)
        p = self.pos
        v = int.from_bytes(self.b[p:p + 4], 'little')
        self.lay.keys.extend((p, p + 1, p + 2, p + 3))
        self.pos = p + 4
        if v * item > self.size - self.pos:
            raise _Misfit
        if name is not None:
            self.lay.counts.setdefault(name, []).append(v)
        return v

    def string(self, name: str) -> None:
        n = self.count(item=1)
        if n < 1 or self.b[self.pos + n - 1] != 0:
            raise _Misfit
        self.lay.keys.append(self.pos + n - 1)
        self.lay.obj.setdefault(name, []).append(('s', self.pos, n - 1))
        self.pos += n

    def u32_obj(self, name: str) -> None:
        self._align(4)
        self._need(4)
        self.lay.obj.setdefault(name, []).append(('u', self.pos, 4))
        self.pos += 4

    def num(self, name: str, kind: str, k: int = 1) -> None:
        size = _ITEM_BYTES[kind]
        if k:
            self._align(_ITEM_ALIGN[kind])
            self._need(size * k)
        self.lay.num.setdefault(name, (kind, []))[1].append((self.pos, k))
        self.pos += size * k


def _walk_header(c: _Cursor) -> None:
    c.num('stamp', 'time')
    c.string('frame_id')


def _walk_pose(c: _Cursor) -> None:
    _walk_header(c)
    c.num('values', 'f8', 7)


def _walk_twist(c: _Cursor) -> None:
    _walk_header(c)
    c.num('values', 'f8', 6)


def _walk_joint_state(c: _Cursor) -> None:
    _walk_header(c)
    c.lay.obj.setdefault('name', [])
    for _ in range(c.count('name', 8)):
        c.string('name')
    for f in ('position', 'velocity', 'effort'):
        c.num(f, 'f8', c.count(f, 8))


def _walk_f64_array(c: _Cursor) -> None:
    c.lay.obj.setdefault('dim', [])
    for _ in range(c.count('dim', 12)):
        c.string('dim')
        c.u32_obj('dim')
        c.u32_obj('dim')
    c.num('data_offset', 'u4')
    c.num('data', 'f8', c.count('data', 8))


def _walk_trajectory(c: _Cursor) -> None:
    _walk_header(c)
    c.lay.obj.setdefault('joint_names', [])
    for _ in range(c.count('joint_names', 5)):
        c.string('joint_names')
    c.lay.num.setdefault('transforms', ('f8', []))
    c.lay.num.setdefault('velocities', ('f8', []))
    c.lay.num.setdefault('accelerations', ('f8', []))
    c.lay.num.setdefault('time_from_start', ('time', []))
    for _ in range(c.count('points', 20)):
        for f, width in (('transforms', 7), ('velocities', 6), ('accelerations', 6)):
            for _ in range(c.count(f, 8 * width)):
                c.num(f, 'f8', width)
        c.num('time_from_start', 'time')


def _layout(walk: Callable[[_Cursor], None], row: bytes) -> _Layout | None:
    """Return the layout of one message, or None if it does not fit the fast path."""
    if row[:2] != b'\x00\x01':
        return None
    lay = _Layout()
    c = _Cursor(row, lay)
    try:
        walk(c)
    except (_Misfit, IndexError):
        return None
    if not 0 <= len(row) - c.pos <= 3:  # up to 3 padding bytes, as rosbags accepts
        return None
    lay.end = c.pos
    return lay


# ------------------------------------------------------------------------------ group gathering


def _cols(spans: list[tuple[int, int]], size: int) -> np.ndarray | slice:
    """Byte columns of the fields at ``spans`` ((offset, items)): a slice when contiguous."""
    spans = [(o, k) for o, k in spans if k]
    if not spans:
        return slice(0, 0)
    first, last = spans[0][0], spans[-1][0] + spans[-1][1] * size
    if sum(k for _, k in spans) * size == last - first:
        return slice(first, last)
    return np.concatenate([np.arange(o, o + k * size) for o, k in spans])


def _gather(rows: np.ndarray, lay: _Layout, name: str) -> np.ndarray:
    """Field ``name`` of every row of a group, shape (g, items) (int64 ns for stamps)."""
    kind, spans = lay.num[name]
    cols = _cols(spans, _ITEM_BYTES[kind])
    raw = np.ascontiguousarray(rows[:, cols])
    if kind == 'f8':
        return raw.view('<f8').astype(np.float64, copy=False)
    if kind == 'u4':
        return raw.view('<u4').astype(np.int64)
    t = raw.view(_TIME)
    return t['sec'].astype(np.int64) * _NS + t['nanosec']


def _decode_atoms(b: bytes, atoms: list[tuple[str, int, int]]) -> list:
    out, pos = [], 0
    for kind, _, n in atoms:
        if kind == 's':
            out.append(b[pos:pos + n].decode('utf-8'))
        else:
            out.append(int.from_bytes(b[pos:pos + 4], 'little'))
        pos += n
    return out


def _objects(
    rows: np.ndarray, lay: _Layout, name: str, build: Callable[[list], Any]
) -> np.ndarray:
    """Object field ``name`` of every row, shape (g,) object, one object per distinct value."""
    atoms = lay.obj[name]
    g = rows.shape[0]
    out = np.empty(g, dtype=object)
    if not atoms:
        value = build([])
        for i in range(g):
            out[i] = value
        return out
    cols = np.concatenate([np.arange(o, o + n) for _, o, n in atoms])
    sub = rows[:, cols]
    if sub.shape[1] == 0 or bool(np.all(sub == sub[0])):
        uniq, inverse = sub[:1], np.zeros(g, dtype=np.intp)
    else:
        uniq, inverse = np.unique(sub, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
    values = np.empty(uniq.shape[0], dtype=object)
    for j in range(uniq.shape[0]):
        try:
            values[j] = build(_decode_atoms(uniq[j].tobytes(), atoms))
        except UnicodeDecodeError:
            raise _Misfit from None
    return values[inverse]


def _frame(vals: list) -> str:
    return vals[0]


def _dims(vals: list) -> tuple:
    return tuple(zip(vals[0::3], vals[1::3], vals[2::3]))


@dataclass
class _Group:
    """Decoded fields of the messages ``idx`` that share one layout."""

    idx: np.ndarray
    lay: _Layout
    fields: dict


def _split_payloads(data: Any, offsets: Any) -> tuple[np.ndarray, np.ndarray, list | None]:
    """Flat uint8 buffer, offsets (N + 1,) and the original payload list (if given as one)."""
    if offsets is None:
        items = data if isinstance(data, list) else list(data)
        lens = np.fromiter(map(len, items), dtype=np.int64, count=len(items))
        offs = np.zeros(len(items) + 1, dtype=np.int64)
        np.cumsum(lens, out=offs[1:])
        return np.frombuffer(b''.join(items), dtype=np.uint8), offs, items
    offs = np.asarray(offsets, dtype=np.int64)
    return np.frombuffer(data, dtype=np.uint8), offs, None


def _rows_of(flat: np.ndarray, offs: np.ndarray, idx: np.ndarray, size: int) -> np.ndarray:
    starts = offs[idx]
    if idx.size and starts[-1] - starts[0] == size * (idx.size - 1) and bool(
        np.all(np.diff(starts) == size)
    ):
        s = int(starts[0])
        return flat[s:s + size * idx.size].reshape(idx.size, size)
    return flat[starts[:, None] + np.arange(size)]


class _Spec:
    """Per-type walker, fields to gather and objects to build."""

    def __init__(
        self,
        msgtype: str,
        walk: Callable[[_Cursor], None],
        nums: tuple[str, ...],
        objs: tuple[tuple[str, Callable[[list], Any]], ...],
    ) -> None:
        self.msgtype = msgtype
        self.walk = walk
        self.nums = nums
        self.objs = objs

    def group(self, rows: np.ndarray, idx: np.ndarray, lay: _Layout) -> _Group:
        fields = {n: _gather(rows, lay, n) for n in self.nums}
        for n, build in self.objs:
            fields[n] = _objects(rows, lay, n, build)
        return _Group(idx, lay, fields)


def _decode_groups(spec: _Spec, data: Any, offsets: Any) -> tuple[int, list[_Group], int]:
    flat, offs, items = _split_payloads(data, offsets)
    n = offs.shape[0] - 1
    lens = np.diff(offs)
    groups: list[_Group] = []
    fallback: list[int] = []
    if n == 0:
        return 0, groups, 0
    order = np.argsort(lens, kind='stable')
    bounds = np.flatnonzero(np.diff(lens[order])) + 1
    for idx in np.split(order, bounds):
        size = int(lens[idx[0]])
        rows = _rows_of(flat, offs, idx, size)
        tries = 0
        while idx.size:
            if tries == _MAX_LAYOUTS:
                fallback.extend(idx.tolist())
                break
            tries += 1
            lay = _layout(spec.walk, rows[0].tobytes())
            if lay is None:
                fallback.append(int(idx[0]))
                idx, rows = idx[1:], rows[1:]
                continue
            keys = np.asarray(lay.keys, dtype=np.intp)
            sub = rows[:, keys]
            mask = np.all(sub == sub[0], axis=1)
            take = rows if bool(mask.all()) else rows[mask]
            try:
                groups.append(spec.group(take, idx[mask], lay))
            except _Misfit:
                fallback.extend(idx[mask].tolist())
            idx, rows = idx[~mask], rows[~mask]
    for i in fallback:
        raw = items[i] if items is not None else flat[offs[i]:offs[i + 1]].tobytes()
        groups.append(_library_group(spec, bytes(raw), i))
    return n, groups, len(fallback)


def _library_group(spec: _Spec, raw: bytes, i: int) -> _Group:
    """Decode one message with rosbags, re-serialise it canonically and read it like the rest."""
    ts = _typestore()
    try:
        msg = ts.deserialize_cdr(raw, spec.msgtype)
        canon = bytes(ts.serialize_cdr(msg, spec.msgtype, little_endian=True))
    except Exception as exc:  # noqa: BLE001 - rosbags raises SerdeError and a few others
        detail = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise CdrError(
            f'{spec.msgtype} message {i} ({len(raw)} bytes) cannot be decoded: {detail}'
        ) from None
    lay = _layout(spec.walk, canon)
    if lay is None:  # pragma: no cover - canonical CDR always fits
        raise CdrError(f'{spec.msgtype} message {i}: canonical CDR does not fit the fast layout')
    rows = np.frombuffer(canon, dtype=np.uint8).reshape(1, -1)
    try:
        return spec.group(rows, np.array([i]), lay)
    except _Misfit:  # pragma: no cover - a string rosbags decoded is valid UTF-8
        raise CdrError(f'{spec.msgtype} message {i}: undecodable string') from None


# ------------------------------------------------------------------------------------- assembly


def _scatter_fixed(n: int, groups: list[_Group], name: str, width: int, dtype: Any) -> np.ndarray:
    out = np.empty((n, width) if width else (n,), dtype=dtype)
    for g in groups:
        v = g.fields[name]
        out[g.idx] = v.reshape((-1, width)) if width else v.reshape(-1)
    return out


def _scatter_objects(n: int, groups: list[_Group], name: str) -> np.ndarray:
    out = np.empty(n, dtype=object)
    for g in groups:
        out[g.idx] = g.fields[name]
    return out


def _ragged(
    n: int, groups: list[_Group], name: str, width: int = 0, dtype: Any = np.float64
) -> Ragged:
    """Assemble a per-message ragged field (count = items / width per message in each group)."""
    per = max(width, 1)
    lengths = np.zeros(n, dtype=np.int64)
    for g in groups:
        lengths[g.idx] = g.fields[name].shape[1] // per
    offsets = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(lengths, out=offsets[1:])
    values = np.empty((int(offsets[-1]),) + ((width,) if width else ()), dtype=dtype)
    for g in groups:
        v = g.fields[name]
        k = v.shape[1] // per
        if k:
            pos = offsets[g.idx][:, None] + np.arange(k)
            values[pos] = v.reshape((v.shape[0], k) + ((width,) if width else ()))
    return Ragged(values, offsets)


def _decode_stamped(spec: _Spec, data: Any, offsets: Any, width: int) -> tuple:
    n, groups, nfb = _decode_groups(spec, data, offsets)
    stamp = _scatter_fixed(n, groups, 'stamp', 0, np.int64)
    frame = _scatter_objects(n, groups, 'frame_id')
    vals = _scatter_fixed(n, groups, 'values', width, np.float64)
    return stamp, frame, vals, nfb


def _decode_trajectory(data: Any, offsets: Any) -> MultiDOFJointTrajectoryBatch:
    n, groups, nfb = _decode_groups(_SPECS[TRAJECTORY_TYPE], data, offsets)
    stamp = _scatter_fixed(n, groups, 'stamp', 0, np.int64)
    frame = _scatter_objects(n, groups, 'frame_id')
    names = _scatter_objects(n, groups, 'joint_names')
    tfs = _ragged(n, groups, 'time_from_start', dtype=np.int64)
    npoints = int(tfs.offsets[-1])
    per_point = {}
    for f, width in (('transforms', 7), ('velocities', 6), ('accelerations', 6)):
        counts = np.zeros(npoints, dtype=np.int64)
        for g in groups:
            c = g.lay.counts.get(f, [])
            if c:
                counts[tfs.offsets[g.idx][:, None] + np.arange(len(c))] = c
        offs = np.zeros(npoints + 1, dtype=np.int64)
        np.cumsum(counts, out=offs[1:])
        values = np.empty((int(offs[-1]), width), dtype=np.float64)
        for g in groups:
            v = g.fields[f]
            k = v.shape[1] // width
            if k:
                start = offs[tfs.offsets[g.idx]]
                values[start[:, None] + np.arange(k)] = v.reshape(v.shape[0], k, width)
        per_point[f] = Ragged(values, offs)
    return MultiDOFJointTrajectoryBatch(
        stamp, frame, names, tfs, per_point['transforms'], per_point['velocities'],
        per_point['accelerations'], nfb,
    )


_SPECS: dict[str, _Spec] = {
    POSE_TYPE: _Spec(POSE_TYPE, _walk_pose, ('stamp', 'values'), (('frame_id', _frame),)),
    TWIST_TYPE: _Spec(TWIST_TYPE, _walk_twist, ('stamp', 'values'), (('frame_id', _frame),)),
    ACCEL_TYPE: _Spec(ACCEL_TYPE, _walk_twist, ('stamp', 'values'), (('frame_id', _frame),)),
    JOINT_STATE_TYPE: _Spec(
        JOINT_STATE_TYPE,
        _walk_joint_state,
        ('stamp', 'position', 'velocity', 'effort'),
        (('frame_id', _frame), ('name', tuple)),
    ),
    FLOAT64_ARRAY_TYPE: _Spec(
        FLOAT64_ARRAY_TYPE, _walk_f64_array, ('data_offset', 'data'), (('dim', _dims),)
    ),
    TRAJECTORY_TYPE: _Spec(
        TRAJECTORY_TYPE,
        _walk_trajectory,
        ('stamp', 'transforms', 'velocities', 'accelerations', 'time_from_start'),
        (('frame_id', _frame), ('joint_names', tuple)),
    ),
}

#: The ROS types (``pkg/msg/Type``) with a fast path.
FAST_TYPES = frozenset(_SPECS)


def _c(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a)


def decode(msgtype: str, data: Any, offsets: Any = None) -> Any:
    """
    Decode a batch of CDR payloads of one type into arrays (a ``*Batch``, see :data:`FAST_TYPES`).

    ``data``: a sequence of N bytes-like payloads (each with its 4-byte encapsulation header), or
    one bytes-like buffer holding them back to back with ``offsets`` (N + 1,) the byte offset of
    each (``offsets[i]:offsets[i + 1]`` is payload i). The batch keeps the input order. Raises
    :class:`CdrError` for a payload the library cannot decode either, KeyError for a type without
    a fast path.
    """
    if msgtype not in _SPECS:
        raise KeyError(f'no fast CDR codec for {msgtype!r} (have {", ".join(sorted(_SPECS))})')
    if msgtype == POSE_TYPE:
        stamp, frame, vals, nfb = _decode_stamped(_SPECS[msgtype], data, offsets, 7)
        return PoseStampedBatch(stamp, frame, _c(vals[:, :3]), _c(vals[:, 3:]), nfb)
    if msgtype in (TWIST_TYPE, ACCEL_TYPE):
        stamp, frame, vals, nfb = _decode_stamped(_SPECS[msgtype], data, offsets, 6)
        cls = TwistStampedBatch if msgtype == TWIST_TYPE else AccelStampedBatch
        return cls(stamp, frame, _c(vals[:, :3]), _c(vals[:, 3:]), nfb)
    if msgtype == JOINT_STATE_TYPE:
        n, groups, nfb = _decode_groups(_SPECS[msgtype], data, offsets)
        return JointStateBatch(
            _scatter_fixed(n, groups, 'stamp', 0, np.int64),
            _scatter_objects(n, groups, 'frame_id'),
            _scatter_objects(n, groups, 'name'),
            _ragged(n, groups, 'position'),
            _ragged(n, groups, 'velocity'),
            _ragged(n, groups, 'effort'),
            nfb,
        )
    if msgtype == FLOAT64_ARRAY_TYPE:
        n, groups, nfb = _decode_groups(_SPECS[msgtype], data, offsets)
        return Float64MultiArrayBatch(
            _scatter_objects(n, groups, 'dim'),
            _scatter_fixed(n, groups, 'data_offset', 0, np.int64),
            _ragged(n, groups, 'data'),
            nfb,
        )
    return _decode_trajectory(data, offsets)


# -------------------------------------------------------------------------------------- encoding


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
    t = np.empty(n, dtype=_TIME)
    sec = np.floor_divide(ns, _NS)
    if n and (sec.min() < _INT32[0] or sec.max() > _INT32[1]):
        raise ValueError(f'{what}: seconds outside int32')
    t['sec'] = sec
    t['nanosec'] = ns - sec * _NS
    return t


def _put(rows: np.ndarray, lay: _Layout, name: str, values: np.ndarray) -> None:
    """Write ``values`` (g, ...) into field ``name`` of every row (float64 bits or Time)."""
    kind, spans = lay.num[name]
    cols = _cols(spans, _ITEM_BYTES[kind])
    dtype = {'f8': '<f8', 'u4': '<u4', 'time': _TIME}[kind]
    raw = np.ascontiguousarray(values, dtype=dtype).view(np.uint8).reshape(rows.shape[0], -1)
    rows[:, cols] = raw


def split_rows(rows: np.ndarray) -> list[bytes]:
    """Return the rows of a (g, L) uint8 array as g ``bytes`` objects."""
    blob = rows.tobytes()
    size = rows.shape[1]
    if not size:
        return [b''] * rows.shape[0]
    cuts = map(slice, range(0, len(blob), size), range(size, len(blob) + 1, size))
    return list(map(blob.__getitem__, cuts))


def _encode(
    msgtype: str,
    keys: list[np.ndarray],
    template: Callable[[int], Any],
    fill: Callable[[np.ndarray, _Layout, np.ndarray], None],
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
    ts = _typestore()
    walk = _SPECS[msgtype].walk
    out: list = [None] * n if len(parts) > 1 else []
    for idx in parts:
        first = int(idx[0])
        tmpl = bytes(ts.serialize_cdr(template(first), msgtype, little_endian=True))
        lay = _layout(walk, tmpl)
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
    T = _typestore().types
    return T['std_msgs/msg/Header'](
        stamp=T['builtin_interfaces/msg/Time'](sec=0, nanosec=0), frame_id=frame
    )


def _encode_stamped(msgtype: str, stamp: Any, frame_id: Any, values: np.ndarray) -> list[bytes]:
    n = values.shape[0]
    fcodes, frames = _codes(frame_id, n, 'frame_id')
    times = _stamp_parts(stamp, n)
    T = _typestore().types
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

    def fill(rows: np.ndarray, lay: _Layout, idx: np.ndarray) -> None:
        _put(rows, lay, 'stamp', times[idx])
        _put(rows, lay, 'values', values[idx])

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
    T = _typestore().types

    def template(i: int) -> Any:
        z = {f: np.zeros(int(r.offsets[i + 1] - r.offsets[i])) for f, r in arrays.items()}
        return T[JOINT_STATE_TYPE](
            header=_header_msg(frames[fcodes[i]]), name=list(names[ncodes[i]]), **z
        )

    def fill(rows: np.ndarray, lay: _Layout, idx: np.ndarray) -> None:
        _put(rows, lay, 'stamp', times[idx])
        for f, r in arrays.items():
            _put(rows, lay, f, _take(r, idx))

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
    T = _typestore().types

    def template(i: int) -> Any:
        dm = [
            T['std_msgs/msg/MultiArrayDimension'](label=lb, size=int(s), stride=int(st))
            for lb, s, st in dtable[dcodes[i]]
        ]
        return T[FLOAT64_ARRAY_TYPE](
            layout=T['std_msgs/msg/MultiArrayLayout'](dim=dm, data_offset=int(offs[i])),
            data=np.zeros(int(r.offsets[i + 1] - r.offsets[i])),
        )

    def fill(rows: np.ndarray, lay: _Layout, idx: np.ndarray) -> None:
        _put(rows, lay, 'data', _take(r, idx))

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
    T = _typestore().types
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

    def fill(rows: np.ndarray, lay: _Layout, idx: np.ndarray) -> None:
        _put(rows, lay, 'stamp', times[idx])
        k = int(po[idx[0] + 1] - po[idx[0]])
        pts = po[idx][:, None] + np.arange(k)  # (g, k) point indices
        _put(rows, lay, 'time_from_start', tfs_parts[pts])
        for f in ('transforms', 'velocities', 'accelerations'):
            r = getattr(batch, f)
            m = int(r.offsets[pts[0, -1] + 1] - r.offsets[pts[0, 0]]) if k else 0
            if m:
                start = r.offsets[pts[:, 0]]
                _put(rows, lay, f, r.values[start[:, None] + np.arange(m)])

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

"""
Layouts of CDR messages: where each field of one message is, and moving fields of many at once.

The API of the codec's two halves (:mod:`.decoding`, :mod:`.encoding`): :func:`layout_of` walks
one message of a type with a fast path (:data:`WALKERS`) and returns its :class:`Layout`, the
byte offsets of every field and the bytes that fix them (every string length and sequence count).
All messages of a batch that share those bytes share the offsets, so a field of all of them is
one strided NumPy copy (:func:`gather` reads, :func:`put` writes). :class:`Misfit` says a message
does not fit (it goes to the library, :func:`typestore`); :data:`NS`, :data:`INT32` and
:data:`TIME` are the stamp's units, range and wire dtype.
"""

from __future__ import annotations

import functools
from typing import Any, Callable

import numpy as np

from stewart_dynamics.bags.cdr.batches import (
    ACCEL_TYPE, FLOAT64_ARRAY_TYPE, JOINT_STATE_TYPE, POSE_TYPE, TRAJECTORY_TYPE, TWIST_TYPE,
)

__all__ = [
    'CdrError', 'INT32', 'Layout', 'layout_of', 'gather', 'MAX_LAYOUTS', 'Misfit', 'NS', 'put',
    'split_rows', 'TIME', 'typestore', 'WALKERS',
]

NS = 1_000_000_000
INT32 = (-(2**31), 2**31 - 1)
#: Distinct layouts tried per byte length before the rest of that length goes to the library.
MAX_LAYOUTS = 64
TIME = np.dtype([('sec', '<i4'), ('nanosec', '<u4')])
_ITEM_BYTES = {'f8': 8, 'time': 8, 'u4': 4}
_ITEM_ALIGN = {'f8': 8, 'time': 4, 'u4': 4}  # a Time/Duration is int32 + uint32


class CdrError(ValueError):
    """A payload that neither the fast path nor the library decodes (one-line message)."""


@functools.lru_cache(maxsize=1)
def typestore() -> Any:
    from rosbags.typesys import get_typestore, Stores

    return get_typestore(Stores.ROS2_JAZZY)


# ------------------------------------------------------------------------------- layout walking


class Misfit(Exception):
    """The message does not fit the fast layout (it goes to the library)."""


class Layout:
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

    def __init__(self, b: bytes, lay: Layout) -> None:
        self.b = b
        self.pos = 4
        self.size = len(b)
        self.lay = lay

    def _align(self, a: int) -> None:
        self.pos += -(self.pos - 4) % a

    def _need(self, k: int) -> None:
        if self.pos + k > self.size:
            raise Misfit

    def count(self, name: str | None = None, item: int = 1) -> int:
        """Read a uint32 length or element count, a layout key; ``item``: least element size."""
        self._align(4)
        self._need(4)
        p = self.pos
        v = int.from_bytes(self.b[p:p + 4], 'little')
        self.lay.keys.extend((p, p + 1, p + 2, p + 3))
        self.pos = p + 4
        if v * item > self.size - self.pos:
            raise Misfit
        if name is not None:
            self.lay.counts.setdefault(name, []).append(v)
        return v

    def string(self, name: str) -> None:
        n = self.count(item=1)
        if n < 1 or self.b[self.pos + n - 1] != 0:
            raise Misfit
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


#: The walker of each type with a fast path (``pkg/msg/Type``: an AccelStamped is a TwistStamped).
WALKERS: dict[str, Callable[[_Cursor], None]] = {
    POSE_TYPE: _walk_pose,
    TWIST_TYPE: _walk_twist,
    ACCEL_TYPE: _walk_twist,
    JOINT_STATE_TYPE: _walk_joint_state,
    FLOAT64_ARRAY_TYPE: _walk_f64_array,
    TRAJECTORY_TYPE: _walk_trajectory,
}


def layout_of(msgtype: str, row: bytes) -> Layout | None:
    """Return the layout of one ``msgtype`` message, or None if it does not fit the fast path."""
    if row[:2] != b'\x00\x01':
        return None
    lay = Layout()
    c = _Cursor(row, lay)
    try:
        WALKERS[msgtype](c)
    except (Misfit, IndexError):
        return None
    if not 0 <= len(row) - c.pos <= 3:  # up to 3 padding bytes, as rosbags accepts
        return None
    lay.end = c.pos
    return lay


def _cols(spans: list[tuple[int, int]], size: int) -> np.ndarray | slice:
    """Byte columns of the fields at ``spans`` ((offset, items)): a slice when contiguous."""
    spans = [(o, k) for o, k in spans if k]
    if not spans:
        return slice(0, 0)
    first, last = spans[0][0], spans[-1][0] + spans[-1][1] * size
    if sum(k for _, k in spans) * size == last - first:
        return slice(first, last)
    return np.concatenate([np.arange(o, o + k * size) for o, k in spans])


def gather(rows: np.ndarray, lay: Layout, name: str) -> np.ndarray:
    """Field ``name`` of every row of a group, shape (g, items) (int64 ns for stamps)."""
    kind, spans = lay.num[name]
    cols = _cols(spans, _ITEM_BYTES[kind])
    raw = np.ascontiguousarray(rows[:, cols])
    if kind == 'f8':
        return raw.view('<f8').astype(np.float64, copy=False)
    if kind == 'u4':
        return raw.view('<u4').astype(np.int64)
    t = raw.view(TIME)
    return t['sec'].astype(np.int64) * NS + t['nanosec']


def put(rows: np.ndarray, lay: Layout, name: str, values: np.ndarray) -> None:
    """Write ``values`` (g, ...) into field ``name`` of every row (float64 bits or Time)."""
    kind, spans = lay.num[name]
    cols = _cols(spans, _ITEM_BYTES[kind])
    dtype = {'f8': '<f8', 'u4': '<u4', 'time': TIME}[kind]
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

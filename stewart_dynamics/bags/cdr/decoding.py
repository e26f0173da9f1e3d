"""
Decoding: N CDR payloads of one type to a ``*Batch`` (grouped by layout; the library as fallback).

See :mod:`stewart_dynamics.bags.cdr` for the format and the fallback rule.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from stewart_dynamics.bags.cdr.batches import (
    ACCEL_TYPE, AccelStampedBatch, FLOAT64_ARRAY_TYPE, Float64MultiArrayBatch, JOINT_STATE_TYPE,
    JointStateBatch, MultiDOFJointTrajectoryBatch, POSE_TYPE, PoseStampedBatch, Ragged,
    TRAJECTORY_TYPE, TWIST_TYPE, TwistStampedBatch,
)
from stewart_dynamics.bags.cdr.layout import (
    CdrError, gather, Layout, layout_of, MAX_LAYOUTS, Misfit, typestore,
)

__all__ = ['FAST_TYPES', 'decode']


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
    rows: np.ndarray, lay: Layout, name: str, build: Callable[[list], Any]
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
            raise Misfit from None
    return values[inverse]


def _frame(vals: list) -> str:
    return vals[0]


def _dims(vals: list) -> tuple:
    return tuple(zip(vals[0::3], vals[1::3], vals[2::3]))


@dataclass
class _Group:
    """Decoded fields of the messages ``idx`` that share one layout."""

    idx: np.ndarray
    lay: Layout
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
    """Per-type fields to gather and objects to build."""

    def __init__(
        self,
        msgtype: str,
        nums: tuple[str, ...],
        objs: tuple[tuple[str, Callable[[list], Any]], ...],
    ) -> None:
        self.msgtype = msgtype
        self.nums = nums
        self.objs = objs

    def group(self, rows: np.ndarray, idx: np.ndarray, lay: Layout) -> _Group:
        fields = {n: gather(rows, lay, n) for n in self.nums}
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
            if tries == MAX_LAYOUTS:
                fallback.extend(idx.tolist())
                break
            tries += 1
            lay = layout_of(spec.msgtype, rows[0].tobytes())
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
            except Misfit:
                fallback.extend(idx[mask].tolist())
            idx, rows = idx[~mask], rows[~mask]
    for i in fallback:
        raw = items[i] if items is not None else flat[offs[i]:offs[i + 1]].tobytes()
        groups.append(_library_group(spec, bytes(raw), i))
    return n, groups, len(fallback)


def _library_group(spec: _Spec, raw: bytes, i: int) -> _Group:
    """Decode one message with rosbags, re-serialise it canonically and read it like the rest."""
    ts = typestore()
    try:
        msg = ts.deserialize_cdr(raw, spec.msgtype)
        canon = bytes(ts.serialize_cdr(msg, spec.msgtype, little_endian=True))
    except Exception as exc:  # noqa: BLE001 - rosbags raises SerdeError and a few others
        detail = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise CdrError(
            f'{spec.msgtype} message {i} ({len(raw)} bytes) cannot be decoded: {detail}'
        ) from None
    lay = layout_of(spec.msgtype, canon)
    if lay is None:  # pragma: no cover - canonical CDR always fits
        raise CdrError(f'{spec.msgtype} message {i}: canonical CDR does not fit the fast layout')
    rows = np.frombuffer(canon, dtype=np.uint8).reshape(1, -1)
    try:
        return spec.group(rows, np.array([i]), lay)
    except Misfit:  # pragma: no cover - a string rosbags decoded is valid UTF-8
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
    POSE_TYPE: _Spec(POSE_TYPE, ('stamp', 'values'), (('frame_id', _frame),)),
    TWIST_TYPE: _Spec(TWIST_TYPE, ('stamp', 'values'), (('frame_id', _frame),)),
    ACCEL_TYPE: _Spec(ACCEL_TYPE, ('stamp', 'values'), (('frame_id', _frame),)),
    JOINT_STATE_TYPE: _Spec(
        JOINT_STATE_TYPE,
        ('stamp', 'position', 'velocity', 'effort'),
        (('frame_id', _frame), ('name', tuple)),
    ),
    FLOAT64_ARRAY_TYPE: _Spec(
        FLOAT64_ARRAY_TYPE, ('data_offset', 'data'), (('dim', _dims),)
    ),
    TRAJECTORY_TYPE: _Spec(
        TRAJECTORY_TYPE,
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

"""
The setpoints of a well-formed bag in stamp order, chunk by chunk, in bounded memory.

:func:`setpoint_chunks` is :func:`~stewart_dynamics.bags.reader.read_setpoints` as a stream:
the same setpoints (the three setpoint topics joined by stamp, trajectory points at header stamp +
time_from_start) and the same refusals (an unpaired, duplicate or malformed setpoint, a bag
without input topics or messages: :class:`BagError`), decoded with the vectorised codec and
released as soon as every input topic has passed their stamps. That needs each topic in stamp
order, as recorders write them; a topic whose stamps go back raises :class:`Unsorted` (before or
while yielding: a consumer that wrote nothing yet reads the bag in memory instead). An unpaired
stamp is only known to be unpaired at the end: it raises after the last chunk.
"""

from __future__ import annotations

import math
from typing import Any, Dict, Iterator, List, Optional

import numpy as np

from stewart_dynamics.bags.container import BagError, BagMessage, PathLike
from stewart_dynamics.bags.reader import _trajectory_points, select_inputs
from stewart_dynamics.bags.source import BagSource
from stewart_dynamics.feedforward import stamps, topics
from stewart_dynamics.feedforward.setpoints import PARTS, SetpointBatch, WIDTH

__all__ = ['Unsorted', 'setpoint_chunks']

_WIDTHS = (7, 6, 6)
_TRAJ = 3


class Unsorted(Exception):
    """A setpoint topic of the bag is not in stamp order (read it in memory instead)."""


class _Buffer:
    """The decoded, not yet released records of one input: stamps, values, frame ids."""

    def __init__(self, width: int):
        self.st: List[np.ndarray] = []
        self.val: List[np.ndarray] = []
        self.frames: List[np.ndarray] = []
        self.width = width
        self.last = -math.inf
        self.seen = 0

    def add(self, st: np.ndarray, val: np.ndarray, frames: np.ndarray) -> None:
        if st.size == 0:
            return
        if st[0] < self.last or bool((np.diff(st) < 0).any()):
            raise Unsorted
        self.last = int(st[-1])
        self.seen += st.size
        self.st.append(st)
        self.val.append(val)
        self.frames.append(frames)

    def take(self, below: float):
        if not self.st:
            return np.zeros(0, np.int64), np.zeros((0, self.width)), np.zeros(0, object)
        st, val, fr = (np.concatenate(x) for x in (self.st, self.val, self.frames))
        cut = st.size if below == math.inf else int(np.searchsorted(st, below, side='left'))
        left = cut < st.size
        self.st, self.val, self.frames = ([x[cut:]] if left else [] for x in (st, val, fr))
        return st[:cut], val[:cut], fr[:cut]


def _decode(chunk: Any, codes: Dict[str, int], buffers: List[_Buffer], path: PathLike) -> None:
    from stewart_dynamics.bags import cdr

    for name, (ty, log_time, data) in chunk.by_topic().items():
        code = codes.get(name)
        if code is None:
            continue
        b = cdr.decode(ty, data)
        if code < _TRAJ:
            vals = (
                np.concatenate([b.position, b.orientation], axis=1)
                if code == 0
                else np.concatenate([b.linear, b.angular], axis=1)
            )
            buffers[code].add(b.stamp, vals, b.frame_id)
            continue
        tfs = b.time_from_start
        shapes_ok = (
            (b.transforms.lengths == 1) & (b.velocities.lengths == 1)
            & (b.accelerations.lengths == 1)
        )  # fmt: skip
        start = np.where(b.stamp != 0, b.stamp, log_time)
        point_st = np.repeat(start, tfs.lengths) + tfs.values
        owner = np.repeat(np.arange(len(b)), tfs.lengths)
        joints_ok = np.array([len(j) <= 1 for j in b.joint_names], dtype=bool)
        ok = shapes_ok & joints_ok[owner] & (point_st >= 0) & (point_st < stamps.STAMP_LIMIT_NS)
        if not ok.all():  # the reader's own words for the first malformed point
            k = int(owner[np.flatnonzero(~ok)[0]])
            msg = cdr.typestore().deserialize_cdr(bytes(data[k]), ty)
            _trajectory_points([BagMessage(name, ty, int(log_time[k]), msg)])
            raise BagError(f'{path}: malformed trajectory message {k}')  # pragma: no cover
        vals = np.concatenate(
            [b.transforms.values, b.velocities.values, b.accelerations.values], axis=1
        )
        buffers[_TRAJ].add(point_st, vals, b.frame_id[owner])


class _Join:
    """Join released part records by stamp; count the unpaired ones (raised at the end)."""

    def __init__(self):
        self.unpaired = 0
        self.first: Optional[str] = None

    def __call__(self, parts) -> tuple:
        for p, (st, _, _) in zip(PARTS, parts):
            dup = np.flatnonzero(st[1:] == st[:-1])
            if dup.size:
                raise BagError(
                    f'duplicate {p} setpoint at stamp {stamps.format_ns(int(st[dup[0]]))}'
                )
        every = np.unique(np.concatenate([x[0] for x in parts]))
        have = np.stack([np.isin(every, x[0]) for x in parts], axis=1)
        complete = every[have.all(axis=1)]
        bad = np.flatnonzero(~have.all(axis=1))
        if bad.size:
            self.unpaired += int(bad.size)
            if self.first is None:
                row = have[bad[0]]
                got = '+'.join(p for p, h in zip(PARTS, row) if h)
                missing = '+'.join(p for p, h in zip(PARTS, row) if not h)
                self.first = (
                    f'first at {stamps.format_ns(int(every[bad[0]]))} has {got} but no {missing}'
                )
        rows = [np.searchsorted(x[0], complete) for x in parts]
        values = np.concatenate([x[1][r] for x, r in zip(parts, rows)], axis=1)
        return complete, values, parts[0][2][rows[0]]

    def check(self) -> None:
        if self.unpaired:
            raise BagError(f'{self.unpaired} unpaired setpoint stamp(s); {self.first}')


def setpoint_chunks(
    path: PathLike, namespace: str = '', chunk_records: int = 10_000
) -> Iterator[SetpointBatch]:
    """
    Yield the setpoints of a well-formed bag as batches in stamp order (module docstring).

    Every batch's ``frame_id`` is the first setpoint's header frame id, as ``read_setpoints``.
    """
    ns = topics.normalize_namespace(namespace)
    names = [topics.absolute(t, ns) for t in topics.INPUTS]
    with BagSource(path, names, chunk_records=chunk_records) as src:
        wanted = select_inputs(src.topics, ns, path)
        src.wanted = set(wanted)
        counts = src.message_counts
        codes = {n: k for k, n in enumerate(names) if n in wanted}
        if counts is not None:  # a topic without messages does not hold the others back
            codes = {n: k for n, k in codes.items() if counts.get(n, 0)}
        buffers = [_Buffer(w) for w in _WIDTHS] + [_Buffer(WIDTH)]
        live = sorted(set(codes.values()))
        join = _Join()
        frame: Optional[str] = None
        chunks = src.chunks()
        done = False
        while not done:
            chunk = next(chunks, None)
            done = chunk is None
            if not done:
                _decode(chunk, codes, buffers, path)
            limit = math.inf if done else min((buffers[k].last for k in live), default=math.inf)
            pieces = []
            if any(k < _TRAJ for k in live):
                pieces.append(join([buffers[k].take(limit) for k in range(_TRAJ)]))
            if _TRAJ in live:
                pieces.append(buffers[_TRAJ].take(limit))
            st = np.concatenate([p[0] for p in pieces]) if pieces else np.zeros(0, np.int64)
            if st.size == 0:
                continue
            order = np.argsort(st, kind='stable')
            st = st[order]
            twice = np.flatnonzero(st[1:] == st[:-1])
            if twice.size:
                raise BagError(
                    f'{path}: two setpoints at stamp {stamps.format_ns(int(st[twice[0]]))}'
                )
            values = np.concatenate([p[1] for p in pieces])[order]
            if frame is None:
                frame = str(np.concatenate([p[2] for p in pieces])[order][0])
            yield SetpointBatch(st, values, frame)
        join.check()
        if frame is None:
            raise BagError(f'{path}: the setpoint topics hold no messages')

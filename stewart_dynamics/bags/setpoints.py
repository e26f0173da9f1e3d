"""
Setpoint bags: the node's input messages written from setpoint batches and read back as batches.

The three setpoint topics (``PoseStamped``, ``TwistStamped``, ``AccelStamped``) or
``MultiDOFJointTrajectory`` messages of the topic table, in the base frame named by the batch's
``frame_id`` (SI units: m, rad, m/s, rad/s, m/s^2, rad/s^2), encoded and decoded with the
vectorised codec, in bounded memory.

* :func:`write_setpoint_bag`, :func:`write_setpoint_blocks`: batches to a bag (atomic).
* :func:`input_topics` / :func:`select_inputs`: which of the node's four inputs a bag carries (the
  three setpoint topics, the trajectory topic or both) and their types; the replay and the player
  feed every message of those topics, as recorded, to the pipeline or to the node.
* :func:`setpoint_chunks`: the setpoints of a well-formed bag as batches in stamp order, chunk by
  chunk: the three setpoint topics joined by stamp (one vectorised join), trajectory points at
  ``header.stamp + time_from_start`` (a zero header stamp counts from the log time, as the node
  counts from "now"). A setpoint is released as soon as every input topic has passed its stamp;
  that needs each topic in stamp order, as recorders write them: a topic whose stamps go back
  raises :class:`Unsorted` (before or while yielding), and ``whole=True`` reads such a bag whole,
  sorted by stamp (stable), then joins it the same way. An unpaired, duplicate or malformed
  setpoint and a bag without input topics or messages raise :class:`BagError` (an unpaired stamp
  is only known to be unpaired at the end: it raises after the last chunk).
* :func:`read_setpoints`: every setpoint of a well-formed bag as one batch (``whole``).

Setpoint values are as recorded, unchecked (the pipeline checks them); stamps are read by the one
stamp codec. Topic names are absolute in ``namespace`` (``''``: the root namespace).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Dict, Iterable, Iterator, List, Optional, Sequence

import numpy as np

from stewart_dynamics.bags.base import BagError, BagMessage, PathLike, Unsorted
from stewart_dynamics.bags.messages import topic_map
from stewart_dynamics.bags.source import bag_topics, BagSource
from stewart_dynamics.bags.writer import BagWriter
from stewart_dynamics.feedforward import stamps, topics
from stewart_dynamics.feedforward.reasons import SetpointRejected
from stewart_dynamics.feedforward.setpoints import (
    PARTS,
    SetpointBatch,
    trajectory_setpoints,
    WIDTH,
)

__all__ = [
    'input_topics',
    'read_setpoints',
    'select_inputs',
    'setpoint_chunks',
    'Unsorted',
    'write_setpoint_bag',
    'write_setpoint_blocks',
]

_WIDTHS = (7, 6, 6)
_TRAJ = 3


def write_setpoint_bag(
    output: Path, batch: Any, message: str = 'three-topics', points_per_message: int = 100
) -> Path:
    """
    Write a setpoint batch as a bag: the three setpoint topics, or trajectory messages.

    ``message``: ``three-topics`` (PoseStamped, TwistStamped, AccelStamped per setpoint) or
    ``trajectory`` (MultiDOFJointTrajectory of ``points_per_message`` points).
    """
    return write_setpoint_blocks(output, [batch], message, points_per_message)


def write_setpoint_blocks(
    output: Path,
    blocks: Iterable[Any],
    message: str = 'three-topics',
    points_per_message: int = 100,
    namespace: str = '',
    start_now: bool = False,
) -> Path:
    """
    Write consecutive setpoint batches as one bag, block by block (atomic, bounded memory).

    The messages are those of :func:`write_setpoint_bag`, encoded with the vectorised codec: per
    setpoint a PoseStamped, TwistStamped and AccelStamped with its stamp (log time = stamp), or
    MultiDOFJointTrajectory messages of ``points_per_message`` points (header stamp = the first
    point's stamp = log time, ``time_from_start`` the offset of each point, one DOF ``platform``);
    a message never spans two blocks unless blocks are multiples of ``points_per_message``
    (:func:`~stewart_dynamics.trajectories.paper.paper_trajectory_blocks` with such a block).
    ``start_now`` (trajectory messages only, else ValueError): header stamp 0, the
    trajectory_msgs "start now" (each message's points relative to its receipt); the log time
    stays the first point's stamp, which ``replay`` takes as the start of a zero stamp.
    """
    from stewart_dynamics.bags import cdr

    if start_now and message != 'trajectory':
        raise ValueError('start_now applies to trajectory messages only')

    table = (topics.TRAJECTORY,) if message == 'trajectory' else topics.SETPOINT_PARTS
    names = [topics.absolute(t, namespace) for t in table]
    with BagWriter(output, topic_map(table, namespace)) as w:
        for b in blocks:
            if message != 'trajectory':
                st, f = b.stamps, b.frame_id
                w.write_rows(
                    st,
                    [
                        (names[0], cdr.encode_pose_stamped(st, f, b.position, b.orientation)),
                        (names[1], cdr.encode_twist_stamped(
                            st, f, b.linear_velocity, b.angular_velocity)),
                        (names[2], cdr.encode_accel_stamped(
                            st, f, b.linear_acceleration, b.angular_acceleration)),
                    ],
                )  # fmt: skip
                continue
            p = points_per_message
            full = len(b) // p * p
            for lo, hi, k in ((0, full, p), (full, len(b), len(b) - full)):
                if hi <= lo:
                    continue
                st = b.stamps[lo:hi].reshape(-1, k)
                v = b.values[lo:hi].reshape(-1, k, 19)
                header = np.zeros_like(st[:, 0]) if start_now else st[:, 0]
                data = cdr.encode_multidof_joint_trajectory(
                    header, b.frame_id, ['platform'], st - st[:, :1],
                    v[:, :, 0:7], v[:, :, 7:13], v[:, :, 13:19],
                )  # fmt: skip
                w.write_batch(names[0], st[:, 0], data)
    return w.path


def _names(table: Sequence[topics.Topic], namespace: str) -> str:
    return ', '.join(topics.absolute(t, namespace) for t in table)


def _check_types(path: PathLike, found: Dict[str, str], wanted: Dict[str, topics.Topic]) -> None:
    for name, topic in wanted.items():
        if found[name] != topic.type:
            raise BagError(
                f'{path}: topic {name} has type {found[name] or "<no schema>"}, '
                f'expected {topic.type}'
            )


def input_topics(path: PathLike, namespace: str = '') -> Dict[str, topics.Topic]:
    """
    Return ``{absolute name: Topic}`` of the node's inputs that the bag ``path`` carries.

    The three setpoint topics go together (a bag with only some of them is refused); the
    trajectory topic may come alone or with them. Raises :class:`BagError` for a missing or
    damaged bag, a bag without any input topic and a topic of the wrong type.
    """
    return select_inputs(bag_topics(path), namespace, path)


def select_inputs(
    found: Dict[str, str], namespace: str = '', where: Any = 'bag'
) -> Dict[str, topics.Topic]:
    """
    Return ``{absolute name: Topic}`` of the inputs among a bag's ``{topic: type}``, as above.

    ``where`` names the bag in the errors. Topics outside ``namespace`` are ignored.
    """
    parts = {topics.absolute(t, namespace): t for t in topics.SETPOINT_PARTS}
    have = [name for name in parts if name in found]
    if have and len(have) < len(parts):
        missing = [name for name in parts if name not in found]
        raise BagError(
            f'{where}: setpoint topic(s) {", ".join(missing)} missing (bag has {", ".join(have)})'
        )
    wanted = dict(parts) if have else {}
    trajectory = topics.absolute(topics.TRAJECTORY, namespace)
    if trajectory in found:
        wanted[trajectory] = topics.TRAJECTORY
    if not wanted:
        raise BagError(
            f'{where}: no setpoint topics (need {_names(topics.SETPOINT_PARTS, namespace)} or '
            f'{trajectory}; bag has {", ".join(sorted(found)) or "no topics"})'
        )
    _check_types(where, found, wanted)
    return wanted


def _refuse_trajectory(bm: BagMessage) -> None:
    """Raise the pipeline reader's own words for the first malformed point of a message."""
    start = stamps.to_ns(bm.msg.header.stamp) or bm.log_time  # zero stamp: "now"
    for stamp_ns, item in trajectory_setpoints(bm.msg, start):
        if isinstance(item, SetpointRejected):
            raise BagError(f'trajectory setpoint at stamp {stamp_ns} ns: {item.detail}')


class _Buffer:
    """The decoded, not yet released records of one input: stamps, values, frame ids."""

    def __init__(self, width: int, whole: bool):
        self.whole = whole
        self.st: List[np.ndarray] = []
        self.val: List[np.ndarray] = []
        self.frames: List[np.ndarray] = []
        self.width = width
        self.last = -math.inf

    def add(self, st: np.ndarray, val: np.ndarray, frames: np.ndarray) -> None:
        if st.size == 0:
            return
        if not self.whole and (st[0] < self.last or bool((np.diff(st) < 0).any())):
            raise Unsorted
        self.last = max(self.last, int(st[-1]))
        self.st.append(st)
        self.val.append(val)
        self.frames.append(frames)

    def take(self, below: float):
        if not self.st:
            return np.zeros(0, np.int64), np.zeros((0, self.width)), np.zeros(0, object)
        st, val, fr = (np.concatenate(x) for x in (self.st, self.val, self.frames))
        if self.whole:  # the whole bag at once (below is +inf): sorted by stamp, stable
            order = np.argsort(st, kind='stable')
            st, val, fr = st[order], val[order], fr[order]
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
            _refuse_trajectory(BagMessage(name, ty, int(log_time[k]), msg))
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
    path: PathLike, namespace: str = '', chunk_records: int = 10_000, whole: bool = False
) -> Iterator[SetpointBatch]:
    """
    Yield the setpoints of a well-formed bag as batches in stamp order (module docstring).

    Every batch's ``frame_id`` is the first setpoint's header frame id. ``whole``: read the bag
    whole and yield one batch, whatever the order of its records (else :class:`Unsorted` for a
    topic whose stamps go back).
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
        buffers = [_Buffer(w, whole) for w in _WIDTHS + (WIDTH,)]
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
                if whole:
                    continue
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


def read_setpoints(path: PathLike, namespace: str = '') -> SetpointBatch:
    """
    Read every setpoint of a well-formed bag, sorted by stamp, as one batch.

    :func:`setpoint_chunks` of the whole bag (any order of its records) and its refusals. The
    batch's ``frame_id`` is the first setpoint's header frame id.
    """
    (batch,) = setpoint_chunks(path, namespace, whole=True)  # whole: one batch, or it raises
    return batch

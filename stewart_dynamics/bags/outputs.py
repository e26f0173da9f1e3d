"""
Output bags: which output topics of the topic table a bag carries, and its leg outputs as arrays.

* :func:`output_topics`: the output topics among a bag's topics (``NS/legs/feedforward``
  required), their types checked; the comparison reads every one of them.
* :class:`OutputStream`: the output topics read chunk by chunk with the vectorised codec, merged
  by stamp by their consumers in bounded memory.
* :func:`read_feedforward`: ``NS/legs/feedforward`` and ``NS/legs/effort_command`` of a bag as
  a :class:`FeedforwardSeries`, decoded message by message with ``rosbags`` (the reference reader
  beside the vectorised codec; the demo's sizing and the tests).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Dict, Iterator, List, Optional, Sequence, Tuple

import numpy as np

from stewart_dynamics.bags.base import BagError, BagMessage, PathLike, Unsorted
from stewart_dynamics.bags.records import RecordChunk
from stewart_dynamics.bags.source import bag_topics, BagSource, read_messages
from stewart_dynamics.feedforward import stamps, topics
from stewart_dynamics.feedforward.stamps import format_ns

__all__ = ['FeedforwardSeries', 'OutputStream', 'output_topics', 'read_feedforward']
_JOINT_STATE = topics.JOINT_STATE.type

#: Every output topic of the topic table (JointState and Float64MultiArray), in table order.
OUTPUTS = topics.OUTPUTS + topics.MOTOR_OUTPUTS


def output_topics(
    found: Dict[str, str], namespace: str = '', where: Any = 'bag'
) -> Dict[str, topics.Topic]:
    """
    Return ``{absolute name: Topic}`` of the output topics among a bag's ``{topic: type}``.

    In table order, ``NS/legs/feedforward`` first (it is required). Raises :class:`BagError`
    (naming ``where``) without it or for an output topic of the wrong type.
    """
    js = topics.absolute(topics.JOINT_STATE, namespace)
    if js not in found:
        raise BagError(
            f'{where}: no {js} topic (bag has {", ".join(sorted(found)) or "no topics"})'
        )
    out = {}
    for t in OUTPUTS:
        name = topics.absolute(t, namespace)
        if name in found:
            if found[name] != t.type:
                raise BagError(f'{where}: topic {name} has type {found[name]}, expected {t.type}')
            out[name] = t
    return out


def _dense6(r: Any, what: str, stamps_ns: Any) -> np.ndarray:
    try:
        return r.to_dense(6)
    except ValueError:
        bad = int(np.flatnonzero(r.lengths != 6)[0])
        where = f'stamp {format_ns(int(stamps_ns[bad]))}' if stamps_ns is not None else bad
        raise BagError(
            f'{what} at {where} has {int(r.lengths[bad])} values, expected 6'
        ) from None


def _cat(parts: List[Tuple[np.ndarray, ...]]) -> Tuple[np.ndarray, ...]:
    return tuple(np.concatenate([p[k] for p in parts]) for k in range(len(parts[0])))


class OutputStream:
    """
    The output topics ``wanted`` of a bag read chunk by chunk with the codec, buffered per topic.

    A JointState topic's rows are (stamp [ns], position, velocity, effort (k, 6), names, frame
    id), consumed by stamp (:meth:`take` below :meth:`limit`); a Float64MultiArray topic's are its
    (k, 6) values, consumed in message order (:meth:`take_rows`). :meth:`more` reads the next
    chunk and raises :class:`~stewart_dynamics.bags.base.Unsorted` for a JointState stamp older
    than the one before it; ``whole=True`` reads the whole bag at once and sorts each JointState
    topic by stamp (stable). The comparison and the plot read output bags with it.
    """

    def __init__(
        self,
        path: PathLike,
        wanted: Dict[str, topics.Topic],
        chunk_records: int,
        whole: bool = False,
    ):
        from stewart_dynamics.bags import cdr

        self.cdr = cdr
        self.whole = whole
        self.source = BagSource(path, list(wanted), chunk_records=chunk_records)
        self.chunks: Iterator[RecordChunk] = self.source.chunks()
        counts = self.source.message_counts
        self.empty = {n for n in wanted if counts is not None and not counts.get(n, 0)}
        self.joint_states = [n for n, t in wanted.items() if t.type == _JOINT_STATE]
        self.buf: Dict[str, List[Tuple[np.ndarray, ...]]] = {n: [] for n in wanted}
        self.last = {n: -math.inf for n in self.joint_states}
        self.count = {n: 0 for n in wanted}
        self.done = False

    def more(self) -> None:
        """Read the next chunk into the buffers (the whole bag, sorted, if ``whole``)."""
        while True:
            chunk = next(self.chunks, None)
            if chunk is None:
                break
            self._add(chunk)
            if not self.whole:
                return
        self.done = True
        if self.whole:
            for n in self.joint_states:
                if self.buf[n]:
                    rows = _cat(self.buf[n])
                    order = np.argsort(rows[0], kind='stable')
                    self.buf[n] = [tuple(c[order] for c in rows)]

    def _add(self, chunk: Any) -> None:
        for name, (ty, _, data) in chunk.by_topic().items():
            b = self.cdr.decode(ty, data)
            self.count[name] += len(b)
            if name not in self.last:
                self.buf[name].append((_dense6(b.data, name.rsplit('/', 2)[-1], None),))
                continue
            st = b.stamp
            if not st.size:
                continue
            if not self.whole and (st[0] < self.last[name] or bool((np.diff(st) < 0).any())):
                raise Unsorted
            self.last[name] = max(self.last[name], int(st[-1]))
            self.buf[name].append((
                st,
                _dense6(b.position, 'JointState.position', st),
                _dense6(b.velocity, 'JointState.velocity', st),
                _dense6(b.effort, 'JointState.effort', st),
                b.name,
                b.frame_id,
            ))

    def limit(self, name: str) -> float:
        """Return the stamp below which every buffered row of ``name`` is final."""
        return math.inf if self.done or name in self.empty else self.last[name]

    def take(self, name: str, below: float) -> Optional[Tuple[np.ndarray, ...]]:
        """Remove and return the buffered JointState rows of ``name`` stamped below ``below``."""
        if not self.buf[name]:
            return None
        cols = _cat(self.buf[name])
        cut = len(cols[0]) if below == math.inf else int(
            np.searchsorted(cols[0], below, side='left')
        )
        rest = tuple(c[cut:] for c in cols)
        self.buf[name] = [rest] if rest[0].size else []
        return tuple(c[:cut] for c in cols) if cut else None

    def take_rows(self, name: str, n: int) -> np.ndarray:
        """Remove and return the first ``n`` buffered rows of the array topic ``name``."""
        rows = _cat(self.buf[name])[0] if self.buf[name] else np.zeros((0, 6))
        self.buf[name] = [(rows[n:],)] if rows.shape[0] > n else []
        return rows[:n]

    def buffered(self, name: str) -> int:
        """Return the rows buffered of the array topic ``name``."""
        return sum(x[0].shape[0] for x in self.buf[name])

    def key(self) -> float:
        """Return the lowest limit of the stream's JointState topics (the one to read next)."""
        return min((self.limit(n) for n in self.joint_states), default=math.inf)

    def close(self) -> None:
        self.source.close()


@dataclass(frozen=True, eq=False)
class FeedforwardSeries:
    """
    An output bag as arrays: ``legs/feedforward`` in log-time order, ``legs/effort_command``.

    ``stamps`` (N,) int64 header stamps [ns]; ``lengths``, ``rates``, ``forces`` (N, 6) [m, m/s,
    N]; ``names`` and ``frame_ids`` per message; ``log_times`` (N,) [ns]. ``effort_commands``
    (M, 6) [N] in message order with their ``effort_log_times`` (M,) [ns].
    """

    stamps: np.ndarray
    lengths: np.ndarray
    rates: np.ndarray
    forces: np.ndarray
    names: list
    frame_ids: list
    log_times: np.ndarray
    effort_commands: np.ndarray
    effort_log_times: np.ndarray

    def __len__(self) -> int:
        return int(self.stamps.shape[0])


def _six(values: Any, what: str, stamp_ns: int) -> List[float]:
    v = [float(x) for x in values]
    if len(v) != 6:
        raise BagError(
            f'{what} at stamp {stamps.format_ns(stamp_ns)} has {len(v)} values, expected 6'
        )
    return v


def _series(
    joint_states: Sequence[BagMessage], efforts: Sequence[BagMessage]
) -> FeedforwardSeries:
    st, lengths, rates, forces, names, frames, logs = [], [], [], [], [], [], []
    for bm in joint_states:
        m = bm.msg
        s = stamps.to_ns(m.header.stamp)
        st.append(s)
        lengths.append(_six(m.position, 'JointState.position', s))
        rates.append(_six(m.velocity, 'JointState.velocity', s))
        forces.append(_six(m.effort, 'JointState.effort', s))
        names.append(tuple(m.name))
        frames.append(m.header.frame_id)
        logs.append(bm.log_time)
    efforts_ = [_six(bm.msg.data, 'effort_command', bm.log_time) for bm in efforts]
    return FeedforwardSeries(
        stamps=np.array(st, dtype=np.int64),
        lengths=np.array(lengths, dtype=float).reshape(-1, 6),
        rates=np.array(rates, dtype=float).reshape(-1, 6),
        forces=np.array(forces, dtype=float).reshape(-1, 6),
        names=names,
        frame_ids=frames,
        log_times=np.array(logs, dtype=np.int64),
        effort_commands=np.array(efforts_, dtype=float).reshape(-1, 6),
        effort_log_times=np.array([bm.log_time for bm in efforts], dtype=np.int64),
    )


def read_feedforward(path: PathLike, namespace: str = '') -> FeedforwardSeries:
    """
    Read ``legs/feedforward`` (required) and ``legs/effort_command`` (optional) of a bag.

    A JointState without six positions, velocities and efforts, or an effort command without six
    values, raises :class:`BagError`.
    """
    js_name = topics.absolute(topics.JOINT_STATE, namespace)
    wanted = [n for n in output_topics(bag_topics(path), namespace, path)
              if n in (js_name, topics.absolute(topics.EFFORT_COMMAND, namespace))]
    js, ef = [], []
    for m in read_messages(path, wanted):
        (js if m.topic == js_name else ef).append(m)
    return _series(js, ef)

"""
Raw records of a bag in chunks (:class:`RecordChunk`, batch first, not decoded) and warnings.

A *record* is ``(topic, log_time [ns], CDR payload bytes)`` as the container stores it; a chunk
is a run of consecutive records in log-time order. Pure NumPy (the readers are in
:mod:`~stewart_dynamics.bags.storage`, the entry point is
:class:`~stewart_dynamics.bags.source.BagSource`).
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass
import gc
from operator import itemgetter
from pathlib import Path
from typing import Any, Iterable, Iterator, Sequence

import numpy as np

__all__ = ['RecordChunk', 'SourceWarning', 'pick']

_NS = 1_000_000_000


@dataclass(frozen=True, eq=False)
class RecordChunk:
    """
    A run of consecutive records, batch first, in log-time order.

    ``topics``/``msgtypes``: the topic names and ROS types (``pkg/msg/Type``) this chunk's
    ``topic`` indices refer to (chunk-local); ``topic`` (n,) int32; ``log_time`` (n,) int64 [ns]
    (the bag's record time, not the header stamp); ``data``: n CDR payloads (bytes-like, with the
    4-byte encapsulation header), not decoded.
    """

    topics: tuple
    msgtypes: tuple
    topic: np.ndarray
    log_time: np.ndarray
    data: Sequence

    def __len__(self) -> int:
        return int(self.log_time.shape[0])

    @property
    def nbytes(self) -> int:
        """Return the payload bytes of the chunk."""
        return sum(map(len, self.data))

    def select(self, topic: str) -> tuple[np.ndarray, list]:
        """Return ``(log_time (k,), payloads)`` of the records of one topic, in order."""
        if topic not in self.topics:
            return np.empty(0, dtype=np.int64), []
        idx = np.flatnonzero(self.topic == self.topics.index(topic))
        return self.log_time[idx], pick(self.data, idx)

    def decode(self) -> dict[str, tuple[np.ndarray, Any]]:
        """
        Decode the records of every topic with a fast codec type (see ``cdr.FAST_TYPES``).

        Returns ``{topic: (log_time (k,), batch)}`` with the ``cdr.*Batch`` of the topic's k
        payloads; topics of other types are left out (their payloads stay in :meth:`select`).
        """
        from stewart_dynamics.bags import cdr

        return {
            topic: (lt, cdr.decode(ty, data))
            for topic, (ty, lt, data) in self.by_topic().items()
            if ty in cdr.FAST_TYPES
        }

    def by_topic(self) -> dict[str, tuple[str, np.ndarray, list]]:
        """Return ``{topic: (ros_type, log_time (k,), payloads)}`` for the topics present."""
        out = {}
        if len(self) == 0:
            return out
        order = np.argsort(self.topic, kind='stable')
        cuts = np.flatnonzero(np.diff(self.topic[order])) + 1
        for idx in np.split(order, cuts):
            j = int(self.topic[idx[0]])
            out[self.topics[j]] = (self.msgtypes[j], self.log_time[idx], pick(self.data, idx))
        return out


def pick(data: Sequence, idx: np.ndarray) -> list:
    """Return the items ``idx`` (an index array) of a sequence as a list (one C call)."""
    if idx.size == 0:
        return []
    if idx.size == len(data):
        return list(data)
    if idx.size == 1:
        return [data[int(idx[0])]]
    return list(itemgetter(*idx.tolist())(data))


@dataclass(frozen=True)
class SourceWarning:
    """
    Something the caller should tell the user; ``str()`` is one line.

    ``path``: the file; ``records``: wanted records recovered from it; ``stop_offset``: byte
    offset after the last complete record read (of ``file_size``); ``last_log_time``: the
    latest log time recovered [ns] (None if none); ``reason``: what stopped reading.
    """

    path: Path
    records: int
    stop_offset: int
    file_size: int
    last_log_time: int | None
    reason: str
    kind: str = 'unfinished'

    def __str__(self) -> str:
        if self.kind != 'unfinished':
            return f'{self.path}: {self.reason}'
        t = (
            'no record'
            if self.last_log_time is None
            else f'last log time {self.last_log_time // _NS}.{self.last_log_time % _NS:09d} s'
        )
        return (
            f'{self.path}: unfinished MCAP file (no summary): recovered {self.records} '
            f'record(s), stopped at byte {self.stop_offset} of {self.file_size} ({t}): '
            f'{self.reason}'
        )


def _wanted_map(names: Iterable[str], wanted: set[str] | None) -> dict[str, int]:
    out: dict[str, int] = {}
    for t in names:
        if (wanted is None or t in wanted) and t not in out:
            out[t] = len(out)
    return out


class _Chunker:
    """Cut a record stream into chunks of ``chunk_records`` records or about ``chunk_bytes``."""

    def __init__(self, chunk_records: int, chunk_bytes: int) -> None:
        self.max_records = max(1, int(chunk_records))
        self.max_bytes = max(1, int(chunk_bytes))
        self.next = min(self.max_records, 64)  # small until the record size is known

    def size(self) -> int:
        return self.next

    def seen(self, n: int, nbytes: int) -> None:
        if n:
            per = max(1.0, nbytes / n)
            self.next = int(min(self.max_records, max(1, self.max_bytes // per)))


@contextlib.contextmanager
def _gc_paused() -> Iterator[None]:
    """
    Pause the cyclic garbage collector while a chunk is cut from a record iterator.

    A chunk briefly holds ~10k record tuples; with the collector on, they trigger collections
    that also walk every long-lived object of the process (numba, NumPy, the type stores), which
    made chunking cost up to as much as rosbags' own iteration. Nothing cyclic is created inside;
    the previous state is restored.
    """
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def _fmt_exc(exc: BaseException) -> str:
    text = str(exc).splitlines()[0] if str(exc) else ''
    return f'{type(exc).__name__}{": " + text if text else ""}'

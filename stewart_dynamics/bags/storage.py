"""
The container readers behind :class:`~stewart_dynamics.bags.source.BagSource`: one per shape.

Every reader is a library's: ``rosbags.rosbag2.Reader`` (rosbag2 directories with mcap or sqlite3
storage, split or not, compressed or not; bare ``.mcap`` and ``.db3`` files), ``mcap``'s indexed
reader (an MCAP file with a summary that rosbags refuses) and ``mcap``'s stream reader (an
unfinished MCAP file: no summary, maybe a cut record at the end). Each yields
:class:`~stewart_dynamics.bags.records.RecordChunk` s in log-time order.
"""

from __future__ import annotations

import heapq
from itertools import islice
from operator import attrgetter, itemgetter
import os
from pathlib import Path
import struct
from typing import Any, Iterator

import numpy as np

from stewart_dynamics.bags.base import BagError
from stewart_dynamics.bags.records import (
    _Chunker, _fmt_exc, _gc_paused, _wanted_map, pick, RecordChunk, SourceWarning,
)

__all__ = ['open_file', 'RosbagsFile', 'merged_chunks', 'McapIndexedFile', 'McapStreamFile']

_MCAP_MAGIC = b'\x89MCAP0\r\n'
#: Why reading an unfinished MCAP file stopped when it was cut (a killed recorder's usual end).
CUT_RECORD = 'the file ends inside a record, which is cut off (a recording stopped mid-write)'


class RosbagsFile:
    """One ``rosbags.rosbag2.Reader`` (directory, bare .mcap or .db3)."""

    def __init__(self, path: Path) -> None:
        from rosbags.rosbag2 import Reader

        self.path = path
        self.reader = Reader(path)
        self.reader.open()

    def topics(self) -> dict[str, str]:
        return {c.topic: c.msgtype for c in self.reader.connections}

    def counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for c in self.reader.connections:
            out[c.topic] = out.get(c.topic, 0) + int(c.msgcount)
        return out

    def tagged(self, wanted: set[str] | None) -> tuple[dict[str, int], list, np.ndarray]:
        """Topic map, wanted connections and the connection-id -> topic-index table."""
        conns = [c for c in self.reader.connections if wanted is None or c.topic in wanted]
        tmap = _wanted_map((c.topic for c in conns), None)
        lut = np.full(max([c.id for c in self.reader.connections] + [0]) + 1, -1, np.int32)
        for c in conns:
            lut[c.id] = tmap[c.topic]
        return tmap, conns, lut

    def chunks(self, wanted: set[str] | None, chunker: _Chunker) -> Iterator[RecordChunk]:
        tmap, conns, lut = self.tagged(wanted)
        if not conns:  # rosbags reads every topic for an empty connection list
            return
        topics = tuple(tmap)
        types = tuple(next(c.msgtype for c in conns if c.topic == t) for t in topics)
        it = self.reader.messages(connections=conns)
        get_id = attrgetter('id')

        def topic_index(cs):  # connections -> topic indices, in one vectorised lookup
            return lut[np.fromiter(map(get_id, cs), dtype=np.int64, count=len(cs))]

        yield from _record_chunks(it, self.path, topics, types, chunker, topic_index)

    def close(self) -> None:
        if self.reader.is_open:
            self.reader.close()


def merged_chunks(
    files: list[RosbagsFile], wanted: set[str] | None, chunker: _Chunker
) -> Iterator[RecordChunk]:
    """Merge the records of several rosbags readers by log time (split files that overlap)."""
    all_topics: dict[str, str] = {}
    for f in files:
        for t, ty in f.topics().items():
            if wanted is None or t in wanted:
                all_topics.setdefault(t, ty)
    tmap = {t: i for i, t in enumerate(all_topics)}
    streams = []
    for f in files:
        conns = [c for c in f.reader.connections if c.topic in tmap]
        if conns:
            streams.append(
                (tmap[c.topic], t, d) for c, t, d in f.reader.messages(connections=conns)
            )
    merged = heapq.merge(*streams, key=itemgetter(1))
    topics, types = tuple(all_topics), tuple(all_topics.values())
    where = files[0].path.parent if files else None
    yield from _record_chunks(merged, where, topics, types, chunker)


def _record_chunks(
    records, where, topics, types, chunker: _Chunker, topic_index=None
) -> Iterator[RecordChunk]:
    """
    Cut ``(topic index, log time [ns], payload)`` records into chunks of the chunker's size.

    A reader's exception while reading becomes a :class:`BagError` naming ``where``.
    ``topic_index``, if given, maps the first items of a chunk's records (e.g. rosbags
    connections) to the (n,) topic indices.
    """
    while True:
        with _gc_paused():
            try:
                recs = list(islice(records, chunker.size()))
            except Exception as exc:  # noqa: BLE001 - the readers raise many types for damage
                raise BagError(
                    f'{where}: corrupt or truncated, cannot read records ({_fmt_exc(exc)})'
                ) from None
            if not recs:
                return
            tops, ts, ds = zip(*recs)
            del recs
            k = np.asarray(tops, dtype=np.int32) if topic_index is None else topic_index(tops)
            del tops
            chunk = RecordChunk(
                topics, types, k, np.fromiter(ts, dtype=np.int64, count=len(ts)), ds
            )
        chunker.seen(len(chunk), chunk.nbytes)
        yield chunk


class McapIndexedFile:
    """An MCAP file with a summary that rosbags refuses (e.g. not the ros2 profile)."""

    def __init__(self, path: Path) -> None:
        from mcap.reader import make_reader

        self.path = path
        self.fh = open(path, 'rb')
        try:
            self.reader = make_reader(self.fh)
            self.summary = self.reader.get_summary()
        except BaseException:
            self.fh.close()
            raise
        if self.summary is None:
            self.fh.close()
            raise ValueError('no summary')

    def topics(self) -> dict[str, str]:
        s = self.summary
        return {
            ch.topic: (s.schemas[ch.schema_id].name if ch.schema_id in s.schemas else '')
            for ch in s.channels.values()
        }

    def counts(self) -> dict[str, int] | None:
        st = self.summary.statistics
        if st is None:
            return None
        out: dict[str, int] = {}
        for cid, n in st.channel_message_counts.items():
            t = self.summary.channels[cid].topic
            out[t] = out.get(t, 0) + n
        return out

    def chunks(self, wanted: set[str] | None, chunker: _Chunker) -> Iterator[RecordChunk]:
        tys = self.topics()
        tmap = _wanted_map(tys, wanted)
        if not tmap:
            return
        topics, types = tuple(tmap), tuple(tys[t] for t in tmap)
        it = (
            (tmap[ch.topic], m.log_time, m.data)
            for _, ch, m in self.reader.iter_messages(topics=list(tmap), log_time_order=True)
        )
        yield from _record_chunks(it, self.path, topics, types, chunker)

    def close(self) -> None:
        self.fh.close()


class McapStreamFile:
    """An MCAP file read front to back with ``mcap``'s stream reader (unfinished files)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._topics: dict[str, str] | None = None
        self._counts: dict[str, int] | None = None

    def _records(self, out: dict) -> Iterator[tuple[str, str, int, bytes]]:
        """Yield ``(topic, type, log_time, data)``; set ``out['stop']`` etc. when done."""
        from mcap.exceptions import EndOfFile
        from mcap.records import Channel, Message, Schema
        from mcap.stream_reader import StreamReader

        schemas: dict[int, str] = {}
        channels: dict[int, tuple[str, str]] = {}
        with open(self.path, 'rb') as fh:
            good = 0
            try:
                for rec in StreamReader(fh, validate_crcs=True).records:
                    if isinstance(rec, Message):
                        ch = channels.get(rec.channel_id)
                        if ch is not None:
                            yield ch[0], ch[1], rec.log_time, rec.data
                    elif isinstance(rec, Channel):
                        channels[rec.id] = (rec.topic, schemas.get(rec.schema_id, ''))
                    elif isinstance(rec, Schema):
                        schemas[rec.id] = rec.name
                    good = fh.tell()
                out['reason'] = None
            except (EndOfFile, struct.error):
                # EndOfFile: the cut fell in a record's body; struct.error (e.g. 'unpack requires
                # a buffer of 8 bytes'): in its opcode, length or a field of its header.
                out['reason'] = CUT_RECORD
            except Exception as exc:  # noqa: BLE001 - whatever the damage looks like
                out['reason'] = f'a record after it is damaged ({_fmt_exc(exc)})'
            out['stop'] = good
            out['size'] = os.fstat(fh.fileno()).st_size

    def _scan(self) -> None:
        """Read the file once for its topics and counts; nothing readable at all is an error."""
        topics: dict[str, str] = {}
        counts: dict[str, int] = {}
        info: dict = {}
        last = None
        for t, ty, lt, _ in self._records(info):
            topics.setdefault(t, ty)
            counts[t] = counts.get(t, 0) + 1
            last = lt if last is None else max(last, lt)
        if not topics and info.get('reason') is not None:
            raise BagError(
                str(SourceWarning(self.path, 0, info['stop'], info['size'], last, info['reason']))
            )
        self._topics, self._counts = topics, counts

    def topics(self) -> dict[str, str]:
        if self._topics is None:
            self._scan()
        return dict(self._topics)

    def counts(self) -> dict[str, int]:
        if self._counts is None:
            self._scan()
        return dict(self._counts)

    def chunks(
        self, wanted: set[str] | None, chunker: _Chunker, warnings: list
    ) -> Iterator[RecordChunk]:
        info: dict = {}
        tmap: dict[str, int] = {}
        types: list[str] = []
        buf_t: list[int] = []
        buf_k: list[int] = []
        buf_d: list[bytes] = []
        count = 0
        last = None

        def flush(n: int) -> RecordChunk:
            nonlocal buf_t, buf_k, buf_d
            ts = np.asarray(buf_t, dtype=np.int64)
            order = np.argsort(ts, kind='stable')
            take, keep = order[:n], np.sort(order[n:])
            ks = np.asarray(buf_k, dtype=np.int32)
            chunk = RecordChunk(
                tuple(tmap), tuple(types), ks[take], ts[take], pick(buf_d, take)
            )
            buf_t = ts[keep].tolist()
            buf_k = ks[keep].tolist()
            buf_d = pick(buf_d, keep)
            chunker.seen(len(chunk), chunk.nbytes)
            return chunk

        for topic, ty, t, d in self._records(info):
            if wanted is not None and topic not in wanted:
                continue
            k = tmap.get(topic)
            if k is None:
                k = tmap[topic] = len(tmap)
                types.append(ty)
            buf_t.append(t)
            buf_k.append(k)
            buf_d.append(d)
            count += 1
            last = t if last is None else max(last, t)
            if len(buf_t) >= 2 * chunker.size():
                yield flush(chunker.size())
        while buf_t:
            yield flush(chunker.size())
        if info.get('reason') is not None:
            warnings.append(
                SourceWarning(
                    self.path, count, info['stop'], info['size'], last, info['reason']
                )
            )

    def close(self) -> None:
        pass


def open_file(path: Path) -> Any:
    """Open one bare storage file with the best reader for it (see the module docstring)."""
    from rosbags.rosbag2 import ReaderError

    try:
        return RosbagsFile(path)
    except ReaderError as exc:
        first = exc
    except Exception as exc:  # noqa: BLE001 - a damaged file can raise anything
        first = exc
    if path.suffix != '.mcap':
        raise BagError(f'{path}: cannot open ({_fmt_exc(first)})')
    with open(path, 'rb') as fh:
        if fh.read(8) != _MCAP_MAGIC:
            raise BagError(f'{path}: not an MCAP file (bad magic bytes)')
    try:
        return McapIndexedFile(path)
    except Exception:  # noqa: BLE001 - no usable summary: read it as a stream
        return McapStreamFile(path)


def kind_of(f: Any, suffix: str) -> str:
    if isinstance(f, McapStreamFile):
        return 'mcap-stream'
    if isinstance(f, McapIndexedFile):
        return 'mcap-indexed'
    return 'mcap' if suffix == '.mcap' else 'sqlite3'

"""
Raw records of a bag of any shape, in bounded chunks, in log-time order.

A *record* is ``(topic, log_time [ns], CDR payload bytes)``, not decoded (see
:mod:`stewart_dynamics.tools.cdr` for that). The containers are read by the libraries, never by
hand:

* a rosbag2 directory (``metadata.yaml``) with ``mcap`` or ``sqlite3`` storage, one file or several
  (split bags), chunks compressed with zstd or lz4 or not at all, rosbag2 file/message compression:
  ``rosbags.rosbag2.Reader``; split files are read one after the other when their time ranges in
  metadata.yaml follow each other, and merged by log time when they overlap;
* a bare ``.mcap`` (ros2 profile) or ``.db3`` file: ``rosbags`` as well; an MCAP file that rosbags
  refuses but that has a summary (another profile): ``mcap``'s indexed reader;
* an *unfinished* ``.mcap`` (a recorder killed before closing it: no summary, no footer, maybe a
  cut record at the end): ``mcap``'s stream reader, which recovers every record up to the last
  complete one; :attr:`BagSource.warnings` then holds a :class:`SourceWarning` with the count
  and where reading stopped. Records of an unfinished file come in file order, sorted by log time
  within a window of two chunks;
* a directory without ``metadata.yaml`` (the recorder died before writing it): its ``.mcap``/
  ``.db3`` files in split order, each as a bare file, with a warning.

Memory is bounded: at most a chunk of records (``chunk_records`` records, or about
``chunk_bytes`` payload bytes for big messages) plus the libraries' own buffers (one or two
decompressed MCAP chunks) is held at a time. Topic names follow :func:`input_topics` /
:func:`output_topics` (``NS/platform/...`` in, ``NS/legs/...`` out); topics not asked for are
skipped by the library without being copied.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass
import gc
import heapq
from itertools import islice
from operator import attrgetter, itemgetter
import os
from pathlib import Path
import re
from typing import Any, Iterable, Iterator, Sequence

import numpy as np

from stewart_dynamics.tools.bags import (
    ACCEL_TOPIC,
    ACCEL_TYPE,
    BagError,
    BagWriter,
    EFFORT_TOPIC,
    FEEDFORWARD_TOPIC,
    FLOAT64_ARRAY_TYPE,
    JOINT_STATE_TYPE,
    POSE_TOPIC,
    POSE_TYPE,
    TRAJECTORY_TOPIC,
    TRAJECTORY_TYPE,
    TWIST_TOPIC,
    TWIST_TYPE,
)

__all__ = [
    'BagSource',
    'RecordChunk',
    'SourceWarning',
    'normalize_namespace',
    'input_topics',
    'output_topics',
    'write_raw_batch',
]

_MCAP_MAGIC = b'\x89MCAP0\r\n'
_SPLIT_INDEX = re.compile(r'_(\d+)\.(mcap|db3)$')
_NAME_TOKEN = re.compile(r'^[A-Za-z_][A-Za-z0-9_]*$')
_NS = 1_000_000_000


# ---------------------------------------------------------------------------------------- topics


def normalize_namespace(namespace: str | None) -> str:
    """
    Return a ROS namespace as ``''`` (root) or ``'/a/b'`` (leading slash, no trailing slash).

    Accepts ``None``, ``''``, ``'/'``, ``'hexapod'``, ``'/hexapod/'``, ``'a/b'``; raises
    ValueError for a name that is not a valid ROS 2 namespace (empty tokens, tokens starting with
    a digit, characters other than letters, digits and ``_``, or ``~``/substitutions).
    """
    ns = (namespace or '').strip()
    if ns in ('', '/'):
        return ''
    tokens = ns.strip('/').split('/')
    if not all(_NAME_TOKEN.match(t) for t in tokens):
        raise ValueError(f'invalid ROS namespace {namespace!r}')
    return '/' + '/'.join(tokens)


def input_topics(namespace: str | None = '') -> dict[str, str]:
    """
    Return ``{topic: ros_type}`` of the setpoint inputs under ``namespace``.

    ``NS/platform/pose_setpoint`` (PoseStamped), ``NS/platform/twist_setpoint`` (TwistStamped),
    ``NS/platform/accel_setpoint`` (AccelStamped), ``NS/platform/trajectory_setpoint``
    (MultiDOFJointTrajectory), in that order.
    """
    ns = normalize_namespace(namespace)
    return {
        ns + POSE_TOPIC: POSE_TYPE,
        ns + TWIST_TOPIC: TWIST_TYPE,
        ns + ACCEL_TOPIC: ACCEL_TYPE,
        ns + TRAJECTORY_TOPIC: TRAJECTORY_TYPE,
    }


def output_topics(namespace: str | None = '') -> dict[str, str]:
    """Return ``{topic: ros_type}`` of ``NS/legs/feedforward`` and ``NS/legs/effort_command``."""
    ns = normalize_namespace(namespace)
    return {ns + FEEDFORWARD_TOPIC: JOINT_STATE_TYPE, ns + EFFORT_TOPIC: FLOAT64_ARRAY_TYPE}


# ---------------------------------------------------------------------------------------- chunks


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
        return self.log_time[idx], _pick(self.data, idx)

    def decode(self) -> dict[str, tuple[np.ndarray, Any]]:
        """
        Decode the records of every topic with a fast codec type (see ``cdr.FAST_TYPES``).

        Returns ``{topic: (log_time (k,), batch)}`` with the ``cdr.*Batch`` of the topic's k
        payloads; topics of other types are left out (their payloads stay in :meth:`select`).
        """
        from stewart_dynamics.tools import cdr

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
            out[self.topics[j]] = (self.msgtypes[j], self.log_time[idx], _pick(self.data, idx))
        return out


def _pick(data: Sequence, idx: np.ndarray) -> list:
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


# --------------------------------------------------------------------------------------- backends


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


class _RosbagsFile:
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
        while True:
            with _gc_paused():
                try:
                    recs = list(islice(it, chunker.size()))
                except Exception as exc:  # noqa: BLE001 - rosbags raises many types for damage
                    raise BagError(
                        f'{self.path}: cannot read records ({_fmt_exc(exc)})'
                    ) from None
                if not recs:
                    return
                cs, ts, ds = zip(*recs)
                n = len(recs)
                del recs
                ids = np.fromiter(map(get_id, cs), dtype=np.int64, count=n)
                del cs
                chunk = RecordChunk(
                    topics, types, lut[ids], np.fromiter(ts, dtype=np.int64, count=n), ds
                )
            chunker.seen(n, chunk.nbytes)
            yield chunk

    def close(self) -> None:
        if self.reader.is_open:
            self.reader.close()


def _merged_chunks(
    files: list[_RosbagsFile], wanted: set[str] | None, chunker: _Chunker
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
                (t, tmap[c.topic], d) for c, t, d in f.reader.messages(connections=conns)
            )
    merged = heapq.merge(*streams, key=itemgetter(0))
    topics, types = tuple(all_topics), tuple(all_topics.values())
    while True:
        with _gc_paused():
            try:
                recs = list(islice(merged, chunker.size()))
            except Exception as exc:  # noqa: BLE001
                where = files[0].path.parent
                raise BagError(f'{where}: cannot read records ({_fmt_exc(exc)})') from None
            if not recs:
                return
            ts, tops, ds = zip(*recs)
            del recs
            chunk = RecordChunk(
                topics,
                types,
                np.asarray(tops, dtype=np.int32),
                np.fromiter(ts, dtype=np.int64, count=len(ts)),
                ds,
            )
        chunker.seen(len(chunk), chunk.nbytes)
        yield chunk


class _McapIndexedFile:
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
        while True:
            with _gc_paused():
                try:
                    recs = list(islice(it, chunker.size()))
                except Exception as exc:  # noqa: BLE001
                    raise BagError(
                        f'{self.path}: cannot read records ({_fmt_exc(exc)})'
                    ) from None
                if not recs:
                    return
                tops, ts, ds = zip(*recs)
                del recs
                chunk = RecordChunk(
                    topics,
                    types,
                    np.asarray(tops, dtype=np.int32),
                    np.fromiter(ts, dtype=np.int64, count=len(ts)),
                    ds,
                )
            chunker.seen(len(chunk), chunk.nbytes)
            yield chunk

    def close(self) -> None:
        self.fh.close()


class _McapStreamFile:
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
            except EndOfFile:
                out['reason'] = 'the file ends inside a record (EndOfFile)'
            except Exception as exc:  # noqa: BLE001 - whatever the cut looks like
                out['reason'] = _fmt_exc(exc)
            out['stop'] = good
            out['size'] = os.fstat(fh.fileno()).st_size

    def _scan(self) -> None:
        topics: dict[str, str] = {}
        counts: dict[str, int] = {}
        for t, ty, _, _ in self._records({}):
            topics.setdefault(t, ty)
            counts[t] = counts.get(t, 0) + 1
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
                tuple(tmap), tuple(types), ks[take], ts[take], _pick(buf_d, take)
            )
            buf_t = ts[keep].tolist()
            buf_k = ks[keep].tolist()
            buf_d = _pick(buf_d, keep)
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


def _open_file(path: Path) -> Any:
    """Open one bare storage file with the best reader for it (see the module docstring)."""
    from rosbags.rosbag2 import ReaderError

    try:
        return _RosbagsFile(path)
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
        return _McapIndexedFile(path)
    except Exception:  # noqa: BLE001 - no usable summary: read it as a stream
        return _McapStreamFile(path)


def _split_key(p: Path) -> tuple:
    m = _SPLIT_INDEX.search(p.name)
    return (int(m.group(1)) if m else -1, p.name)


def _sequential(files_meta: list) -> bool:
    """Tell whether the ``files`` of metadata.yaml follow each other in time (ordered concat)."""
    try:
        spans = [
            (
                int(f['starting_time']['nanoseconds_since_epoch']),
                int(f['duration']['nanoseconds']),
            )
            for f in files_meta
        ]
    except (KeyError, TypeError, ValueError):
        return False
    return all(s1 >= s0 + d0 for (s0, d0), (s1, _) in zip(spans, spans[1:]))


class BagSource:
    """
    Raw records of a bag, chunk by chunk, in log-time order (see the module docstring).

    ``path``: a rosbag2 directory, a bare ``.mcap``/``.db3`` file, or a directory of storage
    files without metadata.yaml. ``topics``: the topic names to read (None: all); names the bag
    does not have are ignored (compare with :attr:`topics`). ``chunk_records``/``chunk_bytes``:
    bound a chunk. Opening raises :class:`~stewart_dynamics.tools.bags.BagError` (one line) for a
    missing or unreadable bag; so does reading a damaged finished bag. Use as a context manager.
    """

    def __init__(
        self,
        path: str | os.PathLike,
        topics: Iterable[str] | None = None,
        *,
        chunk_records: int = 10_000,
        chunk_bytes: int = 16 << 20,
    ) -> None:
        self.path = Path(path)
        self.wanted = None if topics is None else set(topics)
        self.warnings: list[SourceWarning] = []
        self._chunker = _Chunker(chunk_records, chunk_bytes)
        self._files: list[Any] = []
        self._merge = False
        self.kind = ''
        if not self.path.exists():
            raise BagError(f'{self.path}: no such file or directory')
        try:
            self._open()
        except BaseException:
            self.close()
            raise

    def _open(self) -> None:
        p = self.path
        if p.is_file():
            if p.suffix not in ('.mcap', '.db3'):
                raise BagError(f'{p}: not a bag (expected a rosbag2 directory, .mcap or .db3)')
            f = _open_file(p)
            self._files = [f]
            self.kind = _kind(f, p.suffix)
            return
        meta = p / 'metadata.yaml'
        if meta.is_file():
            self._open_rosbag2(meta)
            return
        found = sorted(
            (x for x in p.iterdir() if x.suffix in ('.mcap', '.db3') and x.is_file()),
            key=_split_key,
        )
        if not found:
            raise BagError(f'{p}: not a rosbag2 directory (no metadata.yaml, no .mcap/.db3 file)')
        self.warnings.append(
            SourceWarning(
                p, 0, 0, 0, None,
                f'no metadata.yaml; reading {len(found)} storage file(s) in split order: '
                + ', '.join(x.name for x in found),
                kind='no_metadata',
            )
        )
        self._files = [_open_file(x) for x in found]
        self.kind = 'directory-without-metadata'

    def _open_rosbag2(self, meta: Path) -> None:
        import yaml

        try:
            info = yaml.safe_load(meta.read_text())['rosbag2_bagfile_information']
            storage = info.get('storage_identifier')
            rel = [Path(x).name for x in info['relative_file_paths']]
        except Exception as exc:  # noqa: BLE001 - any malformation is one user-facing problem
            raise BagError(f'{meta}: malformed rosbag2 metadata ({_fmt_exc(exc)})') from None
        if storage not in ('mcap', 'sqlite3'):
            raise BagError(f"{self.path}: storage '{storage}' is not supported (mcap, sqlite3)")
        missing = [x for x in rel if not (self.path / x).is_file()]
        if missing:
            raise BagError(f'{self.path}: storage file(s) {", ".join(missing)} listed in '
                           'metadata.yaml missing')
        self.kind = f'rosbag2-{storage}'
        compressed = bool(info.get('compression_mode')) and str(
            info.get('compression_mode')).lower() != 'none'
        if len(rel) <= 1 or compressed or _sequential(info.get('files') or []):
            try:
                self._files = [_RosbagsFile(self.path)]
                return
            except Exception as exc:  # noqa: BLE001
                if compressed or storage != 'mcap':
                    raise BagError(f'{self.path}: cannot open ({_fmt_exc(exc)})') from None
                # e.g. the last split file of a killed recorder: read the files one by one
        self._files = [_open_file(self.path / x) for x in rel]
        self._merge = len(self._files) > 1 and all(
            isinstance(f, _RosbagsFile) for f in self._files
        ) and not _sequential(info.get('files') or [])

    @property
    def files(self) -> list[Path]:
        """Return the paths being read: storage files, or the rosbag2 directory."""
        return [f.path for f in self._files]

    @property
    def topics(self) -> dict[str, str]:
        """
        Return ``{topic: ros_type}`` of every topic in the bag (not only the wanted ones).

        For an unfinished MCAP file this reads the file once (there is no summary to ask).
        """
        out: dict[str, str] = {}
        for f in self._files:
            for t, ty in f.topics().items():
                out.setdefault(t, ty)
        return out

    @property
    def message_counts(self) -> dict[str, int] | None:
        """Return ``{topic: count}`` from the bag's index (None when a file has none)."""
        out: dict[str, int] = {}
        for f in self._files:
            c = f.counts()
            if c is None:
                return None
            for t, n in c.items():
                out[t] = out.get(t, 0) + n
        return out

    def chunks(self) -> Iterator[RecordChunk]:
        """Yield the wanted records as :class:`RecordChunk` s, in log-time order."""
        if self._merge:
            yield from _merged_chunks(self._files, self.wanted, self._chunker)
            return
        for f in self._files:
            if isinstance(f, _McapStreamFile):
                yield from f.chunks(self.wanted, self._chunker, self.warnings)
            else:
                yield from f.chunks(self.wanted, self._chunker)

    def records(self) -> Iterator[tuple[str, int, Any]]:
        """Yield ``(topic, log_time, payload)`` one by one (convenience; chunks are faster)."""
        for c in self.chunks():
            for k, t, d in zip(c.topic.tolist(), c.log_time.tolist(), c.data):
                yield c.topics[k], t, d

    def close(self) -> None:
        """Close the underlying readers."""
        for f in self._files:
            try:
                f.close()
            except Exception:  # noqa: BLE001 - closing is best effort
                pass

    def __enter__(self) -> 'BagSource':
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def _kind(f: Any, suffix: str) -> str:
    if isinstance(f, _McapStreamFile):
        return 'mcap-stream'
    if isinstance(f, _McapIndexedFile):
        return 'mcap-indexed'
    return 'mcap' if suffix == '.mcap' else 'sqlite3'


# ---------------------------------------------------------------------------------------- writing


def write_raw_batch(writer: BagWriter, topic: str, log_time: Any, payloads: Sequence) -> None:
    """
    Write N already serialised messages of ``topic`` through ``BagWriter.write_raw``.

    ``log_time`` (N,) int [ns] (also the publish time); ``payloads`` N CDR byte strings (e.g.
    from :func:`stewart_dynamics.tools.cdr.encode_joint_state`). The writer streams: chunks go to
    disk as they fill, so memory stays bounded whatever the bag length.
    """
    times = np.asarray(log_time, dtype=np.int64).reshape(-1)
    if times.shape[0] != len(payloads):
        raise ValueError(f'{times.shape[0]} log times for {len(payloads)} payloads')
    write = writer.write_raw
    for t, d in zip(times.tolist(), payloads):
        write(topic, t, d)

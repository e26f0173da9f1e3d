"""
Raw records of a bag of any shape, in bounded chunks, in log-time order.

A *record* is ``(topic, log_time [ns], CDR payload bytes)``, not decoded (see
:mod:`stewart_dynamics.bags.cdr` for that). The containers are read by the libraries, never by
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
decompressed MCAP chunks) is held at a time. Topics are asked for by absolute name (the topic
table's :func:`~stewart_dynamics.feedforward.topics.absolute` in a namespace); topics not asked for
are skipped by the library without being copied.

Modules: :mod:`.records` (chunks, warnings), :mod:`.storage` (one reader per container shape).
"""

from __future__ import annotations

import os
from pathlib import Path
import re
from typing import Any, Dict, Iterable, Iterator, Optional

from stewart_dynamics.bags.base import BagError, BagMessage, PathLike
from stewart_dynamics.bags.records import _Chunker, _fmt_exc, RecordChunk, SourceWarning
from stewart_dynamics.bags.storage import (
    kind_of,
    McapStreamFile,
    merged_chunks,
    open_file,
    RosbagsFile,
)

__all__ = [
    'BagSource', 'RecordChunk', 'SourceWarning', 'bag_topics', 'message_counts', 'read_messages'
]

_SPLIT_INDEX = re.compile(r'_(\d+)\.(mcap|db3)$')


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
    bound a chunk. Opening raises :class:`~stewart_dynamics.bags.BagError` (one line) for a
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
            f = open_file(p)
            self._files = [f]
            self.kind = kind_of(f, p.suffix)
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
        self._files = [open_file(x) for x in found]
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
                self._files = [RosbagsFile(self.path)]
                return
            except Exception as exc:  # noqa: BLE001
                if compressed or storage != 'mcap':
                    raise BagError(f'{self.path}: cannot open ({_fmt_exc(exc)})') from None
                # e.g. the last split file of a killed recorder: read the files one by one
        self._files = [open_file(self.path / x) for x in rel]
        self._merge = len(self._files) > 1 and all(
            isinstance(f, RosbagsFile) for f in self._files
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
        """
        Yield the wanted records as :class:`RecordChunk` s, in log-time order.

        When nothing at all could be read and a file was unfinished, raises
        :class:`~stewart_dynamics.bags.BagError` with the warning (a cut inside the first
        MCAP chunk leaves nothing to recover).
        """
        n = 0
        for chunk in self._chunks():
            n += len(chunk)
            yield chunk
        cut = [w for w in self.warnings if w.kind == 'unfinished']
        if n == 0 and cut:
            raise BagError(str(cut[0]))

    def _chunks(self) -> Iterator[RecordChunk]:
        if self._merge:
            yield from merged_chunks(self._files, self.wanted, self._chunker)
            return
        for f in self._files:
            if isinstance(f, McapStreamFile):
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


def bag_topics(path: PathLike) -> Dict[str, str]:
    """Return ``{topic: ROS 2 type}`` of every topic of a bag of any shape (BagSource)."""
    with BagSource(path) as src:
        return src.topics


def message_counts(path: PathLike) -> Dict[str, int]:
    """Return ``{topic: messages}`` from the bag's index (empty when it has none: unfinished)."""
    with BagSource(path) as src:
        return src.message_counts or {}


def read_messages(path: PathLike, topics: Optional[Iterable[str]] = None) -> Iterator[BagMessage]:
    """
    Yield the messages of ``topics`` (all when ``None``) of a bag of any shape, in log-time order.

    Records come from :class:`~stewart_dynamics.bags.source.BagSource` and are decoded one
    by one with ``rosbags``' Jazzy type store (``msg`` is ``None`` for a type it does not know;
    ``data`` holds the bytes). A damaged file raises :class:`BagError`, possibly after some
    messages were yielded (a consumer that must not act on a partial bag collects first or writes
    atomically). For many messages, decode chunks with :mod:`stewart_dynamics.bags.cdr`.
    """
    from stewart_dynamics.bags.cdr import typestore

    ts = typestore()
    with BagSource(path, topics) as src:
        for chunk in src.chunks():
            known = [t in ts.types for t in chunk.msgtypes]
            for k, t, d in zip(chunk.topic.tolist(), chunk.log_time.tolist(), chunk.data):
                ty = chunk.msgtypes[k]
                try:
                    msg = ts.deserialize_cdr(bytes(d), ty) if known[k] else None
                except Exception as exc:  # noqa: BLE001 - rosbags raises several types
                    raise BagError(
                        f'{path}: a {ty} message on {chunk.topics[k]} cannot be decoded '
                        f'({type(exc).__name__})'
                    ) from None
                yield BagMessage(chunk.topics[k], ty, t, msg, bytes(d))

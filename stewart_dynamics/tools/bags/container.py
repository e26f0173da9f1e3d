"""
Opening bags: the MCAP file of a bag, its topics, its messages in log-time order.

A bag is anything :class:`~stewart_dynamics.tools.bags.source.BagSource` reads: a rosbag2
directory (mcap or sqlite3 storage, one or several files, compressed or not), a bare ``.mcap`` or
``.db3`` file, an unfinished ``.mcap``. :func:`resolve_mcap` is the one function here that wants
the single MCAP file of a bag this package writes. Every problem with an input bag raises
:class:`BagError` with a one-line message naming the path and the problem.
"""

from __future__ import annotations

from dataclasses import dataclass
import os
from pathlib import Path
from typing import Any, Dict, Iterable, Iterator, Optional, Union

from stewart_dynamics.tools.errors import ToolError

__all__ = [
    'BagError',
    'BagMessage',
    'PathLike',
    'resolve_mcap',
    'bag_topics',
    'message_counts',
    'read_messages',
]

PathLike = Union[str, 'os.PathLike[str]']
_MAGIC = b'\x89MCAP0\r\n'


class BagError(ToolError):
    """A problem with a bag (missing, corrupt, wrong topics or types): a one-line message."""


@dataclass(frozen=True)
class BagMessage:
    """
    One message of a bag: topic, ROS 2 type, log time [ns], the decoded message, the CDR bytes.

    ``msg`` is the message decoded by ``rosbags`` (attribute access, like an rclpy message);
    ``data`` the serialised bytes as stored (empty when built by hand).
    """

    topic: str
    msgtype: str
    log_time: int
    msg: Any
    data: bytes = b''


def resolve_mcap(path: PathLike) -> Path:
    """
    Return the ``.mcap`` file of a bag: ``path`` itself, or the one file of a rosbag2 directory.

    Raises :class:`BagError` for a missing path, a file that is not MCAP or a malformed directory.
    """
    p = Path(path)
    if not p.exists():
        raise BagError(f'{p}: no such file or directory')
    if p.is_file():
        with open(p, 'rb') as f:
            magic = f.read(8)
        if magic != _MAGIC:
            raise BagError(f'{p}: not an MCAP file (bad magic bytes)')
        return p
    meta = p / 'metadata.yaml'
    if not meta.is_file():
        raise BagError(f'{p}: not a rosbag2 directory (no metadata.yaml)')
    import yaml

    try:
        info = yaml.safe_load(meta.read_text())['rosbag2_bagfile_information']
        storage = info.get('storage_identifier')
        files = list(info['relative_file_paths'])
    except Exception as exc:  # noqa: BLE001 - any malformation is the same user-facing problem
        raise BagError(
            f'{meta}: malformed rosbag2 metadata ({type(exc).__name__}: {exc})'
        ) from None
    if storage != 'mcap':
        raise BagError(f"{p}: storage '{storage}' is not supported (only mcap)")
    if len(files) != 1:
        raise BagError(f'{p}: expected one storage file, metadata.yaml lists {len(files)}')
    f = p / Path(files[0]).name
    if not f.is_file():
        raise BagError(f'{p}: storage file {f.name} listed in metadata.yaml is missing')
    return resolve_mcap(f)


def _source(path: PathLike, topics: Optional[Iterable[str]] = None) -> Any:
    from stewart_dynamics.tools.bags.source import BagSource

    return BagSource(path, topics)


def bag_topics(path: PathLike) -> Dict[str, str]:
    """Return ``{topic: ROS 2 type}`` of every topic of a bag of any shape (BagSource)."""
    with _source(path) as src:
        return src.topics


def message_counts(path: PathLike) -> Dict[str, int]:
    """Return ``{topic: messages}`` from the bag's index (empty when it has none: unfinished)."""
    with _source(path) as src:
        return src.message_counts or {}


def read_messages(path: PathLike, topics: Optional[Iterable[str]] = None) -> Iterator[BagMessage]:
    """
    Yield the messages of ``topics`` (all when ``None``) of a bag of any shape, in log-time order.

    Records come from :class:`~stewart_dynamics.tools.bags.source.BagSource` and are decoded one
    by one with ``rosbags``' Jazzy type store (``msg`` is ``None`` for a type it does not know;
    ``data`` holds the bytes). A damaged file raises :class:`BagError`, possibly after some
    messages were yielded (a consumer that must not act on a partial bag collects first or writes
    atomically). For many messages, decode chunks with :mod:`stewart_dynamics.tools.cdr`.
    """
    from stewart_dynamics.tools.cdr import typestore

    ts = typestore()
    with _source(path, topics) as src:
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

"""
Opening bags: the MCAP file of a bag, its topics, its messages in log-time order.

A bag is a rosbag2 directory (``metadata.yaml``, format version 9 as written by ROS 2 Jazzy, plus
one ``.mcap``) or a bare ``.mcap`` file. Messages are CDR with embedded ``ros2msg`` schemas and are
decoded with ``mcap_ros2`` (imported when a bag is read, not with this module). Every problem with
an input bag raises :class:`BagError` with a one-line message naming the path and the problem.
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

    ``msg`` is the message decoded by ``mcap_ros2`` (attribute access, like an rclpy message);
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


def _corrupt(path: Path, exc: BaseException) -> BagError:
    detail = str(exc).splitlines()[0] if str(exc) else ''
    return BagError(
        f'{path}: corrupt or truncated MCAP file ({type(exc).__name__}'
        f'{": " + detail if detail else ""})'
    )


def _no_summary(path: Path) -> BagError:
    return BagError(f'{path}: MCAP file has no summary section (truncated or still being written)')


def _summary(path: PathLike) -> Any:
    from mcap.reader import make_reader

    f = resolve_mcap(path)
    try:
        with open(f, 'rb') as fh:
            summary = make_reader(fh).get_summary()
    except Exception as exc:  # noqa: BLE001 - mcap raises many types for damaged files
        raise _corrupt(f, exc) from None
    if summary is None:
        raise _no_summary(f)
    return summary


def bag_topics(path: PathLike) -> Dict[str, str]:
    """Return ``{topic: ROS 2 type}`` of every channel of a bag (from the MCAP summary)."""
    summary = _summary(path)
    out = {}
    for ch in summary.channels.values():
        schema = summary.schemas.get(ch.schema_id)
        out[ch.topic] = schema.name if schema is not None else ''
    return out


def message_counts(path: PathLike) -> Dict[str, int]:
    """Return ``{topic: messages}`` of a bag from its MCAP summary (0 when not recorded there)."""
    summary = _summary(path)
    stats = summary.statistics
    per_channel = dict(stats.channel_message_counts) if stats is not None else {}
    return {ch.topic: int(per_channel.get(cid, 0)) for cid, ch in summary.channels.items()}


def read_messages(path: PathLike, topics: Optional[Iterable[str]] = None) -> Iterator[BagMessage]:
    """
    Yield the decoded messages of ``topics`` (all when ``None``) in log-time order.

    CRCs are validated; a damaged file raises :class:`BagError`, possibly after some messages were
    yielded (a consumer that must not act on a partial bag collects first or writes atomically).
    """
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    f = resolve_mcap(path)
    wanted = None if topics is None else list(topics)
    try:
        with open(f, 'rb') as fh:
            reader = make_reader(fh, validate_crcs=True, decoder_factories=[DecoderFactory()])
            if reader.get_summary() is None:
                raise _no_summary(f)
            for schema, channel, message, decoded in reader.iter_decoded_messages(
                topics=wanted, log_time_order=True
            ):
                yield BagMessage(
                    channel.topic,
                    schema.name if schema else '',
                    message.log_time,
                    decoded,
                    message.data,
                )
    except BagError:
        raise
    except Exception as exc:  # noqa: BLE001 - mcap raises many types for damaged files
        raise _corrupt(f, exc) from None

"""
Opening bags: the MCAP file of a bag, its topics, its messages in log-time order.

A bag is anything :class:`~stewart_dynamics.bags.source.BagSource` reads: a rosbag2
directory (mcap or sqlite3 storage, one or several files, compressed or not), a bare ``.mcap`` or
``.db3`` file, an unfinished ``.mcap``. :func:`resolve_mcap` is the one function here that wants
the single MCAP file of a bag this package writes. Every problem with an input bag raises
:class:`BagError` with a one-line message naming the path and the problem.
"""

from __future__ import annotations

from dataclasses import dataclass
import os
from pathlib import Path
from typing import Any, Union

from stewart_dynamics.errors import ToolError

__all__ = [
    'BagError',
    'BagMessage',
    'PathLike',
    'resolve_mcap',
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

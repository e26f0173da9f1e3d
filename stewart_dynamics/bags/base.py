"""
The names every module of :mod:`stewart_dynamics.bags` shares: the error, a message, a path.

A bag is anything :class:`~stewart_dynamics.bags.source.BagSource` reads: a rosbag2
directory (mcap or sqlite3 storage, one or several files, compressed or not), a bare ``.mcap`` or
``.db3`` file, an unfinished ``.mcap``. Every problem with an input bag raises :class:`BagError`
with a one-line message naming the path and the problem.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from stewart_dynamics.errors import ToolError
from stewart_dynamics.paths import PathLike  # noqa: F401 - one path type, re-exported

__all__ = [
    'BagError',
    'BagMessage',
    'PathLike',
    'Unsorted',
]


class BagError(ToolError):
    """A problem with a bag (missing, corrupt, wrong topics or types): a one-line message."""


class Unsorted(Exception):
    """A topic of the bag is not in stamp order: a streaming reader cannot merge it."""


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

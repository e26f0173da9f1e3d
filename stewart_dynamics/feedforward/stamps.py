"""
The one stamp codec: ROS time stamps as integer nanoseconds (pure Python, no ROS import).

A stamp is handled as ``sec * 10**9 + nanosec`` [ns], an exact integer, so that equal stamps
compare equal. builtin_interfaces/Time holds ``int32 sec`` and ``uint32 nanosec``;
builtin_interfaces/Duration ``int32 sec`` and ``uint32 nanosec`` with ``nanosec`` in [0, 1e9). The
functions below read any object with ``sec`` and ``nanosec`` attributes (an rclpy message, a
decoded bag message) or mapping, and write ``(sec, nanosec)`` pairs that the ROS layer and the bag
writers turn into their own types.

Example: ``to_ns(Time(sec=1, nanosec=5))`` is ``1_000_000_005``; ``split_ns(1_000_000_005)`` is
``(1, 5)``; ``split_ns(-1)`` is ``(-1, 999_999_999)`` (a negative Duration).
"""

from __future__ import annotations

from typing import Any, Tuple

__all__ = ['NS_PER_S', 'STAMP_LIMIT_NS', 'to_ns', 'split_ns', 'representable', 'format_ns']

#: Nanoseconds per second.
NS_PER_S = 1_000_000_000
#: builtin_interfaces/Time holds ``int32 sec``: stamps [ns] at or beyond this cannot be published.
STAMP_LIMIT_NS = 2**31 * NS_PER_S


def to_ns(stamp: Any) -> int:
    """
    Return ``sec * 10**9 + nanosec`` [ns] of a Time or Duration (attributes or mapping keys).

    Works on rclpy messages, on decoded bag messages and on ``{'sec': s, 'nanosec': n}`` dicts.
    """
    if isinstance(stamp, dict):
        return int(stamp['sec']) * NS_PER_S + int(stamp['nanosec'])
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def split_ns(stamp_ns: int) -> Tuple[int, int]:
    """
    Return ``(sec, nanosec)`` of ``stamp_ns`` [ns], with ``nanosec`` in [0, 1e9).

    The inverse of :func:`to_ns`. A negative value (a Duration) gives a negative ``sec``.
    """
    return divmod(int(stamp_ns), NS_PER_S)


def representable(stamp_ns: int) -> bool:
    """Tell whether ``stamp_ns`` [ns] fits a builtin_interfaces/Time (0 <= sec < 2**31)."""
    return 0 <= stamp_ns < STAMP_LIMIT_NS


def format_ns(stamp_ns: int) -> str:
    """Format ``stamp_ns`` [ns] for messages, e.g. ``'1700000000.001000000 s'``."""
    sec, nanosec = split_ns(stamp_ns)
    return f'{sec}.{nanosec:09d} s'

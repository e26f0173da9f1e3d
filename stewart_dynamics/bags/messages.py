"""
What a bag writer takes besides the payloads: the topics of a table and a stamp as a dict.

Pure Python (no ROS import). Topics are the absolute names of the topic table
(:mod:`stewart_dynamics.feedforward.topics`) in a namespace (``''``: the root namespace,
``/platform/pose_setpoint``); stamps go through the one stamp codec
(:mod:`stewart_dynamics.feedforward.stamps`).
"""

from __future__ import annotations

from typing import Dict, Sequence

from stewart_dynamics.feedforward import stamps, topics

__all__ = ['topic_map', 'time_dict']


def topic_map(table: Sequence[topics.Topic], ns: str = '') -> Dict[str, str]:
    """Return ``{absolute name: ROS 2 type}`` of ``table`` (e.g. ``topics.OUTPUTS``) in ``ns``."""
    return {topics.absolute(t, ns): t.type for t in table}


def time_dict(stamp_ns: int) -> Dict[str, int]:
    """Return a ``builtin_interfaces/Time`` (or Duration) dict of ``stamp_ns`` [ns]."""
    sec, nanosec = stamps.split_ns(stamp_ns)
    return {'sec': sec, 'nanosec': nanosec}

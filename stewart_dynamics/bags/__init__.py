"""
rosbag2 bags without rclpy (``rosbags``, ``mcap``, ``mcap-ros2-support``), by the topic table.

Modules, lowest first: :mod:`.base` (:class:`BagError`, :class:`BagMessage`), :mod:`.schemas`
(the embedded ros2msg definitions and type hashes), :mod:`.records` and :mod:`.storage` (raw
records in chunks, one reader per container shape), :mod:`.source` (:class:`BagSource`,
:func:`bag_topics`, :func:`read_messages`), :mod:`.cdr` (the vectorised codec), :mod:`.writer`
(the atomic :class:`BagWriter`), :mod:`.messages` (topic maps, stamps as dicts), :mod:`.setpoints`
(setpoint bags written and read, streamed) and :mod:`.outputs` (the output topics of a bag, its leg
outputs as arrays). The names below are re-exported for callers; ``mcap``, ``mcap_ros2`` and
``rosbags`` are imported only when a bag is opened or written.

Stamps are integer nanoseconds everywhere (:mod:`stewart_dynamics.feedforward.stamps`); topic names
come from :mod:`stewart_dynamics.feedforward.topics` (absolute in a namespace, root by default).
"""

from stewart_dynamics.bags.base import BagError, BagMessage, Unsorted
from stewart_dynamics.bags.messages import time_dict, topic_map
from stewart_dynamics.bags.outputs import (
    FeedforwardSeries,
    output_topics,
    OutputStream,
    read_feedforward,
)
from stewart_dynamics.bags.records import RecordChunk, SourceWarning
from stewart_dynamics.bags.schemas import MSGDEFS, TYPE_HASHES
from stewart_dynamics.bags.setpoints import (
    input_topics,
    read_setpoints,
    select_inputs,
    setpoint_chunks,
)
from stewart_dynamics.bags.source import bag_topics, BagSource, message_counts, read_messages
from stewart_dynamics.bags.writer import BagWriter

__all__ = [
    'BagError',
    'BagMessage',
    'BagSource',
    'BagWriter',
    'FeedforwardSeries',
    'MSGDEFS',
    'TYPE_HASHES',
    'bag_topics',
    'input_topics',
    'message_counts',
    'output_topics',
    'OutputStream',
    'read_feedforward',
    'read_messages',
    'read_setpoints',
    'RecordChunk',
    'select_inputs',
    'setpoint_chunks',
    'SourceWarning',
    'time_dict',
    'topic_map',
    'Unsorted',
]

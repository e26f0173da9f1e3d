"""
rosbag2 MCAP bags without rclpy (``mcap`` + ``mcap-ros2-support``), by the node's topic table.

Modules: :mod:`.container` (opening a bag: :class:`BagError`, :func:`resolve_mcap`,
:func:`bag_topics`, :func:`read_messages`), :mod:`.writer` (atomic :class:`BagWriter`,
:func:`write_bag`), :mod:`.schemas` (the embedded ros2msg definitions and type hashes),
:mod:`.messages` (message dicts from setpoint batches and model results), :mod:`.setpoints`
(setpoint bags written and read, streamed) and :mod:`.outputs` (the output topics of a bag, its leg
outputs as arrays). The names below are re-exported for callers; ``mcap`` and
``mcap_ros2`` are imported only when a bag is opened or written.

Stamps are integer nanoseconds everywhere (:mod:`stewart_dynamics.feedforward.stamps`); topic names
come from :mod:`stewart_dynamics.feedforward.topics` (absolute in a namespace, root by default).
"""

from stewart_dynamics.bags.container import BagError, BagMessage, resolve_mcap
from stewart_dynamics.bags.messages import (
    feedforward_messages,
    multidof_messages,
    setpoint_messages,
    time_dict,
    topic_map,
)
from stewart_dynamics.bags.outputs import FeedforwardSeries, output_topics, read_feedforward
from stewart_dynamics.bags.records import RecordChunk, SourceWarning
from stewart_dynamics.bags.schemas import MSGDEFS, TYPE_HASHES
from stewart_dynamics.bags.setpoints import (
    input_topics,
    read_setpoints,
    select_inputs,
    setpoint_chunks,
    Unsorted,
)
from stewart_dynamics.bags.source import bag_topics, BagSource, message_counts, read_messages
from stewart_dynamics.bags.writer import BagWriter, write_bag

__all__ = [
    'BagError',
    'BagMessage',
    'BagSource',
    'BagWriter',
    'FeedforwardSeries',
    'MSGDEFS',
    'TYPE_HASHES',
    'bag_topics',
    'feedforward_messages',
    'input_topics',
    'message_counts',
    'multidof_messages',
    'output_topics',
    'read_feedforward',
    'read_messages',
    'read_setpoints',
    'RecordChunk',
    'select_inputs',
    'resolve_mcap',
    'setpoint_chunks',
    'setpoint_messages',
    'SourceWarning',
    'time_dict',
    'topic_map',
    'Unsorted',
    'write_bag',
]

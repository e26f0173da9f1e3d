"""
Offline replay: a bag's input messages through the one pipeline the node runs (no DDS, no ROS).

The input messages (the three setpoint topics and the trajectory topic) are fed in log-time order
to a :class:`~stewart_dynamics.feedforward.pipeline.FeedforwardPipeline` built from the node's
parameter file, exactly as the node feeds what it receives, with the bag's log time as the receive
time:

* a PoseStamped / TwistStamped / AccelStamped is ``add_part(part, header stamp, frame_id,
  part_values(part, msg), log time)``;
* a MultiDOFJointTrajectory is ``add_trajectory(msg, start, log time)``, ``start`` = its header
  stamp, or its log time for a zero stamp (the node's "now");
* the log time is the clock trajectory points are due on (the node's ROS time): before every
  message the held points due at its log time are released (``release(log time)``), as the node's
  playout timer releases them between messages (the batched feed ends a block of parts there);
* ``compute()`` runs every :data:`CHUNK_MESSAGES` messages, or once per chunk of a bag (results do
  not depend on the chunking: stamp order and synchronisation are decided as messages arrive, the
  model is row by row);
* at the end of the bag time passes, as it does for a live node after the last message: every
  partial setpoint still pending is dropped as ``timeout`` (``expire`` at the last log time plus
  ``sync.timeout``), which is what the node does ``sync.timeout`` after the partial's arrival, and
  every trajectory point still held is released (``release_all``), as the node does when its time
  comes.

So a bag with bad setpoints mixed in (non-finite numbers, bad quaternions, a wrong frame, a
never-completed setpoint, a duplicate, a backward stamp, a pose outside the workspace, a malformed
trajectory point) is answered, refused and dropped as the live node does, and the counts by reason
are the node's /diagnostics keys (``rejected.<reason>``, ``dropped.<reason>``).

Reading a bag (:func:`replay_bag`) goes chunk by chunk (:meth:`StreamReplay.feed_chunk`): the
records of the three setpoint topics are decoded with the vectorised codec
(:mod:`stewart_dynamics.bags.cdr`) and fed with the pipeline's batched feed
(:meth:`~stewart_dynamics.feedforward.pipeline.FeedforwardPipeline.add_parts`: the same decisions
as one ``add_part`` per message), trajectory messages one by one (decoded by ``rosbags``), always
in log-time order; ``compute()`` runs once per chunk and its outputs are encoded and written as
they come (:mod:`stewart_dynamics.offline.output`). Memory does not grow with the bag: the
summary accumulates counts and sizing (:mod:`stewart_dynamics.offline.summary`).

:func:`replay_messages` is the pure part (messages in, :class:`ReplaySummary` out);
:func:`replay_bag` reads a bag of any shape and writes what the node would publish.
"""

from __future__ import annotations

import time
from typing import Any, Callable, Dict, Iterable, List, Optional, TextIO, Tuple

import numpy as np

from stewart_dynamics import bags
from stewart_dynamics.bags.base import PathLike
from stewart_dynamics.bags.records import pick
from stewart_dynamics.feedforward import stamps, topics
from stewart_dynamics.feedforward.config import FeedforwardConfig
from stewart_dynamics.feedforward.param_file import load_config
from stewart_dynamics.feedforward.pipeline import FeedforwardPipeline, Outputs, TrajectoryAnswer
from stewart_dynamics.feedforward.setpoints import part_values, PARTS
from stewart_dynamics.model.model import OUTPUT_FIELDS
from stewart_dynamics.offline.output import OutputWriter
from stewart_dynamics.offline.summary import DistinctStamps, OutputCollector, ReplaySummary
from stewart_dynamics.paths import check_output_path
from stewart_dynamics.progress import Progress

__all__ = [
    'CHUNK_MESSAGES',
    'ReplaySummary',
    'StreamReplay',
    'replay_messages',
    'replay_bag',
]

#: Input messages between two ``compute()`` calls of :func:`replay_messages`.
CHUNK_MESSAGES = 4096

#: A callback that takes the outputs of one ``compute()`` (stamps and model rows).
OutputSink = Callable[[Outputs], None]

_TRAJECTORY = len(PARTS)  # code of the trajectory topic in a chunk (0..2: the parts)


def _trajectory_start(msg: Any, log_time: int) -> int:
    """Return the start of a trajectory: its header stamp, or the log time for a zero stamp."""
    start = stamps.to_ns(msg.header.stamp)
    return start if start != 0 else int(log_time)


def _points(msg: Any, start_ns: int) -> List[int]:
    return [start_ns + stamps.to_ns(p.time_from_start) for p in msg.points]


class StreamReplay:
    """
    Feed input messages, in log-time order, to the pipeline as the node receives them.

    ``config``: the node's configuration; ``namespace``: the namespace of the input topic names
    (``''``: ``/platform/...``). Messages of other topics are ignored. Counts fed messages,
    distinct setpoint stamps and payload bytes, and keeps the first refusal detail per
    /diagnostics key.
    Feed decoded messages one by one (:meth:`feed`) or raw record chunks (:meth:`feed_chunk`).
    """

    def __init__(self, config: FeedforwardConfig, namespace: str = '', timed: bool = True):
        self.config = config
        #: Feed trajectories to the timed playout (the node skips it when no timed output is on).
        self.timed = timed
        # every output: the summary's motor sizing reads the drive and the joint angles
        self.pipeline = FeedforwardPipeline(config, outputs=OUTPUT_FIELDS)
        self._parts = {topics.absolute(t, namespace): t.part for t in topics.SETPOINT_PARTS}
        self._trajectory = topics.absolute(topics.TRAJECTORY, namespace)
        self._codes = {name: PARTS.index(part) for name, part in self._parts.items()}
        self._codes[self._trajectory] = _TRAJECTORY
        self.messages = 0
        self.input_bytes = 0
        self.distinct = DistinctStamps()
        self._new_stamps: List[np.ndarray] = []
        self.last_log_time: Optional[int] = None
        self.examples: Dict[str, str] = {}
        #: Called with ``(log_time, TrajectoryAnswer)`` for each answered trajectory when a
        #: trajectory output is switched on (the node publishes those on receipt).
        self.on_trajectory: Optional[Callable[[int, TrajectoryAnswer], None]] = None

    @property
    def topic_names(self) -> Tuple[str, ...]:
        """Return the absolute names of the four inputs this replay reads."""
        return tuple(self._parts) + (self._trajectory,)

    @property
    def setpoints(self) -> int:
        """Return the distinct setpoint stamps the fed messages carry."""
        self._flush_stamps()
        return self.distinct.count

    def feed(self, topic: str, log_time: int, msg: Any) -> None:
        """Add one message received at ``log_time`` [ns] (a decoded bag or rclpy message)."""
        part = self._parts.get(topic)
        if part is None and topic != self._trajectory:
            return
        log_time = int(log_time)
        self.messages += 1
        self.last_log_time = log_time
        self.pipeline.release(log_time)  # the node's playout timer runs between messages
        if part is not None:
            stamp_ns = stamps.to_ns(msg.header.stamp)
            self._new_stamps.append(np.array([stamp_ns], dtype=np.int64))
            self.pipeline.add_part(
                part, stamp_ns, msg.header.frame_id, part_values(part, msg), log_time
            )
        else:
            self._feed_trajectory(log_time, msg)

    def _feed_trajectory(self, log_time: int, msg: Any) -> None:
        start = _trajectory_start(msg, log_time)
        self._new_stamps.append(np.asarray(_points(msg, start), dtype=np.int64))
        self.pipeline.release(log_time)  # the node's playout timer runs between messages
        self.pipeline.expire(log_time)  # the node's timer runs between messages too
        cfg = self.config
        if self.timed:
            self.pipeline.add_trajectory(msg, start, log_time)
        if cfg.publish_leg_trajectory or cfg.publish_motor_trajectory:
            answer = self.pipeline.compute_trajectory(msg, log_time)
            if answer is not None and self.on_trajectory is not None:
                self.on_trajectory(log_time, answer)

    def feed_chunk(self, chunk: bags.RecordChunk) -> None:
        """
        Add the records of a chunk (raw CDR, log-time order), decoded in batches.

        Part records of a topic are decoded together with the vectorised codec and go to the
        pipeline's batched feed; a trajectory record is decoded by ``rosbags`` and added where it
        lies in the stream. Records of other topics are ignored.
        """
        from stewart_dynamics.bags import cdr

        lut = np.array([self._codes.get(t, -1) for t in chunk.topics] + [-1], dtype=np.int64)
        codes = lut[chunk.topic]
        fed = np.flatnonzero(codes >= 0)
        if fed.size == 0:
            return
        n = len(chunk)
        st = np.zeros(n, dtype=np.int64)
        frames = np.empty(n, dtype=object)
        values = np.zeros((n, 7))
        for j, name in enumerate(chunk.topics):
            code = int(lut[j])
            if not 0 <= code < _TRAJECTORY:
                continue
            idx = np.flatnonzero(chunk.topic == j)
            if idx.size == 0:
                continue
            b = cdr.decode(chunk.msgtypes[j], pick(chunk.data, idx))
            st[idx] = b.stamp
            frames[idx] = b.frame_id
            if code == 0:
                values[idx, 0:3] = b.position
                values[idx, 3:7] = b.orientation
            else:
                values[idx, 0:3] = b.linear
                values[idx, 3:6] = b.angular
        self._new_stamps.append(st[fed[codes[fed] < _TRAJECTORY]])
        log_time = chunk.log_time
        cuts = [int(i) for i in fed if codes[i] == _TRAJECTORY]
        start = 0
        for stop in cuts + [n]:
            seg = fed[(fed >= start) & (fed < stop)]
            if seg.size:
                self.pipeline.add_parts(
                    codes[seg], st[seg], frames[seg], values[seg], log_time[seg]
                )
            if stop < n:
                raw = bytes(chunk.data[stop])
                msg = cdr.typestore().deserialize_cdr(raw, topics.TRAJECTORY.type)
                self._feed_trajectory(int(log_time[stop]), msg)
            start = stop + 1
        self.messages += int(fed.size)
        self.input_bytes += sum(map(len, chunk.data if fed.size == n else pick(chunk.data, fed)))
        self.last_log_time = int(log_time[fed[-1]])

    def _flush_stamps(self) -> None:
        if self._new_stamps:
            self.distinct.add(np.concatenate(self._new_stamps))
            self._new_stamps = []

    def compute(self) -> Outputs:
        """Run the pipeline on what is queued; note the first refusal detail per key."""
        self._flush_stamps()
        outputs = self.pipeline.compute()
        for refusal in self.pipeline.take_refusals():
            key = f'{"dropped" if refusal.dropped else "rejected"}.{refusal.reason}'
            if key not in self.examples:
                where = (
                    f' (stamp {stamps.format_ns(refusal.stamp_ns)})'
                    if refusal.stamp_ns is not None and not refusal.dropped  # drops name it
                    else ''
                )
                self.examples[key] = refusal.detail + where
        return outputs

    def finish(self) -> Outputs:
        """End the stream: drop what is still partial (``timeout``, as live), compute the rest."""
        if self.last_log_time is not None:
            self.pipeline.expire(self.last_log_time + self.config.sync_timeout_ns + 1)
        self.pipeline.release_all()
        return self.compute()

    def counts(self) -> Dict[str, int]:
        """Return the counts by /diagnostics key (``rejected.<reason>``, ``dropped.<reason>``)."""
        return self.pipeline.statistics.counts()

    def summary(self, collect: OutputCollector) -> ReplaySummary:
        """Return the :class:`ReplaySummary` of what was fed and what ``collect`` took."""
        out = collect.summary(self.messages, self.setpoints, self.counts(), self.examples)
        out.input_bytes = self.input_bytes
        out.events = dict(self.pipeline.statistics.events)
        return out


def replay_messages(
    messages: Iterable[Any],
    config: FeedforwardConfig,
    namespace: str = '',
    on_outputs: Optional[OutputSink] = None,
    chunk: int = CHUNK_MESSAGES,
    on_message: Optional[Callable[[int], None]] = None,
    keep_outputs: bool = True,
) -> ReplaySummary:
    """
    Replay input messages (objects with ``topic``, ``log_time`` [ns], ``msg``, in log-time order).

    ``on_outputs`` receives the outputs of every ``compute()`` as they come (e.g. a bag writer);
    ``on_message`` the running message count (progress); ``keep_outputs``: keep the published rows
    in the summary. Returns the :class:`ReplaySummary`.
    """
    replay = StreamReplay(config, namespace)
    collect = OutputCollector(on_outputs, keep_outputs)
    for k, m in enumerate(messages, 1):
        replay.feed(m.topic, m.log_time, m.msg)
        if k % chunk == 0:
            collect(replay.compute())
            if on_message is not None:
                on_message(k)
    collect(replay.finish())
    return replay.summary(collect)


def replay_bag(
    input_path: PathLike,
    params: Any,
    output: Optional[PathLike] = None,
    *,
    namespace: str = '',
    stream: Optional[TextIO] = None,
    motor_feedforward: bool = False,
    robot_state: bool = False,
    keep_outputs: bool = True,
    chunk_records: int = 10_000,
) -> ReplaySummary:
    """
    Replay the bag ``input_path`` and write what the node would publish to ``output`` (atomic).

    ``input_path``: a bag of any shape :class:`~stewart_dynamics.bags.BagSource` reads (an
    unfinished MCAP file gives what it holds, with a warning in ``summary.warnings``).
    ``params``: a parameter file path or a :class:`FeedforwardConfig`. The inputs are read under
    ``namespace`` (``NS/platform/...``; other topics are ignored) and the outputs written under it
    (``NS/legs/feedforward``: JointState, header.stamp = setpoint stamp, frame_id =
    ``base_frame``, names = ``joint_names``; ``NS/legs/effort_command``: the six forces), log time
    = setpoint stamp, every output the node's ``outputs.*`` switches select (motors, the robot
    state, the JointTrajectory outputs at the input's log time); ``motor_feedforward=True`` adds
    ``NS/motors/feedforward`` and ``robot_state=True`` the robot state
    (``NS/setpoint/joint_states``, ``NS/legs/markers``, ``NS/robot_description``) to the file's
    switches (:class:`~stewart_dynamics.offline.output.OutputWriter`).
    ``output=None`` writes nothing; an output that is the input, inside it or containing it is
    refused before anything is read
    (:class:`~stewart_dynamics.paths.OutputPathError`). ``keep_outputs``: keep the
    published rows in the summary (memory grows with the bag; the command passes False). A
    progress line goes to ``stream`` (stderr) when it is a terminal. Raises
    :class:`~stewart_dynamics.bags.BagError` for a missing, damaged or wrong bag (no input
    topic, wrong types, no message) and
    :class:`~stewart_dynamics.feedforward.param_file.ParameterFileError` for a bad parameter file;
    bad setpoints inside are counted, not raised.
    """
    t0 = time.perf_counter()
    ns = topics.normalize_namespace(namespace)
    if output is not None:
        check_output_path(output, [input_path])
    config = params if isinstance(params, FeedforwardConfig) else load_config(params)
    replay = StreamReplay(config, ns, timed=config.timed_outputs or motor_feedforward)
    with bags.BagSource(input_path, replay.topic_names, chunk_records=chunk_records) as src:
        wanted = bags.select_inputs(src.topics, ns, input_path)
        src.wanted = set(wanted)
        counts = src.message_counts or {}
        total = sum(n for t, n in counts.items() if t in wanted)
        progress = Progress(f'replay: {input_path}', total, stream)
        writer = sink = None
        if output is not None:
            names = bags.topic_map(topics.OUTPUTS, ns)
            sink = OutputWriter(None, config, ns, motor_feedforward, robot_state)
            names.update({name: t.type for name, t in sink.topics})
            writer = sink.writer = bags.BagWriter(output, names)
            replay.on_trajectory = sink.trajectory
        collect = OutputCollector(sink, keep_outputs)
        try:
            for chunk in src.chunks():
                replay.feed_chunk(chunk)
                collect(replay.compute())
                progress.update(replay.messages, replay.input_bytes)
            collect(replay.finish())
            if replay.messages == 0:
                raise bags.BagError(f'{input_path}: the setpoint topics hold no messages')
            summary = replay.summary(collect)
            summary.warnings = [str(w) for w in src.warnings]
            if writer is not None:
                summary.output = writer.close()
        except BaseException:
            if writer is not None:
                writer.abort()
            raise
        finally:
            progress.done()
    summary.seconds = time.perf_counter() - t0
    return summary

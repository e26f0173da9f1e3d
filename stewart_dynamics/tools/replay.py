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
  playout timer releases them between messages;
* ``compute()`` runs every :data:`CHUNK_MESSAGES` messages (results do not depend on the chunking:
  stamp order and synchronisation are decided as messages arrive, the model is row by row);
* at the end of the bag time passes, as it does for a live node after the last message: every
  partial setpoint still pending is dropped as ``timeout`` (``expire`` at the last log time plus
  ``sync.timeout``), which is what the node does ``sync.timeout`` after the partial's arrival, and
  every trajectory point still held is released (``release_all``), as the node does when its time
  comes.

So a bag with bad setpoints mixed in (non-finite numbers, bad quaternions, a wrong frame, a
never-completed setpoint, a duplicate, a backward stamp, a pose outside the workspace, a malformed
trajectory point) is answered, refused and dropped as the live node does, and the counts by reason
are the node's /diagnostics keys (``rejected.<reason>``, ``dropped.<reason>``).

:func:`replay_messages` is the pure part (messages in, :class:`ReplaySummary` out);
:func:`replay_bag` reads a bag and writes what the node would publish.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, Iterable, List, Optional, Set, TextIO, Tuple

import numpy as np

from stewart_dynamics.feedforward import stamps, topics
from stewart_dynamics.feedforward.config import FeedforwardConfig
from stewart_dynamics.feedforward.pipeline import FeedforwardPipeline, Outputs
from stewart_dynamics.feedforward.setpoints import part_values
from stewart_dynamics.tools import bags
from stewart_dynamics.tools.bags.container import PathLike
from stewart_dynamics.tools.params import load_config
from stewart_dynamics.tools.progress import Progress
from stewart_dynamics.tools.sizing import LegSizing, sizing_report, sizing_table

__all__ = [
    'CHUNK_MESSAGES',
    'ReplaySummary',
    'StreamReplay',
    'replay_messages',
    'replay_bag',
]

#: Input messages between two ``compute()`` calls.
CHUNK_MESSAGES = 4096

#: A callback that takes the outputs of one ``compute()`` (stamps and model rows).
OutputSink = Callable[[Outputs], None]


def _trajectory_start(msg: Any, log_time: int) -> int:
    """Return the start of a trajectory: its header stamp, or the log time for a zero stamp."""
    start = stamps.to_ns(msg.header.stamp)
    return start if start != 0 else int(log_time)


def _points(msg: Any, start_ns: int) -> Iterable[int]:
    return (start_ns + stamps.to_ns(p.time_from_start) for p in msg.points)


class StreamReplay:
    """
    Feed input messages, in log-time order, to the pipeline as the node receives them.

    ``config``: the node's configuration; ``namespace``: the namespace of the input topic names
    (``''``: ``/platform/...``). Messages of other topics are ignored. Counts seen messages and
    setpoint stamps, and keeps the first refusal detail per /diagnostics key.
    """

    def __init__(self, config: FeedforwardConfig, namespace: str = ''):
        self.config = config
        self.pipeline = FeedforwardPipeline(config)
        self._parts = {topics.absolute(t, namespace): t.part for t in topics.SETPOINT_PARTS}
        self._trajectory = topics.absolute(topics.TRAJECTORY, namespace)
        self.messages = 0
        self.stamps: Set[int] = set()
        self.last_log_time: Optional[int] = None
        self.examples: Dict[str, str] = {}

    @property
    def topic_names(self) -> Tuple[str, ...]:
        """Return the absolute names of the four inputs this replay reads."""
        return tuple(self._parts) + (self._trajectory,)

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
            self.stamps.add(stamp_ns)
            self.pipeline.add_part(
                part, stamp_ns, msg.header.frame_id, part_values(part, msg), log_time
            )
        else:
            start = _trajectory_start(msg, log_time)
            self.stamps.update(_points(msg, start))
            self.pipeline.expire(log_time)  # the node's timer runs between messages too
            self.pipeline.add_trajectory(msg, start, log_time)

    def compute(self) -> Outputs:
        """Run the pipeline on what is queued; note the first refusal detail per key."""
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


@dataclass
class ReplaySummary:
    """
    The outcome of a replay: what was published, what was refused or dropped, and why.

    ``messages``: input messages fed; ``setpoints``: distinct setpoint stamps they carry;
    ``stamps`` (M,) int64 [ns] of the published setpoints, in publishing order (strictly
    increasing), with the model's ``lengths``, ``rates``, ``accelerations``, ``forces`` (M, 6) [m,
    m/s, m/s^2, N] and ``condition`` (M,); ``counts``: every /diagnostics key -> count;
    ``examples``: key -> the first refusal's detail; ``output``: the bag written, if any.
    """

    messages: int
    setpoints: int
    stamps: np.ndarray
    lengths: np.ndarray
    rates: np.ndarray
    accelerations: np.ndarray
    forces: np.ndarray
    condition: np.ndarray
    counts: Dict[str, int]
    examples: Dict[str, str] = field(default_factory=dict)
    output: Optional[Path] = None

    @property
    def published(self) -> int:
        """Return the number of setpoints published."""
        return int(self.stamps.shape[0])

    @property
    def rejected(self) -> int:
        """Return the number of refusals (``rejected.*``)."""
        return sum(n for k, n in self.counts.items() if k.startswith('rejected.'))

    @property
    def dropped(self) -> int:
        """Return the number of dropped partial setpoints (``dropped.*``)."""
        return sum(n for k, n in self.counts.items() if k.startswith('dropped.'))

    def reasons(self) -> Dict[str, int]:
        """Return the non-zero counts by /diagnostics key, in the diagnostics' order."""
        return {k: n for k, n in self.counts.items() if n}

    def sizing(self) -> List[LegSizing]:
        """Return the actuator sizing report of the published setpoints."""
        return sizing_report(self.lengths, self.rates, self.forces)

    def text(self, title: str = 'replay') -> str:
        """Return the summary: counts, the non-zero counts by reason, the sizing table."""
        lines = [
            f'{title}: {self.setpoints} setpoints ({self.messages} messages), '
            f'{self.published} published, {self.rejected} rejected, {self.dropped} dropped'
        ]
        for key, n in self.reasons().items():
            lines.append(f'  {key}: {n} (first: {self.examples.get(key, "")})')
        return '\n'.join(lines + sizing_table(self.sizing()))


class _Collector:
    """Keep the published rows of every ``compute()`` and pass them on to a sink."""

    def __init__(self, sink: Optional[OutputSink]):
        self.sink = sink
        self.chunks: List[Outputs] = []

    def __call__(self, outputs: Outputs) -> None:
        if not len(outputs):
            return
        self.chunks.append(outputs)
        if self.sink is not None:
            self.sink(outputs)

    def summary(self, replay: StreamReplay, output: Optional[Path]) -> ReplaySummary:
        def cat(name: str, width: int) -> np.ndarray:
            if not self.chunks:
                return np.zeros((0, width)) if width else np.zeros(0)
            return np.concatenate([getattr(c.result, name) for c in self.chunks])

        return ReplaySummary(
            messages=replay.messages,
            setpoints=len(replay.stamps),
            stamps=(
                np.concatenate([c.stamps for c in self.chunks])
                if self.chunks
                else np.zeros(0, dtype=np.int64)
            ),
            lengths=cat('lengths', 6),
            rates=cat('rates', 6),
            accelerations=cat('accelerations', 6),
            forces=cat('forces', 6),
            condition=cat('condition', 0),
            counts=replay.counts(),
            examples=dict(replay.examples),
            output=output,
        )


def replay_messages(
    messages: Iterable[Any],
    config: FeedforwardConfig,
    namespace: str = '',
    on_outputs: Optional[OutputSink] = None,
    chunk: int = CHUNK_MESSAGES,
    on_message: Optional[Callable[[int], None]] = None,
) -> ReplaySummary:
    """
    Replay input messages (objects with ``topic``, ``log_time`` [ns], ``msg``, in log-time order).

    ``on_outputs`` receives the outputs of every ``compute()`` as they come (e.g. a bag writer);
    ``on_message`` the running message count (progress). Returns the :class:`ReplaySummary`.
    """
    replay = StreamReplay(config, namespace)
    collect = _Collector(on_outputs)
    for k, m in enumerate(messages, 1):
        replay.feed(m.topic, m.log_time, m.msg)
        if k % chunk == 0:
            collect(replay.compute())
            if on_message is not None:
                on_message(k)
    collect(replay.finish())
    return collect.summary(replay, None)


def replay_bag(
    input_path: PathLike,
    params: Any,
    output: Optional[PathLike] = None,
    *,
    namespace: str = '',
    stream: Optional[TextIO] = None,
) -> ReplaySummary:
    """
    Replay the bag ``input_path`` and write what the node would publish to ``output`` (atomic).

    ``params``: a parameter file path or a :class:`FeedforwardConfig`. The inputs are read under
    ``namespace``; the outputs are written under the root names (``/legs/feedforward``: JointState,
    header.stamp = setpoint stamp, frame_id = ``base_frame``, names = ``joint_names``;
    ``/legs/effort_command``: the six forces), log time = setpoint stamp, as the node's
    ``outputs.*`` switches select. ``output=None`` writes nothing. A progress line goes to
    ``stream`` (stderr) when it is a terminal. Raises
    :class:`~stewart_dynamics.tools.bags.BagError` for a missing, damaged or wrong bag (no input
    topic, wrong types, no message) and :class:`~stewart_dynamics.tools.params.ParameterFileError`
    for a bad parameter file; bad setpoints inside are counted, not raised.
    """
    config = params if isinstance(params, FeedforwardConfig) else load_config(params)
    wanted = bags.input_topics(input_path, namespace)
    total = sum(n for t, n in bags.message_counts(input_path).items() if t in wanted)
    progress = Progress(f'replay: {input_path}', total, stream)
    writer = None
    if output is not None:
        writer = bags.BagWriter(output, bags.topic_map(topics.OUTPUTS))

    def write(outputs: Outputs) -> None:
        r = outputs.result
        for topic, log_time, msg in bags.feedforward_messages(
            outputs.stamps,
            r.lengths,
            r.rates,
            r.forces,
            config.params.joint_names,
            config.params.base_frame,
            joint_state=config.publish_joint_state,
            effort_command=config.publish_effort_command,
        ):
            writer.write(topic, log_time, msg)

    try:
        summary = replay_messages(
            bags.read_messages(input_path, wanted),
            config,
            namespace,
            on_outputs=write if writer is not None else None,
            on_message=progress.update,
        )
        if summary.messages == 0:
            raise bags.BagError(f'{input_path}: the setpoint topics hold no messages')
        if writer is not None:
            summary.output = writer.close()
    except BaseException:
        if writer is not None:
            writer.abort()
        raise
    finally:
        progress.done()
    return summary

"""
The live player: publish a bag's setpoint messages to a running node and record what it answers.

ROS layer (imports rclpy and the message packages): imported by the ``play``, ``demo`` and
``golden`` commands when they run, never by the package or the offline tools.

:func:`play` publishes every input message of the bag as recorded (its CDR bytes, on the absolute
input names of the topic table in the node's namespace) at the recorded log-time spacing divided by
``rate_factor``, records ``legs/feedforward`` and ``legs/effort_command`` (raw CDR, log time =
receive time) and reads the node's counts by reason from ``/diagnostics`` before and after, so that
a bag with bad setpoints mixed in is reported with the same keys as the offline replay prints.

After the last message the node is given time to settle: the player waits (at most ``grace``) for
two consecutive /diagnostics reports, both stamped after the last message, with the same totals
and no partial setpoint pending (a never-completed setpoint at the end of a bag is dropped as
``timeout`` ``sync.timeout`` after its arrival, at the node's next diagnostics tick), and for the
outputs of every setpoint the node published.
"""

from __future__ import annotations

from dataclasses import dataclass
import importlib
import itertools
import os
from pathlib import Path
import threading
import time
from typing import Any, Dict, Iterable, List, Optional, Tuple

import numpy as np

from stewart_dynamics import bags
from stewart_dynamics.bags.base import PathLike
from stewart_dynamics.errors import LiveError
from stewart_dynamics.feedforward import stamps, topics
from stewart_dynamics.feedforward.reasons import DROP_MIDDLEWARE_LOST
from stewart_dynamics.feedforward.statistics import events_line, report_totals, ReportTotals
from stewart_dynamics.live.play_input import PlayChunk, PlayInput, PlayTally
from stewart_dynamics.paths import check_output_path
from stewart_dynamics.progress import Progress

__all__ = ['PlayError', 'PlayReport', 'play', 'message_type']

#: Settle: consecutive /diagnostics reports with the same totals after the last message.
SETTLE_REPORTS = 2


def message_type(type_name: str) -> Any:
    """Return the rclpy message class of a ROS 2 type name (``geometry_msgs/msg/PoseStamped``)."""
    package, kind, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


#: Points per trajectory message the recording's queues are sized for (the node answers a
#: message's late points in one burst; the demo's chunks have 50).
POINTS_PER_TRAJECTORY = 100


class PlayError(LiveError):
    """The node cannot be played to (none answering, two answering, it exited): one line."""


@dataclass
class PlayReport:
    """
    The outcome of :func:`play`.

    ``messages``: input messages published; ``sent``: the setpoint stamps they carry [ns] (a
    sorted int64 array; trajectory points of a zero-stamp message are left out, the node stamps
    them with its "now");
    ``received`` / ``effort_commands``: outputs recorded; ``unanswered``: sent stamps without a
    JointState (refused, dropped or lost); ``unexpected``: JointState stamps not sent;
    ``duplicates``: stamps answered more than once; ``totals``: the node's published setpoints and
    counts by /diagnostics key during the play (``None`` if it sent no report); ``settled``:
    whether the node was seen idle with nothing pending before the grace ran out; ``lost``:
    setpoints the node published that were not recorded plus messages the middleware reported
    lost; ``latencies_ns``: receive time of a JointState minus publish time of the message that
    completed its setpoint; ``max_lateness_ns``: worst lateness of the publishing schedule.
    """

    messages: int
    sent: np.ndarray
    received: int
    effort_commands: int
    unanswered: List[int]
    unexpected: List[int]
    duplicates: List[int]
    totals: Optional[ReportTotals]
    settled: bool
    lost: int
    latencies_ns: np.ndarray
    max_lateness_ns: int
    output: Path
    wall_s: float

    @property
    def answered_none(self) -> bool:
        """
        Tell whether the bag carried setpoints and the node answered none of them.

        E.g. a node whose stamp order still holds a later stream (a bag played twice): the
        ``play`` command exits non-zero then.
        """
        return len(self.sent) > 0 and self.received == 0

    def reasons(self) -> Dict[str, int]:
        """Return the node's non-zero counts by /diagnostics key during the play."""
        return {k: n for k, n in self.totals.counts.items() if n} if self.totals else {}

    def text(self) -> str:
        """Return the report printed by ``stewart-dynamics play``."""
        lines = [
            f'play: {len(self.sent)} setpoints ({self.messages} messages) sent in '
            f'{self.wall_s:.2f} s, {self.received} feedforward and {self.effort_commands} '
            f'effort_command received -> {self.output}'
        ]
        if self.totals is None:
            lines.append('  node: no /diagnostics report received, counts unknown')
        else:
            t = self.totals
            rejected = sum(n for k, n in t.counts.items() if k.startswith('rejected.'))
            dropped = sum(n for k, n in t.counts.items() if k.startswith('dropped.'))
            lines.append(
                f'  node: {t.published} published, {rejected} rejected, {dropped} dropped'
                + ('' if self.settled else ' (did not settle within the grace: may be partial)')
            )
            lines += [f'  {k}: {n}' for k, n in self.reasons().items()]
            events = events_line(t.events)
            lines += [events] if events else []
        lines.append(
            f'  unanswered (refused, dropped or lost): {len(self.unanswered)}'
            + (f', first {stamps.format_ns(self.unanswered[0])}' if self.unanswered else '')
        )
        lines.append(f'  lost (published, not recorded; or lost by the middleware): {self.lost}')
        if self.unexpected:
            lines.append(f'  unexpected stamps (not in the bag): {len(self.unexpected)}')
        if self.duplicates:
            lines.append(f'  stamps answered more than once: {len(self.duplicates)}')
        lat = self.latencies_ns / 1e6
        if lat.size:
            lines.append(
                f'  latency [ms]: median {np.median(lat):.3f}, p95 {np.percentile(lat, 95):.3f}, '
                f'max {lat.max():.3f}'
            )
        lines.append(f'  publishing schedule: worst lateness {self.max_lateness_ns / 1e6:.3f} ms')
        if self.answered_none:
            lines.append('  FAILED: the node answered none of the setpoints')
        return '\n'.join(lines)


class _Recorder:
    """
    The callbacks' side: outputs as (receive time, CDR bytes) and the node's reports.

    The main thread takes the outputs received so far with :meth:`take` (to the recording) while
    the play goes on; ``n_joint_states`` / ``n_efforts`` count them all.
    """

    def __init__(self, node_name: str):
        self.lock = threading.Lock()
        self.joint_states: List[Tuple[int, bytes]] = []
        self.efforts: List[Tuple[int, bytes]] = []
        self.n_joint_states = 0
        self.n_efforts = 0
        self.reports: List[Tuple[int, ReportTotals]] = []  # (report stamp [ns], totals)
        self._name = node_name  # fully qualified; its status is named '<name>: ...'

    def on_joint_state(self, data: bytes) -> None:
        t = time.time_ns()  # decoding happens in the main thread: the callbacks stay minimal
        with self.lock:
            self.joint_states.append((t, data))
            self.n_joint_states += 1

    def on_effort(self, data: bytes) -> None:
        t = time.time_ns()
        with self.lock:
            self.efforts.append((t, data))
            self.n_efforts += 1

    def take(self) -> Tuple[List[Tuple[int, bytes]], List[Tuple[int, bytes]]]:
        """Return and forget the outputs received since the last call."""
        with self.lock:
            js, ef = self.joint_states, self.efforts
            self.joint_states, self.efforts = [], []
        return js, ef

    def on_diagnostics(self, msg: Any) -> None:
        stamp_ns = stamps.to_ns(msg.header.stamp)
        for status in msg.status:
            if status.name == self._name or status.name.startswith(self._name + ':'):
                totals = report_totals((kv.key, kv.value) for kv in status.values)
                if totals is not None:
                    with self.lock:
                        self.reports.append((stamp_ns, totals))

    def last_report(self) -> Optional[Tuple[int, ReportTotals]]:
        with self.lock:
            return self.reports[-1] if self.reports else None

    def settled(self, after_ns: int, baseline: ReportTotals) -> bool:
        """Tell whether the node is idle, nothing pending, every published output received."""
        with self.lock:
            late = [t for s, t in self.reports if s > after_ns]
            outputs = max(self.n_joint_states, self.n_efforts)
        if len(late) < SETTLE_REPORTS:
            return False
        last = late[-SETTLE_REPORTS:]
        same = all(
            (r.published, r.counts) == (last[0].published, last[0].counts) for r in last
        )
        published = last[-1].published - baseline.published
        return same and last[-1].pending == 0 and outputs >= published


def play(
    input_path: PathLike,
    output: PathLike,
    *,
    rate_factor: float = 1.0,
    discovery_timeout: float = 15.0,
    grace: float = 5.0,
    namespace: str = '',
    node_process: Any = None,
) -> PlayReport:
    """
    Play the input messages of ``input_path`` to the node in ``namespace``; record to ``output``.

    The bag is read and published chunk by chunk, and the outputs are written to the recording as
    they come (bounded memory: the tallies are arrays of 16 bytes per setpoint). The bag's inputs
    are read under ``<namespace>/platform/...`` when it has them, else under the root names (a bag
    recorded without a namespace), and published under the node's
    (``<namespace>/platform/...``); the recording uses the names the inputs were read under.

    Waits at most ``discovery_timeout`` s for the node (its subscriptions, its output publishers
    and a first /diagnostics report), and at most ``grace`` s after the last message for the node
    to settle (module docstring). ``node_process`` (a Popen), when given, is watched: if it exits,
    :class:`PlayError`. Every wait is bounded. Stamps are the recorded ones (the node echoes them),
    so the recording compares stamp by stamp with an offline replay or the golden bag; it is
    written atomically (``legs/feedforward``, ``legs/effort_command``). Raises
    :class:`~stewart_dynamics.bags.BagError` for a bad bag, :class:`PlayError` when no node
    (or more than one) answers,
    :class:`~stewart_dynamics.paths.OutputPathError` for an output that is the
    input, inside it or containing it.
    """
    ns = topics.normalize_namespace(namespace)
    check_output_path(output, [input_path])
    with PlayInput(input_path, ns) as source:
        chunks = source.chunks()
        first = next(chunks, None)  # a bag without input messages: refused before DDS starts
        if first is None:
            raise bags.BagError(f'{input_path}: the setpoint topics hold no messages')
        recorder = _Recorder(f'{ns}/{topics.FEEDFORWARD_NODE}')
        writer = bags.BagWriter(output, bags.topic_map(topics.OUTPUTS, source.namespace))
        rec = _Recording(recorder, writer, source.namespace)
        try:
            # queue depth for the outputs: one per setpoint, counting a trajectory message as up
            # to POINTS_PER_TRAJECTORY (a chunked bag answers in bursts of its points)
            expected = source.total + (POINTS_PER_TRAJECTORY - 1) * source.trajectories
            run = _Session(recorder, source.wanted, ns, max(expected, 1), node_process)
            try:
                run.wait_for_node(discovery_timeout)
                baseline = recorder.last_report()[1]
                max_late, wall, t_end = run.publish(
                    itertools.chain([first], chunks), rec, rate_factor, input_path, source.total
                )
                settled = run.wait_settled(t_end, baseline, grace, rec.drain)
            finally:
                run.close()
            rec.drain()
            writer.close()
        except BaseException:
            writer.abort()
            raise
    return _report(recorder, rec.tally, baseline, settled, max_late, wall, writer.path)


class _Recording:
    """The main thread's side of the recording: outputs to the bag, stamps to the tally."""

    def __init__(self, recorder: _Recorder, writer: Any, namespace: str):
        self.recorder = recorder
        self.writer = writer
        self.tally = PlayTally()
        self.js_topic, self.ef_topic = (topics.absolute(t, namespace) for t in topics.OUTPUTS)

    def drain(self) -> None:
        """Write what was received since the last call; note the JointState stamps."""
        from stewart_dynamics.bags import cdr

        js, ef = self.recorder.take()
        for t, data in js:
            self.writer.write_raw(self.js_topic, t, data)
        for t, data in ef:
            self.writer.write_raw(self.ef_topic, t, data)
        if js:
            st = cdr.decode(topics.JOINT_STATE.type, [d for _, d in js]).stamp
            self.tally.received(st, np.array([t for t, _ in js], dtype=np.int64))


def _report(
    recorder: _Recorder,
    tally: PlayTally,
    baseline: ReportTotals,
    settled: bool,
    max_late: int,
    wall: float,
    output: PathLike,
) -> PlayReport:
    with recorder.lock:
        n_js, n_ef = recorder.n_joint_states, recorder.n_efforts
        last = recorder.reports[-1][1] if recorder.reports else None
    totals = last.minus(baseline) if last is not None else None
    lost = 0
    if totals is not None:
        lost = max(0, totals.published - max(n_js, n_ef))
        lost += totals.counts.get(f'dropped.{DROP_MIDDLEWARE_LOST}', 0)
    r = tally.results()
    return PlayReport(
        messages=tally.messages,
        sent=r['sent'],
        received=n_js,
        effort_commands=n_ef,
        unanswered=r['unanswered'],
        unexpected=r['unexpected'],
        duplicates=r['duplicates'],
        totals=totals,
        settled=settled,
        lost=lost,
        latencies_ns=r['latencies_ns'],
        max_lateness_ns=int(max_late),
        output=Path(output),
        wall_s=wall,
    )


class _Session:
    """The player's rclpy context, node, publishers and subscriptions (closed by :meth:`close`)."""

    def __init__(
        self,
        recorder: _Recorder,
        wanted: Dict[str, topics.Topic],
        ns: str,
        n_messages: int,
        node_process: Any,
    ):
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        from stewart_dynamics.node.runner import BackgroundNode

        self.recorder = recorder
        self.node_process = node_process
        self.outputs = [topics.absolute(t, ns) for t in topics.OUTPUTS]
        self.background = BackgroundNode('stewart_dynamics_player')
        self.node = self.background.node
        try:
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_LAST,
                depth=max(1000, n_messages),
                reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.VOLATILE,
            )
            self.pubs = {
                name: self.node.create_publisher(
                    message_type(t.type), topics.absolute(t, ns), qos
                )
                for name, t in wanted.items()
            }
            js_type, ef_type = (message_type(t.type) for t in topics.OUTPUTS)
            self.node.create_subscription(
                js_type, self.outputs[0], recorder.on_joint_state, qos, raw=True
            )
            self.node.create_subscription(
                ef_type, self.outputs[1], recorder.on_effort, qos, raw=True
            )
            self.node.create_subscription(
                message_type(topics.DIAGNOSTICS.type),
                topics.DIAGNOSTICS.name,
                recorder.on_diagnostics,
                QoSProfile(
                    history=HistoryPolicy.KEEP_LAST,
                    depth=100,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE,
                ),
            )
            self.background.start()
        except BaseException:
            self.close()
            raise

    def _alive(self) -> None:
        proc = self.node_process
        if proc is not None and proc.poll() is not None:
            raise PlayError(f'the node exited with status {proc.returncode} (see its log)')

    def wait_for_node(self, timeout: float) -> None:
        """Wait until the node subscribes, publishes and reports; refuse a second node."""
        deadline = time.monotonic() + timeout
        domain = os.environ.get('ROS_DOMAIN_ID', '0')
        while True:
            self._alive()
            subs_ok = all(p.get_subscription_count() > 0 for p in self.pubs.values())
            outs_ok = all(self.node.count_publishers(t) > 0 for t in self.outputs)
            if subs_ok and outs_ok and self.recorder.last_report() is not None:
                break
            if time.monotonic() > deadline:
                raise PlayError(
                    f'no {topics.FEEDFORWARD_NODE} node answered within {timeout:g} s '
                    f'(ROS_DOMAIN_ID={domain}, outputs {", ".join(self.outputs)}); start it first'
                )
            time.sleep(0.05)
        time.sleep(0.5)  # let the reliable writers and readers finish matching both ways
        n_pub = self.node.count_publishers(self.outputs[0])
        if n_pub > 1:
            raise PlayError(
                f'{n_pub} nodes publish {self.outputs[0]} in ROS_DOMAIN_ID={domain}; expected '
                'exactly one (use another domain or namespace)'
            )

    def publish(
        self,
        chunks: Iterable[PlayChunk],
        rec: '_Recording',
        rate_factor: float,
        label: Any,
        total: int,
    ) -> Tuple[int, float, int]:
        """Publish at the recorded spacing, recording as it goes; (worst lateness, wall s, end)."""
        progress = Progress(f'play: {label}', total)
        t_start = time.monotonic_ns()
        wall_start = time.time()
        max_late = 0
        log0 = None
        i = 0
        for chunk in chunks:
            if log0 is None:
                log0 = int(chunk.log_time[0])
            published = np.zeros(len(chunk), dtype=np.int64)
            for k, (name, log_time, data) in enumerate(
                zip(chunk.names, chunk.log_time.tolist(), chunk.data)
            ):
                target = t_start + int((log_time - log0) / rate_factor)
                now = time.monotonic_ns()
                if target > now:
                    time.sleep((target - now) / 1e9)
                else:
                    max_late = max(max_late, now - target)
                published[k] = time.time_ns()  # before publish(): the answer may come first
                self.pubs[name].publish(data)
                i += 1
                if i % 100 == 0:
                    progress.update(i)
                    self._alive()
                    rec.drain()
            rec.tally.sent(chunk, published)
        progress.done()
        return max_late, time.time() - wall_start, time.time_ns()

    def wait_settled(
        self, t_end: int, baseline: ReportTotals, grace: float, drain: Any = None
    ) -> bool:
        """Wait at most ``grace`` s for the node to settle (module docstring)."""
        deadline = time.monotonic() + grace
        while time.monotonic() < deadline:
            if self.recorder.settled(t_end, baseline):
                return True
            self._alive()
            if drain is not None:
                drain()
            time.sleep(0.02)
        return self.recorder.settled(t_end, baseline)

    def close(self) -> None:
        """Stop spinning, destroy the node, shut the context down (each step bounded)."""
        self.background.close()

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
import os
from pathlib import Path
import threading
import time
from typing import Any, Dict, List, Optional, Sequence, Set, Tuple

import numpy as np

from stewart_dynamics.core.parameters import NODE_NAME
from stewart_dynamics.feedforward import stamps, topics
from stewart_dynamics.feedforward.statistics import report_totals, ReportTotals
from stewart_dynamics.tools import bags
from stewart_dynamics.tools.bags.container import PathLike
from stewart_dynamics.tools.errors import LiveError
from stewart_dynamics.tools.progress import Progress

__all__ = ['PlayError', 'PlayReport', 'play', 'sent_stamps', 'message_type']

#: Settle: consecutive /diagnostics reports with the same totals after the last message.
SETTLE_REPORTS = 2


def message_type(type_name: str) -> Any:
    """Return the rclpy message class of a ROS 2 type name (``geometry_msgs/msg/PoseStamped``)."""
    package, kind, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


class PlayError(LiveError):
    """The node cannot be played to (none answering, two answering, it exited): one line."""


@dataclass
class PlayReport:
    """
    The outcome of :func:`play`.

    ``messages``: input messages published; ``sent``: the setpoint stamps they carry [ns] (sorted;
    trajectory points of a zero-stamp message are left out, the node stamps them with its "now");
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
    sent: List[int]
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
        return bool(self.sent) and self.received == 0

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


def sent_stamps(msg: Any, part: str) -> List[int]:
    """Return the setpoint stamps [ns] of an input message ([] for a zero-stamp trajectory)."""
    header_ns = stamps.to_ns(msg.header.stamp)
    if part:
        return [header_ns]
    if header_ns == 0:
        return []
    return [header_ns + stamps.to_ns(p.time_from_start) for p in msg.points]


class _Recorder:
    """The callbacks' side: outputs as (receive time, CDR bytes) and the node's reports."""

    def __init__(self, node_name: str):
        self.lock = threading.Lock()
        self.joint_states: List[Tuple[int, bytes]] = []
        self.efforts: List[Tuple[int, bytes]] = []
        self.reports: List[Tuple[int, ReportTotals]] = []  # (report stamp [ns], totals)
        self._name = node_name  # fully qualified; its status is named '<name>: ...'

    def on_joint_state(self, data: bytes) -> None:
        t = time.time_ns()  # decoding happens after the run: the callbacks stay minimal
        with self.lock:
            self.joint_states.append((t, data))

    def on_effort(self, data: bytes) -> None:
        t = time.time_ns()
        with self.lock:
            self.efforts.append((t, data))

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
            outputs = max(len(self.joint_states), len(self.efforts))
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

    The bag's inputs are read under the root names (``/platform/...``) and published under the
    node's (``<namespace>/platform/...``).

    Waits at most ``discovery_timeout`` s for the node (its subscriptions, its output publishers
    and a first /diagnostics report), and at most ``grace`` s after the last message for the node
    to settle (module docstring). ``node_process`` (a Popen), when given, is watched: if it exits,
    :class:`PlayError`. Every wait is bounded. Stamps are the recorded ones (the node echoes them),
    so the recording compares stamp by stamp with an offline replay or the golden bag; it is
    written under the root names (``/legs/feedforward``, ``/legs/effort_command``), atomically.
    Raises :class:`~stewart_dynamics.tools.bags.BagError` for a bad bag, :class:`PlayError` when
    no node (or more than one) answers.
    """
    ns = topics.normalize_namespace(namespace)
    wanted = bags.input_topics(input_path)  # the bag's names (root), published into ``ns``
    msgs = list(bags.read_messages(input_path, wanted))
    if not msgs:
        raise bags.BagError(f'{input_path}: the setpoint topics hold no messages')
    carried = [sent_stamps(m.msg, wanted[m.topic].part) for m in msgs]
    sent: Set[int] = {s for c in carried for s in c}
    recorder = _Recorder(f'{ns}/{NODE_NAME}')
    run = _Session(recorder, wanted, ns, len(msgs), node_process)
    try:
        run.wait_for_node(discovery_timeout)
        baseline = recorder.last_report()[1]
        sent_at, max_late, wall, t_end = run.publish(msgs, carried, rate_factor, input_path)
        settled = run.wait_settled(t_end, baseline, grace)
    finally:
        run.close()
    return _report(recorder, msgs, sent, sent_at, baseline, settled, max_late, wall, output)


def _report(
    recorder: _Recorder,
    msgs: Sequence[bags.BagMessage],
    sent: Set[int],
    sent_at: Dict[int, int],
    baseline: ReportTotals,
    settled: bool,
    max_late: int,
    wall: float,
    output: PathLike,
) -> PlayReport:
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    with recorder.lock:
        js, ef = list(recorder.joint_states), list(recorder.efforts)
        last = recorder.reports[-1][1] if recorder.reports else None
    first_rx: Dict[int, int] = {}
    duplicates: Set[int] = set()
    for t, data in js:
        s = stamps.to_ns(deserialize_message(data, JointState).header.stamp)
        if s in first_rx:
            duplicates.add(s)
        else:
            first_rx[s] = t
    root = bags.topic_map(topics.OUTPUTS)
    js_topic, ef_topic = (topics.absolute(t) for t in topics.OUTPUTS)
    with bags.BagWriter(output, root) as w:
        for t, data in js:
            w.write_raw(js_topic, t, data)
        for t, data in ef:
            w.write_raw(ef_topic, t, data)
    totals = last.minus(baseline) if last is not None else None
    lost = 0
    if totals is not None:
        lost = max(0, totals.published - max(len(js), len(ef)))
        lost += totals.counts.get('dropped.middleware_lost', 0)
    latencies = np.array(
        [first_rx[s] - sent_at[s] for s in first_rx if s in sent_at], dtype=np.int64
    )
    return PlayReport(
        messages=len(msgs),
        sent=sorted(sent),
        received=len(js),
        effort_commands=len(ef),
        unanswered=sorted(sent - set(first_rx)),
        unexpected=sorted(set(first_rx) - sent),
        duplicates=sorted(duplicates),
        totals=totals,
        settled=settled,
        lost=lost,
        latencies_ns=latencies,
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
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        self._rclpy = rclpy
        self.recorder = recorder
        self.node_process = node_process
        self.outputs = [topics.absolute(t, ns) for t in topics.OUTPUTS]
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = None
        self.executor = None
        self.spinner = None
        try:
            self.node = rclpy.create_node('stewart_dynamics_player', context=self.context)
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
            self.executor = SingleThreadedExecutor(context=self.context)
            self.executor.add_node(self.node)
            self.spinner = threading.Thread(target=self.executor.spin, daemon=True)
            self.spinner.start()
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
                    f'no {NODE_NAME} node answered within {timeout:g} s '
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
        msgs: Sequence[bags.BagMessage],
        carried: Sequence[Sequence[int]],
        rate_factor: float,
        label: Any,
    ) -> Tuple[Dict[int, int], int, float, int]:
        """Publish at the recorded spacing; return (sent_at, worst lateness, wall s, end time)."""
        log0 = msgs[0].log_time
        sent_at: Dict[int, int] = {}
        progress = Progress(f'play: {label}', len(msgs))
        t_start = time.monotonic_ns()
        wall_start = time.time()
        max_late = 0
        for i, (bm, carries) in enumerate(zip(msgs, carried)):
            target = t_start + int((bm.log_time - log0) / rate_factor)
            now = time.monotonic_ns()
            if target > now:
                time.sleep((target - now) / 1e9)
            else:
                max_late = max(max_late, now - target)
            t_pub = time.time_ns()  # before publish(): the answer may come before it returns
            self.pubs[bm.topic].publish(bm.data)
            for s in carries:
                sent_at[s] = t_pub  # the last message of a stamp completes its setpoint
            if i % 100 == 0:
                progress.update(i)
                self._alive()
        progress.done()
        return sent_at, max_late, time.time() - wall_start, time.time_ns()

    def wait_settled(self, t_end: int, baseline: ReportTotals, grace: float) -> bool:
        """Wait at most ``grace`` s for the node to settle (module docstring)."""
        deadline = time.monotonic() + grace
        while time.monotonic() < deadline:
            if self.recorder.settled(t_end, baseline):
                return True
            self._alive()
            time.sleep(0.02)
        return self.recorder.settled(t_end, baseline)

    def close(self) -> None:
        """Stop spinning, destroy the node, shut the context down (each step bounded)."""
        try:
            if self.executor is not None:
                self.executor.shutdown(timeout_sec=2.0)
            if self.node is not None:
                self.node.destroy_node()
        finally:
            self._rclpy.try_shutdown(context=self.context)
            if self.spinner is not None:
                self.spinner.join(timeout=2.0)

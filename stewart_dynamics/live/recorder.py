"""
Record topics of a live graph to a bag, as ``ros2 bag record`` does (ROS layer).

:class:`TopicRecorder` subscribes to the topics it is given (raw CDR, so nothing is decoded in the
callbacks), with the log time of each message its receive time [ns] (``time.time_ns``), and
writes them to a rosbag2 bag from the caller's thread (:meth:`TopicRecorder.drain`), atomically:
the bag exists at its path only after :meth:`TopicRecorder.close`. The closed-loop run of
``demo`` records the plant node's ``motors/joint_states``, ``legs/joint_states`` and
``platform/pose`` with it, while the player feeds the feedforward node.
"""

from __future__ import annotations

from pathlib import Path
import threading
import time
from typing import Dict, List, Sequence, Tuple

from stewart_dynamics import bags
from stewart_dynamics.bags.base import PathLike
from stewart_dynamics.feedforward import topics
from stewart_dynamics.live.player import message_type

__all__ = ['TopicRecorder']


class TopicRecorder:
    """
    Record ``table`` (topics of :mod:`~stewart_dynamics.feedforward.topics`) under ``namespace``.

    Subscriptions are RELIABLE, KEEP_LAST ``depth``; the bag's topic names are the absolute names
    (``<namespace>/motors/joint_states``). Use as a context manager, or call :meth:`close`
    (keep the bag) or :meth:`abort` (leave nothing) on every path.
    """

    def __init__(
        self,
        output: PathLike,
        table: Sequence[topics.Topic],
        namespace: str = '',
        depth: int = 1000,
    ):
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        from stewart_dynamics.node.runner import BackgroundNode

        ns = topics.normalize_namespace(namespace)
        self.names = [topics.absolute(t, ns) for t in table]
        self._lock = threading.Lock()
        self._pending: List[Tuple[str, int, bytes]] = []
        self._counts: Dict[str, int] = {n: 0 for n in self.names}
        self.writer = bags.BagWriter(output, bags.topic_map(table, ns))
        self.background = None
        try:
            self.background = BackgroundNode('stewart_dynamics_recorder')
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_LAST,
                depth=depth,
                reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.VOLATILE,
            )
            for name, t in zip(self.names, table):
                self.background.node.create_subscription(
                    message_type(t.type), name, self._callback(name), qos, raw=True
                )
            self.background.start()
        except BaseException:
            self.abort()
            raise

    def _callback(self, name: str):
        def on_message(data: bytes) -> None:
            t = time.time_ns()
            with self._lock:
                self._pending.append((name, t, data))
                self._counts[name] += 1

        return on_message

    def __enter__(self) -> 'TopicRecorder':
        return self

    def __exit__(self, kind, value, traceback) -> None:
        if kind is None:
            self.close()
        else:
            self.abort()

    def publishers(self) -> Dict[str, int]:
        """Return the number of publishers seen on each recorded topic."""
        return {n: self.background.node.count_publishers(n) for n in self.names}

    def counts(self) -> Dict[str, int]:
        """Return the number of messages received so far on each recorded topic."""
        with self._lock:
            return dict(self._counts)

    def wait_for(self, predicate, timeout: float) -> bool:
        """Drain until ``predicate(counts)`` holds or ``timeout`` [s] passes; return it."""
        deadline = time.monotonic() + timeout
        while not predicate(self.counts()):
            self.drain()
            if time.monotonic() > deadline:
                return False
            time.sleep(0.02)
        return True

    def wait_for_count(self, n: int, timeout: float) -> bool:
        """Drain until every topic has ``n`` messages or ``timeout`` [s] passes; return whether."""
        return self.wait_for(lambda counts: min(counts.values()) >= n, timeout)

    def drain(self) -> None:
        """Write the messages received since the last call to the bag."""
        with self._lock:
            pending, self._pending = self._pending, []
        for name, t, data in pending:
            self.writer.write_raw(name, t, data)

    def close(self) -> Path:
        """Stop recording, write what is left and finish the bag; return its path."""
        try:
            self._stop()
            self.drain()
        except BaseException:
            self.writer.abort()
            raise
        self.writer.close()
        return self.writer.path

    def abort(self) -> None:
        """Stop recording and leave no bag."""
        try:
            self._stop()
        finally:
            self.writer.abort()

    def _stop(self) -> None:
        if self.background is not None:
            background, self.background = self.background, None
            background.close()

"""
What a replay reports, gathered in bounded memory: counts, distinct stamps, sizing, throughput.

:class:`ReplaySummary` is the outcome of a replay. Its figures are accumulated chunk by chunk
(:class:`DistinctStamps`, :class:`~stewart_dynamics.offline.sizing.SizingAccumulator`), so that a
replay of an hour of setpoints holds no more than a replay of a second; the published rows
themselves (``stamps``, ``lengths``, ...) are kept only when asked (``keep_outputs``, the library
default for tests and small bags; the command does not keep them). Pure NumPy.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from stewart_dynamics.feedforward.pipeline import Outputs
from stewart_dynamics.feedforward.stamps import NS_PER_S
from stewart_dynamics.feedforward.statistics import events_line
from stewart_dynamics.offline.sizing import (
    LegSizing,
    MotorSizing,
    MotorSizingAccumulator,
    sizing_table,
    SizingAccumulator,
)

__all__ = [
    'DistinctStamps',
    'CountsByReason',
    'throughput_line',
    'ReplaySummary',
    'OutputCollector',
]


class DistinctStamps:
    """
    Count distinct stamps [ns] in bounded memory, chunk by chunk.

    A stamp is new unless it was seen before. Stamps are remembered for ``horizon_ns`` behind the
    newest one (60 s: 60 000 stamps at 1 kHz): the count is exact whenever a stamp repeats within
    that horizon of the newest stamp seen (a recorder's duplicates and backward stamps do); a stamp
    that comes back from further behind is counted again.
    """

    def __init__(self, horizon_ns: int = 60 * NS_PER_S):
        self.horizon_ns = int(horizon_ns)
        self.count = 0
        self._newest: Optional[int] = None
        self._recent: List[np.ndarray] = []  # sorted unique stamps of each chunk

    def add(self, stamps_ns: np.ndarray) -> None:
        """Count the distinct new stamps among ``stamps_ns`` (any order, repeats allowed)."""
        s = np.asarray(stamps_ns, dtype=np.int64).reshape(-1)
        if s.size == 0:
            return
        step = np.diff(s)
        if bool((step >= 0).all()):  # the common case, in order: no sort
            u = s[np.concatenate(([True], step != 0))]
        else:
            u = np.unique(s)
        if self._newest is None:
            self.count += int(u.size)
        else:
            old = u[u <= self._newest]
            self.count += int(u.size - old.size)
            if old.size:
                seen = np.zeros(old.size, dtype=bool)
                for a in self._recent:  # sorted: a binary search each, no sort of the window
                    pos = np.minimum(np.searchsorted(a, old), a.size - 1)
                    seen |= a[pos] == old
                self.count += int(np.count_nonzero(~seen))
        self._newest = int(u[-1]) if self._newest is None else max(self._newest, int(u[-1]))
        self._recent.append(u)
        floor = self._newest - self.horizon_ns
        self._recent = [a for a in self._recent if int(a[-1]) >= floor]


class CountsByReason:
    """The totals of ``self.counts`` (/diagnostics key -> count): refused, dropped, non-zero."""

    counts: Dict[str, int]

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


def throughput_line(title: str, setpoints: int, input_bytes: int, seconds: float) -> str:
    """Return ``title: N setpoints, X MB in T s: R setpoints/s, M MB/s`` (MB of input payload)."""
    s = max(seconds, 1e-9)
    return (
        f'{title}: {setpoints} setpoints, {input_bytes / 1e6:.1f} MB in '
        f'{seconds:.2f} s: {setpoints / s:,.0f} setpoints/s, '
        f'{input_bytes / 1e6 / s:.1f} MB/s'
    )


@dataclass
class ReplaySummary(CountsByReason):
    """
    The outcome of a replay: what was published, what was refused or dropped, and why.

    ``messages``: input messages fed; ``setpoints``: distinct setpoint stamps they carry
    (:class:`DistinctStamps`); ``published``: setpoints published; ``counts``: every /diagnostics
    key -> count; ``examples``: key -> the first refusal's detail; ``sizing_rows``: the actuator
    sizing of the published setpoints, ``sizing_acc`` and ``motor_sizing_acc`` the accumulators
    behind the leg and motor reports (with where each extreme happened; a fleet merges them);
    ``output``: the bag written, if any; ``warnings``: what the
    bag reader reported (an unfinished file: how much was recovered); ``seconds``, ``input_bytes``:
    wall time and payload bytes read (the throughput line); ``events``: the stream events
    (``late_points``, ``replaced_points``, ``stream_restarts``, ``clock_jumps``, the /diagnostics
    keys of :data:`~stewart_dynamics.feedforward.statistics.STREAM_EVENTS`). When the outputs were
    kept:
    ``stamps`` (M,) int64 [ns] of the published setpoints in publishing order (strictly
    increasing), with the model's ``lengths``, ``rates``, ``accelerations``, ``forces`` (M, 6) [m,
    m/s, m/s^2, N] and ``condition`` (M,); else these are empty.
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
    published_count: Optional[int] = None
    sizing_rows: Optional[List[LegSizing]] = None
    sizing_acc: Optional[SizingAccumulator] = None
    motor_sizing_acc: Optional[MotorSizingAccumulator] = None
    warnings: List[str] = field(default_factory=list)
    seconds: float = 0.0
    input_bytes: int = 0
    events: Dict[str, int] = field(default_factory=dict)

    @property
    def published(self) -> int:
        """Return the number of setpoints published."""
        if self.published_count is not None:
            return self.published_count
        return int(self.stamps.shape[0])

    def sizing(self) -> List[LegSizing]:
        """Return the actuator sizing report of the published setpoints."""
        if self.sizing_rows is not None:
            return self.sizing_rows
        acc = SizingAccumulator()
        acc.add(self.lengths, self.rates, self.forces)
        return acc.report()

    def motor_sizing(
        self, limits: Any, names: Optional[Sequence[str]] = None
    ) -> List[MotorSizing]:
        """
        Return the motor sizing report of the published setpoints (tools.sizing.MotorSizing).

        ``limits``: the output checks' limits (the joint-limit margins); ``names``: the motors'.
        """
        if self.motor_sizing_acc is None:
            return []
        return self.motor_sizing_acc.report(limits, names)

    def text(self, title: str = 'replay') -> str:
        """Return the summary: counts, the non-zero counts by reason, the sizing table."""
        lines = [
            f'{title}: {self.setpoints} setpoints ({self.messages} messages), '
            f'{self.published} published, {self.rejected} rejected, {self.dropped} dropped'
        ]
        for key, n in self.reasons().items():
            lines.append(f'  {key}: {n} (first: {self.examples.get(key, "")})')
        events = events_line(self.events)
        lines += [events] if events else []
        return '\n'.join(lines + sizing_table(self.sizing()))

    def throughput(self, title: str = 'replay') -> str:
        """Return the throughput line: setpoints/s and MB/s of input over the wall time."""
        return throughput_line(title, self.setpoints, self.input_bytes, self.seconds)


_FIELDS = (('lengths', 6), ('rates', 6), ('accelerations', 6), ('forces', 6), ('condition', 0))


class OutputCollector:
    """
    Take the outputs of every ``compute()``: sizing and counts always, the rows when ``keep``.

    ``sink`` (optional) receives every non-empty :class:`Outputs` as it comes (a bag writer).
    """

    def __init__(self, sink=None, keep: bool = True):
        self.sink = sink
        self.keep = keep
        self.published = 0
        self.sizing = SizingAccumulator()
        self.motor_sizing = MotorSizingAccumulator()
        self.chunks: List[Outputs] = []

    def __call__(self, outputs: Outputs) -> None:
        """Account for (and pass on) the outputs of one ``compute()``."""
        if not len(outputs):
            if self.sink is not None and len(outputs.refused_stamps):
                self.sink(outputs)  # refused setpoints only: the markers draw them
            return
        r = outputs.result
        self.published += len(outputs)
        self.sizing.add(r.lengths, r.rates, r.forces, outputs.stamps)
        self.motor_sizing.add(
            r.motor_velocities,
            r.motor_torques,
            r.motor_currents,
            r.base_joint_angles,
            r.platform_joint_angles,
            outputs.stamps,
        )
        if self.keep:
            self.chunks.append(outputs)
        if self.sink is not None:
            self.sink(outputs)

    def summary(
        self, messages: int, setpoints: int, counts: Dict[str, int], examples: Dict[str, str]
    ) -> ReplaySummary:
        """Return the :class:`ReplaySummary` of what was collected."""

        def cat(name: str, width: int) -> np.ndarray:
            if not self.chunks:
                return np.zeros((0, width)) if width else np.zeros(0)
            return np.concatenate([getattr(c.result, name) for c in self.chunks])

        stamps_ = (
            np.concatenate([c.stamps for c in self.chunks])
            if self.chunks
            else np.zeros(0, dtype=np.int64)
        )
        return ReplaySummary(
            messages=messages,
            setpoints=setpoints,
            stamps=stamps_,
            counts=counts,
            examples=dict(examples),
            published_count=self.published,
            sizing_rows=self.sizing.report(),
            sizing_acc=self.sizing,
            motor_sizing_acc=self.motor_sizing,
            **{name: cat(name, width) for name, width in _FIELDS},
        )

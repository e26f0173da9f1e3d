"""
Counters of the feedforward and the per-period window behind /diagnostics (pure Python).

The pipeline records every published, refused and dropped setpoint here; the node adds the latency
and reports the window once per diagnostics period; the replay prints the totals. Level codes are
the integers of diagnostic_msgs/DiagnosticStatus (0 OK, 1 WARN), so that nothing here imports ROS.
:class:`ThrottledWarnings` is the node's policy for its refusal warnings: one per reason per
period, the others counted.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
import time
from typing import Any, Callable, Dict, Iterable, List, Optional, Tuple

import numpy as np

from stewart_dynamics.feedforward.reasons import DROP_REASONS, REJECT_REASONS
from stewart_dynamics.model.kinematics import angle_from_cosine

__all__ = [
    'LEVEL_OK',
    'LEVEL_WARN',
    'KEY_PUBLISHED_TOTAL',
    'KEY_PENDING',
    'STREAM_EVENTS',
    'FeedforwardStatistics',
    'ReportTotals',
    'report_totals',
    'ThrottledWarnings',
]

#: diagnostic_msgs/DiagnosticStatus.OK and WARN as integers.
LEVEL_OK = 0
LEVEL_WARN = 1
#: Report keys of the published total and of the partial setpoints buffered (besides the counts
#: ``rejected.<reason>`` and ``dropped.<reason>``).
KEY_PUBLISHED_TOTAL = 'published setpoints (total)'
KEY_PENDING = 'pending partial setpoints'
#: Counters of stream events that are neither refusals nor drops (each a /diagnostics key):
#: trajectory points already due on arrival (published at once), held trajectory points a replan
#: or a new stream replaced, stamps that started a new stream, backward jumps of the ROS clock,
#: points answered as trajectory outputs (:meth:`FeedforwardPipeline.compute_trajectory`),
#: zero commands published after ``commands.timeout`` (:mod:`~stewart_dynamics.feedforward.stale`).
STREAM_EVENTS = (
    'late_points', 'replaced_points', 'stream_restarts', 'clock_jumps', 'trajectory_points',
    'zeroed_commands',
)


@dataclass
class _Window:
    published: int = 0
    compute_ns_sum: int = 0
    compute_ns_max: int = 0
    latency_ns_sum: int = 0
    latency_ns_max: Optional[int] = None
    latency_count: int = 0
    leg_min: float = math.inf
    leg_max: float = -math.inf
    worst_condition: float = -math.inf
    least_base_cosine: float = math.inf
    least_platform_cosine: float = math.inf
    peak_motor_torque: float = -math.inf
    peak_motor_speed: float = -math.inf
    rejected: int = 0
    dropped: int = 0
    foreign_stamps: int = 0
    receive_ns_sum: int = 0
    receive_ns_max: Optional[int] = None
    receive_count: int = 0
    backlog_max: int = 0


#: A setpoint stamp farther than this from the node's clock is not on that clock (e.g. a bag's
#: old stamps): its stamp-to-publish latency is not reported [ns].
STAMP_CLOCK_WINDOW_NS = 60 * 1_000_000_000


@dataclass
class FeedforwardStatistics:
    """
    Totals since start and the window of the current diagnostics period.

    Totals: ``published``, ``rejected[reason]`` (:data:`REJECT_REASONS`), ``dropped[reason]``
    (:data:`DROP_REASONS`), ``events[name]`` (:data:`STREAM_EVENTS`), ``parameter_updates`` and
    ``parameter_refusals``; ``last_error``. The
    window (reset by :meth:`report`) holds the rate, compute time per setpoint [ns],
    stamp-to-publish latency [ns], leg length range [m], worst conditioning [-], the largest base
    (U) and platform (S) joint angles [rad], the peak |motor torque| [N m] and |motor speed|
    [rad/s].
    """

    published: int = 0
    rejected: Dict[str, int] = field(default_factory=lambda: {r: 0 for r in REJECT_REASONS})
    dropped: Dict[str, int] = field(default_factory=lambda: {r: 0 for r in DROP_REASONS})
    events: Dict[str, int] = field(default_factory=lambda: {e: 0 for e in STREAM_EVENTS})
    parameter_updates: int = 0
    parameter_refusals: int = 0
    last_error: str = 'none'
    window: _Window = field(default_factory=_Window)

    def record_published(
        self,
        compute_ns: int,
        lengths: np.ndarray,
        condition: np.ndarray,
        base_joint_cosines: Optional[np.ndarray] = None,
        platform_joint_cosines: Optional[np.ndarray] = None,
        motor_torques: Optional[np.ndarray] = None,
        motor_velocities: Optional[np.ndarray] = None,
    ) -> None:
        """
        Count M published setpoints computed in ``compute_ns`` [ns] in all.

        ``lengths`` (M, 6) [m] and ``condition`` (M,) [-] feed the window's range and worst value;
        the (M, 6) cosines of the base (U) and platform (S) joint angles [-], motor torques [N m]
        and motor speeds [rad/s] (the core's result fields) its worst angles (the angle of the
        smallest cosine) and peaks. One not given (``None``: the core did not compute it, e.g.
        the motor fields while every motor output is off) reads ``n/a`` in the report.
        """
        m = int(np.shape(condition)[0])
        if m == 0:
            return
        w = self.window
        self.published += m
        w.published += m
        per = compute_ns // m
        w.compute_ns_sum += compute_ns
        w.compute_ns_max = max(w.compute_ns_max, per)
        w.leg_min = min(w.leg_min, float(lengths.min()))
        w.leg_max = max(w.leg_max, float(lengths.max()))
        w.worst_condition = max(w.worst_condition, float(condition.max()))
        if base_joint_cosines is not None:
            w.least_base_cosine = min(w.least_base_cosine, _smallest(base_joint_cosines))
        if platform_joint_cosines is not None:
            w.least_platform_cosine = min(
                w.least_platform_cosine, _smallest(platform_joint_cosines)
            )
        if motor_torques is not None:
            w.peak_motor_torque = max(w.peak_motor_torque, _largest(motor_torques, True))
        if motor_velocities is not None:
            w.peak_motor_speed = max(w.peak_motor_speed, _largest(motor_velocities, True))

    def record_latency(self, latency_ns: int) -> None:
        """
        Record the stamp-to-publish latency [ns] of one published setpoint (node only).

        A latency beyond :data:`STAMP_CLOCK_WINDOW_NS` either way means the stamp is not from the
        node's clock (a replayed bag's stamps): it is counted, not averaged.
        """
        w = self.window
        if abs(latency_ns) > STAMP_CLOCK_WINDOW_NS:
            w.foreign_stamps += 1
            return
        w.latency_ns_sum += latency_ns
        w.latency_count += 1
        if w.latency_ns_max is None or latency_ns > w.latency_ns_max:
            w.latency_ns_max = latency_ns

    def record_receive(self, latency_ns: int, taken: int) -> None:
        """
        Record one executor callback: receive-to-publish latency [ns] of its oldest message.

        ``latency_ns``: publish time - the middleware's receive time of the oldest message it
        answered (both on the system clock); ``taken``: the messages it took from the queues
        (a backlog shows as more than one setpoint's worth).
        """
        w = self.window
        w.receive_ns_sum += latency_ns
        w.receive_count += 1
        if w.receive_ns_max is None or latency_ns > w.receive_ns_max:
            w.receive_ns_max = latency_ns
        w.backlog_max = max(w.backlog_max, taken)

    def record_rejected(self, reason: str, text: str) -> None:
        """Count one refused setpoint (``reason`` of :data:`REJECT_REASONS`)."""
        self.rejected[reason] = self.rejected.get(reason, 0) + 1
        self.window.rejected += 1
        self.last_error = f'{reason}: {text}'

    def record_dropped(self, reason: str, count: int, text: str) -> None:
        """Count ``count`` dropped partial setpoints (``reason`` of :data:`DROP_REASONS`)."""
        self.dropped[reason] = self.dropped.get(reason, 0) + count
        self.window.dropped += count
        self.last_error = f'dropped ({reason}): {text}'

    def record_event(self, name: str, count: int = 1) -> None:
        """Count ``count`` stream events ``name`` (:data:`STREAM_EVENTS`; not a refusal)."""
        self.events[name] = self.events.get(name, 0) + count

    def counts(self) -> Dict[str, int]:
        """Return ``{'rejected.<reason>': n, 'dropped.<reason>': n}``: the /diagnostics keys."""
        out = {f'rejected.{r}': n for r, n in self.rejected.items()}
        out.update({f'dropped.{r}': n for r, n in self.dropped.items()})
        return out

    def report(
        self,
        period_s: float,
        pending: int,
        latency_warn_ns: Optional[int] = None,
        backlog_warn: Optional[int] = None,
    ) -> Tuple[int, str, List[Tuple[str, str]]]:
        """
        Return ``(level, message, key/values)`` of the last period and reset the window.

        Level: :data:`LEVEL_OK`; :data:`LEVEL_WARN` when a setpoint was refused or dropped during
        the period, when the receive-to-publish latency passed ``latency_warn_ns`` [ns] or one
        callback took more than ``backlog_warn`` messages (None: not checked). ``period_s`` [s]
        is the measured period; ``pending`` the partial setpoints buffered.
        """
        w = self.window
        self.window = _Window()
        ms = 1e-6
        base_angle, platform_angle = (
            float(angle_from_cosine(c)) if c < math.inf else -math.inf
            for c in (w.least_base_cosine, w.least_platform_cosine)
        )
        n = w.published
        stamp_na = 'n/a (stamps not on the node clock)' if w.foreign_stamps else 'n/a'
        values: List[Tuple[str, str]] = [
            ('setpoint rate [Hz]', f'{n / period_s:.1f}'),
            (KEY_PUBLISHED_TOTAL, str(self.published)),
            ('compute time mean [ms]', f'{w.compute_ns_sum / n * ms:.4f}' if n else 'n/a'),
            ('compute time max [ms]', f'{w.compute_ns_max * ms:.4f}' if n else 'n/a'),
            (
                'latency stamp to publish mean [ms]',
                f'{w.latency_ns_sum / w.latency_count * ms:.3f}' if w.latency_count
                else stamp_na,
            ),
            (
                'latency stamp to publish max [ms]',
                f'{w.latency_ns_max * ms:.3f}' if w.latency_ns_max is not None else stamp_na,
            ),
            (
                'latency receive to publish mean [ms]',
                f'{w.receive_ns_sum / w.receive_count * ms:.3f}' if w.receive_count else 'n/a',
            ),
            (
                'latency receive to publish max [ms]',
                f'{w.receive_ns_max * ms:.3f}' if w.receive_ns_max is not None else 'n/a',
            ),
            ('backlog max [messages per callback]', str(w.backlog_max)),
            ('leg length min [m]', f'{w.leg_min:.6f}' if n else 'n/a'),
            ('leg length max [m]', f'{w.leg_max:.6f}' if n else 'n/a'),
            ('worst conditioning [-]', f'{w.worst_condition:.4g}' if n else 'n/a'),
            ('worst base joint angle [rad]', _max_text(base_angle, 1.0)),
            ('worst base joint angle [deg]', _max_text(base_angle, _DEG)),
            ('worst platform joint angle [rad]', _max_text(platform_angle, 1.0)),
            ('worst platform joint angle [deg]', _max_text(platform_angle, _DEG)),
            ('peak motor torque [N m]', _max_text(w.peak_motor_torque, 1.0)),
            ('peak motor speed [rad/s]', _max_text(w.peak_motor_speed, 1.0)),
            ('peak motor speed [rpm]', _max_text(w.peak_motor_speed, _RPM)),
            ('rejected in period', str(w.rejected)),
            ('dropped partial setpoints in period', str(w.dropped)),
            (KEY_PENDING, str(pending)),
        ]
        values += [(k, str(v)) for k, v in self.counts().items()]
        values += [(k, str(v)) for k, v in self.events.items()]
        values += [
            ('parameter updates', str(self.parameter_updates)),
            ('parameter refusals', str(self.parameter_refusals)),
            ('last error', self.last_error),
        ]
        slow = (latency_warn_ns is not None and w.receive_ns_max is not None
                and w.receive_ns_max > latency_warn_ns)
        backlog = backlog_warn is not None and w.backlog_max > backlog_warn
        if w.rejected or w.dropped:
            level = LEVEL_WARN
            message = f'{w.rejected} setpoint(s) rejected, {w.dropped} partial setpoint(s) dropped'
        elif slow or backlog:
            level = LEVEL_WARN
            message = (f'behind: receive-to-publish latency max {w.receive_ns_max * ms:.1f} ms, '
                       f'{w.backlog_max} messages in one callback')
        else:
            level = LEVEL_OK
            message = 'ok' if n else 'ok, no setpoints'
        return level, message, values


#: Up to this many values, :func:`_largest` and :func:`_smallest` reduce in plain Python on
#: ``tolist()`` (the node's one-setpoint batch: a fraction of the cost of a NumPy reduction);
#: beyond it, NumPy.
_SMALL = 48


def _largest(values: np.ndarray, absolute: bool) -> float:
    """Return max(values), or max(|values|) if ``absolute``, of an array (published: finite)."""
    if values.size <= _SMALL:
        flat = values.ravel().tolist()
        return float(max(map(abs, flat)) if absolute else max(flat))
    return float(np.abs(values).max() if absolute else values.max())


def _smallest(values: np.ndarray) -> float:
    """Return min(values) of an array (published: finite)."""
    if values.size <= _SMALL:
        return float(min(values.ravel().tolist()))
    return float(values.min())


_DEG = 180.0 / math.pi
#: [rad/s] -> [rpm]
_RPM = 60.0 / (2.0 * math.pi)


def _max_text(value: float, scale: float) -> str:
    """Format a window maximum times ``scale`` (``n/a`` when nothing was recorded)."""
    return f'{value * scale:.6g}' if value > -math.inf else 'n/a'


@dataclass(frozen=True)
class ReportTotals:
    """
    The totals a report (:meth:`FeedforwardStatistics.report`) carries, read back from its values.

    ``published`` and ``pending`` setpoints; ``counts``: ``{'rejected.<reason>': n,
    'dropped.<reason>': n}`` as :meth:`FeedforwardStatistics.counts` returns them; ``events``:
    the stream events (:data:`STREAM_EVENTS`) the report carries.
    """

    published: int
    pending: int
    counts: Dict[str, int]
    events: Dict[str, int] = field(default_factory=dict)

    def minus(self, baseline: 'ReportTotals') -> 'ReportTotals':
        """Return what happened since ``baseline`` (``pending`` stays the current one)."""

        def since(now: Dict[str, int], then: Dict[str, int]) -> Dict[str, int]:
            keys = list(now) + [k for k in then if k not in now]
            return {k: now.get(k, 0) - then.get(k, 0) for k in keys}

        return ReportTotals(
            self.published - baseline.published,
            self.pending,
            since(self.counts, baseline.counts),
            since(self.events, baseline.events),
        )


def report_totals(values: Iterable[Tuple[str, str]]) -> Optional[ReportTotals]:
    """
    Read the totals back from a report's key/value strings (e.g. a /diagnostics status).

    Returns ``None`` when the values are not a report of this module (a key is missing).
    """
    table = dict(values)
    try:
        published = int(table[KEY_PUBLISHED_TOTAL])
        pending = int(table[KEY_PENDING])
        counts = {
            k: int(v) for k, v in table.items() if k.startswith(('rejected.', 'dropped.'))
        }
        events = {k: int(table[k]) for k in STREAM_EVENTS if k in table}
    except (KeyError, ValueError):
        return None
    return ReportTotals(published, pending, counts, events)


def events_line(events: Dict[str, int]) -> Optional[str]:
    """Return ``'  stream events: late_points 3, ...'`` of the non-zero ``events``, or None."""
    nonzero = [f'{k} {n}' for k, n in events.items() if n]
    return f'  stream events: {", ".join(nonzero)}' if nonzero else None


class ThrottledWarnings:
    """
    At most one warning per key per ``period_ns``; the next one says how many were suppressed.

    ``warn``: the logging function (the node logger's ``warning``); ``clock``: monotonic [ns].
    """

    def __init__(
        self,
        warn: Callable[[str], Any],
        period_ns: int,
        clock: Callable[[], int] = time.monotonic_ns,
    ):
        self._warn = warn
        self._period_ns = period_ns
        self._clock = clock
        self._last_ns: Dict[str, int] = {}
        self._suppressed: Dict[str, int] = {}

    def __call__(self, key: str, text: str) -> None:
        """Log ``text`` unless ``key`` was logged less than the period ago (then count it)."""
        now = self._clock()
        last = self._last_ns.get(key)
        if last is not None and now - last < self._period_ns:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return
        self._last_ns[key] = now
        more = self._suppressed.pop(key, 0)
        self._warn(text + (f" [+{more} more '{key}' since the last warning]" if more else ''))

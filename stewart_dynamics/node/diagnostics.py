"""
The /diagnostics of the feedforward node: the period's statistics, the configuration, the events.

A mixin of :class:`~stewart_dynamics.node.node.FeedforwardNode` (and so of the managed node). Once
a second, on a steady clock (so also under use_sim_time before the first /clock), it polls the
middleware's events (messages lost, QoS and type incompatibilities), expires partial setpoints and
publishes one DiagnosticStatus: the statistics of the period (feedforward/statistics.py) and the
limits in force. Keys: docs/node.md, "Diagnostics".
"""

from __future__ import annotations

import math
import time
from typing import Any, Dict

from diagnostic_msgs.msg import DiagnosticArray
from stewart_dynamics.feedforward.reasons import DROP_MIDDLEWARE_LOST
from stewart_dynamics.node import events, messages

__all__ = ['DiagnosticsReport', 'ThrottledWarnings']


class DiagnosticsReport:
    """The diagnostics timer callback and message (uses the node's pipeline and statistics)."""

    def _on_diagnostics_timer(self) -> None:
        self.poll_events()
        self._pipeline.expire(time.monotonic_ns())
        self._log_refusals(self._pipeline.take_refusals())
        self._diag_pub.publish(self.diagnostics_message())

    def poll_events(self) -> None:
        """Count the messages the middleware lost; log the QoS and type incompatibilities."""
        for event in self._events.poll():
            if event.kind == events.MESSAGE_LOST:
                text = event.warning()
                self._statistics.record_dropped(DROP_MIDDLEWARE_LOST, event.count, text)
                self._warn(DROP_MIDDLEWARE_LOST, text)
            else:
                self._log.warning(event.warning())

    def diagnostics_message(self) -> DiagnosticArray:
        """
        Return the /diagnostics message of the period since the last one (resets the period).

        The rate divides by the measured period, not the timer's nominal one: a timer can fire
        late.
        """
        now_ns = time.monotonic_ns()
        period_s = max(now_ns - self._last_report_ns, 1) * 1e-9
        self._last_report_ns = now_ns
        cfg = self._pipeline.config
        level, message, values = self._statistics.report(
            period_s, self._pipeline.pending_count, cfg.latency_warn_ns, cfg.backlog_warn
        )
        values = values + [
            ('model backend', cfg.model.backend),
            ('base_frame', cfg.params.base_frame),
            (
                'leg_length_limits [m]',
                f'[{cfg.limits.leg_length_min:g}, {cfg.limits.leg_length_max:g}]',
            ),
            ('max_condition_number', f'{cfg.limits.max_condition_number:g}'),
            (
                'joint_limits base/platform [deg]',
                f'{math.degrees(cfg.limits.base_max_angle):.4g} / '
                f'{math.degrees(cfg.limits.platform_max_angle):.4g}',
            ),
            ('parameter warnings', '; '.join(cfg.params.warnings) or 'none'),
        ]
        name = f'{self.get_fully_qualified_name()}: inverse dynamics feedforward'
        return messages.diagnostic_array(
            self._now_ns(),
            [(name, level, message, cfg.params.base_frame, values)],
        )


class ThrottledWarnings:
    """
    At most one warning per key per ``period_ns``; the next one says how many were suppressed.

    ``warn``: the logging function (the node logger's ``warning``); ``clock``: monotonic [ns].
    """

    def __init__(self, warn: Any, period_ns: int, clock: Any = time.monotonic_ns):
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

"""
What the unstamped effort commands do when setpoints stop or are refused (pure, no ROS import).

``legs/effort_command``, ``motors/effort_command`` and ``motors/current_command`` carry no stamp:
ros2_control's ``forward_command_controller`` writes the last one it received at every update,
indefinitely. ``commands.timeout`` [s] chooses the policy (docs/ros2_control.md, "Stale
commands"):

* ``0`` (default): hold. The last command stays in force until the next answered setpoint;
* ``T > 0``: hold for T, then zero. When no setpoint has been answered for T (receive time on the
  steady clock: a refused or dropped setpoint counts as none), the node publishes one command of
  zeros on each switched command topic, counted as the event ``zeroed_commands``; the next
  answered setpoint publishes its own command as usual.

:class:`StaleCommands` decides; the node publishes.
"""

from __future__ import annotations

from typing import Optional

__all__ = ['StaleCommands']


class StaleCommands:
    """
    The hold-then-zero rule of the module docstring for one stream of commands.

    ``timeout_ns`` [ns]: 0 holds forever. Times are steady-clock nanoseconds.
    """

    def __init__(self, timeout_ns: int):
        self.timeout_ns = int(timeout_ns)
        self._last_ns: Optional[int] = None  # the last command published, if not zeroed since

    def published(self, now_ns: int) -> None:
        """Record that commands computed from a setpoint were published at ``now_ns``."""
        self._last_ns = now_ns

    def zero_due(self, now_ns: int) -> bool:
        """
        Tell whether the zero command is due at ``now_ns`` (once per stale period).

        True when the policy zeroes (``timeout_ns > 0``), a setpoint's command is in force and it
        was published ``timeout_ns`` or more ago; the caller publishes the zeros.
        """
        if self.timeout_ns <= 0 or self._last_ns is None:
            return False
        if now_ns - self._last_ns < self.timeout_ns:
            return False
        self._last_ns = None
        return True

    def check_period_s(self) -> Optional[float]:
        """Return how often to call :meth:`zero_due` [s] (a tenth of the timeout), or None."""
        if self.timeout_ns <= 0:
            return None
        return max(self.timeout_ns / 10 * 1e-9, 0.001)

"""
Timed playout of trajectory points and restarts on ROS clock jumps, for the feedforward node.

A mixin of :class:`~stewart_dynamics.node.node.FeedforwardNode` (and so of the managed node): the
pipeline holds the points of the current plan (:mod:`stewart_dynamics.feedforward.playout`); a
timer on the node's clock (ROS time: it follows /clock under use_sim_time) is armed as a one-shot
for the earliest held point and publishes the points due when it fires, never before their time.
A backward jump of the ROS clock starts a new stream. Rules: docs/node.md, "Trajectories" and
"Streams and restarts".
"""

from __future__ import annotations

from rclpy.clock import JumpThreshold, TimeJump
from rclpy.duration import Duration

__all__ = ['TimedPlayout', 'CLOCK_JUMP_BACK_NS', 'MIN_PLAYOUT_WAIT_NS']

#: A backward jump of the ROS clock by more than this starts a new stream [ns]: any jump back.
CLOCK_JUMP_BACK_NS = 1
#: Shortest wait the playout timer is armed for [ns] (rcl refuses a zero period).
MIN_PLAYOUT_WAIT_NS = 1000


class TimedPlayout:
    """The playout timer and the clock-jump callback (uses the node's pipeline and publisher)."""

    def _start_playout(self) -> None:
        """
        Create the playout timer (stopped) and the callback of backward ROS clock jumps.

        The timer runs on the node's clock (ROS time: it follows /clock under use_sim_time) and is
        armed as a one-shot for the earliest held trajectory point (:meth:`_arm_playout`).
        """
        self._playout_timer = self.create_timer(1.0, self._on_playout_timer, autostart=False)
        self._jump_handle = self.get_clock().create_jump_callback(
            JumpThreshold(
                min_forward=None,
                min_backward=Duration(nanoseconds=-CLOCK_JUMP_BACK_NS),
                on_clock_change=True,
            ),
            post_callback=self._on_clock_jump,
        )

    def _arm_playout(self) -> None:
        """Arm the playout timer for the earliest held trajectory point (stop it when none)."""
        due_ns = self._pipeline.next_due_ns
        timer = self._playout_timer
        if due_ns is None:
            timer.cancel()
            return
        timer.timer_period_ns = max(due_ns - self._now_ns(), MIN_PLAYOUT_WAIT_NS)
        timer.reset()

    def _on_playout_timer(self) -> None:
        """Publish the held trajectory points due now on the node's clock, re-arm for the next."""
        self._pipeline.release(self._now_ns())
        self._publish(self._pipeline.compute())
        self._arm_playout()

    def _on_clock_jump(self, jump: TimeJump) -> None:
        """Start a new stream on a backward jump of the ROS clock (a looping bag, a new run)."""
        self._pipeline.reset()
        self._statistics.record_event('clock_jumps')
        self._log.warning(
            f'ROS clock jumped by {jump.delta.nanoseconds * 1e-9:.3f} s ({jump.clock_change}): '
            'new stream (stamp order, partial setpoints and held trajectory points forgotten)'
        )
        self._arm_playout()

"""
Planned trajectories held until their points are due, replanned as joint_trajectory_controller.

A MultiDOFJointTrajectory is a plan: its point k is due at ``header.stamp + time_from_start``. The
node must not act on a point before its time (``legs/effort_command`` carries no stamp, so a
controller applies it on arrival). :class:`TrajectoryPlayout` holds the points of the current plan
and releases each one when its time comes on the caller's clock (ROS time in the node, so sim time
works; the log time in a replay). Rules (docs/node.md, "Trajectories"):

* **increasing times**: the points of one trajectory must have strictly increasing stamps, else the
  whole message is refused (``trajectory_not_increasing``) and the current plan is kept.
* **replanning**: a new trajectory replaces the points of the current plan that are not yet
  released from its first point's stamp on; held points before that keep going (they are released
  first). Replaced points are counted (``replaced_points``), not refused.
* **late points**: a point already due when it arrives is released at once and counted
  (``late_points``).

Released points enter the stamp order only when released, so a replan never collides with stamps of
points that were replaced. Pure Python, no ROS import; the caller drives it with :meth:`insert`,
:meth:`release` and :attr:`next_due_ns` (the node arms a timer for it).
"""

from __future__ import annotations

from bisect import bisect_left
from dataclasses import dataclass
from typing import List, Optional, Sequence, Tuple

from stewart_dynamics.feedforward.setpoints import Setpoint

__all__ = ['InsertResult', 'TrajectoryPlayout']


@dataclass(frozen=True)
class InsertResult:
    """
    Outcome of one :meth:`TrajectoryPlayout.insert`.

    ``accepted``: the message was taken (its times increase); ``replaced``: held points it
    replaced; ``late``: its points that were already due on arrival (released by the next
    :meth:`release`); ``detail``: why it was refused, else ``''``.
    """

    accepted: bool
    replaced: int = 0
    late: int = 0
    detail: str = ''


class TrajectoryPlayout:
    """Hold the points of the current plan, in stamp order, until they are due (module doc)."""

    def __init__(self) -> None:
        self._stamps: List[int] = []
        self._points: List[Setpoint] = []

    @property
    def pending_count(self) -> int:
        """Return the number of points held."""
        return len(self._points)

    @property
    def next_due_ns(self) -> Optional[int]:
        """Return the stamp [ns] of the earliest held point, ``None`` when none is held."""
        return self._stamps[0] if self._stamps else None

    def insert(self, points: Sequence[Setpoint], now_ns: int) -> InsertResult:
        """
        Make ``points`` (one trajectory, in message order) the plan from their first stamp on.

        ``now_ns`` [ns]: the clock now (to count late points). An empty trajectory changes nothing.
        A point is anything with a ``stamp_ns`` [ns] (the pipeline also holds malformed points, to
        refuse them when due).
        """
        if not points:
            return InsertResult(True)
        stamps = [p.stamp_ns for p in points]
        for k in range(1, len(stamps)):
            if not stamps[k] > stamps[k - 1]:
                return InsertResult(
                    False,
                    detail=(
                        f'trajectory point {k} is due at {stamps[k]} ns, not after point {k - 1} '
                        f'({stamps[k - 1]} ns): the times of a trajectory must increase'
                    ),
                )
        cut = bisect_left(self._stamps, stamps[0])
        replaced = len(self._stamps) - cut
        del self._stamps[cut:]
        del self._points[cut:]
        self._stamps.extend(stamps)
        self._points.extend(points)
        late = bisect_left(stamps, now_ns + 1)  # stamps <= now are due already
        return InsertResult(True, replaced=replaced, late=late)

    def release(self, now_ns: int) -> List[Setpoint]:
        """Return (and forget) the held points due at ``now_ns`` [ns] (stamp <= now), in order."""
        k = bisect_left(self._stamps, now_ns + 1)
        if k == 0:
            return []
        out = self._points[:k]
        del self._stamps[:k]
        del self._points[:k]
        return out

    def release_all(self) -> List[Setpoint]:
        """Return (and forget) every held point (the end of a replayed bag)."""
        out = self._points
        self._stamps, self._points = [], []
        return out

    def clear(self) -> Tuple[int, ...]:
        """Forget every held point (a new stream); return their stamps."""
        out = tuple(self._stamps)
        self._stamps, self._points = [], []
        return out

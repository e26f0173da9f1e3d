"""
Stamp synchroniser: joins the parts of one setpoint that arrive as separate messages.

The feedforward node receives a setpoint as three messages (pose, twist, accel) carrying the same
``header.stamp``. :class:`StampSynchronizer` buffers the parts per stamp and hands back the
complete set as soon as the last part arrives, whatever the arrival order. It imports nothing from
ROS, so it is unit-tested without DDS (test/feedforward/test_sync.py) and reusable offline.

Policy (the node's documented behaviour, docs/node.md):

* A stamp is an integer number of nanoseconds (``sec * 10**9 + nanosec``).
* **complete**: once every part of a stamp is present, the setpoint is returned and removed from
  the buffer; its stamp becomes the *last completed stamp*.
* **superseded**: when a stamp completes, every pending partial setpoint with an *older* stamp is
  dropped (reason :data:`DROP_SUPERSEDED`). Partials with newer stamps stay.
* **timeout**: a partial whose first part arrived more than ``timeout_ns`` ago (receive time, a
  monotonic clock supplied by the caller, not the header stamp) is dropped (:data:`DROP_TIMEOUT`).
  Expiry runs on every :meth:`StampSynchronizer.add` and on :meth:`StampSynchronizer.expire` (call
  it periodically).
* **overflow**: at most ``capacity`` partial setpoints are buffered; when a new stamp would exceed
  it, the partial with the *oldest stamp* is dropped (:data:`DROP_OVERFLOW`) - which is the new one
  if its stamp is the oldest.
* **rejected parts** (the message is refused, nothing is buffered): a part whose stamp equals the
  last completed stamp, or a second copy of a part already buffered for its stamp
  (:data:`REJECT_DUPLICATE_STAMP`); a part whose stamp is older than the last completed stamp
  (:data:`REJECT_STAMP_BACKWARDS`).

Every drop and rejection is reported to the caller (:class:`SyncResult`), which counts them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, Iterable, List, Optional, Tuple

from stewart_dynamics.feedforward.reasons import (
    DROP_OVERFLOW,
    DROP_SUPERSEDED,
    DROP_TIMEOUT,
    REJECT_DUPLICATE_STAMP,
    REJECT_STAMP_BACKWARDS,
)

__all__ = ['Drop', 'SyncResult', 'StampSynchronizer']


@dataclass(frozen=True)
class Drop:
    """One dropped partial setpoint: its stamp [ns], the reason, and the parts it had received."""

    stamp_ns: int
    reason: str
    parts: Tuple[str, ...]


@dataclass(frozen=True)
class SyncResult:
    """
    Outcome of one :meth:`StampSynchronizer.add`.

    ``complete``: ``(stamp_ns, {part: value})`` if this part completed a setpoint, else ``None``.
    ``dropped``: partial setpoints dropped during this call (timeout, superseded, overflow).
    ``rejected``: ``None`` if the part was accepted, else the rejection reason
    (:data:`REJECT_DUPLICATE_STAMP` or :data:`REJECT_STAMP_BACKWARDS`).
    """

    complete: Optional[Tuple[int, Dict[str, Any]]] = None
    dropped: Tuple[Drop, ...] = ()
    rejected: Optional[str] = None


@dataclass
class _Pending:
    first_arrival_ns: int
    parts: Dict[str, Any] = field(default_factory=dict)


class StampSynchronizer:
    """
    Buffers setpoint parts by stamp and returns complete setpoints (see the module docstring).

    ``parts``: the names of the parts that make one setpoint (e.g. ``("pose", "twist", "accel")``).
    ``capacity``: maximum number of partial setpoints buffered (>= 1).
    ``timeout_ns``: maximum time [ns] a partial setpoint may wait for its missing parts (> 0).
    Not thread-safe: call it from one thread (the node's single-threaded executor).
    """

    def __init__(self, parts: Iterable[str], capacity: int, timeout_ns: int):
        self.parts: Tuple[str, ...] = tuple(parts)
        if len(self.parts) < 1 or len(set(self.parts)) != len(self.parts):
            raise ValueError(f'parts must be distinct names, got {self.parts!r}')
        self._pending: Dict[int, _Pending] = {}
        self._last_completed_ns: Optional[int] = None
        self.capacity = 1
        self.timeout_ns = 1
        self.configure(capacity, timeout_ns)

    def configure(self, capacity: int, timeout_ns: int) -> Tuple[Drop, ...]:
        """Change capacity and timeout; return the partials dropped (overflow) by a smaller one."""
        if isinstance(capacity, bool) or not isinstance(capacity, int) or capacity < 1:
            raise ValueError(f'capacity must be an integer >= 1, got {capacity!r}')
        if isinstance(timeout_ns, bool) or not isinstance(timeout_ns, int) or timeout_ns <= 0:
            raise ValueError(f'timeout_ns must be an integer > 0, got {timeout_ns!r}')
        self.capacity = capacity
        self.timeout_ns = timeout_ns
        return tuple(self._enforce_capacity())

    @property
    def pending_count(self) -> int:
        """Return the number of partial setpoints currently buffered."""
        return len(self._pending)

    @property
    def last_completed_ns(self) -> Optional[int]:
        """Stamp [ns] of the last completed setpoint, ``None`` before the first one."""
        return self._last_completed_ns

    def missing(self, stamp_ns: int) -> Tuple[str, ...]:
        """Return the parts the partial setpoint stamped ``stamp_ns`` lacks (``()``: none)."""
        pending = self._pending.get(stamp_ns)
        if pending is None:
            return ()
        return tuple(n for n in self.parts if n not in pending.parts)

    def pending_stamps(self) -> List[int]:
        """Stamps [ns] of the buffered partial setpoints, oldest first."""
        return sorted(self._pending)

    def add(self, part: str, stamp_ns: int, value: Any, now_ns: int) -> SyncResult:
        """
        Add one part of the setpoint stamped ``stamp_ns``, received at ``now_ns`` [ns].

        Returns what happened (see :class:`SyncResult`). Raises ``ValueError`` for an unknown part
        name (a programming error, not bad input).
        """
        if part not in self.parts:
            raise ValueError(f'unknown part {part!r}; parts are {self.parts!r}')
        dropped = self._expire(now_ns)
        last = self._last_completed_ns
        if last is not None and stamp_ns <= last:
            reason = REJECT_DUPLICATE_STAMP if stamp_ns == last else REJECT_STAMP_BACKWARDS
            return SyncResult(dropped=tuple(dropped), rejected=reason)
        pending = self._pending.get(stamp_ns)
        if pending is None:
            pending = _Pending(first_arrival_ns=now_ns)
            self._pending[stamp_ns] = pending
        elif part in pending.parts:
            return SyncResult(dropped=tuple(dropped), rejected=REJECT_DUPLICATE_STAMP)
        pending.parts[part] = value
        if len(pending.parts) == len(self.parts):
            del self._pending[stamp_ns]
            self._last_completed_ns = stamp_ns
            for old in [s for s in self._pending if s < stamp_ns]:
                dropped.append(self._drop(old, DROP_SUPERSEDED))
            ordered = {name: pending.parts[name] for name in self.parts}
            return SyncResult(complete=(stamp_ns, ordered), dropped=tuple(dropped))
        dropped.extend(self._enforce_capacity())
        return SyncResult(dropped=tuple(dropped))

    def mark_completed(self, stamp_ns: int) -> None:
        """
        Record ``stamp_ns`` as the last completed stamp of setpoints completed in a row outside.

        For the pipeline's batched feed (runs of triples that each complete at once): nothing may
        be pending and ``stamp_ns`` must be newer than the last completed stamp (ValueError).
        """
        last = self._last_completed_ns
        if self._pending or (last is not None and stamp_ns <= last):
            raise ValueError('mark_completed needs an empty buffer and a newer stamp')
        self._last_completed_ns = stamp_ns

    def expire(self, now_ns: int) -> Tuple[Drop, ...]:
        """Drop the partial setpoints older than the timeout at ``now_ns``; returns them."""
        return tuple(self._expire(now_ns))

    def clear(self) -> Tuple[Drop, ...]:
        """Forget the buffered partials (not reported as drops) and the last completed stamp."""
        self._pending.clear()
        self._last_completed_ns = None
        return ()

    # internals
    # -------------------------------------------------------------------------------------
    def _drop(self, stamp_ns: int, reason: str) -> Drop:
        pending = self._pending.pop(stamp_ns)
        return Drop(stamp_ns, reason, tuple(n for n in self.parts if n in pending.parts))

    def _expire(self, now_ns: int) -> List[Drop]:
        old = [
            s for s, p in self._pending.items() if now_ns - p.first_arrival_ns > self.timeout_ns
        ]
        return [self._drop(s, DROP_TIMEOUT) for s in sorted(old)]

    def _enforce_capacity(self) -> List[Drop]:
        out = []
        while len(self._pending) > self.capacity:
            out.append(self._drop(min(self._pending), DROP_OVERFLOW))
        return out

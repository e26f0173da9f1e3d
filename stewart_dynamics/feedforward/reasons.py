"""
Why a setpoint was not answered: the one list of refusal and drop reasons (the /diagnostics keys).

A *refusal* consumes a complete setpoint (or a message) without an output; a *drop* discards a
partial setpoint that never completed. Each reason is a stable, machine-readable code used as a
diagnostics key (``rejected.<reason>``, ``dropped.<reason>``) and in the counts that
``stewart-dynamics replay`` prints, so that the node and the replay can be compared key by key.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Tuple

__all__ = [
    'REJECT_WRONG_FRAME',
    'REJECT_NON_FINITE',
    'REJECT_BAD_QUATERNION',
    'REJECT_MALFORMED',
    'REJECT_DUPLICATE_STAMP',
    'REJECT_STAMP_BACKWARDS',
    'REJECT_MODEL_ERROR',
    'REJECT_NON_FINITE_OUTPUT',
    'REJECT_LEG_LENGTH_LIMITS',
    'REJECT_JOINT_LIMIT',
    'REJECT_CONDITIONING',
    'REJECT_TRAJECTORY_NOT_INCREASING',
    'REJECT_TRAJECTORY_ENDED',
    'REJECT_REASONS',
    'DROP_TIMEOUT',
    'DROP_SUPERSEDED',
    'DROP_OVERFLOW',
    'REJECT_INACTIVE',
    'DROP_MIDDLEWARE_LOST',
    'DROP_REASONS',
    'SetpointRejected',
    'Refusal',
]

#: A message's frame_id is neither ``base_frame`` nor empty.
REJECT_WRONG_FRAME = 'wrong_frame'
#: A NaN or infinity in the position, orientation, velocity or acceleration.
REJECT_NON_FINITE = 'non_finite'
#: Orientation quaternion of norm zero or farther than QUATERNION_NORM_TOL from 1.
REJECT_BAD_QUATERNION = 'bad_quaternion'
#: A message that cannot be read as a setpoint (e.g. a trajectory point without velocity).
REJECT_MALFORMED = 'malformed'
#: A part for a stamp that already completed, or a second copy of a buffered part or stamp.
REJECT_DUPLICATE_STAMP = 'duplicate_stamp'
#: A stamp older than the last completed setpoint.
REJECT_STAMP_BACKWARDS = 'stamp_backwards'
#: The core refused the setpoint (ValueError, e.g. a degenerate leg of zero length).
REJECT_MODEL_ERROR = 'model_error'
#: The model produced a NaN or infinity (never published).
REJECT_NON_FINITE_OUTPUT = 'non_finite_output'
#: A leg length l_i outside ``leg_length_limits``.
REJECT_LEG_LENGTH_LIMITS = 'leg_length_limits'
#: A passive joint angle above ``joint_limits.base_max_angle`` (U) or ``platform_max_angle`` (S).
REJECT_JOINT_LIMIT = 'joint_limit'
#: The inverse Jacobian's conditioning is above ``max_condition_number`` (near a singularity).
REJECT_CONDITIONING = 'conditioning'
#: A setpoint received while the managed node is not active (feedforward_lifecycle_node).
REJECT_INACTIVE = 'inactive'
#: A trajectory whose point times (header.stamp + time_from_start) do not strictly increase: the
#: whole message is refused (counted once), the plan held so far is kept.
REJECT_TRAJECTORY_NOT_INCREASING = 'trajectory_not_increasing'
#: A trajectory with a non-zero header stamp whose last point (header.stamp + time_from_start)
#: is already past: joint_trajectory_controller would discard its translation, so none is made.
REJECT_TRAJECTORY_ENDED = 'trajectory_ended'

#: Every refusal reason, in the order the diagnostics list them.
REJECT_REASONS: Tuple[str, ...] = (
    REJECT_WRONG_FRAME,
    REJECT_NON_FINITE,
    REJECT_BAD_QUATERNION,
    REJECT_MALFORMED,
    REJECT_DUPLICATE_STAMP,
    REJECT_STAMP_BACKWARDS,
    REJECT_MODEL_ERROR,
    REJECT_NON_FINITE_OUTPUT,
    REJECT_LEG_LENGTH_LIMITS,
    REJECT_JOINT_LIMIT,
    REJECT_CONDITIONING,
    REJECT_INACTIVE,
    REJECT_TRAJECTORY_NOT_INCREASING,
    REJECT_TRAJECTORY_ENDED,
)

#: A partial setpoint stayed incomplete longer than ``sync.timeout``.
DROP_TIMEOUT = 'timeout'
#: A partial setpoint was dropped because a setpoint with a newer stamp completed.
DROP_SUPERSEDED = 'superseded'
#: A partial setpoint was dropped because the buffer (``sync.queue_size``) was full.
DROP_OVERFLOW = 'overflow'
#: Messages the middleware reported lost before the node could take them (node only).
DROP_MIDDLEWARE_LOST = 'middleware_lost'
#: Every drop reason, in the order the diagnostics list them.
DROP_REASONS: Tuple[str, ...] = (
    DROP_TIMEOUT,
    DROP_SUPERSEDED,
    DROP_OVERFLOW,
    DROP_MIDDLEWARE_LOST,
)


class SetpointRejected(ValueError):
    """A setpoint refused by a check: ``reason`` of :data:`REJECT_REASONS`, ``detail`` in words."""

    def __init__(self, reason: str, detail: str):
        super().__init__(f'{reason}: {detail}')
        self.reason = reason
        self.detail = detail


@dataclass(frozen=True)
class Refusal:
    """
    One setpoint (or message) not answered: ``reason``, ``detail`` in words, ``stamp_ns`` [ns].

    ``stamp_ns`` is ``None`` when no stamp applies. ``dropped`` tells a drop (a partial setpoint
    that never completed, :data:`DROP_REASONS`) from a refusal (:data:`REJECT_REASONS`).
    """

    reason: str
    detail: str
    stamp_ns: Optional[int] = None
    dropped: bool = False

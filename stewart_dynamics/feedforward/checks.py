"""Input and output checks of platform setpoints (pure NumPy, no ROS import).

Used by the feedforward node (stewart_dynamics.ros.node) and by offline tools (bag replay), so that
both refuse exactly the same setpoints for exactly the same reasons. Everything here is plain Python/NumPy.

API
---
* :class:`Setpoint` - one platform setpoint: stamp [ns] and the six vectors, all in the base frame R_b (SI),
  plus the frame ids of the messages it came from.
* :class:`SetpointRejected` - exception raised by every check; ``.reason`` is one of :data:`REJECT_REASONS`
  (a stable, machine-readable code used as a diagnostics key), ``.detail`` a human-readable sentence.
* :func:`check_input` ``(setpoint, base_frame) -> Setpoint``: frame ids, finiteness, quaternion; returns the
  setpoint with a normalised quaternion. Raises :class:`SetpointRejected`.
* :class:`OutputLimits` - leg length limits [m] and the maximum conditioning; build it from the node
  parameters with :meth:`OutputLimits.from_parameters` (raises the core's ``ParameterError`` naming the
  parameter). :data:`CHECK_PARAMETER_SPECS` documents those parameters (core ``ParameterSpec`` objects).
* :func:`check_output` ``(lengths, rates, accelerations, forces, condition, limits)`` for one setpoint
  ((6,) arrays and a float), :func:`output_rejections` for N setpoints ((N, 6) arrays and (N,)): finite
  outputs, leg lengths within limits, conditioning below the limit.
* :class:`StampOrder` - refuses duplicate stamps and stamps going backwards.

Check order (the first failing check gives the reason): input - ``wrong_frame``, ``non_finite``,
``bad_quaternion``; output - ``non_finite_output``, ``leg_length_limits``, ``conditioning``.

Conventions: quaternions are (x, y, z, w), ROS order. An empty ``frame_id`` counts as ``base_frame``
(a ROS publisher that does not fill the header). A quaternion whose norm differs from 1 by at most
:data:`QUATERNION_NORM_TOL` is normalised; beyond it (including a zero quaternion) it is refused.
Nothing is clamped: a value out of range is refused, never modified (normalising a near-unit quaternion is
the only correction, and it is exact for a rotation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from stewart_dynamics.core.model import QUATERNION_NORM_TOL
from stewart_dynamics.core.parameters import ParameterError, ParameterSpec
from stewart_dynamics.feedforward.sync import REJECT_DUPLICATE_STAMP, REJECT_STAMP_BACKWARDS

__all__ = [
    'QUATERNION_NORM_TOL',
    'REJECT_WRONG_FRAME',
    'REJECT_NON_FINITE',
    'REJECT_BAD_QUATERNION',
    'REJECT_MALFORMED',
    'REJECT_DUPLICATE_STAMP',
    'REJECT_STAMP_BACKWARDS',
    'REJECT_MODEL_ERROR',
    'REJECT_NON_FINITE_OUTPUT',
    'REJECT_LEG_LENGTH_LIMITS',
    'REJECT_CONDITIONING',
    'REJECT_REASONS',
    'SetpointRejected',
    'Setpoint',
    'check_frame_ids',
    'check_input',
    'OutputLimits',
    'CHECK_PARAMETER_SPECS',
    'check_output',
    'output_rejections',
    'StampOrder',
]

#: A message's frame_id is neither ``base_frame`` nor empty.
REJECT_WRONG_FRAME = 'wrong_frame'
#: A NaN or infinity in the position, orientation, velocity or acceleration.
REJECT_NON_FINITE = 'non_finite'
#: Orientation quaternion of norm zero or farther than QUATERNION_NORM_TOL from 1.
REJECT_BAD_QUATERNION = 'bad_quaternion'
#: A message that cannot be read as a setpoint (e.g. a trajectory point without velocity).
REJECT_MALFORMED = 'malformed'
#: The core refused the setpoint (ValueError, e.g. a degenerate leg of zero length).
REJECT_MODEL_ERROR = 'model_error'
#: The model produced a NaN or infinity (never published).
REJECT_NON_FINITE_OUTPUT = 'non_finite_output'
#: A leg length l_i outside ``leg_length_limits``.
REJECT_LEG_LENGTH_LIMITS = 'leg_length_limits'
#: The inverse Jacobian's conditioning is above ``max_condition_number`` (near a singularity).
REJECT_CONDITIONING = 'conditioning'

#: Every rejection reason, in the order the diagnostics list them.
REJECT_REASONS = (
    REJECT_WRONG_FRAME,
    REJECT_NON_FINITE,
    REJECT_BAD_QUATERNION,
    REJECT_MALFORMED,
    REJECT_DUPLICATE_STAMP,
    REJECT_STAMP_BACKWARDS,
    REJECT_MODEL_ERROR,
    REJECT_NON_FINITE_OUTPUT,
    REJECT_LEG_LENGTH_LIMITS,
    REJECT_CONDITIONING,
)

#: Default leg length limits [min, max] of l_i [m]; the paper's home pose has l_i = 0.83 m.
DEFAULT_LEG_LENGTH_LIMITS = (0.6, 1.1)
#: Default upper bound on the conditioning of the inverse Jacobian (the paper home pose: about 1.8).
DEFAULT_MAX_CONDITION_NUMBER = 100.0

#: Parameters of the output checks, declared by the node next to the core's PARAMETER_SPECS.
CHECK_PARAMETER_SPECS: Tuple[ParameterSpec, ...] = (
    ParameterSpec(
        'leg_length_limits',
        'double_array',
        list(DEFAULT_LEG_LENGTH_LIMITS),
        'Admissible leg lengths [l_min, l_max] of l_i = length of A_i B_i [m] (the actuator stroke); a setpoint '
        'with any l_i outside is refused (not clamped). 0 < l_min < l_max.',
        length=2,
        min_value=0.0,
        exclusive_min=True,
    ),
    ParameterSpec(
        'max_condition_number',
        'double',
        DEFAULT_MAX_CONDITION_NUMBER,
        "Largest admissible conditioning of the inverse Jacobian J^-1 (the core's 'condition', "
        '>= 1, large near singularities) [-]; a setpoint above it is refused.',
        min_value=1.0,
    ),
)


class SetpointRejected(ValueError):
    """A setpoint refused by a check. ``reason``: one of :data:`REJECT_REASONS`; ``detail``: why, in words."""

    def __init__(self, reason: str, detail: str):
        super().__init__(f'{reason}: {detail}')
        self.reason = reason
        self.detail = detail


@dataclass(frozen=True, eq=False)
class Setpoint:
    """One platform setpoint, everything in the base frame R_b, SI units.

    ``stamp_ns``: header stamp [ns] (``sec * 10**9 + nanosec``). ``position`` (3,): platform origin C [m];
    ``orientation`` (4,): quaternion (x, y, z, w) of R_p in R_b; ``linear_velocity`` (3,) [m/s];
    ``angular_velocity`` (3,) omega_p [rad/s]; ``linear_acceleration`` (3,) [m/s^2];
    ``angular_acceleration`` (3,) [rad/s^2]. ``frame_ids``: the header frame ids of the message(s) it came
    from (checked by :func:`check_frame_ids`).
    """

    stamp_ns: int
    position: np.ndarray
    orientation: np.ndarray
    linear_velocity: np.ndarray
    angular_velocity: np.ndarray
    linear_acceleration: np.ndarray
    angular_acceleration: np.ndarray
    frame_ids: Tuple[str, ...] = ()

    VECTORS = (
        'position',
        'orientation',
        'linear_velocity',
        'angular_velocity',
        'linear_acceleration',
        'angular_acceleration',
    )

    def model_inputs(self) -> Tuple[np.ndarray, ...]:
        """The six vectors as (1, k) arrays, in ``PlatformModel.inverse_dynamics`` argument order."""
        return tuple(
            np.asarray(getattr(self, n), dtype=float).reshape(1, -1) for n in self.VECTORS
        )


def check_frame_ids(frame_ids: Sequence[str], base_frame: str) -> None:
    """Refuse (``wrong_frame``) any frame id that is neither ``base_frame`` nor empty."""
    for frame_id in frame_ids:
        if frame_id and frame_id != base_frame:
            raise SetpointRejected(
                REJECT_WRONG_FRAME,
                f"frame_id '{frame_id}' is not the base frame '{base_frame}' "
                '(setpoints must be expressed in R_b; no transform is applied)',
            )


def check_input(setpoint: Setpoint, base_frame: str) -> Setpoint:
    """Check a setpoint before the model sees it; returns it with a normalised quaternion.

    Refuses, in this order: ``wrong_frame`` (:func:`check_frame_ids`), ``non_finite`` (any NaN/inf in the
    six vectors), ``bad_quaternion`` (norm zero or ``| |q| - 1 | > QUATERNION_NORM_TOL``).
    """
    check_frame_ids(setpoint.frame_ids, base_frame)
    vectors = [np.asarray(getattr(setpoint, name), dtype=float) for name in Setpoint.VECTORS]
    if not np.isfinite(
        np.concatenate(vectors)
    ).all():  # one test on the fast path, then find which
        for name, v in zip(Setpoint.VECTORS, vectors):
            if not np.isfinite(v).all():
                raise SetpointRejected(REJECT_NON_FINITE, f'{name} {v.tolist()} is not finite')
    q = vectors[1]
    norm = math.sqrt(float(q @ q))
    if not abs(norm - 1.0) <= QUATERNION_NORM_TOL:
        raise SetpointRejected(
            REJECT_BAD_QUATERNION,
            f'orientation quaternion (x, y, z, w) {q.tolist()} has norm {norm:.6g}; '
            f'a unit quaternion within {QUATERNION_NORM_TOL:g} of norm 1 is required',
        )
    # Direct construction: dataclasses.replace costs ~20 us, a third of the node's per-setpoint Python.
    return Setpoint(
        setpoint.stamp_ns,
        vectors[0],
        q / norm,
        vectors[2],
        vectors[3],
        vectors[4],
        vectors[5],
        setpoint.frame_ids,
    )


@dataclass(frozen=True)
class OutputLimits:
    """Limits of the output checks. ``leg_length_min`` < ``leg_length_max`` [m]; ``max_condition_number``
    >= 1 [-]. Build from parameter values with :meth:`from_parameters` (validated)."""

    leg_length_min: float
    leg_length_max: float
    max_condition_number: float

    @classmethod
    def from_parameters(cls, values: Mapping[str, Any]) -> 'OutputLimits':
        """Validate ``{"leg_length_limits": [min, max], "max_condition_number": c}`` (missing -> defaults).

        Raises ``ParameterError`` naming the parameter. Integers are accepted for doubles; booleans are not.
        """
        limits = values.get('leg_length_limits', list(DEFAULT_LEG_LENGTH_LIMITS))
        if isinstance(limits, np.ndarray):
            limits = limits.tolist()
        if isinstance(limits, str) or not isinstance(limits, (list, tuple)) or len(limits) != 2:
            raise ParameterError(
                'leg_length_limits', f'must be a list [min, max] of 2 numbers, got {limits!r}'
            )
        lo = _number('leg_length_limits', limits[0], 'element 0 ')
        hi = _number('leg_length_limits', limits[1], 'element 1 ')
        if not 0.0 < lo < hi:
            raise ParameterError(
                'leg_length_limits', f'must satisfy 0 < min < max [m], got [{lo:g}, {hi:g}]'
            )
        cond = _number(
            'max_condition_number',
            values.get('max_condition_number', DEFAULT_MAX_CONDITION_NUMBER),
            '',
        )
        if not cond >= 1.0:
            raise ParameterError(
                'max_condition_number', f'must be >= 1 (a condition number), got {cond:g}'
            )
        return cls(lo, hi, cond)


def _number(name: str, value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParameterError(name, f'{where}must be a number, got {value!r}')
    f = float(value)
    if not math.isfinite(f):
        raise ParameterError(name, f'{where}must be finite, got {value!r}')
    return f


def output_rejections(
    lengths: np.ndarray,
    rates: np.ndarray,
    accelerations: np.ndarray,
    forces: np.ndarray,
    condition: np.ndarray,
    limits: OutputLimits,
) -> List[Optional[SetpointRejected]]:
    """Check N model results: (N, 6) lengths [m], rates [m/s], accelerations [m/s^2], forces [N], (N,)
    condition. Returns, per setpoint, ``None`` (publishable) or the :class:`SetpointRejected` (first failing
    check: ``non_finite_output``, ``leg_length_limits``, ``conditioning``)."""
    lengths = np.atleast_2d(np.asarray(lengths, dtype=float))
    rates = np.atleast_2d(np.asarray(rates, dtype=float))
    accelerations = np.atleast_2d(np.asarray(accelerations, dtype=float))
    forces = np.atleast_2d(np.asarray(forces, dtype=float))
    condition = np.atleast_1d(np.asarray(condition, dtype=float))
    finite = (
        np.isfinite(lengths).all(1)
        & np.isfinite(rates).all(1)
        & np.isfinite(accelerations).all(1)
        & np.isfinite(forces).all(1)
        & np.isfinite(condition)
    )
    inside = (lengths >= limits.leg_length_min) & (lengths <= limits.leg_length_max)
    out: List[Optional[SetpointRejected]] = []
    for k in range(lengths.shape[0]):
        if not finite[k]:
            out.append(
                SetpointRejected(
                    REJECT_NON_FINITE_OUTPUT,
                    'the model returned a non-finite length, rate, acceleration, force or '
                    'condition number',
                )
            )
        elif not inside[k].all():
            i = int(np.flatnonzero(~inside[k])[0])
            out.append(
                SetpointRejected(
                    REJECT_LEG_LENGTH_LIMITS,
                    f'leg {i + 1} length {lengths[k, i]:.6g} m is outside leg_length_limits '
                    f'[{limits.leg_length_min:g}, {limits.leg_length_max:g}] m',
                )
            )
        elif not condition[k] <= limits.max_condition_number:
            out.append(
                SetpointRejected(
                    REJECT_CONDITIONING,
                    f'inverse Jacobian conditioning {condition[k]:.6g} is above '
                    f'max_condition_number {limits.max_condition_number:g} '
                    '(pose too close to a singularity)',
                )
            )
        else:
            out.append(None)
    return out


def check_output(
    lengths: np.ndarray,
    rates: np.ndarray,
    accelerations: np.ndarray,
    forces: np.ndarray,
    condition: float,
    limits: OutputLimits,
) -> None:
    """Check one model result ((6,) arrays and the scalar condition); raises :class:`SetpointRejected`."""
    lengths = np.asarray(lengths, dtype=float)
    if (
        math.isfinite(condition)
        and condition <= limits.max_condition_number
        and np.isfinite(np.concatenate((lengths, rates, accelerations, forces))).all()
        and lengths.min() >= limits.leg_length_min
        and lengths.max() <= limits.leg_length_max
    ):
        return  # fast path: everything passes
    rejection = output_rejections(
        np.reshape(lengths, (1, -1)),
        np.reshape(rates, (1, -1)),
        np.reshape(accelerations, (1, -1)),
        np.reshape(forces, (1, -1)),
        np.reshape(condition, (1,)),
        limits,
    )[0]
    if rejection is not None:
        raise rejection


class StampOrder:
    """Refuses a stamp equal to (``duplicate_stamp``) or older than (``stamp_backwards``) the last accepted.

    :meth:`check` raises :class:`SetpointRejected`; :meth:`accept` records a stamp (call it for every
    setpoint that is consumed, published or not, so that a replay of the same stamp is a duplicate).
    """

    def __init__(self) -> None:
        self.last_ns: Optional[int] = None

    def check(self, stamp_ns: int) -> None:
        """Raise if ``stamp_ns`` [ns] is not strictly newer than the last accepted stamp."""
        if self.last_ns is None or stamp_ns > self.last_ns:
            return
        if stamp_ns == self.last_ns:
            raise SetpointRejected(
                REJECT_DUPLICATE_STAMP, f'stamp {_fmt_ns(stamp_ns)} was already processed'
            )
        raise SetpointRejected(
            REJECT_STAMP_BACKWARDS,
            f'stamp {_fmt_ns(stamp_ns)} is older than the last setpoint {_fmt_ns(self.last_ns)}',
        )

    def accept(self, stamp_ns: int) -> None:
        """Record ``stamp_ns`` as the last accepted stamp."""
        self.last_ns = stamp_ns

    def reset(self) -> None:
        """Forget the last stamp (e.g. after a clock jump back in simulation)."""
        self.last_ns = None


def _fmt_ns(stamp_ns: int) -> str:
    return f'{stamp_ns // 1_000_000_000}.{stamp_ns % 1_000_000_000:09d} s'

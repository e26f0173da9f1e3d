"""
Input and output checks of platform setpoints, for batches (pure NumPy, no ROS import).

The pipeline (:mod:`stewart_dynamics.feedforward.pipeline`) runs them for the node and for the
offline replay alike, so both refuse exactly the same setpoints for the same reasons
(:mod:`~stewart_dynamics.feedforward.reasons`).

Check order (the first failing check gives the reason): input - ``wrong_frame``, ``non_finite``,
``bad_quaternion``; output - ``non_finite_output``, ``leg_length_limits``, ``joint_limit``,
``conditioning``.

Conventions: quaternions are (x, y, z, w), ROS order. An empty ``frame_id`` counts as
``base_frame`` (a ROS publisher that does not fill the header). A quaternion whose norm differs
from 1 by at most :data:`QUATERNION_NORM_TOL` is normalised; beyond it (including a zero
quaternion) it is refused. Nothing is clamped: a value out of range is refused, never modified
(normalising a near-unit quaternion is the only correction, and it is exact for a rotation).
"""

from __future__ import annotations

from dataclasses import dataclass
import functools
import math
from typing import Any, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from stewart_dynamics.feedforward.reasons import (
    REJECT_BAD_QUATERNION,
    REJECT_CONDITIONING,
    REJECT_DUPLICATE_STAMP,
    REJECT_JOINT_LIMIT,
    REJECT_LEG_LENGTH_LIMITS,
    REJECT_NON_FINITE,
    REJECT_NON_FINITE_OUTPUT,
    REJECT_STAMP_BACKWARDS,
    REJECT_WRONG_FRAME,
    SetpointRejected,
)
from stewart_dynamics.feedforward.setpoints import LAYOUT, Setpoint
from stewart_dynamics.feedforward.stamps import format_ns
from stewart_dynamics.model.kinematics import angle_from_cosine
from stewart_dynamics.model.model import QUATERNION_NORM_TOL
from stewart_dynamics.model.parameters import coerce_value, ParameterError, ParameterSpec

__all__ = [
    'QUATERNION_NORM_TOL',
    'CHECK_PARAMETER_SPECS',
    'OutputLimits',
    'input_rejections',
    'check_input',
    'output_rejections',
    'StampOrder',
]

#: Default leg length limits [min, max] of l_i [m]; the paper's home pose has l_i = 0.83 m.
DEFAULT_LEG_LENGTH_LIMITS = (0.6, 1.1)
#: Default largest admissible passive joint angles [rad]: 45 deg at the base (U) joints, 60 deg at
#: the platform (S) joints (docs/drive.md, "Joint limits": the default geometry's workspace).
DEFAULT_BASE_MAX_ANGLE = math.radians(45.0)
DEFAULT_PLATFORM_MAX_ANGLE = math.radians(60.0)
#: Default largest admissible conditioning of J^-1 [-].
DEFAULT_MAX_CONDITION_NUMBER = 100.0
#: A batch of at most this many setpoints (the node's usual batch is one) first tries a pass/fail
#: of every check in plain Python on ``tolist()`` values: the same IEEE comparisons as the NumPy
#: checks, for a fraction of the cost of their twenty-odd small NumPy calls. A batch where
#: anything fails, and every larger batch, takes the NumPy path, which names the reasons.
SMALL_BATCH = 8

#: The parameters of the output checks (part of the one parameter table).
CHECK_PARAMETER_SPECS: Tuple[ParameterSpec, ...] = (
    ParameterSpec(
        'leg_length_limits',
        'double_array',
        list(DEFAULT_LEG_LENGTH_LIMITS),
        'Admissible leg lengths [l_min, l_max] of l_i = length of A_i B_i [m] (the actuator '
        'stroke); a setpoint with any l_i outside is refused (not clamped). 0 < l_min < l_max.',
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
    ParameterSpec(
        'joint_limits.base_max_angle',
        'double',
        DEFAULT_BASE_MAX_ANGLE,
        'Largest admissible base (U) joint angle of every leg [rad]: the angle between the leg '
        'direction n_i (A_i to B_i, in R_b) and the joint axis a_i (geometry.base_joint_axes, '
        'R_b); a setpoint with any angle above it is refused (joint_limit). pi: no limit.',
        min_value=0.0,
        max_value=math.pi,
        exclusive_min=True,
    ),
    ParameterSpec(
        'joint_limits.platform_max_angle',
        'double',
        DEFAULT_PLATFORM_MAX_ANGLE,
        'Largest admissible platform (S) joint angle of every leg [rad]: the angle between n_i '
        'and R c_i (c_i = geometry.platform_joint_axes in R_p, R the platform orientation), '
        'both in R_b; a setpoint with any angle above it is refused (joint_limit). pi: no limit.',
        min_value=0.0,
        max_value=math.pi,
        exclusive_min=True,
    ),
)
_SPECS = {s.name: s for s in CHECK_PARAMETER_SPECS}


@dataclass(frozen=True)
class OutputLimits:
    """
    Limits of the output checks: leg lengths, conditioning and passive joint angles.

    ``leg_length_min`` < ``leg_length_max`` [m]; ``max_condition_number`` >= 1 [-];
    ``base_max_angle`` (U joints) and ``platform_max_angle`` (S joints) in (0, pi] [rad] (pi
    admits every angle: the angles are in [0, pi]). Build from parameter values with
    :meth:`from_parameters`. The joint limits are checked on the cosines (:attr:`base_min_cosine`,
    :attr:`platform_min_cosine`).
    """

    leg_length_min: float
    leg_length_max: float
    max_condition_number: float
    base_max_angle: float = math.pi
    platform_max_angle: float = math.pi

    @functools.cached_property
    def base_min_cosine(self) -> float:
        """Return cos(base_max_angle) [-], or -inf for pi (no limit: every cosine passes)."""
        return _min_cosine(self.base_max_angle)

    @functools.cached_property
    def platform_min_cosine(self) -> float:
        """Return cos(platform_max_angle) [-], or -inf for pi (no limit)."""
        return _min_cosine(self.platform_max_angle)

    @classmethod
    def from_parameters(cls, values: Mapping[str, Any]) -> 'OutputLimits':
        """
        Validate the limits: ``leg_length_limits``, ``max_condition_number``, ``joint_limits.*``.

        A missing name takes its default. Raises ``ParameterError`` naming the parameter (the rules
        of :data:`CHECK_PARAMETER_SPECS`, and l_min < l_max).
        """
        spec = _SPECS['leg_length_limits']
        lo, hi = coerce_value(spec, values.get(spec.name, spec.default))
        if not lo < hi:
            raise ParameterError(
                spec.name, f'must satisfy 0 < min < max [m], got [{lo:g}, {hi:g}]'
            )
        rest = [
            coerce_value(spec, values.get(spec.name, spec.default))
            for spec in (
                _SPECS['max_condition_number'],
                _SPECS['joint_limits.base_max_angle'],
                _SPECS['joint_limits.platform_max_angle'],
            )
        ]
        return cls(lo, hi, *rest)


def _min_cosine(max_angle: float) -> float:
    """
    Return the smallest admissible cosine of a joint angle limited to ``max_angle`` [rad].

    ``phi <= max_angle`` is ``cos(phi) >= cos(max_angle)`` on [0, pi]. For ``max_angle = pi``
    every angle passes; -inf keeps a cosine that round-off put below -1 from being refused.
    """
    return -math.inf if max_angle >= math.pi else math.cos(max_angle)


def input_rejections(
    values: np.ndarray, frame_ids: Sequence[Tuple[str, ...]], base_frame: str
) -> Tuple[np.ndarray, List[Optional[SetpointRejected]]]:
    """
    Check N setpoints before the model sees them: (N, 19) ``values`` (R_b, SI) and their frame ids.

    Returns ``(values, rejections)``: the values with normalised quaternions, and per setpoint
    ``None`` (accepted) or the :class:`SetpointRejected` of the first failing check:
    ``wrong_frame`` (a frame id that is neither ``base_frame`` nor empty), ``non_finite`` (a NaN or
    infinity), ``bad_quaternion`` (norm zero or ``| |q| - 1 | > QUATERNION_NORM_TOL``).
    """
    values = np.asarray(values, dtype=float)
    n = values.shape[0]
    q = values[:, 3:7]
    norm = np.sqrt(np.einsum('ij,ij->i', q, q))
    if (
        n <= SMALL_BATCH
        and {f for ids in frame_ids for f in ids} <= {base_frame, ''}
        and all(map(math.isfinite, values.ravel().tolist()))
        and all(abs(x - 1.0) <= QUATERNION_NORM_TOL for x in norm.tolist())
    ):  # small batch, everything passes (the same normalisation as below)
        normalised = values.copy()
        normalised[:, 3:7] /= norm[:, None]
        return normalised, [None] * n
    finite = np.isfinite(values).all(axis=1)
    with np.errstate(invalid='ignore'):
        unit = np.abs(norm - 1.0) <= QUATERNION_NORM_TOL
    frames_ok = {f for ids in frame_ids for f in ids} <= {base_frame, ''}
    out: List[Optional[SetpointRejected]] = [None] * n
    if frames_ok and finite.all() and unit.all():  # fast path: everything passes
        normalised = values.copy()
        normalised[:, 3:7] /= norm[:, None]
        return normalised, out
    for k in range(n):
        wrong = [f for f in frame_ids[k] if f and f != base_frame]
        if wrong:
            out[k] = SetpointRejected(
                REJECT_WRONG_FRAME,
                f"frame_id '{wrong[0]}' is not the base frame '{base_frame}' "
                '(setpoints must be expressed in R_b; no transform is applied)',
            )
        elif not finite[k]:
            start = 0
            for name, w in LAYOUT:
                v = values[k, start:start + w]
                if not np.isfinite(v).all():
                    out[k] = SetpointRejected(
                        REJECT_NON_FINITE, f'{name} {v.tolist()} is not finite'
                    )
                    break
                start += w
        elif not unit[k]:
            out[k] = SetpointRejected(
                REJECT_BAD_QUATERNION,
                f'orientation quaternion (x, y, z, w) {q[k].tolist()} has norm {norm[k]:.6g}; '
                f'a unit quaternion within {QUATERNION_NORM_TOL:g} of norm 1 is required',
            )
    normalised = values.copy()
    ok = finite & unit
    normalised[ok, 3:7] /= norm[ok, None]
    return normalised, out


def check_input(setpoint: Setpoint, base_frame: str) -> Setpoint:
    """
    Check one setpoint (:func:`input_rejections`); return it with a normalised quaternion.

    Raises :class:`SetpointRejected`.
    """
    values, (rejection,) = input_rejections(
        np.asarray([setpoint.values], dtype=float), [setpoint.frame_ids], base_frame
    )
    if rejection is not None:
        raise rejection
    return Setpoint(setpoint.stamp_ns, tuple(values[0].tolist()), setpoint.frame_ids)


def output_rejections(
    lengths: np.ndarray,
    rates: np.ndarray,
    accelerations: np.ndarray,
    forces: np.ndarray,
    condition: np.ndarray,
    base_joint_cosines: np.ndarray,
    platform_joint_cosines: np.ndarray,
    limits: OutputLimits,
) -> List[Optional[SetpointRejected]]:
    """
    Check N model results; return per setpoint ``None`` (publishable) or the first failing check.

    Inputs: (N, 6) lengths [m], rates [m/s], accelerations [m/s^2], forces [N], (N,) condition
    [-], (N, 6) cosines of the base (U) and platform (S) joint angles [-] (the core's
    ``base_joint_cosines``, ``platform_joint_cosines``: no arctangent is needed, a joint angle is
    above its limit exactly when its cosine is below the limit's). Checks in order:
    ``non_finite_output``, ``leg_length_limits``, ``joint_limit`` (an angle above
    ``base_max_angle`` / ``platform_max_angle``; the detail names the leg, the joint and its angle,
    the base joints of legs 1..6 first), ``conditioning``.
    """
    lengths = np.atleast_2d(np.asarray(lengths, dtype=float))
    condition = np.atleast_1d(np.asarray(condition, dtype=float))
    base = np.atleast_2d(np.asarray(base_joint_cosines, dtype=float))
    platform = np.atleast_2d(np.asarray(platform_joint_cosines, dtype=float))
    if lengths.shape[0] <= SMALL_BATCH and _all_outputs_pass(
        lengths, rates, accelerations, forces, condition, base, platform, limits
    ):
        return [None] * lengths.shape[0]
    finite = (
        np.isfinite(lengths).all(1)
        & np.isfinite(np.atleast_2d(rates)).all(1)
        & np.isfinite(np.atleast_2d(accelerations)).all(1)
        & np.isfinite(np.atleast_2d(forces)).all(1)
        & np.isfinite(condition)
        & np.isfinite(base).all(1)
        & np.isfinite(platform).all(1)
    )
    inside = (lengths >= limits.leg_length_min) & (lengths <= limits.leg_length_max)
    base_ok = base >= limits.base_min_cosine
    platform_ok = platform >= limits.platform_min_cosine
    conditioned = condition <= limits.max_condition_number
    out: List[Optional[SetpointRejected]] = [None] * lengths.shape[0]
    if (
        finite.all() and inside.all() and base_ok.all() and platform_ok.all()
        and conditioned.all()
    ):  # fast path: everything passes
        return out
    for k in range(lengths.shape[0]):
        if not finite[k]:
            out[k] = SetpointRejected(
                REJECT_NON_FINITE_OUTPUT,
                'the model returned a non-finite length, rate, acceleration, force, '
                'condition number or joint angle cosine',
            )
        elif not inside[k].all():
            i = int(np.flatnonzero(~inside[k])[0])
            out[k] = SetpointRejected(
                REJECT_LEG_LENGTH_LIMITS,
                f'leg {i + 1} length {lengths[k, i]:.6g} m is outside leg_length_limits '
                f'[{limits.leg_length_min:g}, {limits.leg_length_max:g}] m',
            )
        elif not (base_ok[k].all() and platform_ok[k].all()):
            out[k] = _joint_limit_rejection(
                base[k], platform[k], base_ok[k], platform_ok[k], limits
            )
        elif not conditioned[k]:
            out[k] = SetpointRejected(
                REJECT_CONDITIONING,
                f'inverse Jacobian conditioning {condition[k]:.6g} is above '
                f'max_condition_number {limits.max_condition_number:g} '
                '(pose too close to a singularity)',
            )
    return out


def _joint_limit_rejection(
    base: np.ndarray,
    platform: np.ndarray,
    base_ok: np.ndarray,
    platform_ok: np.ndarray,
    limits: OutputLimits,
) -> SetpointRejected:
    """
    Name the first joint above its limit: the base (U) joints of legs 1..6, then the S ones.

    ``base``, ``platform`` (6,) joint-angle cosines [-], ``*_ok`` (6,) their checks.
    """
    if not base_ok.all():
        i = int(np.flatnonzero(~base_ok)[0])
        cosine, joint, name, limit = base[i], 'base (U)', 'base_max_angle', limits.base_max_angle
    else:
        i = int(np.flatnonzero(~platform_ok)[0])
        cosine, joint, name = platform[i], 'platform (S)', 'platform_max_angle'
        limit = limits.platform_max_angle
    angle = float(angle_from_cosine(cosine))
    return SetpointRejected(
        REJECT_JOINT_LIMIT,
        f'leg {i + 1} {joint} joint angle {angle:.6g} rad ({math.degrees(angle):.4g} deg) is '
        f'above joint_limits.{name} {limit:.6g} rad ({math.degrees(limit):.4g} deg)',
    )


def _all_outputs_pass(
    lengths: np.ndarray,
    rates: np.ndarray,
    accelerations: np.ndarray,
    forces: np.ndarray,
    condition: np.ndarray,
    base: np.ndarray,
    platform: np.ndarray,
    limits: OutputLimits,
) -> bool:
    """Tell in plain Python whether every output check passes (see :data:`SMALL_BATCH`)."""
    lo, hi = limits.leg_length_min, limits.leg_length_max
    values = lengths.ravel().tolist()
    if not all(lo <= x <= hi for x in values):  # False for NaN, and so for infinities
        return False
    bottom = limits.base_min_cosine
    if not all(x >= bottom for x in base.ravel().tolist()):  # False for NaN
        return False
    bottom = limits.platform_min_cosine
    if not all(x >= bottom for x in platform.ravel().tolist()):
        return False
    conditions = condition.tolist()
    if not all(math.isfinite(c) and c <= limits.max_condition_number for c in conditions):
        return False
    for x in (rates, accelerations, forces):
        if not all(map(math.isfinite, np.ravel(x).tolist())):
            return False
    return True


class StampOrder:
    """
    Refuse a stamp equal to (``duplicate_stamp``) or older than (``stamp_backwards``) the last one.

    :meth:`check` raises :class:`SetpointRejected`; :meth:`accept` records a stamp (call it for
    every setpoint that is consumed, published or not, so that a replay of the same stamp is a
    duplicate).
    """

    def __init__(self) -> None:
        self.last_ns: Optional[int] = None

    def check(self, stamp_ns: int) -> None:
        """Raise unless ``stamp_ns`` [ns] is strictly newer than the last accepted stamp."""
        if self.last_ns is None or stamp_ns > self.last_ns:
            return
        if stamp_ns == self.last_ns:
            raise SetpointRejected(
                REJECT_DUPLICATE_STAMP, f'stamp {format_ns(stamp_ns)} was already processed'
            )
        raise SetpointRejected(
            REJECT_STAMP_BACKWARDS,
            f'stamp {format_ns(stamp_ns)} is older than the last setpoint '
            f'{format_ns(self.last_ns)}',
        )

    def accept(self, stamp_ns: int) -> None:
        """Record ``stamp_ns`` as the last accepted stamp."""
        self.last_ns = stamp_ns

    def reset(self) -> None:
        """Forget the last stamp (a new stream: e.g. after a clock jump back in simulation)."""
        self.last_ns = None

"""
Excitation trajectories for parameter identification: a periodic multi-sine in all six DOF.

The platform pose is ``p_C = p_home + x(t)`` and ``R = Rx(alpha) Ry(beta) Rz(gamma)`` (eq. 1, the
Bryan angles of the paper) with the six coordinates
``X = [x, y, z, alpha, beta, gamma]``, each a sum of sines on its own harmonics of the period T::

    X_j(t) = s a_j sum_k w_jk sin(2 pi h_jk t / T + phi_jk),   w_jk = (1 / h_jk) / sum_k (1 / h_jk)

* ``h_jk = j + 1 + 6 k`` (k = 0 .. harmonics - 1): no two DOF share a frequency, so over a whole
  period their motions are orthogonal and the regressor columns of different DOF decorrelate;
* the weights fall as ``1 / h``, a flat velocity spectrum: the high harmonics give acceleration
  without large displacements, the low ones gravity and static load changes;
* the phases ``phi_jk`` are random (seeded), which keeps the crest factor low;
* ``a_j`` (``amplitudes``) bounds ``|X_j|``, ``s`` in (0, 1] is the largest scale (bisection) for
  which every sample keeps the legs inside ``leg_limits`` (less ``margin``), the joint angles
  inside ``joint_limits`` and the conditioning of the inverse Jacobian below ``max_condition``.

The trajectory is periodic (``X(t + T) = X(t)``, every derivative too) and its velocities and
accelerations are analytic: ``v_C = dX_xyz/dt``; with the unit axes ``u1 = e_x``,
``u2 = Rx e_y``, ``u3 = Rx Ry e_z``, ``omega = u1 dalpha + u2 dbeta + u3 dgamma`` and
``domega/dt = u1 d2alpha + u2 d2beta + u3 d2gamma + dalpha dbeta (e_x x u2) + dgamma (dalpha e_x +
dbeta u2) x u3``. A log starts anywhere on the cycle; ramping in from rest is the caller's job.

The condition number of the identification regressor along the trajectory is reported
(:func:`stewart_dynamics.identification.regressor_condition`).
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from stewart_dynamics.identification import regressor_condition, StateArrays
from stewart_dynamics.model.forward_kinematics import homogenised_condition
from stewart_dynamics.model.kinematics import (
    base_joint_angles,
    bryan_angular_motion,
    bryan_quaternions,
    characteristic_length,
    inverse_jacobian,
    inverse_kinematics,
    platform_joint_angles,
    quaternion_to_rotation,
)
from stewart_dynamics.model.parameters import PlatformParameters

__all__ = [
    'HOME_POSITION',
    'DEFAULT_AMPLITUDES',
    'ExcitationTrajectory',
    'multisine_excitation',
]

#: Home position of C in R_b [m] (paper section 8).
HOME_POSITION = (0.0, 0.0, 0.78)
#: Bounds of x, y, z [m] and of alpha, beta, gamma [rad] before scaling.
DEFAULT_AMPLITUDES = (0.08, 0.08, 0.08, 0.3, 0.3, 0.3)


@dataclass(frozen=True)
class ExcitationTrajectory(StateArrays):
    """
    A sampled excitation trajectory, N samples at ``rate``, in R_b, SI units.

    ``time`` (N,) [s]; ``position`` (N, 3) [m]; ``orientation`` (N, 4) (x, y, z, w);
    ``linear_velocity``, ``angular_velocity`` (N, 3) [m/s, rad/s]; ``linear_acceleration``,
    ``angular_acceleration`` (N, 3) [m/s^2, rad/s^2]. The design: ``period`` T [s], ``harmonics``
    (6, K) integers h_jk, ``amplitudes`` (6,) a_j before scaling, ``phases`` (6, K) [rad],
    ``scale`` s. What it reaches: ``leg_range`` (min, max) over all legs [m], ``joint_range``
    (max base, max platform joint angle) [rad], ``max_condition`` the largest homogenised
    conditioning of the inverse Jacobian; ``regressor_condition`` and ``regressor_rank`` the
    condition number and rank of the motor-torque base regressor along the trajectory
    (:func:`~stewart_dynamics.identification.regressor_condition`, with ``params`` as the
    parameter set; None if not asked for).
    """

    time: np.ndarray
    rate: float
    period: float
    harmonics: np.ndarray
    amplitudes: np.ndarray
    phases: np.ndarray
    scale: float
    leg_range: tuple
    joint_range: tuple
    max_condition: float
    regressor_condition: float | None
    regressor_rank: int | None


def _coordinates(t, period, harmonics, weights, phases):
    """Return X, dX/dt, d2X/dt2 (N, 6) of the multi-sine with unit scale."""
    w = 2.0 * math.pi * harmonics / period  # (6, K) rad/s
    arg = w[None] * t[:, None, None] + phases[None]  # (N, 6, K)
    X = (weights * np.sin(arg)).sum(-1)
    dX = (weights * w * np.cos(arg)).sum(-1)
    ddX = -(weights * w**2 * np.sin(arg)).sum(-1)
    return X, dX, ddX


def _pose_and_derivatives(home, X, dX, ddX):
    home = np.asarray(home, dtype=float)
    angles = X[:, 3:] + (home[3:6] if home.size == 6 else 0.0)  # about the home Bryan angles
    p = home[:3] + X[:, :3]
    q = bryan_quaternions(angles[:, 0], angles[:, 1], angles[:, 2])
    omega, alpha = bryan_angular_motion(angles, dX[:, 3:], ddX[:, 3:])
    return p, q, dX[:, :3].copy(), omega, ddX[:, :3].copy(), alpha


def _reach(params, p, q, L_char):
    """Return (min leg, max leg, max base angle, max platform angle, max condition)."""
    R = quaternion_to_rotation(q)
    r_b, lengths, n = inverse_kinematics(params.base_anchors, params.platform_anchors, p, R)
    phi_b = base_joint_angles(n, params.base_joint_axes)
    phi_p = platform_joint_angles(n, R, params.platform_joint_axes)
    cond = homogenised_condition(inverse_jacobian(r_b, n), L_char)
    return lengths.min(), lengths.max(), phi_b.max(), phi_p.max(), cond.max()


def multisine_excitation(
    params: PlatformParameters,
    duration: float = 40.0,
    rate: float = 500.0,
    period: float = 10.0,
    harmonics: int = 4,
    amplitudes=DEFAULT_AMPLITUDES,
    home=None,
    leg_limits=(0.6, 1.1),
    margin: float = 0.02,
    joint_limits=None,
    max_condition: float = 100.0,
    seed: int = 0,
    dofs=(0, 1, 2, 3, 4, 5),
    report_condition: bool = True,
) -> ExcitationTrajectory:
    """
    Build the multi-sine of the module docstring for ``duration`` [s] at ``rate`` [Hz].

    ``params`` gives the geometry and the joint axes. ``amplitudes`` (6,) bound x, y, z [m] and
    alpha, beta, gamma [rad]; ``home`` (3,) [m] is the mean position, or (6,) the position and the
    Bryan angles [rad] the angles oscillate about (default: the home pose of ``params``,
    ``home.position`` and ``home.orientation``); ``leg_limits`` (min, max)
    [m] with ``margin`` [m] inside them; ``joint_limits`` (max base, max platform joint angle)
    [rad] or None; ``max_condition`` bounds the conditioning of the inverse Jacobian. ``dofs``
    selects the moving DOF (the others stay at home; a poor excitation for tests). ``seed`` draws
    the phases. ``report_condition`` computes the regressor's condition number (every fifth
    sample, the efficiency branch of ``params``). Raises ValueError if the home pose itself
    breaks a limit (no scale works).
    The trajectory is sampled at ``t = k / rate``, k = 0 .. N-1, ``N = round(duration rate)``.
    """
    if home is None:
        home = np.concatenate([params.home_position, params.home_orientation])
    if not (duration > 0 and rate > 0 and period > 0 and harmonics >= 1):
        raise ValueError('duration, rate, period and harmonics must be positive')
    amplitudes = np.asarray(amplitudes, dtype=float)
    if amplitudes.shape != (6,) or not (amplitudes >= 0).all():
        raise ValueError(f'amplitudes must be 6 non-negative numbers, got {amplitudes}')
    mask = np.zeros(6)
    mask[list(dofs)] = 1.0
    h = (np.arange(6)[:, None] + 1 + 6 * np.arange(harmonics)[None, :]).astype(float)
    weights = (1.0 / h) / (1.0 / h).sum(axis=1, keepdims=True) * (amplitudes * mask)[:, None]
    rng = np.random.default_rng(seed)
    phases = rng.uniform(0.0, 2.0 * math.pi, h.shape)
    t = np.arange(int(round(duration * rate))) / rate
    X, dX, ddX = _coordinates(t, period, h, weights, phases)
    L_char = characteristic_length(params.platform_anchors)
    lo, hi = leg_limits[0] + margin, leg_limits[1] - margin

    def admissible(s):
        p, q, *_ = _pose_and_derivatives(home, s * X, s * dX, s * ddX)
        try:
            lmin, lmax, pb, pp, cond = _reach(params, p, q, L_char)
        except ValueError:
            return False, None
        ok = lo <= lmin and lmax <= hi and cond <= max_condition
        if joint_limits is not None:
            ok = ok and pb <= joint_limits[0] and pp <= joint_limits[1]
        return ok, (lmin, lmax, pb, pp, cond)

    # The scale is found on a coarse grid of the cycle (every 10 ms), then checked on all samples.
    step = max(1, int(rate / 100))
    X_c, dX_c, ddX_c = X[::step], dX[::step], ddX[::step]

    def admissible_coarse(s):
        p, q, *_ = _pose_and_derivatives(home, s * X_c, s * dX_c, s * ddX_c)
        try:
            lmin, lmax, pb, pp, cond = _reach(params, p, q, L_char)
        except ValueError:
            return False
        ok = lo <= lmin and lmax <= hi and cond <= max_condition
        return ok and (joint_limits is None or (pb <= joint_limits[0] and pp <= joint_limits[1]))

    if not admissible_coarse(0.0):
        raise ValueError('the home pose itself breaks the leg, joint or conditioning limits')
    s_lo, s_hi = 0.0, 1.0
    if admissible_coarse(1.0):
        s_lo = 1.0
    else:
        for _ in range(40):
            mid = 0.5 * (s_lo + s_hi)
            s_lo, s_hi = (mid, s_hi) if admissible_coarse(mid) else (s_lo, mid)
    scale = s_lo
    while True:
        ok, reach = admissible(scale)
        if ok:
            break
        scale *= 0.99
    p, q, v, w, a, al = _pose_and_derivatives(home, scale * X, scale * dX, scale * ddX)
    cond = rank = None
    if report_condition:
        cond, rank = regressor_condition(params, (p, q, v, w, a, al))
    return ExcitationTrajectory(
        time=t,
        position=p,
        orientation=q,
        linear_velocity=v,
        angular_velocity=w,
        linear_acceleration=a,
        angular_acceleration=al,
        rate=float(rate),
        period=float(period),
        harmonics=h.astype(int),
        amplitudes=amplitudes * mask,
        phases=phases,
        scale=float(scale),
        leg_range=(float(reach[0]), float(reach[1])),
        joint_range=(float(reach[2]), float(reach[3])),
        max_condition=float(reach[4]),
        regressor_condition=cond,
        regressor_rank=rank,
    )

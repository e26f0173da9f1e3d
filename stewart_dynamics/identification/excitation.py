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
    'home_pose',
    'DEFAULT_AMPLITUDES',
    'ExcitationTrajectory',
    'LIMIT_NAMES',
    'multisine_excitation',
    'optimize_excitation',
    'OptimizedExcitation',
]

#: Leg-length range [m] of the excitation when the caller gives none (the node's default).
DEFAULT_LEG_LIMITS = (0.6, 1.1)
#: The limits that can bound the scale, and what each one is (``ExcitationTrajectory.limited_by``).
LIMIT_NAMES = {
    'legs': 'the leg-length limits less the margin',
    'joints': 'the joint-angle limits',
    'condition': 'the conditioning bound',
    'leg_speed': 'the leg-speed bound',
    'motor_torque': 'the motor-torque bound',
}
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
    ``scale`` s; ``limited_by`` the limits that stop a larger scale (keys of
    :data:`LIMIT_NAMES`; empty at the full scale). What it reaches: ``leg_range`` (min, max)
    over all legs [m], ``joint_range`` (max base, max platform joint angle) [rad],
    ``max_condition`` the largest homogenised conditioning of the inverse Jacobian;
    ``regressor_condition`` and ``regressor_rank`` the condition number and rank of the
    motor-torque base regressor along the trajectory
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
    limited_by: tuple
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


def home_pose(params, leg_limits=DEFAULT_LEG_LIMITS) -> np.ndarray:
    """
    Return the machine's home pose (6,): C in R_b [m] and the Bryan angles [rad] of R_p.

    The parameter set's own home pose (``home_position``, ``home_orientation``: the file's
    ``home.position`` and ``home.orientation``). A set without one (an object with anchors only)
    gets the pose at zero orientation above the centroid of the base anchors, offset by that of
    the platform anchors, at which the mean leg length is the middle of ``leg_limits`` (min,
    max) [m] (bisection on the height). The one place the excitation and the identification's
    advice take the home from.
    """
    own = getattr(params, 'home_position', None)
    if own is not None:
        angles = getattr(params, 'home_orientation', None)
        angles = np.zeros(3) if angles is None else np.asarray(angles, dtype=float)
        return np.concatenate([np.asarray(own, dtype=float), angles])
    A, b = params.base_anchors, params.platform_anchors
    xy = A.mean(axis=0)[:2] - b.mean(axis=0)[:2]
    xy[np.abs(xy) < 1e-12 * characteristic_length(b)] = 0.0  # round-off of symmetric anchors
    target = 0.5 * (leg_limits[0] + leg_limits[1])
    R = np.eye(3)[None]

    def mean_length(z):
        p = np.array([[xy[0], xy[1], z]])
        return float(inverse_kinematics(A, b, p, R)[1].mean())

    lo = float(max(A[:, 2].max(), 0.0) - b[:, 2].min()) + 1e-9
    hi = lo + 2.0 * leg_limits[1] + 1.0
    if mean_length(lo) > target:
        raise ValueError(f'no pose at zero orientation above the base has a mean leg length of '
                         f'{target:g} m (the middle of the leg-length limits)')
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if mean_length(mid) < target else (lo, mid)
    return np.array([xy[0], xy[1], 0.5 * (lo + hi), 0.0, 0.0, 0.0])


def _envelope(t, duration, ramp):
    """Return the ramp envelope e, de/dt, d2e/dt2 (N,): quintic in ``ramp`` [s] at both ends."""
    e, de, dde = np.ones_like(t), np.zeros_like(t), np.zeros_like(t)
    if ramp <= 0.0:
        return e, de, dde
    for tau, sign in (((t / ramp), 1.0), (((duration - t) / ramp), -1.0)):
        m = tau < 1.0
        x = np.clip(tau[m], 0.0, 1.0)
        e[m] *= 10 * x**3 - 15 * x**4 + 6 * x**5
        de[m] = sign * (30 * x**2 - 60 * x**3 + 30 * x**4) / ramp
        dde[m] = (60 * x - 180 * x**2 + 120 * x**3) / ramp**2
    return e, de, dde


def multisine_excitation(
    params: PlatformParameters,
    duration: float = 40.0,
    rate: float = 500.0,
    period: float = 10.0,
    harmonics: int = 4,
    amplitudes=DEFAULT_AMPLITUDES,
    home=None,
    leg_limits=DEFAULT_LEG_LIMITS,
    margin: float = 0.02,
    joint_limits=None,
    max_condition: float = 100.0,
    seed: int = 0,
    dofs=(0, 1, 2, 3, 4, 5),
    report_condition: bool = True,
    phases=None,
    ramp: float = 0.0,
    max_leg_speed: float | None = None,
    max_motor_torque: float | None = None,
) -> ExcitationTrajectory:
    """
    Build the multi-sine of the module docstring for ``duration`` [s] at ``rate`` [Hz].

    ``params`` gives the geometry and the joint axes. ``amplitudes`` (6,) bound x, y, z [m] and
    alpha, beta, gamma [rad]; ``home`` (3,) [m] is the mean position in R_b, or (6,) the
    position and the Bryan angles [rad] the angles oscillate about (None: :func:`home_pose` of
    ``params``, the machine's own: its file's ``home.position`` and ``home.orientation``);
    ``leg_limits`` (min, max) [m] with ``margin`` [m] inside them; ``joint_limits`` (max base,
    max platform joint angle) [rad] or None; ``max_condition`` bounds the conditioning of the
    inverse Jacobian; ``max_leg_speed`` [m/s] and ``max_motor_torque`` [N m] (None: unbounded)
    bound ``|dl/dt|`` and ``|tau_m|`` of the model ``params`` along the motion. ``dofs`` selects
    the moving DOF (the others stay at home; a poor excitation for tests). ``seed`` draws the
    phases, ``phases`` (6, harmonics) [rad] gives them instead. ``ramp`` [s] > 0 multiplies the
    coordinates by a quintic envelope from 0 to 1 over the first ``ramp`` seconds and back over
    the last, so the log starts and ends at rest at home (the motion is then not periodic).
    ``report_condition`` computes the regressor's condition number (every fifth sample, the
    efficiency branch of ``params``). Raises ValueError if the home pose itself breaks a limit
    (no scale works).

    The trajectory is sampled at ``t = k / rate``, k = 0 .. N-1, ``N = round(duration rate)``.
    """
    if not (duration > 0 and rate > 0 and period > 0 and harmonics >= 1):
        raise ValueError('duration, rate, period and harmonics must be positive')
    if home is None:
        home = home_pose(params, leg_limits)
    amplitudes = np.asarray(amplitudes, dtype=float)
    if amplitudes.shape != (6,) or not (amplitudes >= 0).all():
        raise ValueError(f'amplitudes must be 6 non-negative numbers, got {amplitudes}')
    mask = np.zeros(6)
    mask[list(dofs)] = 1.0
    h = (np.arange(6)[:, None] + 1 + 6 * np.arange(harmonics)[None, :]).astype(float)
    weights = (1.0 / h) / (1.0 / h).sum(axis=1, keepdims=True) * (amplitudes * mask)[:, None]
    if phases is None:
        rng = np.random.default_rng(seed)
        phases = rng.uniform(0.0, 2.0 * math.pi, h.shape)
    phases = np.asarray(phases, dtype=float)
    if phases.shape != h.shape:
        raise ValueError(f'phases must have shape {h.shape}, got {phases.shape}')
    t = np.arange(int(round(duration * rate))) / rate
    X, dX, ddX = _coordinates(t, period, h, weights, phases)
    if ramp > 0.0:
        if 2.0 * ramp > duration:
            raise ValueError(f'the ramps ({ramp:g} s in and out) are longer than the log '
                             f'({duration:g} s)')
        e, de, dde = (x[:, None] for x in _envelope(t, (t.size - 1) / rate, ramp))
        X, dX, ddX = e * X, e * dX + de * X, e * ddX + 2.0 * de * dX + dde * X
    L_char = characteristic_length(params.platform_anchors)
    lo, hi = leg_limits[0] + margin, leg_limits[1] - margin
    model = None
    if max_leg_speed is not None or max_motor_torque is not None:
        from stewart_dynamics.model.model import PlatformModel
        model = PlatformModel(params, backend='numpy')

    def broken(s, Xs, dXs, ddXs):
        """Return the limits scale ``s`` breaks (keys of :data:`LIMIT_NAMES`) and the reach."""
        pose = _pose_and_derivatives(home, s * Xs, s * dXs, s * ddXs)
        try:
            reach = _reach(params, pose[0], pose[1], L_char)
        except ValueError:
            return ('legs',), None
        lmin, lmax, pb, pp, cond = reach
        out = []
        if not (lo <= lmin and lmax <= hi):
            out.append('legs')
        if joint_limits is not None and not (pb <= joint_limits[0] and pp <= joint_limits[1]):
            out.append('joints')
        if not cond <= max_condition:
            out.append('condition')
        if model is not None:
            dyn = model.inverse_dynamics(*pose)
            if max_leg_speed is not None and not float(np.abs(dyn.rates).max()) <= max_leg_speed:
                out.append('leg_speed')
            if (max_motor_torque is not None
                    and not float(np.abs(dyn.motor_torques).max()) <= max_motor_torque):
                out.append('motor_torque')
        return tuple(out), reach

    def check(s, Xs, dXs, ddXs):
        bad, reach = broken(s, Xs, dXs, ddXs)
        return not bad, reach

    # The scale is found on a coarse grid of the cycle (every 10 ms), then checked on all samples.
    step = max(1, int(rate / 100))
    coarse = (X[::step], dX[::step], ddX[::step])
    if not check(0.0, *coarse)[0]:
        raise ValueError('the home pose itself breaks the leg, joint or conditioning limits')
    s_lo, s_hi = 0.0, 1.0
    if check(1.0, *coarse)[0]:
        s_lo = 1.0
    else:
        for _ in range(40):
            mid = 0.5 * (s_lo + s_hi)
            s_lo, s_hi = (mid, s_hi) if check(mid, *coarse)[0] else (s_lo, mid)
    scale = s_lo
    while True:
        ok, reach = check(scale, X, dX, ddX)
        if ok:
            break
        scale *= 0.99
    # What stops a larger scale: the limits 2 % more would break (none at the full scale).
    limited_by = () if scale >= 1.0 else broken(min(1.0, 1.02 * scale), X, dX, ddX)[0]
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
        limited_by=limited_by,
        leg_range=(float(reach[0]), float(reach[1])),
        joint_range=(float(reach[2]), float(reach[3])),
        max_condition=float(reach[4]),
        regressor_condition=cond,
        regressor_rank=rank,
    )


@dataclass(frozen=True)
class OptimizedExcitation:
    """
    What :func:`optimize_excitation` found.

    ``trajectory`` the optimised :class:`ExcitationTrajectory` (full duration and rate);
    ``initial_condition`` the regressor condition number of the seeded design it started from
    and ``condition`` that of the optimised one, both on one period at ``design_rate``;
    ``evaluations`` the designs tried.
    """

    trajectory: ExcitationTrajectory
    initial_condition: float
    condition: float
    evaluations: int


def optimize_excitation(
    params: PlatformParameters,
    duration: float = 40.0,
    rate: float = 500.0,
    period: float = 10.0,
    harmonics: int = 4,
    amplitudes=DEFAULT_AMPLITUDES,
    seed: int = 0,
    iterations: int = 60,
    design_rate: float = 50.0,
    ramp: float = 2.0,
    **limits,
) -> OptimizedExcitation:
    """
    Choose the multi-sine's phases and per-DOF amplitudes that minimise the regressor's condition.

    A seeded local search (as BIRDy and FloBaRoID do for serial robots, here derivative-free):
    from the design of ``seed``, each of ``iterations`` steps redraws the phases of one DOF
    (or, every other step, perturbs them by 0.5 rad) and multiplies its amplitude by a factor
    in [0.7, 1.4] (at most twice ``amplitudes``; the scale then keeps the limits); a step is
    kept if the condition number of the motor-torque base regressor (column-equilibrated,
    :func:`regressor_condition`) over one period at ``design_rate`` [Hz] falls. Every design
    is scaled into ``limits`` (:func:`multisine_excitation`: ``leg_limits``, ``margin``,
    ``joint_limits``, ``max_condition``, ``max_leg_speed``, ``max_motor_torque``, ``home``)
    around the machine's home (:func:`home_pose` unless ``home`` is given). The result is the
    best design at the full ``duration`` and ``rate`` with ``ramp`` [s] in and out.
    """
    rng = np.random.default_rng(seed)
    base_amp = np.asarray(amplitudes, dtype=float)
    phases = np.random.default_rng(seed).uniform(0.0, 2.0 * math.pi, (6, harmonics))
    factor = np.ones(6)

    def cost(ph, f):
        tr = multisine_excitation(params, duration=period, rate=design_rate, period=period,
                                  harmonics=harmonics, amplitudes=base_amp * f, phases=ph,
                                  **limits)
        return tr.regressor_condition if tr.regressor_rank is not None else math.inf

    best = initial = cost(phases, factor)
    for k in range(iterations):
        j = int(rng.integers(6))
        ph, f = phases.copy(), factor.copy()
        if k % 2:
            ph[j] = rng.uniform(0.0, 2.0 * math.pi, harmonics)
        else:
            ph[j] = ph[j] + rng.normal(0.0, 0.5, harmonics)
        f[j] = min(2.0, f[j] * rng.uniform(0.7, 1.4))
        c = cost(ph, f)
        if c < best:
            best, phases, factor = c, ph, f
    trajectory = multisine_excitation(params, duration=duration, rate=rate, period=period,
                                      harmonics=harmonics, amplitudes=base_amp * factor,
                                      phases=phases, ramp=ramp, **limits)
    return OptimizedExcitation(trajectory=trajectory, initial_condition=float(initial),
                               condition=float(best), evaluations=iterations + 1)

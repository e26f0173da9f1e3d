"""
Identification of the inertial and friction parameters from a log of the machine moving (issue 12).

The inverse dynamic model is linear in its inertial and friction parameters
(:mod:`stewart_dynamics.core.regressor`): ``tau_m = Y_tau(state) phi`` per motor, or
``Gamma = Y_F(state) phi`` per leg. The geometry and the drive's kinematic constants (lead, gear
ratio, efficiency, zero length, torque constant, smoothing speed) are those of START, the parameter
set the caller gives, and are taken as known. From a log at a fixed rate:

1. leg lengths from the motor angles, ``l = zero_length + r theta_m`` (known drive kinematics);
2. the platform pose of every sample by forward kinematics, warm started along the log
   (:func:`stewart_dynamics.core.forward_kinematics.solve_forward_kinematics_series`); samples
   where it does not converge or the pose is singular are refused and reported;
3. the twist and acceleration by a Savitzky-Golay differentiator (zero phase, :func:`savgol`, with
   weights computed on a scaled abscissa) on the pose series:
   ``v_C = dp/dt``, ``a_C = d2p/dt2``, ``omega = 2 vec(dq/dt q^*)``,
   ``alpha = 2 vec(d2q/dt2 q^*)``;
   the window spans ``window_seconds`` (default 0.1 s, so ``round(0.1 rate)`` samples, odd) with a
   polynomial of order 6; half a window at each end of every run of valid samples is dropped;
4. the regressor of every sample, stacked (6 N rows, one per motor and sample);
5. the base parameters: QR with column pivoting of the stacked regressor, its columns scaled by
   the plausible size of each parameter (``regressor.parameter_scales``), gives the rank
   (tolerance :data:`BASE_RANK_TOL` on ``|R_kk| / |R_00|``); the base parameters are the first
   independent columns in the order of the parameter vector, each with the combination of
   dependent parameters it absorbs (:class:`BaseParameters`); the condition number is that of the
   equilibrated base regressor;
6. least squares on the base parameters, first unweighted, then weighted per motor by the inverse
   of that motor's residual standard deviation; the covariance ``s^2 (A^t A)^-1`` gives the
   standard deviation of each estimate. A base parameter whose standard deviation exceeds
   :data:`DETERMINED_RATIO` (10) times its plausible size is not determined by the log and is
   held at START's value; if START is within one plausible size of the truth, this biases the
   estimates correlated with it by at most about a tenth of their standard deviation. For motor
   torques the efficiency branch (``/ eta`` where the motor drives the load, ``* eta`` where it
   is back-driven) depends on the sign of ``F_load dl/dt``, which depends on the parameters: it
   is taken from START, then from each new estimate, until it no longer changes. The log is
   reported poorly excited when its rank is below the structural rank, its condition number
   above :data:`POOR_EXCITATION_CONDITION` or a platform or drive base parameter has a standard
   deviation above :data:`POORLY_DETERMINED_RATIO` (1) times its plausible size;
7. a physically consistent parameter set that reproduces the estimate: a bounded nonlinear least
   squares on the model's own parameters (masses > 0, principal moments from non-negative second
   moments, so positive and satisfying the triangle inequality, CoM distances, ``k``, friction and
   rotor inertia >= 0), minimising the whitened distance of its base parameters to the estimate
   plus small pulls to START that only decide what the log does not: the directions the base
   parameters do not see stay at START, and the parameters grouped into another one (the
   dependent ones) and the undetermined base parameters are held at START more firmly than the
   base ones that absorb them.

``docs/identification.md`` describes the method and the figures of the synthetic tests.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
import math
import time

import numpy as np
from scipy import linalg, ndimage, optimize

from stewart_dynamics.core import drive, regressor
from stewart_dynamics.core.forward_kinematics import (
    FK_MAX_CONDITION,
    ForwardKinematicsSolution,
    quaternion_multiply,
    rotation_vector_to_quaternion,
    solve_forward_kinematics_series,
)
from stewart_dynamics.core.kinematics import MIN_LEG_LENGTH
from stewart_dynamics.core.parameters import PlatformParameters

__all__ = [
    'BASE_RANK_TOL',
    'POOR_EXCITATION_CONDITION',
    'DETERMINED_RATIO',
    'POORLY_DETERMINED_RATIO',
    'DEFAULT_WINDOW_SECONDS',
    'DEFAULT_POLYORDER',
    'savgol_window',
    'savgol_coefficients',
    'savgol',
    'LogStates',
    'states_from_lengths',
    'BaseParameters',
    'base_parameters',
    'structural_base_parameters',
    'IdentificationResult',
    'identify_states',
    'identify_motor_log',
    'identify_force_log',
    'consistent_parameters',
    'regressor_condition',
]

#: Rank tolerance of the base parameters on ``|R_kk| / |R_00|`` of the column-equilibrated
#: regressor: structural dependencies give round-off (~1e-15), anything the motion excites at
#: all is far above.
BASE_RANK_TOL = 1e-8
#: Condition number of the column-equilibrated base regressor above which a log is reported as
#: poorly excited. The default multi-sine (:mod:`stewart_dynamics.tools.excitation`) gives about
#: 50; the same motion at a tenth of its amplitude about 600.
POOR_EXCITATION_CONDITION = 200.0
#: A base parameter whose standard deviation exceeds this many times its plausible size is not
#: determined by the log and is held at START's value (an unexcited direction with noisy encoders
#: has hundreds; the weakest leg parameters of a good excitation a few).
DETERMINED_RATIO = 10.0
#: A platform or drive base parameter whose standard deviation exceeds this many times its
#: plausible size makes the log poorly excited.
POORLY_DETERMINED_RATIO = 1.0
#: Span of the Savitzky-Golay window [s]; the window in samples follows from the rate.
DEFAULT_WINDOW_SECONDS = 0.1
#: Polynomial order of the Savitzky-Golay differentiator.
DEFAULT_POLYORDER = 6


def savgol_window(rate: float, window_seconds: float = DEFAULT_WINDOW_SECONDS,
                  polyorder: int = DEFAULT_POLYORDER) -> int:
    """
    Return the Savitzky-Golay window in samples: ``round(window_seconds rate)``, odd.

    At least ``polyorder + 3`` (a window that fits the polynomial with two degrees of freedom to
    spare). ``rate`` [Hz] > 0, ``window_seconds`` [s] > 0.
    """
    if not (rate > 0 and window_seconds > 0):
        raise ValueError(f'rate and window_seconds must be > 0, got {rate}, {window_seconds}')
    w = max(int(round(window_seconds * rate)), polyorder + 3)
    return w if w % 2 else w + 1


def savgol_coefficients(window: int, polyorder: int, deriv: int = 0,
                        delta: float = 1.0) -> np.ndarray:
    """
    Return the Savitzky-Golay weights (window,) of the ``deriv``-th derivative at the centre.

    The least-squares polynomial of order ``polyorder`` through ``window`` (odd) samples
    ``k = -h .. h`` spaced ``delta`` [s], evaluated at ``k = 0``: ``y_d(t) = sum_k c_k y(t + k
    delta)`` (correlation order). The abscissa is scaled to ``[-1, 1]`` before the fit, so the
    Vandermonde matrix stays well conditioned: ``scipy.signal.savgol_coeffs`` fits on the raw
    integers, whose conditioning grows as ``h^polyorder`` (scipy issue 20825); at window 101,
    order 6 its second-derivative weights sum to 2e-3 instead of 0, which turns a 0.78 m mean
    position into a 1.5e-3 m/s^2 acceleration offset. Here they sum to 0 within 1e-12 of their
    size.
    """
    if window % 2 != 1 or window <= polyorder:
        raise ValueError(f'window must be odd and longer than polyorder, got {window}')
    h = window // 2
    x = np.arange(-h, h + 1) / h
    V = np.vander(x, polyorder + 1, increasing=True)
    fit = np.linalg.pinv(V)  # (polyorder + 1, window): polynomial coefficients of the data
    if deriv > polyorder:
        return np.zeros(window)
    return math.factorial(deriv) * fit[deriv] / (h * delta) ** deriv


def savgol(x: np.ndarray, window: int, polyorder: int, deriv: int = 0,
           delta: float = 1.0) -> np.ndarray:
    """
    Savitzky-Golay smoothing or differentiation of ``x`` (N, ...) along axis 0 (zero phase).

    Weights from :func:`savgol_coefficients`. The first ``h = window // 2`` and last ``h`` rows
    are computed with mirrored data and are not reliable: the callers drop them. The mean of the
    series is taken out before and put back after smoothing, so that a large offset (a position
    near 0.8 m) does not cost precision.
    """
    x = np.asarray(x, dtype=float)
    mean = x.mean(axis=0)
    c = savgol_coefficients(window, polyorder, deriv, delta)
    out = ndimage.correlate1d(x - mean, c, axis=0, mode='mirror')
    return out + mean if deriv == 0 else out


def _cutoff_hz(rate: float, window: int, polyorder: int) -> float:
    """Return the -3 dB frequency of the smoother, ``(p + 1) / (3.2 h - 4.6) rate`` (Schafer)."""
    h = window // 2
    return float(min(0.5, (polyorder + 1) / max(3.2 * h - 4.6, 1.0)) * rate)


@dataclass(frozen=True)
class LogStates:
    """
    Platform states of a log from its leg lengths, N samples (all arrays batch first, R_b, SI).

    ``position`` (N, 3) [m], ``orientation`` (N, 4) (x, y, z, w), ``linear_velocity``,
    ``angular_velocity`` (N, 3) [m/s, rad/s], ``linear_acceleration``, ``angular_acceleration``
    (N, 3) [m/s^2, rad/s^2], smoothed and differentiated by Savitzky-Golay; ``valid`` (N,) bool:
    the samples whose derivatives are trustworthy (forward kinematics converged, at least half a
    window from the end of a run of converged samples); the other rows are zero. ``fk`` is the
    forward-kinematics solution (the refusals and their reasons), ``window`` the Savitzky-Golay
    window [samples], ``window_seconds`` = window / rate, ``polyorder`` its order, ``cutoff_hz``
    the -3 dB frequency of its smoothing.
    """

    position: np.ndarray
    orientation: np.ndarray
    linear_velocity: np.ndarray
    angular_velocity: np.ndarray
    linear_acceleration: np.ndarray
    angular_acceleration: np.ndarray
    valid: np.ndarray
    fk: ForwardKinematicsSolution
    rate: float
    window: int
    window_seconds: float
    polyorder: int
    cutoff_hz: float

    def state(self, rows=slice(None)):
        """Return the six state arrays (``inverse_dynamics`` order) of the selected rows."""
        return (self.position[rows], self.orientation[rows], self.linear_velocity[rows],
                self.angular_velocity[rows], self.linear_acceleration[rows],
                self.angular_acceleration[rows])


def _runs(mask: np.ndarray):
    """Yield (start, stop) of the runs of True in a 1-D bool array."""
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1))


def _initial_pose(params: PlatformParameters, lengths: np.ndarray):
    """
    Return a level pose above the anchors' centroids whose mean squared leg is the first sample's.

    With ``d_xy`` the horizontal anchor offsets at that pose, the height above the anchors is
    ``sqrt(mean(L^2) - mean(|d_xy|^2))``: the assembly mode with the platform above the base.
    """
    A, b = params.base_anchors, params.platform_anchors
    c = A.mean(0) - b.mean(0)
    d = (b + c - A)[:, :2]
    z2 = np.mean(lengths[0] ** 2) - np.mean(np.sum(d**2, axis=1))
    height = math.sqrt(z2) if z2 > 0 else float(np.mean(lengths[0]))
    return (np.array([c[0], c[1], A[:, 2].mean() - b[:, 2].mean() + height]),
            np.array([0.0, 0.0, 0.0, 1.0]))


def states_from_lengths(
    params: PlatformParameters,
    lengths,
    rate: float,
    window_seconds: float = DEFAULT_WINDOW_SECONDS,
    polyorder: int = DEFAULT_POLYORDER,
    initial_pose=None,
    max_condition: float = FK_MAX_CONDITION,
) -> LogStates:
    """
    Forward kinematics and Savitzky-Golay derivatives of a log of leg lengths (N, 6) [m].

    ``rate`` [Hz] is the log's fixed sample rate; ``initial_pose`` ``(position (3,), quaternion
    (4,))`` the guess for the first sample (default: a level pose above the anchors that matches
    the mean leg length). The pose series is made sign-continuous (``q_k . q_k-1 >= 0``) before it
    is differentiated; the smoothed quaternion is renormalised. A sample with a non-finite or
    non-positive length is refused like one the forward kinematics cannot solve (``fk.reason``
    says which). See :class:`LogStates`.
    """
    L = np.array(lengths, dtype=float)
    if L.ndim != 2 or L.shape[1] != 6 or L.shape[0] < 1:
        raise ValueError(f'lengths must have shape (N, 6), got {L.shape}')
    window = savgol_window(rate, window_seconds, polyorder)
    bad = ~(np.isfinite(L).all(axis=1) & (L > MIN_LEG_LENGTH).all(axis=1))
    if bad.all():
        raise ValueError('no sample of lengths is finite and positive')
    if bad.any():  # refused below; the nearest good sample keeps the warm start going
        good = np.flatnonzero(~bad)
        nearest = good[np.clip(np.searchsorted(good, np.arange(L.shape[0])), 0, good.size - 1)]
        L[bad] = L[nearest[bad]]
    p0, q0 = initial_pose if initial_pose is not None else _initial_pose(params, L)
    L_char = float(np.sqrt(np.mean(np.sum(params.platform_anchors**2, axis=1))))
    fk = solve_forward_kinematics_series(params.base_anchors, params.platform_anchors, L_char, L,
                                         p0, q0, max_condition=max_condition)
    if bad.any():
        reason = fk.reason.copy()
        reason[bad] = 'non-finite or non-positive leg length'
        fk = dataclasses.replace(fk, converged=fk.converged & ~bad, reason=reason)
    n = L.shape[0]
    widths = (('p', 3), ('q', 4), ('v', 3), ('w', 3), ('a', 3), ('al', 3))
    out = {k: np.zeros((n, w)) for k, w in widths}
    out['q'][:, 3] = 1.0
    valid = np.zeros(n, dtype=bool)
    h = window // 2
    dt = 1.0 / rate
    for start, stop in _runs(fk.converged):
        if stop - start < window + 2 * h:
            continue
        p = fk.positions[start:stop]
        q = fk.orientations[start:stop].copy()
        flip = np.cumprod(np.where(np.sum(q[1:] * q[:-1], axis=1) < 0.0, -1.0, 1.0))
        q[1:] *= flip[:, None]

        def sg(x, d):
            return savgol(x, window, polyorder, d, dt)
        q_s = sg(q, 0)
        q_s /= np.linalg.norm(q_s, axis=1, keepdims=True)
        q_conj = q_s * np.array([-1.0, -1.0, -1.0, 1.0])
        rows = slice(start, stop)
        out['p'][rows] = sg(p, 0)
        out['v'][rows] = sg(p, 1)
        out['a'][rows] = sg(p, 2)
        out['q'][rows] = np.where(q_s[:, 3:] < 0.0, -q_s, q_s)
        out['w'][rows] = 2.0 * quaternion_multiply(sg(q, 1), q_conj)[:, :3]
        out['al'][rows] = 2.0 * quaternion_multiply(sg(q, 2), q_conj)[:, :3]
        valid[start + h:stop - h] = True
    return LogStates(
        position=out['p'], orientation=out['q'], linear_velocity=out['v'],
        angular_velocity=out['w'], linear_acceleration=out['a'], angular_acceleration=out['al'],
        valid=valid, fk=fk, rate=float(rate), window=window, window_seconds=window / rate,
        polyorder=polyorder, cutoff_hz=_cutoff_hz(rate, window, polyorder),
    )


@dataclass(frozen=True)
class BaseParameters:
    """
    The base parameters of a stacked regressor: the combinations of ``phi`` it determines.

    ``names`` (P,) the parameter names; ``independent`` (r,) the indices of the base parameters'
    representatives (the first independent columns in parameter order), ``dependent`` (P - r,)
    the others; ``beta`` (r, P - r) with ``Y[:, dependent] = Y[:, independent] beta``, so
    ``Y phi = Y[:, independent] phi_b`` with ``phi_b = phi[independent] + beta phi[dependent]``;
    ``labels`` (r,) each base parameter written out, e.g. ``platform.m + 6 piston.M``;
    ``rank`` r; ``tolerance`` the rank tolerance on ``|R_kk| / |R_00|``; ``r_diagonal`` (P,) those
    ratios in pivot order, ``pivots`` (P,) the pivot order; ``condition`` the 2-norm condition
    number of the column-equilibrated base regressor; ``column_norms`` (P,) the norms used.
    """

    names: tuple
    independent: np.ndarray
    dependent: np.ndarray
    beta: np.ndarray
    labels: tuple
    rank: int
    tolerance: float
    r_diagonal: np.ndarray
    pivots: np.ndarray
    condition: float
    column_norms: np.ndarray

    def base_vector(self, phi: np.ndarray) -> np.ndarray:
        """Return ``phi_b = phi[independent] + beta phi[dependent]`` (r,) from ``phi`` (P,)."""
        phi = np.asarray(phi, dtype=float)
        return phi[self.independent] + self.beta @ phi[self.dependent]

    def full_vector(self, phi_b: np.ndarray, phi_ref: np.ndarray) -> np.ndarray:
        """Return a ``phi`` (P,) of base parameters ``phi_b``, dependent ones from ``phi_ref``."""
        phi = np.array(phi_ref, dtype=float)
        phi[self.independent] = np.asarray(phi_b) - self.beta @ phi[self.dependent]
        return phi


def _label(names, i, dep, coeffs) -> str:
    text = names[i]
    for d, c in zip(dep, coeffs):
        if c == 0.0:
            continue
        sign = '-' if c < 0 else '+'
        mag = f'{abs(c):.6g}'
        text += f' {sign} {names[d]}' if mag == '1' else f' {sign} {mag} {names[d]}'
    return text


def base_parameters(Y, names, scales=None, tol: float = BASE_RANK_TOL) -> BaseParameters:
    """
    Find the base parameters of a stacked regressor ``Y`` (M, P) by QR with column pivoting.

    The units of the parameters differ, so the columns are scaled first: by ``scales`` (P,) when
    given, the plausible size of each parameter (:func:`~stewart_dynamics.core.regressor.
    parameter_scales`), which makes each column the output change of a plausible parameter
    change, so that a column the motion leaves at round-off or noise level stays small; else by
    the inverse of the column norms (equilibration). The pivoted QR ``Y_s Pi = Q R`` gives the
    rank r (``|R_kk| > tol |R_00|``). Since ``Y_s`` and ``C = R Pi^t`` have the same column
    dependencies, the representatives are chosen on the small ``C``: the first columns in
    parameter order that raise the rank; ``beta`` solves ``C_I beta_s = C_D`` and is scaled back
    (entries below 1e-9 of the scaled problem are zeros of round-off and set to 0). ``condition``
    is that of the equilibrated representative columns. ``names`` (P,) label the columns.
    """
    Y = np.asarray(Y, dtype=float)
    if Y.ndim != 2 or Y.shape[1] != len(names):
        raise ValueError(f'Y must have shape (M, {len(names)}), got {Y.shape}')
    P = Y.shape[1]
    norms = np.linalg.norm(Y, axis=0)
    if scales is None:
        w = 1.0 / np.where(norms > 0, norms, 1.0)
    else:
        w = np.asarray(scales, dtype=float)
        if w.shape != (P,) or not (w > 0).all():
            raise ValueError(f'scales must be {P} positive numbers')
    _, R, piv = linalg.qr(Y * w, mode='economic', pivoting=True)
    d = np.abs(np.diag(R))
    ratio = d / d[0] if d[0] > 0 else d
    rank = int(np.sum(ratio > tol))
    C = np.zeros((R.shape[0], P))
    C[:, piv] = R
    selected: list[int] = []
    for k in range(P):
        if len(selected) == rank:
            break
        trial = selected + [k]
        r_k = linalg.qr(C[:, trial], mode='r')[0]
        if np.abs(np.diag(r_k)).min() > tol * d[0]:
            selected = trial
    rank = len(selected)
    independent = np.array(selected, dtype=int)
    dependent = np.array([k for k in range(P) if k not in selected], dtype=int)
    if dependent.size:
        beta_s = np.linalg.lstsq(C[:, independent], C[:, dependent], rcond=None)[0]
        beta_s[np.abs(beta_s) < 1e-9] = 0.0
        beta = beta_s * w[independent][:, None] / w[dependent][None, :]
    else:
        beta = np.zeros((rank, 0))
    C_I = C[:, independent]
    s = np.linalg.svd(C_I / np.linalg.norm(C_I, axis=0), compute_uv=False)
    labels = tuple(_label(names, i, dependent, beta[k]) for k, i in enumerate(independent))
    return BaseParameters(
        names=tuple(names), independent=independent, dependent=dependent, beta=beta,
        labels=labels, rank=rank, tolerance=tol, r_diagonal=ratio, pivots=piv,
        condition=float(s[0] / s[-1]), column_norms=norms,
    )


def _random_states(center_p, center_q, n: int, seed: int):
    rng = np.random.default_rng(seed)
    p = center_p + rng.uniform(-0.05, 0.05, (n, 3))
    q = quaternion_multiply(rotation_vector_to_quaternion(rng.uniform(-0.2, 0.2, (n, 3))),
                            np.broadcast_to(center_q, (n, 4)))
    v, w, a, al = (rng.normal(0.0, s, (n, 3)) for s in (0.2, 1.0, 2.0, 10.0))
    return p, q, v, w, a, al


def structural_base_parameters(
    params: PlatformParameters,
    with_drive: bool = True,
    center=None,
    samples: int = 200,
    seed: int = 0,
) -> BaseParameters:
    """
    Return the base parameters of the model itself, from random generic states around a pose.

    What any motion can at best determine (the structural identifiability): random poses within
    5 cm and 0.2 rad of ``center`` ``(position (3,), quaternion (4,))`` (default: level, above the
    anchors as in :func:`states_from_lengths`) with random velocities and accelerations. A log
    whose rank is lower is poorly excited.
    """
    if center is None:
        c = params.base_anchors.mean(0) - params.platform_anchors.mean(0)
        span = np.linalg.norm(params.base_anchors - params.base_anchors.mean(0), axis=1).mean()
        center = (c + np.array([0.0, 0.0, 1.5 * span]), np.array([0.0, 0.0, 0.0, 1.0]))
    state = _random_states(np.asarray(center[0], float), np.asarray(center[1], float), samples,
                           seed)
    if with_drive:
        Y = regressor.motor_torque_regressor(params, *state)
    else:
        Y = regressor.leg_force_regressor(params, *state)
    return base_parameters(Y.reshape(-1, Y.shape[-1]), regressor.parameter_names(with_drive),
                           regressor.parameter_scales(params, with_drive))


def regressor_condition(params: PlatformParameters, state, with_drive: bool = True,
                        stride: int = 5) -> tuple[float, int]:
    """
    Return ``(condition, rank)`` of the base regressor of a sampled motion (every ``stride``-th).

    ``state`` is the six arrays of ``inverse_dynamics``; the efficiency branch is that of
    ``params``. The condition number is that of the column-equilibrated base regressor
    (:func:`base_parameters`); the excitation generator reports it.
    """
    state = tuple(np.asarray(x)[::stride] for x in state)
    if with_drive:
        Y = regressor.motor_torque_regressor(params, *state)
    else:
        Y = regressor.leg_force_regressor(params, *state)
    base = base_parameters(Y.reshape(-1, Y.shape[-1]), regressor.parameter_names(with_drive),
                           regressor.parameter_scales(params, with_drive))
    return base.condition, base.rank


@dataclass(frozen=True)
class IdentificationResult:
    """
    Everything :func:`identify_states` found; all per-channel arrays are legs/motors 1..6.

    * ``kind``: ``'motor_torques'`` [N m] or ``'leg_forces'`` [N]; ``names`` (P,) the parameters.
    * ``base``: :class:`BaseParameters` of the log; ``structural``: those of the model itself
      (:func:`structural_base_parameters`).
    * ``estimate`` (r,) the base parameters (SI units of the representative parameter), ``std``
      (r,) their standard deviations, ``determined`` (r,) bool: False for a base parameter the
      log leaves undetermined (``std`` above ``determined_ratio`` times its plausible size
      ``scale``), which is then held at START's value (``std`` NaN); ``start`` (r,) START's base
      parameters; ``scale`` (r,) the plausible sizes
      (:func:`~stewart_dynamics.core.regressor.parameter_scales` of the representatives).
    * ``condition``: condition number of the column-equilibrated weighted base regressor.
    * ``poorly_excited`` and ``excitation_warnings`` (why): rank below the structural rank,
      condition above :data:`POOR_EXCITATION_CONDITION`, or a platform or drive base parameter
      undetermined or with a standard deviation above :data:`POORLY_DETERMINED_RATIO` times its
      plausible size (the leg parameters have small effects and often are poorly determined;
      that does not make the log poorly excited).
    * ``noise_std`` (6,) residual standard deviation per channel after the weighted fit (the
      weights are the inverse of the unweighted fit's), ``relative_rms`` (6,) residual RMS over
      signal RMS per channel.
    * ``phi`` (P,) the full vector: base parameters from the log, dependent ones from START.
    * ``physical``: :class:`~stewart_dynamics.core.regressor.PhysicalValues` of ``phi`` (the
      one-to-one map, unconstrained).
    * ``consistent``: a physically consistent PlatformParameters reproducing the estimate
      (:func:`consistent_parameters`), ``consistent_base`` (r,) its base parameters and
      ``consistent_deviation`` (r,) their distance to the estimate in standard deviations.
    * ``samples`` N, ``used`` (N,) bool the samples that entered the fit, ``refused`` (k,) the
      samples the forward kinematics refused and ``refusal_reasons`` (k,) why.
    * ``window`` [samples], ``window_seconds``, ``polyorder``, ``cutoff_hz``: the differentiator
      (None when the states were given).
    * ``branch_iterations`` fits until the efficiency branch stopped changing, ``branch_changes``
      how many (sample, motor) branches changed at each (the first against START's).
    * ``timings`` seconds per stage.
    """

    kind: str
    names: tuple
    base: BaseParameters
    structural: BaseParameters
    estimate: np.ndarray
    std: np.ndarray
    determined: np.ndarray
    start: np.ndarray
    scale: np.ndarray
    condition: float
    poorly_excited: bool
    excitation_warnings: tuple
    noise_std: np.ndarray
    relative_rms: np.ndarray
    phi: np.ndarray
    physical: regressor.PhysicalValues
    consistent: PlatformParameters | None
    consistent_base: np.ndarray | None
    consistent_deviation: np.ndarray | None
    samples: int
    used: np.ndarray
    refused: np.ndarray
    refusal_reasons: tuple
    window: int | None
    window_seconds: float | None
    polyorder: int | None
    cutoff_hz: float | None
    branch_iterations: int
    branch_changes: tuple
    timings: dict = field(default_factory=dict)

    def summary(self) -> dict:
        """
        Return the result as plain Python data (JSON or YAML ready).

        Keys: ``kind``, ``samples``, ``used``, ``refused`` (list of ``[index, reason]``),
        ``window`` and ``window_seconds``, ``condition``, ``rank`` and ``structural_rank``,
        ``poorly_excited``, ``warnings``, ``noise_std`` (per channel), ``relative_rms``,
        ``base`` (list of dicts: ``label``, ``estimate``, ``std`` (None if not determined),
        ``start``, ``consistent``, ``unit``), ``consistent`` (the flat ROS parameter dict of the
        consistent set, or None) and ``timings``.
        """
        unit = {p.name: p.unit for p in regressor.TORQUE_PARAMETERS}
        base = []
        for k, label in enumerate(self.base.labels):
            base.append({
                'label': label,
                'estimate': float(self.estimate[k]),
                'std': float(self.std[k]) if self.determined[k] else None,
                'start': float(self.start[k]),
                'consistent': (None if self.consistent_base is None
                               else float(self.consistent_base[k])),
                'unit': unit[self.names[self.base.independent[k]]],
            })
        return {
            'kind': self.kind,
            'samples': int(self.samples),
            'used': int(np.sum(self.used)),
            'refused': [[int(k), str(r)] for k, r in zip(self.refused, self.refusal_reasons)],
            'window': self.window,
            'window_seconds': self.window_seconds,
            'condition': float(self.condition),
            'rank': int(self.base.rank),
            'structural_rank': int(self.structural.rank),
            'poorly_excited': bool(self.poorly_excited),
            'warnings': list(self.excitation_warnings),
            'noise_std': [float(x) for x in self.noise_std],
            'relative_rms': [float(x) for x in self.relative_rms],
            'base': base,
            'consistent': None if self.consistent is None else self.consistent.to_flat_dict(),
            'timings': {k: float(v) for k, v in self.timings.items()},
        }

    def table(self) -> str:
        """
        Return the base parameters as a plain-text table.

        One row per base parameter: label, estimate, standard deviation, relative standard
        deviation (``START`` where the log does not determine it), START's value, the consistent
        set's value, unit.
        """
        unit = {p.name: p.unit for p in regressor.TORQUE_PARAMETERS}
        rows = [f'{"base parameter":52s} {"estimate":>12s} {"std":>10s} {"rel":>8s} '
                f'{"START":>12s} {"consistent":>12s} unit']
        for k, label in enumerate(self.base.labels):
            est, sd = self.estimate[k], self.std[k]
            if self.determined[k]:
                rel = f'{100 * sd / abs(est):7.2f}%' if est != 0 else '     inf'
                sd_text = f'{sd:10.3g}'
            else:
                rel, sd_text = '   START', '         -'
            cons = '' if self.consistent_base is None else f'{self.consistent_base[k]:12.6g}'
            name = self.names[self.base.independent[k]]
            rows.append(f'{label[:52]:52s} {est:12.6g} {sd_text} {rel} '
                        f'{self.start[k]:12.6g} {cons:>12s} {unit[name]}')
        return '\n'.join(rows)


def _fit(A: np.ndarray, b: np.ndarray, dof: float):
    """Least squares ``A x = b`` with equilibrated columns; returns x, residual, R (of A), s^2."""
    norms = np.linalg.norm(A, axis=0)
    norms = np.where(norms > 0, norms, 1.0)
    Q, R = linalg.qr(A / norms, mode='economic')
    x = linalg.solve_triangular(R, Q.T @ b) / norms
    res = b - A @ x
    return x, res, R * norms[None, :], float(res @ res) / max(dof, 1.0)


def _compress(Y: np.ndarray, y: np.ndarray) -> np.ndarray:
    """
    Return ``R_j`` (6, P + 1, P + 1): the triangular factor of ``[Y[:, j], y[:, j]]`` per channel.

    With ``[Y_j, y_j] = Q_j R_j`` (``Q_j`` orthonormal), ``|y_j - Y_j[:, c] x|^2 =
    |z_j - R_j[:, c] x|^2`` for any columns ``c`` (``z_j`` the last column of ``R_j``, whose last
    entry is the residual of the full fit). Every fit of the identification, weighted per channel
    or with some parameters fixed, then runs on the 6 (P + 1) rows instead of the 6 N.
    """
    n, _, P = Y.shape
    out = np.zeros((6, P + 1, P + 1))
    for j in range(6):
        R = np.linalg.qr(np.concatenate([Y[:, j, :], y[:, j:j + 1]], axis=1), mode='r')
        out[j, :R.shape[0]] = R
    return out


@dataclass(frozen=True)
class _Fit:
    estimate: np.ndarray  # (r,), START's value where not determined
    std: np.ndarray  # (r,), NaN where not determined
    free: np.ndarray  # (r,) bool
    sigma: np.ndarray  # (6,) the weights' noise, from the unweighted fit
    residual_ss: np.ndarray  # (6,) sum of squared residuals of the weighted fit, output units
    information_root: np.ndarray  # (f, f) U, U^t U = Cov^-1 of the free ones
    condition: float


def _weighted_fit(Rc, columns, n, start_b, scale_b, ratio, y_ms):
    """
    Two-stage least squares on the base columns of the compressed regressor ``Rc``.

    ``Rc`` from :func:`_compress`, ``columns`` (r,) the base representatives, ``n`` samples.
    Unweighted fit, residual standard deviation per channel, fit weighted by its inverse,
    covariance ``s^2 (A^t A)^-1``. A base parameter whose standard deviation exceeds ``ratio``
    times its plausible size is not determined by the log: the worst is held at START's value and
    the rest refitted, until every free one is determined.
    """
    P = Rc.shape[-1] - 1
    Yb = Rc[:, :, columns]  # (6, P + 1, r)
    z = Rc[:, :, P]  # (6, P + 1)
    r = len(columns)
    free = np.ones(r, dtype=bool)
    while True:
        f = int(free.sum())
        Af = Yb[..., free]
        b = z - Yb[..., ~free] @ start_b[~free]
        x0, res0, _, _ = _fit(Af.reshape(-1, f), b.reshape(-1), 6 * n - f)
        dof = max(n - f / 6.0, 1.0)
        sigma = np.sqrt(np.sum(res0.reshape(6, -1) ** 2, axis=1) / dof)
        sigma = np.maximum(sigma, 1e-12 * y_ms + 1e-300)
        A = (Af / sigma[:, None, None]).reshape(-1, f)
        x, res, R_A, s2 = _fit(A, (b / sigma[:, None]).reshape(-1), 6 * n - f)
        R_inv = linalg.solve_triangular(R_A, np.eye(f))
        std = np.sqrt(np.sum(R_inv**2, axis=1) * s2)
        excess = std / (ratio * scale_b[free])
        if excess.max() <= 1.0 or f == 1:
            break
        free[np.flatnonzero(free)[int(np.argmax(excess))]] = False
    estimate = start_b.copy()
    estimate[free] = x
    std_all = np.full(r, np.nan)
    std_all[free] = std
    A_all = (Yb / sigma[:, None, None]).reshape(-1, r)
    R_all = np.linalg.qr(A_all / np.linalg.norm(A_all, axis=0), mode='r')
    return _Fit(estimate=estimate, std=std_all, free=free, sigma=sigma,
                residual_ss=np.sum(res.reshape(6, -1) ** 2, axis=1) * sigma**2,
                information_root=R_A / math.sqrt(s2), condition=float(np.linalg.cond(R_all)))


def identify_states(
    start: PlatformParameters,
    state,
    observed,
    kind: str = 'motor_torques',
    rates=None,
    rank_tol: float = BASE_RANK_TOL,
    determined_ratio: float = DETERMINED_RATIO,
    poorly_determined: float = POORLY_DETERMINED_RATIO,
    poor_condition: float = POOR_EXCITATION_CONDITION,
    max_branch_iterations: int = 10,
    consistent: bool = True,
) -> IdentificationResult:
    """
    Identify the base parameters from platform states and the measured motor torques or forces.

    ``state``: the six arrays of ``inverse_dynamics`` (N samples, R_b, SI), for instance
    :meth:`LogStates.state` of the valid rows; ``observed`` (N, 6): motor torques [N m]
    (``kind='motor_torques'``) or leg forces Gamma [N] (``kind='leg_forces'``); ``rates`` (N, 6)
    optional measured leg rates [m/s] for the friction and branch terms (motor torques only).
    START supplies the known constants and the values of what the log cannot determine. Steps
    4-7 of the module docstring; ``determined_ratio`` is the largest standard deviation, in
    plausible sizes, of a base parameter the log determines, ``poorly_determined`` the largest of
    a platform or drive one in a log that is not poorly excited.
    """
    t0 = time.perf_counter()
    if kind not in ('motor_torques', 'leg_forces'):
        raise ValueError(f"kind must be 'motor_torques' or 'leg_forces', got {kind!r}")
    with_drive = kind == 'motor_torques'
    state = tuple(np.asarray(x, dtype=float) for x in state)
    y = np.asarray(observed, dtype=float)
    n = state[0].shape[0]
    if y.shape != (n, 6) or not np.isfinite(y).all():
        raise ValueError(f'observed must be finite with shape ({n}, 6), got {y.shape}')
    names = regressor.parameter_names(with_drive)
    if n * 6 < 2 * len(names):
        raise ValueError(f'{n} samples are too few to identify {len(names)} parameters')
    phi_start = regressor.parameter_vector(start, with_drive)
    scales = regressor.parameter_scales(start, with_drive)
    t1 = time.perf_counter()
    Y_F = regressor.leg_force_regressor(start, *state)
    timings = {'regressor': time.perf_counter() - t1}
    structural = structural_base_parameters(
        start, with_drive, center=(np.median(state[0], axis=0), state[1][n // 2]))

    phi = phi_start
    drives = None
    changes: list[int] = []
    if with_drive:
        _, kin_rates, kin_acc = regressor.leg_motion(start, *state)
        r_used = kin_rates if rates is None else np.asarray(rates, dtype=float)
        if r_used.shape != (n, 6) or not np.isfinite(r_used).all():
            raise ValueError(f'rates must be finite with shape ({n}, 6), got {r_used.shape}')
    timings['fit'] = 0.0
    y_ms = np.sqrt(np.mean(y**2, axis=0))
    for _ in range(max(1, max_branch_iterations)):
        t1 = time.perf_counter()
        if with_drive:
            F_load = drive.load_forces(Y_F @ phi[:20], r_used, phi[21], phi[22],
                                       start.actuator_coulomb_velocity)
            new = F_load * r_used >= 0.0
            if drives is not None and (new == drives).all():
                break
            changes.append(int(np.sum(new != drives)) if drives is not None else 0)
            drives = new
            Y = regressor.torque_regressor_from_forces(start, Y_F, r_used, kin_acc, drives)
        else:
            Y = Y_F
            changes.append(0)
        timings['regressor'] += time.perf_counter() - t1
        t1 = time.perf_counter()
        Rc = _compress(Y, y)
        P = len(names)
        base = base_parameters(Rc[:, :, :P].reshape(-1, P), names, scales, rank_tol)
        scale_b = scales[base.independent]
        fit = _weighted_fit(Rc, base.independent, n, base.base_vector(phi_start), scale_b,
                            determined_ratio, y_ms)
        phi = base.full_vector(fit.estimate, phi_start)
        timings['fit'] += time.perf_counter() - t1
        if not with_drive:
            break
    noise_std = np.sqrt(fit.residual_ss / max(n - base.rank / 6.0, 1.0))
    relative_rms = np.sqrt(fit.residual_ss / n) / np.maximum(y_ms, 1e-300)
    warnings = []
    if base.rank < structural.rank:
        lost = [structural.labels[k] for k, i in enumerate(structural.independent)
                if i not in base.independent]
        warnings.append(f'rank {base.rank} below the structural rank {structural.rank}: the log '
                        f'does not excite {", ".join(lost) or "some combinations"}')
    if fit.condition > poor_condition:
        warnings.append(f'condition number {fit.condition:.3g} above {poor_condition:g}')
    essential = np.array([names[i].split('.')[0] in ('platform', 'drive')
                          for i in base.independent])
    lost = np.flatnonzero(essential & ~fit.free)
    if lost.size:
        text = ', '.join(base.labels[k] for k in lost)
        warnings.append(f'the log does not determine {text} (standard deviation above '
                        f'{determined_ratio:g} plausible sizes; held at START)')
    with np.errstate(invalid='ignore'):
        poor = np.flatnonzero(essential & fit.free & (fit.std > poorly_determined * scale_b))
    if poor.size:
        text = ', '.join(f'{base.labels[k]} ({fit.std[k] / scale_b[k]:.2g})' for k in poor)
        warnings.append(f'the log determines {text} poorly (standard deviation in plausible '
                        'sizes)')
    t1 = time.perf_counter()
    cons = cons_base = cons_dev = None
    if consistent:
        cons = consistent_parameters(
            start, base, fit.estimate, fit.information_root, fit.free, with_drive,
            column_rms=base.column_norms / math.sqrt(6 * n),
            output_rms=float(np.sqrt(np.mean(y**2))))
        cons_base = base.base_vector(regressor.parameter_vector(cons, with_drive))
        cons_dev = (cons_base - fit.estimate) / fit.std
    timings['consistent'] = time.perf_counter() - t1
    timings['total'] = time.perf_counter() - t0
    return IdentificationResult(
        kind=kind, names=names, base=base, structural=structural, estimate=fit.estimate,
        std=fit.std, determined=fit.free, start=base.base_vector(phi_start),
        scale=scales[base.independent], condition=fit.condition, poorly_excited=bool(warnings),
        excitation_warnings=tuple(warnings), noise_std=noise_std, relative_rms=relative_rms,
        phi=phi, physical=regressor.physical_values(phi, start), consistent=cons,
        consistent_base=cons_base, consistent_deviation=cons_dev, samples=n,
        used=np.ones(n, dtype=bool), refused=np.zeros(0, dtype=int), refusal_reasons=(),
        window=None, window_seconds=None, polyorder=None, cutoff_hz=None,
        branch_iterations=len(changes), branch_changes=tuple(changes), timings=timings,
    )


def _with_log(result: IdentificationResult, states: LogStates, rows: np.ndarray, timings: dict):
    refused = np.flatnonzero(~states.fk.converged)
    return dataclasses.replace(result, **{
        'samples': states.valid.size,
        'used': rows.copy(),
        'refused': refused,
        'refusal_reasons': tuple(states.fk.reason[refused]),
        'window': states.window,
        'window_seconds': states.window_seconds,
        'polyorder': states.polyorder,
        'cutoff_hz': states.cutoff_hz,
        'timings': {**timings, **result.timings},
    })


def identify_motor_log(
    start: PlatformParameters,
    rate: float,
    motor_positions,
    motor_torques,
    motor_velocities=None,
    window_seconds: float = DEFAULT_WINDOW_SECONDS,
    polyorder: int = DEFAULT_POLYORDER,
    initial_pose=None,
    **options,
) -> IdentificationResult:
    """
    Identify the parameters from a log of motor angles and torques at a fixed rate.

    ``motor_positions`` (N, 6) theta_m [rad], ``motor_torques`` (N, 6) tau_m [N m],
    ``motor_velocities`` (N, 6) omega_m [rad/s] or None, motors 1..6, sampled at ``rate`` [Hz].
    The legs are ``l = zero_length + r theta_m`` with START's drive; measured velocities, when
    given, are the leg rates ``r omega_m`` of the friction and efficiency-branch terms (the
    kinematics uses the differentiated poses either way). ``options`` go to
    :func:`identify_states`. Returns an :class:`IdentificationResult` whose ``used`` marks the
    samples of the fit.
    """
    t0 = time.perf_counter()
    theta = np.asarray(motor_positions, dtype=float)
    tau = np.asarray(motor_torques, dtype=float)
    if theta.ndim != 2 or theta.shape[1] != 6 or tau.shape != theta.shape:
        raise ValueError(f'motor_positions and motor_torques must both be (N, 6), got '
                         f'{theta.shape} and {tau.shape}')
    r = drive.transmission_ratio(start.actuator_screw_lead, start.actuator_gear_ratio)
    states = states_from_lengths(start, start.actuator_zero_length + r * theta, rate,
                                 window_seconds, polyorder, initial_pose)
    timings = {'kinematics': time.perf_counter() - t0}
    rows = states.valid & np.isfinite(tau).all(axis=1)
    omega = None
    if motor_velocities is not None:
        omega = np.asarray(motor_velocities, dtype=float)
        if omega.shape != theta.shape:
            raise ValueError(f'motor_velocities must be {theta.shape}, got {omega.shape}')
        rows &= np.isfinite(omega).all(axis=1)
    if rows.sum() == 0:
        raise ValueError('no sample of the log is usable (forward kinematics refused them all, '
                         'they are not finite or the log is shorter than two windows)')
    rates = None if omega is None else r * omega[rows]
    result = identify_states(start, states.state(rows), tau[rows], 'motor_torques', rates=rates,
                             **options)
    return _with_log(result, states, rows, timings)


def identify_force_log(
    start: PlatformParameters,
    rate: float,
    lengths,
    forces,
    window_seconds: float = DEFAULT_WINDOW_SECONDS,
    polyorder: int = DEFAULT_POLYORDER,
    initial_pose=None,
    **options,
) -> IdentificationResult:
    """
    Identify the platform and leg parameters from a log of leg lengths and forces (no drive).

    ``lengths`` (N, 6) [m] and ``forces`` (N, 6) Gamma [N], legs 1..6, at ``rate`` [Hz]; as
    :func:`identify_motor_log` otherwise.
    """
    t0 = time.perf_counter()
    forces = np.asarray(forces, dtype=float)
    states = states_from_lengths(start, lengths, rate, window_seconds, polyorder, initial_pose)
    timings = {'kinematics': time.perf_counter() - t0}
    if forces.shape != states.valid.shape + (6,):
        raise ValueError(f'forces must be {states.valid.shape + (6,)}, got {forces.shape}')
    rows = states.valid & np.isfinite(forces).all(axis=1)
    if rows.sum() == 0:
        raise ValueError('no sample of the log is usable')
    result = identify_states(start, states.state(rows), forces[rows], 'leg_forces', **options)
    return _with_log(result, states, rows, timings)


# --- the physically consistent parameter set ----------------------------------------------------
#: Free physical parameters of the consistent fit, in order (with the drive: 20, without: 17).
_THETA = ('platform_mass', 'gx', 'gy', 'gz', 'sx', 'sy', 'sz',  # platform: mass, CoM, 2nd moments
          'cylinder_com', 's1x', 's1y', 's1z',
          'piston_mass', 'piston_com', 's2x', 's2y', 's2z', 'k',
          'J', 'viscous', 'coulomb')


def _second_moments(moments):
    """Return the principal second moments ``(I_y + I_z - I_x) / 2, ...`` (3,) of moments (3,)."""
    m = np.asarray(moments, dtype=float)
    return 0.5 * np.array([m[1] + m[2] - m[0], m[0] + m[2] - m[1], m[0] + m[1] - m[2]])


def _moments(s):
    """Principal moments ``(s_y + s_z, s_x + s_z, s_x + s_y)`` of second moments (3,)."""
    return np.array([s[1] + s[2], s[0] + s[2], s[0] + s[1]])


def _phi_of_theta(theta, m1, with_drive):
    m, g, sp = theta[0], theta[1:4], theta[4:7]
    c1, s1, m2, c2, s2, k = theta[7], theta[8:11], theta[11], theta[12], theta[13:16], theta[16]
    I_C = np.diag(_moments(sp)) + m * (g @ g * np.eye(3) - np.outer(g, g))
    I1, I2 = _moments(s1), _moments(s2)
    phi = [m, *(m * g), I_C[0, 0], I_C[0, 1], I_C[0, 2], I_C[1, 1], I_C[1, 2], I_C[2, 2],
           m1 * c1, I1[0], I1[1] + m1 * c1**2, I1[2] + m1 * c1**2,
           m2, -m2 * c2, I2[0], I2[1] + m2 * c2**2, I2[2] + m2 * c2**2, k]
    if with_drive:
        phi += list(theta[17:20])
    return np.array(phi)


def consistent_parameters(
    start: PlatformParameters,
    base: BaseParameters,
    estimate: np.ndarray,
    information_root: np.ndarray,
    free: np.ndarray | None = None,
    with_drive: bool = True,
    column_rms: np.ndarray | None = None,
    output_rms: float = 1.0,
    pull: float = 1e-6,
    dependent_pull: float = 1e-2,
    physical_pull: float = 1e-4,
) -> PlatformParameters:
    """
    Return a physically consistent parameter set whose base parameters reproduce ``estimate``.

    Minimises ``|U (phi_b(theta) - estimate)|^2 + sum_k w_k ((phi_k(theta) - phi_k,START) /
    scale_k)^2`` over the model's own parameters ``theta`` (module docstring, step 7) with bounds:
    masses >= 1e-6 of START's, CoM distances, second moments (>= 1e-9 kg m^2), ``k``, friction
    >= 0, ``J_m >=`` START's reflected screw inertia. ``U`` (r, r) is an upper triangular root of
    the information matrix of the ``free`` (r,) base parameters, those the log determines
    (``U^t U = Cov^-1``, default all); ``scale_k = output_rms / column_rms_k``, the
    size of parameter k that moves the output by its RMS (1 without ``column_rms``); ``w_k`` is
    ``pull`` for the free base representatives and ``dependent_pull`` for the dependent
    parameters and the representatives the log does not determine, so
    that what the log determines is fitted and the rest stays at START. A third term,
    ``physical_pull`` times the squared relative change of the physical values (masses, CoM,
    principal moments, ``k``, drive) from START's, decides among the sets with the same ``phi``:
    how a lumped moment ``I2 + m2 c2^2`` splits, for instance, or which valid inertia replaces an
    invalid START one (Table 1's piston). ``cylinder_mass``,
    ``piston_inertia_length_ref`` and the screw inertia are not free (only ``m1 c1``, ``k`` and
    ``J_m`` enter). Returns a validated :class:`PlatformParameters` (START with the fitted values).
    """
    P = len(base.names)
    m1 = start.cylinder_mass
    screw = start.actuator_screw_inertia / start.actuator_gear_ratio**2
    J_start = regressor.parameter_vector(start)[20]
    theta0 = np.array([
        start.platform_mass, *start.platform_com, *_second_moments(start.platform_inertia),
        start.cylinder_com, *_second_moments(start.cylinder_inertia),
        start.piston_mass, start.piston_com, *_second_moments(start.piston_inertia),
        start.piston_inertia_length_coeff,
        J_start, start.actuator_viscous_friction, start.actuator_coulomb_friction,
    ])
    if not with_drive:
        theta0 = theta0[:17]
    s_min = 1e-9
    lower = np.full(theta0.size, -np.inf)
    upper = np.full(theta0.size, np.inf)
    lower[[0, 11]] = 1e-6 * np.array([start.platform_mass, start.piston_mass])
    lower[[4, 5, 6, 8, 9, 10, 13, 14, 15]] = s_min
    lower[[7, 12, 16]] = 0.0
    if with_drive:
        lower[17:20] = [screw, 0.0, 0.0]
    theta0 = np.clip(theta0, lower, upper)
    phi_start = regressor.parameter_vector(start, with_drive)
    norms = np.ones(P) if column_rms is None else np.asarray(column_rms, dtype=float)
    scale = output_rms / np.where(norms > 0, norms, np.inf)
    scale = np.where(np.isfinite(scale) & (scale > 0), scale, 1.0)
    free = np.ones(base.rank, dtype=bool) if free is None else np.asarray(free, dtype=bool)
    w = np.full(P, pull)
    w[base.dependent] = dependent_pull
    w[base.independent[~free]] = dependent_pull
    sqrt_w = np.sqrt(w) / scale
    U = np.asarray(information_root, dtype=float)
    target = np.asarray(estimate, dtype=float)[free]
    x_scale = np.maximum(np.abs(theta0), 1e-3)
    L = float(np.sqrt(np.mean(np.sum(start.platform_anchors**2, axis=1))))
    l0 = start.piston_inertia_length_ref if start.piston_inertia_length_ref > 0 else L

    def physical(theta):
        out = [theta[0:4], _moments(theta[4:7]), theta[7:8], _moments(theta[8:11]),
               theta[11:13], _moments(theta[13:16]), theta[16:]]
        return np.concatenate(out)

    phys_start = np.array([
        start.platform_mass, *start.platform_com, *start.platform_inertia, start.cylinder_com,
        *start.cylinder_inertia, start.piston_mass, start.piston_com, *start.piston_inertia,
        start.piston_inertia_length_coeff,
        J_start, start.actuator_viscous_friction, start.actuator_coulomb_friction,
    ])[:theta0.size]
    phys_scale = np.array([
        start.platform_mass, L, L, L, *[np.mean(start.platform_inertia)] * 3, l0,
        *[np.mean(start.cylinder_inertia)] * 3, start.piston_mass, l0,
        *[np.mean(start.piston_inertia)] * 3,
        max(start.piston_inertia_length_coeff, start.piston_mass / 12.0),
        max(J_start, 1e-9), max(start.actuator_viscous_friction, 1.0),
        max(start.actuator_coulomb_friction, 1.0),
    ])[:theta0.size]
    sqrt_p = math.sqrt(physical_pull) / phys_scale

    def residual(theta):
        phi = _phi_of_theta(theta, m1, with_drive)
        return np.concatenate([U @ (base.base_vector(phi)[free] - target),
                               sqrt_w * (phi - phi_start),
                               sqrt_p * (physical(theta) - phys_start)])

    sol = optimize.least_squares(residual, theta0, bounds=(lower, upper), x_scale=x_scale,
                                 method='trf', xtol=1e-12, ftol=1e-12, gtol=1e-12,
                                 max_nfev=200 * theta0.size)
    t = sol.x
    values = {
        'platform_mass': t[0], 'platform_com': t[1:4], 'platform_inertia': _moments(t[4:7]),
        'cylinder_com': t[7], 'cylinder_inertia': _moments(t[8:11]),
        'piston_mass': t[11], 'piston_com': t[12], 'piston_inertia': _moments(t[13:16]),
        'piston_inertia_length_coeff': t[16],
    }
    if with_drive:
        values['actuator_rotor_inertia'] = max(t[17] - screw, 0.0)
        values['actuator_viscous_friction'] = t[18]
        values['actuator_coulomb_friction'] = t[19]
    return start.replace(**values)

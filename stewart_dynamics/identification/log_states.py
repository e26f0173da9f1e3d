"""
The states of a log: Savitzky-Golay derivatives of the pose series that forward kinematics gives.

Steps 1-3 of :mod:`stewart_dynamics.identification`: leg lengths from the motor angles,
the platform pose of every sample (forward kinematics, warm started along the log), the twist
and acceleration by a zero-phase Savitzky-Golay differentiator; poses in the base frame R_b, SI.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import math

import numpy as np
from scipy import ndimage

from stewart_dynamics.model.forward_kinematics import (
    FK_MAX_CONDITION,
    ForwardKinematicsSolution,
    quaternion_multiply,
    solve_forward_kinematics_series,
)
from stewart_dynamics.model.kinematics import characteristic_length, MIN_LEG_LENGTH
from stewart_dynamics.model.parameters import PlatformParameters

__all__ = [
    'DEFAULT_WINDOW_SECONDS',
    'DEFAULT_POLYORDER',
    'savgol_window',
    'savgol_coefficients',
    'savgol',
    'StateArrays',
    'LogStates',
    'states_from_lengths',
]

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
class StateArrays:
    """
    The six state arrays of N samples, batch first, in R_b, SI units.

    ``position`` (N, 3) [m], ``orientation`` (N, 4) (x, y, z, w), ``linear_velocity``,
    ``angular_velocity`` (N, 3) [m/s, rad/s], ``linear_acceleration``, ``angular_acceleration``
    (N, 3) [m/s^2, rad/s^2]; the fields of :class:`LogStates` and of the excitation trajectory.
    """

    position: np.ndarray
    orientation: np.ndarray
    linear_velocity: np.ndarray
    angular_velocity: np.ndarray
    linear_acceleration: np.ndarray
    angular_acceleration: np.ndarray

    def state(self, rows=None):
        """Return the six arrays in the argument order of ``inverse_dynamics`` (of ``rows``)."""
        out = (self.position, self.orientation, self.linear_velocity, self.angular_velocity,
               self.linear_acceleration, self.angular_acceleration)
        return out if rows is None else tuple(x[rows] for x in out)


@dataclass(frozen=True)
class LogStates(StateArrays):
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

    valid: np.ndarray
    fk: ForwardKinematicsSolution
    rate: float
    window: int
    window_seconds: float
    polyorder: int
    cutoff_hz: float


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
    L_char = characteristic_length(params.platform_anchors)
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

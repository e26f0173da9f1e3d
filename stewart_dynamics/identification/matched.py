"""
The torque seen through the differentiator's own window, low-speed rows, and the HAC covariance.

Step 4 of :mod:`stewart_dynamics.identification`, three pieces the estimator uses:

* :func:`acceleration_kernel` and :func:`matched_series`: the Savitzky-Golay second derivative
  of a sampled position is exactly a weighted mean of its true acceleration,
  ``a_SG(t_n) = integral K_n(t) a(t) dt`` with a kernel ``K_n`` of the window's span; the
  measured torques (and the drive's friction columns, whose ``tanh`` switches within a sample)
  are passed through the same ``K_n``, so that both sides of the equation see the same average
  of a motion whose acceleration jumps at every direction reversal (``docs/identification.md``);
* :func:`low_speed_rows`: the (sample, motor) rows whose window reaches a leg speed below a few
  ``v_c``, where a real drive's dry friction (stiction) is not the model's ``tanh`` law;
* :func:`hac_covariance`: the Newey-West covariance of the least-squares scores with Bartlett
  weights and Andrews' (1991) AR(1) plug-in bandwidth: the residuals of a 500 Hz log are
  correlated in time (the window, model departures), so the ordinary ``s^2 (A^t A)^-1`` is too
  small.

Arrays are batch first (N samples at a fixed rate), then motors 1..6; SI units.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy import linalg, ndimage

from stewart_dynamics.identification.log_states import savgol_coefficients
from stewart_dynamics.model import regressor

__all__ = [
    'HOLDS',
    'LOW_SPEED_FACTOR',
    'acceleration_kernel',
    'matched_weights',
    'matched_series',
    'matched_rates',
    'matched_accelerations',
    'low_speed_rows',
    'andrews_bandwidth',
    'hac_covariance',
    'fit_covariance',
    'rest_correction',
    'as_raw_noise',
]

#: How the logged effort relates to time: ``'zoh'`` held from its stamp to the next one (a drive's
#: command), ``'sample'`` measured at its stamp.
HOLDS = ('zoh', 'sample')
#: Rows whose window reaches a leg speed below this many ``v_c`` are left out (``tanh(5) =
#: 0.99991``: above it the model's Coulomb term is saturated, as a dry friction is).
LOW_SPEED_FACTOR = 5.0


def acceleration_kernel(window: int, polyorder: int) -> np.ndarray:
    """
    Return ``f`` (window,) on ``k = -h .. h``: the second-difference form of the SG weights.

    With ``c`` the Savitzky-Golay second-derivative weights (:func:`savgol_coefficients`, unit
    spacing), ``c_k = f_(k-1) - 2 f_k + f_(k+1)``; ``f`` sums to 1 and ``f_(+-h) = 0``. Since
    ``x_(m+1) - 2 x_m + x_(m-1) = dt integral hat((t - t_m) / dt) a(t) dt`` (``hat`` the unit
    triangle, exact for any motion with a continuous velocity), the SG acceleration of sample n
    is ``sum_k f_k`` times those triangle means around ``t_(n+k)``: ``a_SG(t_n) = integral K_n a
    dt`` with ``K_n = sum_k f_k hat((t - t_(n+k)) / dt) / dt``.
    """
    c = savgol_coefficients(window, polyorder, deriv=2, delta=1.0)
    f = np.concatenate([[0.0], np.cumsum(np.cumsum(c))[:-1]])
    f[-1] = 0.0  # round-off of the double sum (c has zero sum and zero first moment)
    return f


def matched_weights(window: int, polyorder: int, hold: str) -> np.ndarray:
    """
    Return the weights (window,) on ``x_(n+j)``, ``j = -h .. h``, of ``integral K_n x dt``.

    ``hold='zoh'``: ``x`` is held over ``[t_m, t_(m+1))``, so ``integral K_n x = sum_m x_m
    (f_(m-n) + f_(m+1-n)) / 2`` exactly (``K_n`` is linear between stamps). ``hold='sample'``:
    ``x`` is a smooth signal sampled at the stamps; the triangle mean of sample m is
    ``(x_(m-1) + 10 x_m + x_(m+1)) / 12`` (exact for cubics).
    """
    if hold not in HOLDS:
        raise ValueError(f'hold must be one of {HOLDS}, got {hold!r}')
    f = acceleration_kernel(window, polyorder)
    g = np.concatenate([f, [0.0]])
    if hold == 'zoh':
        return 0.5 * (g[:-1] + g[1:])
    return (np.concatenate([[0.0], f[:-1]]) + 10.0 * f + g[1:]) / 12.0


def matched_series(x, window: int, polyorder: int, hold: str) -> np.ndarray:
    """
    Return ``integral K_n x dt`` (N, ...) for every sample n of ``x`` (N, ...) along axis 0.

    Rows within ``h = window // 2`` of either end, or whose support holds a non-finite value,
    are NaN. See :func:`matched_weights`.
    """
    return _kernel_mean(np.asarray(x, dtype=float), matched_weights(window, polyorder, hold))


def matched_rates(lengths, rates, window: int, polyorder: int, dt: float) -> np.ndarray:
    """
    Return ``integral K_n dl/dt dt`` (N, 6) [m/s] from the legs ``lengths`` and ``rates`` (N, 6).

    ``lengths`` l [m] and ``rates`` dl/dt [m/s] sampled every ``dt`` [s], legs 1..6. Under a held
    torque the acceleration jumps at every stamp, so the rate has a kink there and the cubic
    rule of :func:`matched_weights` (``'sample'``) is off by ``dt / 12`` times each jump of the
    acceleration, a bias of the viscous column of order ``dt^2`` times the jerk
    (``docs/identification.md``). By parts the triangle mean of the rate is
    ``(integral_right l - integral_left l) / dt^2``; each interval's integral by the trapezoid
    corrected with the end rates (the motion is smooth within an interval) gives

        T_m = (l_(m+1) - l_(m-1)) / (2 dt) + (2 v_m - v_(m-1) - v_(m+1)) / 12,

    exact for a kink at every stamp and for a cubic rate, and then ``sum_k f_k T_(n+k)``
    (:func:`acceleration_kernel`). NaN as :func:`matched_series` (the first and last sample
    have no ``T``, so their windows are NaN too).
    """
    x = np.asarray(lengths, dtype=float)
    v = np.asarray(rates, dtype=float)
    if x.shape != v.shape:
        raise ValueError(f'lengths and rates must have one shape, got {x.shape} and {v.shape}')
    T = np.full_like(v, np.nan)
    T[1:-1] = (x[2:] - x[:-2]) / (2.0 * dt) + (2.0 * v[1:-1] - v[:-2] - v[2:]) / 12.0
    return _kernel_mean(T, acceleration_kernel(window, polyorder))


def matched_accelerations(lengths, window: int, polyorder: int, dt: float) -> np.ndarray:
    """
    Return ``integral K_n d2l/dt2 dt`` (N, 6) [m/s^2]: the SG second derivative of ``lengths``.

    ``lengths`` l (N, 6) [m] sampled every ``dt`` [s], legs 1..6. Exact for any motion with a
    continuous rate (:func:`acceleration_kernel`), so the drive's inertia column needs no state;
    NaN as :func:`matched_series` (a non-finite length spoils only the windows that reach it).
    """
    return _kernel_mean(np.asarray(lengths, dtype=float),
                        savgol_coefficients(window, polyorder, deriv=2, delta=dt))


def _kernel_mean(x: np.ndarray, w: np.ndarray) -> np.ndarray:
    """
    Return ``sum_j w_j x_(n+j)`` along axis 0, NaN within h of the ends or of a NaN.

    The mean of the finite values is taken out first (a length near 0.8 m costs no precision).
    """
    window = w.size
    h = window // 2
    bad = ~np.isfinite(x)
    good = np.sum(~bad, axis=0)
    mean = np.sum(np.where(bad, 0.0, x), axis=0) / np.maximum(good, 1)
    z = np.where(bad, 0.0, x - mean)
    out = ndimage.correlate1d(z, w, axis=0, mode='constant', cval=0.0) + mean * w.sum()
    reach = ndimage.correlate1d(bad.astype(float), np.ones(window), axis=0, mode='constant',
                                cval=1.0)
    out[reach > 0] = np.nan
    out[:h] = np.nan
    out[x.shape[0] - h:] = np.nan
    return out


def low_speed_rows(rates, coulomb_velocity: float, half_width: int,
                   factor: float = LOW_SPEED_FACTOR) -> np.ndarray:
    """
    Return (N, 6) bool: rows within ``half_width`` samples of a leg speed below ``factor v_c``.

    ``rates`` (N, 6) dl/dt [m/s] of consecutive samples, ``coulomb_velocity`` v_c [m/s]. A row
    whose window (``half_width`` = h for the matched kernel) reaches such a sample mixes the
    drive's friction near a standstill into its equation.
    """
    slow = np.abs(np.asarray(rates, dtype=float)) < factor * coulomb_velocity
    if half_width <= 0:
        return slow
    return ndimage.maximum_filter1d(slow, size=2 * half_width + 1, axis=0, mode='nearest')


def andrews_bandwidth(scores: np.ndarray) -> float:
    """
    Return Andrews' (1991) AR(1) plug-in bandwidth [samples] of the Bartlett kernel.

    ``scores`` (T, f): one AR(1) per column (``rho_a``, innovation variance ``s_a^2``), then
    ``alpha = sum 4 rho^2 s^4 / ((1 - rho)^6 (1 + rho)^2) / sum s^4 / (1 - rho)^4`` and the
    bandwidth ``1.1447 (alpha T)^(1/3)`` (Andrews 1991, eq. 6.4, unit weights).
    """
    g = np.asarray(scores, dtype=float)
    T = g.shape[0]
    x, y = g[:-1], g[1:]
    rho = np.sum(x * y, axis=0) / np.maximum(np.sum(x * x, axis=0), 1e-300)
    rho = np.clip(rho, -0.99, 0.99)
    s2 = np.mean((y - rho * x) ** 2, axis=0)
    num = np.sum(4.0 * rho**2 * s2**2 / ((1.0 - rho) ** 6 * (1.0 + rho) ** 2))
    den = np.sum(s2**2 / (1.0 - rho) ** 4)
    alpha = num / den if den > 0 else 0.0
    return float(1.1447 * (alpha * T) ** (1.0 / 3.0))


def hac_covariance(scores, bandwidth: float | None = None) -> tuple[np.ndarray, float]:
    """
    Return the Newey-West long-run covariance (f, f) of ``scores`` (T, f) and the bandwidth.

    ``S = G_0 + sum_(l=1..L) (1 - l / (L + 1)) (G_l + G_l^t)``, ``G_l = sum_t g_t g_(t-l)^t``
    (Bartlett weights, so S is positive semidefinite), ``L = floor(bandwidth)``; the bandwidth
    [samples] is :func:`andrews_bandwidth` when not given. The covariance of a least-squares
    estimate with design ``A`` is then ``(A^t A)^-1 S (A^t A)^-1``.
    """
    g = np.asarray(scores, dtype=float)
    T = g.shape[0]
    if bandwidth is None:
        bandwidth = andrews_bandwidth(g)
    L = int(min(math.floor(bandwidth), T - 1))
    if L == 0:
        S = g.T @ g
    else:
        # sum_l (L + 1 - |l|) G_l = sum_t B_t B_t^t, B_t the sums of L + 1 consecutive scores
        # of the zero-padded series: one product instead of L.
        padded = np.concatenate([np.zeros((L, g.shape[1])), g, np.zeros((L, g.shape[1]))])
        sums = np.concatenate([np.zeros((1, g.shape[1])), np.cumsum(padded, axis=0)])
        B = sums[L + 1:] - sums[:-(L + 1)]
        S = B.T @ B / (L + 1.0)
    return 0.5 * (S + S.T), float(bandwidth)


def fit_covariance(Y, y, keep, columns, sigma, x_free, free, start_b, bandwidth):
    """
    Return the HAC covariance (f, f) of a weighted fit and its bandwidth [samples].

    ``Y`` (n, 6, P) the regressor, ``y`` (n, 6) the efforts, ``keep`` (n, 6) the rows of the fit,
    ``columns`` (r,) the base representatives, ``sigma`` (6,) the channel weights' noise,
    ``x_free`` the estimate of the ``free`` (r,) ones, the others held at ``start_b`` (r,);
    ``bandwidth`` [samples] or None (:func:`andrews_bandwidth`).

    The scores of sample t are ``g_t = sum_j a_tj e_tj`` over the channels j it keeps (``a_tj``
    the weighted row of the free base columns, ``e_tj`` its weighted residual), so the
    covariance is also consistent for residuals correlated between motors at one instant;
    ``Cov = M^-1 S M^-1`` with ``M = sum a a^t`` and ``S`` :func:`hac_covariance` of ``g``.
    """
    cols = np.asarray(columns)
    A = Y[:, :, cols[free]] / sigma[None, :, None]  # (n, 6, f)
    fixed = Y[:, :, cols[~free]] @ start_b[~free] if (~free).any() else 0.0
    e = (y - fixed - Y[:, :, cols[free]] @ x_free) / sigma[None, :]
    w = keep.astype(float)
    g = np.einsum('ntf,nt->nf', A, e * w)
    Aw = (A * w[..., None]).reshape(-1, A.shape[-1])
    M = Aw.T @ A.reshape(-1, A.shape[-1])
    S, L = hac_covariance(g, bandwidth)
    d = np.sqrt(np.diag(M))  # the columns' scales differ by 1e6 (J_m against a mass)
    Minv = linalg.inv(M / np.outer(d, d)) / np.outer(d, d)
    cov = Minv @ S @ Minv
    return 0.5 * (cov + cov.T), L


def rest_correction(start, states, polyorder: int):
    """
    Return ``dY_F`` (N, 6, 20): the matched mean minus the value of the rest's force columns.

    The force regressor is affine in the platform's acceleration: ``Y_F = Y_acc(q, a) +
    Y_F(q, v, 0)``. The acceleration part already is the matched mean (the SG acceleration is);
    the rest (gravity, velocity products) is evaluated at the sample and is taken through the
    same kernel here, as the torque is. NaN where the kernel reaches a sample without a
    trustworthy state. ``start``: the known constants (PlatformParameters), ``states``: the log's
    :class:`~stewart_dynamics.identification.LogStates` (R_b, SI). The drive's inertia column
    needs no such correction: the matched mean of a leg's acceleration is the SG second
    derivative of its length itself (:func:`identify_motor_log`).
    """
    n = states.valid.size
    idx = np.flatnonzero(states.valid)
    p, q, v, w, _, _ = states.state(idx)
    zero = np.zeros_like(v)
    Y0 = np.full((n, 6, 20), np.nan)
    Y0[idx] = regressor.leg_force_regressor(start, p, q, v, w, zero, zero)
    return matched_series(Y0, states.window, polyorder, 'sample') - Y0


def as_raw_noise(result, window: int, polyorder: int):
    """
    Return ``result`` with ``noise_std`` and ``relative_rms`` of the log's efforts themselves.

    The fit's residual is that of the matched efforts, whose white-noise gain is ``|w|`` (the
    kernel's weights, :func:`~stewart_dynamics.identification.matched.matched_weights`):
    the residual is divided by it, so the figures are those of white effort noise.
    """
    if result.hold is None:
        return result
    gain = float(np.linalg.norm(matched_weights(window, polyorder, result.hold)))
    return dataclasses.replace(result, noise_std=result.noise_std / gain,
                               relative_rms=result.relative_rms / gain)

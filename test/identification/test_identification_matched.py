"""
The matched torques, the low-speed rows and the HAC covariance of the identification (issue 12).

Analytic cases for the kernel (a held acceleration, a cubic one), the Newey-West sum against its
definition, and the statistics of the standard deviations on logs the model itself generates
with white noise: their z-scores look standard normal and they are not inflated.
"""

import numpy as np
import pytest

from stewart_dynamics import identification as ident
from stewart_dynamics import PlatformModel, PlatformParameters
from stewart_dynamics.identification import matched
from stewart_dynamics.identification.excitation import multisine_excitation
from stewart_dynamics.model import drive
from stewart_dynamics.model import regressor as rg

RATE = 500.0
DT = 1.0 / RATE


@pytest.mark.parametrize('window', [51, 101])
def test_sg_acceleration_is_the_matched_mean_of_a_held_acceleration(window):
    """
    A piecewise-constant acceleration (a held force): a_SG(t_n) is its zoh-matched mean exactly.

    The positions are the exact double integral of ``a_m`` held over ``[t_m, t_(m+1))``.
    """
    rng = np.random.default_rng(4)
    n = 600
    a = rng.normal(size=n)
    v = np.concatenate([[0.3], 0.3 + np.cumsum(a * DT)])
    x = np.concatenate([[0.8], 0.8 + np.cumsum(0.5 * (v[:-1] + v[1:]) * DT)])
    a_sg = ident.savgol(x, window, 6, 2, DT)[:n]
    a_m = matched.matched_series(a, window, 6, 'zoh')
    h = window // 2
    inner = slice(h, n - h)
    np.testing.assert_allclose(a_sg[inner], a_m[inner], rtol=0, atol=1e-11)
    assert np.isnan(a_m[:h]).all() and np.isnan(a_m[n - h:]).all()
    # The raw held acceleration is not what the differentiator sees (the test can fail).
    assert np.abs(a_sg[inner] - a[inner]).max() > 0.5


def test_sample_weights_are_exact_for_a_cubic_acceleration():
    """The position a quintic: a_SG is the exact acceleration, the sample-matched one too."""
    t = np.arange(400) * DT
    c = np.array([0.8, 0.1, -0.4, 0.9, -1.3, 0.7])
    x = sum(ck * t**k for k, ck in enumerate(c))
    a = sum(k * (k - 1) * ck * t ** (k - 2) for k, ck in enumerate(c) if k >= 2)
    a_m = matched.matched_series(a, 51, 6, 'sample')
    a_sg = ident.savgol(x, 51, 6, 2, DT)
    np.testing.assert_allclose(a_m[25:-25], a[25:-25], rtol=0, atol=1e-9)
    np.testing.assert_allclose(a_sg[25:-25], a[25:-25], rtol=0, atol=1e-9)


def _kinked_motion(n, seed):
    """Return x, v, midpoint v of an acceleration linear per interval, jumping between."""
    rng = np.random.default_rng(seed)
    a0 = rng.normal(size=n)  # a(t) = a0_m + s_m (t - t_m) on [t_m, t_(m+1))
    s = rng.normal(size=n) * 50.0
    dv = a0 * DT + 0.5 * s * DT**2
    v = np.concatenate([[0.3], 0.3 + np.cumsum(dv)])
    dx = v[:-1] * DT + 0.5 * a0 * DT**2 + s * DT**3 / 6.0
    x = np.concatenate([[0.8], 0.8 + np.cumsum(dx)])
    # the rate at each interval's midpoint, for Simpson's rule
    v_mid = v[:-1] + 0.5 * a0 * DT + 0.125 * s * DT**2
    return x[:n], v[:n], v_mid[:n - 1]


def test_matched_rates_are_the_exact_kernel_mean_of_a_kinked_rate():
    """
    Under a held torque the rate has a kink at every stamp: the length-and-rate rule is exact.

    The reference integrates K_n v over each interval by Simpson's rule, exact here (K_n is
    linear, v quadratic within an interval); the cubic 'sample' rule of the rates alone misses
    dt / 12 of every jump of the acceleration.
    """
    n, window = 500, 51
    h = window // 2
    x, v, v_mid = _kinked_motion(n, seed=5)
    f = matched.acceleration_kernel(window, 6)
    exact = np.full(n, np.nan)
    for k in range(h + 1, n - h - 1):
        K = np.zeros(n)
        K[k - h:k + h + 1] = f / DT
        exact[k] = np.sum(DT / 6.0 * (K[:-1] * v[:-1] + (K[:-1] + K[1:]) * 2.0 * v_mid
                                      + K[1:] * v[1:]))
    got = matched.matched_rates(x, v, window, 6, DT)
    inner = slice(h + 1, n - h - 1)
    np.testing.assert_allclose(got[inner], exact[inner], rtol=0, atol=1e-12)
    assert np.isnan(got[:h + 1]).all() and np.isnan(got[n - h - 1:]).all()
    cubic = matched.matched_series(v, window, 6, 'sample')
    assert np.abs(cubic[inner] - exact[inner]).max() > 1e-7  # the rule it replaces is off


def test_matched_rates_are_exact_for_a_smooth_motion():
    """A quartic length: the kernel mean of its cubic rate, from lengths and rates, to 1e-12."""
    t = np.arange(400) * DT
    c = np.array([0.8, 0.1, -0.4, 0.9, -1.3])
    x = sum(ck * t**k for k, ck in enumerate(c))
    v = sum(k * ck * t ** (k - 1) for k, ck in enumerate(c) if k >= 1)
    got = matched.matched_rates(x[:, None], v[:, None], 51, 6, DT)[:, 0]
    ref = matched.matched_series(v, 51, 6, 'sample')  # exact for a cubic rate
    np.testing.assert_allclose(got[26:-26], ref[26:-26], rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match='one shape'):
        matched.matched_rates(x, v[:-1], 51, 6, DT)


def test_matched_accelerations_are_the_sg_of_the_lengths_and_keep_a_nan_local():
    """The drive's inertia column: the SG second derivative, a lost sample spoils its windows."""
    x, _, _ = _kinked_motion(500, seed=6)
    x = np.stack([x, 2.0 * x], axis=1)
    got = matched.matched_accelerations(x, 51, 6, DT)
    np.testing.assert_allclose(got[25:-25], ident.savgol(x, 51, 6, 2, DT)[25:-25], rtol=0,
                               atol=1e-9)
    x[200, 0] = np.nan
    lost = matched.matched_accelerations(x, 51, 6, DT)
    assert np.isnan(lost[175:226, 0]).all() and np.isfinite(lost[25:175, 0]).all()
    assert np.isfinite(lost[226:-25, 0]).all() and np.isfinite(lost[25:-25, 1]).all()
    np.testing.assert_array_equal(lost[25:-25, 1], got[25:-25, 1])


def test_acceleration_kernel_sums_to_one_and_reproduces_the_sg_weights():
    f = matched.acceleration_kernel(51, 6)
    c = ident.savgol_coefficients(51, 6, 2, 1.0)
    np.testing.assert_allclose(f[:-2] - 2 * f[1:-1] + f[2:], c[1:-1], atol=1e-15)
    assert f.sum() == pytest.approx(1.0, abs=1e-13) and f[0] == 0.0 and f[-1] == 0.0
    for hold in matched.HOLDS:
        assert matched.matched_weights(51, 6, hold).sum() == pytest.approx(1.0, abs=1e-13)
    with pytest.raises(ValueError, match='hold'):
        matched.matched_weights(51, 6, 'foh')


def test_hac_covariance_is_the_bartlett_sum():
    rng = np.random.default_rng(0)
    g = rng.normal(size=(700, 3)) @ np.array([[1.0, 0.2, 0.0], [0.0, 1.0, 0.5], [0.0, 0.0, 2.0]])
    S, L = matched.hac_covariance(g, 12.7)
    assert L == 12.7
    ref = g.T @ g
    for lag in range(1, 13):
        G = g[lag:].T @ g[:-lag]
        ref += (1.0 - lag / 13.0) * (G + G.T)
    np.testing.assert_allclose(S, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
    S0, _ = matched.hac_covariance(g, 0.5)
    np.testing.assert_allclose(S0, g.T @ g, rtol=1e-13)


def test_andrews_bandwidth_of_an_ar1_series():
    """
    Check the plug-in on AR(1) series.

    For AR(1), ``alpha = 4 rho^2 / ((1 - rho)^2 (1 + rho)^2)``, bandwidth ``1.1447 (alpha
    T)^(1/3)``.
    """
    rng = np.random.default_rng(1)
    rho, T = 0.9, 200_000
    e = rng.normal(size=T)
    x = np.empty(T)
    x[0] = e[0]
    for k in range(1, T):
        x[k] = rho * x[k - 1] + e[k]
    alpha = 4 * rho**2 / ((1 - rho) ** 2 * (1 + rho) ** 2)
    expect = 1.1447 * (alpha * T) ** (1 / 3)
    assert matched.andrews_bandwidth(x[:, None]) == pytest.approx(expect, rel=0.05)
    assert matched.andrews_bandwidth(e[:, None]) < 5.0  # white: (almost) no lags


def test_low_speed_rows_cover_the_window_around_a_standstill():
    rates = np.full((40, 6), 0.1)
    rates[20, 2] = 0.004  # below 5 v_c = 5 mm/s
    out = matched.low_speed_rows(rates, 1e-3, 3)
    assert out[:, [0, 1, 3, 4, 5]].sum() == 0
    np.testing.assert_array_equal(np.flatnonzero(out[:, 2]), np.arange(17, 24))


# --- the standard deviations on the model's own logs -----------------------------------------

START = PlatformParameters.default()
TRUE = START.replace(platform_mass=3.9, platform_inertia=[0.4875, 0.24375, 0.24375],
                     platform_com=[0.01, -0.02, 0.04], piston_mass=1.1,
                     actuator_viscous_friction=35.0, actuator_coulomb_friction=8.0,
                     actuator_rotor_inertia=1.3e-4)


@pytest.fixture(scope='module')
def fits():
    """Three logs of the model (white torque noise 1 %, encoders 2e-5 rad), seeds 7-9."""
    trajectory = multisine_excitation(START, duration=40.0, rate=RATE, seed=1,
                                      report_condition=False)
    out = PlatformModel(TRUE, backend='numpy').inverse_dynamics(*trajectory.state())
    r = drive.transmission_ratio(START.actuator_screw_lead, START.actuator_gear_ratio)
    sigma = 0.01 * np.sqrt(np.mean(out.motor_torques**2, axis=0))
    results = []
    for seed in (7, 8, 9):
        rng = np.random.default_rng(seed)
        tau = out.motor_torques + rng.normal(size=out.motor_torques.shape) * sigma
        theta = out.motor_positions + rng.normal(0.0, 2e-5, out.motor_positions.shape)
        fit = ident.identify_motor_log(START, RATE, theta, tau, out.motor_velocities)
        # The white-noise OLS of the same rows without the matching: the efficient estimator.
        states = ident.states_from_lengths(START, START.actuator_zero_length + r * theta, RATE)
        u = fit.used
        ols = ident.identify_states(START, states.state(u), tau[u],
                                    rates=r * out.motor_velocities[u], exclude=~fit.kept,
                                    hac=False, consistent=False)
        results.append((fit, ols))
    return results


def test_z_scores_on_the_models_own_log_look_standard_normal(fits):
    """
    57 z-scores (19 base parameters, 3 seeds): about 68 % within 1 sigma, all within 3.5.

    Measured: 60 % within 1 sigma, 89 % within 2, the largest 3.0. Inflated sigmas would put
    nearly all within 1 sigma, too small ones far fewer.
    """
    z = []
    for fit, _ in fits:
        k = fit.determined
        truth = fit.base.base_vector(rg.parameter_vector(TRUE))
        z.extend((fit.estimate[k] - truth[k]) / fit.std[k])
    z = np.array(z)
    assert z.size >= 15 * 3
    assert 0.45 <= np.mean(np.abs(z) < 1.0) <= 0.85, np.round(z, 2)
    assert np.abs(z).max() < 3.5


def test_hac_sigmas_are_not_inflated(fits):
    """
    On white noise the HAC std is that of the efficient fit of the same rows, within 1.5x.

    Measured: 0.85 to 1.09 of the white-noise OLS std of the unmatched fit on the same rows
    (Bartlett weights bias a long-run variance down by a few %); the naive OLS std of the matched
    fit itself would be 3 to 4 times too small, which the HAC covariance corrects.
    """
    for fit, ols in fits:
        k = fit.determined & ols.determined
        assert k.sum() >= 17
        ratio = fit.std[k] / ols.std[k]
        assert ratio.max() <= 1.5 and ratio.min() >= 0.7, np.round(ratio, 2)
        assert np.nanmax(fit.std / fit.ols_std) > 2.0  # what the naive OLS would miss
        assert fit.hac_bandwidth > fit.window

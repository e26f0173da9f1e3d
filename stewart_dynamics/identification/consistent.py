"""
A physically consistent parameter set that reproduces an estimate.

Step 7 of :mod:`stewart_dynamics.identification`: bounded nonlinear least squares on the
model's own parameters (SI; platform in R_p axes, legs in R_bi axes).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize

from stewart_dynamics.identification.base import BaseParameters
from stewart_dynamics.model import regressor
from stewart_dynamics.model.kinematics import characteristic_length
from stewart_dynamics.model.parameters import PlatformParameters

__all__ = [
    'consistent_parameters',
]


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
    L = characteristic_length(start.platform_anchors)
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

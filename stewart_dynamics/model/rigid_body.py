"""
The rigid-body values a regressor parameter vector implies: pseudo-inertia, margin, inverse map.

Split from :mod:`stewart_dynamics.model.regressor` (which re-exports these names): the
pseudo-inertia ``[[Sigma, s], [s^t, m]]`` of a body about a point, its smallest eigenvalue
(``> 0`` for a rigid body) and :func:`physical_values`, the inverse of
:func:`stewart_dynamics.model.regressor.parameter_vector`. All SI; the platform in R_p axes about
C, the legs in R_bi axes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stewart_dynamics.model.parameters import PlatformParameters

__all__ = [
    'pseudo_inertia',
    'rigid_body_margin',
    'PhysicalValues',
    'physical_values',
]


def pseudo_inertia(m: float, s: np.ndarray, I_O: np.ndarray) -> np.ndarray:
    """
    Pseudo-inertia ``[[Sigma, s], [s^t, m]]`` (4, 4) of a body about a point O.

    ``m`` [kg], ``s = m c`` (3,) the first moment about O [kg m], ``I_O`` (3, 3) the inertia about
    O [kg m^2], ``Sigma = tr(I_O)/2 U - I_O`` the second moments ``int r r^t dm``. A rigid body
    (a non-negative mass distribution) has it positive semidefinite; it is positive definite for
    any body that is not flat, which is equivalent to ``m > 0`` and an inertia about the CoM that
    is positive definite and satisfies the triangle inequality of its principal moments.
    """
    I_O = np.asarray(I_O, dtype=float)
    out = np.empty((4, 4))
    out[:3, :3] = 0.5 * np.trace(I_O) * np.eye(3) - I_O
    out[:3, 3] = out[3, :3] = s
    out[3, 3] = m
    return out


def rigid_body_margin(m: float, s: np.ndarray, I_O: np.ndarray) -> float:
    """
    Return the smallest eigenvalue of :func:`pseudo_inertia`: ``> 0`` for a rigid body.

    Units mixed (kg m^2 and kg); the sign is what matters.
    """
    return float(np.linalg.eigvalsh(pseudo_inertia(m, s, I_O))[0])


@dataclass(frozen=True)
class PhysicalValues:
    """
    The model's parameters that a vector ``phi`` gives where the map is one-to-one.

    ``values`` maps :class:`~stewart_dynamics.model.parameters.PlatformParameters` field names to
    the values ``phi`` implies (platform mass, CoM, principal inertia, cylinder CoM and inertia,
    piston mass, CoM, inertia and ``k``, drive rotor inertia and friction). ``pinned`` names the
    fields taken from the reference set because ``phi`` does not hold them: ``cylinder_mass``
    (only ``m1 c1`` enters) and ``actuator_screw_inertia`` (only ``J_m`` enters; the rotor takes
    the rest). ``platform_products`` (3,) are the products of inertia about G in R_p (xy, xz, yz)
    [kg m^2]: the model takes principal moments in R_p axes only, so they must be zero for the
    values to be exact. ``margins`` maps platform, cylinder and piston to
    :func:`rigid_body_margin` (> 0: a rigid body can have these values).
    """

    values: dict
    pinned: tuple
    platform_products: np.ndarray
    margins: dict


def physical_values(phi: np.ndarray, reference: PlatformParameters) -> PhysicalValues:
    """
    Map ``phi`` (20,), (23,), (24,) back to model parameters (:func:`parameter_vector`'s inverse).

    ``g_p = (m g_p) / m``, ``I_p = diag(I_C,p - m (|g_p|^2 U - g_p g_p^t))``; ``c1 = MX1 / m1``
    with ``m1`` from ``reference``, ``I1 = [XX1, YY1 - m1 c1^2, ZZ1 - m1 c1^2]``;
    ``m2 = M2``, ``c2 = -MX2 / m2``, ``I2 = [XX2, YY2 - m2 c2^2, ZZ2 - m2 c2^2]``, ``k = K``;
    ``rotor_inertia = J_m - screw_inertia / G^2`` with the reference screw; with the Stribeck
    excess (24,) ``static_friction = F_c + (F_s - F_c)`` [N at the leg]. No validation: the
    values may be unphysical (see ``margins``); build a parameter set with
    ``reference.replace(**result.values)``.
    """
    phi = np.asarray(phi, dtype=float)
    if phi.shape not in ((20,), (23,), (24,)):
        raise ValueError(f'phi must have shape (20,), (23,) or (24,), got {phi.shape}')
    m, s = phi[0], phi[1:4]
    I_C = np.array([[phi[4], phi[5], phi[6]], [phi[5], phi[7], phi[8]], [phi[6], phi[8], phi[9]]])
    g = s / m
    I_G = I_C - m * (g @ g * np.eye(3) - np.outer(g, g))
    m1 = reference.cylinder_mass
    c1 = phi[10] / m1
    I1 = np.array([phi[11], phi[12] - m1 * c1**2, phi[13] - m1 * c1**2])
    m2 = phi[14]
    c2 = -phi[15] / m2
    I2 = np.array([phi[16], phi[17] - m2 * c2**2, phi[18] - m2 * c2**2])
    values = {
        'platform_mass': m,
        'platform_com': g,
        'platform_inertia': np.diag(I_G).copy(),
        'cylinder_com': c1,
        'cylinder_inertia': I1,
        'piston_mass': m2,
        'piston_com': c2,
        'piston_inertia': I2,
        'piston_inertia_length_coeff': phi[19],
    }
    pinned = ('cylinder_mass',)
    if phi.shape[0] >= 23:
        values['actuator_rotor_inertia'] = phi[20] - (
            reference.actuator_screw_inertia / reference.actuator_gear_ratio**2
        )
        values['actuator_viscous_friction'] = phi[21]
        values['actuator_coulomb_friction'] = phi[22]
        if phi.shape == (24,):
            values['actuator_static_friction'] = phi[22] + phi[23]
        pinned += ('actuator_screw_inertia',)
    margins = {
        'platform': rigid_body_margin(m, s, I_C),
        'cylinder': rigid_body_margin(m1, np.array([phi[10], 0, 0]), np.diag(phi[11:14])),
        'piston': rigid_body_margin(m2, np.array([phi[15], 0, 0]), np.diag(phi[16:19])),
    }
    return PhysicalValues(
        values=values,
        pinned=pinned,
        platform_products=np.array([I_G[0, 1], I_G[0, 2], I_G[1, 2]]),
        margins=margins,
    )

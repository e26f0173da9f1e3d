"""
The inverse dynamic model as a regressor, linear in its inertial and friction parameters.

The actuator forces of eq. (97) and the motor torques of the drive model (``docs/drive.md``) are

* ``Gamma = Y_F(state) phi_F``, ``Y_F`` (N, 6, 20): platform and leg parameters;
* ``tau_m = Y_tau(state, branch) phi_tau``, ``Y_tau`` (N, 6, 23): the same and the drive's ``J_m``,
  ``b``, ``F_c``; with ``stribeck=True`` (N, 6, 24), one more column for the Stribeck excess
  ``F_s - F_c`` at the known Stribeck speed ``v_s``.

built from the model's own kinematics
(:func:`stewart_dynamics.model.kinematics.segment_kinematics`) and checked against
:meth:`stewart_dynamics.model.model.PlatformModel.inverse_dynamics` by
``test/model/test_regressor.py``. Batch first, legs next: ``Y[n, i, k]`` is the contribution of
parameter k to leg (or motor) i at sample n.

The parameter vector (:data:`FORCE_PARAMETERS`, :data:`TORQUE_PARAMETERS`), all SI:

* platform, about C in R_p axes (10): ``m``; the first moments ``m g_p`` (3) [kg m]; the inertia
  about C, ``I_C,p = I_p + m (|g_p|^2 U - g_p g_p^t)`` (6: xx, xy, xz, yy, yz, zz) [kg m^2]. The
  wrench the legs apply at C is (eqs. 88-93, with ``r = R g_p``, ``a_g = a_C - g``)
  ``f = m a_g + alpha x (m r) + omega x (omega x (m r))`` and
  ``n_C = R (I_C,p alpha_p + omega_p x I_C,p omega_p) + (m r) x a_g``, ``alpha_p = R^t alpha``,
  ``omega_p = R^t omega``: linear in the ten.
* each leg (10, the same on all legs), in leg-frame R_bi axes. Both links turn with the leg angular
  velocity ``omega`` (``omega_dot = omega_dot_bias + J_w Q_ddot``). Link 1 (cylinder) about the
  fixed point A_i: first moment ``MX1 = m1 c1`` [kg m] and inertia ``XX1, YY1, ZZ1`` about A_i,
  ``diag(I1) + m1 c1^2 diag(0, 1, 1)``. Link 2 (piston) about B_i, whose acceleration is
  ``a_B = -g + dJ_Bi^v/dt Q_dot + J_Bi^v Q_ddot`` (leg frame): mass ``M2 = m2``, first moment
  ``MX2 = -m2 c2`` [kg m] (the CoM is ``c2`` behind B_i), inertia ``XX2, YY2, ZZ2`` about B_i at
  ``l = l0``, ``diag(I2) + m2 c2^2 diag(0, 1, 1)``, and the Table 1 growth coefficient ``K = k``
  [kg] of ``k (l - l0)^2`` on the transverse moments (``l0`` is known). A body with mass ``m``,
  first moment ``s`` and inertia ``I_O`` about its origin O has the wrench (eqs. 77-81 moved to O)
  ``f = m a_O + omega_dot x s + omega x (omega x s)``,
  ``n_O = I_O omega_dot + omega x I_O omega + s x a_O``, and its joint forces are
  ``D = J_w^t n_O + J_v^t f`` (eq. 82; ``J_v = 0`` for the cylinder, ``J_Bi^v`` of eq. 25,
  corrected, for the piston). ``m1`` alone never enters: the cylinder turns about a fixed point.
  The leg moves ``D_i`` to B_i as ``(J_Bi^v)^-t D_i`` (eq. 87) and to C as in eqs. (94)-(96).
* the drive (3): the reflected inertia ``J_m`` [kg m^2], the viscous ``b`` [N s/m] and Coulomb
  ``F_c`` [N] friction, with ``tau_m = J_m dl2/r + (r / eta or r eta) (Gamma + b dl +
  F_c tanh(dl / v_c))``. The lead, gear ratio, efficiency and smoothing speed ``v_c`` are known.
  The optional Stribeck term (:func:`stewart_dynamics.model.drive.friction_forces`) adds
  ``(F_s - F_c) exp(-(dl / v_s)^2) tanh(dl / v_c)`` to the friction: linear in ``F_s - F_c``
  at a known ``v_s``, column 23 (``stribeck=True``). Without it the regressor equals the model
  only where ``actuator.static_friction`` is 0 (off).
  The efficiency branch (``/ eta`` where the motor drives the load, ``F_load dl >= 0``, ``* eta``
  where the load back-drives it) makes ``tau_m`` piecewise linear; the regressor takes the branch
  as an input (``drives``), see :func:`drive_branch`.

Then ``J_inv^t Gamma = W`` (eq. 97) with ``W`` linear in ``phi``: each column of ``Y_F`` solves
``J_inv^t y = W_k``, ``W_k`` the wrench of a unit parameter k.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stewart_dynamics.model import drive
from stewart_dynamics.model.kinematics import (
    characteristic_length,
    inverse_jacobian,
    J_Bv_inv_transpose_apply,
    normalize_quaternions,
    quaternion_to_rotation,
    segment_kinematics,
    to_leg_frame,
)
from stewart_dynamics.model.parameters import PlatformParameters
from stewart_dynamics.model.rigid_body import (  # re-exported: part of this module's API
    physical_values,
    PhysicalValues,
    pseudo_inertia,
    rigid_body_margin,
)

__all__ = [
    'RegressorParameter',
    'PLATFORM_PARAMETERS',
    'LEG_PARAMETERS',
    'DRIVE_PARAMETERS',
    'FORCE_PARAMETERS',
    'TORQUE_PARAMETERS',
    'STRIBECK_PARAMETER',
    'parameter_names',
    'parameter_vector',
    'parameter_scales',
    'leg_force_regressor',
    'motor_torque_regressor',
    'torque_regressor_from_forces',
    'friction_basis',
    'drive_branch',
    'leg_motion',
    'pseudo_inertia',
    'rigid_body_margin',
    'PhysicalValues',
    'physical_values',
]


@dataclass(frozen=True)
class RegressorParameter:
    """One entry of the parameter vector: ``name``, ``unit``, ``description`` (definition)."""

    name: str
    unit: str
    description: str


PLATFORM_PARAMETERS: tuple[RegressorParameter, ...] = (
    RegressorParameter('platform.m', 'kg', 'platform mass m'),
    RegressorParameter('platform.mx', 'kg m', 'first moment m g_p, x of R_p (g_p: C->G)'),
    RegressorParameter('platform.my', 'kg m', 'first moment m g_p, y of R_p'),
    RegressorParameter('platform.mz', 'kg m', 'first moment m g_p, z of R_p'),
    RegressorParameter('platform.Ixx', 'kg m^2', 'inertia about C in R_p axes, xx'),
    RegressorParameter('platform.Ixy', 'kg m^2', 'inertia about C in R_p axes, xy'),
    RegressorParameter('platform.Ixz', 'kg m^2', 'inertia about C in R_p axes, xz'),
    RegressorParameter('platform.Iyy', 'kg m^2', 'inertia about C in R_p axes, yy'),
    RegressorParameter('platform.Iyz', 'kg m^2', 'inertia about C in R_p axes, yz'),
    RegressorParameter('platform.Izz', 'kg m^2', 'inertia about C in R_p axes, zz'),
)
LEG_PARAMETERS: tuple[RegressorParameter, ...] = (
    RegressorParameter('cylinder.MX', 'kg m', 'cylinder first moment m1 c1 about A_i, leg axis'),
    RegressorParameter('cylinder.XX', 'kg m^2', 'cylinder inertia about A_i, leg axis (I1x)'),
    RegressorParameter('cylinder.YY', 'kg m^2', 'cylinder inertia about A_i, y (I1y + m1 c1^2)'),
    RegressorParameter('cylinder.ZZ', 'kg m^2', 'cylinder inertia about A_i, z (I1z + m1 c1^2)'),
    RegressorParameter('piston.M', 'kg', 'piston mass m2'),
    RegressorParameter('piston.MX', 'kg m', 'piston first moment -m2 c2 about B_i along the leg'),
    RegressorParameter('piston.XX', 'kg m^2', 'piston inertia about B_i, leg axis (I2x)'),
    RegressorParameter('piston.YY', 'kg m^2', 'piston inertia about B_i at l0, y (I2y + m2 c2^2)'),
    RegressorParameter('piston.ZZ', 'kg m^2', 'piston inertia about B_i at l0, z (I2z + m2 c2^2)'),
    RegressorParameter('piston.K', 'kg', 'growth k of the transverse piston inertia k (l - l0)^2'),
)
DRIVE_PARAMETERS: tuple[RegressorParameter, ...] = (
    RegressorParameter('drive.J', 'kg m^2', 'drive inertia at the motor, rotor + screw / G^2'),
    RegressorParameter('drive.b', 'N s/m', 'viscous friction at the leg'),
    RegressorParameter('drive.Fc', 'N', 'Coulomb friction at the leg (tanh law, v_c known)'),
)
#: The optional 24th column of :func:`motor_torque_regressor` (``stribeck=True``).
STRIBECK_PARAMETER = RegressorParameter(
    'drive.Fs-Fc', 'N', 'Stribeck excess F_s - F_c at the leg (exp law, v_s and v_c known)')
#: The parameters of :func:`leg_force_regressor` (20), in column order.
FORCE_PARAMETERS = PLATFORM_PARAMETERS + LEG_PARAMETERS
#: The parameters of :func:`motor_torque_regressor` (23), in column order.
TORQUE_PARAMETERS = FORCE_PARAMETERS + DRIVE_PARAMETERS


def _parameters(with_drive: bool, stribeck: bool) -> tuple[RegressorParameter, ...]:
    if not with_drive:
        return FORCE_PARAMETERS
    return TORQUE_PARAMETERS + ((STRIBECK_PARAMETER,) if stribeck else ())


def parameter_names(with_drive: bool = True, stribeck: bool = False) -> tuple[str, ...]:
    """Names of the columns of :func:`motor_torque_regressor` (or, without the drive, forces)."""
    return tuple(p.name for p in _parameters(with_drive, stribeck))


def parameter_vector(
    params: PlatformParameters, with_drive: bool = True, stribeck: bool = False
) -> np.ndarray:
    """
    Return ``phi`` (23,) (or (20,) without the drive) of a parameter set, module docstring order.

    With ``stribeck`` (and the drive) (24,): the last entry is the Stribeck excess ``F_s - F_c``
    [N] of :func:`stewart_dynamics.model.drive.stribeck_amplitude` (0 when it is off).

    Platform: ``I_C,p = diag(I_p) + m (|g_p|^2 U - g_p g_p^t)``; cylinder ``m1 c1`` and
    ``diag(I1) + m1 c1^2 diag(0, 1, 1)``; piston ``m2``, ``-m2 c2``,
    ``diag(I2) + m2 c2^2 diag(0, 1, 1)``, ``k``; drive ``J_m`` (:func:`drive.reflected_inertia`),
    viscous and Coulomb friction.
    """
    p = params
    m, g = p.platform_mass, np.asarray(p.platform_com, dtype=float)
    I_C = np.diag(p.platform_inertia) + m * (g @ g * np.eye(3) - np.outer(g, g))
    m1, c1, I1 = p.cylinder_mass, p.cylinder_com, p.cylinder_inertia
    m2, c2, I2 = p.piston_mass, p.piston_com, p.piston_inertia
    phi = [
        m, *(m * g),
        I_C[0, 0], I_C[0, 1], I_C[0, 2], I_C[1, 1], I_C[1, 2], I_C[2, 2],
        m1 * c1, I1[0], I1[1] + m1 * c1**2, I1[2] + m1 * c1**2,
        m2, -m2 * c2, I2[0], I2[1] + m2 * c2**2, I2[2] + m2 * c2**2,
        p.piston_inertia_length_coeff,
    ]
    if with_drive:
        phi += [
            drive.reflected_inertia(
                p.actuator_rotor_inertia, p.actuator_screw_inertia, p.actuator_gear_ratio
            ),
            p.actuator_viscous_friction,
            p.actuator_coulomb_friction,
        ]
        if stribeck:
            phi.append(drive.stribeck_amplitude(p.actuator_static_friction,
                                                p.actuator_coulomb_friction))
    return np.array(phi, dtype=float)


def parameter_scales(
    params: PlatformParameters, with_drive: bool = True, stribeck: bool = False
) -> np.ndarray:
    """
    Return a plausible size (23,) (or (20,), (24,)) of each parameter [SI], to scale and to decide.

    The size a parameter of this kind can have on a machine like ``params`` (usually START), never
    below START's own value: with ``L`` the RMS platform-anchor radius and ``l0`` the piston's
    reference length (or ``L`` if it is 0), the platform ``m``, ``m L`` (first moments) and
    ``max(mean diag I_C, m L^2)`` (all six inertia entries); the cylinder and the piston
    ``m_j l0 / 2`` (first moment) and ``max(max_k I_jk, m_j l0^2 / 12)`` (the three inertias
    about A_i or B_i), ``m2`` and ``m2 / 12`` (``K``); the drive its own ``J_m``, ``b`` and
    ``F_c`` (at least 1e-9 kg m^2, 1 N s/m and 1 N), and with ``stribeck`` ``max(F_c, 1
    N)`` (the Stribeck excess). Each entry is ``max(|phi_k|, size_k)``.
    """
    p = params
    phi = np.abs(parameter_vector(p, with_drive, stribeck))
    L = characteristic_length(p.platform_anchors)
    l0 = p.piston_inertia_length_ref if p.piston_inertia_length_ref > 0 else L
    m, m1, m2 = p.platform_mass, p.cylinder_mass, p.piston_mass
    I_p = max(float(np.mean(phi[[4, 7, 9]])), m * L**2)
    I_1 = max(float(phi[11:14].max()), m1 * l0**2 / 12.0)
    I_2 = max(float(phi[16:19].max()), m2 * l0**2 / 12.0)
    size = [m, m * L, m * L, m * L, *([I_p] * 6),
            m1 * l0 / 2.0, I_1, I_1, I_1,
            m2, m2 * l0 / 2.0, I_2, I_2, I_2, m2 / 12.0]
    if with_drive:
        size += [1e-9, 1.0, 1.0]
        if stribeck:
            size.append(max(p.actuator_coulomb_friction, 1.0))
    return np.maximum(phi, np.array(size))


def _state(position, orientation, linear_velocity, angular_velocity, linear_acceleration,
           angular_acceleration):
    arrays = []
    for name, x, width in (
        ('position', position, 3), ('orientation', orientation, 4),
        ('linear_velocity', linear_velocity, 3), ('angular_velocity', angular_velocity, 3),
        ('linear_acceleration', linear_acceleration, 3),
        ('angular_acceleration', angular_acceleration, 3),
    ):
        a = np.asarray(x, dtype=float)
        n = arrays[0].shape[0] if arrays else None
        if a.ndim != 2 or a.shape[1] != width or (n is not None and a.shape[0] != n):
            raise ValueError(f'{name} must have shape ({"N" if n is None else n}, {width}), '
                             f'got {a.shape}')
        if not np.isfinite(a).all():
            raise ValueError(f'{name} contains a non-finite number')
        arrays.append(a)
    return arrays


def _inertia_moments(w: np.ndarray, dw: np.ndarray) -> np.ndarray:
    """
    Moments ``I dw + w x (I w)`` of the diagonal unit inertias ``e_k e_k^t``, (3, ..., 3).

    ``w``, ``dw`` (..., 3) angular velocity and acceleration; entry k is the moment per unit of
    the k-th principal moment.
    """
    out = []
    for k in range(3):
        e = np.zeros(3)
        e[k] = 1.0
        out.append(dw[..., k:k + 1] * e + w[..., k:k + 1] * np.cross(w, e))
    return np.stack(out)


def leg_force_regressor(
    params: PlatformParameters,
    position, orientation, linear_velocity, angular_velocity, linear_acceleration,
    angular_acceleration,
) -> np.ndarray:
    """
    Return ``Y_F`` (N, 6, 20), ``Gamma = Y_F @ phi_F`` (eq. 97), columns :data:`FORCE_PARAMETERS`.

    The state is a batch as for :meth:`PlatformModel.inverse_dynamics` (R_b, SI, quaternions
    (x, y, z, w)). From ``params`` only the known constants are used: the anchors, gravity and the
    piston's ``l0``. Raises ValueError for bad shapes or non-finite input and where the kinematics
    does (degenerate leg, U-joint singularity); a singular inverse Jacobian gives inf or NaN.
    """
    state, R, kin = _kinematics(params, position, orientation, linear_velocity, angular_velocity,
                                linear_acceleration, angular_acceleration)
    return _force_regressor(params, state, R, kin)


def _kinematics(params: PlatformParameters, *state):
    """Return the checked state ``(p, q, v, w, a, al)``, ``R`` (N, 3, 3) and the leg kinematics."""
    p, q, v, w, a, al = _state(*state)
    R = quaternion_to_rotation(normalize_quaternions(q))
    kin = segment_kinematics(params.base_anchors, params.platform_anchors, p, R, v, w, a, al)
    return (p, q, v, w, a, al), R, kin


def _force_regressor(params: PlatformParameters, state, R, kin) -> np.ndarray:
    """Return ``Y_F`` (N, 6, 20) of a state whose rotation and kinematics are computed."""
    p, _, v, w, a, al = state
    n = p.shape[0]
    g = np.asarray(params.gravity, dtype=float)

    # --- platform (eqs. 88-93): wrench [n_C; f] in R_b of each unit parameter, (10, N, 6) -------
    a_g = a - g
    W_p = np.zeros((10, n, 6))
    W_p[0, :, 3:] = a_g
    for k in range(3):
        Rk = R[:, :, k]  # R e_k: a unit first moment along x_p, y_p, z_p, in R_b
        W_p[1 + k, :, :3] = np.cross(Rk, a_g)
        W_p[1 + k, :, 3:] = np.cross(al, Rk) + np.cross(w, np.cross(w, Rk))
    w_p = np.einsum('nji,nj->ni', R, w)
    al_p = np.einsum('nji,nj->ni', R, al)
    for k, (i, j) in enumerate(((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))):
        E = np.zeros((3, 3))
        E[i, j] = E[j, i] = 1.0
        moment_p = al_p @ E + np.cross(w_p, w_p @ E)  # E is symmetric: E x = x E
        W_p[4 + k, :, :3] = np.einsum('nij,nj->ni', R, moment_p)

    # --- legs (eqs. 74-87), leg frame: joint forces D of each unit parameter, (10, N, 6, 3) ----
    g_leg = to_leg_frame(kin.R_bi, np.broadcast_to(g, kin.r_b.shape))
    l, sg, cg = kin.l, kin.s_gamma, kin.c_gamma
    l_dd, b_dd, g_dd = kin.Q_ddot[..., 0], kin.Q_ddot[..., 1], kin.Q_ddot[..., 2]
    omega = kin.omega
    omega_dot = kin.omega_dot_bias + np.stack([sg * b_dd, cg * b_dd, g_dd], axis=-1)
    a_A = -g_leg
    a_B = -g_leg + kin.a_B_bias + np.stack([l_dd, l * g_dd, -l * cg * b_dd], axis=-1)
    e_x = np.zeros_like(omega)
    e_x[..., 0] = 1.0

    def J_w_t(m_):  # J_w^t n: [0, sg n_x + cg n_y, n_z]
        return np.stack([np.zeros_like(l), sg * m_[..., 0] + cg * m_[..., 1], m_[..., 2]], -1)

    def J_v_t(f_):  # (J_Bi^v)^t f in leg components: [f_x, -l cg f_z, l f_y]
        return np.stack([f_[..., 0], -l * cg * f_[..., 2], l * f_[..., 1]], axis=-1)

    inertia = np.stack([J_w_t(m_) for m_ in _inertia_moments(omega, omega_dot)])  # (3, N, 6, 3)
    D = np.zeros((10, n, 6, 3))
    D[0] = J_w_t(np.cross(e_x, a_A))  # cylinder.MX
    D[1:4] = inertia  # cylinder.XX, YY, ZZ
    D[4] = J_v_t(a_B)  # piston.M
    D[5] = J_v_t(np.cross(omega_dot, e_x) + np.cross(omega, np.cross(omega, e_x))) + J_w_t(
        np.cross(e_x, a_B)
    )  # piston.MX
    D[6:9] = inertia  # piston.XX, YY, ZZ
    D[9] = (l - params.piston_inertia_length_ref)[..., None] ** 2 * (inertia[1] + inertia[2])
    h_leg = J_Bv_inv_transpose_apply(l, cg, D)  # (10, N, 6, 3) force at B_i, leg frame
    h = np.einsum('nkij,pnkj->pnki', kin.R_bi, h_leg)  # in R_b
    W_l = np.concatenate([np.cross(kin.r_b, h).sum(axis=2), h.sum(axis=2)], axis=-1)

    W = np.concatenate([W_p, W_l]).transpose(1, 2, 0)  # (N, 6, 20)
    J_inv = inverse_jacobian(kin.r_b, kin.n)
    return np.linalg.solve(np.swapaxes(J_inv, -1, -2), W)


def leg_motion(params: PlatformParameters, position, orientation, linear_velocity,
               angular_velocity, linear_acceleration, angular_acceleration):
    """
    Return ``(l, dl/dt, d2l/dt2)``, each (N, 6) [m, m/s, m/s^2], of a batch of states.

    The leg motion of eqs. (3)-(54), as in :meth:`PlatformModel.inverse_dynamics`; ``params``
    gives the anchors.
    """
    _, _, kin = _kinematics(params, position, orientation, linear_velocity, angular_velocity,
                            linear_acceleration, angular_acceleration)
    return kin.l, kin.Q_dot[..., 0], kin.Q_ddot[..., 0]


def drive_branch(
    params: PlatformParameters, forces: np.ndarray, rates: np.ndarray
) -> np.ndarray:
    """
    Return ``drives`` (N, 6) bool: True where the motor drives the load, ``F_load dl/dt >= 0``.

    ``forces`` (N, 6) the actuator forces Gamma [N], ``rates`` (N, 6) dl/dt [m/s];
    ``F_load = Gamma + b dl/dt + F_c tanh(dl/dt / v_c)`` (and the Stribeck term where it is set)
    with the friction of ``params``. This is the branch the model uses
    (:func:`stewart_dynamics.model.drive.motor_torques`).
    """
    F_load = drive.load_forces(
        forces,
        rates,
        params.actuator_viscous_friction,
        params.actuator_coulomb_friction,
        params.actuator_coulomb_velocity,
        drive.stribeck_amplitude(params.actuator_static_friction,
                                 params.actuator_coulomb_friction),
        params.actuator_stribeck_velocity,
    )
    return F_load * rates >= 0.0


def motor_torque_regressor(
    params: PlatformParameters,
    position, orientation, linear_velocity, angular_velocity, linear_acceleration,
    angular_acceleration,
    drives: np.ndarray | None = None,
    rates: np.ndarray | None = None,
    force_regressor: np.ndarray | None = None,
    stribeck: bool = False,
) -> np.ndarray:
    """
    Return ``Y_tau`` (N, 6, 23), ``tau_m = Y_tau @ phi_tau``, columns :data:`TORQUE_PARAMETERS`.

    With ``stribeck`` (N, 6, 24): column 23 (:data:`STRIBECK_PARAMETER`) multiplies ``F_s - F_c``
    (see :func:`torque_regressor_from_forces`); ``v_s`` is a known constant of ``params``.

    ``tau_m = J_m (d2l/dt2) / r + r e (Gamma + b dl/dt + F_c tanh(dl/dt / v_c))`` (the torque
    of a motor with mounting sign +1; a motor with ``actuator.motor_signs`` -1 applies minus it)
    with
    ``r = screw_lead / (2 pi gear_ratio)`` and ``e = 1 / eta`` where ``drives`` else ``eta``
    (``docs/drive.md``). ``drives`` (N, 6) bool is the efficiency branch; None takes the one the
    model has with ``params`` (:func:`drive_branch`, using the inertial and friction values of
    ``params``). ``rates`` (N, 6) [m/s] are the leg rates of the friction terms, by default the
    rates of the state (pass measured ones, ``r omega_m``, to use the drive's own signal).
    ``force_regressor`` reuses a :func:`leg_force_regressor` of the same state. The known
    constants taken from ``params``: geometry, gravity, ``l0``, lead, gear ratio, efficiency and
    ``v_c``.
    """
    state, R, kin = _kinematics(params, position, orientation, linear_velocity, angular_velocity,
                                linear_acceleration, angular_acceleration)
    Y_F = _force_regressor(params, state, R, kin) if force_regressor is None else force_regressor
    kin_rates, acc = kin.Q_dot[..., 0], kin.Q_ddot[..., 0]
    rates = kin_rates if rates is None else np.asarray(rates, dtype=float)
    if rates.shape != kin_rates.shape:
        raise ValueError(f'rates must have shape {kin_rates.shape}, got {rates.shape}')
    if drives is None:
        forces = Y_F @ parameter_vector(params, with_drive=False)
        drives = drive_branch(params, forces, rates)
    return torque_regressor_from_forces(params, Y_F, rates, acc, drives, stribeck)


def torque_regressor_from_forces(
    params: PlatformParameters,
    force_regressor: np.ndarray,
    rates: np.ndarray,
    accelerations: np.ndarray,
    drives: np.ndarray,
    stribeck: bool = False,
    friction: np.ndarray | None = None,
) -> np.ndarray:
    """
    Return ``Y_tau`` (N, 6, 23) from ``Y_F`` (N, 6, 20): the drive part of the regressor.

    ``[r e Y_F, (d2l/dt2) / r, r e dl/dt, r e tanh(dl/dt / v_c)]`` with ``e = 1 / eta`` where
    ``drives`` (N, 6) bool, else ``eta``; ``rates`` and ``accelerations`` (N, 6) [m/s, m/s^2]
    (see :func:`motor_torque_regressor`). With ``stribeck`` (N, 6, 24), one more column
    ``r e exp(-(dl/dt / v_s)^2) tanh(dl/dt / v_c)``, ``v_s = actuator.stribeck_velocity``.
    ``friction`` (N, 6, 2 or 3): what the friction columns multiply instead of
    :func:`friction_basis` of ``rates`` (e.g. its matched means over a window).
    """
    Y_F = np.asarray(force_regressor, dtype=float)
    drives = np.asarray(drives, dtype=bool)
    if Y_F.ndim != 3 or Y_F.shape[1:] != (6, 20):
        raise ValueError(f'force_regressor must have shape (N, 6, 20), got {Y_F.shape}')
    for name, x in (('rates', rates), ('accelerations', accelerations), ('drives', drives)):
        if np.shape(x) != Y_F.shape[:2]:
            raise ValueError(f'{name} must have shape {Y_F.shape[:2]}, got {np.shape(x)}')
    r = drive.transmission_ratio(params.actuator_screw_lead, params.actuator_gear_ratio)
    eta = params.actuator_efficiency
    re = r * np.where(drives, 1.0 / eta, eta)
    return np.concatenate([
        re[..., None] * Y_F,
        (np.asarray(accelerations) / r)[..., None],
        re[..., None] * (friction_basis(params, rates, stribeck) if friction is None
                         else np.asarray(friction, dtype=float)),
    ], axis=-1)


def friction_basis(params: PlatformParameters, rates, stribeck: bool = False) -> np.ndarray:
    """
    Return the friction parameters' columns at the leg (N, 6, 2), (N, 6, 3) with ``stribeck``.

    ``[dl/dt, tanh(dl/dt / v_c)]`` for ``b`` [N s/m] and ``F_c`` [N], and with ``stribeck``
    ``exp(-(dl/dt / v_s)^2) tanh(dl/dt / v_c)`` for ``F_s - F_c`` [N]
    (:func:`~stewart_dynamics.model.drive.friction_forces` is their sum with the parameters);
    ``rates`` dl/dt (N, 6) [m/s], ``v_c`` and ``v_s`` from ``params``.
    """
    rates = np.asarray(rates, dtype=float)
    smooth = np.tanh(rates / params.actuator_coulomb_velocity)
    columns = [rates, smooth]
    if stribeck:
        columns.append(np.exp(-np.square(rates / params.actuator_stribeck_velocity)) * smooth)
    return np.stack(columns, axis=-1)

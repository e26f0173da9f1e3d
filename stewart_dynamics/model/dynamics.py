"""
Inverse and forward dynamics of the Gough-Stewart platform (paper section 7, eqs. 55-97).

Batched NumPy reference implementation; the readable definition of the model. ``_kernel.py``
computes the same numbers faster and is tested equal to this module.

Conventions (frames as in :mod:`stewart_dynamics.model.kinematics`):

* Gravity enters once, as a base acceleration ``-g`` (paper section 7.2 initialisation
  ``dv_0 = -g``) for the legs, and as the term ``G_C`` (eq. 93) for the platform.
* Each leg is a serial chain: link 1 (cylinder) after the U joint, origin ``A_i``; link 2 (piston)
  after the prismatic joint, origin ``B_i``. Leg quantities are in leg-frame components.
* ``phi_i`` (eq. 87) is the force exerted by leg i on the platform at ``B_i`` (the S joint
  transmits no moment); ``F_{N+1}`` (eq. 89) the resulting wrench at C, ``[moment about C; force]``
  in R_b.
* A spatial vector is ``[angular; linear]``; the platform twist is ``V_{N+1} = [omega; v_C]``.
"""

from __future__ import annotations

import numpy as np

from stewart_dynamics.model.kinematics import (
    from_leg_frame,
    J_Bv_inv_transpose_apply,
    LegKinematics,
    skew,
    to_leg_frame,
)
from stewart_dynamics.model.parameters import PlatformParameters

__all__ = [
    'spatial_inertia',
    'piston_inertia',
    'segment_inertia_matrix',
    'segment_bias_forces',
    'leg_forces_at_B',
    'platform_spatial_inertia',
    'platform_bias_forces',
    'platform_wrench',
    'actuator_forces',
    'total_wrench',
    'task_space_inertia',
]


def spatial_inertia(m: float, s: np.ndarray, I_c: np.ndarray) -> np.ndarray:
    """
    Spatial inertia of a body about a point O, ``[[I_c - m s~ s~, m s~], [-m s~, m U]]``.

    Shape (..., 6, 6).
    ``s`` (..., 3) is the CoM relative to O; ``I_c`` (..., 3, 3) the inertia about the CoM; same
    axes. Maps ``[domega; a_O]`` to ``[moment about O; force]`` (eq. 58 without velocity terms).
    """
    s_x = skew(s)
    I_c = np.asarray(I_c, dtype=float)
    shape = np.broadcast_shapes(s_x.shape, I_c.shape)
    out = np.zeros(shape[:-2] + (6, 6))
    out[..., :3, :3] = I_c - m * s_x @ s_x
    out[..., :3, 3:] = m * s_x
    out[..., 3:, :3] = -m * s_x
    out[..., 3:, 3:] = m * np.eye(3)
    return out


def piston_inertia(params: PlatformParameters, lengths: np.ndarray) -> np.ndarray:
    """
    Table 1: piston principal inertia at leg lengths ``l`` (N, 6) -> (N, 6, 3) [kg m^2], leg axes.

    ``diag(I2x, I2y + k (l - l0)^2, I2z + k (l - l0)^2)``, evaluated at the current length (no
    dI/dt term anywhere in the model, as in the paper).
    """
    grow = params.piston_inertia_length_coeff * (lengths - params.piston_inertia_length_ref) ** 2
    I2 = np.broadcast_to(params.piston_inertia, lengths.shape + (3,)).copy()
    I2[..., 1] += grow
    I2[..., 2] += grow
    return I2


def _link_jacobians(kin: LegKinematics):
    """
    Block rows of ``P_i^-t H_i`` (eqs. 14-22): spatial-velocity Jacobians of the links, leg frame.

    ``J_1`` (N, 6, 6, 3) maps ``Q_dot`` to ``[omega; v_A]`` of the cylinder about ``A_i``
    (``v_A = 0``); ``J_2`` to ``[omega; v_B]`` of the piston about ``B_i``,
    ``J_2 = P^_1^t J_1 + H_2`` with ``P_1 = l e_x``. The angular rows are
    ``[[0, sg, 0], [0, cg, 0], [0, 0, 1]]`` (U joint, columns ``dl, dbeta, dgamma``); the linear
    rows of ``J_2`` are ``J_Bi^v`` in leg components, ``[[1, 0, 0], [0, 0, l], [0, -l cg, 0]]``
    (eq. 25, corrected).
    """
    shape = kin.l.shape
    J_w = np.zeros(shape + (3, 3))
    J_w[..., 0, 1] = kin.s_gamma
    J_w[..., 1, 1] = kin.c_gamma
    J_w[..., 2, 2] = 1.0
    J_v = np.zeros(shape + (3, 3))
    J_v[..., 0, 0] = 1.0
    J_v[..., 1, 2] = kin.l
    J_v[..., 2, 1] = -kin.l * kin.c_gamma
    J_1 = np.concatenate([J_w, np.zeros_like(J_w)], axis=-2)
    J_2 = np.concatenate([J_w, J_v], axis=-2)
    return J_1, J_2


def segment_inertia_matrix(params: PlatformParameters, kin: LegKinematics) -> np.ndarray:
    """
    Eq. (73): joint-space inertia ``M_i = H_i^t P_i^-1 I_i P_i^-t H_i`` of each leg, (N, 6, 3, 3).

    The factorisation is evaluated by blocks: with ``J_j`` the block rows of ``P_i^-t H_i`` (the
    link Jacobians of :func:`_link_jacobians`) and ``I_j`` the spatial inertia of link j about its
    origin (``I_i = Diag(I_j)``), ``M_i = sum_j J_j^t I_j J_j``. Link 1: CoM at ``c1 e_x`` from
    ``A_i``; link 2: CoM at ``-c2 e_x`` from ``B_i``, inertia at the current length. Units: kg, kg
    m, kg m^2.
    """
    J_1, J_2 = _link_jacobians(kin)
    e_x = np.array([1.0, 0.0, 0.0])
    I_1 = spatial_inertia(
        params.cylinder_mass, params.cylinder_com * e_x, np.diag(params.cylinder_inertia)
    )
    I2 = piston_inertia(params, kin.l)
    I_2 = spatial_inertia(
        params.piston_mass, -params.piston_com * e_x, I2[..., :, None] * np.eye(3)
    )
    return (np.swapaxes(J_1, -1, -2) @ I_1 @ J_1) + (np.swapaxes(J_2, -1, -2) @ I_2 @ J_2)


def segment_bias_forces(params: PlatformParameters, kin: LegKinematics) -> np.ndarray:
    """
    Eqs. (74)-(82): ``C_i + G_i`` (N, 6, 3), joint forces of each leg at ``Q_ddot = 0``.

    Units [N, N m, N m].
    Newton-Euler recursion in leg-frame components, base acceleration ``-g``:

    * forward (74-77): ``omega_1 = omega_2 = omega``, ``domega_j = omega_dot_bias``; ``a_A = -g``,
      ``a_B = -g + dJ_Bi^v/dt Q_dot``; CoM accelerations
      ``a_Cj = a_Oj + domega x S_j + omega x (omega x S_j)`` with ``S_1 = c1 e_x`` (from A_i),
      ``S_2 = -c2 e_x`` (from B_i).
    * link forces (78-79): ``f_Cj = m_j a_Cj``, ``n_Cj = I_j domega + omega x I_j omega``.
    * backward (80-81): ``f_2 = f_C2``, ``n_2 = n_C2 + S_2 x f_C2`` (about B_i, nothing beyond the
      S joint); ``f_1 = f_2 + f_C1``, ``n_1 = n_2 + P_1 x f_2 + n_C1 + S_1 x f_C1`` (about A_i),
      ``P_1 = l e_x``.
    * projection (82): ``C + G = [e_x . f_2, e_y . n_1, z_bi . n_1]``, the prismatic axis and the
      two U-joint axes (leg-frame components of ``e_y``: ``[sg, cg, 0]``).
    """
    shape = kin.l.shape + (3,)
    g_leg = to_leg_frame(kin.R_bi, np.broadcast_to(params.gravity, shape))
    w, dw = kin.omega, kin.omega_dot_bias
    e_x = np.zeros(shape)
    e_x[..., 0] = 1.0
    S_1 = params.cylinder_com * e_x
    S_2 = -params.piston_com * e_x
    P_1 = kin.l[..., None] * e_x

    def com_acceleration(a_O, S):
        return a_O + np.cross(dw, S) + np.cross(w, np.cross(w, S))

    def euler_moment(I_diag):
        return I_diag * dw + np.cross(w, I_diag * w)

    a_C1 = com_acceleration(-g_leg, S_1)
    a_C2 = com_acceleration(-g_leg + kin.a_B_bias, S_2)
    f_C1 = params.cylinder_mass * a_C1
    f_C2 = params.piston_mass * a_C2
    n_C1 = euler_moment(np.broadcast_to(params.cylinder_inertia, shape))
    n_C2 = euler_moment(piston_inertia(params, kin.l))

    f_2 = f_C2
    n_2 = n_C2 + np.cross(S_2, f_C2)
    n_1 = n_2 + np.cross(P_1, f_2) + n_C1 + np.cross(S_1, f_C1)
    return np.stack(
        [f_2[..., 0], kin.s_gamma * n_1[..., 0] + kin.c_gamma * n_1[..., 1], n_1[..., 2]], axis=-1
    )


def leg_forces_at_B(params: PlatformParameters, kin: LegKinematics) -> np.ndarray:
    """
    Eqs. (83)-(87): ``(J_Bi^v)^-t D_i`` in R_b (N, 6, 3) [N], ``D_i = M_i Q_ddot_i + C_i + G_i``.

    This is the force the platform must apply to leg i at ``B_i`` to move it; the leg applies
    ``phi_i = n_i Gamma_i - (J_Bi^v)^-t D_i`` to the platform (eq. 87).
    """
    M = segment_inertia_matrix(params, kin)
    D = np.einsum('nkij,nkj->nki', M, kin.Q_ddot) + segment_bias_forces(params, kin)
    return from_leg_frame(kin.R_bi, J_Bv_inv_transpose_apply(kin.l, kin.c_gamma, D))


def _platform_com_and_inertia(params: PlatformParameters, R: np.ndarray):
    """
    Return ``r = R g_p`` (N, 3), the vector C->G, and ``I_C`` (N, 3, 3), the inertia about C.

    Both in R_b.
    ``I_C = R I_p R^t - m r~ r~`` (eq. 91 plus the parallel-axis term, see docs/paper-errata.md).
    """
    r = R @ params.platform_com
    I_G = R @ np.diag(params.platform_inertia) @ np.swapaxes(R, -1, -2)
    r_x = skew(r)
    return r, I_G - params.platform_mass * r_x @ r_x


def platform_spatial_inertia(params: PlatformParameters, R: np.ndarray) -> np.ndarray:
    """
    Eq. (90), corrected: ``Lambda_C = [[I_C, m GC~], [-m GC~, m U]]`` (N, 6, 6), about C in R_b.

    ``GC`` is read as the vector from C to G (``r = R g_p``) and ``I_C`` is the inertia about C
    (parallel axis theorem); with ``g_p = 0`` both readings coincide with the printed equation.
    """
    r, I_C = _platform_com_and_inertia(params, R)
    m = params.platform_mass
    out = np.zeros(R.shape[:-2] + (6, 6))
    out[..., :3, :3] = I_C
    out[..., :3, 3:] = m * skew(r)
    out[..., 3:, :3] = -m * skew(r)
    out[..., 3:, 3:] = m * np.eye(3)
    return out


def platform_bias_forces(params: PlatformParameters, R: np.ndarray, omega_p: np.ndarray):
    """
    Eqs. (92)-(93): ``C_C`` and ``G_C`` (N, 6) each, ``[moment about C; force]`` in R_b.

    ``C_C = [-omega~ I_C omega; m omega~ GC~ omega]`` (velocity terms with a minus sign: eq. 88
    subtracts them), ``G_C = [m GC~; m U] g``, with ``GC = r`` the vector C->G.
    """
    r, I_C = _platform_com_and_inertia(params, R)
    m = params.platform_mass
    C_C = np.concatenate(
        [
            -np.cross(omega_p, np.einsum('nij,nj->ni', I_C, omega_p)),
            m * np.cross(omega_p, np.cross(r, omega_p)),
        ],
        axis=-1,
    )
    G_C = np.concatenate(
        [m * np.cross(r, params.gravity), np.broadcast_to(m * params.gravity, r.shape)], axis=-1
    )
    return C_C, G_C


def platform_wrench(params: PlatformParameters, R, omega_p, a_C, alpha_p) -> np.ndarray:
    """
    Eq. (88): ``F_{N+1} = Lambda_C dV_{N+1} - (G_C + C_C)`` (N, 6).

    The wrench the legs must apply at C, ``[moment about C; force]`` in R_b.
    """
    V_dot = np.concatenate([alpha_p, a_C], axis=-1)
    C_C, G_C = platform_bias_forces(params, R, omega_p)
    return np.einsum('nij,nj->ni', platform_spatial_inertia(params, R), V_dot) - (G_C + C_C)


def total_wrench(
    params: PlatformParameters, kin: LegKinematics, R, omega_p, a_C, alpha_p
) -> np.ndarray:
    """
    Eqs. (94)-(96): ``J^-t Gamma = F_{N+1} + sum_i [B_iC~^t; U] (J_Bi^v)^-t D_i`` (N, 6) in R_b.

    ``[B_iC~^t; U] f = [r_b,i x f; f]`` moves a force at ``B_i`` to C. The sign of the leg term is
    the opposite of the printed eq. (97) (docs/paper-errata.md).
    """
    h = leg_forces_at_B(params, kin)
    legs = np.concatenate([np.cross(kin.r_b, h).sum(axis=1), h.sum(axis=1)], axis=-1)
    return platform_wrench(params, R, omega_p, a_C, alpha_p) + legs


def actuator_forces(J_inv: np.ndarray, wrench: np.ndarray) -> np.ndarray:
    """
    Eq. (97): ``Gamma = J^t wrench``, i.e. the solution of ``J_inv^t Gamma = wrench`` (N, 6) [N].

    ``J_inv`` (N, 6, 6) from eq. (9). Solved, not inverted, for accuracy.
    """
    return np.linalg.solve(np.swapaxes(J_inv, -1, -2), wrench[..., None])[..., 0]


def task_space_inertia(
    params: PlatformParameters, kin: LegKinematics, R: np.ndarray
) -> np.ndarray:
    """
    Task-space inertia ``Lambda`` (N, 6, 6) of the robot about C in R_b, ``dV = [alpha; a_C]``.

    ``J_inv^t Gamma = Lambda dV + b(state)``, with
    ``Lambda = Lambda_C + sum_i B_i^t (J_Bi^v)^-t M_i (J_Bi^v)^-1 B_i`` (eqs. 53, 73, 87-96), where
    ``B_i = [B_iC~, U] = [-r_b,i~, U]`` (eq. 31) and the leg factors are in leg-frame components.
    Symmetric positive definite for positive masses.
    """
    M = segment_inertia_matrix(params, kin)
    shape = kin.l.shape
    B = np.concatenate(
        [-skew(kin.r_b), np.broadcast_to(np.eye(3), shape + (3, 3))], axis=-1
    )  # (N,6,3,6)
    J_inv_leg = np.zeros(shape + (3, 3))
    J_inv_leg[..., 0, 0] = 1.0
    J_inv_leg[..., 1, 2] = -1.0 / (kin.l * kin.c_gamma)
    J_inv_leg[..., 2, 1] = 1.0 / kin.l
    K = J_inv_leg @ np.swapaxes(kin.R_bi, -1, -2) @ B  # Q_ddot = K dV + ...
    legs = (np.swapaxes(K, -1, -2) @ M @ K).sum(axis=1)
    return platform_spatial_inertia(params, R) + legs

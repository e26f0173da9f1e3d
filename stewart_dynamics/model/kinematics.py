"""
Kinematics of the Gough-Stewart platform and of its legs (paper sections 3-6, eqs. 1-54).

Batched NumPy reference implementation. Shapes: batch axis first, legs next: a per-leg vector is
``(N, 6, 3)``, a per-leg scalar ``(N, 6)``; shapes never depend on N. Beyond the paper, the angles
of the passive joints (:func:`base_joint_angles`, :func:`platform_joint_angles`, issue 10,
``docs/drive.md``).

Frames:

* ``R_b`` base frame (fixed). Unless stated otherwise, vectors are expressed in ``R_b``.
* ``R_p`` platform frame, origin C, orientation ``R`` (``R_p`` axes in ``R_b``).
* ``R_bi`` leg frame of leg i, origin ``A_i``, ``R_bi = Ry(beta_i) Rz(gamma_i)`` (eq. 2, eq. 38):
  its x axis is the leg direction ``n_i``, its z axis the second U-joint axis. "leg frame"
  components of a vector ``v`` are ``R_bi^T v``.

Leg joint coordinates (eq. 10): ``Q_i = [l_i, beta_i, gamma_i]`` with ``l_i`` the leg length (the
active prismatic joint, paper ``theta_i^a``), ``beta_i`` the rotation of the U joint about the base
y axis and ``gamma_i`` about the leg's z axis. The leg angular velocity is therefore
``omega_i = dbeta_i/dt e_y + dgamma_i/dt z_bi``, whose leg-frame components are
``[sin(gamma) dbeta, cos(gamma) dbeta, dgamma]`` (this is where eq. 23 of the paper is wrong: it
has ``[0, dbeta, dgamma]``, see ``docs/paper-errata.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    'QUATERNION_NORM_TOL',
    'QUATERNION_ZERO_TOL',
    'MIN_LEG_LENGTH',
    'U_JOINT_SINGULARITY_TOL',
    'SINGULAR_CONDITION',
    'skew',
    'normalize_quaternions',
    'quaternion_to_rotation',
    'bryan_quaternions',
    'bryan_angular_motion',
    'rotation_to_bryan',
    'inverse_kinematics',
    'inverse_jacobian',
    'leg_frames',
    'joint_angle',
    'base_joint_angles',
    'platform_joint_angles',
    'base_joint_cosines',
    'platform_joint_cosines',
    'angle_from_cosine',
    'LegKinematics',
    'segment_kinematics',
]

#: A quaternion whose norm differs from 1 by more than this is refused; closer, it is normalised.
QUATERNION_NORM_TOL = 1e-3
#: Below this norm a quaternion carries no orientation at all.
QUATERNION_ZERO_TOL = 1e-9
#: A leg shorter than this [m] has no direction: the model is undefined.
MIN_LEG_LENGTH = 1e-9
#: |cos(gamma_i)| below this: the leg is aligned with the U joint's first (base y) axis, the U
#: joint is singular (gimbal lock) and dbeta/dt is undefined.
U_JOINT_SINGULARITY_TOL = 1e-9
#: Conditioning of the inverse Jacobian (:func:`stewart_dynamics.model.model.condition_number`)
#: above which the platform is declared singular and no force is computed: the forces would be
#: round-off noise.
SINGULAR_CONDITION = 1e12


def skew(v: np.ndarray) -> np.ndarray:
    """
    Section 2.2: the skew-symmetric matrix ``v~`` with ``v~ w == cross(v, w)``.

    Shapes (..., 3) -> (..., 3, 3).
    """
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape + (3,))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def normalize_quaternions(q: np.ndarray) -> np.ndarray:
    """
    Check and normalise unit quaternions (N, 4) in ROS order (x, y, z, w).

    Refuses (ValueError) a quaternion of norm below :data:`QUATERNION_ZERO_TOL` or whose norm
    differs from 1 by more than :data:`QUATERNION_NORM_TOL`; normalises the others exactly.
    """
    norm = np.linalg.norm(q, axis=-1)
    bad = ~(np.abs(norm - 1.0) <= QUATERNION_NORM_TOL)  # also catches NaN
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        what = 'zero' if norm[k] < QUATERNION_ZERO_TOL else f'{norm[k]:.6g}'
        raise ValueError(
            f'orientation quaternion {k} has norm {what}; a unit quaternion (x, y, z, w) within '
            f'{QUATERNION_NORM_TOL:g} of norm 1 is required'
        )
    return q / norm[:, None]


def quaternion_to_rotation(q: np.ndarray) -> np.ndarray:
    """
    Eq. (1): rotation ``R`` of ``R_p`` in ``R_b`` from unit quaternions (..., 4) (x, y, z, w).

    Returns (..., 3, 3): (N, 4) gives (N, 3, 3), a single (4,) gives (3, 3).
    The paper parameterises ``R`` by Bryan angles, ``R = Rx(alpha) Ry(beta) Rz(gamma)`` (eqs. 1,
    46); ROS setpoints carry quaternions, which have no singularity. Both give the same matrix.
    """
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - z * w)
    R[..., 0, 2] = 2 * (x * z + y * w)
    R[..., 1, 0] = 2 * (x * y + z * w)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - x * w)
    R[..., 2, 0] = 2 * (x * z - y * w)
    R[..., 2, 1] = 2 * (y * z + x * w)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def bryan_quaternions(alpha, beta, gamma) -> np.ndarray:
    """
    Eq. (46): unit quaternions (..., 4) (x, y, z, w) of ``R = Rx(alpha) Ry(beta) Rz(gamma)``.

    The Bryan angles ``alpha``, ``beta``, ``gamma`` [rad] broadcast against each other (scalars
    give one (4,) quaternion, (N,) arrays give (N, 4)); ``R`` rotates a vector of R_p into R_b.
    The Hamilton product ``qx(alpha) qy(beta) qz(gamma)`` in closed form, normalised.
    """
    alpha, beta, gamma = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in
                                               (alpha, beta, gamma)))
    cx, sx = np.cos(alpha / 2), np.sin(alpha / 2)
    cy, sy = np.cos(beta / 2), np.sin(beta / 2)
    cz, sz = np.cos(gamma / 2), np.sin(gamma / 2)
    w = cx * cy * cz - sx * sy * sz
    x = sx * cy * cz + cx * sy * sz
    y = cx * sy * cz - sx * cy * sz
    z = cx * cy * sz + sx * sy * cz
    q = np.stack([x, y, z, w], axis=-1)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def bryan_angular_motion(angles: np.ndarray, rates: np.ndarray, accelerations: np.ndarray):
    """
    Eq. (51): angular velocity and acceleration of R_p in R_b from Bryan angles and their rates.

    ``angles`` (N, 3) [alpha, beta, gamma] [rad] of ``R = Rx(alpha) Ry(beta) Rz(gamma)``, ``rates``
    (N, 3) their first [rad/s] and ``accelerations`` (N, 3) their second derivatives [rad/s^2].
    Returns ``(omega, domega)``, (N, 3) each, in R_b [rad/s, rad/s^2]:
    ``omega = dalpha e_x + dbeta Rx e_y + dgamma Rx Ry e_z`` and its time derivative
    ``ddalpha e_x + ddbeta u_y + dbeta (dalpha e_x) x u_y + ddgamma u_z + dgamma w_xy x u_z``
    (``u_y = Rx e_y``, ``u_z = Rx Ry e_z``, ``w_xy = dalpha e_x + dbeta u_y``).
    """
    alpha, beta = angles[:, 0], angles[:, 1]
    ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    zero = np.zeros_like(alpha)
    e_x = np.broadcast_to([1.0, 0.0, 0.0], angles.shape)
    u_y = np.stack([zero, ca, sa], axis=-1)  # Rx e_y
    u_z = np.stack([sb, -sa * cb, ca * cb], axis=-1)  # Rx Ry e_z
    w_x = rates[:, 0:1] * e_x
    w_xy = w_x + rates[:, 1:2] * u_y
    omega = w_xy + rates[:, 2:3] * u_z
    domega = (
        accelerations[:, 0:1] * e_x
        + accelerations[:, 1:2] * u_y
        + rates[:, 1:2] * np.cross(w_x, u_y)
        + accelerations[:, 2:3] * u_z
        + rates[:, 2:3] * np.cross(w_xy, u_z)
    )
    return omega, domega


def rotation_to_bryan(R: np.ndarray) -> np.ndarray:
    """
    Eq. (1) inverted: Bryan angles (..., 3) [alpha, beta, gamma] [rad] of ``R`` (..., 3, 3).

    ``R = Rx(alpha) Ry(beta) Rz(gamma)``: ``R_02 = sin(beta)``, ``R_12 = -sin(alpha) cos(beta)``,
    ``R_22 = cos(alpha) cos(beta)``, ``R_01 = -cos(beta) sin(gamma)``,
    ``R_00 = cos(beta) cos(gamma)``; beta in [-pi/2, pi/2], alpha and gamma in (-pi, pi]. At
    ``|beta| = pi/2`` (gimbal lock) only ``alpha + gamma`` or ``alpha - gamma`` is defined and
    gamma is returned as 0.
    """
    R = np.asarray(R, dtype=float)
    c_b = np.hypot(R[..., 0, 0], R[..., 0, 1])
    beta = np.arctan2(R[..., 0, 2], c_b)
    lock = c_b < 1e-12
    alpha = np.where(
        lock, np.arctan2(R[..., 2, 1], R[..., 1, 1]), np.arctan2(-R[..., 1, 2], R[..., 2, 2])
    )
    gamma = np.where(lock, 0.0, np.arctan2(-R[..., 0, 1], R[..., 0, 0]))
    return np.stack([alpha, beta, gamma], axis=-1)


def inverse_kinematics(A: np.ndarray, b: np.ndarray, p_C: np.ndarray, R: np.ndarray):
    """
    Eqs. (3)-(5): leg vectors, lengths and directions.

    ``A`` (6, 3) base anchors in R_b; ``b`` (6, 3) platform anchors in R_p; ``p_C`` (N, 3) position
    of C in R_b [m]; ``R`` (N, 3, 3). Returns ``(r_b, l, n)``: ``r_b = R b_i`` (N, 6, 3) the vector
    C->B_i in R_b, ``l`` (N, 6) the leg lengths ``|A_i B_i|`` [m], ``n`` (N, 6, 3) the unit leg
    directions A_i->B_i. Raises ValueError for a leg shorter than :data:`MIN_LEG_LENGTH`.
    """
    r_b = np.einsum('nij,kj->nki', R, b)
    d = p_C[:, None, :] + r_b - A[None, :, :]
    lengths = np.linalg.norm(d, axis=-1)
    if not (lengths > MIN_LEG_LENGTH).all():
        k, i = np.argwhere(~(lengths > MIN_LEG_LENGTH))[0]
        raise ValueError(
            f'setpoint {k}: leg {i + 1} is shorter than {MIN_LEG_LENGTH:g} m '
            f'({lengths[k, i]:.3g} m); its direction is undefined'
        )
    return r_b, lengths, d / lengths[..., None]


def characteristic_length(platform_anchors: np.ndarray) -> float:
    """
    Return the characteristic length [m] of the conditioning measure: RMS platform-anchor radius.

    ``platform_anchors`` (6, 3) b_i in R_p [m]; ``sqrt(mean_i |b_i|^2)``. It makes the inverse
    Jacobian's rotation columns commensurate with its translation columns (``condition_number``).
    """
    return float(np.sqrt(np.mean(np.sum(np.asarray(platform_anchors) ** 2, axis=1))))


def inverse_jacobian(r_b: np.ndarray, n: np.ndarray) -> np.ndarray:
    """
    Eq. (9): inverse Jacobian ``J_inv`` (N, 6, 6), ``dl/dt = J_inv @ [omega; v_C]``, legs 1..6.

    Row i is ``[(n_i x B_iC)^T, n_i^T] = [(r_b,i x n_i)^T, n_i^T]`` (eq. 8), with
    ``B_iC = -r_b,i``. The paper lists the rows from leg 6 to leg 1; here they are in leg order.
    """
    return np.concatenate([np.cross(r_b, n), n], axis=-1)


def joint_angle(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """
    Angle between two vectors, ``angle(u, v) = atan2(|u x v|, u . v)`` in [0, pi] [rad].

    ``u`` and ``v`` (..., 3), broadcast against each other, any non-zero length (the angle does
    not depend on it). Unlike ``acos(u . v)`` this keeps full relative precision near 0 and pi,
    where ``acos`` loses half the digits (``acos(1 - x^2/2)`` resolves ``x`` only to
    ``sqrt(eps) ~ 1e-8``).
    """
    u = np.asarray(u, dtype=float)
    v = np.asarray(v, dtype=float)
    if u.shape[-1:] != (3,) or v.shape[-1:] != (3,):
        raise ValueError(f'u and v must have shape (..., 3), got {u.shape} and {v.shape}')
    return np.arctan2(np.linalg.norm(np.cross(u, v), axis=-1), np.sum(u * v, axis=-1))


def base_joint_angles(n: np.ndarray, a: np.ndarray) -> np.ndarray:
    """
    U-joint angles at the base, ``phi_b,i = angle(n_i, a_i)`` (N, 6) [rad], in [0, pi].

    ``n`` (N, 6, 3) unit leg directions in R_b (eqs. 3-5), ``a`` (6, 3) the neutral axes of the U
    joints in R_b (``geometry.base_joint_axes``). The angle is the total deflection of the U joint
    from its neutral direction, whatever its two axes; it is 0 when the leg points along ``a_i``.
    """
    n, a = _base_axes(n, a)
    return joint_angle(n, a)


def platform_joint_angles(n: np.ndarray, R: np.ndarray, c: np.ndarray) -> np.ndarray:
    """
    S-joint angles at the platform, ``phi_p,i = angle(n_i, R c_i)`` (N, 6) [rad], in [0, pi].

    ``n`` (N, 6, 3) unit leg directions in R_b, ``R`` (N, 3, 3) the platform orientation (eq. 1),
    ``c`` (6, 3) the neutral axes of the S joints in R_p (``geometry.platform_joint_axes``), so
    ``R c_i`` is the neutral axis in R_b. 0 when the leg points along ``R c_i``.
    """
    n, Rc = _platform_axes(n, R, c)
    return joint_angle(n, Rc)


def base_joint_cosines(n: np.ndarray, a: np.ndarray) -> np.ndarray:
    """
    Cosines of the U-joint angles, ``cos(phi_b,i) = n_i . a_i`` (N, 6) [-], in [-1, 1].

    ``n`` (N, 6, 3) unit leg directions in R_b, ``a`` (6, 3) the unit neutral U-joint axes in R_b
    (as :func:`base_joint_angles`). The cosine decreases on [0, pi], so ``phi <= limit`` is
    ``cos(phi) >= cos(limit)``: a joint limit is checked without an arctangent. Within round-off
    of +-1 (angles near 0 or pi) it resolves the angle only to ``sqrt(eps)``; use the angles there.
    """
    n, a = _base_axes(n, a)
    return np.sum(n * a, axis=-1)


def platform_joint_cosines(n: np.ndarray, R: np.ndarray, c: np.ndarray) -> np.ndarray:
    """
    Cosines of the S-joint angles, ``cos(phi_p,i) = n_i . R c_i`` (N, 6) [-], in [-1, 1].

    ``n`` (N, 6, 3) unit leg directions in R_b, ``R`` (N, 3, 3) the platform orientation (eq. 1),
    ``c`` (6, 3) the unit neutral S-joint axes in R_p (as :func:`platform_joint_angles`).
    """
    n, Rc = _platform_axes(n, R, c)
    return np.sum(n * Rc, axis=-1)


def angle_from_cosine(cosine) -> np.ndarray:
    """
    Return the angle ``acos(cosine)`` in [0, pi] [rad] of a joint cosine, any shape.

    The cosine is clipped to [-1, 1] first (a unit-vector dot product can exceed 1 by round-off).
    For reports and messages: away from 0 and pi it agrees with :func:`joint_angle` to a few ulp.
    """
    return np.arccos(np.clip(cosine, -1.0, 1.0))


def _base_axes(n, a):
    """Validate ``n`` (N, 6, 3) and ``a`` (6, 3) of the U joints; return them broadcastable."""
    n = np.asarray(n, dtype=float)
    a = np.asarray(a, dtype=float)
    if n.ndim != 3 or n.shape[1:] != (6, 3) or a.shape != (6, 3):
        raise ValueError(f'n must be (N, 6, 3) and a (6, 3), got {n.shape} and {a.shape}')
    return n, a[None, :, :]


def _platform_axes(n, R, c):
    """Validate ``n`` (N, 6, 3), ``R`` (N, 3, 3), ``c`` (6, 3); return ``n`` and R c_i (R_b)."""
    n = np.asarray(n, dtype=float)
    R = np.asarray(R, dtype=float)
    c = np.asarray(c, dtype=float)
    if (
        n.ndim != 3
        or n.shape[1:] != (6, 3)
        or R.shape != (n.shape[0], 3, 3)
        or c.shape != (6, 3)
    ):
        raise ValueError(
            f'n must be (N, 6, 3), R (N, 3, 3) and c (6, 3), got {n.shape}, {R.shape}, {c.shape}'
        )
    return n, np.einsum('nij,kj->nki', R, c)


def leg_frames(n: np.ndarray):
    """
    Eq. (2): leg frames ``R_bi = Ry(beta_i) Rz(gamma_i)`` (N, 6, 3, 3) whose x axis is ``n_i``.

    ``gamma_i = asin(n_y)``, ``beta_i = atan2(-n_z, n_x)``; no trigonometric call is needed:
    ``sin(gamma) = n_y``, ``cos(gamma) = sqrt(n_x^2 + n_z^2) >= 0``,
    ``cos(beta) = n_x / cos(gamma)``, ``sin(beta) = -n_z / cos(gamma)``. Columns of ``R_bi``:
    ``x = n``, ``y = [-sg cb, cg, sg sb]``, ``z = [sb, 0, cb]``. Returns
    ``(R_bi, s_gamma, c_gamma)``. Raises ValueError at the U-joint singularity (leg along the base
    y axis, ``cos(gamma) ~ 0``).
    """
    s_g = n[..., 1]
    c_g = np.hypot(n[..., 0], n[..., 2])
    if not (c_g > U_JOINT_SINGULARITY_TOL).all():
        k, i = np.argwhere(~(c_g > U_JOINT_SINGULARITY_TOL))[0]
        raise ValueError(
            f"setpoint {k}: leg {i + 1} is aligned with the U joint's first axis (base y): "
            'U-joint singularity'
        )
    c_b = n[..., 0] / c_g
    s_b = -n[..., 2] / c_g
    R_bi = np.empty(n.shape[:-1] + (3, 3))
    R_bi[..., :, 0] = n
    R_bi[..., 0, 1], R_bi[..., 1, 1], R_bi[..., 2, 1] = -s_g * c_b, c_g, s_g * s_b
    R_bi[..., 0, 2], R_bi[..., 1, 2], R_bi[..., 2, 2] = s_b, 0.0, c_b
    return R_bi, s_g, c_g


@dataclass(frozen=True)
class LegKinematics:
    """
    Joint-space and link kinematics of the six legs (eqs. 10-54), in leg-frame components.

    Attributes (N = samples, 6 legs): r_b: (N, 6, 3) vector C->B_i in R_b [m]. n: (N, 6, 3) unit
        leg direction in R_b. R_bi: (N, 6, 3, 3) leg frames (eq. 2). l: (N, 6) leg lengths [m].
        s_gamma, c_gamma: (N, 6) sin and cos of gamma_i. Q_dot: (N, 6, 3)
        ``[dl/dt, dbeta/dt, dgamma/dt]`` [m/s, rad/s, rad/s] (eq. 11). Q_ddot: (N, 6, 3) joint
        accelerations (eq. 12) [m/s^2, rad/s^2, rad/s^2]. omega: (N, 6, 3) leg angular velocity,
        leg frame [rad/s]. omega_dot_bias: (N, 6, 3) leg angular acceleration with ``Q_ddot = 0``,
        leg frame [rad/s^2]. a_B_bias: (N, 6, 3) ``dJ_Bi^v/dt Q_dot``: acceleration of B_i with
        ``Q_ddot = 0``, leg frame [m/s^2].
    """

    r_b: np.ndarray
    n: np.ndarray
    R_bi: np.ndarray
    l: np.ndarray
    s_gamma: np.ndarray
    c_gamma: np.ndarray
    Q_dot: np.ndarray
    Q_ddot: np.ndarray
    omega: np.ndarray
    omega_dot_bias: np.ndarray
    a_B_bias: np.ndarray


def J_Bv_inv_apply(l_i: np.ndarray, c_gamma: np.ndarray, v: np.ndarray) -> np.ndarray:
    """
    Eq. (26), corrected: ``Q_dot = (J_Bi^v)^-1 v_B``, ``v_B`` in leg-frame components (N, 6, 3).

    ``J_Bi^v`` maps ``Q_dot`` to ``v_B`` (eq. 25). With the leg angular velocity of this module,
    ``v_B = dl n + omega x (l n)`` has leg-frame components
    ``[dl, l dgamma, -l cos(gamma) dbeta]``, so
    ``J_Bi^v = R_bi [[1, 0, 0], [0, 0, l], [0, -l cos(gamma), 0]]`` (the paper omits
    ``cos(gamma)``) and ``(J_Bi^v)^-1 v = [v_x, -v_z / (l cos(gamma)), v_y / l]``.
    """
    out = np.empty_like(v)
    out[..., 0] = v[..., 0]
    out[..., 1] = -v[..., 2] / (l_i * c_gamma)
    out[..., 2] = v[..., 1] / l_i
    return out


def J_Bv_inv_transpose_apply(l_i: np.ndarray, c_gamma: np.ndarray, D: np.ndarray) -> np.ndarray:
    """
    Eqs. (83)-(87): ``(J_Bi^v)^-t D`` in leg-frame components (N, 6, 3).

    The force at B_i equivalent to the joint forces ``D``.
    Transpose of :func:`J_Bv_inv_apply`: ``[D_1, D_3 / l, -D_2 / (l cos(gamma))]``.
    """
    out = np.empty_like(D)
    out[..., 0] = D[..., 0]
    out[..., 1] = D[..., 2] / l_i
    out[..., 2] = -D[..., 1] / (l_i * c_gamma)
    return out


def to_leg_frame(R_bi: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Leg-frame components ``R_bi^T v`` of base-frame vectors ``v`` (N, 6, 3)."""
    return np.einsum('nkji,nkj->nki', R_bi, v)


def from_leg_frame(R_bi: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Base-frame vectors ``R_bi v`` of leg-frame components ``v`` (N, 6, 3)."""
    return np.einsum('nkij,nkj->nki', R_bi, v)


def segment_kinematics(A, b, p_C, R, v_C, omega_p, a_C, alpha_p) -> LegKinematics:
    """
    Eqs. (3)-(54): leg lengths, joint rates and joint accelerations from the platform state.

    Inputs in R_b: ``A`` (6, 3), ``b`` (6, 3) (in R_p), ``p_C`` (N, 3) [m], ``R`` (N, 3, 3),
    ``v_C`` (N, 3) [m/s], ``omega_p`` (N, 3) [rad/s], ``a_C`` (N, 3) [m/s^2], ``alpha_p`` (N, 3)
    [rad/s^2].

    * Velocity of B_i (eqs. 6, 30-31): ``v_B = v_C + omega_p x r_b``; ``Q_dot = (J_Bi^v)^-1 v_B``
      (eq. 41).
    * Acceleration of B_i (eq. 32): ``a_B = a_C + alpha_p x r_b + omega_p x (omega_p x r_b)``.
    * Eq. (29): ``Q_ddot = (J_Bi^v)^-1 (a_B - dJ_Bi^v/dt Q_dot)``. The velocity-product term
      ``dJ_Bi^v/dt Q_dot`` is the acceleration of B_i at ``Q_ddot = 0``, computed like the paper's
      forward Newton-Euler pass (eqs. 74-76) instead of the printed eqs. (43)-(45) (eq. 45 is not
      dimensionally consistent): with ``omega`` the leg angular velocity and ``omega_dot_bias`` its
      acceleration at ``Q_ddot = 0``,
      ``dJ/dt Q_dot = 2 dl omega x n + l omega_dot_bias x n + l omega x (omega x n)``.
    """
    r_b, lengths, n = inverse_kinematics(A, b, p_C, R)
    R_bi, s_g, c_g = leg_frames(n)

    v_B = v_C[:, None, :] + np.cross(omega_p[:, None, :], r_b)
    Q_dot = J_Bv_inv_apply(lengths, c_g, to_leg_frame(R_bi, v_B))
    dl, dbeta, dgamma = Q_dot[..., 0], Q_dot[..., 1], Q_dot[..., 2]

    # Leg angular velocity omega = dbeta e_y + dgamma z_bi; e_y in the leg frame is [sg, cg, 0].
    omega = np.stack([s_g * dbeta, c_g * dbeta, dgamma], axis=-1)
    # d/dt of (dbeta e_y + dgamma z_bi) at Q_ddot = 0 is dgamma dbeta (e_y x z_bi), where
    # e_y x z_bi = [cg, -sg, 0].
    omega_dot_bias = np.stack(
        [c_g * dbeta * dgamma, -s_g * dbeta * dgamma, np.zeros_like(dl)], axis=-1
    )

    e_x = np.zeros_like(omega)
    e_x[..., 0] = 1.0
    omega_x_n = np.cross(omega, e_x)
    a_B_bias = (
        2.0 * dl[..., None] * omega_x_n
        + lengths[..., None] * np.cross(omega_dot_bias, e_x)
        + lengths[..., None] * np.cross(omega, omega_x_n)
    )

    a_B = (
        a_C[:, None, :]
        + np.cross(alpha_p[:, None, :], r_b)
        + np.cross(omega_p[:, None, :], np.cross(omega_p[:, None, :], r_b))
    )
    Q_ddot = J_Bv_inv_apply(lengths, c_g, to_leg_frame(R_bi, a_B) - a_B_bias)
    return LegKinematics(
        r_b=r_b,
        n=n,
        R_bi=R_bi,
        l=lengths,
        s_gamma=s_g,
        c_gamma=c_g,
        Q_dot=Q_dot,
        Q_ddot=Q_ddot,
        omega=omega,
        omega_dot_bias=omega_dot_bias,
        a_B_bias=a_B_bias,
    )

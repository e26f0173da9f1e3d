"""
Compiled (numba) kernel of the inverse dynamic model: the same equations as the NumPy reference.

The reference (:mod:`stewart_dynamics.model.kinematics`, :mod:`stewart_dynamics.model.dynamics`)
defines the model; this kernel is the fast path, one setpoint per loop iteration in scalar code,
tested equal to the reference to round-off (``test/model/test_core_backends.py``). It uses closed
forms the reference derives in matrix form:

* the leg inertia matrix of eq. (73) is diagonal in ``(l, beta, gamma)`` for principal link
  inertias in leg axes: ``M = diag(m2, cg^2 (K + I1y + I2y) + sg^2 (I1x + I2x), K + I1z + I2z)``
  with ``K = m1 c1^2 + m2 (l - c2)^2``;
* the platform wrench of eq. (88) is evaluated about the CoM and moved to C (the reference uses the
  spatial inertia about C);
* eq. (97) is solved by in-place Gauss-Jordan inversion of ``J_inv`` with partial pivoting; the
  inverse also gives the conditioning;
* the passive joint angles (:func:`stewart_dynamics.model.kinematics.base_joint_angles`,
  :func:`~stewart_dynamics.model.kinematics.platform_joint_angles`) and their cosines are computed
  in the leg loop, the drive model (:mod:`stewart_dynamics.model.drive`) per leg once ``Gamma`` is
  known.

Outputs are requested: ``flags`` has bit ``j`` set for each row ``j`` of :data:`OUTPUT_FIELDS`
that is wanted (the rows of :data:`CORE_FIELDS` are always computed, the model needs them). Only
the requested rows are computed and stored: ONE buffer ``out`` (number of requested rows, N, 6)
holds them in the order of :data:`OUTPUT_FIELDS`; the result fields are views into it (no
allocation per output). An arctangent is spent only on a requested joint angle, a ``tanh`` only
on requested motor torques or currents.

Status codes per setpoint (``STATUS_*``); the Python wrapper turns them into ValueError messages.
Compilation happens when :class:`stewart_dynamics.PlatformModel` is constructed (a warm-up call),
never on the first real setpoint; ``cache=True`` keeps the machine code between processes where the
package directory is writable.
"""

from __future__ import annotations

import math

import numba
import numpy as np

#: Only fused multiply-add contraction: it is at least as accurate as separate operations, and it
#: leaves NaN/Inf semantics alone, so the kernel's finiteness checks keep working (no
#: ``nnan``/``ninf``).
_FASTMATH = {'contract'}

STATUS_OK = 0
STATUS_NON_FINITE = 1
STATUS_QUATERNION = 2
STATUS_SHORT_LEG = 3
STATUS_U_JOINT = 4
STATUS_SINGULAR = 5
STATUS_NON_FINITE_RESULT = 6

#: Pivot magnitude (relative to the largest entry of J_inv) below which the elimination stops:
#: J_inv is numerically singular. Less singular matrices are judged by their conditioning
#: (``max_cond``).
SINGULAR_PIVOT_TOL = 1e-14


#: Layout of the packed constant vector (see :func:`pack_constants`).
_A, _B, _L, _G, _LEG, _PLAT, _TOL, _AXA, _AXC, _DRV = 0, 18, 36, 37, 40, 52, 59, 63, 81, 99
N_CONSTANTS = 121

#: Rows of the output buffer ``out`` (N_OUTPUTS, N, 6), named as the result fields.
OUTPUT_FIELDS = (
    'lengths',
    'rates',
    'accelerations',
    'forces',
    'motor_positions',
    'motor_velocities',
    'motor_torques',
    'motor_currents',
    'base_joint_angles',
    'platform_joint_angles',
    'base_joint_cosines',
    'platform_joint_cosines',
)
N_OUTPUTS = len(OUTPUT_FIELDS)
(
    _LEN, _RATE, _ACC, _FORCE, _THETA, _OMEGA, _TAU, _CURRENT, _PHI_B, _PHI_P, _COS_B, _COS_P,
) = range(N_OUTPUTS)
#: The rows computed for every request (the model itself): always rows 0..3 of ``out``.
_N_CORE = 4
CORE_FIELDS = OUTPUT_FIELDS[:_N_CORE]
#: ``flags`` of the core rows alone.
CORE_FLAGS = (1 << _N_CORE) - 1
ALL_FLAGS = (1 << N_OUTPUTS) - 1


def output_flags(fields):
    """Return the ``flags`` of the kernel for field names of :data:`OUTPUT_FIELDS` (core added)."""
    flags = CORE_FLAGS
    for name in fields:
        flags |= 1 << OUTPUT_FIELDS.index(name)
    return flags


def pack_constants(
    A, b, L_char, gravity, leg, platform, qtol, min_leg, u_tol, max_cond, a_axes, c_axes, drive
):
    """
    Pack everything the kernel needs into one contiguous float64 vector.

    A (18), b (18), L_char, g (3), leg = [m1, c1, I1x, I1y, I1z, m2, c2, I2x, I2y, I2z, k, l0],
    platform = [mp, g_p (3), I_p (3)], the tolerances [qtol, min_leg, u_tol, max_cond], the unit
    joint axes a_i (18, R_b) and c_i (18, R_p), and drive = [r, J_m, viscous_friction,
    coulomb_friction, coulomb_velocity, efficiency, torque_constant, zero_length, motor_signs (6),
    zero_offsets (6), stribeck_amplitude, stribeck_velocity] with ``r``, ``J_m`` and
    ``stribeck_amplitude`` from :mod:`stewart_dynamics.model.drive`. Fewer arguments make the
    numba call cheaper.
    """
    out = np.concatenate(
        [
            np.ravel(A),
            np.ravel(b),
            [L_char],
            gravity,
            leg,
            platform,
            [qtol, min_leg, u_tol, max_cond],
            np.ravel(a_axes),
            np.ravel(c_axes),
            drive,
        ]
    ).astype(np.float64)
    assert out.shape == (N_CONSTANTS,)
    return out


@numba.njit(cache=True, nogil=True, error_model='numpy', fastmath=_FASTMATH)
def _vector_angle(ux, uy, uz, vx, vy, vz):
    """Angle between u and v, ``atan2(|u x v|, u . v)`` [rad] (kinematics.joint_angle)."""
    cx, cy, cz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
    return math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), ux * vx + uy * vy + uz * vz)


@numba.njit(cache=True, nogil=True, error_model='numpy', fastmath=_FASTMATH)
def _inverse_dynamics_one(
    k, c, p, q, v, w, a, al, out, rows, out_cond, status, R, Jinv, wrench, W, perm
):
    """
    Compute setpoint ``k`` of the batch.

    ``c`` from :func:`pack_constants`; ``out`` (M, N, 6) receives the requested rows of
    :data:`OUTPUT_FIELDS` (lengths, rates, accelerations, forces, and of the drive, the joint
    angles and their cosines those requested): field ``j`` goes to row ``rows[j]``, not at all
    where ``rows[j] < 0``. ``out_cond`` (N,) receives the conditioning, ``status`` (N,) the status
    code. ``R``, ``Jinv``, ``wrench``, ``W``, ``perm`` are scratch arrays (3, 3), (6, 6), (6,),
    (6, 6), (6,) int.
    """
    qtol, min_leg, u_tol, max_cond = c[_TOL], c[_TOL + 1], c[_TOL + 2], c[_TOL + 3]
    L_char = c[_L]
    for j in range(3):
        if not (
            math.isfinite(p[k, j])
            and math.isfinite(v[k, j])
            and math.isfinite(w[k, j])
            and math.isfinite(a[k, j])
            and math.isfinite(al[k, j])
        ):
            status[k] = STATUS_NON_FINITE
            return
    qx, qy, qz, qw = q[k, 0], q[k, 1], q[k, 2], q[k, 3]
    qn = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    if not abs(qn - 1.0) <= qtol:  # NaN fails too
        status[k] = STATUS_QUATERNION if math.isfinite(qn) else STATUS_NON_FINITE
        return
    qx, qy, qz, qw = qx / qn, qy / qn, qz / qn, qw / qn
    R[0, 0] = 1 - 2 * (qy * qy + qz * qz)
    R[0, 1] = 2 * (qx * qy - qz * qw)
    R[0, 2] = 2 * (qx * qz + qy * qw)
    R[1, 0] = 2 * (qx * qy + qz * qw)
    R[1, 1] = 1 - 2 * (qx * qx + qz * qz)
    R[1, 2] = 2 * (qy * qz - qx * qw)
    R[2, 0] = 2 * (qx * qz - qy * qw)
    R[2, 1] = 2 * (qy * qz + qx * qw)
    R[2, 2] = 1 - 2 * (qx * qx + qy * qy)

    m1, c1, I1x, I1y, I1z = c[_LEG], c[_LEG + 1], c[_LEG + 2], c[_LEG + 3], c[_LEG + 4]
    m2, c2, I2x, I2y0, I2z0 = c[_LEG + 5], c[_LEG + 6], c[_LEG + 7], c[_LEG + 8], c[_LEG + 9]
    kk, l0 = c[_LEG + 10], c[_LEG + 11]
    gx, gy, gz = c[_G], c[_G + 1], c[_G + 2]
    wx, wy, wz = w[k, 0], w[k, 1], w[k, 2]
    row_phi_b, row_phi_p = rows[_PHI_B], rows[_PHI_P]
    row_cos_b, row_cos_p = rows[_COS_B], rows[_COS_P]
    base_axes = row_phi_b >= 0 or row_cos_b >= 0
    platform_axes = row_phi_p >= 0 or row_cos_p >= 0

    for r in range(6):
        wrench[r] = 0.0
    for i in range(6):
        ax, ay, az = c[_A + 3 * i], c[_A + 3 * i + 1], c[_A + 3 * i + 2]
        bx, by, bz = c[_B + 3 * i], c[_B + 3 * i + 1], c[_B + 3 * i + 2]
        # eqs. (3)-(5): r_b = R b_i, d = p + r_b - A_i, l_i = |d|, n = d / l_i
        rbx = R[0, 0] * bx + R[0, 1] * by + R[0, 2] * bz
        rby = R[1, 0] * bx + R[1, 1] * by + R[1, 2] * bz
        rbz = R[2, 0] * bx + R[2, 1] * by + R[2, 2] * bz
        dx, dy, dz = p[k, 0] + rbx - ax, p[k, 1] + rby - ay, p[k, 2] + rbz - az
        l_i = math.sqrt(dx * dx + dy * dy + dz * dz)
        if not l_i > min_leg:
            status[k] = STATUS_SHORT_LEG
            return
        inv_l = 1.0 / l_i
        nx, ny, nz = dx * inv_l, dy * inv_l, dz * inv_l
        # eq. (2): leg frame columns x = n, y, z
        sg = ny
        cg = math.sqrt(nx * nx + nz * nz)
        if not cg > u_tol:
            status[k] = STATUS_U_JOINT
            return
        inv_cg = 1.0 / cg
        inv_lcg = inv_l * inv_cg
        cb, sb = nx * inv_cg, -nz * inv_cg
        yx, yy, yz = -sg * cb, cg, sg * sb
        zx, zz = sb, cb  # z_y = 0
        # eq. (9): row i of J_inv = [r_b x n, n]
        Jinv[i, 0] = rby * nz - rbz * ny
        Jinv[i, 1] = rbz * nx - rbx * nz
        Jinv[i, 2] = rbx * ny - rby * nx
        Jinv[i, 3], Jinv[i, 4], Jinv[i, 5] = nx, ny, nz
        # eqs. (30)-(32): velocity and acceleration of B_i
        vBx = v[k, 0] + wy * rbz - wz * rby
        vBy = v[k, 1] + wz * rbx - wx * rbz
        vBz = v[k, 2] + wx * rby - wy * rbx
        wrx, wry, wrz = wy * rbz - wz * rby, wz * rbx - wx * rbz, wx * rby - wy * rbx
        aBx = a[k, 0] + al[k, 1] * rbz - al[k, 2] * rby + wy * wrz - wz * wry
        aBy = a[k, 1] + al[k, 2] * rbx - al[k, 0] * rbz + wz * wrx - wx * wrz
        aBz = a[k, 2] + al[k, 0] * rby - al[k, 1] * rbx + wx * wry - wy * wrx
        # eq. (41), corrected: Q_dot from the leg-frame components of v_B
        vx = nx * vBx + ny * vBy + nz * vBz
        vy = yx * vBx + yy * vBy + yz * vBz
        vz = zx * vBx + zz * vBz
        dl = vx
        dbeta = -vz * inv_lcg
        dgamma = vy * inv_l
        # leg angular velocity and its Q_ddot = 0 acceleration, leg frame
        ox, oy, oz = sg * dbeta, cg * dbeta, dgamma
        dox, doy = cg * dbeta * dgamma, -sg * dbeta * dgamma  # doz = 0
        # dJ/dt Q_dot = 2 dl omega x e_x + l_i domega x e_x + l_i omega x (omega x e_x)
        bBx = -l_i * (oy * oy + oz * oz)
        bBy = 2.0 * dl * oz + l_i * ox * oy
        bBz = -2.0 * dl * oy - l_i * doy + l_i * ox * oz
        # eq. (29): Q_ddot
        ex = nx * aBx + ny * aBy + nz * aBz - bBx
        ey = yx * aBx + yy * aBy + yz * aBz - bBy
        ez = zx * aBx + zz * aBz - bBz
        ddl = ex
        ddbeta = -ez * inv_lcg
        ddgamma = ey * inv_l
        out[_LEN, k, i], out[_RATE, k, i], out[_ACC, k, i] = l_i, dl, ddl
        # passive joint angles: angle(n_i, a_i) at the U joint, angle(n_i, R c_i) at the S joint,
        # and their cosines n_i . a_i, n_i . R c_i (unit axes)
        if base_axes:
            jx, jy, jz = c[_AXA + 3 * i], c[_AXA + 3 * i + 1], c[_AXA + 3 * i + 2]
            if row_cos_b >= 0:
                out[row_cos_b, k, i] = nx * jx + ny * jy + nz * jz
            if row_phi_b >= 0:
                out[row_phi_b, k, i] = _vector_angle(nx, ny, nz, jx, jy, jz)
        if platform_axes:
            jx, jy, jz = c[_AXC + 3 * i], c[_AXC + 3 * i + 1], c[_AXC + 3 * i + 2]
            ux = R[0, 0] * jx + R[0, 1] * jy + R[0, 2] * jz
            uy = R[1, 0] * jx + R[1, 1] * jy + R[1, 2] * jz
            uz = R[2, 0] * jx + R[2, 1] * jy + R[2, 2] * jz
            if row_cos_p >= 0:
                out[row_cos_p, k, i] = nx * ux + ny * uy + nz * uz
            if row_phi_p >= 0:
                out[row_phi_p, k, i] = _vector_angle(nx, ny, nz, ux, uy, uz)
        # eq. (73), closed form (diagonal)
        grow = kk * (l_i - l0) * (l_i - l0)
        I2y, I2z = I2y0 + grow, I2z0 + grow
        K = m1 * c1 * c1 + m2 * (l_i - c2) * (l_i - c2)
        M11 = m2
        M22 = cg * cg * (K + I1y + I2y) + sg * sg * (I1x + I2x)
        M33 = K + I1z + I2z
        # eqs. (74)-(82): C + G, base acceleration -g, leg frame
        glx = nx * gx + ny * gy + nz * gz
        gly = yx * gx + yy * gy + yz * gz
        glz = zx * gx + zz * gz
        wwx, wwy, wwz = -(oy * oy + oz * oz), ox * oy, ox * oz  # omega x (omega x e_x)
        dwz = -doy  # (domega x e_x)_z; its y component is doz = 0
        # The cylinder's axial force passes through A_i: no moment about A_i, no generalised force.
        aC1y, aC1z = -gly + c1 * wwy, -glz + c1 * (dwz + wwz)
        aC2x = -glx + bBx - c2 * wwx
        aC2y = -gly + bBy - c2 * wwy
        aC2z = -glz + bBz - c2 * (dwz + wwz)
        f1y, f1z = m1 * aC1y, m1 * aC1z
        f2x, f2y, f2z = m2 * aC2x, m2 * aC2y, m2 * aC2z
        # n_Cj = I domega + omega x (I omega), domega = [dox, doy, 0]
        n1x = I1x * dox + oy * I1z * oz - oz * I1y * oy
        n1y = I1y * doy + oz * I1x * ox - ox * I1z * oz
        n1z = ox * I1y * oy - oy * I1x * ox
        n2x = I2x * dox + oy * I2z * oz - oz * I2y * oy
        n2y = I2y * doy + oz * I2x * ox - ox * I2z * oz
        n2z = ox * I2y * oy - oy * I2x * ox
        # n_1 about A = n_C2 + S_2 x f_C2 + P_1 x f_2 + n_C1 + S_1 x f_C1,
        # with S x f = s [0, -f_z, f_y] for S = s e_x
        Nx = n2x + n1x
        Ny = n2y + c2 * f2z - l_i * f2z + n1y - c1 * f1z
        Nz = n2z - c2 * f2y + l_i * f2y + n1z + c1 * f1y
        D1 = M11 * ddl + f2x
        D2 = M22 * ddbeta + sg * Nx + cg * Ny
        D3 = M33 * ddgamma + Nz
        # eq. (87): h = (J_Bi^v)^-t D, back to the base frame
        h1, h2, h3 = D1, D3 * inv_l, -D2 * inv_lcg
        hx = h1 * nx + h2 * yx + h3 * zx
        hy = h1 * ny + h2 * yy
        hz = h1 * nz + h2 * yz + h3 * zz
        wrench[0] += rby * hz - rbz * hy
        wrench[1] += rbz * hx - rbx * hz
        wrench[2] += rbx * hy - rby * hx
        wrench[3] += hx
        wrench[4] += hy
        wrench[5] += hz

    # eq. (88) about the CoM G, moved to C:
    # f = m (a_G - g), n_C = I_G alpha + omega x I_G omega + r x f
    mp, gpx, gpy, gpz = c[_PLAT], c[_PLAT + 1], c[_PLAT + 2], c[_PLAT + 3]
    Ipx, Ipy, Ipz = c[_PLAT + 4], c[_PLAT + 5], c[_PLAT + 6]
    rx = R[0, 0] * gpx + R[0, 1] * gpy + R[0, 2] * gpz
    ry = R[1, 0] * gpx + R[1, 1] * gpy + R[1, 2] * gpz
    rz = R[2, 0] * gpx + R[2, 1] * gpy + R[2, 2] * gpz
    wrx, wry, wrz = wy * rz - wz * ry, wz * rx - wx * rz, wx * ry - wy * rx
    fx = mp * (a[k, 0] + al[k, 1] * rz - al[k, 2] * ry + wy * wrz - wz * wry - gx)
    fy = mp * (a[k, 1] + al[k, 2] * rx - al[k, 0] * rz + wz * wrx - wx * wrz - gy)
    fz = mp * (a[k, 2] + al[k, 0] * ry - al[k, 1] * rx + wx * wry - wy * wrx - gz)
    # I_G = R diag(Ip) R^t applied to omega and alpha through body components
    wb0 = R[0, 0] * wx + R[1, 0] * wy + R[2, 0] * wz
    wb1 = R[0, 1] * wx + R[1, 1] * wy + R[2, 1] * wz
    wb2 = R[0, 2] * wx + R[1, 2] * wy + R[2, 2] * wz
    ab0 = R[0, 0] * al[k, 0] + R[1, 0] * al[k, 1] + R[2, 0] * al[k, 2]
    ab1 = R[0, 1] * al[k, 0] + R[1, 1] * al[k, 1] + R[2, 1] * al[k, 2]
    ab2 = R[0, 2] * al[k, 0] + R[1, 2] * al[k, 1] + R[2, 2] * al[k, 2]
    Iw0, Iw1, Iw2 = Ipx * wb0, Ipy * wb1, Ipz * wb2
    # body components of I alpha + omega x I omega, then to R_b
    e0 = Ipx * ab0 + wb1 * Iw2 - wb2 * Iw1
    e1 = Ipy * ab1 + wb2 * Iw0 - wb0 * Iw2
    e2 = Ipz * ab2 + wb0 * Iw1 - wb1 * Iw0
    wrench[0] += R[0, 0] * e0 + R[0, 1] * e1 + R[0, 2] * e2 + ry * fz - rz * fy
    wrench[1] += R[1, 0] * e0 + R[1, 1] * e1 + R[1, 2] * e2 + rz * fx - rx * fz
    wrench[2] += R[2, 0] * e0 + R[2, 1] * e1 + R[2, 2] * e2 + rx * fy - ry * fx
    wrench[3] += fx
    wrench[4] += fy
    wrench[5] += fz

    # eq. (97): Gamma = J^t wrench with J = J_inv^-1, inverted in place (Gauss-Jordan, partial
    # pivoting: rows are swapped during the elimination and the columns of the inverse swapped
    # back at the end).
    scale = 0.0
    fro_J = 0.0
    for r in range(6):
        for col in range(6):
            x = Jinv[r, col]
            scale = max(scale, abs(x))
            if col < 3:
                x = x / L_char
            fro_J += x * x
            W[r, col] = Jinv[r, col]
    for col in range(6):
        piv = col
        for r in range(col + 1, 6):
            if abs(W[r, col]) > abs(W[piv, col]):
                piv = r
        if not abs(W[piv, col]) > SINGULAR_PIVOT_TOL * scale:
            status[k] = STATUS_SINGULAR
            return
        perm[col] = piv
        if piv != col:
            for cc in range(6):
                W[col, cc], W[piv, cc] = W[piv, cc], W[col, cc]
        inv_p = 1.0 / W[col, col]
        W[col, col] = 1.0
        for cc in range(6):
            W[col, cc] *= inv_p
        for r in range(6):
            if r != col:
                f = W[r, col]
                W[r, col] = 0.0
                for cc in range(6):
                    W[r, cc] -= f * W[col, cc]
    for col in range(5, -1, -1):
        if perm[col] != col:
            for r in range(6):
                W[r, col], W[r, perm[col]] = W[r, perm[col]], W[r, col]
    # Gamma_i = sum_r J[r, i] wrench[r]; ||J_h^-1||_F with J_h^-1 = diag(L, L, L, 1, 1, 1) J
    fro_Ji = 0.0
    for r in range(6):
        sr = L_char if r < 3 else 1.0
        for col in range(6):
            x = W[r, col] * sr
            fro_Ji += x * x
    # drive model (drive.py), per leg: r, J_m, b, F_c, v_c, eta, K_t, zero_length, s_m, theta_0
    r_m, J_m, b_v, F_c, v_c = c[_DRV], c[_DRV + 1], c[_DRV + 2], c[_DRV + 3], c[_DRV + 4]
    eta, K_t, l_zero = c[_DRV + 5], c[_DRV + 6], c[_DRV + 7]
    row_theta, row_omega = rows[_THETA], rows[_OMEGA]
    row_tau, row_current = rows[_TAU], rows[_CURRENT]
    torque = row_tau >= 0 or row_current >= 0
    drive = torque or row_theta >= 0 or row_omega >= 0
    for i in range(6):
        s = 0.0
        for r in range(6):
            s += W[r, i] * wrench[r]
        out[_FORCE, k, i] = s
        if not drive:
            continue
        dl = out[_RATE, k, i]
        s_m = c[_DRV + 8 + i]
        if torque:
            dry = F_c
            if c[_DRV + 20] != 0.0:  # the Stribeck excess, off by default
                dry += c[_DRV + 20] * math.exp(-(dl / c[_DRV + 21]) ** 2)
            F_load = s + b_v * dl + dry * math.tanh(dl / v_c)
            alpha_m = s_m * (out[_ACC, k, i] / r_m)
            if F_load * dl >= 0.0:  # the motor drives the load
                tau_m = J_m * alpha_m + s_m * (r_m * F_load / eta)
            else:  # the load back-drives the motor
                tau_m = J_m * alpha_m + s_m * (r_m * F_load * eta)
            if row_tau >= 0:
                out[row_tau, k, i] = tau_m
            if row_current >= 0:
                out[row_current, k, i] = tau_m / K_t
        if row_theta >= 0:
            out[row_theta, k, i] = s_m * ((out[_LEN, k, i] - l_zero) / r_m) + c[_DRV + 14 + i]
        if row_omega >= 0:
            out[row_omega, k, i] = s_m * (dl / r_m)
    cond = math.sqrt(fro_J * fro_Ji) / 6.0
    out_cond[k] = cond
    if not cond <= max_cond:
        status[k] = STATUS_SINGULAR
        return
    # finite inputs can still overflow (e.g. |omega| ~ 1e160)
    for j in range(_N_CORE):
        for i in range(6):
            if not math.isfinite(out[j, k, i]):
                status[k] = STATUS_NON_FINITE_RESULT
                return
    for j in range(_N_CORE, out.shape[0]):
        for i in range(6):
            if not math.isfinite(out[j, k, i]):
                status[k] = STATUS_NON_FINITE_RESULT
                return
    status[k] = STATUS_OK


@numba.njit(cache=True, nogil=True, error_model='numpy', fastmath=_FASTMATH)
def inverse_dynamics_batch(c, p, q, v, w, a, al, flags, out, out_cond, status):
    """
    Eqs. (3)-(97) for every setpoint of a batch; see :func:`_inverse_dynamics_one`.

    ``flags``: bit ``j`` requests row ``j`` of :data:`OUTPUT_FIELDS` (:func:`output_flags`; the
    core rows are computed whatever it says); ``out`` (M, N, 6) has one row per requested field,
    in that order. Returns the number of setpoints whose status is not ``STATUS_OK``.
    """
    # scratch: one float and one integer allocation (each costs about as much as a leg's work
    # in a single-setpoint call), cut into views
    scratch = np.empty(9 + 36 + 6 + 36)
    R = scratch[:9].reshape((3, 3))
    Jinv = scratch[9:45].reshape((6, 6))
    wrench = scratch[45:51]
    W = scratch[51:].reshape((6, 6))
    ints = np.empty(6 + N_OUTPUTS, dtype=np.int64)
    perm = ints[:6]
    rows = ints[6:]  # row of out of each field of OUTPUT_FIELDS, -1 where not requested
    m = 0
    for j in range(N_OUTPUTS):
        if j < _N_CORE or (flags >> j) & 1:
            rows[j] = m
            m += 1
        else:
            rows[j] = -1
    bad = 0
    for k in range(p.shape[0]):
        _inverse_dynamics_one(
            k, c, p, q, v, w, a, al, out, rows, out_cond, status, R, Jinv, wrench, W, perm
        )
        if status[k] != STATUS_OK:
            bad += 1
    return bad

"""
Independent reference model of the 6-UPS Gough-Stewart platform.

Written from the physics contract only (never from the core package's source),
so that the tests built on it do not share the core's mistakes.

Contents
--------
* ``RefParams``                - parameters (same field names as the core's PlatformParameters)
* ``leg_state``                - exact analytic kinematics of the 13 bodies (positions, velocities,
                                 accelerations, angular velocities/accelerations), no finite
                                 differences
* ``ne_inverse_dynamics``      - (a) per-body Newton-Euler of the 13 bodies with explicit joint
                                 reactions: 78 unknowns, 78 equations, solved for Gamma
* ``kane_inverse_dynamics``    - (a') second, independent assembly: virtual power (Kane) with the
                                 same inertial forces; eliminates all joint reactions
* ``rigid_platform_forces``    - massless legs: Gamma = J^-T * platform wrench
* ``energy``                   - (b) kinetic and potential energy of the 13 bodies
* ``lengths``                  - leg lengths
* trajectory / random-state helpers shared by the tests
* ``fd1`` / ``fd2``            - 8th-order central finite differences

Conventions (contract): quaternions are (x, y, z, w); twist and its derivative are in R_b;
Gamma_i > 0 extends leg i (force +Gamma_i n_i on the piston, -Gamma_i n_i on the cylinder).
Piston inertia is diag(I2x, I2y + k (l-l0)^2, I2z + k (l-l0)^2) at the current length and its
moment about its CoM is I(l) alpha + omega x (I(l) omega) (no dI/dt term).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

BASE_ANGLES_DEG = np.array([-15.0, 15.0, 105.0, 135.0, 225.0, 255.0])
PLATFORM_ANGLES_DEG = np.array([-45.0, 45.0, 75.0, 165.0, 195.0, 285.0])
BASE_RADIUS = 0.5
PLATFORM_RADIUS = 0.3
HOME_POSITION = np.array([0.0, 0.0, 0.78])

EY = np.array([0.0, 1.0, 0.0])

PARAM_FIELDS = (
    'base_anchors',
    'platform_anchors',
    'gravity',
    'cylinder_mass',
    'cylinder_com',
    'cylinder_inertia',
    'piston_mass',
    'piston_com',
    'piston_inertia',
    'piston_inertia_length_coeff',
    'piston_inertia_length_ref',
    'platform_mass',
    'platform_com',
    'platform_inertia',
)


def _circle(radius, angles_deg):
    a = np.deg2rad(angles_deg)
    return np.stack([radius * np.cos(a), radius * np.sin(a), np.zeros_like(a)], axis=1)


@dataclass(frozen=True)
class RefParams:
    """Contract values (Table 1 + default geometry) unless overridden."""

    base_anchors: np.ndarray = field(default_factory=lambda: _circle(BASE_RADIUS, BASE_ANGLES_DEG))
    platform_anchors: np.ndarray = field(
        default_factory=lambda: _circle(PLATFORM_RADIUS, PLATFORM_ANGLES_DEG)
    )
    gravity: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -9.81]))
    cylinder_mass: float = 0.5
    cylinder_com: float = 0.25
    cylinder_inertia: np.ndarray = field(
        default_factory=lambda: np.array([0.0002, 0.0038, 0.0038])
    )
    piston_mass: float = 1.0
    piston_com: float = 0.25
    piston_inertia: np.ndarray = field(default_factory=lambda: 1e-4 * np.array([13.0, 6.25, 6.25]))
    piston_inertia_length_coeff: float = 0.083
    piston_inertia_length_ref: float = 0.83
    platform_mass: float = 3.0
    platform_com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    platform_inertia: np.ndarray = field(default_factory=lambda: np.array([0.375, 0.1875, 0.1875]))

    def replace(self, **kw) -> 'RefParams':
        kw = {
            k: (np.asarray(v, dtype=float) if isinstance(v, (list, tuple, np.ndarray)) else v)
            for k, v in kw.items()
        }
        return dataclasses.replace(self, **kw)

    def scaled_legs(self, s: float) -> 'RefParams':
        """Return the parameters with every leg inertial parameter (masses, moments, k) times s."""
        return self.replace(
            cylinder_mass=self.cylinder_mass * s,
            cylinder_inertia=np.asarray(self.cylinder_inertia) * s,
            piston_mass=self.piston_mass * s,
            piston_inertia=np.asarray(self.piston_inertia) * s,
            piston_inertia_length_coeff=self.piston_inertia_length_coeff * s,
        )


def core_scaled_legs(core_params, s):
    """
    Return core parameters with the same leg scaling, through the public replace().

    Same leg scaling applied to a core PlatformParameters through its public replace().
    """
    return core_params.replace(
        cylinder_mass=float(core_params.cylinder_mass) * s,
        cylinder_inertia=list(np.asarray(core_params.cylinder_inertia, float) * s),
        piston_mass=float(core_params.piston_mass) * s,
        piston_inertia=list(np.asarray(core_params.piston_inertia, float) * s),
        piston_inertia_length_coeff=float(core_params.piston_inertia_length_coeff) * s,
    )


def params_from_core(core_params) -> RefParams:
    """Copy the numeric fields of a core PlatformParameters (public attributes only)."""
    kw = {}
    for f in PARAM_FIELDS:
        v = getattr(core_params, f)
        arr = np.array(v, dtype=float)
        kw[f] = float(arr) if arr.ndim == 0 else arr
    return RefParams(**kw)


# ----------------------------------------------------------------------------- rotations
def skew(r):
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def quat_to_matrix(q):
    """Rotation matrix of a (x, y, z, w) quaternion (normalised here)."""
    x, y, z, w = np.asarray(q, float) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quat(R):
    """(x, y, z, w) unit quaternion with w >= 0 of a rotation matrix (Shepperd)."""
    R = np.asarray(R, float)
    tr = np.trace(R)
    cands = [tr, R[0, 0], R[1, 1], R[2, 2]]
    k = int(np.argmax(cands))
    if k == 0:
        w = 0.5 * np.sqrt(1 + tr)
        x = (R[2, 1] - R[1, 2]) / (4 * w)
        y = (R[0, 2] - R[2, 0]) / (4 * w)
        z = (R[1, 0] - R[0, 1]) / (4 * w)
    elif k == 1:
        x = 0.5 * np.sqrt(1 + 2 * R[0, 0] - tr)
        w = (R[2, 1] - R[1, 2]) / (4 * x)
        y = (R[0, 1] + R[1, 0]) / (4 * x)
        z = (R[0, 2] + R[2, 0]) / (4 * x)
    elif k == 2:
        y = 0.5 * np.sqrt(1 + 2 * R[1, 1] - tr)
        w = (R[0, 2] - R[2, 0]) / (4 * y)
        x = (R[0, 1] + R[1, 0]) / (4 * y)
        z = (R[1, 2] + R[2, 1]) / (4 * y)
    else:
        z = 0.5 * np.sqrt(1 + 2 * R[2, 2] - tr)
        w = (R[1, 0] - R[0, 1]) / (4 * z)
        x = (R[0, 2] + R[2, 0]) / (4 * z)
        y = (R[1, 2] + R[2, 1]) / (4 * z)
    q = np.array([x, y, z, w])
    q /= np.linalg.norm(q)
    return q if q[3] >= 0 else -q


def rot_axis_angle(axis_angle):
    """Rodrigues: rotation matrix exp([phi]x)."""
    phi = np.asarray(axis_angle, float)
    th = np.linalg.norm(phi)
    if th < 1e-300:
        return np.eye(3)
    K = skew(phi / th)
    return np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K


def Rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def Ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def Rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _as_R(orientation):
    o = np.asarray(orientation, float)
    return quat_to_matrix(o) if o.shape == (4,) else o


# ----------------------------------------------------------------------------- kinematics
def leg_state(P: RefParams, p, orientation, v, w, a=None, al=None):
    """
    Exact kinematics of the platform and of the 12 leg bodies.

    orientation: (x,y,z,w) quaternion or 3x3 matrix.  Returns a dict with platform data and a
    list ``legs`` of per-leg dicts.  Everything analytic (chain rule), no finite differences.
    """
    p = np.asarray(p, float)
    v = np.asarray(v, float)
    w = np.asarray(w, float)
    a = np.zeros(3) if a is None else np.asarray(a, float)
    al = np.zeros(3) if al is None else np.asarray(al, float)
    R = _as_R(orientation)
    A_all = np.asarray(P.base_anchors, float)
    b_all = np.asarray(P.platform_anchors, float)
    c1, c2 = float(P.cylinder_com), float(P.piston_com)
    k, l0 = float(P.piston_inertia_length_coeff), float(P.piston_inertia_length_ref)
    I1 = np.asarray(P.cylinder_inertia, float)
    I2 = np.asarray(P.piston_inertia, float)

    rg = R @ np.asarray(P.platform_com, float)
    plat = {
        'R': R,
        'G': p + rg,
        'vG': v + np.cross(w, rg),
        'aG': a + np.cross(al, rg) + np.cross(w, np.cross(w, rg)),
        'omega': w,
        'alpha': al,
        'Iw': R @ np.diag(np.asarray(P.platform_inertia, float)) @ R.T,
    }
    legs = []
    for i in range(6):
        A = A_all[i]
        r = R @ b_all[i]
        B = p + r
        vB = v + np.cross(w, r)
        aB = a + np.cross(al, r) + np.cross(w, np.cross(w, r))
        d = B - A
        l_i = np.linalg.norm(d)
        n = d / l_i
        ld = n @ vB
        nd = (vB - ld * n) / l_i
        ldd = n @ aB + (vB @ vB - ld * ld) / l_i
        ndd = (aB - ldd * n - 2 * ld * nd) / l_i
        # gamma = asin(n_y)
        gam = np.arcsin(n[1])
        cg, sg = np.cos(gam), np.sin(gam)
        gd = nd[1] / cg
        gdd = (ndd[1] + sg * gd * gd) / cg
        # beta = atan2(-n_z, n_x)
        u, uu, ud, udd = n[0], -n[2], nd[0], ndd[0]
        wd_, wdd_ = -nd[2], -ndd[2]
        bet = np.arctan2(uu, u)
        D = u * u + uu * uu
        N = u * wd_ - uu * ud
        bd = N / D
        Nd = u * wdd_ - uu * udd
        Dd = 2 * (u * ud + uu * wd_)
        bdd = (Nd * D - N * Dd) / D**2
        RL = Ry(bet) @ Rz(gam)
        zL = RL[:, 2]
        om = bd * EY + gd * zL
        alp = bdd * EY + gdd * zL + gd * np.cross(bd * EY, zL)
        h = np.cross(EY, zL)
        h = h / np.linalg.norm(h)
        I2l = I2 + np.array([0.0, k * (l_i - l0) ** 2, k * (l_i - l0) ** 2])
        legs.append(
            {
                'A': A,
                'B': B,
                'vB': vB,
                'aB': aB,
                'l': l_i,
                'n': n,
                'ld': ld,
                'ldd': ldd,
                'nd': nd,
                'ndd': ndd,
                'beta': bet,
                'gamma': gam,
                'bd': bd,
                'bdd': bdd,
                'gd': gd,
                'gdd': gdd,
                'RL': RL,
                'omega': om,
                'alpha': alp,
                'h': h,
                'C1': A + c1 * n,
                'vC1': c1 * nd,
                'aC1': c1 * ndd,
                'C2': B - c2 * n,
                'vC2': vB - c2 * nd,
                'aC2': aB - c2 * ndd,
                'I1w': RL @ np.diag(I1) @ RL.T,
                'I2w': RL @ np.diag(I2l) @ RL.T,
            }
        )
    return {'platform': plat, 'legs': legs}


def lengths(P: RefParams, p, orientation):
    R = _as_R(orientation)
    B = np.asarray(p, float) + (R @ np.asarray(P.platform_anchors, float).T).T
    return np.linalg.norm(B - np.asarray(P.base_anchors, float), axis=1)


def _inertial(m, acc, g, Iw, om, alp):
    """(m (a - g), I alpha + omega x I omega): what the applied forces must supply."""
    return m * (acc - g), Iw @ alp + np.cross(om, Iw @ om)

# ----------------------------------------------------------------------------- (a) Newton-Euler


def ne_inverse_dynamics(P: RefParams, p, orientation, v, w, a, al, return_all=False):
    """
    Per-body Newton-Euler of the 13 bodies with explicit joint reactions.

    Unknowns per leg i (offset 13 i):
      0:3  F_U  force of the base on the cylinder at A_i
      3    M_U  U-joint constraint moment of the base on the cylinder, along h = e_y x z_leg
      4:6  prismatic reaction force of the cylinder on the piston, along y_leg, z_leg (perp. to n),
           applied at the piston CoM C2
      6:9  M_P  prismatic reaction moment of the cylinder on the piston
      9    Gamma actuator force, +Gamma n on the piston (at C2), -Gamma n on the cylinder
      10:13 F_S force of the piston on the platform at B_i (ball joint: no moment)
    Equations: cylinder force/moment (about C1), piston force/moment (about C2) per leg,
    platform force/moment (about G).
    """
    S = leg_state(P, p, orientation, v, w, a, al)
    g = np.asarray(P.gravity, float)
    m1, m2, mp = float(P.cylinder_mass), float(P.piston_mass), float(P.platform_mass)
    M = np.zeros((78, 78))
    rhs = np.zeros(78)
    pl = S['platform']
    for i, L in enumerate(S['legs']):
        o, e = 13 * i, 12 * i
        n, RL = L['n'], L['RL']
        yL, zL = RL[:, 1], RL[:, 2]
        Pmat = np.column_stack([yL, zL, n])  # prismatic force + Gamma: Pmat @ [fy, fz, Gamma]
        cols_P = [o + 4, o + 5, o + 9]
        # cylinder force: F_U - (fy yL + fz zL + Gamma n) = m1 (a1 - g)
        M[e:e + 3, o:o + 3] = np.eye(3)
        M[e:e + 3, cols_P] = -Pmat
        F1, M1 = _inertial(m1, L['aC1'], g, L['I1w'], L['omega'], L['alpha'])
        rhs[e:e + 3] = F1
        # cylinder moment about C1: (A-C1) x F_U + M_U h - M_P - (C2-C1) x (prismatic + Gamma) = M1
        M[e + 3:e + 6, o:o + 3] = skew(L['A'] - L['C1'])
        M[e + 3:e + 6, o + 3] = L['h']
        M[e + 3:e + 6, o + 6:o + 9] = -np.eye(3)
        M[e + 3:e + 6, cols_P] = -skew(L['C2'] - L['C1']) @ Pmat
        rhs[e + 3:e + 6] = M1
        # piston force: prismatic + Gamma n - F_S = m2 (a2 - g)
        M[e + 6:e + 9, cols_P] = Pmat
        M[e + 6:e + 9, o + 10:o + 13] = -np.eye(3)
        F2, M2 = _inertial(m2, L['aC2'], g, L['I2w'], L['omega'], L['alpha'])
        rhs[e + 6:e + 9] = F2
        # piston moment about C2: M_P + (B-C2) x (-F_S) = M2
        M[e + 9:e + 12, o + 6:o + 9] = np.eye(3)
        M[e + 9:e + 12, o + 10:o + 13] = -skew(L['B'] - L['C2'])
        rhs[e + 9:e + 12] = M2
        # platform: sum F_S, sum (B-G) x F_S
        M[72:75, o + 10:o + 13] = np.eye(3)
        M[75:78, o + 10:o + 13] = skew(L['B'] - pl['G'])
    Fp, Mp = _inertial(mp, pl['aG'], g, pl['Iw'], pl['omega'], pl['alpha'])
    rhs[72:75] = Fp
    rhs[75:78] = Mp
    # column/row equilibration for accuracy (solution unchanged)
    cs = 1.0 / np.maximum(np.abs(M).max(axis=0), 1e-300)
    Ms = M * cs
    rs = 1.0 / np.maximum(np.abs(Ms).max(axis=1), 1e-300)
    x = np.linalg.solve(Ms * rs[:, None], rhs * rs) * cs
    x = x + (np.linalg.solve(Ms * rs[:, None], (rhs - M @ x) * rs) * cs)  # one refinement step
    gam = x[9::13].copy()
    if return_all:
        return gam, x, M, rhs, S
    return gam


# ----------------------------------------------------------------------------- (a') Kane / virtual
# power
def _partial_velocities(P, p, R):
    """Return leg rates and body velocities for each of the 6 unit platform twists (R_b)."""
    out = []
    for j in range(6):
        t = np.zeros(6)
        t[j] = 1.0
        S = leg_state(P, p, R, t[:3], t[3:])
        out.append(S)
    return out


def kane_inverse_dynamics(P: RefParams, p, orientation, v, w, a, al):
    """
    Return the actuator forces by the virtual-power (Kane) assembly.

    Virtual-power assembly: sum_i Gamma_i dl_i^j = sum_bodies F*.v^j + M*.omega^j for each
    partial twist j.  Independent of any joint-reaction bookkeeping.
    """
    R = _as_R(orientation)
    S = leg_state(P, p, R, v, w, a, al)
    g = np.asarray(P.gravity, float)
    m1, m2, mp = float(P.cylinder_mass), float(P.piston_mass), float(P.platform_mass)
    pl = S['platform']
    Fp, Mp = _inertial(mp, pl['aG'], g, pl['Iw'], pl['omega'], pl['alpha'])
    F1s, M1s, F2s, M2s = [], [], [], []
    for L in S['legs']:
        F1, M1 = _inertial(m1, L['aC1'], g, L['I1w'], L['omega'], L['alpha'])
        F2, M2 = _inertial(m2, L['aC2'], g, L['I2w'], L['omega'], L['alpha'])
        F1s.append(F1)
        M1s.append(M1)
        F2s.append(F2)
        M2s.append(M2)
    Lmat = np.zeros((6, 6))
    Q = np.zeros(6)
    for j, Sj in enumerate(_partial_velocities(P, p, R)):
        q = Fp @ Sj['platform']['vG'] + Mp @ Sj['platform']['omega']
        for i, Lj in enumerate(Sj['legs']):
            Lmat[j, i] = Lj['ld']
            q += (
                F1s[i] @ Lj['vC1']
                + M1s[i] @ Lj['omega']
                + F2s[i] @ Lj['vC2']
                + M2s[i] @ Lj['omega']
            )
        Q[j] = q
    return np.linalg.solve(Lmat, Q)


# ----------------------------------------------------------------------------- massless legs
def rigid_platform_forces(P: RefParams, p, orientation, v, w, a, al):
    """
    Return the actuator forces of massless legs (two-force members).

    Massless legs (two-force members): sum Gamma_i n_i = mp (aG - g),
    sum (B_i - G) x Gamma_i n_i = Ip alpha + omega x Ip omega.
    """
    S = leg_state(P, p, orientation, v, w, a, al)
    pl = S['platform']
    F, Mo = _inertial(
        float(P.platform_mass),
        pl['aG'],
        np.asarray(P.gravity, float),
        pl['Iw'],
        pl['omega'],
        pl['alpha'],
    )
    JT = np.zeros((6, 6))
    for i, L in enumerate(S['legs']):
        JT[:3, i] = L['n']
        JT[3:, i] = np.cross(L['B'] - pl['G'], L['n'])
    return np.linalg.solve(JT, np.concatenate([F, Mo]))


# ----------------------------------------------------------------------------- (b) energies
def energy(P: RefParams, p, orientation, v, w):
    """
    Return (T, V), the kinetic and potential energy of the 13 bodies.

    (T, V) of the 13 bodies; V = -sum m g . x_CoM (zero at the base origin).
    The piston inertia is taken at the current length (meaningful as energy only for k = 0).
    """
    S = leg_state(P, p, orientation, v, w)
    g = np.asarray(P.gravity, float)
    m1, m2, mp = float(P.cylinder_mass), float(P.piston_mass), float(P.platform_mass)
    pl = S['platform']
    T = 0.5 * mp * pl['vG'] @ pl['vG'] + 0.5 * pl['omega'] @ pl['Iw'] @ pl['omega']
    V = -mp * g @ pl['G']
    for L in S['legs']:
        om = L['omega']
        T += 0.5 * m1 * L['vC1'] @ L['vC1'] + 0.5 * om @ L['I1w'] @ om
        T += 0.5 * m2 * L['vC2'] @ L['vC2'] + 0.5 * om @ L['I2w'] @ om
        V += -m1 * g @ L['C1'] - m2 * g @ L['C2']
    return T, V


def potential(P: RefParams, p, orientation):
    return energy(P, p, orientation, np.zeros(3), np.zeros(3))[1]


# ----------------------------------------------------------------------------- batch wrapper
def reference_batch(P, pos, quat, vel, omg, acc, alp, method='ne'):
    """(lengths, rates, accelerations, forces), each (N, 6), loop per sample."""
    f = {'ne': ne_inverse_dynamics, 'kane': kane_inverse_dynamics, 'rigid': rigid_platform_forces}[
        method
    ]
    N = len(pos)
    out = np.zeros((4, N, 6))
    for s in range(N):
        S = leg_state(P, pos[s], quat[s], vel[s], omg[s], acc[s], alp[s])
        out[0, s] = [L['l'] for L in S['legs']]
        out[1, s] = [L['ld'] for L in S['legs']]
        out[2, s] = [L['ldd'] for L in S['legs']]
        out[3, s] = f(P, pos[s], quat[s], vel[s], omg[s], acc[s], alp[s])
    return out[0], out[1], out[2], out[3]


# ----------------------------------------------------------------------------- random states
def random_rotation(rng, max_deg=15.0):
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    ang = np.deg2rad(max_deg) * rng.uniform(-1, 1)
    return rot_axis_angle(axis * ang)


def random_states(rng, N, max_pos=0.05, max_deg=15.0, vmax=0.3, wmax=1.0, amax=3.0, almax=10.0):
    """N random states near home: positions home +- max_pos, rotations up to max_deg."""
    pos = HOME_POSITION + rng.uniform(-max_pos, max_pos, size=(N, 3))
    quat = np.array([matrix_to_quat(random_rotation(rng, max_deg)) for _ in range(N)])
    vel = rng.uniform(-vmax, vmax, size=(N, 3))
    omg = rng.uniform(-wmax, wmax, size=(N, 3))
    acc = rng.uniform(-amax, amax, size=(N, 3))
    alp = rng.uniform(-almax, almax, size=(N, 3))
    return pos, quat, vel, omg, acc, alp


# ----------------------------------------------------------------------------- analytic trajectory
# p(t) = home + A sin(f t + ph);  R(t) = Rz(a(t)) Ry(b(t)) Rx(c(t)),  angles = amp sin(f t + ph)
_TP_AMP = np.array([0.04, 0.03, 0.035])
_TP_F = np.array([2.1, 2.9, 3.7])
_TP_PH = np.array([0.2, 1.1, 0.5])
_TR_AMP = np.array([0.2, 0.15, 0.12])
_TR_F = np.array([2.3, 3.1, 2.7])
_TR_PH = np.array([0.3, 0.9, 0.4])


def trajectory(t):
    """Smooth analytic trajectory: (p, R, v, omega, a, alpha) at time t, all exact."""
    s = np.sin(_TP_F * t + _TP_PH)
    c = np.cos(_TP_F * t + _TP_PH)
    p = HOME_POSITION + _TP_AMP * s
    v = _TP_AMP * _TP_F * c
    a = -_TP_AMP * _TP_F**2 * s
    s = np.sin(_TR_F * t + _TR_PH)
    c = np.cos(_TR_F * t + _TR_PH)
    ang = _TR_AMP * s
    d1 = _TR_AMP * _TR_F * c
    d2 = -_TR_AMP * _TR_F**2 * s
    az, by, cx = ang
    azd, byd, cxd = d1
    azdd, bydd, cxdd = d2
    ez = np.array([0.0, 0.0, 1.0])
    ex = np.array([1.0, 0.0, 0.0])
    Q1 = Rz(az)
    Q2 = Q1 @ Ry(by)
    R = Q2 @ Rx(cx)
    u2 = Q1 @ EY  # second rotation axis in R_b
    u3 = Q2 @ ex  # third rotation axis in R_b
    w12 = azd * ez + byd * u2  # angular velocity of Q2
    w = w12 + cxd * u3
    al = azdd * ez + bydd * u2 + byd * np.cross(azd * ez, u2) + cxdd * u3 + cxd * np.cross(w12, u3)
    return p, R, v, w, a, al


def trajectory_samples(ts):
    rows = [trajectory(t) for t in ts]
    pos = np.array([r[0] for r in rows])
    quat = np.array([matrix_to_quat(r[1]) for r in rows])
    vel, omg, acc, alp = (np.array([r[k] for r in rows]) for k in (2, 3, 4, 5))
    return pos, quat, vel, omg, acc, alp


# ----------------------------------------------------------------------------- finite differences
FD1 = np.array([1 / 280, -4 / 105, 1 / 5, -4 / 5, 0.0, 4 / 5, -1 / 5, 4 / 105, -1 / 280])
FD2 = np.array([-1 / 560, 8 / 315, -1 / 5, 8 / 5, -205 / 72, 8 / 5, -1 / 5, 8 / 315, -1 / 560])
FD_OFFSETS = np.arange(-4, 5)


def fd1(f, x, h):
    """8th-order central first derivative of f (array-valued) at x."""
    return sum(c * np.asarray(f(x + k * h)) for c, k in zip(FD1, FD_OFFSETS) if c != 0.0) / h


def fd2(f, x, h):
    """8th-order central second derivative."""
    return sum(c * np.asarray(f(x + k * h)) for c, k in zip(FD2, FD_OFFSETS)) / h**2

# ----------------------------------------------------------------------------- test helpers


def add_paths():
    """Make ``reference_model`` and the repository root importable from a test file."""
    import pathlib
    import sys

    here = pathlib.Path(__file__).resolve().parent
    for pth in (str(here), str(here.parents[1])):
        if pth not in sys.path:
            sys.path.insert(0, pth)


def assert_params_match(core_params, ref: RefParams, rtol=1e-15):
    """
    Check that the core's public parameter fields equal the reference's.

    The core's public parameter fields equal the reference's (contract values + overrides).
    """
    got = params_from_core(core_params)
    for f in PARAM_FIELDS:
        np.testing.assert_allclose(
            np.asarray(getattr(got, f), float),
            np.asarray(getattr(ref, f), float),
            rtol=rtol,
            atol=1e-15,
            err_msg=f'parameter field {f}',
        )


def make_models(PlatformModel, PlatformParameters, **overrides):
    """
    Return (core model, core params, reference params) with the same overrides.

    (core model, core params, reference params) with identical overrides applied to the
    contract defaults; checks that both parameter sets agree.
    """
    cp = PlatformParameters.default()
    if overrides:
        cp = cp.replace(**overrides)
    rp = RefParams().replace(**overrides)
    assert_params_match(cp, rp)
    return PlatformModel(cp), cp, rp


def run_core(model, states):
    pos, quat, vel, omg, acc, alp = (np.ascontiguousarray(np.asarray(x, float)) for x in states)
    return model.inverse_dynamics(pos, quat, vel, omg, acc, alp)

"""
Internal consistency of the independent reference model (test/support/reference_model.py).

These tests do not touch the core: they make sure the reference is right before the core is
judged against it.  Every golden value below is derived from the physics contract.
"""

import numpy as np
import pytest

import reference_model as rm

rm.add_paths()

P = rm.RefParams()
Z = np.zeros(3)


def _cols(S, key):
    return np.array([L[key] for L in S['legs']])


def test_home_lengths_contract():
    """
    Check the reference's home-pose leg lengths (law of cosines).

    Contract: at p_C=[0,0,0.78], no rotation, all six legs are ~0.83 m.  Exact value by the law
    of cosines (anchor pairs 30 deg apart): l^2 = 0.5^2 + 0.3^2 - 2*0.5*0.3*cos(30deg) + 0.78^2.
    """
    exact = np.sqrt(0.25 + 0.09 - 0.3 * np.cos(np.deg2rad(30)) + 0.78**2)
    lengths = rm.lengths(P, rm.HOME_POSITION, np.eye(3))
    np.testing.assert_allclose(lengths, exact, rtol=0, atol=1e-15)
    assert abs(exact - 0.83) < 5e-4


def test_quaternion_conventions():
    """
    Check the (x, y, z, w) quaternion order of the reference.

    (x,y,z,w) order: a rotation of +90 deg about z is q=[0,0,sin45,cos45] and maps e_x to e_y.
    A wrong order or sign would map e_x elsewhere.
    """
    q = np.array([0, 0, np.sin(np.pi / 4), np.cos(np.pi / 4)])
    np.testing.assert_allclose(rm.quat_to_matrix(q) @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    rng = np.random.default_rng(3)
    for _ in range(20):
        R = rm.random_rotation(rng, 170)
        np.testing.assert_allclose(rm.quat_to_matrix(rm.matrix_to_quat(R)), R, atol=1e-14)


def test_trajectory_twist_is_consistent():
    """
    Check the test trajectory's twist against finite differences.

    The test trajectory's analytic omega/alpha/v/a equal finite differences of R(t), p(t):
    dR/dt R^T = [omega]x (R_b), d omega/dt = alpha.  A sign error in omega would flip the skew.
    """
    for t0 in (0.0, 0.41, 1.7):
        p, R, v, w, a, al = rm.trajectory(t0)
        h = 1e-3
        dR = rm.fd1(lambda t: rm.trajectory(t)[1], t0, h)
        np.testing.assert_allclose(dR @ R.T, rm.skew(w), atol=1e-11)
        np.testing.assert_allclose(rm.fd1(lambda t: rm.trajectory(t)[3], t0, h), al, atol=1e-10)
        np.testing.assert_allclose(rm.fd1(lambda t: rm.trajectory(t)[0], t0, h), v, atol=1e-11)
        np.testing.assert_allclose(rm.fd1(lambda t: rm.trajectory(t)[2], t0, h), a, atol=1e-10)


@pytest.mark.parametrize('t0', [0.2, 1.1])
def test_leg_kinematics_analytic_vs_fd(t0):
    """
    Check the reference's analytic leg kinematics by finite differences.

    Analytic leg kinematics (l', l'', beta', beta'', gamma', gamma'', n', n'', leg omega/alpha, CoM
    velocities/accelerations, leg frame x = n, omega_leg x n = n', omega_leg . n = beta' sin gamma)
    against 8th-order central differences in time (h=1e-3, truncation ~1e-20, round-off ~1e-13).
    """
    P2 = P.replace(platform_com=[0.01, -0.02, 0.03])
    S = rm.leg_state(P2, *rm.trajectory(t0))
    for L in S['legs']:
        np.testing.assert_allclose(L['RL'][:, 0], L['n'], atol=1e-15)
        np.testing.assert_allclose(np.cross(L['omega'], L['n']), L['nd'], atol=1e-14)
        assert abs(L['omega'] @ L['n'] - L['bd'] * np.sin(L['gamma'])) < 1e-14
        np.testing.assert_allclose(L['RL'].T @ L['RL'], np.eye(3), atol=1e-15)
    h = 1e-3
    pairs = [
        ('l', 'ld'),
        ('ld', 'ldd'),
        ('beta', 'bd'),
        ('bd', 'bdd'),
        ('gamma', 'gd'),
        ('gd', 'gdd'),
        ('n', 'nd'),
        ('nd', 'ndd'),
        ('omega', 'alpha'),
        ('C1', 'vC1'),
        ('vC1', 'aC1'),
        ('C2', 'vC2'),
        ('vC2', 'aC2'),
    ]
    for q, dq in pairs:
        fd = rm.fd1(lambda t: _cols(rm.leg_state(P2, *rm.trajectory(t)), q), t0, h)
        np.testing.assert_allclose(fd, _cols(S, dq), atol=1e-11, err_msg=f'd{q}/dt')
    dR = rm.fd1(lambda t: _cols(rm.leg_state(P2, *rm.trajectory(t)), 'RL'), t0, h)
    for i, L in enumerate(S['legs']):
        np.testing.assert_allclose(dR[i] @ L['RL'].T, rm.skew(L['omega']), atol=1e-11)
    fdG = rm.fd1(lambda t: rm.leg_state(P2, *rm.trajectory(t))['platform']['vG'], t0, h)
    np.testing.assert_allclose(fdG, S['platform']['aG'], atol=1e-11)


@pytest.mark.parametrize(
    'over',
    [
        {},
        {'piston_inertia_length_coeff': 0.0},
        {'platform_com': [0.01, -0.02, 0.03], 'gravity': [1.2, -0.8, -9.7]},
    ],
)
def test_newton_euler_equals_kane(over):
    """
    Check that Newton-Euler and Kane assemblies of the reference agree.

    Two independent assemblies agree: 78x78 Newton-Euler with explicit joint reactions vs. the
    6x6 virtual-power (Kane) projection that never sees a joint reaction.  A sign error in any
    joint reaction or the U-joint moment direction breaks the agreement.
    """
    Pk = P.replace(**over)
    rng = np.random.default_rng(11)
    st = rm.random_states(rng, 6)
    for s in range(6):
        args = [x[s] for x in st]
        g_ne, x, M, rhs, _ = rm.ne_inverse_dynamics(Pk, *args, return_all=True)
        g_k = rm.kane_inverse_dynamics(Pk, *args)
        np.testing.assert_allclose(g_ne, g_k, rtol=0, atol=1e-12 * np.abs(g_k).max())
        np.testing.assert_allclose(M @ x, rhs, rtol=0, atol=1e-12 * np.abs(rhs).max())


@pytest.mark.parametrize('t0', [0.1, 0.77, 1.9])
def test_reference_power_balance(t0):
    """
    Check the reference's power balance with k = 0.

    k=0: sum Gamma_i l_i' = d(T+V)/dt for the reference NE forces (energy by the reference's own
    energy function, derivative by 8th-order FD, h=1e-3).  Tolerance 1e-9 of sum|Gamma_i l_i'|.
    """
    P0 = P.replace(piston_inertia_length_coeff=0.0, platform_com=[0.01, -0.02, 0.03])
    p, R, v, w, a, al = rm.trajectory(t0)
    G = rm.ne_inverse_dynamics(P0, p, R, v, w, a, al)
    ld = _cols(rm.leg_state(P0, p, R, v, w), 'ld')
    dE = rm.fd1(
        lambda t: sum(rm.energy(P0, *rm.trajectory(t)[:2], *rm.trajectory(t)[2:4])), t0, 1e-3
    )
    assert abs(G @ ld - dE) < 1e-9 * np.abs(G * ld).sum()


def test_k_term_is_detectable():
    """
    Check that Table 1's k changes the forces far beyond the tolerance.

    k = Table 1 changes the forces by far more than the 1e-9 comparison tolerance, so the
    reference comparison really tests the length-dependent piston inertia.
    """
    rng = np.random.default_rng(5)
    args = [x[0] for x in rm.random_states(rng, 1)]
    g1 = rm.ne_inverse_dynamics(P, *args)
    g0 = rm.ne_inverse_dynamics(P.replace(piston_inertia_length_coeff=0.0), *args)
    assert np.abs(g1 - g0).max() > 1e-6 * np.abs(g1).max()


def test_reference_virtual_work_statics():
    """
    Check the reference's static forces by virtual work.

    Static poses: sum Gamma_i dl_i = dV for random virtual platform displacements
    (dp, dtheta), directional 8th-order FD of the reference's V and lengths.
    """
    rng = np.random.default_rng(7)
    st = rm.random_states(rng, 3)
    for s in range(3):
        p, R = st[0][s], rm.quat_to_matrix(st[1][s])
        G = rm.ne_inverse_dynamics(P, p, R, Z, Z, Z, Z)
        for _ in range(3):
            dp, dth = rng.normal(size=3) * 0.01, rng.normal(size=3) * 0.01

            def f(e):
                Re = rm.rot_axis_angle(e * dth) @ R
                return np.append(rm.lengths(P, p + e * dp, Re), rm.potential(P, p + e * dp, Re))

            d = rm.fd1(f, 0.0, 1e-2)
            assert abs(G @ d[:6] - d[6]) < 1e-9 * np.abs(G * d[:6]).sum()


def test_massless_linearity_equals_rigid_platform():
    """
    Check the reference's massless-leg limit against a rigid platform.

    Forces are affine-linear in the leg inertial parameters: 2*Gamma(x1) - Gamma(x2) equals the
    massless-leg rigid-platform solution J^-T * wrench; at the level home pose the vertical
    components add up to the platform weight mp*|g| = 3*9.81 N (contract).
    """
    rng = np.random.default_rng(9)
    st = rm.random_states(rng, 4)
    Pc = P.replace(platform_com=[0.01, -0.02, 0.03])
    for s in range(4):
        args = [x[s] for x in st]
        g0 = 2 * rm.ne_inverse_dynamics(Pc, *args) - rm.ne_inverse_dynamics(
            Pc.scaled_legs(2.0), *args
        )
        np.testing.assert_allclose(
            g0, rm.rigid_platform_forces(Pc, *args), rtol=0, atol=1e-12 * np.abs(g0).max()
        )
    g0 = rm.rigid_platform_forces(P, rm.HOME_POSITION, np.eye(3), Z, Z, Z, Z)
    nz = _cols(rm.leg_state(P, rm.HOME_POSITION, np.eye(3), Z, Z), 'n')[:, 2]
    assert abs(g0 @ nz - 3 * 9.81) < 1e-12

"""
Statics of the core (zero twist and acceleration).

Principle of virtual work: at equilibrium, for any virtual platform displacement (dp, dtheta),
sum_i Gamma_i dl_i = dV, V = potential of platform, 6 cylinders and 6 pistons (independent
reference_model.potential).  Both sides by directional 8th-order central differences (step 1e-2 on
a ~1 cm / ~0.6 deg direction; error ~1e-13).  Gamma > 0 extends the legs; a flipped sign or a wrong
leg gravity load violates the identity by O(1).
"""

import numpy as np
import pytest

import reference_model as rm

rm.add_paths()
from stewart_dynamics import PlatformModel, PlatformParameters  # noqa: E402

Z3 = np.zeros(3)
CASES = {
    'table1': {},
    'com_offset_tilted_gravity': {
        'platform_com': [0.01, -0.02, 0.03],
        'gravity': [1.2, -0.8, -9.7],
    },
}


def _static(pos, quat):
    N = len(pos)
    z = np.zeros((N, 3))
    return pos, quat, z, z, z, z


@pytest.mark.parametrize('case', list(CASES))
def test_virtual_work(case):
    """
    Check static forces by virtual work: sum Gamma_i dl_i = dV.

    sum Gamma_i dl_i = dV for 5 random directions at each of 5 random static poses; tolerance
    1e-9 * sum|Gamma_i dl_i|.
    """
    model, _, rp = rm.make_models(PlatformModel, PlatformParameters, **CASES[case])
    rng = np.random.default_rng(202)
    pos, quat = rm.random_states(rng, 5)[:2]
    G = np.asarray(rm.run_core(model, _static(pos, quat)).forces)
    for s in range(5):
        R = rm.quat_to_matrix(quat[s])
        for _ in range(5):
            dp, dth = rng.normal(size=3) * 0.01, rng.normal(size=3) * 0.01

            def f(e):
                Re = rm.rot_axis_angle(e * dth) @ R
                return np.append(
                    rm.lengths(rp, pos[s] + e * dp, Re), rm.potential(rp, pos[s] + e * dp, Re)
                )

            d = rm.fd1(f, 0.0, 1e-2)
            lhs = G[s] @ d[:6]
            assert abs(lhs - d[6]) < 1e-9 * np.abs(G[s] * d[:6]).sum(), (s, lhs, d[6])


def test_home_symmetry():
    """
    Check that the six static forces at the home pose are equal (15.4717 N).

    Home pose, g_p = 0: the geometry is 3-fold symmetric with mirror pairs, so all six static
    forces are equal and positive (legs push up); value = reference NE (15.4717 N for Table 1).
    """
    model, _, rp = rm.make_models(PlatformModel, PlatformParameters)
    G = np.asarray(
        rm.run_core(model, _static(rm.HOME_POSITION[None], np.array([[0.0, 0, 0, 1]]))).forces
    )[0]
    np.testing.assert_allclose(G, G.mean(), rtol=1e-12)
    assert G.mean() > 0
    np.testing.assert_allclose(
        G, rm.ne_inverse_dynamics(rp, rm.HOME_POSITION, np.eye(3), Z3, Z3, Z3, Z3), rtol=1e-10
    )


@pytest.mark.parametrize('pos', [[0.0, 0.0, 0.78], [0.03, -0.02, 0.75], [-0.04, 0.04, 0.82]])
def test_massless_legs_carry_platform_weight(pos):
    """
    Check that massless legs carry the platform weight.

    Level pose, massless legs via linearity (Gamma0 = 2 Gamma(legs x1) - Gamma(legs x2)):
    the leg forces on the platform, sum Gamma0_i n_i, equal -mp g: vertical sum = mp*9.81 = 29.43 N
    (contract Table 1), horizontal sums zero.  A sign error gives -29.43.
    """
    _, cp, rp = rm.make_models(PlatformModel, PlatformParameters)
    m1 = PlatformModel(cp)
    m2 = PlatformModel(rm.core_scaled_legs(cp, 2.0))
    st = _static(np.array([pos], float), np.array([[0.0, 0, 0, 1]]))
    G0 = 2 * np.asarray(rm.run_core(m1, st).forces)[0] - np.asarray(rm.run_core(m2, st).forces)[0]
    S = rm.leg_state(rp, pos, np.eye(3), Z3, Z3)
    n = np.array([L['n'] for L in S['legs']])
    np.testing.assert_allclose(G0 @ n, [0.0, 0.0, 3.0 * 9.81], rtol=0, atol=1e-9)

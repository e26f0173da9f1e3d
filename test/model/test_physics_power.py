"""
Check the power balance of the core's inverse dynamics (k = 0, the only energy-conserving case).

Ideal joints do no work, so the actuators' power equals the rate of the total mechanical energy of
the 13 bodies:  sum_i Gamma_i dl_i/dt = d/dt (T + V).  T and V come from the independent
reference_model.energy; d/dt by an 8th-order central difference (h=1e-3 s, error ~1e-12 W on
E ~ 25 J).  Tolerance: 1e-8 * sum_i |Gamma_i dl_i/dt| (~1 W here).

What the balance sees and what it cannot (each checked by a mutation of the numba kernel, not
committed):

* it catches a flipped Gamma, the leg Coriolis term 2 l' omega x n and the velocity-product terms
  of the leg acceleration, the piston's centripetal force (its CoM also slides along n), and, with
  a platform CoM offset, the platform's omega x (omega x r) (com_offset case only);
* it cannot see the gyroscopic moments omega x (I omega) of the platform, cylinders and pistons,
  nor the cylinder's centripetal force m1 c1 omega x (omega x n) (its CoM moves on a sphere about
  A_i): they do no power, so dropping them or flipping their sign passes every case here.
  test_physics_reference.py::test_core_matches_reference catches each of them (all six parameter
  cases fail), test_gyroscopic_and_cylinder_centripetal_terms_do_no_power shows why this file
  cannot.
"""

import numpy as np
import pytest

import reference_model as rm

rm.add_paths()
from stewart_dynamics import PlatformModel, PlatformParameters  # noqa: E402

T0S = [0.05, 0.6, 1.25, 1.9, 2.6]
CASES = {
    'default_k0': {'piston_inertia_length_coeff': 0.0},
    'com_offset_tilted_gravity_k0': {
        'piston_inertia_length_coeff': 0.0,
        'platform_com': [0.01, -0.02, 0.03],
        'gravity': [1.2, -0.8, -9.7],
    },
    'zero_gravity_k0': {'piston_inertia_length_coeff': 0.0, 'gravity': [0.0, 0.0, 0.0]},
}


@pytest.mark.parametrize('case', list(CASES))
def test_power_equals_energy_rate(case):
    """
    Check sum Gamma_i l_i' (core forces and rates) = d(T+V)/dt (reference energy, FD in time).

    The zero-gravity case isolates the pure inertial (T) part of the balance.
    """
    model, _, rp = rm.make_models(PlatformModel, PlatformParameters, **CASES[case])
    r = rm.run_core(model, rm.trajectory_samples(T0S))
    power = (np.asarray(r.forces) * np.asarray(r.rates)).sum(axis=1)
    scale = np.abs(np.asarray(r.forces) * np.asarray(r.rates)).sum(axis=1)

    def E(t):
        p, R, v, w, _, _ = rm.trajectory(t)
        T, V = rm.energy(rp, p, R, v, w)
        return T + V

    dE = np.array([rm.fd1(E, t, 1e-3) for t in T0S])
    assert np.all(scale > 1e-2)
    np.testing.assert_allclose(power, dE, rtol=0, atol=1e-8 * scale.min())


def test_gyroscopic_and_cylinder_centripetal_terms_do_no_power():
    """
    Show that the power balance is blind to two kinds of terms, which the reference test is not.

    Gamma is linear in the right-hand side of the 78-equation Newton-Euler system, so the part of
    Gamma due to one term is the system solved with that term alone. For the gyroscopic moments
    omega x (I omega) of the 13 bodies, and for the cylinders' centripetal forces
    m1 c1 omega x (omega x n), that part does no power: sum_i Gamma_i l_i' = 0 to round-off,
    whatever its size. At the states of test_core_matches_reference[table1] it is still more than
    1e3 times that test's force tolerance, so dropping or flipping either term fails there.
    """
    rp = rm.RefParams()
    # the states of test_core_matches_reference[table1]
    states = rm.random_states(np.random.default_rng(300), 12)
    for s in range(12):
        state = [x[s] for x in states]
        forces, _, M, _, S = rm.ne_inverse_dynamics(rp, *state, return_all=True)
        gyroscopic, centripetal = np.zeros(78), np.zeros(78)
        pl = S['platform']
        gyroscopic[75:78] = np.cross(pl['omega'], pl['Iw'] @ pl['omega'])
        for i, leg in enumerate(S['legs']):
            e, w = 12 * i, leg['omega']
            gyroscopic[e + 3:e + 6] = np.cross(w, leg['I1w'] @ w)  # cylinder moment rows
            gyroscopic[e + 9:e + 12] = np.cross(w, leg['I2w'] @ w)  # piston moment rows
            centripetal[e:e + 3] = (  # cylinder force rows
                rp.cylinder_mass * rp.cylinder_com * np.cross(w, np.cross(w, leg['n']))
            )
        rates = np.array([leg['ld'] for leg in S['legs']])
        tolerance = 1e-9 * np.abs(forces).max()  # test_core_matches_reference's atol
        for rhs in (gyroscopic, centripetal):
            part = np.linalg.solve(M, rhs)[9::13]
            assert abs(part @ rates) <= 1e-12 * np.abs(part * rates).sum()
            assert np.abs(part).max() > 1e3 * tolerance

"""Power balance of the core's inverse dynamics (k = 0, the only energy-conserving case).

Ideal joints do no work, so the actuators' power equals the rate of the total mechanical energy of
the 13 bodies:  sum_i Gamma_i dl_i/dt = d/dt (T + V).  T and V come from the independent
reference_model.energy; d/dt by an 8th-order central difference (h=1e-3 s, error ~1e-12 W on
E ~ 25 J).  Tolerance: 1e-8 * sum_i |Gamma_i dl_i/dt| (~1 W here).  A flipped Gamma sign flips the
left side; a wrong sign of a Coriolis/centripetal or gyroscopic term changes the balance by ~1e-2.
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
    """sum Gamma_i l_i' (core forces and rates) = d(T+V)/dt (reference energy, FD in time).
    The zero-gravity case isolates the pure inertial (T) part of the balance."""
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

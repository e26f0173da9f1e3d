"""
The regressor (issue 12): ``Y(state) phi = the model's forces and motor torques``, to 1e-9.

This is the independent check of the regressor: the model (``PlatformModel.inverse_dynamics``,
NumPy reference, itself checked by the physics suite) with non-default parameters (CoM offset,
tilted gravity, unequal inertias, Table 1's k, friction, a geared drive with efficiency) against
the regressor built from the known constants alone, times the parameter vector of those
parameters.
"""

import numpy as np
import pytest

from stewart_dynamics import PlatformModel, PlatformParameters
from stewart_dynamics.model import regressor as rg
from stewart_dynamics.model.forward_kinematics import rotation_vector_to_quaternion

RTOL = 1e-9

#: Non-default parameters: every term of the model is non-zero and no two are equal.
PARAMS = {
    'gravity': [0.8, -0.5, -9.7],
    'platform_mass': 4.2,
    'platform_com': [0.02, -0.03, 0.05],
    'platform_inertia': [0.21, 0.25, 0.4],
    'cylinder_mass': 0.7,
    'cylinder_com': 0.2,
    'cylinder_inertia': [0.0003, 0.004, 0.0042],
    'piston_mass': 1.3,
    'piston_com': 0.3,
    'piston_inertia': [0.0009, 0.0007, 0.0008],
    'piston_inertia_length_coeff': 0.05,
    'actuator_gear_ratio': 3.0,
    'actuator_screw_lead': 0.01,
    'actuator_efficiency': 0.8,
    'actuator_viscous_friction': 30.0,
    'actuator_coulomb_friction': 7.0,
    'actuator_coulomb_velocity': 0.01,
    'actuator_rotor_inertia': 2e-4,
    'actuator_screw_inertia': 3e-5,
}


@pytest.fixture(scope='module')
def params():
    return PlatformParameters.default().replace(**PARAMS)


def random_states(n, seed=1):
    rng = np.random.default_rng(seed)
    p = np.array([0.0, 0.0, 0.78]) + rng.uniform(-0.1, 0.1, (n, 3))
    q = rotation_vector_to_quaternion(rng.uniform(-0.3, 0.3, (n, 3)))
    v, w, a, al = (rng.normal(0.0, s, (n, 3)) for s in (0.2, 0.5, 2.0, 5.0))
    v[: n // 10] *= 1e-3  # slow samples: the Coulomb tanh in its linear part
    return p, q, v, w, a, al


@pytest.fixture(scope='module')
def case(params):
    state = random_states(1000)
    result = PlatformModel(params, backend='numpy').inverse_dynamics(*state)
    return state, result


def test_regressor_times_phi_is_the_models_forces(params, case):
    state, result = case
    Y = rg.leg_force_regressor(params, *state)
    assert Y.shape == (1000, 6, 20)
    np.testing.assert_allclose(Y @ rg.parameter_vector(params, with_drive=False), result.forces,
                               rtol=RTOL, atol=RTOL * np.abs(result.forces).max())


def test_regressor_times_phi_is_the_models_motor_torques(params, case):
    state, result = case
    Y = rg.motor_torque_regressor(params, *state)
    assert Y.shape == (1000, 6, 23)
    np.testing.assert_allclose(Y @ rg.parameter_vector(params), result.motor_torques,
                               rtol=RTOL, atol=RTOL * np.abs(result.motor_torques).max())
    # Both efficiency branches occur, so both are checked.
    drives = rg.drive_branch(params, result.forces, result.rates)
    assert 0.2 < drives.mean() < 0.8


@pytest.mark.parametrize('backend', ['numpy', 'numba'])
def test_the_stribeck_column_times_its_excess_is_the_models_torque(params, backend):
    """Y (N, 6, 24) phi = tau_m to 1e-12 with the Stribeck term on; leg rates span v_s."""
    on = params.replace(actuator_static_friction=19.0, actuator_stribeck_velocity=0.05)
    state = random_states(1000, seed=4)
    result = PlatformModel(on, backend=backend).inverse_dynamics(*state)
    Y = rg.motor_torque_regressor(on, *state, stribeck=True)
    assert Y.shape == (1000, 6, 24) and rg.parameter_names(stribeck=True)[-1] == 'drive.Fs-Fc'
    phi = rg.parameter_vector(on, stribeck=True)
    assert phi[23] == 19.0 - 7.0
    tol = 1e-12 * np.abs(result.motor_torques).max()
    np.testing.assert_allclose(Y @ phi, result.motor_torques, rtol=1e-12, atol=tol)
    # the column matters: without it the torques miss r e (F_s - F_c) exp(-(v/v_s)^2) tanh(v/v_c)
    miss = np.abs(Y[..., :23] @ phi[:23] - result.motor_torques).max()
    assert miss > 0.5 * rg.drive.transmission_ratio(0.01, 3.0) * 12.0 * 0.8
    # the first 23 columns are the regressor without the term, and off means a zero excess
    np.testing.assert_array_equal(Y[..., :23], rg.motor_torque_regressor(
        on, *state, drives=rg.drive_branch(on, result.forces, result.rates)))
    assert rg.parameter_vector(params, stribeck=True)[23] == 0.0


def test_the_numba_model_agrees_too(params, case):
    state, _ = case
    result = PlatformModel(params, backend='numba').inverse_dynamics(*state)
    Y = rg.motor_torque_regressor(params, *state)
    np.testing.assert_allclose(Y @ rg.parameter_vector(params), result.motor_torques,
                               rtol=RTOL, atol=RTOL * np.abs(result.motor_torques).max())


def test_the_regressor_depends_on_the_known_constants_only(params, case):
    """Another set of inertial and friction values gives the same regressor (branch fixed)."""
    state, result = case
    other = params.replace(platform_mass=9.0, platform_com=[0.1, 0.0, 0.0], piston_mass=0.2,
                           cylinder_inertia=[0.01, 0.02, 0.02], actuator_viscous_friction=0.0,
                           piston_inertia_length_coeff=0.0, actuator_rotor_inertia=0.0)
    drives = rg.drive_branch(params, result.forces, result.rates)
    np.testing.assert_array_equal(rg.leg_force_regressor(other, *state),
                                  rg.leg_force_regressor(params, *state))
    np.testing.assert_array_equal(rg.motor_torque_regressor(other, *state, drives=drives),
                                  rg.motor_torque_regressor(params, *state, drives=drives))


def test_measured_rates_replace_the_kinematic_ones_in_the_friction_terms(params, case):
    state, result = case
    Y = rg.motor_torque_regressor(params, *state)
    Y2 = rg.motor_torque_regressor(params, *state, rates=result.rates.copy())
    np.testing.assert_allclose(Y2, Y, rtol=1e-15, atol=0)
    Y3 = rg.motor_torque_regressor(params, *state, rates=2 * result.rates,
                                   drives=np.ones((1000, 6), bool))
    np.testing.assert_array_equal(Y3[..., 20], Y[..., 20])  # J_m: the leg acceleration only
    assert not np.allclose(Y3[..., 21], Y[..., 21])


def test_parameter_vector_and_physical_values_are_inverse(params):
    phi = rg.parameter_vector(params)
    names = rg.parameter_names()
    assert phi.shape == (23,) and len(names) == 23 and len(set(names)) == 23
    assert rg.parameter_names(with_drive=False) == names[:20]
    back = rg.physical_values(phi, params)
    for field, value in back.values.items():
        np.testing.assert_allclose(value, getattr(params, field), rtol=1e-12, atol=1e-15)
    assert back.pinned == ('cylinder_mass', 'actuator_screw_inertia')
    np.testing.assert_allclose(back.platform_products, 0.0, atol=1e-15)
    assert all(m > 0 for m in back.margins.values())
    rebuilt = params.replace(**back.values)
    np.testing.assert_allclose(rg.parameter_vector(rebuilt), phi, rtol=1e-12)
    # By hand: the platform inertia about C and the first moments.
    m, g = 4.2, np.array([0.02, -0.03, 0.05])
    I_C = np.diag([0.21, 0.25, 0.4]) + m * (g @ g * np.eye(3) - np.outer(g, g))
    np.testing.assert_allclose(phi[:10], [m, *(m * g), *I_C[np.triu_indices(3)]], rtol=1e-15)
    assert phi[10] == pytest.approx(0.7 * 0.2) and phi[12] == pytest.approx(0.004 + 0.7 * 0.04)
    assert phi[15] == pytest.approx(-1.3 * 0.3) and phi[17] == pytest.approx(0.0007 + 1.3 * 0.09)
    assert phi[20] == pytest.approx(2e-4 + 3e-5 / 9.0)


def test_rigid_body_conditions():
    """Pseudo-inertia: positive for a rigid body, not for Table 1's piston (13 > 6.25 + 6.25)."""
    rod = np.diag([0.0002, 0.0038, 0.0038])
    assert rg.rigid_body_margin(0.5, np.zeros(3), rod) > 0
    assert rg.rigid_body_margin(1.0, np.zeros(3), 1e-4 * np.diag([13.0, 6.25, 6.25])) < 0
    assert rg.rigid_body_margin(-1.0, np.zeros(3), rod) < 0
    # A CoM far from O needs the parallel-axis inertia: without it the body is not rigid.
    s = 0.5 * np.array([0.3, 0.0, 0.0])
    assert rg.rigid_body_margin(0.5, s, rod) < 0
    assert rg.rigid_body_margin(0.5, s, rod + 0.5 * 0.09 * np.diag([0.0, 1.0, 1.0])) > 0


def test_parameter_scales(params):
    s = rg.parameter_scales(params)
    assert s.shape == (23,) and (s > 0).all()
    assert (s >= np.abs(rg.parameter_vector(params))).all()
    # A zero CoM offset still gets the size of a first moment: m L.
    L = np.sqrt(np.mean(np.sum(params.platform_anchors**2, axis=1)))
    assert s[1] == pytest.approx(max(4.2 * L, abs(rg.parameter_vector(params)[1])))


def test_bad_states_are_refused(params):
    p, q, v, w, a, al = random_states(3)
    with pytest.raises(ValueError, match='orientation must have shape'):
        rg.leg_force_regressor(params, p, q[:2], v, w, a, al)
    v[1, 0] = np.nan
    with pytest.raises(ValueError, match='non-finite'):
        rg.leg_force_regressor(params, p, q, v, w, a, al)
    with pytest.raises(ValueError, match='drives must have shape'):
        rg.torque_regressor_from_forces(params, np.zeros((3, 6, 20)), np.zeros((3, 6)),
                                        np.zeros((3, 6)), np.zeros((2, 6), bool))

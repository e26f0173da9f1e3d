"""
Drive model and passive joint angles (issue 10): analytic cases, both backends.

Every expected number is derived here from the issue's formulas and the default geometry, not read
from the code: the home pose ``p_C = [0, 0, 0.78] m`` with no rotation puts every leg at the same
tilt, ``n_i = (d_i, 0.78) / l`` with the horizontal offset
``d = |A_i - b_i| = sqrt(0.5^2 + 0.3^2 - 2 0.5 0.3 cos(30 deg))`` (the anchors of leg i are 30 deg
apart on the 0.5 m and 0.3 m circles, docs/paper-errata.md), and ``l = sqrt(d^2 + 0.78^2)``.
"""

import math

import numpy as np
import pytest

from stewart_dynamics import PlatformModel, PlatformParameters
from stewart_dynamics.model import drive
from stewart_dynamics.model.kinematics import (
    base_joint_angles,
    inverse_kinematics,
    joint_angle,
    platform_joint_angles,
    quaternion_to_rotation,
)

HOME = np.array([[0.0, 0.0, 0.78]])
IDENTITY = np.array([[0.0, 0.0, 0.0, 1.0]])
Z = np.zeros((1, 3))
BACKENDS = ('numba', 'numpy')
# Exact formulations evaluated in double precision: round-off only.
RTOL, ATOL = 1e-12, 1e-9

# The default geometry at the home pose, from the anchor circles (see the module docstring).
D_HOME = math.sqrt(0.5**2 + 0.3**2 - 2 * 0.5 * 0.3 * math.cos(math.radians(30.0)))
L_HOME = math.hypot(D_HOME, 0.78)  # 0.82981466537093 m (docs/paper-errata.md: 0.829815)
TILT_HOME = math.atan2(D_HOME, 0.78)  # angle between every leg and the base z axis


def model(backend, **changes):
    return PlatformModel(PlatformParameters.default().replace(**changes), backend=backend)


def vertical(v_z=0.0, a_z=0.0):
    """Return the home pose moving straight up at v_z [m/s] with acceleration a_z [m/s^2]."""
    return HOME, IDENTITY, np.array([[0.0, 0.0, v_z]]), Z, np.array([[0.0, 0.0, a_z]]), Z


# --- drive model -----------------------------------------------------------------------------


def test_transmission_ratio_and_reflected_inertia_by_hand():
    """Transmission ratio r = lead / (2 pi G), J_m = J_rotor + J_screw / G^2 (issue 10)."""
    assert drive.transmission_ratio(0.005, 1.0) == pytest.approx(7.957747154594767e-4, rel=1e-15)
    assert drive.transmission_ratio(0.01, 4.0) == pytest.approx(3.978873577297384e-4, rel=1e-15)
    assert drive.reflected_inertia(1e-4, 8e-4, 4.0) == pytest.approx(1.5e-4, rel=1e-15)
    # The defaults: the rotor alone is a mass J / r^2 = 157.9 kg at the leg.
    r = drive.transmission_ratio(0.005, 1.0)
    assert 1e-4 / r**2 == pytest.approx(157.91367, rel=1e-7)


@pytest.mark.parametrize('backend', BACKENDS)
def test_motor_angle_is_zero_at_zero_length_and_linear_in_the_leg_length(backend):
    m = model(backend, actuator_zero_length=L_HOME, actuator_gear_ratio=2.0)
    r = 0.005 / (2 * math.pi * 2.0)
    res = m.inverse_dynamics(*vertical())
    np.testing.assert_allclose(res.lengths, L_HOME, rtol=RTOL, atol=0)
    np.testing.assert_allclose(res.motor_positions, 0.0, rtol=0, atol=1e-12)  # |dl| ~ 1e-16 m
    # 2 cm higher: every leg is sqrt(d^2 + 0.8^2) long.
    res = m.inverse_dynamics(HOME + [0.0, 0.0, 0.02], IDENTITY, Z, Z, Z, Z)
    expected = (math.hypot(D_HOME, 0.8) - L_HOME) / r
    np.testing.assert_allclose(res.motor_positions, expected, rtol=RTOL, atol=ATOL)


@pytest.mark.parametrize('backend', BACKENDS)
def test_motor_velocity_of_a_vertical_motion(backend):
    """At home with v = v_z e_z: dl/dt = v_z n_z = v_z 0.78 / l, omega_m = dl/dt / r."""
    m = model(backend)
    r = 0.005 / (2 * math.pi)
    res = m.inverse_dynamics(*vertical(v_z=0.05))
    np.testing.assert_allclose(res.motor_velocities, 0.05 * 0.78 / L_HOME / r, rtol=RTOL, atol=0)


@pytest.mark.parametrize('backend', BACKENDS)
def test_forces_lengths_and_rates_do_not_depend_on_the_drive(backend):
    """Gamma stays the rigid-body force of eq. (97): the drive only adds outputs."""
    rng = np.random.default_rng(21)
    args = (
        HOME + rng.uniform(-0.05, 0.05, (50, 3)),
        np.tile(IDENTITY, (50, 1)),
        *(rng.normal(size=(50, 3)) for _ in range(4)),
    )
    a = model(backend).inverse_dynamics(*args)
    b = model(
        backend,
        actuator_screw_lead=0.02,
        actuator_gear_ratio=7.0,
        actuator_efficiency=0.3,
        actuator_rotor_inertia=1.0,
        actuator_viscous_friction=1e4,
        actuator_coulomb_friction=300.0,
        actuator_torque_constant=3.0,
        actuator_zero_length=0.0,
        base_joint_axes=np.tile([1.0, 0.0, 0.0], (6, 1)),
    ).inverse_dynamics(*args)
    for field in ('lengths', 'rates', 'accelerations', 'forces', 'condition'):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
    assert not np.allclose(a.motor_torques, b.motor_torques)


@pytest.mark.parametrize('backend', BACKENDS)
def test_holding_at_rest_the_motor_drives_and_divides_by_the_efficiency(backend):
    """At rest dl/dt = 0: F_load = Gamma (tanh(0) = 0), the driving form tau = r Gamma / eta."""
    m = model(backend, actuator_efficiency=0.8)
    res = m.inverse_dynamics(*vertical())
    r = 0.005 / (2 * math.pi)
    np.testing.assert_allclose(res.motor_torques, r * res.forces / 0.8, rtol=RTOL, atol=0)
    np.testing.assert_allclose(res.motor_currents, res.motor_torques / 0.1, rtol=RTOL, atol=0)
    assert (res.forces > 0).all()  # the platform weight: README, +15.47 N at home


@pytest.mark.parametrize('backend', BACKENDS)
def test_stribeck_excess_at_the_stribeck_speed_is_one_over_e(backend):
    """At dl/dt = v_s the torque gains r (F_s - F_c) exp(-1) tanh(v_s / v_c) / eta (driving)."""
    v_z = 0.02
    v_s = v_z * math.cos(TILT_HOME)  # every leg's rate of the vertical motion
    change = {'actuator_coulomb_velocity': 0.004, 'actuator_stribeck_velocity': v_s}
    off = model(backend, **change).inverse_dynamics(*vertical(v_z))
    on = model(backend, actuator_static_friction=12.0, **change).inverse_dynamics(*vertical(v_z))
    np.testing.assert_allclose(off.rates, v_s, rtol=RTOL)
    r = 0.005 / (2 * math.pi)
    excess = r * (12.0 - 5.0) * math.exp(-1.0) * math.tanh(v_s / 0.004) / 0.9
    np.testing.assert_allclose(on.motor_torques - off.motor_torques, excess, rtol=1e-9, atol=0)
    np.testing.assert_array_equal(on.forces, off.forces)  # friction is not in Gamma


def test_friction_law_is_zero_at_rest_odd_and_the_static_force_near_standstill():
    v = np.array([[0.0, 1e-7, -1e-7, 0.05, -0.05, 0.3]])
    F_c, v_c, F_s, v_s, b = 5.0, 1e-4, 9.0, 0.01, 20.0
    f = drive.friction_forces(v, b, F_c, v_c, drive.stribeck_amplitude(F_s, F_c), v_s)
    assert f[0, 0] == 0.0
    np.testing.assert_allclose(f[0, 1], -f[0, 2], rtol=1e-15)
    np.testing.assert_allclose(f[0, 3], -f[0, 4], rtol=1e-15)
    # past v_c, well below v_s (5 v_c, v_s / 20): within 0.2 % of the breakaway force F_s
    near = drive.friction_forces(np.array([[5e-4]]), 0.0, F_c, v_c, F_s - F_c, v_s)
    np.testing.assert_allclose(near, F_s, rtol=2e-3)
    # well past v_s (30 v_s): Coulomb + viscous
    np.testing.assert_allclose(f[0, 5], b * 0.3 + F_c, rtol=1e-12)
    # off: static_friction 0 gives amplitude 0 and the old law exactly
    assert drive.stribeck_amplitude(0.0, F_c) == 0.0
    np.testing.assert_array_equal(
        drive.friction_forces(v, b, F_c, v_c), b * v + F_c * np.tanh(v / v_c))


@pytest.mark.parametrize('backend', BACKENDS)
@pytest.mark.parametrize(
    'v_z, b, regime',
    [
        (+0.05, 20.0, 'drive'),  # lifting the weight: F_load > 0, dl > 0
        (-0.05, 20.0, 'back-drive'),  # lowering it: F_load > 0, dl < 0, the weight drives
        (-0.05, 1000.0, 'drive'),  # lowering against large friction: F_load < 0, dl < 0
    ],
)
def test_torque_switches_between_drive_and_back_drive(backend, v_z, b, regime):
    """
    Check tau = J_m alpha_m + r F_load / eta (motor drives) or J_m alpha_m + r F_load eta.

    The motor drives where F_load dl/dt >= 0, else the load back-drives it.
    F_load = Gamma + b dl/dt + F_c tanh(dl/dt / v_c) with dl/dt = v_z 0.78 / l (vertical motion)
    and Gamma, d2l/dt2 from the model (the drive does not change them).
    """
    eta, J_rotor, F_c, v_c = 0.75, 2e-4, 3.0, 0.01
    m = model(
        backend,
        actuator_efficiency=eta,
        actuator_rotor_inertia=J_rotor,
        actuator_screw_inertia=0.0,
        actuator_viscous_friction=b,
        actuator_coulomb_friction=F_c,
        actuator_coulomb_velocity=v_c,
    )
    res = m.inverse_dynamics(*vertical(v_z=v_z, a_z=0.3))
    r = 0.005 / (2 * math.pi)
    dl = v_z * 0.78 / L_HOME
    np.testing.assert_allclose(res.rates, dl, rtol=RTOL, atol=0)
    F_load = res.forces + b * dl + F_c * math.tanh(dl / v_c)
    if regime == 'drive':
        assert (F_load * dl > 0).all()
        screw = r * F_load / eta
    else:
        assert (F_load * dl < 0).all()
        screw = r * F_load * eta
    expected = J_rotor * res.accelerations / r + screw
    np.testing.assert_allclose(res.motor_torques, expected, rtol=RTOL, atol=0)
    np.testing.assert_allclose(res.motor_currents, expected / 0.1, rtol=RTOL, atol=0)


@pytest.mark.parametrize('backend', BACKENDS)
def test_torque_jumps_by_r_F_load_times_one_over_eta_minus_eta_at_the_direction_reversal(backend):
    """Just above and just below dl/dt = 0 under the weight: the efficiency law switches."""
    eta = 0.9
    m = model(backend, actuator_efficiency=eta, actuator_rotor_inertia=0.0)
    r = 0.005 / (2 * math.pi)
    up = m.inverse_dynamics(*vertical(v_z=+1e-9)).motor_torques
    down = m.inverse_dynamics(*vertical(v_z=-1e-9)).motor_torques
    gamma = m.inverse_dynamics(*vertical()).forces
    # Friction and d2l/dt2 are O(1e-6) of Gamma at 1e-9 m/s: the jump is r Gamma (1/eta - eta).
    np.testing.assert_allclose(up - down, r * gamma * (1 / eta - eta), rtol=1e-4, atol=0)


@pytest.mark.parametrize('backend', BACKENDS)
def test_with_efficiency_one_and_no_friction_the_motor_power_is_the_leg_power(backend):
    """With eta = 1, no friction, no drive inertia: tau omega_m = Gamma dl/dt for every leg."""
    m = model(
        backend,
        actuator_efficiency=1.0,
        actuator_rotor_inertia=0.0,
        actuator_screw_inertia=0.0,
        actuator_viscous_friction=0.0,
        actuator_coulomb_friction=0.0,
        actuator_gear_ratio=3.0,
    )
    rng = np.random.default_rng(22)
    n = 40
    res = m.inverse_dynamics(
        HOME + rng.uniform(-0.05, 0.05, (n, 3)),
        np.tile(IDENTITY, (n, 1)),
        *(rng.normal(size=(n, 3)) for _ in range(4)),
    )
    leg_power = res.forces * res.rates
    np.testing.assert_allclose(
        res.motor_torques * res.motor_velocities,
        leg_power,
        rtol=RTOL,
        atol=RTOL * np.abs(leg_power).max(),
    )


def test_drive_functions_check_shapes_at_entry():
    good = np.zeros((2, 6))
    with pytest.raises(ValueError, match=r'lengths must have shape \(N, 6\)'):
        drive.motor_positions(np.zeros((2, 5)), 0.8, 1e-3)
    with pytest.raises(ValueError, match='rates must have shape'):
        drive.load_forces(good, np.zeros((3, 6)), 1.0, 1.0, 1e-3)
    with pytest.raises(ValueError, match='F_load must have shape'):
        drive.motor_torques(good, 1e-4, 1e-3, np.zeros(6), good, 0.9)


# --- passive joint angles --------------------------------------------------------------------


@pytest.mark.parametrize('backend', BACKENDS)
def test_home_pose_joint_angles_are_the_leg_tilt(backend):
    """Default axes (base z, platform z), platform level: both angles are atan2(d, 0.78)."""
    res = model(backend).inverse_dynamics(*vertical())
    np.testing.assert_allclose(res.base_joint_angles, TILT_HOME, rtol=RTOL, atol=0)
    np.testing.assert_allclose(res.platform_joint_angles, TILT_HOME, rtol=RTOL, atol=0)
    assert math.degrees(TILT_HOME) == pytest.approx(19.9537, abs=1e-4)


def _home_directions(params, p=HOME, q=IDENTITY):
    _, _, n = inverse_kinematics(
        params.base_anchors, params.platform_anchors, p, quaternion_to_rotation(q)
    )
    return n[0]


@pytest.mark.parametrize('backend', BACKENDS)
def test_joint_angles_are_zero_along_pi_against_and_half_pi_across_the_axis(backend):
    params = PlatformParameters.default()
    n = _home_directions(params)
    across = np.cross(n, [1.0, 0.0, 0.0])  # perpendicular to every n_i (none is along x)
    for axes, expected in ((n, 0.0), (-n, math.pi), (across, math.pi / 2)):
        res = model(
            backend, base_joint_axes=axes, platform_joint_axes=3.0 * axes
        ).inverse_dynamics(*vertical())
        np.testing.assert_allclose(res.base_joint_angles, expected, rtol=0, atol=1e-12)
        np.testing.assert_allclose(res.platform_joint_angles, expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize('backend', BACKENDS)
def test_small_joint_angles_keep_their_relative_precision(backend):
    """Axes 1e-9 rad off the leg: acos(n . a) would resolve this only to ~1e-8 rad."""
    params = PlatformParameters.default()
    n = _home_directions(params)
    e = np.cross(n, [1.0, 0.0, 0.0])
    e /= np.linalg.norm(e, axis=1, keepdims=True)
    delta = 1e-9 * np.arange(1, 7)
    axes = np.cos(delta)[:, None] * n + np.sin(delta)[:, None] * e
    res = model(backend, base_joint_axes=axes).inverse_dynamics(*vertical())
    np.testing.assert_allclose(res.base_joint_angles[0], delta, rtol=1e-6, atol=0)


@pytest.mark.parametrize('backend', BACKENDS)
def test_platform_joint_axis_turns_with_the_platform(backend):
    """c_i = R^T n_i at a rotated pose: the S-joint angle is 0 there, the U-joint angle is not."""
    params = PlatformParameters.default()
    half = math.radians(12.0) / 2
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    q = np.array([[*(math.sin(half) * axis), math.cos(half)]])
    p = HOME + [[0.02, -0.01, 0.03]]
    R = quaternion_to_rotation(q)[0]
    n = _home_directions(params, p, q)
    res = model(backend, platform_joint_axes=n @ R).inverse_dynamics(p, q, Z, Z, Z, Z)
    np.testing.assert_allclose(res.platform_joint_angles, 0.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(
        res.base_joint_angles, np.arccos(n[:, 2])[None, :], rtol=1e-10, atol=0
    )


def test_joint_angle_functions_check_shapes_at_entry():
    n = np.zeros((2, 6, 3))
    with pytest.raises(ValueError, match=r'\(\.\.\., 3\)'):
        joint_angle(np.zeros((2, 2)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match=r'a \(6, 3\)'):
        base_joint_angles(n, np.zeros((5, 3)))
    with pytest.raises(ValueError, match=r'R \(N, 3, 3\)'):
        platform_joint_angles(n, np.zeros((3, 3, 3)), np.zeros((6, 3)))


# --- the worked example of docs/drive.md ------------------------------------------------------


@pytest.mark.parametrize('backend', BACKENDS)
def test_worked_example_of_docs_drive_md(backend):
    """The numbers of docs/drive.md's worked example, default parameters, home pose."""
    m = model(backend)
    rest = m.inverse_dynamics(*vertical())
    r = 0.005 / (2 * math.pi)
    # at rest
    assert rest.lengths[0, 0] == pytest.approx(0.8298146654, abs=1e-10)
    assert rest.forces[0, 0] == pytest.approx(15.4716868, abs=1e-7)
    assert rest.motor_positions[0, 0] == pytest.approx(-4.2051e-4, abs=1e-8)
    assert rest.motor_positions[0, 0] == pytest.approx((L_HOME - 0.829815) / r, rel=1e-9)
    assert rest.motor_torques[0, 0] == pytest.approx(0.01367997, abs=1e-8)
    assert rest.motor_currents[0, 0] == pytest.approx(0.1367997, abs=1e-7)
    assert rest.base_joint_angles[0, 0] == pytest.approx(0.3482571, abs=1e-7)
    # Rising and lowering at 0.05 m/s, both accelerating upwards at 1 m/s^2. The rates and the
    # motor speed follow from the geometry alone (test_motor_velocity_of_a_vertical_motion):
    # dl/dt = +-0.05 * 0.78 / l, d2l/dt2 = 0.78 / l + (0.05^2 - (dl/dt)^2) / l.
    dl = 0.05 * 0.78 / L_HOME
    ddl = 0.78 / L_HOME + (0.05**2 - dl**2) / L_HOME
    up = m.inverse_dynamics(*vertical(v_z=0.05, a_z=1.0))
    down = m.inverse_dynamics(*vertical(v_z=-0.05, a_z=1.0))
    cases = ((up, 1, 22.950758, 0.1443652), (down, -1, 11.070820, 0.1320012))
    for res, sign, F_load, tau in cases:
        assert res.rates[0, 0] == pytest.approx(sign * dl, rel=1e-12)
        assert res.rates[0, 0] == pytest.approx(sign * 0.0469984, abs=1e-7)
        assert res.motor_velocities[0, 0] == pytest.approx(sign * 59.0600, abs=1e-4)
        assert res.accelerations[0, 0] == pytest.approx(ddl, rel=1e-12)
        assert res.accelerations[0, 0] == pytest.approx(0.9403198, abs=1e-7)
        assert res.forces[0, 0] == pytest.approx(17.010789, abs=1e-6)
        friction = 20.0 * res.rates[0, 0] + 5.0 * math.tanh(res.rates[0, 0] / 0.001)
        assert res.forces[0, 0] + friction == pytest.approx(F_load, abs=1e-6)
        assert res.motor_torques[0, 0] == pytest.approx(tau, abs=1e-7)
        assert res.motor_currents[0, 0] == pytest.approx(10.0 * tau, abs=1e-6)
    # The parts of the model's torque: J_m alpha_m (J_m = 1.05e-4 kg m^2, alpha_m = ddl / r), plus
    # r F_load / eta rising (the motor drives) and r F_load eta lowering (the weight back-drives
    # the motor), with F_load from the model's own force and the friction law.
    for res, drives in ((up, True), (down, False)):
        rate = res.rates[0, 0]
        load = res.forces[0, 0] + 20.0 * rate + 5.0 * math.tanh(rate / 0.001)
        transmitted = r * load / 0.9 if drives else r * load * 0.9
        inertial = 1.05e-4 * res.accelerations[0, 0] / r
        assert res.motor_torques[0, 0] == pytest.approx(inertial + transmitted, rel=1e-12)
        assert inertial == pytest.approx(0.1240723, abs=1e-7)
        assert transmitted == pytest.approx(0.0202929 if drives else 0.0079289, abs=1e-7)

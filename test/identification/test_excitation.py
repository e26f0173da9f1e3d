"""
The multi-sine excitation (issue 12): periodic, all six DOF, inside the limits, well conditioned.

Derivatives are checked against central finite differences of the sampled pose, the limits
against the model's own inverse kinematics and joint angles.
"""

from types import SimpleNamespace

import numpy as np
import pytest

from stewart_dynamics import PlatformModel, PlatformParameters
from stewart_dynamics.identification.excitation import (
    home_pose,
    multisine_excitation,
    optimize_excitation,
)
from stewart_dynamics.model.forward_kinematics import quaternion_multiply
from stewart_dynamics.model.kinematics import inverse_kinematics

START = PlatformParameters.default()


@pytest.fixture(scope='module')
def trajectory():
    return multisine_excitation(START, duration=20.0, rate=500.0, seed=2)


def test_inside_the_leg_limits_and_well_conditioned(trajectory):
    out = PlatformModel(START, backend='numpy').inverse_dynamics(*trajectory.state())
    assert out.lengths.min() >= 0.6 + 0.02 - 1e-12 and out.lengths.max() <= 1.1 - 0.02 + 1e-12
    assert trajectory.leg_range == pytest.approx((out.lengths.min(), out.lengths.max()))
    assert out.condition.max() == pytest.approx(trajectory.max_condition)
    assert trajectory.max_condition < 100.0
    assert trajectory.regressor_rank == 19 and trajectory.regressor_condition < 100.0


def test_all_six_dof_move_and_the_motion_is_periodic(trajectory):
    T, rate = trajectory.period, trajectory.rate
    k = int(round(T * rate))
    for name in ('position', 'orientation', 'linear_velocity', 'angular_velocity',
                 'linear_acceleration', 'angular_acceleration'):
        x = getattr(trajectory, name)
        np.testing.assert_allclose(x[k:2 * k], x[:k], atol=1e-9, err_msg=name)
    assert (np.ptp(trajectory.position, axis=0) > 0.05).all()
    assert (np.ptp(trajectory.angular_velocity, axis=0) > 0.5).all()
    # No two DOF share a frequency.
    h = trajectory.harmonics
    assert len(set(h.ravel())) == h.size


def test_derivatives_are_those_of_the_pose(trajectory):
    dt = 1.0 / trajectory.rate
    inner = slice(1, -1)

    def central(x):
        return (x[2:] - x[:-2]) / (2.0 * dt)

    np.testing.assert_allclose(central(trajectory.position), trajectory.linear_velocity[inner],
                               atol=2e-5)
    np.testing.assert_allclose(central(trajectory.linear_velocity),
                               trajectory.linear_acceleration[inner], atol=3e-4)
    np.testing.assert_allclose(central(trajectory.angular_velocity),
                               trajectory.angular_acceleration[inner], atol=3e-3)
    q = trajectory.orientation
    q_conj = q * np.array([-1.0, -1.0, -1.0, 1.0])
    omega = 2.0 * quaternion_multiply(central(q), q_conj[inner])[:, :3]
    np.testing.assert_allclose(omega, trajectory.angular_velocity[inner], atol=3e-4)


def test_joint_limits_and_amplitudes_are_respected():
    limits = (0.5, 0.55)
    tr = multisine_excitation(START, duration=10.0, rate=200.0, joint_limits=limits,
                              amplitudes=(0.1, 0.1, 0.1, 0.4, 0.4, 0.4), seed=3)
    out = PlatformModel(START, backend='numpy').inverse_dynamics(*tr.state())
    assert tr.scale < 1.0
    assert out.base_joint_angles.max() <= limits[0] + 1e-12
    assert out.platform_joint_angles.max() <= limits[1] + 1e-12
    # Each coordinate stays within its amplitude times the scale.
    X = np.abs(tr.position - home_pose(START)[:3])
    assert (X.max(axis=0) <= 0.1 * tr.scale + 1e-12).all()


def test_only_the_selected_dof_move_and_bad_designs_are_refused():
    tr = multisine_excitation(START, duration=5.0, rate=100.0, dofs=(2,), report_condition=False)
    assert np.ptp(tr.position[:, :2]) == 0.0 and np.ptp(tr.orientation[:, :3]) == 0.0
    assert tr.regressor_condition is None
    with pytest.raises(ValueError, match='home pose'):
        multisine_excitation(START, home=(0.0, 0.0, 1.5))  # legs above 1.1 m already
    with pytest.raises(ValueError, match='amplitudes'):
        multisine_excitation(START, amplitudes=(0.1, 0.1))


def test_home_pose_is_the_machines_own():
    """
    The excitation's home is the parameter file's home pose; without one, the legs' middle.

    A machine whose legs run from 0.35 to 0.6 m: a set without a home pose (anchors only) gets
    the pose at zero orientation where every leg has the middle length, 0.475 m; with that home
    in its file, the excitation runs around it inside the short legs' limits (the paper's 0.78 m
    would put every leg at 0.83 m).
    """
    limits = (0.35, 0.6)
    bare = SimpleNamespace(base_anchors=START.base_anchors,
                           platform_anchors=START.platform_anchors)
    home = home_pose(bare, limits)
    np.testing.assert_array_equal(home[3:], 0.0)
    _, lengths, _ = inverse_kinematics(START.base_anchors, START.platform_anchors, home[None, :3],
                                       np.eye(3)[None])
    np.testing.assert_allclose(lengths, 0.475, rtol=0, atol=1e-12)
    short = START.replace(home_position=home[:3])
    np.testing.assert_array_equal(home_pose(short), home)
    np.testing.assert_array_equal(home_pose(START)[:3], START.home_position)
    tr = multisine_excitation(short, duration=10.0, rate=50.0, leg_limits=limits,
                              report_condition=False)
    assert 0.37 - 1e-12 <= tr.leg_range[0] and tr.leg_range[1] <= 0.58 + 1e-12
    # Over one whole period every sine averages to zero: the motion is centred on the home.
    np.testing.assert_allclose(tr.position.mean(axis=0), home[:3], rtol=0, atol=1e-12)


def test_ramps_start_and_end_at_rest_at_home():
    tr = multisine_excitation(START, duration=6.0, rate=200.0, ramp=1.0, report_condition=False)
    home = home_pose(START)[:3]
    for k in (0, -1):
        np.testing.assert_allclose(tr.position[k], home, rtol=0, atol=1e-12)
        np.testing.assert_allclose(tr.orientation[k], [0, 0, 0, 1], rtol=0, atol=1e-12)
        for x in (tr.linear_velocity, tr.angular_velocity, tr.linear_acceleration,
                  tr.angular_acceleration):
            np.testing.assert_allclose(x[k], 0.0, rtol=0, atol=1e-12)
    # The envelope's derivatives are those of the sampled motion (central differences).
    h = 1.0 / tr.rate
    inner = slice(1, -1)
    fd = (tr.position[2:] - tr.position[:-2]) / (2 * h)
    np.testing.assert_allclose(fd, tr.linear_velocity[inner], atol=2e-4)
    fd = (tr.linear_velocity[2:] - tr.linear_velocity[:-2]) / (2 * h)
    np.testing.assert_allclose(fd, tr.linear_acceleration[inner], atol=5e-3)


def test_leg_speed_and_motor_torque_limits_are_kept():
    free = multisine_excitation(START, duration=10.0, rate=100.0, report_condition=False)
    out = PlatformModel(START, backend='numpy').inverse_dynamics(*free.state())
    speed, torque = 0.5 * np.abs(out.rates).max(), 0.5 * np.abs(out.motor_torques).max()
    tr = multisine_excitation(START, duration=10.0, rate=100.0, report_condition=False,
                              max_leg_speed=speed, max_motor_torque=torque)
    out = PlatformModel(START, backend='numpy').inverse_dynamics(*tr.state())
    assert np.abs(out.rates).max() <= speed and np.abs(out.motor_torques).max() <= torque
    assert tr.scale < free.scale


def test_the_limit_that_bounds_the_scale_is_named():
    """
    ``limited_by`` names the bound that stops a larger scale, and only that one.

    At the full scale nothing limits it; with half the free motion's peak leg speed as a bound
    the speed does, with half its torque the torque does, with the legs' range cut the legs do.
    """
    kw = {'duration': 10.0, 'rate': 100.0, 'report_condition': False}
    free = multisine_excitation(START, **kw)
    assert free.scale == 1.0 and free.limited_by == ()
    out = PlatformModel(START, backend='numpy').inverse_dynamics(*free.state())
    speed, torque = 0.5 * np.abs(out.rates).max(), 0.5 * np.abs(out.motor_torques).max()
    by_speed = multisine_excitation(START, max_leg_speed=speed, **kw)
    assert by_speed.scale < 1.0 and by_speed.limited_by == ('leg_speed',)
    by_torque = multisine_excitation(START, max_motor_torque=torque, **kw)
    assert by_torque.scale < 1.0 and by_torque.limited_by == ('motor_torque',)
    mid = 0.5 * (out.lengths.min() + out.lengths.max())
    by_legs = multisine_excitation(START, leg_limits=(mid - 0.1, mid + 0.1), margin=0.0, **kw)
    assert by_legs.scale < 1.0 and by_legs.limited_by == ('legs',)


def test_optimised_excitation_lowers_the_condition_inside_the_limits():
    opt = optimize_excitation(START, duration=10.0, rate=100.0, iterations=6, seed=3,
                              joint_limits=(0.8, 0.8))
    assert opt.condition < opt.initial_condition
    tr = opt.trajectory
    assert tr.regressor_rank == 19
    out = PlatformModel(START, backend='numpy').inverse_dynamics(*tr.state())
    assert out.lengths.min() >= 0.62 - 1e-12 and out.lengths.max() <= 1.08 + 1e-12
    assert max(out.base_joint_angles.max(), out.platform_joint_angles.max()) <= 0.8 + 1e-12
    np.testing.assert_allclose(tr.linear_velocity[[0, -1]], 0.0, rtol=0, atol=1e-12)


def test_the_regressor_condition_has_the_stribeck_column_when_the_term_is_on():
    """START with the Stribeck term on: the excitation's rank counts its column, as identify."""
    on = START.replace(actuator_static_friction=START.actuator_coulomb_friction + 4.0,
                       actuator_stribeck_velocity=0.03)
    off = multisine_excitation(START, duration=10.0, rate=100.0)
    with_column = multisine_excitation(on, duration=10.0, rate=100.0)
    assert off.regressor_rank == 19 and with_column.regressor_rank == 20

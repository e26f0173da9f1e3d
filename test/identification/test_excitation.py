"""
The multi-sine excitation (issue 12): periodic, all six DOF, inside the limits, well conditioned.

Derivatives are checked against central finite differences of the sampled pose, the limits
against the model's own inverse kinematics and joint angles.
"""

import numpy as np
import pytest

from stewart_dynamics import PlatformModel, PlatformParameters
from stewart_dynamics.identification.excitation import multisine_excitation
from stewart_dynamics.model.forward_kinematics import quaternion_multiply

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
    X = np.abs(tr.position - np.array([0.0, 0.0, 0.78]))
    assert (X.max(axis=0) <= 0.1 * tr.scale + 1e-12).all()


def test_only_the_selected_dof_move_and_bad_designs_are_refused():
    tr = multisine_excitation(START, duration=5.0, rate=100.0, dofs=(2,), report_condition=False)
    assert np.ptp(tr.position[:, :2]) == 0.0 and np.ptp(tr.orientation[:, :3]) == 0.0
    assert tr.regressor_condition is None
    with pytest.raises(ValueError, match='home pose'):
        multisine_excitation(START, home=(0.0, 0.0, 1.5))  # legs above 1.1 m already
    with pytest.raises(ValueError, match='amplitudes'):
        multisine_excitation(START, amplitudes=(0.1, 0.1))

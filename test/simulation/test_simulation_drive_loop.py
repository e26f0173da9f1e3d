"""
The plant node's loop (tools/simulation/loop.py) is ``simulate``'s loop, one cycle at a time.

Fed with the model's motor feedforward at the setpoint stamps (what ``motors/feedforward``
carries), :class:`DriveLoop` started at the first setpoint's pose (at rest: the paper trajectory
starts at rest) gives the same motor angles, speeds and torques as ``simulate`` to round-off.
"""

import numpy as np
import pytest

from stewart_dynamics.model.model import PlatformModel
from stewart_dynamics.model.parameters import PlatformParameters
from stewart_dynamics.simulation.drives import default_gains
from stewart_dynamics.simulation.loop import DriveLoop
from stewart_dynamics.simulation.simulate import simulate
from stewart_dynamics.trajectories.paper import paper_trajectory

MODEL = PlatformParameters.default()


def run_loop(setpoints, feedforward=True):
    ff = PlatformModel(MODEL).inverse_dynamics(*setpoints.model_inputs())
    x = setpoints.values
    loop = DriveLoop(MODEL, default_gains(MODEL), x[0, 0:3], x[0, 3:7], feedforward=feedforward)
    t = setpoints.times
    theta, omega, tau = [], [], []
    for k in range(len(setpoints)):
        if k:
            loop.advance(t[k] - t[k - 1])
        loop.set_reference(ff.motor_positions[k], ff.motor_velocities[k], ff.motor_torques[k])
        state, torque = loop.control()
        theta.append(state.motor_positions)
        omega.append(state.motor_velocities)
        tau.append(torque)
    return np.array(theta), np.array(omega), np.array(tau)


@pytest.mark.parametrize('feedforward', [True, False])
def test_drive_loop_reproduces_simulate(feedforward):
    setpoints = paper_trajectory(1000.0, 0.5)
    assert np.abs(setpoints.values[0, 7:13]).max() == 0.0  # starts at rest
    theta, omega, tau = run_loop(setpoints, feedforward)
    r = simulate(setpoints, MODEL, feedforward=feedforward)
    np.testing.assert_allclose(theta, r.motor_positions, rtol=0, atol=1e-12)
    np.testing.assert_allclose(omega, r.motor_velocities, rtol=0, atol=1e-9)
    np.testing.assert_allclose(tau, r.applied_torques, rtol=0, atol=1e-9)


def test_before_a_reference_the_drives_hold_the_start_angles():
    x = paper_trajectory(1000.0, 0.01).values
    loop = DriveLoop(MODEL, default_gains(MODEL), x[0, 0:3], x[0, 3:7])
    start, _ = loop.control()
    np.testing.assert_array_equal(loop.reference[0], start.motor_positions)
    np.testing.assert_array_equal(loop.reference[1], np.zeros(6))
    with pytest.raises(ValueError, match='finite'):
        loop.set_reference([np.nan] * 6, np.zeros(6), np.zeros(6))


def test_start_at_a_motor_command_is_the_setpoints_state():
    """start_at(theta, omega): the pose and twist whose legs give them (a round trip)."""
    from stewart_dynamics.trajectories.rotating import rotating_trajectory

    params = PlatformParameters.default()
    sp = rotating_trajectory(1000.0, 1.0).select(slice(700, 701))
    assert np.abs(sp.values[0, 7:13]).max() > 0.05  # moving: a twist to recover
    ff = PlatformModel(params).inverse_dynamics(*sp.model_inputs())
    loop = DriveLoop(params, default_gains(params), [0.0, 0.0, 0.78], [0.0, 0.0, 0.0, 1.0])
    loop.start_at(ff.motor_positions[0], ff.motor_velocities[0])
    state = loop.plant.read()
    np.testing.assert_allclose(state.position, sp.position[0], rtol=0, atol=1e-11)
    assert abs(abs(state.orientation @ sp.orientation[0]) - 1.0) < 1e-12
    np.testing.assert_allclose(state.motor_positions, ff.motor_positions[0], rtol=1e-12)
    np.testing.assert_allclose(state.motor_velocities, ff.motor_velocities[0], rtol=1e-9,
                               atol=1e-9)

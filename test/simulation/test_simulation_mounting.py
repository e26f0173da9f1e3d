"""
The plant honours the drive mounting of its parameter file (``actuator.motor_signs``, offsets).

A mirrored motor (s_m = -1) and an encoder offset (theta_0) change the numbers the drives report
and take, not the machine: ``theta_m = s_m (l - zero_length) / r + theta_0``,
``omega_m = s_m (dl/dt) / r``, leg force ``s_m tau_m / r`` (model/drive.py). The model's
feedforward carries the same mounting, so a mounted and an unmounted run move the legs alike.
"""

import math

import numpy as np
import pytest

from stewart_dynamics.model import drive
from stewart_dynamics.model.model import PlatformModel
from stewart_dynamics.model.parameters import PlatformParameters
from stewart_dynamics.simulation.drives import default_gains
from stewart_dynamics.simulation.loop import DriveLoop
from stewart_dynamics.simulation.plant import StewartPlant
from stewart_dynamics.simulation.simulate import simulate
from stewart_dynamics.trajectories.rotating import rotating_trajectory

PLAIN = PlatformParameters.default()
SIGNS = np.array([1.0, -1.0, 1.0, -1.0, -1.0, 1.0])
OFFSETS = np.array([0.3, -1.2, 2.5, 0.0, -4.0, 10.0])  # rad
MOUNTED = PLAIN.replace(actuator_motor_signs=SIGNS, actuator_zero_offsets=OFFSETS)
RATIO = PLAIN.actuator_screw_lead / (2 * math.pi * PLAIN.actuator_gear_ratio)


@pytest.fixture(scope='module')
def fast():
    """Return 0.6 s of the rotating trajectory at 1 kHz (moving, rotating)."""
    return rotating_trajectory(1000.0, 3.0).select(np.arange(0, 600))


@pytest.fixture(scope='module')
def runs(fast):
    """Return {(mounted, feedforward): result} of the four runs, PLANT = MODEL."""
    return {
        (mounted, ff): simulate(fast, p, feedforward=ff)
        for mounted, p in ((False, PLAIN), (True, MOUNTED))
        for ff in (True, False)
    }


def test_the_plant_reads_and_takes_the_mounted_motor_quantities():
    plant = StewartPlant(MOUNTED)
    plant.set_state(np.array([0.0, 0.0, 0.78]), np.array([0.0, 0.0, 0.0, 1.0]),
                    np.array([0.01, -0.02, 0.03]), np.array([0.1, 0.0, -0.05]))
    s = plant.read()
    np.testing.assert_allclose(
        s.motor_positions,
        SIGNS * (s.leg_lengths - PLAIN.actuator_zero_length) / RATIO + OFFSETS,
        rtol=1e-14, atol=1e-12,
    )
    np.testing.assert_allclose(s.motor_velocities, SIGNS * s.leg_rates / RATIO, rtol=1e-14)
    assert np.any(SIGNS * s.leg_rates < 0)  # a mirrored motor turns backwards here
    tau = np.array([0.1, 0.2, -0.3, 0.4, 0.5, -0.6])
    plant.apply_motor_torques(tau)
    np.testing.assert_array_equal(plant.data.ctrl, SIGNS * tau)  # leg force s_m tau_m / r
    lengths, rates, forces = plant.leg_motion(s.motor_positions, s.motor_velocities, tau)
    np.testing.assert_allclose(lengths, s.leg_lengths, rtol=0, atol=1e-13)
    np.testing.assert_allclose(rates, s.leg_rates, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(forces, SIGNS * tau / RATIO, rtol=1e-15)


@pytest.mark.parametrize('feedforward', [True, False])
def test_a_mounted_and_an_unmounted_run_move_the_legs_alike(runs, feedforward):
    plain, mounted = runs[(False, feedforward)], runs[(True, feedforward)]
    np.testing.assert_allclose(mounted.true_leg_lengths, plain.true_leg_lengths,
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(mounted.platform_position, plain.platform_position,
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(mounted.applied_torques, SIGNS * plain.applied_torques,
                               rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(mounted.leg_lengths, plain.leg_lengths, rtol=0, atol=1e-12)
    np.testing.assert_allclose(mounted.leg_rates, plain.leg_rates, rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(mounted.leg_forces, plain.leg_forces, rtol=1e-6, atol=1e-6)
    assert mounted.errors.leg_rms == pytest.approx(plain.errors.leg_rms, rel=1e-6)


def test_feedforward_gains_as_much_over_pd_on_a_mounted_machine(runs):
    gain = {m: runs[(m, False)].errors.leg_rms / runs[(m, True)].errors.leg_rms
            for m in (False, True)}
    assert gain[False] > 10
    assert gain[True] == pytest.approx(gain[False], rel=0.02)


def test_the_log_carries_the_mounted_motor_angles(runs):
    plain, mounted = runs[(False, True)], runs[(True, True)]
    expected = drive.motor_positions(
        mounted.true_leg_lengths, PLAIN.actuator_zero_length, RATIO, SIGNS, OFFSETS
    )
    np.testing.assert_allclose(mounted.motor_positions, expected, rtol=0, atol=1e-9)
    np.testing.assert_allclose(mounted.motor_positions, SIGNS * plain.motor_positions + OFFSETS,
                               rtol=0, atol=1e-9)
    np.testing.assert_allclose(mounted.motor_velocities, SIGNS * plain.motor_velocities,
                               rtol=1e-6, atol=1e-6)
    # identification's reading of a mounted log: the true legs
    np.testing.assert_allclose(drive.leg_lengths(MOUNTED, mounted.motor_positions),
                               mounted.true_leg_lengths, rtol=0, atol=1e-13)


def test_the_drive_loop_starts_at_a_mounted_motor_command(fast):
    sp = fast.select(slice(500, 501))
    ff = PlatformModel(MOUNTED).inverse_dynamics(*sp.model_inputs())
    loop = DriveLoop(MOUNTED, default_gains(MOUNTED), [0.0, 0.0, 0.78], [0.0, 0.0, 0.0, 1.0])
    loop.start_at(ff.motor_positions[0], ff.motor_velocities[0])
    state = loop.plant.read()
    np.testing.assert_allclose(state.position, sp.position[0], rtol=0, atol=1e-11)
    np.testing.assert_allclose(state.motor_positions, ff.motor_positions[0], rtol=1e-12)
    np.testing.assert_allclose(state.motor_velocities, ff.motor_velocities[0], rtol=1e-9,
                               atol=1e-9)

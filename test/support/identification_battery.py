"""
A battery of test machines for the identification (issue 20), and the logs they record.

Each machine is a pair (START, truth): START is what the user's parameter file knows (the
geometry and the drive's kinematic constants of the truth, the inertial and friction values of
the package's example file), the truth is the machine. They differ in gear ratio (1 and > 1),
Coulomb smoothing speed (2 to 10 mm/s), efficiency (1 and < 1), payload (mass, inertia, CoM off
centre), link inertias, rotor and screw inertia, friction, and log rate (250 to 1000 Hz). START
and the truth share the plant's unavoidable departures from the model (docs/simulation.md):
``k = 0`` and a physical piston inertia. None of these machines was used to choose a setting of
the estimator.

The logs: the MuJoCo plant in closed loop (``simulate``: PD + feedforward from START) along the
excitation of START (``multisine_excitation``), with the sensor noise of the issue (encoder
5e-5 rad, speed 0.2 rad/s, torque 1 % of the log's RMS torque) or none. The unseen motion is
another multi-sine (other period, phases and amplitudes); the prediction is compared with the
truth's own model on it (motor torques and leg forces), so the noise of the unseen log does not
enter the figure.
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stewart_dynamics.feedforward.param_file import load_config
from stewart_dynamics.feedforward.setpoints import SetpointBatch
from stewart_dynamics.identification import identify_motor_log
from stewart_dynamics.identification.excitation import multisine_excitation
from stewart_dynamics.model import regressor
from stewart_dynamics.model.model import PlatformModel
from stewart_dynamics.simulation.simulate import SensorNoise, simulate

ROOT = Path(__file__).resolve().parents[2]
#: The sensor noise of the issue: encoder [rad], speed [rad/s], torque (fraction of the RMS).
ISSUE_NOISE = {'encoder': 5e-5, 'speed': 0.2, 'torque': 0.01}


def _example():
    return load_config(ROOT / 'config' / 'stewart_platform.yaml').params.replace(
        piston_inertia=[0.0013, 0.00065, 0.00065], piston_inertia_length_coeff=0.0)


@dataclass(frozen=True)
class Machine:
    """One machine of the battery: ``start`` (the user's file), ``truth``, ``rate`` [Hz]."""

    name: str
    start: object
    truth: object
    rate: float


def machines() -> list:
    """Return the battery (four machines; module docstring)."""
    ex = _example()
    out = []
    specs = [  # name, known constants (START and truth), the truth's other values, rate [Hz]
        ('direct, eta 1, v_c 5 mm/s',
         {'actuator_gear_ratio': 1.0, 'actuator_efficiency': 1.0,
          'actuator_coulomb_velocity': 0.005},
         {'platform_mass': 4.2, 'platform_com': [0.02, -0.015, 0.03],
          'platform_inertia': [0.55, 0.3, 0.32], 'actuator_viscous_friction': 30.0,
          'actuator_coulomb_friction': 6.0, 'actuator_rotor_inertia': 1.4e-4}, 500.0),
        ('geared 3:1, eta 1, v_c 2 mm/s',
         {'actuator_gear_ratio': 3.0, 'actuator_efficiency': 1.0,
          'actuator_coulomb_velocity': 0.002},
         {'platform_mass': 3.6, 'platform_com': [-0.03, 0.02, 0.05],
          'platform_inertia': [0.5, 0.28, 0.35], 'cylinder_com': 0.18,
          'cylinder_inertia': [0.002, 0.03, 0.03], 'piston_mass': 1.3, 'piston_com': 0.2,
          'actuator_viscous_friction': 41.0, 'actuator_coulomb_friction': 7.5,
          'actuator_rotor_inertia': 3e-5, 'actuator_screw_inertia': 2e-5}, 500.0),
        ('geared 2:1, eta 0.9, v_c 10 mm/s',
         {'actuator_gear_ratio': 2.0, 'actuator_efficiency': 0.9,
          'actuator_coulomb_velocity': 0.01},
         {'platform_mass': 3.3, 'platform_com': [0.01, 0.03, -0.02],
          'actuator_viscous_friction': 25.0, 'actuator_coulomb_friction': 4.0,
          'actuator_rotor_inertia': 6e-5}, 250.0),
        ('direct, eta 0.85, v_c 4 mm/s, 1 kHz',
         {'actuator_gear_ratio': 1.0, 'actuator_efficiency': 0.85,
          'actuator_coulomb_velocity': 0.004},
         {'platform_mass': 3.9, 'platform_com': [0.0, -0.025, 0.04],
          'platform_inertia': [0.6, 0.33, 0.3], 'piston_mass': 0.9,
          'actuator_viscous_friction': 15.0, 'actuator_coulomb_friction': 9.0,
          'actuator_rotor_inertia': 1.2e-4}, 1000.0),
    ]
    for name, known, unknown, rate in specs:
        start = ex.replace(**known)
        out.append(Machine(name, start, start.replace(**unknown), rate))
    return out


def _setpoints(trajectory):
    stamps = (trajectory.time * 1e9).round().astype(np.int64)
    return SetpointBatch.from_vectors(stamps, *trajectory.state(), frame_id='stewart_base')


def excitation(machine: Machine, duration: float):
    """Return the excitation of START at the machine's rate (``duration`` [s])."""
    return multisine_excitation(machine.start, duration=duration, rate=machine.rate, seed=1,
                                report_condition=False)


def unseen(machine: Machine):
    """Return the unseen multi-sine (period 8 s, other phases and amplitudes, 16 s)."""
    return multisine_excitation(machine.start, duration=16.0, rate=machine.rate, period=8.0,
                                seed=11, amplitudes=(0.06, 0.07, 0.05, 0.25, 0.2, 0.3),
                                report_condition=False)


def record(machine: Machine, duration: float, noisy: bool, seed: int = 3, options=None):
    """
    Return the plant's log (theta, omega, tau (N, 6)) along the excitation.

    ``options``: the plant's :class:`~stewart_dynamics.simulation.plant.PlantOptions` (default
    steps of 1 ms; the S joints' soft closure, time constant twice the step, then shows in a
    noise-free fit's leg parameters, docs/identification.md).
    """
    sp = _setpoints(excitation(machine, duration))
    clean = simulate(sp, machine.start, machine.truth, options=options)
    if not noisy:
        return clean.motor_positions, clean.motor_velocities, clean.motor_torques
    rms = float(np.sqrt(np.mean(clean.motor_torques**2)))
    noise = SensorNoise(encoder=ISSUE_NOISE['encoder'], speed=ISSUE_NOISE['speed'],
                        torque=ISSUE_NOISE['torque'] * rms, seed=seed)
    run = simulate(sp, machine.start, machine.truth, noise=noise, options=options)
    return run.motor_positions, run.motor_velocities, run.motor_torques


@dataclass(frozen=True)
class Outcome:
    """What the battery measures on one log: z-scores, predictions, the result itself."""

    result: object
    z: np.ndarray  # (r,) (estimate - truth) / std, NaN where not determined
    torque_error: float  # RMS relative, unseen motion, written file against the truth
    force_error: float


def identify(machine: Machine, log, **options) -> Outcome:
    """Identify from ``log`` (theta, omega, tau), held torques, and predict the unseen motion."""
    theta, omega, tau = log
    result = identify_motor_log(machine.start, machine.rate, theta, tau, omega, hold='zoh',
                                **options)
    stribeck = regressor.STRIBECK_PARAMETER.name in result.names
    truth_b = result.base.base_vector(regressor.parameter_vector(machine.truth,
                                                                 stribeck=stribeck))
    z = np.full(result.base.rank, np.nan)
    k = result.determined
    z[k] = (result.estimate[k] - truth_b[k]) / result.std[k]
    tr = unseen(machine)
    expect = PlatformModel(machine.truth, backend='numpy').inverse_dynamics(*tr.state())
    got = PlatformModel(result.consistent, backend='numpy').inverse_dynamics(*tr.state())

    def rel(a, b):
        return float(np.sqrt(np.mean((a - b) ** 2) / np.mean(b**2)))

    return Outcome(result, z, rel(got.motor_torques, expect.motor_torques),
                   rel(got.forces, expect.forces))

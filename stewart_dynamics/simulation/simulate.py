"""
Closed-loop simulation: setpoints -> model feedforward -> six servo drives -> MuJoCo plant -> log.

:func:`simulate` is the library function behind ``stewart-dynamics simulate``:

1. The feedforward of the setpoints from the MODEL's parameters,
   ``PlatformModel(model_params).inverse_dynamics(...)``: ``motor_positions``,
   ``motor_velocities`` and ``motor_torques`` (the numbers the node publishes on
   ``motors/feedforward``), and the reference leg lengths.
2. The PLANT (:class:`~stewart_dynamics.simulation.plant.StewartPlant` of ``plant_params``,
   by default the same parameters) starts in the first setpoint's state: pose and twist, the legs'
   angles, lengths and rates from the plant's inverse kinematics, so no start-up transient hides
   the tracking.
3. At each setpoint stamp t_k the drives read the motors (with optional sensor noise) and
   compute ``tau = tau_ff + kp (theta_ref - theta) + kd (omega_ref - omega)``
   (:mod:`~stewart_dynamics.simulation.drives`); the torque is held until t_(k+1) while
   the plant steps (``max_timestep``, 1 ms by default, or finer).
4. The log, stamped with the setpoint stamps: per motor the measured theta, omega and the applied
   torque, as drives with the plant's mounting (``actuator.motor_signs`` s_m,
   ``actuator.zero_offsets`` theta_0) report them; per leg ``l = zero_length + r s_m (theta -
   theta_0)``, ``dl/dt = s_m r omega`` and the motor torque referred to the leg ``s_m tau / r``
   (not the leg force Gamma: the reflected inertia, friction and screw loss are in it; the
   plant's own drive parameters, from the measured values);
   the platform pose (ground truth). Sensor noise (Gaussian, from a seed) is what the drives see
   and what the log shows; the tracking errors use the true state.

:func:`write_simulation_bag` writes the log as a robot's bag: ``/motors/joint_states``,
``/legs/joint_states`` (``sensor_msgs/JointState``) and ``/platform/pose``
(``geometry_msgs/PoseStamped``), atomically. Shapes: batch first (N setpoints), legs next.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import os
from pathlib import Path
import time
from typing import Sequence

import numpy as np

from stewart_dynamics.feedforward import topics
from stewart_dynamics.feedforward.setpoints import SetpointBatch
from stewart_dynamics.model.model import PlatformModel
from stewart_dynamics.model.parameters import PlatformParameters
from stewart_dynamics.simulation.drives import CspServo, resolve_gains, ServoGains
from stewart_dynamics.simulation.plant import PlantOptions, quiet_mujoco, StewartPlant

__all__ = [
    'MOTOR_STATES_TOPIC',
    'LEG_STATES_TOPIC',
    'PLATFORM_POSE_TOPIC',
    'SimulationError',
    'SensorNoise',
    'TrackingErrors',
    'SimulationResult',
    'tracking_errors',
    'simulate',
    'write_simulation_bag',
]

MOTOR_STATES_TOPIC = topics.absolute(topics.MOTOR_STATES)
LEG_STATES_TOPIC = topics.absolute(topics.LEG_STATES)
PLATFORM_POSE_TOPIC = topics.absolute(topics.PLATFORM_POSE)


class SimulationError(ValueError):
    """The simulation cannot run or diverged (bad setpoints, gains or parameters); one line."""


@dataclass(frozen=True)
class SensorNoise:
    """
    Gaussian sensor noise (standard deviations) and the seed of its generator.

    ``encoder`` [rad] on the motor angle, ``speed`` [rad/s] on the motor speed, ``torque`` [N m]
    on the logged torque (the drives' current measurement); all >= 0, 0 is exact. The noise is
    drawn once for the whole run from ``numpy.random.default_rng(seed)``, so a seed reproduces
    the run bit for bit.
    """

    encoder: float = 0.0
    speed: float = 0.0
    torque: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ('encoder', 'speed', 'torque'):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f'noise {name} must be a finite number >= 0, got {v!r}')
        if not isinstance(self.seed, (int, np.integer)) or isinstance(self.seed, bool):
            raise ValueError(f'noise seed must be an integer, got {self.seed!r}')

    @classmethod
    def from_text(cls, text: str) -> 'SensorNoise':
        """
        Parse ``encoder=S,speed=S,torque=S,seed=N`` (any subset, any order; the CLI's ``--noise``).

        ``S`` are standard deviations [rad, rad/s, N m], ``N`` an integer; missing keys are 0.
        Raises ValueError naming the bad item, e.g. for ``'encoder=-1'`` or ``'noise=1'``.
        """
        values: dict = {}
        for item in (part.strip() for part in str(text).split(',')):
            if not item:
                continue
            key, sep, value = (x.strip() for x in item.partition('='))
            if not sep or key not in ('encoder', 'speed', 'torque', 'seed') or key in values:
                raise ValueError(
                    f'noise item {item!r}: expected encoder=S, speed=S, torque=S or seed=N, '
                    'each at most once'
                )
            try:
                values[key] = int(value) if key == 'seed' else float(value)
            except ValueError:
                raise ValueError(f'noise item {item!r}: {value!r} is not a number') from None
        return cls(**values)

    def draw(self, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return the (n, 6) encoder, speed and torque noise samples."""
        rng = np.random.default_rng(self.seed)
        sigmas = (self.encoder, self.speed, self.torque)
        return tuple(rng.standard_normal((n, 6)) * s for s in sigmas)


@dataclass(frozen=True)
class TrackingErrors:
    """
    Tracking-error figures of a run (true plant state against the references).

    ``leg_rms``, ``leg_max`` [m]: RMS and largest ``|l_i - l_ref,i|`` over all legs and
    setpoints, ``l_ref`` the model's inverse kinematics of the setpoints. ``position_rms``,
    ``position_max`` [m]: of ``|p_C - p_C,ref|``. ``orientation_rms``, ``orientation_max``
    [rad]: of the angle of ``R_ref^T R``.
    """

    leg_rms: float
    leg_max: float
    position_rms: float
    position_max: float
    orientation_rms: float
    orientation_max: float


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else 0.0


def _max(x: np.ndarray) -> float:
    return float(np.max(np.abs(x))) if x.size else 0.0


def tracking_errors(
    leg_lengths: np.ndarray,
    reference_lengths: np.ndarray,
    position: np.ndarray,
    reference_position: np.ndarray,
    orientation: np.ndarray,
    reference_orientation: np.ndarray,
) -> TrackingErrors:
    """
    Return the :class:`TrackingErrors` of true and reference trajectories.

    ``leg_lengths``, ``reference_lengths`` (N, 6) [m]; ``position``, ``reference_position``
    (N, 3) [m]; ``orientation``, ``reference_orientation`` (N, 4) unit quaternions (x, y, z, w).
    The orientation error is ``2 atan2(|v|, |w|)`` of ``q_ref^-1 q`` (in [0, pi]).
    """
    e_leg = np.asarray(leg_lengths) - np.asarray(reference_lengths)
    e_pos = np.linalg.norm(np.asarray(position) - np.asarray(reference_position), axis=1)
    q = np.asarray(orientation, dtype=float)
    qr = np.asarray(reference_orientation, dtype=float)
    qr = qr / np.linalg.norm(qr, axis=1, keepdims=True)
    # q_rel = conj(qr) * q
    w = qr[:, 3] * q[:, 3] + np.sum(qr[:, :3] * q[:, :3], axis=1)
    v = qr[:, 3:4] * q[:, :3] - q[:, 3:4] * qr[:, :3] - np.cross(qr[:, :3], q[:, :3])
    e_rot = 2.0 * np.arctan2(np.linalg.norm(v, axis=1), np.abs(w))
    return TrackingErrors(
        leg_rms=_rms(e_leg),
        leg_max=_max(e_leg),
        position_rms=_rms(e_pos),
        position_max=_max(e_pos),
        orientation_rms=_rms(e_rot),
        orientation_max=_max(e_rot),
    )


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """
    What :func:`simulate` measured, N setpoints (batch first, legs 1..6 next).

    Logged (as a robot's log, sensor noise included): ``motor_positions`` theta [rad],
    ``motor_velocities`` omega [rad/s], ``motor_torques`` tau [N m] (the applied torque as the
    drive measures it), with the plant's mounting ``s_m``, ``theta_0``; ``leg_lengths``
    ``zero_length + r s_m (theta - theta_0)`` [m], ``leg_rates`` ``s_m r omega`` [m/s],
    ``leg_forces`` ``s_m tau / r`` [N] (the motor torque referred to the leg: the
    rigid-body force ``Gamma`` plus the reflected inertia, friction and screw loss,
    docs/simulation.md); ``platform_position`` (N, 3) [m] and ``platform_orientation`` (N, 4)
    (x, y, z, w), ground truth in R_b.
    Ground truth and references: ``true_leg_lengths`` (N, 6) [m], ``reference_leg_lengths``
    (N, 6) [m] (the model's), ``applied_torques`` (N, 6) [N m] (without noise),
    ``feedforward_torques`` (N, 6) [N m] (the model's ``motor_torques``, zero without
    feedforward), ``closure_gaps`` (N,) [m] the largest S-joint gap at each setpoint.
    ``errors`` the :class:`TrackingErrors`; ``stamps`` (N,) int64 [ns]; ``frame_id``,
    ``joint_names`` (legs), ``motor_names``; ``feedforward``, ``gains``, ``noise``; ``notes`` the
    plant's departures from its parameters; ``plant_steps`` MuJoCo steps; ``wall_time`` [s].
    """

    stamps: np.ndarray
    motor_positions: np.ndarray
    motor_velocities: np.ndarray
    motor_torques: np.ndarray
    leg_lengths: np.ndarray
    leg_rates: np.ndarray
    leg_forces: np.ndarray
    platform_position: np.ndarray
    platform_orientation: np.ndarray
    true_leg_lengths: np.ndarray
    reference_leg_lengths: np.ndarray
    applied_torques: np.ndarray
    feedforward_torques: np.ndarray
    closure_gaps: np.ndarray
    errors: TrackingErrors
    frame_id: str
    joint_names: tuple
    motor_names: tuple
    feedforward: bool
    gains: ServoGains
    noise: SensorNoise
    notes: tuple = ()
    plant_steps: int = 0
    wall_time: float = 0.0

    def __len__(self) -> int:
        return int(self.stamps.shape[0])

    def summary(self) -> str:
        """Return the figures ``stewart-dynamics simulate`` prints (a few lines of text)."""
        e = self.errors
        kp, kd = self.gains.kp_array, self.gains.kd_array
        gains = (
            f'kp {kp[0]:.4g} N m/rad, kd {kd[0]:.4g} N m s/rad'
            if np.all(kp == kp[0]) and np.all(kd == kd[0])
            else f'kp {kp.tolist()} N m/rad, kd {kd.tolist()} N m s/rad'
        )
        lines = [
            f'simulate: {len(self)} setpoints, '
            f'{"PD + feedforward" if self.feedforward else "PD alone (no feedforward)"}, '
            f'{gains}; {self.plant_steps} plant steps in {self.wall_time:.2f} s',
            f'  leg length error     RMS {e.leg_rms * 1e6:10.3f} um   '
            f'max {e.leg_max * 1e6:10.3f} um',
            f'  platform position    RMS {e.position_rms * 1e6:10.3f} um   '
            f'max {e.position_max * 1e6:10.3f} um',
            f'  platform orientation RMS {e.orientation_rms * 1e3:10.4f} mrad '
            f'max {e.orientation_max * 1e3:10.4f} mrad',
            f'  S-joint closure gap  max {_max(self.closure_gaps) * 1e9:10.3f} nm',
        ]
        lines += [f'  plant: {n}' for n in self.notes]
        return '\n'.join(lines)


def _check_setpoints(setpoints: SetpointBatch) -> None:
    if not isinstance(setpoints, SetpointBatch):
        raise TypeError('setpoints must be a SetpointBatch')
    n = len(setpoints)
    if n < 2:
        raise SimulationError(f'a simulation needs at least two setpoints, got {n}')
    steps = np.diff(setpoints.stamps)
    if not (steps > 0).all():
        k = int(np.flatnonzero(~(steps > 0))[0]) + 1
        raise SimulationError(
            f'setpoint {k} (stamp {int(setpoints.stamps[k])} ns) is not later than the one '
            'before: the stamps must increase strictly'
        )
    finite = np.isfinite(setpoints.values).all(axis=1)
    if not finite.all():
        k = int(np.flatnonzero(~finite)[0])
        raise SimulationError(
            f'setpoint {k} (stamp {int(setpoints.stamps[k])} ns) has a non-finite value'
        )


def simulate(
    setpoints: SetpointBatch,
    model_params: PlatformParameters,
    plant_params: PlatformParameters | None = None,
    *,
    kp: float | Sequence[float] | None = None,
    kd: float | Sequence[float] | None = None,
    feedforward: bool = True,
    noise: SensorNoise | None = None,
    options: PlantOptions | None = None,
    torque_limit: float | None = None,
    backend: str = 'auto',
    start_at_rest: bool = False,
) -> SimulationResult:
    """
    Run the setpoints through the model's feedforward, six CSP drives and the MuJoCo plant.

    ``setpoints``: N >= 2 setpoints with strictly increasing stamps (R_b, SI units);
    ``model_params``: what the feedforward uses; ``plant_params``: the machine (default: the same
    parameters). ``kp`` [N m/rad], ``kd`` [N m s/rad] at the motor, a scalar or six values; a
    gain not given is that of :func:`~stewart_dynamics.simulation.drives.default_gains` of
    the model (20 Hz, critically damped). ``feedforward=False``: ``tau_ff = 0`` (PD alone, same
    gains). ``noise``: :class:`SensorNoise` (default none). ``options``:
    :class:`~stewart_dynamics.simulation.plant.PlantOptions` (step, solver).
    ``torque_limit`` [N m]: saturate the drives. ``backend``: the core's backend.
    ``start_at_rest``: start the plant at the first setpoint's pose with zero twist (as
    ``stewart_sim_node`` starts) instead of the first setpoint's twist.

    Returns a :class:`SimulationResult`. Raises :class:`SimulationError` (a ValueError) for fewer
    than two setpoints, stamps that do not increase, non-finite values, a setpoint the model
    refuses (its message names it), a start pose the plant cannot take, or a run that diverges
    (too high gains); ValueError for negative or non-finite gains or noise.
    """
    t_start = time.perf_counter()
    _check_setpoints(setpoints)
    plant_params = model_params if plant_params is None else plant_params
    gains = resolve_gains(model_params, kp, kd)
    noise = noise or SensorNoise()
    try:
        ff = PlatformModel(model_params, backend=backend).inverse_dynamics(
            *setpoints.model_inputs()
        )
    except ValueError as exc:
        raise SimulationError(f'the model refuses the setpoints: {exc}') from None
    n = len(setpoints)
    tau_ff = ff.motor_torques if feedforward else np.zeros((n, 6))
    plant = StewartPlant(plant_params, options or PlantOptions())
    x = setpoints.values
    try:
        twist = np.zeros(6) if start_at_rest else x[0, 7:13]
        plant.set_state(x[0, 0:3], x[0, 3:7], twist[0:3], twist[3:6])
    except ValueError as exc:
        raise SimulationError(f'the plant cannot start at the first setpoint: {exc}') from None
    servo = CspServo(gains, feedforward=feedforward, torque_limit=torque_limit)
    enc_noise, speed_noise, torque_noise = noise.draw(n)
    times = setpoints.times

    theta = np.empty((n, 6))
    omega = np.empty((n, 6))
    tau = np.empty((n, 6))
    l_true = np.empty((n, 6))
    pos = np.empty((n, 3))
    quat = np.empty((n, 4))
    gaps = np.empty(n)
    steps = 0
    with quiet_mujoco():
        for k in range(n):
            state = plant.read()
            l_true[k] = state.leg_lengths
            pos[k] = state.position
            quat[k] = state.orientation
            gaps[k] = plant.closure_gaps().max()
            theta[k] = state.motor_positions + enc_noise[k]
            omega[k] = state.motor_velocities + speed_noise[k]
            tau[k] = servo.update(
                ff.motor_positions[k], ff.motor_velocities[k], tau_ff[k], theta[k], omega[k]
            )
            if k == n - 1:
                break
            plant.apply_motor_torques(tau[k])
            try:
                steps += plant.advance(times[k + 1] - times[k])
            except FloatingPointError as exc:
                raise SimulationError(str(exc)) from None
    tau_meas = tau + torque_noise
    leg_lengths, leg_rates, leg_forces = plant.leg_motion(theta, omega, tau_meas)
    errors = tracking_errors(
        l_true, ff.lengths, pos, setpoints.position, quat, setpoints.orientation
    )
    return SimulationResult(
        stamps=setpoints.stamps.copy(),
        motor_positions=theta,
        motor_velocities=omega,
        motor_torques=tau_meas,
        leg_lengths=leg_lengths,
        leg_rates=leg_rates,
        leg_forces=leg_forces,
        platform_position=pos,
        platform_orientation=quat,
        true_leg_lengths=l_true,
        reference_leg_lengths=np.asarray(ff.lengths).copy(),
        applied_torques=tau,
        feedforward_torques=np.asarray(tau_ff).copy(),
        closure_gaps=gaps,
        errors=errors,
        frame_id=setpoints.frame_id or model_params.base_frame,
        joint_names=tuple(plant_params.joint_names),
        motor_names=tuple(plant_params.actuator_joint_names),
        feedforward=bool(feedforward),
        gains=gains,
        noise=noise,
        notes=tuple(plant.notes),
        plant_steps=steps,
        wall_time=time.perf_counter() - t_start,
    )


def write_simulation_bag(path: str | os.PathLike, result: SimulationResult) -> Path:
    """
    Write the log of a run as a rosbag2 bag (directory, or a bare ``.mcap``); return its path.

    One message per setpoint and topic, header stamp = log time = the setpoint stamp, frame id
    ``result.frame_id``: ``/motors/joint_states`` (name = ``motor_names``, position theta [rad],
    velocity omega [rad/s], effort tau [N m]), ``/legs/joint_states`` (name = ``joint_names``,
    position l [m], velocity dl/dt [m/s], effort the motor torque referred to the leg
    s_m tau / r [N],
    not the leg force Gamma) and
    ``/platform/pose`` (the true pose of R_p in R_b). Atomic (``bags.BagWriter``): nothing is
    left at ``path`` on error.
    """
    from stewart_dynamics import bags

    types = {
        MOTOR_STATES_TOPIC: topics.JOINT_STATE.type,
        LEG_STATES_TOPIC: topics.JOINT_STATE.type,
        PLATFORM_POSE_TOPIC: topics.POSE.type,
    }
    motors, legs = list(result.motor_names), list(result.joint_names)
    with bags.BagWriter(path, types) as w:
        for k in range(len(result)):
            s = int(result.stamps[k])
            header = {'stamp': bags.time_dict(s), 'frame_id': result.frame_id}
            w.write(MOTOR_STATES_TOPIC, s, {
                'header': header, 'name': motors,
                'position': result.motor_positions[k].tolist(),
                'velocity': result.motor_velocities[k].tolist(),
                'effort': result.motor_torques[k].tolist(),
            })
            w.write(LEG_STATES_TOPIC, s, {
                'header': header, 'name': legs,
                'position': result.leg_lengths[k].tolist(),
                'velocity': result.leg_rates[k].tolist(),
                'effort': result.leg_forces[k].tolist(),
            })
            p, q = result.platform_position[k], result.platform_orientation[k]
            w.write(PLATFORM_POSE_TOPIC, s, {
                'header': header,
                'pose': {
                    'position': {'x': p[0], 'y': p[1], 'z': p[2]},
                    'orientation': {'x': q[0], 'y': q[1], 'z': q[2], 'w': q[3]},
                },
            })
    return w.path

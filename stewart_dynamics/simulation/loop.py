"""
The plant and its six drives, one control cycle at a time: what ``stewart_sim_node`` runs.

:class:`DriveLoop` holds a :class:`~stewart_dynamics.simulation.plant.StewartPlant`, the
:class:`~stewart_dynamics.simulation.drives.CspServo` and the last motor reference received
(``motors/feedforward``: theta_ref [rad], omega_ref [rad/s], tau_ff [N m] per motor). A cycle is
the sequence :func:`~stewart_dynamics.simulation.simulate.simulate` runs at each setpoint:
:meth:`DriveLoop.advance` (the plant moves under the held torque), then :meth:`DriveLoop.control`
(read the motors, compute ``tau = tau_ff + kp (theta_ref - theta) + kd (omega_ref - omega)``,
apply and hold it). Fed with the setpoints' feedforward at their stamps, it reproduces
``simulate`` (tested). Before the first reference the drives hold the start angles (PD alone).
"""

from __future__ import annotations

from typing import Optional, Sequence, Tuple

import numpy as np

from stewart_dynamics.model.parameters import PlatformParameters
from stewart_dynamics.simulation.drives import CspServo, ServoGains
from stewart_dynamics.simulation.plant import (
    PlantOptions,
    PlantState,
    quiet_mujoco,
    StewartPlant,
)

__all__ = ['DriveLoop']


class DriveLoop:
    """
    A plant started at rest at a pose, driven by six CSP drives from the latest reference.

    ``params``: the plant's parameters; ``gains``: the drives' (at the motor); ``feedforward``:
    False drops ``tau_ff``; ``position`` (3,) [m] and ``orientation`` (4,) (x, y, z, w) of R_p in
    R_b: the start pose, at rest. Raises ValueError for a start pose the plant cannot take.
    """

    def __init__(
        self,
        params: PlatformParameters,
        gains: ServoGains,
        position: Sequence[float],
        orientation: Sequence[float],
        *,
        feedforward: bool = True,
        torque_limit: Optional[float] = None,
        options: Optional[PlantOptions] = None,
    ):
        self.params = params
        self.plant = StewartPlant(params, options or PlantOptions())
        self.plant.set_state(np.asarray(position, float), np.asarray(orientation, float),
                             np.zeros(3), np.zeros(3))
        self.servo = CspServo(gains, feedforward=feedforward, torque_limit=torque_limit)
        start = self.plant.read()
        self.reference: Tuple[np.ndarray, np.ndarray, np.ndarray] = (
            start.motor_positions.copy(), np.zeros(6), np.zeros(6)
        )
        self.steps = 0

    def start_at(self, theta, omega) -> None:
        """
        Put the plant in the state of motor angles ``theta`` (6,) [rad], speeds ``omega`` [rad/s].

        Leg lengths ``l = zero_length + r s_m (theta - theta_0)`` (the plant's mounting); the pose
        by the forward kinematics of the plant's geometry (Newton from the current pose, exact to
        1e-12 m of leg length); the twist from ``dl/dt = s_m r omega = J_inv [omega_p; v_C]``
        (eq. 9) at that pose. What ``simulate``
        does at the first setpoint, here from a motor command. Raises ValueError where the forward
        kinematics does not converge or the pose is singular.
        """
        from stewart_dynamics.model import kinematics
        from stewart_dynamics.model.model import PlatformModel

        plant = self.plant
        lengths, rates, _ = plant.leg_motion(
            np.asarray(theta, dtype=float).reshape(1, 6), np.asarray(omega, dtype=float), 0.0
        )
        now = plant.read()
        p, q = PlatformModel(self.params, backend='numpy').forward_kinematics(
            lengths, now.position[None], now.orientation[None]
        )
        R = kinematics.quaternion_to_rotation(q)
        r_b, _, n = kinematics.inverse_kinematics(
            self.params.base_anchors, self.params.platform_anchors, p, R
        )
        J_inv = kinematics.inverse_jacobian(r_b, n)[0]
        twist = np.linalg.solve(J_inv, rates.reshape(6))
        plant.set_state(p[0], q[0], twist[3:], twist[:3])

    def set_reference(self, theta_ref, omega_ref, tau_ff) -> None:
        """Hold a new motor reference (6,) each: [rad], [rad/s], [N m] (``motors/feedforward``)."""
        ref = tuple(
            np.asarray(v, dtype=float).reshape(6).copy() for v in (theta_ref, omega_ref, tau_ff)
        )
        if not all(np.isfinite(v).all() for v in ref):
            raise ValueError('the motor reference must be finite')
        self.reference = ref

    def advance(self, duration: float) -> None:
        """Step the plant by ``duration`` [s] under the held torque (raises FloatingPointError)."""
        with quiet_mujoco():
            self.steps += self.plant.advance(duration)

    def control(self) -> Tuple[PlantState, np.ndarray]:
        """Read the plant, compute, apply and hold the torque; return (state, tau (6,) [N m])."""
        state = self.plant.read()
        tau = self.servo.update(*self.reference[:2], self.reference[2],
                                state.motor_positions, state.motor_velocities)
        self.plant.apply_motor_torques(tau)
        return state, np.array(tau, dtype=float)

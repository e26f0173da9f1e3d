"""
The plant and its six drives, one control cycle at a time: what ``stewart_sim_node`` runs.

:class:`DriveLoop` holds a :class:`~stewart_dynamics.tools.simulation.plant.StewartPlant`, the
:class:`~stewart_dynamics.tools.simulation.drives.CspServo` and the last motor reference received
(``motors/feedforward``: theta_ref [rad], omega_ref [rad/s], tau_ff [N m] per motor). A cycle is
the sequence :func:`~stewart_dynamics.tools.simulation.simulate.simulate` runs at each setpoint:
:meth:`DriveLoop.advance` (the plant moves under the held torque), then :meth:`DriveLoop.control`
(read the motors, compute ``tau = tau_ff + kp (theta_ref - theta) + kd (omega_ref - omega)``,
apply and hold it). Fed with the setpoints' feedforward at their stamps, it reproduces
``simulate`` (tested). Before the first reference the drives hold the start angles (PD alone).
"""

from __future__ import annotations

from typing import Optional, Sequence, Tuple

import numpy as np

from stewart_dynamics.core.parameters import PlatformParameters
from stewart_dynamics.tools.simulation.drives import CspServo, ServoGains
from stewart_dynamics.tools.simulation.plant import (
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

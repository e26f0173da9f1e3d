"""
A fast test motion with rotation: the paper's figure-of-eight, plus an oscillating orientation.

The section 8 trajectory (:func:`stewart_dynamics.trajectories.paper.paper_trajectory`) keeps the
orientation constant, so the platform inertia never enters. This one rotates too. With
``theta(t) = 2 pi s(t / T)`` and the quintic ``s`` of the paper trajectory:

    p_C(t) = home + [a_x sin(theta), a_y sin(2 theta), a_z (1 - cos(theta)) / 2]
    [phi, vartheta, psi](t) = angles_deg + [d_x sin(theta), d_y sin(2 theta), d_z sin(theta)]
    R(t) = Rx(phi) Ry(vartheta) Rz(psi)                      (Bryan angles, eq. 46)

with the analytic derivatives: ``omega = phi' e_x + vartheta' Rx e_y + psi' Rx Ry e_z`` in R_b
(eq. 51) and ``alpha = d omega / dt``, both from
:func:`~stewart_dynamics.model.kinematics.bryan_angular_motion`. The motion starts and ends at
rest at ``home`` with the paper's orientation.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from stewart_dynamics.feedforward.setpoints import SetpointBatch
from stewart_dynamics.model.kinematics import bryan_angular_motion, bryan_quaternions
from stewart_dynamics.trajectories.paper import (
    DEFAULT_AMPLITUDE,
    DEFAULT_START_NS,
    HOME_POSITION,
    PAPER_ANGLES_DEG,
    quintic,
    step_count,
)

__all__ = ['DEFAULT_ANGLE_AMPLITUDE_DEG', 'rotating_trajectory']

#: Amplitudes (d_x, d_y, d_z) of the orientation oscillation [deg].
DEFAULT_ANGLE_AMPLITUDE_DEG = (8.0, 6.0, 10.0)


def rotating_trajectory(
    rate_hz: float = 1000.0,
    duration_s: float = 3.0,
    *,
    amplitude: Sequence[float] = DEFAULT_AMPLITUDE,
    angle_amplitude_deg: Sequence[float] = DEFAULT_ANGLE_AMPLITUDE_DEG,
    home: Sequence[float] = HOME_POSITION,
    angles_deg: Sequence[float] = PAPER_ANGLES_DEG,
    start_ns: int = DEFAULT_START_NS,
    frame_id: str = 'stewart_base',
) -> SetpointBatch:
    """
    Return the rotating figure-of-eight of the module docstring as a :class:`SetpointBatch`.

    Setpoint k is at ``start_ns + round(k 1e9 / rate_hz)`` [ns], k = 0..round(duration_s
    rate_hz) (both ends included, at rest). ``amplitude`` [m], ``angle_amplitude_deg`` and
    ``angles_deg`` [deg]; values in R_b, SI units. With the defaults (3 s) the peaks are 0.28 m/s,
    1.8 m/s^2, 1.26 rad/s and 6.8 rad/s^2; with the default geometry and drive, leg accelerations
    reach 2.6 m/s^2 and the motors 5000 rpm and 0.35 N m (2 s: 5.9 m/s^2, 7500 rpm, 0.80 N m).
    """
    n_steps = step_count(rate_hz, duration_s)
    k = np.arange(n_steps + 1, dtype=np.int64)
    offsets = np.rint(k * (1e9 / rate_hz)).astype(np.int64)
    T = n_steps / rate_hz
    t = offsets.astype(float) / 1e9
    s, ds, dds = quintic(t / T)
    th = 2.0 * math.pi * s
    dth = 2.0 * math.pi * ds / T
    ddth = 2.0 * math.pi * dds / (T * T)

    ax, ay, az = (float(a) for a in amplitude)
    p = np.stack([ax * np.sin(th), ay * np.sin(2 * th), az * (1 - np.cos(th)) / 2], axis=1)
    p1 = np.stack([ax * np.cos(th), 2 * ay * np.cos(2 * th), az * np.sin(th) / 2], axis=1)
    p2 = np.stack([-ax * np.sin(th), -4 * ay * np.sin(2 * th), az * np.cos(th) / 2], axis=1)
    position = np.asarray(home, dtype=float)[None, :] + p
    velocity = p1 * dth[:, None]
    acceleration = p2 * (dth**2)[:, None] + p1 * ddth[:, None]

    dx, dy, dz = (math.radians(float(a)) for a in angle_amplitude_deg)
    a0 = [math.radians(float(a)) for a in angles_deg]
    ang = np.stack([dx * np.sin(th), dy * np.sin(2 * th), dz * np.sin(th)], axis=1) + a0
    ang1 = np.stack([dx * np.cos(th), 2 * dy * np.cos(2 * th), dz * np.cos(th)], axis=1)
    ang2 = np.stack([-dx * np.sin(th), -4 * dy * np.sin(2 * th), -dz * np.sin(th)], axis=1)
    rate = ang1 * dth[:, None]  # d/dt [phi, vartheta, psi]
    rate2 = ang2 * (dth**2)[:, None] + ang1 * ddth[:, None]
    omega, alpha = bryan_angular_motion(ang, rate, rate2)
    q = bryan_quaternions(ang[:, 0], ang[:, 1], ang[:, 2])
    return SetpointBatch.from_vectors(
        np.int64(start_ns) + offsets, position, q, velocity, omega, acceleration, alpha,
        frame_id=frame_id,
    )

"""
The actuator sizing report: per-leg and per-motor figures of a run of the feedforward (pure NumPy).

Leg figures (:func:`sizing_report`): the model's (N, 6) leg lengths l_i [m], rates dl_i/dt [m/s]
and forces Gamma_i [N], legs 1..6 in column order (as published on ``legs/feedforward``). Motor
figures (:func:`motor_sizing_report`): the drive model's (N, 6) motor speeds omega_m [rad/s],
torques tau_m [N m] and currents i_m [A] (``motors/feedforward``, docs/drive.md) and the passive
joint angles [rad] with their limits (``joint_limits.*``); motor i drives leg i. Both come from the
same published rows (the core's :class:`~stewart_dynamics.core.model.InverseDynamicsResult`
fields); :func:`sizing_json` gives both as plain JSON-able data for scripts.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
import math
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from stewart_dynamics.feedforward.checks import OutputLimits

__all__ = [
    'LegSizing',
    'sizing_report',
    'SIZING_HEADER',
    'sizing_table',
    'MotorSizing',
    'motor_sizing_report',
    'MOTOR_SIZING_HEADER',
    'motor_sizing_table',
    'sizing_json',
]

#: [rad/s] -> [rpm]
RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)

#: Header line of :func:`sizing_table` (column units in brackets).
SIZING_HEADER = (
    'leg  length min..max [m]  peak |F| [N]  RMS F [N]  peak |F*dl/dt| [W]  peak |dl/dt| [m/s]'
)


@dataclass(frozen=True)
class LegSizing:
    """
    The sizing figures of one leg (``leg`` = 1..6) over a run.

    Length range ``length_min``..``length_max`` [m], ``peak_force`` max |Gamma_i| [N],
    ``rms_force`` RMS Gamma_i [N], ``peak_power`` max |Gamma_i dl_i/dt| [W] and ``peak_rate``
    max |dl_i/dt| [m/s].
    """

    leg: int
    length_min: float
    length_max: float
    peak_force: float
    rms_force: float
    peak_power: float
    peak_rate: float


def sizing_report(lengths: np.ndarray, rates: np.ndarray, forces: np.ndarray) -> List[LegSizing]:
    """Return the six :class:`LegSizing` of (N, 6) lengths, rates and forces ([] for N = 0)."""
    lengths, rates, forces = (
        np.asarray(x, dtype=float).reshape(-1, 6) for x in (lengths, rates, forces)
    )
    if lengths.shape[0] == 0:
        return []
    power = np.abs(forces * rates)
    return [
        LegSizing(
            i + 1,
            float(lengths[:, i].min()),
            float(lengths[:, i].max()),
            float(np.abs(forces[:, i]).max()),
            float(np.sqrt(np.mean(forces[:, i] ** 2))),
            float(power[:, i].max()),
            float(np.abs(rates[:, i]).max()),
        )
        for i in range(6)
    ]


def sizing_table(sizing: List[LegSizing], indent: str = '  ') -> List[str]:
    """Return the lines of the sizing table: the header, one row per leg ([] if none)."""
    if not sizing:
        return []
    lines = [indent + SIZING_HEADER]
    for s in sizing:
        lines.append(
            f'{indent}{s.leg:>3}  {s.length_min:8.4f}..{s.length_max:<8.4f}  '
            f'{s.peak_force:12.3f}  {s.rms_force:9.3f}  {s.peak_power:18.4f}  '
            f'{s.peak_rate:18.4f}'
        )
    return lines


#: Header line of :func:`motor_sizing_table` (column units in brackets; margins = limit - largest
#: angle, negative beyond the limit).
MOTOR_SIZING_HEADER = (
    'motor  peak |tau| [N m]  RMS tau [N m]  peak speed [rpm]  peak |i| [A]  '
    'peak |tau*omega| [W]  U margin [deg]  S margin [deg]'
)


@dataclass(frozen=True)
class MotorSizing:
    """
    The sizing figures of one motor (``motor`` = 1..6, ``name``; motor i drives leg i) over a run.

    ``peak_torque`` max |tau_m| [N m], ``rms_torque`` RMS tau_m [N m], ``peak_speed`` max
    |omega_m| [rad/s] and ``peak_speed_rpm`` [rpm], ``peak_current`` max |i_m| [A],
    ``peak_power`` max |tau_m omega_m| (mechanical power at the motor shaft) [W]; the largest base
    (U) and platform (S) joint angles of leg i ``base_angle_max``, ``platform_angle_max`` [rad]
    and the smallest margins to their limits ``base_margin`` = base_max_angle - base_angle_max,
    ``platform_margin`` [rad] (negative: beyond the limit).
    """

    motor: int
    name: str
    peak_torque: float
    rms_torque: float
    peak_speed: float
    peak_speed_rpm: float
    peak_current: float
    peak_power: float
    base_angle_max: float
    platform_angle_max: float
    base_margin: float
    platform_margin: float


def motor_sizing_report(
    motor_velocities: np.ndarray,
    motor_torques: np.ndarray,
    motor_currents: np.ndarray,
    base_joint_angles: np.ndarray,
    platform_joint_angles: np.ndarray,
    limits: OutputLimits,
    names: Optional[Sequence[str]] = None,
) -> List[MotorSizing]:
    """
    Return the six :class:`MotorSizing` of (N, 6) motor arrays and joint angles ([] for N = 0).

    Inputs: omega_m [rad/s], tau_m [N m], i_m [A], base (U) and platform (S) joint angles [rad],
    motors / legs 1..6 in column order; ``limits``: the output checks' limits (their
    ``base_max_angle``, ``platform_max_angle`` [rad]); ``names``: the motor names
    (``actuator.joint_names``; default ``motor_1``..``motor_6``).
    """
    omega, tau, current, base, platform = (
        np.asarray(x, dtype=float).reshape(-1, 6)
        for x in (motor_velocities, motor_torques, motor_currents, base_joint_angles,
                  platform_joint_angles)
    )
    if omega.shape[0] == 0:
        return []
    names = list(names) if names is not None else [f'motor_{i}' for i in range(1, 7)]
    power = np.abs(tau * omega)
    out = []
    for i in range(6):
        speed = float(np.abs(omega[:, i]).max())
        b, p = float(base[:, i].max()), float(platform[:, i].max())
        out.append(
            MotorSizing(
                i + 1,
                names[i],
                float(np.abs(tau[:, i]).max()),
                float(np.sqrt(np.mean(tau[:, i] ** 2))),
                speed,
                speed * RPM_PER_RAD_S,
                float(np.abs(current[:, i]).max()),
                float(power[:, i].max()),
                b,
                p,
                limits.base_max_angle - b,
                limits.platform_max_angle - p,
            )
        )
    return out


def motor_sizing_table(sizing: List[MotorSizing], indent: str = '  ') -> List[str]:
    """Return the lines of the motor sizing table: the header, one row per motor ([] if none)."""
    if not sizing:
        return []
    lines = [indent + MOTOR_SIZING_HEADER]
    for s in sizing:
        lines.append(
            f'{indent}{s.motor:>5}  {s.peak_torque:16.4f}  {s.rms_torque:13.4f}  '
            f'{s.peak_speed_rpm:16.1f}  {s.peak_current:12.3f}  {s.peak_power:20.3f}  '
            f'{math.degrees(s.base_margin):14.2f}  {math.degrees(s.platform_margin):14.2f}'
        )
    return lines


def sizing_json(
    legs: List[LegSizing], motors: List[MotorSizing], limits: OutputLimits
) -> Dict[str, Any]:
    """
    Return the sizing report as JSON-able data (``json.dumps`` it): SI units, angles in rad.

    ``{'legs': [LegSizing fields per leg], 'motors': [MotorSizing fields per motor],
    'joint_limits': {'base_max_angle': rad, 'platform_max_angle': rad}, 'units': {field: unit}}``.
    """
    return {
        'legs': [asdict(s) for s in legs],
        'motors': [asdict(s) for s in motors],
        'joint_limits': {
            'base_max_angle': limits.base_max_angle,
            'platform_max_angle': limits.platform_max_angle,
        },
        'units': dict(_UNITS),
    }


_UNITS = (
    ('length_min', 'm'),
    ('length_max', 'm'),
    ('peak_force', 'N'),
    ('rms_force', 'N'),
    ('peak_power', 'W'),
    ('peak_rate', 'm/s'),
    ('peak_torque', 'N m'),
    ('rms_torque', 'N m'),
    ('peak_speed', 'rad/s'),
    ('peak_speed_rpm', 'rpm'),
    ('peak_current', 'A'),
    ('base_angle_max', 'rad'),
    ('platform_angle_max', 'rad'),
    ('base_margin', 'rad'),
    ('platform_margin', 'rad'),
    ('base_max_angle', 'rad'),
    ('platform_max_angle', 'rad'),
)

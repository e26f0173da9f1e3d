"""
The actuator sizing report: per-leg figures of a run of the feedforward (pure NumPy).

Inputs are the model's (N, 6) leg lengths l_i [m], rates dl_i/dt [m/s] and forces Gamma_i [N],
legs 1..6 in column order (as published on ``legs/feedforward``).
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
    'SizingAccumulator',
    'SIZING_HEADER',
    'sizing_table',
    'MotorSizing',
    'MotorSizingAccumulator',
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


class SizingAccumulator:
    """
    The figures of :func:`sizing_report`, accumulated block by block in constant memory.

    :meth:`add` takes (N, 6) lengths, rates and forces of the next setpoints; :meth:`report`
    returns the six :class:`LegSizing` of everything added (the RMS from the running sum of
    squares, equal to :func:`sizing_report` on all rows to rounding).
    """

    def __init__(self) -> None:
        self.n = 0
        self._lo = np.full(6, np.inf)
        self._hi = np.full(6, -np.inf)
        self._peak_force = np.zeros(6)
        self._sum_sq = np.zeros(6)
        self._peak_power = np.zeros(6)
        self._peak_rate = np.zeros(6)

    def add(self, lengths: np.ndarray, rates: np.ndarray, forces: np.ndarray) -> None:
        """Add (N, 6) lengths [m], rates [m/s] and forces [N] (legs 1..6 in column order)."""
        lengths, rates, forces = (
            np.asarray(x, dtype=float).reshape(-1, 6) for x in (lengths, rates, forces)
        )
        if lengths.shape[0] == 0:
            return
        self.n += lengths.shape[0]
        self._lo = np.minimum(self._lo, lengths.min(axis=0))
        self._hi = np.maximum(self._hi, lengths.max(axis=0))
        self._peak_force = np.maximum(self._peak_force, np.abs(forces).max(axis=0))
        self._sum_sq += (forces**2).sum(axis=0)
        self._peak_power = np.maximum(self._peak_power, np.abs(forces * rates).max(axis=0))
        self._peak_rate = np.maximum(self._peak_rate, np.abs(rates).max(axis=0))

    def report(self) -> List[LegSizing]:
        """Return the six :class:`LegSizing` of what was added ([] when nothing was)."""
        if self.n == 0:
            return []
        rms = np.sqrt(self._sum_sq / self.n)
        return [
            LegSizing(
                i + 1,
                float(self._lo[i]),
                float(self._hi[i]),
                float(self._peak_force[i]),
                float(rms[i]),
                float(self._peak_power[i]),
                float(self._peak_rate[i]),
            )
            for i in range(6)
        ]


def sizing_table(sizing: List[LegSizing], indent: str = '  ') -> List[str]:
    """Return the lines of the sizing table: the header, one row per leg ([] if none)."""
    rows = (
        f'{s.leg:>3}  {s.length_min:8.4f}..{s.length_max:<8.4f}  {s.peak_force:12.3f}  '
        f'{s.rms_force:9.3f}  {s.peak_power:18.4f}  {s.peak_rate:18.4f}'
        for s in sizing
    )
    return _table(SIZING_HEADER, rows, indent)


def _table(header: str, rows, indent: str) -> List[str]:
    """Return ``header`` and the ``rows`` (strings), each after ``indent``; [] if no row."""
    lines = [indent + row for row in rows]
    return [indent + header] + lines if lines else []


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


class MotorSizingAccumulator:
    """
    The figures of :func:`motor_sizing_report`, accumulated block by block in constant memory.

    :meth:`add` takes the (N, 6) omega_m [rad/s], tau_m [N m], i_m [A] and the base (U) and
    platform (S) joint angles [rad] of the next setpoints; :meth:`report` returns the six
    :class:`MotorSizing` of everything added (the RMS from the running sum of squares).
    """

    def __init__(self) -> None:
        self.n = 0
        self._peak_torque = np.zeros(6)
        self._sum_sq = np.zeros(6)
        self._peak_speed = np.zeros(6)
        self._peak_current = np.zeros(6)
        self._peak_power = np.zeros(6)
        self._base = np.full(6, -np.inf)
        self._platform = np.full(6, -np.inf)

    def add(
        self,
        motor_velocities: np.ndarray,
        motor_torques: np.ndarray,
        motor_currents: np.ndarray,
        base_joint_angles: np.ndarray,
        platform_joint_angles: np.ndarray,
    ) -> None:
        """Add (N, 6) motor speeds, torques, currents and joint angles (motors 1..6 by column)."""
        omega, tau, current, base, platform = (
            np.asarray(x, dtype=float).reshape(-1, 6)
            for x in (motor_velocities, motor_torques, motor_currents, base_joint_angles,
                      platform_joint_angles)
        )
        if omega.shape[0] == 0:
            return
        self.n += omega.shape[0]
        self._peak_torque = np.maximum(self._peak_torque, np.abs(tau).max(axis=0))
        self._sum_sq += (tau**2).sum(axis=0)
        self._peak_speed = np.maximum(self._peak_speed, np.abs(omega).max(axis=0))
        self._peak_current = np.maximum(self._peak_current, np.abs(current).max(axis=0))
        self._peak_power = np.maximum(self._peak_power, np.abs(tau * omega).max(axis=0))
        self._base = np.maximum(self._base, base.max(axis=0))
        self._platform = np.maximum(self._platform, platform.max(axis=0))

    def report(
        self, limits: OutputLimits, names: Optional[Sequence[str]] = None
    ) -> List[MotorSizing]:
        """
        Return the six :class:`MotorSizing` of what was added ([] when nothing was).

        ``limits``: the output checks' limits (their ``base_max_angle``, ``platform_max_angle``
        [rad]); ``names``: the motor names (``actuator.joint_names``; default motor_1..motor_6).
        """
        if self.n == 0:
            return []
        names = list(names) if names is not None else [f'motor_{i}' for i in range(1, 7)]
        rms = np.sqrt(self._sum_sq / self.n)
        return [
            MotorSizing(
                i + 1,
                names[i],
                float(self._peak_torque[i]),
                float(rms[i]),
                float(self._peak_speed[i]),
                float(self._peak_speed[i]) * RPM_PER_RAD_S,
                float(self._peak_current[i]),
                float(self._peak_power[i]),
                float(self._base[i]),
                float(self._platform[i]),
                limits.base_max_angle - float(self._base[i]),
                limits.platform_max_angle - float(self._platform[i]),
            )
            for i in range(6)
        ]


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
    motors / legs 1..6 in column order; ``limits`` and ``names`` as in
    :meth:`MotorSizingAccumulator.report`.
    """
    acc = MotorSizingAccumulator()
    acc.add(motor_velocities, motor_torques, motor_currents, base_joint_angles,
            platform_joint_angles)
    return acc.report(limits, names)


def motor_sizing_table(sizing: List[MotorSizing], indent: str = '  ') -> List[str]:
    """Return the lines of the motor sizing table: the header, one row per motor ([] if none)."""
    rows = (
        f'{s.motor:>5}  {s.peak_torque:16.4f}  {s.rms_torque:13.4f}  {s.peak_speed_rpm:16.1f}  '
        f'{s.peak_current:12.3f}  {s.peak_power:20.3f}  {math.degrees(s.base_margin):14.2f}  '
        f'{math.degrees(s.platform_margin):14.2f}'
        for s in sizing
    )
    return _table(MOTOR_SIZING_HEADER, rows, indent)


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

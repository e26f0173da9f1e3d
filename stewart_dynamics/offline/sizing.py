"""
The actuator sizing report: per-leg figures of a run of the feedforward (pure NumPy).

Inputs are the model's (N, 6) leg lengths l_i [m], rates dl_i/dt [m/s] and forces Gamma_i [N],
legs 1..6 in column order (as published on ``legs/feedforward``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
import math
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from stewart_dynamics.feedforward.checks import OutputLimits

__all__ = [
    'LegSizing',
    'sizing_report',
    'SizingAccumulator',
    'WorstCases',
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


class WorstCases:
    """
    The extremes of named (N, 6) quantities, each with the bag and the stamp where it happened.

    ``senses`` maps a name to ``'max'`` or ``'min'``; columns are legs (or motors) 1..6. For each
    name and column it keeps the extreme ``value``, the ``stamp`` [ns] of the setpoint (row)
    where it happened and the ``bag`` it came from (an index, 0 for one replay). Among equal values
    the smallest (bag, stamp) is kept: within one bag the first in stamp order, as ``argmax``
    finds it. :meth:`merge` is therefore exact, commutative and associative: the extremes of a
    fleet do not depend on the order its bags are merged in.
    """

    def __init__(self, senses: Dict[str, str]):
        self.senses = dict(senses)
        self.value = {
            k: np.full(6, -np.inf if s == 'max' else np.inf) for k, s in self.senses.items()
        }
        self.stamp = {k: np.zeros(6, dtype=np.int64) for k in self.senses}
        self.bag = {k: np.zeros(6, dtype=np.int64) for k in self.senses}

    def add(self, name: str, x: np.ndarray, stamps: np.ndarray, bag: int = 0) -> None:
        """Take the extreme of (N, 6) ``x`` (N >= 1) at (N,) int64 ``stamps`` [ns] of ``bag``."""
        i = np.argmax(x, axis=0) if self.senses[name] == 'max' else np.argmin(x, axis=0)
        self._take(name, x[i, np.arange(6)], stamps[i], np.full(6, int(bag), dtype=np.int64))

    def _take(self, name: str, v: np.ndarray, st: np.ndarray, bag: np.ndarray) -> None:
        cur, cur_bag, cur_st = self.value[name], self.bag[name], self.stamp[name]
        beyond = v > cur if self.senses[name] == 'max' else v < cur
        earlier = (bag < cur_bag) | ((bag == cur_bag) & (st < cur_st))
        take = beyond | ((v == cur) & earlier)
        self.value[name] = np.where(take, v, cur)
        self.stamp[name] = np.where(take, st, cur_st)
        self.bag[name] = np.where(take, bag, cur_bag)

    def merge(self, other: 'WorstCases', bag: Optional[int] = None) -> None:
        """Take the extremes of ``other`` too (its bag indices, or all ``bag`` when given)."""
        for name in self.senses:
            b = other.bag[name] if bag is None else np.full(6, int(bag), dtype=np.int64)
            self._take(name, other.value[name], other.stamp[name], b)

    def where(self, name: str) -> List[Tuple[int, int]]:
        """Return the six (bag, stamp [ns]) where the extreme of ``name`` happened."""
        return [(int(b), int(t)) for b, t in zip(self.bag[name], self.stamp[name])]


class _Accumulator:
    """
    Count, sums of squares and :class:`WorstCases` of per-leg quantities; mergeable exactly.

    The running sum of squares of the rows added here is one partial sum; :meth:`merge` collects
    the partial sums of the other accumulators, and the RMS is taken from their exactly rounded
    sum (``math.fsum`` per column), so that a merged RMS does not depend on the merge order.
    """

    _SENSES: Dict[str, str] = {}

    def __init__(self) -> None:
        self.n = 0
        self._sum_sq = np.zeros(6)
        self._merged_sum_sq: List[np.ndarray] = []
        self.worst = WorstCases(self._SENSES)

    def _stamps(self, n: int, stamps: Optional[np.ndarray]) -> np.ndarray:
        if stamps is None:  # the row numbers in the stream
            return np.arange(self.n, self.n + n, dtype=np.int64)
        return np.asarray(stamps, dtype=np.int64).reshape(-1)

    def merge(self, other: '_Accumulator', bag: Optional[int] = None) -> None:
        """
        Add what ``other`` accumulated (exact: counts, extremes; the RMS to the last bit).

        ``bag``: the index of the bag ``other`` replayed (its worst cases are labelled with it);
        None keeps ``other``'s labels (a merge of merges).
        """
        self.n += other.n
        self._merged_sum_sq += [other._sum_sq.copy()] + [p.copy() for p in other._merged_sum_sq]
        self.worst.merge(other.worst, bag)

    def _rms(self) -> np.ndarray:
        parts = [self._sum_sq] + self._merged_sum_sq
        total = np.array([math.fsum(p[i] for p in parts) for i in range(6)])
        return np.sqrt(total / self.n)

    def where(self) -> Dict[str, List[Tuple[int, int]]]:
        """Return, per worst-case field, the six (bag, stamp [ns]) where it happened."""
        return {name: self.worst.where(name) for name in self._SENSES}


class SizingAccumulator(_Accumulator):
    """
    The figures of :func:`sizing_report`, accumulated block by block in constant memory.

    :meth:`add` takes (N, 6) lengths, rates and forces of the next setpoints (and their (N,)
    stamps [ns], for where each extreme happened); :meth:`report` returns the six
    :class:`LegSizing` of everything added (the RMS from the running sum of squares, equal to
    :func:`sizing_report` on all rows to rounding). :meth:`merge` adds another accumulator's
    state (a fleet's bags), :meth:`where` tells the (bag, stamp) of each extreme.
    """

    _SENSES = {
        'length_min': 'min',
        'length_max': 'max',
        'peak_force': 'max',
        'peak_power': 'max',
        'peak_rate': 'max',
    }

    def add(
        self,
        lengths: np.ndarray,
        rates: np.ndarray,
        forces: np.ndarray,
        stamps: Optional[np.ndarray] = None,
    ) -> None:
        """
        Add (N, 6) lengths [m], rates [m/s] and forces [N] (legs 1..6 in column order).

        ``stamps``: the (N,) setpoint stamps [ns] (default: the row numbers in the stream).
        """
        lengths, rates, forces = (
            np.asarray(x, dtype=float).reshape(-1, 6) for x in (lengths, rates, forces)
        )
        n = lengths.shape[0]
        if n == 0:
            return
        st = self._stamps(n, stamps)
        w = self.worst
        w.add('length_min', lengths, st)
        w.add('length_max', lengths, st)
        w.add('peak_force', np.abs(forces), st)
        w.add('peak_power', np.abs(forces * rates), st)
        w.add('peak_rate', np.abs(rates), st)
        self._sum_sq += (forces**2).sum(axis=0)
        self.n += n

    def report(self) -> List[LegSizing]:
        """Return the six :class:`LegSizing` of what was added ([] when nothing was)."""
        if self.n == 0:
            return []
        rms = self._rms()
        v = self.worst.value
        return [
            LegSizing(
                i + 1,
                float(v['length_min'][i]),
                float(v['length_max'][i]),
                float(v['peak_force'][i]),
                float(rms[i]),
                float(v['peak_power'][i]),
                float(v['peak_rate'][i]),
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


class MotorSizingAccumulator(_Accumulator):
    """
    The figures of :func:`motor_sizing_report`, accumulated block by block in constant memory.

    :meth:`add` takes the (N, 6) omega_m [rad/s], tau_m [N m], i_m [A] and the base (U) and
    platform (S) joint angles [rad] of the next setpoints (and their (N,) stamps [ns]);
    :meth:`report` returns the six :class:`MotorSizing` of everything added (the RMS from the
    running sum of squares); :meth:`merge` and :meth:`where` as :class:`SizingAccumulator`'s.
    """

    _SENSES = {
        'peak_torque': 'max',
        'peak_speed': 'max',
        'peak_current': 'max',
        'peak_power': 'max',
        'base_angle_max': 'max',
        'platform_angle_max': 'max',
    }

    def add(
        self,
        motor_velocities: np.ndarray,
        motor_torques: np.ndarray,
        motor_currents: np.ndarray,
        base_joint_angles: np.ndarray,
        platform_joint_angles: np.ndarray,
        stamps: Optional[np.ndarray] = None,
    ) -> None:
        """
        Add (N, 6) motor speeds, torques, currents and joint angles (motors 1..6 by column).

        ``stamps``: the (N,) setpoint stamps [ns] (default: the row numbers in the stream).
        """
        omega, tau, current, base, platform = (
            np.asarray(x, dtype=float).reshape(-1, 6)
            for x in (motor_velocities, motor_torques, motor_currents, base_joint_angles,
                      platform_joint_angles)
        )
        n = omega.shape[0]
        if n == 0:
            return
        st = self._stamps(n, stamps)
        w = self.worst
        w.add('peak_torque', np.abs(tau), st)
        w.add('peak_speed', np.abs(omega), st)
        w.add('peak_current', np.abs(current), st)
        w.add('peak_power', np.abs(tau * omega), st)
        w.add('base_angle_max', base, st)
        w.add('platform_angle_max', platform, st)
        self._sum_sq += (tau**2).sum(axis=0)
        self.n += n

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
        rms = self._rms()
        v = self.worst.value
        return [
            MotorSizing(
                i + 1,
                names[i],
                float(v['peak_torque'][i]),
                float(rms[i]),
                float(v['peak_speed'][i]),
                float(v['peak_speed'][i]) * RPM_PER_RAD_S,
                float(v['peak_current'][i]),
                float(v['peak_power'][i]),
                float(v['base_angle_max'][i]),
                float(v['platform_angle_max'][i]),
                limits.base_max_angle - float(v['base_angle_max'][i]),
                limits.platform_max_angle - float(v['platform_angle_max'][i]),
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

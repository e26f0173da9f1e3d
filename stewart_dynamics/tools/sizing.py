"""
The actuator sizing report: per-leg figures of a run of the feedforward (pure NumPy).

Inputs are the model's (N, 6) leg lengths l_i [m], rates dl_i/dt [m/s] and forces Gamma_i [N],
legs 1..6 in column order (as published on ``legs/feedforward``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import List

import numpy as np

__all__ = ['LegSizing', 'sizing_report', 'SizingAccumulator', 'SIZING_HEADER', 'sizing_table']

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

"""
The figure of ``plot`` from bags of any length: streamed, checked in full, decimated for drawing.

:func:`plot_bags` reads the setpoint bag with
:func:`~stewart_dynamics.bags.setpoint_stream.setpoint_chunks` (and the output bag, merged
by stamp), runs the core on every setpoint it draws legs for (so a setpoint the core refuses is
still an error, and Fig. 8's leg accelerations are the core's), and keeps at most about
``max_points`` rows per curve (every k-th row, k doubling as the run grows): the figure of an hour
at 1 kHz costs the memory of a few seconds. A bag not in stamp order is read in memory
(:func:`~stewart_dynamics.offline.plotting.plot_figures`). The figure is the same as
:func:`~stewart_dynamics.offline.plotting.figure_data`'s when nothing is decimated.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Dict, List, Optional

import numpy as np

from stewart_dynamics import bags
from stewart_dynamics.bags.container import PathLike
from stewart_dynamics.bags.setpoint_stream import setpoint_chunks, Unsorted
from stewart_dynamics.feedforward.stamps import NS_PER_S
from stewart_dynamics.offline.compare_stream import _Stream, _Unsorted
from stewart_dynamics.offline.plotting import checked_figure_path, draw_figure, plot_figures
from stewart_dynamics.paths import check_output_path

__all__ = ['Decimator', 'plot_bags']


class Decimator:
    """Keep every k-th row of a stream of arrays, k doubling when ``2 * limit`` rows are kept."""

    def __init__(self, limit: int):
        self.limit = max(1, int(limit))
        self.stride = 1
        self.seen = 0
        self.kept: Dict[str, List[np.ndarray]] = {}

    def add(self, **columns: np.ndarray) -> None:
        """Add the next rows (every column the same number of rows)."""
        n = len(next(iter(columns.values())))
        first = (-self.seen) % self.stride
        for name, col in columns.items():
            self.kept.setdefault(name, []).append(np.asarray(col)[first::self.stride])
        self.seen += n
        if self.rows() > 2 * self.limit:
            self.kept = {k: [np.concatenate(v)[::2]] for k, v in self.kept.items()}
            self.stride *= 2

    def rows(self) -> int:
        """Return the rows kept."""
        v = next(iter(self.kept.values()), [])
        return sum(len(x) for x in v)

    def column(self, name: str, width: int = 0) -> np.ndarray:
        """Return the kept rows of ``name`` (empty, ``width`` wide, if nothing was added)."""
        parts = self.kept.get(name)
        if not parts:
            return np.zeros((0, width)) if width else np.zeros(0)
        return np.concatenate(parts)


def _streamed(
    setpoints: PathLike,
    feedforward: Optional[PathLike],
    model: Any,
    namespace: str,
    max_points: int,
) -> Dict[str, Any]:
    sp = Decimator(max_points)
    legs = Decimator(max_points)
    ff = _Stream(feedforward, namespace, 10_000) if feedforward is not None else None
    missing, first_missing, t0 = 0, None, None
    try:
        for batch in setpoint_chunks(setpoints, namespace):
            t0 = int(batch.stamps[0]) if t0 is None else t0
            sp.add(stamp=batch.stamps, position=batch.position,
                   velocity=batch.linear_velocity, acceleration=batch.linear_acceleration)
            if ff is None:
                rows, st, lengths = np.arange(len(batch)), batch.stamps, None
            else:
                while not ff.done and ff.limit() <= batch.stamps[-1]:
                    ff.more()
                got = ff.take_js(int(batch.stamps[-1]) + 1)
                if got is None:
                    continue
                st, lengths, rates, forces = got[:4]
                rows = np.minimum(np.searchsorted(batch.stamps, st), len(batch) - 1)
                absent = batch.stamps[rows] != st
                if absent.any():
                    missing += int(absent.sum())
                    first_missing = first_missing or int(st[absent][0])
                    rows, st = rows[~absent], st[~absent]
                    lengths, rates, forces = lengths[~absent], rates[~absent], forces[~absent]
            if not rows.size:
                continue
            r = model.inverse_dynamics(*(c[rows] for c in batch.model_inputs()))
            if lengths is None:
                lengths, rates, forces = r.lengths, r.rates, r.forces
            legs.add(stamp=st, lengths=lengths, rates=rates, forces=forces,
                     accelerations=r.accelerations)
        if ff is not None:
            while not ff.done:
                ff.more()
            rest = ff.take_js(math.inf)
            if rest is not None and rest[0].size:
                missing += int(rest[0].size)
                first_missing = first_missing or int(rest[0][0])
    finally:
        if ff is not None:
            ff.close()
    if missing:
        raise bags.BagError(
            f'{missing} feedforward stamp(s) are not in the setpoint bag (first '
            f'{first_missing} ns): the two bags do not belong together'
        )
    use_ff = ff is not None and legs.rows() > 0
    if ff is not None and not use_ff:  # an empty output bag: recompute, as figure_data does
        return _streamed(setpoints, None, model, namespace, max_points)

    def t(stamps_ns: np.ndarray) -> np.ndarray:
        return (stamps_ns - t0).astype(float) / NS_PER_S

    return {
        't': t(sp.column('stamp')),
        'position': sp.column('position', 3),
        'velocity': sp.column('velocity', 3),
        'acceleration': sp.column('acceleration', 3),
        't_legs': t(legs.column('stamp')),
        **{k: legs.column(k, 6) for k in ('lengths', 'rates', 'forces', 'accelerations')},
        'source': 'output bag' if use_ff else 'recomputed',
        'decimation': (sp.stride, legs.stride),
    }


def plot_bags(
    setpoints: PathLike,
    feedforward: Optional[PathLike],
    model: Any,
    output: PathLike,
    namespace: str = '',
    max_points: int = 20_000,
) -> Path:
    """
    Draw the figure of a setpoint bag (and its output bag) to ``output`` (PNG, atomic).

    ``namespace``: read ``NS/platform/...`` and ``NS/legs/...``. Raises
    :class:`~stewart_dynamics.bags.BagError` for a bad bag or bags that do not belong
    together, ValueError for a setpoint the core refuses,
    :class:`~stewart_dynamics.paths.OutputPathError` for an output that is an input.
    """
    inputs = [setpoints] + ([feedforward] if feedforward is not None else [])
    check_output_path(output, inputs, file_output=True)
    output = checked_figure_path(output)
    try:
        d = _streamed(setpoints, feedforward, model, namespace, max_points)
    except (Unsorted, _Unsorted):
        raw = bags.read_setpoints(setpoints, namespace)
        ff = bags.read_feedforward(feedforward, namespace) if feedforward is not None else None
        return plot_figures(raw, ff, model, output)
    return draw_figure(d, output)

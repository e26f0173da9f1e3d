"""
The equivalents of the paper's Figs. 3-9 from bags of any length, as one PNG (matplotlib, Agg).

Panels, against time since the first setpoint [s]:

* Fig. 3 platform position C in R_b, relative to the first setpoint [m]; Fig. 4 platform velocity
  [m/s]; Fig. 5 platform acceleration [m/s^2]; the orientation of R_p in R_b as a rotation vector
  theta u [rad] (all from the setpoints);
* Fig. 6 leg lengths l_i [m]; Fig. 7 leg rates dl_i/dt [m/s]; Fig. 9 actuator forces Gamma_i [N]
  (from the output bag's ``NS/legs/feedforward`` when given, else recomputed);
* Fig. 8 leg accelerations d2l_i/dt2 [m/s^2]: always recomputed with the core from the setpoints
  (JointState has no acceleration field);
* the motors (docs/drive.md): angle theta_m [rad], speed omega_m [rad/s], torque tau_m [N m]
  (from the output bag's ``NS/motors/feedforward`` when it has one, else recomputed);
* the path of C seen from above (x-y in R_b) [m].

:func:`plot_bags` streams the setpoint bag
(:func:`~stewart_dynamics.bags.setpoints.setpoint_chunks`) and the output bag (merged by stamp),
runs the core on every setpoint it draws legs for (so a setpoint the core refuses is an error,
and Fig. 8 and the recomputed panels are the core's), and keeps at most about ``max_points`` rows
per curve (every k-th row, k doubling as the run grows): the figure of an hour at 1 kHz costs the
memory of a few seconds. A bag not in stamp order is read whole, sorted, and goes the same way.
matplotlib is imported by :func:`draw_figure` only.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from stewart_dynamics import bags
from stewart_dynamics.bags.base import PathLike, Unsorted
from stewart_dynamics.bags.outputs import OutputStream
from stewart_dynamics.bags.setpoints import setpoint_chunks
from stewart_dynamics.feedforward import topics
from stewart_dynamics.feedforward.stamps import NS_PER_S
from stewart_dynamics.model.forward_kinematics import canonical_quaternions
from stewart_dynamics.paths import atomic_path, check_output_path, checked_output_dir

__all__ = [
    'Decimator', 'draw_figure', 'figure_data', 'plot_bags', 'rotation_vector', 'save_figure',
]

#: (InverseDynamicsResult field, JointState field) of the motor panels.
MOTOR_FIELDS = (('motor_positions', 'position'), ('motor_velocities', 'velocity'),
                ('motor_torques', 'effort'))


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


def rotation_vector(q: np.ndarray) -> np.ndarray:
    """
    Return the rotation vectors theta u [rad], (N, 3), of (N, 4) unit quaternions (x, y, z, w).

    The rotation of R_p in R_b by theta in [0, pi] about the unit axis u (zero for no rotation);
    NaN for a zero or non-finite quaternion (the core refuses those setpoints).
    """
    with np.errstate(invalid='ignore', divide='ignore'):
        q = np.asarray(q, dtype=float)
        q = q / np.linalg.norm(q, axis=1, keepdims=True)
        q = canonical_quaternions(q)  # w >= 0: theta <= pi
        s = np.linalg.norm(q[:, :3], axis=1)
        theta = 2.0 * np.arctan2(s, q[:, 3])
        scale = np.where(s > 0, theta / s, 2.0)  # theta / sin(theta / 2) -> 2 at theta = 0
    return q[:, :3] * scale[:, None]


class _Feed:
    """The rows of one JointState topic of the output bag matched to the setpoints' stamps."""

    def __init__(self, name: str):
        self.name = name
        self.missing = 0
        self.first_missing: Optional[int] = None
        self.kept = False

    def match(self, got: Optional[Tuple[np.ndarray, ...]], stamps_ns: np.ndarray):
        """Return (setpoint rows, stamps, position, velocity, effort) of ``got`` that are there."""
        if got is None or not stamps_ns.size:
            self.absent(got)
            return None
        st = got[0]
        rows = np.minimum(np.searchsorted(stamps_ns, st), len(stamps_ns) - 1)
        there = stamps_ns[rows] == st
        self.absent(tuple(c[~there] for c in got))
        return (rows[there],) + tuple(c[there] for c in got[:4])

    def absent(self, got: Optional[Tuple[np.ndarray, ...]]) -> None:
        """Count rows without a setpoint."""
        if got is not None and got[0].size:
            self.missing += int(got[0].size)
            if self.first_missing is None:
                self.first_missing = int(got[0][0])

    def check(self) -> None:
        """Raise BagError when rows of the output bag have no setpoint."""
        if self.missing:
            raise bags.BagError(
                f'{self.missing} feedforward stamp(s) are not in the setpoint bag (first '
                f'{self.first_missing} ns): the two bags do not belong together'
            )


def figure_data(
    setpoints: PathLike,
    feedforward: Optional[PathLike],
    model: Any,
    namespace: str = '',
    max_points: int = 20_000,
    whole: bool = False,
) -> Dict[str, Any]:
    """
    Return the arrays of the figure, streamed and decimated (module docstring).

    ``t`` (N,) [s] with ``position``, ``velocity``, ``acceleration`` (N, 3) and ``orientation``
    (N, 3) rotation vectors of the setpoints; ``t_legs`` (M,) [s] with leg ``lengths``, ``rates``,
    ``forces`` and ``accelerations`` (M, 6); ``t_motors`` (K,) [s] with ``motor_positions``,
    ``motor_velocities``, ``motor_torques`` (K, 6); ``source`` / ``motor_source``: ``'output
    bag'`` or ``'recomputed'``; ``decimation``: the strides (setpoints, legs, motors). ``whole``:
    read both bags whole, sorted by stamp (else :class:`~stewart_dynamics.bags.Unsorted` for a
    bag not in stamp order).
    """
    ns = topics.normalize_namespace(namespace)
    sp, legs, motors = (Decimator(max_points) for _ in range(3))
    ff, feeds = None, []
    if feedforward is not None:
        found = bags.output_topics(bags.bag_topics(feedforward), ns, feedforward)
        wanted = {n: t for n, t in found.items()
                  if t in (topics.JOINT_STATE, topics.MOTOR_FEEDFORWARD)}
        ff = OutputStream(feedforward, wanted, 10_000, whole)
        feeds = [_Feed(n) for n in wanted]
    t0 = None
    try:
        for batch in setpoint_chunks(setpoints, ns, whole=whole):
            t0 = int(batch.stamps[0]) if t0 is None else t0
            sp.add(stamp=batch.stamps, position=batch.position,
                   velocity=batch.linear_velocity, acceleration=batch.linear_acceleration,
                   orientation=rotation_vector(batch.orientation))
            matched = [None] * len(feeds)
            if ff is not None:
                while not ff.done and ff.key() <= batch.stamps[-1]:
                    ff.more()
                matched = [f.match(ff.take(f.name, int(batch.stamps[-1]) + 1), batch.stamps)
                           for f in feeds]
                if matched[0] is None or not matched[0][0].size:
                    continue
            rows = matched[0][0] if ff is not None else np.arange(len(batch))
            r = model.inverse_dynamics(*(c[rows] for c in batch.model_inputs()))
            if ff is None:
                cols = (batch.stamps, r.lengths, r.rates, r.forces)
            else:
                cols = matched[0][1:]
            legs.add(stamp=cols[0], lengths=cols[1], rates=cols[2], forces=cols[3],
                     accelerations=r.accelerations)
            m = matched[1] if len(matched) > 1 else None
            if m is not None and m[0].size:
                motors.add(stamp=m[1], motor_positions=m[2], motor_velocities=m[3],
                           motor_torques=m[4])
            elif len(feeds) < 2:
                motors.add(stamp=cols[0], **{k: getattr(r, k) for k, _ in MOTOR_FIELDS})
        if ff is not None:
            while not ff.done:
                ff.more()
            for f in feeds:
                f.absent(ff.take(f.name, math.inf))
    finally:
        if ff is not None:
            ff.close()
    for f in feeds:
        f.check()
    if ff is not None and legs.rows() == 0:  # an empty output bag: recompute
        return figure_data(setpoints, None, model, ns, max_points, whole)
    if t0 is None:  # pragma: no cover - setpoint_chunks refuses a bag without setpoints
        raise bags.BagError(f'{setpoints}: the setpoint topics hold no messages')

    def t(stamps_ns: np.ndarray) -> np.ndarray:
        return (stamps_ns - t0).astype(float) / NS_PER_S

    return {
        't': t(sp.column('stamp')),
        **{k: sp.column(k, 3) for k in ('position', 'velocity', 'acceleration', 'orientation')},
        't_legs': t(legs.column('stamp')),
        **{k: legs.column(k, 6) for k in ('lengths', 'rates', 'forces', 'accelerations')},
        'source': 'output bag' if ff is not None else 'recomputed',
        't_motors': t(motors.column('stamp')),
        **{k: motors.column(k, 6) for k, _ in MOTOR_FIELDS},
        'motor_source': 'output bag' if len(feeds) > 1 else 'recomputed',
        'decimation': (sp.stride, legs.stride, motors.stride),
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

    ``namespace``: read ``NS/platform/...``, ``NS/legs/...`` and ``NS/motors/...``. Raises
    :class:`~stewart_dynamics.bags.BagError` for a bad bag or bags that do not belong together,
    ValueError for a setpoint the core refuses,
    :class:`~stewart_dynamics.paths.OutputPathError` for an output that is an input.
    """
    inputs = [setpoints] + ([feedforward] if feedforward is not None else [])
    check_output_path(output, inputs, file_output=True)
    output = Path(output)
    checked_output_dir(output)
    try:
        d = figure_data(setpoints, feedforward, model, namespace, max_points)
    except Unsorted:
        d = figure_data(setpoints, feedforward, model, namespace, max_points, whole=True)
    return draw_figure(d, output)


def draw_figure(d: Dict[str, Any], output: Path) -> Path:
    """Draw the arrays of :func:`figure_data` to a PNG at ``output`` (atomic)."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    output = Path(output)
    fig, axes = plt.subplots(6, 2, figsize=(13, 21), constrained_layout=True)
    axes = axes.ravel()
    xyz = ('x', 'y', 'z')
    c0 = d['position'][0]
    d = dict(d, displacement=d['position'] - c0)
    for ax, key, title, unit in (
        (
            axes[0],
            'displacement',
            'Fig. 3 - platform position C - C(0), C(0) = [%.3g, %.3g, %.3g] m' % tuple(c0),
            'm',
        ),
        (axes[1], 'velocity', 'Fig. 4 - platform velocity', 'm/s'),
        (axes[2], 'acceleration', 'Fig. 5 - platform acceleration', 'm/s$^2$'),
        (axes[3], 'orientation', 'platform orientation $\\theta u$ (R_p in R_b)', 'rad'),
    ):
        for j in range(3):
            ax.plot(d['t'], d[key][:, j], label=xyz[j])
        ax.set_title(title)
        ax.set_ylabel(f'[{unit}]')
        ax.legend(loc='best', fontsize=8)
    for ax, t, key, title, unit, source, who in (
        (axes[4], 't_legs', 'lengths', 'Fig. 6 - leg lengths $l_i$', 'm', 'source', 'leg'),
        (axes[5], 't_legs', 'rates', 'Fig. 7 - leg rates $dl_i/dt$', 'm/s', 'source', 'leg'),
        (axes[6], 't_legs', 'accelerations', 'Fig. 8 - leg accelerations', 'm/s$^2$', None,
         'leg'),
        (axes[7], 't_legs', 'forces', 'Fig. 9 - actuator forces $\\Gamma_i$', 'N', 'source',
         'leg'),
        (axes[8], 't_motors', 'motor_positions', 'motor angles $\\theta_m$', 'rad',
         'motor_source', 'motor'),
        (axes[9], 't_motors', 'motor_velocities', 'motor speeds $\\omega_m$', 'rad/s',
         'motor_source', 'motor'),
        (axes[10], 't_motors', 'motor_torques', 'motor torques $\\tau_m$', 'N m',
         'motor_source', 'motor'),
    ):
        for i in range(6):
            ax.plot(d[t], d[key][:, i], label=f'{who} {i + 1}')
        ax.set_title(f'{title} ({d[source] if source else "core"})')
        ax.set_ylabel(f'[{unit}]')
        ax.legend(loc='best', fontsize=7, ncol=3)
    ax = axes[11]
    ax.plot(d['position'][:, 0], d['position'][:, 1])
    ax.set_aspect('equal', adjustable='datalim')
    ax.set_title('path of C, top view (R_b)')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    for a in axes[:11]:
        a.set_xlabel('t [s]')
        a.grid(True, alpha=0.3)
    return save_figure(fig, output)


def save_figure(fig: Any, output: Path, dpi: int = 80) -> Path:
    """Write the matplotlib figure ``fig`` atomically to ``output`` (PNG) and close it."""
    import matplotlib.pyplot as plt

    try:
        with atomic_path(output) as tmp:
            fig.savefig(tmp, dpi=dpi, format='png')
    finally:
        plt.close(fig)
    return Path(output)

"""
The equivalents of the paper's Figs. 3-9 as one PNG (matplotlib, Agg backend, no display needed).

Panels, against time since the first setpoint [s]:

* Fig. 3 platform position C in R_b, relative to the first setpoint [m]; Fig. 4 platform velocity
  [m/s]; Fig. 5 platform acceleration [m/s^2] (from the setpoints);
* Fig. 6 leg lengths l_i [m]; Fig. 7 leg rates dl_i/dt [m/s]; Fig. 9 actuator forces Gamma_i [N]
  (from the output bag when given, else recomputed);
* Fig. 8 leg accelerations d2l_i/dt2 [m/s^2]: always recomputed with the core from the setpoints
  (JointState has no acceleration field);
* an extra panel: the path of C seen from above (x-y in R_b) [m].

matplotlib is imported by :func:`plot_figures` only.
"""

from __future__ import annotations

import os
from pathlib import Path
import tempfile
from typing import Any, Dict, Optional

import numpy as np

from stewart_dynamics.bags import BagError, FeedforwardSeries
from stewart_dynamics.feedforward.setpoints import SetpointBatch

__all__ = ['figure_data', 'plot_figures', 'draw_figure', 'checked_figure_path', 'save_figure']


def figure_data(
    raw: SetpointBatch, ff: Optional[FeedforwardSeries], model: Any
) -> Dict[str, Any]:
    """
    Return the arrays of the figure (pure).

    ``t`` (N,) [s] and the platform quantities of every setpoint of ``raw``; ``t_legs`` (M,) [s]
    with leg ``lengths``, ``rates``, ``forces`` (from ``ff`` if given, at its stamps) and
    ``accelerations`` (the core, at the same stamps). Stamps of ``ff`` absent from the setpoints
    raise :class:`BagError`; a setpoint the core refuses raises ValueError.
    """
    t = raw.times
    q = raw.orientation  # the core normalises within QUATERNION_NORM_TOL and refuses the rest
    if ff is not None and len(ff):
        index = {int(s): k for k, s in enumerate(raw.stamps)}
        missing = [int(s) for s in ff.stamps if int(s) not in index]
        if missing:
            raise BagError(
                f'{len(missing)} feedforward stamp(s) are not in the setpoint bag (first '
                f'{missing[0]} ns): the two bags do not belong together'
            )
        sel = np.array([index[int(s)] for s in ff.stamps], dtype=int)
    else:
        sel = np.arange(len(raw))
    r = model.inverse_dynamics(
        raw.position[sel],
        q[sel],
        raw.linear_velocity[sel],
        raw.angular_velocity[sel],
        raw.linear_acceleration[sel],
        raw.angular_acceleration[sel],
    )
    use_ff = ff is not None and len(ff)
    return {
        't': t,
        'position': raw.position,
        'velocity': raw.linear_velocity,
        'acceleration': raw.linear_acceleration,
        't_legs': t[sel],
        'lengths': ff.lengths if use_ff else r.lengths,
        'rates': ff.rates if use_ff else r.rates,
        'forces': ff.forces if use_ff else r.forces,
        'accelerations': r.accelerations,
        'source': 'output bag' if use_ff else 'recomputed',
    }


def plot_figures(
    raw: SetpointBatch, ff: Optional[FeedforwardSeries], model: Any, output: Path
) -> Path:
    """Draw the figure of :func:`figure_data` and write it atomically to ``output`` (PNG)."""
    output = checked_figure_path(output)
    return draw_figure(figure_data(raw, ff, model), output)


def checked_figure_path(output: Path) -> Path:
    """Return ``output`` as a Path; raise BagError when its directory does not exist."""
    output = Path(output)
    parent = output.parent if str(output.parent) else Path('.')
    if not parent.is_dir():
        raise BagError(f'{output}: output directory {parent} does not exist')
    return output


def draw_figure(d: Dict[str, Any], output: Path) -> Path:
    """
    Draw the arrays of :func:`figure_data` (or of a streamed, decimated run) to a PNG.

    The caller checks ``output`` first (:func:`checked_figure_path`), before the work.
    """
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 2, figsize=(13, 14), constrained_layout=True)
    axes = axes.ravel()
    xyz = ('x', 'y', 'z')
    c0 = d['position'][0]
    d['displacement'] = d['position'] - c0
    for ax, key, title, unit in (
        (
            axes[0],
            'displacement',
            'Fig. 3 - platform position C - C(0), C(0) = [%.3g, %.3g, %.3g] m' % tuple(c0),
            'm',
        ),
        (axes[1], 'velocity', 'Fig. 4 - platform velocity', 'm/s'),
        (axes[2], 'acceleration', 'Fig. 5 - platform acceleration', 'm/s$^2$'),
    ):
        for j in range(3):
            ax.plot(d['t'], d[key][:, j], label=xyz[j])
        ax.set_title(title)
        ax.set_ylabel(f'[{unit}]')
        ax.legend(loc='best', fontsize=8)
    for ax, key, title, unit in (
        (axes[3], 'lengths', 'Fig. 6 - leg lengths $l_i$', 'm'),
        (axes[4], 'rates', 'Fig. 7 - leg rates $dl_i/dt$', 'm/s'),
        (axes[5], 'accelerations', 'Fig. 8 - leg accelerations (core)', 'm/s$^2$'),
        (axes[6], 'forces', 'Fig. 9 - actuator forces $\\Gamma_i$', 'N'),
    ):
        for i in range(6):
            ax.plot(d['t_legs'], d[key][:, i], label=f'leg {i + 1}')
        ax.set_title(title if key == 'accelerations' else f'{title} ({d["source"]})')
        ax.set_ylabel(f'[{unit}]')
        ax.legend(loc='best', fontsize=7, ncol=3)
    ax = axes[7]
    ax.plot(d['position'][:, 0], d['position'][:, 1])
    ax.set_aspect('equal', adjustable='datalim')
    ax.set_title('path of C, top view (R_b)')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    for a in axes[:7]:
        a.set_xlabel('t [s]')
        a.grid(True, alpha=0.3)
    return save_figure(fig, output)


def save_figure(fig: Any, output: Path, dpi: int = 80) -> Path:
    """Write the matplotlib figure ``fig`` atomically to ``output`` (PNG) and close it."""
    import matplotlib.pyplot as plt

    output = Path(output)
    parent = output.parent if str(output.parent) else Path('.')
    fd, tmp = tempfile.mkstemp(prefix=f'.{output.name}.', suffix='.png', dir=parent)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=dpi, format='png')
        os.chmod(tmp, 0o644)
        os.replace(tmp, output)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
    finally:
        plt.close(fig)
    return output

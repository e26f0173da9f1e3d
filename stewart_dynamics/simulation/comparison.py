"""
PD alone against PD + feedforward on one trajectory: the table and the figure of the README.

:func:`tracking_comparison` runs :func:`~stewart_dynamics.simulation.simulate.simulate`
four times with the same gains: PD alone and PD + feedforward, on the exact plant (PLANT = MODEL)
and on a plant whose payload (platform mass and inertia) is :data:`HEAVY_FACTOR` times the
model's. :func:`comparison_table` formats the figures as a Markdown table;
:func:`plot_tracking_error` draws the RMS over the six legs of the leg-length error against time
(matplotlib, Agg backend, imported by that function only).
"""

from __future__ import annotations

from dataclasses import dataclass
import os
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from stewart_dynamics.feedforward.setpoints import SetpointBatch
from stewart_dynamics.model.parameters import PlatformParameters
from stewart_dynamics.paths import atomic_path
from stewart_dynamics.simulation.simulate import simulate, SimulationResult

__all__ = [
    'HEAVY_FACTOR',
    'heavier_payload',
    'TrackingComparison',
    'tracking_comparison',
    'comparison_table',
    'plot_tracking_error',
    'plot_leg_errors',
    'leg_error_curve',
    'write_comparison',
]

#: The payload factor of the "heavier plant" case: 30 % more platform mass and inertia.
HEAVY_FACTOR = 1.3


def heavier_payload(
    params: PlatformParameters, factor: float = HEAVY_FACTOR
) -> PlatformParameters:
    """Return ``params`` with the platform mass [kg] and inertia [kg m^2] times ``factor``."""
    return params.replace(
        platform_mass=factor * params.platform_mass,
        platform_inertia=factor * np.asarray(params.platform_inertia),
    )


@dataclass(frozen=True, eq=False)
class TrackingComparison:
    """
    The four runs: ``runs[(plant, feedforward)]``, plant ``'exact'`` or ``'heavy'``.

    ``title`` names the trajectory; ``factor`` is the heavy plant's payload factor.
    """

    title: str
    factor: float
    runs: Dict[Tuple[str, bool], SimulationResult]

    def ratio(self, plant: str) -> float:
        """Return RMS leg error PD alone / PD + feedforward on ``plant``."""
        return self.runs[(plant, False)].errors.leg_rms / self.runs[(plant, True)].errors.leg_rms


def tracking_comparison(
    setpoints: SetpointBatch,
    model: PlatformParameters,
    title: str = 'trajectory',
    factor: float = HEAVY_FACTOR,
    **simulate_options,
) -> TrackingComparison:
    """Run PD and PD + FF on the exact and the heavier plant (same gains; ``simulate`` options)."""
    plants = {'exact': model, 'heavy': heavier_payload(model, factor)}
    runs = {
        (name, ff): simulate(setpoints, model, plant, feedforward=ff, **simulate_options)
        for name, plant in plants.items()
        for ff in (False, True)
    }
    return TrackingComparison(title, factor, runs)


def comparison_table(cmp: TrackingComparison) -> List[str]:
    """Return the Markdown table: leg and platform errors, PD alone and PD + FF, both plants."""
    heavy = f'{round((cmp.factor - 1) * 100):d} % heavier payload'
    lines = [
        '| plant | control | leg RMS [µm] | leg max [µm] | position RMS [µm] | '
        'orientation RMS [mrad] | PD / FF (leg RMS) |',
        '|---|---|---|---|---|---|---|',
    ]
    for plant, label in (('exact', 'exact (PLANT = MODEL)'), ('heavy', heavy)):
        for ff in (False, True):
            e = cmp.runs[(plant, ff)].errors
            ratio = f'**{cmp.ratio(plant):.0f}x**' if ff else ''
            lines.append(
                f'| {label} | {"PD + FF" if ff else "PD alone"} | {e.leg_rms * 1e6:.3f} | '
                f'{e.leg_max * 1e6:.2f} | {e.position_rms * 1e6:.2f} | '
                f'{e.orientation_rms * 1e3:.4f} | {ratio} |'
            )
    return lines


#: A curve of a figure panel: (label, t [s] (N,), RMS over the six legs of l - l_ref [m] (N,)).
Curve = Tuple[str, np.ndarray, np.ndarray]


def leg_error_curve(label: str, stamps: np.ndarray, lengths, reference) -> Curve:
    """
    Return the :data:`Curve` of a run: ``stamps`` (N,) [ns], ``lengths``, ``reference`` (N, 6) [m].

    The label gets the run's RMS over legs and setpoints [µm] appended; t starts at 0.
    """
    e_leg = np.asarray(lengths) - np.asarray(reference)
    rms = float(np.sqrt(np.mean(e_leg ** 2)))
    t = (np.asarray(stamps) - stamps[0]) * 1e-9
    return f'{label} (RMS {rms * 1e6:.3g} µm)', t, np.sqrt(np.mean(e_leg ** 2, axis=1))


def plot_leg_errors(
    panels: Sequence[Tuple[str, Sequence[Curve]]],
    path: Union[str, 'os.PathLike[str]'],
    dpi: int = 110,
) -> Path:
    """
    Write a figure of leg-length errors [µm] against time [s], one panel per (title, curves).

    Log scale; the first curve of a panel is drawn red (PD alone), the second blue (PD + FF).
    Written atomically (the format from the suffix, PNG without one); returns the path.
    matplotlib (Agg) is imported here only.
    """
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(panels), figsize=(5.5 * len(panels), 4), sharey=True,
                             squeeze=False)
    for ax, (title, curves) in zip(axes[0], panels):
        for (label, t, e), style in zip(curves, ('C3', 'C0', 'C2', 'C1')):
            ax.semilogy(t, np.maximum(e * 1e6, 1e-3), style, lw=0.9, label=label)
        ax.set_ylim(bottom=5e-3)
        ax.set_title(title)
        ax.set_xlabel('t [s]')
        ax.grid(True, which='both', alpha=0.3)
        ax.legend(loc='lower right', fontsize=8)
    axes[0][0].set_ylabel('leg length error, RMS over the legs [µm]')
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=dpi, format=path.suffix[1:] or 'png')
    finally:
        plt.close(fig)
    return path


def plot_tracking_error(
    cmp: TrackingComparison, path: Union[str, 'os.PathLike[str]'], dpi: int = 110
) -> Path:
    """
    Write the figure: RMS over the six legs of ``l - l_ref`` [µm] against time [s]; return it.

    Two panels (exact plant, heavier plant), PD alone and PD + FF in each, log scale.
    """
    heavy = f'plant payload +{round((cmp.factor - 1) * 100):d} %'
    panels = []
    for plant, label in (('exact', 'exact plant'), ('heavy', heavy)):
        curves = []
        for ff in (False, True):
            r = cmp.runs[(plant, ff)]
            curves.append(leg_error_curve(
                'PD + feedforward' if ff else 'PD alone', r.stamps, r.true_leg_lengths,
                r.reference_leg_lengths,
            ))
        panels.append((f'{cmp.title}: {label}', curves))
    return plot_leg_errors(panels, path, dpi)


def write_comparison(
    setpoints: SetpointBatch,
    model: PlatformParameters,
    figure: Union[str, 'os.PathLike[str]'],
    title: str = 'paper trajectory',
    say: Optional[Callable[[str], None]] = print,
) -> TrackingComparison:
    """Run :func:`tracking_comparison`, write the figure, print the table with ``say``."""
    cmp = tracking_comparison(setpoints, model, title)
    plot_tracking_error(cmp, figure)
    if say is not None:
        say('\n'.join(comparison_table(cmp)))
    return cmp


def main(argv: Optional[List[str]] = None) -> int:
    """
    Write the README's figure and print its table: the paper trajectory, default parameters.

    ``python -m stewart_dynamics.simulation.comparison [FIGURE.png] [--params P.yaml]``
    (default ``docs/tracking_error.png`` in the checkout): the section 8 trajectory at 1 kHz for
    4 s (the repo's ``bags/paper_trajectory``), PD alone and PD + FF, default gains.
    """
    import argparse

    from stewart_dynamics.paths import default_params, repo_root
    from stewart_dynamics.feedforward.param_file import load_config
    from stewart_dynamics.trajectories.paper import paper_trajectory

    p = argparse.ArgumentParser(prog='python -m stewart_dynamics.simulation.comparison')
    p.add_argument('figure', nargs='?', default=str(repo_root() / 'docs' / 'tracking_error.png'))
    p.add_argument('--params', default=str(default_params()))
    args = p.parse_args(argv)
    model = load_config(args.params).params
    cmp = write_comparison(paper_trajectory(1000.0, 4.0), model, args.figure)
    print(f'wrote {args.figure}; {len(cmp.runs[("exact", True)])} setpoints, default gains')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

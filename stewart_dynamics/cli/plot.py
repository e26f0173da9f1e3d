"""``stewart-dynamics plot``: the paper's Figs. 3-9 from a setpoint bag (and its output bag)."""

from __future__ import annotations

import argparse
from pathlib import Path

from stewart_dynamics.cli.common import (
    add_namespace_option,
    add_params_option,
    CliError,
    default_params,
)

__all__ = ['add_parser', 'run']


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``plot`` verb to the subcommands ``sub``."""
    g = sub.add_parser(
        'plot',
        help="the paper's Figs. 3-9 from a setpoint bag (and its output bag)",
        description='Platform position, velocity, acceleration, orientation; leg lengths, rates, '
        'accelerations and forces; motor angles, speeds and torques against time. Leg '
        'accelerations (and, without --feedforward or its motors/feedforward, everything in '
        'joint space) are recomputed with the core from the setpoints, which must all be valid. '
        'The bags are streamed; a long run is decimated for drawing (at most ~40 000 points per '
        'curve).',
    )
    g.add_argument('setpoints', help='setpoint bag')
    g.add_argument(
        '--feedforward', '-f', help='output bag of these setpoints (replay/play/golden)'
    )
    add_params_option(g, default=False)
    g.add_argument('--output', '-o', required=True, help='figure file (.png)')
    add_namespace_option(g, 'read NS/platform/... and NS/legs/... (default: the root namespace)')
    g.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Read the bags, draw, say where the figure is."""
    from stewart_dynamics.feedforward.param_file import load_config
    from stewart_dynamics.offline.plot import plot_bags

    model = load_config(args.params or default_params()).model
    try:
        out = plot_bags(
            args.setpoints, args.feedforward, model, Path(args.output), args.namespace
        )
    except ValueError as exc:  # the core refuses a setpoint (non-finite, bad quaternion, ...)
        raise CliError(f'{args.setpoints}: cannot plot: {exc}') from None
    print(f'plot: wrote {out}')
    return 0

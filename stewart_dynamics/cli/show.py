"""``stewart-dynamics show``: a picture of the machine at a pose, with its margins."""

from __future__ import annotations

import argparse

from stewart_dynamics.cli.common import add_params_option, number_type

__all__ = ['add_parser', 'run']

_finite = number_type('a finite number')


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``show`` verb to the subcommands ``sub``."""
    p = sub.add_parser(
        'show',
        help='draw the machine at a pose (PNG) and print leg lengths, joint angles, margins',
        description='Draw the base and platform anchors, the legs, the U- and S-joint axes and '
        'the frames R_b and R_p at a pose (matplotlib 3D) and print the leg lengths, joint '
        'angles, static forces, conditioning and the margin to every limit: the first check of '
        "a new parameter file. The pose defaults to the file's home pose. An output that is the "
        'parameter file is refused.',
    )
    add_params_option(p)
    p.add_argument(
        '--pose', nargs=6, type=_finite, metavar=('X', 'Y', 'Z', 'ALPHA', 'BETA', 'GAMMA'),
        help='C in R_b [m] and the Bryan angles of R = Rx(alpha) Ry(beta) Rz(gamma) [rad] '
        '(default: home.position, home.orientation of the file)',
    )
    p.add_argument('--output', '-o', required=True, help='picture to write (PNG)')
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the report of the pose and draw it."""
    from stewart_dynamics.feedforward.param_file import load_config
    from stewart_dynamics.offline.machine import machine_report
    from stewart_dynamics.offline.machine_plot import draw_machine
    from stewart_dynamics.paths import check_output_path, checked_output_dir

    check_output_path(args.output, [args.params], file_output=True)
    checked_output_dir(args.output)
    output = args.output
    config = load_config(args.params)
    position = None if args.pose is None else args.pose[:3]
    angles = None if args.pose is None else args.pose[3:]
    report = machine_report(config, position, angles)
    print(report.text())
    draw_machine(config.params, report.position, report.angles, output)
    print(f'show: wrote {output}')
    return 0

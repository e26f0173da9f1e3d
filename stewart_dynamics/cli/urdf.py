"""``stewart-dynamics urdf``: the machine of a parameter file as a URDF (robot_description)."""

from __future__ import annotations

import argparse
import sys

from stewart_dynamics.cli.common import add_params_option, positive
from stewart_dynamics.model.urdf import DEFAULT_MAX_FORCE, DEFAULT_MAX_RATE

__all__ = ['add_parser', 'run']


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``urdf`` verb to the subcommands ``sub``."""
    p = sub.add_parser(
        'urdf',
        help='the machine of a parameter file as a URDF (robot_description)',
        description='Write the URDF of the machine described by the parameter file: base_frame, '
        'the platform link platform_frame behind six virtual joints (x, y, z, then the Bryan '
        'angles alpha, beta, gamma of R = Rx Ry Rz), per leg J (joint_names) the U joint '
        'J_u_beta, J_u_gamma at A_i, the prismatic joint J (position = leg length) and the link '
        "J_tip at B_i; inertials the model's, limits from leg_length_limits and "
        'joint_limits.base_max_angle, a <ros2_control> block with the six legs and their '
        'transmissions to the motors (docs/visualization.md). To stdout without --output; an '
        'output that is the parameter file is refused.',
    )
    add_params_option(p)
    p.add_argument('--output', '-o', help='URDF file to write (default: stdout)')
    p.add_argument('--max-force', type=positive, default=DEFAULT_MAX_FORCE, metavar='N',
                   help='effort limit of the leg joints [N] (default: %(default)g)')
    p.add_argument('--max-rate', type=positive, default=DEFAULT_MAX_RATE, metavar='M_PER_S',
                   help='velocity limit of the leg joints [m/s] (default: %(default)g)')
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Generate the URDF and write it to ``--output`` or stdout."""
    from stewart_dynamics.feedforward.param_file import load_config
    from stewart_dynamics.model.urdf import robot_description
    from stewart_dynamics.paths import check_output_path

    if args.output is not None:
        check_output_path(args.output, [args.params], file_output=True)
    config = load_config(args.params)
    text = robot_description(
        config.params,
        (config.limits.leg_length_min, config.limits.leg_length_max),
        config.limits.base_max_angle,
        args.max_force,
        args.max_rate,
    )
    if args.output is None:
        sys.stdout.write(text)
    else:
        with open(args.output, 'w') as f:
            f.write(text)
        print(f'urdf: wrote {args.output}', file=sys.stderr)
    return 0

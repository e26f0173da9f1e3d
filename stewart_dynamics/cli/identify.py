"""``stewart-dynamics identify``: inertial and friction parameters from a robot's bag."""

from __future__ import annotations

import argparse
from pathlib import Path

from stewart_dynamics.cli.common import add_namespace_option

__all__ = ['add_parser', 'run']


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``identify`` verb to the subcommands ``sub``."""
    p = sub.add_parser(
        'identify',
        help='identify the inertial and friction parameters from a bag of joint states',
        description='Identify the platform, leg and drive parameters (base parameters, least '
        'squares; docs/identification.md) from <ns>/motors/joint_states (motor angle, speed '
        '(may be empty), torque) or, without them, <ns>/legs/joint_states (length, rate, force '
        'at the leg; no drive terms) at a fixed rate. START (--params) gives the geometry and '
        'the drive kinematics, taken as known. Prints per base parameter the estimate, its '
        "standard deviation and START's value, the RMS residual on the log (and on --validate), "
        'and warnings for a poor excitation or large uncertainties; writes START with the '
        'identified values to --output. An output that is START, the log or the --validate log, '
        'inside one or containing one, or an existing directory, is refused.',
    )
    p.add_argument('log', help='bag (rosbag2 directory or .mcap) of joint states')
    p.add_argument('--params', required=True, help='START: ROS 2 parameter file of the node')
    p.add_argument('--output', '-o', required=True, help='identified parameter file (YAML)')
    add_namespace_option(p)
    p.add_argument('--validate', help='a second bag, not fitted: its RMS residual is printed')
    p.add_argument(
        '--effort-hold',
        choices=('zoh', 'sample'),
        default='zoh',
        help="zoh: each effort is a command held until the next stamp (a drive's torque, what "
        'simulate logs); sample: measured at its stamp (e.g. load cells); the fit takes the '
        "efforts through the differentiator's kernel accordingly (default: %(default)s)",
    )
    p.add_argument(
        '--low-speed-factor',
        type=float,
        default=5.0,
        metavar='K',
        help="leave out a motor's rows whose window reaches a leg speed below K times "
        'actuator.coulomb_velocity, where dry friction is not the tanh law; 0 keeps them all '
        '(motor logs; default: %(default)g)',
    )
    p.add_argument(
        '--hac-bandwidth',
        type=float,
        default=None,
        metavar='SAMPLES',
        help='bandwidth of the Newey-West covariance [samples] (default: Andrews AR(1) plug-in '
        'from the data; the value used is printed)',
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Identify, print the table and the residuals, write the parameter file."""
    from stewart_dynamics.errors import ToolError
    from stewart_dynamics.identification.log import identify_bag, write_parameter_file
    from stewart_dynamics.paths import check_output_path

    check_output_path(args.output, [args.params, args.log, args.validate], file_output=True)
    if not args.low_speed_factor >= 0.0 or (args.hac_bandwidth is not None
                                            and not args.hac_bandwidth >= 0.0):
        raise ToolError('--low-speed-factor and --hac-bandwidth must be >= 0')
    options = {'bandwidth': args.hac_bandwidth}
    if args.low_speed_factor != 5.0:
        options['low_speed_factor'] = args.low_speed_factor or None
    report = identify_bag(Path(args.log), Path(args.params), args.namespace,
                          None if args.validate is None else Path(args.validate),
                          hold=args.effort_hold, **options)
    print(report.text())
    out = write_parameter_file(Path(args.output), Path(args.params), report)
    print(f'identify: wrote {out}')
    return 0

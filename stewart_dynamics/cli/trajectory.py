"""
``stewart-dynamics trajectory``: write a setpoint stream as a bag.

``--profile paper`` (default): the paper's section 8 trajectory (``--home``: about the home pose of
``--params`` instead of the paper's); ``--profile excitation``: the periodic multi-sine of
:func:`~stewart_dynamics.identification.excitation.multisine_excitation` for identification, about
the home pose and inside the leg-length limits and the conditioning bound of ``--params``;
``--csv FILE``: setpoints imported from a CSV of time and pose
(:mod:`stewart_dynamics.trajectories.csv_setpoints`).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from stewart_dynamics.cli.common import (
    add_params_option,
    CliError,
    positive,
    positive_int,
)
from stewart_dynamics.paths import default_file
from stewart_dynamics.trajectories.paper import (
    DEFAULT_DURATION_S,
    DEFAULT_FRAME_ID,
    DEFAULT_RATE_HZ,
    DEFAULT_START_NS,
    paper_trajectory_blocks,
)

__all__ = ['add_parser', 'run']

#: The excitation's default duration [s]: four periods of the multi-sine, as identify expects.
EXCITATION_DURATION_S = 40.0


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``trajectory`` verb to the subcommands ``sub``."""
    t = sub.add_parser(
        'trajectory',
        help="write the paper's section 8 setpoint stream (or an excitation) as a bag",
        description='Write the section 8 trajectory (constant orientation Rx(15)Ry(10)Rz(5) deg, '
        'figure-of-eight around p_C = [0, 0, 0.78] m with quintic timing; docs/tools.md) to a '
        'bag, block by block (bounded memory for any duration), or with --profile excitation a '
        'multi-sine for identification. --output is required unless every option is default '
        "(the package's own bag); an output that is the --params file, inside it or containing "
        'it is refused.',
    )
    t.add_argument(
        '--output',
        '-o',
        help='rosbag2 directory, or a bare .mcap file if it ends in .mcap; required unless every '
        'other option has its default (--profile paper, rate, duration, frame id, message), '
        f"which rewrites the package's own bag {_default_output()} as it is",
    )
    t.add_argument(
        '--rate',
        type=positive,
        default=DEFAULT_RATE_HZ,
        help='setpoint rate [Hz] (default: %(default)g)',
    )
    t.add_argument(
        '--duration',
        type=positive,
        default=None,
        help=f'duration [s] (default: {DEFAULT_DURATION_S:g} for the paper, '
        f'{EXCITATION_DURATION_S:g} (whole periods) for the excitation); paper: '
        'round(rate*duration)+1 setpoints (both ends), excitation: round(rate*duration) '
        '(periodic: the end is the start, not repeated)',
    )
    t.add_argument(
        '--frame-id', default=DEFAULT_FRAME_ID, help='header.frame_id (default: %(default)s)'
    )
    t.add_argument(
        '--message',
        choices=('three-topics', 'trajectory'),
        default='three-topics',
        help='three-topics: PoseStamped/TwistStamped/AccelStamped on '
        '/platform/{pose,twist,accel}_setpoint; trajectory: MultiDOFJointTrajectory on '
        '/platform/trajectory_setpoint (default: %(default)s)',
    )
    t.add_argument(
        '--start-now',
        action='store_true',
        help='trajectory: header stamp 0, "start now" (the points of each message relative to '
        'its receipt, as joint_trajectory_controller reads them), so a live node answers the '
        'trajectory outputs on its own clock; the log time stays the stamp of the first point '
        '(replay starts a zero stamp there)',
    )
    t.add_argument(
        '--points-per-message',
        type=positive_int,
        default=100,
        help='setpoints per MultiDOFJointTrajectory message (default: %(default)s)',
    )
    t.add_argument(
        '--profile',
        choices=('paper', 'excitation'),
        default='paper',
        help="paper: section 8's figure-of-eight; excitation: a periodic multi-sine in all six "
        'DOF for identification (docs/identification.md), inside the leg_length_limits and '
        'max_condition_number of --params, its regressor condition number printed '
        '(default: %(default)s)',
    )
    add_params_option(t)
    t.add_argument(
        '--home',
        action='store_true',
        help='paper: move about the home pose of --params (home.position, home.orientation) '
        "instead of the paper's p_C = [0, 0, 0.78] m and Rx(15) Ry(10) Rz(5) deg; implied when "
        "--params names another file than the package's (the excitation always uses the home "
        'pose of --params)',
    )
    t.add_argument(
        '--amplitude',
        type=float,
        nargs=3,
        metavar=('AX', 'AY', 'AZ'),
        help='paper: amplitudes a_x, a_y, a_z of the figure-of-eight [m] '
        '(default: 0.04 0.03 0.02)',
    )
    t.add_argument(
        '--csv',
        metavar='FILE',
        help='import the setpoints from a CSV with a header: t [s], x, y, z [m], qx, qy, qz, qw '
        'or alpha, beta, gamma [rad], optionally vx, vy, vz, wx, wy, wz and ax, ay, az, dwx, dwy, '
        'dwz (missing ones derived by finite differences); --rate and --duration do not apply',
    )
    t.add_argument(
        '--max-joint-angles',
        type=positive,
        nargs=2,
        metavar=('BASE', 'PLATFORM'),
        help='excitation: largest U and S joint angles [deg] (default: the joint_limits of '
        '--params)',
    )
    t.add_argument(
        '--optimize',
        action='store_true',
        help="excitation: choose the multi-sine's phases and amplitudes that minimise the "
        "condition number of the identification regressor around the machine's home pose, "
        'inside the limits, with 2 s ramps in and out; prints the condition before and after',
    )
    t.add_argument(
        '--max-leg-speed',
        type=positive,
        help='excitation: largest |dl/dt| [m/s] along the motion (default: unbounded)',
    )
    t.add_argument(
        '--max-motor-torque',
        type=positive,
        help='excitation: largest |tau_m| [N m] of the --params model (default: unbounded)',
    )
    t.set_defaults(func=run)


def _default_output() -> str:
    """Return the package's own setpoint bag, ``bags/paper_trajectory``."""
    return str(default_file('bags/paper_trajectory'))


def _output(args: argparse.Namespace) -> str:
    """
    Return ``--output``, or the package's bag when every option that shapes the bag is default.

    Without ``--output`` only the package's own bag (``--profile paper``, default rate, duration,
    frame id and message) may be written, and it is then the same bag; anything else is refused
    (:class:`CliError`), so a default never replaces the package's bag with another stream.
    """
    if args.output is not None:
        return args.output
    changed = [
        option
        for option, value, default in (
            ('--profile', args.profile, 'paper'),
            ('--rate', args.rate, DEFAULT_RATE_HZ),
            ('--duration', args.duration, None),
            ('--params', _other_params(args), False),
            ('--frame-id', args.frame_id, DEFAULT_FRAME_ID),
            ('--message', args.message, 'three-topics'),
            ('--start-now', args.start_now, False),
            ('--home', args.home, False),
            ('--amplitude', args.amplitude, None),
            ('--csv', args.csv, None),
        )
        if value != default
    ]
    if changed:
        raise CliError(
            f'--output is required with {", ".join(changed)} (without it, only the default '
            f'paper trajectory is written, to {_default_output()})'
        )
    return _default_output()


def _other_params(args: argparse.Namespace) -> bool:
    """Tell whether ``--params`` names another file than the package's own."""
    import os

    from stewart_dynamics.paths import default_params

    mine = default_params()
    return not (
        Path(args.params).exists() and mine.exists() and os.path.samefile(args.params, mine)
    )


def run(args: argparse.Namespace) -> int:
    """Write the bag and say how many setpoints it holds."""
    from stewart_dynamics.bags.setpoints import write_setpoint_blocks
    from stewart_dynamics.paths import check_output_path

    output = _output(args)
    check_output_path(output, [args.params, args.csv])
    if args.start_now and args.message != 'trajectory':
        raise CliError('--start-now applies to --message trajectory only')
    if args.duration is None:
        excitation = args.profile == 'excitation'
        args.duration = EXCITATION_DURATION_S if excitation else DEFAULT_DURATION_S
    p = args.points_per_message
    note = ''
    try:
        if args.csv is not None:
            from stewart_dynamics.trajectories.csv_setpoints import read_csv_setpoints

            batch = read_csv_setpoints(Path(args.csv), DEFAULT_START_NS, args.frame_id)
            blocks = iter([batch])
            t = batch.times
            args.duration, args.rate = float(t[-1] - t[0]), (len(t) - 1) / float(t[-1] - t[0])
        elif args.profile == 'excitation':
            batch, note = _excitation(args)
            blocks = iter([batch])
        else:  # blocks of whole messages: ~10 000 setpoints, bounded memory for any duration
            blocks = paper_trajectory_blocks(
                args.rate, args.duration, block=max(1, 10_000 // p) * p, frame_id=args.frame_id,
                **_paper_options(args),
            )
    except ValueError as exc:
        raise CliError(str(exc)) from None
    count = [0]

    def counted():
        for b in blocks:
            count[0] += len(b)
            yield b

    out = write_setpoint_blocks(Path(output), counted(), args.message, p,
                                start_now=args.start_now)
    print(
        f'trajectory: {count[0]} setpoints at {args.rate:g} Hz over {args.duration:g} s -> {out}'
    )
    if note:
        print(note)
    return 0


def _paper_options(args: argparse.Namespace) -> dict:
    """Return the home and amplitude keywords of the paper trajectory from the options."""
    options = {}
    if args.amplitude is not None:
        options['amplitude'] = tuple(args.amplitude)
    if args.home or _other_params(args):
        from stewart_dynamics.feedforward.param_file import load_config

        params = load_config(args.params).params
        options['home'] = tuple(params.home_position)
        options['angles_deg'] = tuple(math.degrees(a) for a in params.home_orientation)
    return options


def _excitation(args: argparse.Namespace):
    """Return the excitation batch and the line describing it (limits from ``--params``)."""
    from stewart_dynamics.feedforward.setpoints import SetpointBatch
    from stewart_dynamics.feedforward.param_file import load_config
    from stewart_dynamics.identification.excitation import (
        LIMIT_NAMES,
        multisine_excitation,
        optimize_excitation,
    )

    config = load_config(args.params)
    joints = (
        (config.limits.base_max_angle, config.limits.platform_max_angle)
        if args.max_joint_angles is None
        else tuple(map(math.radians, args.max_joint_angles))
    )
    limits = {
        'leg_limits': (config.limits.leg_length_min, config.limits.leg_length_max),
        'joint_limits': joints,
        'max_condition': config.limits.max_condition_number,
        'max_leg_speed': args.max_leg_speed,
        'max_motor_torque': args.max_motor_torque,
    }
    before = ''
    if args.optimize:
        opt = optimize_excitation(config.params, duration=args.duration, rate=args.rate,
                                  **limits)
        ex = opt.trajectory
        before = (f', optimised from condition {opt.initial_condition:.4g} to '
                  f'{opt.condition:.4g} on one period ({opt.evaluations} designs)')
    else:
        ex = multisine_excitation(config.params, duration=args.duration, rate=args.rate,
                                  **limits)
    stamps = DEFAULT_START_NS + (ex.time * 1e9).round().astype('int64')
    batch = SetpointBatch.from_vectors(stamps, *ex.state(), frame_id=args.frame_id)
    limited = ''
    if ex.limited_by:
        limited = f' (limited by {" and ".join(LIMIT_NAMES[k] for k in ex.limited_by)})'
    note = (
        f'excitation: period {ex.period:g} s, scale {ex.scale:.3g}{limited}, legs '
        f'[{ex.leg_range[0]:.4f}, {ex.leg_range[1]:.4f}] m, joint angles up to '
        f'{math.degrees(ex.joint_range[0]):.1f} / {math.degrees(ex.joint_range[1]):.1f} deg, '
        f'regressor condition number {ex.regressor_condition:.4g} (rank {ex.regressor_rank})'
        f'{before}'
    )
    return batch, note

"""``stewart-dynamics trajectory``: write the paper's section 8 setpoint stream as a bag."""

from __future__ import annotations

import argparse
from pathlib import Path

from stewart_dynamics.tools.cli.common import CliError, default_file, positive, positive_int
from stewart_dynamics.tools.trajectory import (
    DEFAULT_DURATION_S,
    DEFAULT_FRAME_ID,
    DEFAULT_RATE_HZ,
    paper_trajectory_blocks,
)

__all__ = ['add_parser', 'run']


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``trajectory`` verb to the subcommands ``sub``."""
    t = sub.add_parser(
        'trajectory',
        help="write the paper's section 8 setpoint stream as a bag",
        description='Write the section 8 trajectory (constant orientation Rx(15)Ry(10)Rz(5) deg, '
        'figure-of-eight around p_C = [0, 0, 0.78] m with quintic timing; docs/tools.md) to a '
        'bag, block by block (bounded memory for any duration).',
    )
    t.add_argument(
        '--output',
        '-o',
        default=str(default_file('bags/paper_trajectory')),
        help='rosbag2 directory, or a bare .mcap file if it ends in .mcap (default: %(default)s)',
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
        default=DEFAULT_DURATION_S,
        help='duration [s] (default: %(default)g); rate*duration+1 setpoints',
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
        '--points-per-message',
        type=positive_int,
        default=100,
        help='setpoints per MultiDOFJointTrajectory message (default: %(default)s)',
    )
    t.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Write the bag and say how many setpoints it holds."""
    from stewart_dynamics.tools.live import write_setpoint_blocks

    p = args.points_per_message
    try:  # blocks of whole messages: ~10 000 setpoints, memory bounded whatever the duration
        blocks = paper_trajectory_blocks(
            args.rate, args.duration, block=max(1, 10_000 // p) * p, frame_id=args.frame_id
        )
    except ValueError as exc:
        raise CliError(str(exc)) from None
    count = [0]

    def counted():
        for b in blocks:
            count[0] += len(b)
            yield b

    out = write_setpoint_blocks(Path(args.output), counted(), args.message, p)
    print(
        f'trajectory: {count[0]} setpoints at {args.rate:g} Hz over {args.duration:g} s -> {out}'
    )
    return 0

"""``stewart-dynamics replay``: a setpoint bag offline through the node's pipeline (no DDS)."""

from __future__ import annotations

import argparse
from pathlib import Path

from stewart_dynamics.tools.cli.common import add_params_option

__all__ = ['add_parser', 'run']


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``replay`` verb to the subcommands ``sub``."""
    r = sub.add_parser(
        'replay',
        help="offline: run the node's pipeline on a setpoint bag and write its outputs",
        description='Feed the input messages of a bag (the three setpoint topics and/or '
        "/platform/trajectory_setpoint), in log-time order, to the node's pipeline (stamp "
        'order, synchronisation with the log time as receive time, input checks, the core, '
        'output checks), write /legs/feedforward and /legs/effort_command, print the counts by '
        'reason (the /diagnostics keys) and the actuator sizing summary. No DDS.',
    )
    r.add_argument('input', help='setpoint bag (rosbag2 directory or .mcap)')
    add_params_option(r)
    r.add_argument('--output', '-o', required=True, help='output bag (directory, or .mcap file)')
    r.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Replay, print the summary; bad setpoints inside the bag are counted (exit 0)."""
    from stewart_dynamics.tools.replay import replay_bag

    summary = replay_bag(Path(args.input), Path(args.params), Path(args.output))
    print(summary.text())
    print(f'replay: wrote {summary.output}')
    return 0

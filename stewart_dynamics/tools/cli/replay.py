"""``stewart-dynamics replay``: a setpoint bag offline through the node's pipeline (no DDS)."""

from __future__ import annotations

import argparse
from pathlib import Path
import sys

from stewart_dynamics.tools.cli.common import add_namespace_option, add_params_option, PROG

__all__ = ['add_parser', 'run']


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``replay`` verb to the subcommands ``sub``."""
    r = sub.add_parser(
        'replay',
        help="offline: run the node's pipeline on a setpoint bag and write its outputs",
        description='Feed the input messages of a bag (the three setpoint topics and/or '
        "NS/platform/trajectory_setpoint), in log-time order, to the node's pipeline (stamp "
        'order, synchronisation with the log time as receive time, input checks, the core, '
        'output checks), write NS/legs/feedforward and NS/legs/effort_command as they come, '
        'print the counts by reason (the /diagnostics keys), the actuator sizing summary and '
        'the throughput. No DDS. Any bag shape: a rosbag2 directory (mcap or sqlite3, split, '
        'compressed), a bare .mcap or .db3, an unfinished .mcap (what it holds, with a warning). '
        'An output that is the input, inside it or containing it is refused.',
    )
    r.add_argument('input', help='setpoint bag (rosbag2 directory, .mcap or .db3)')
    add_params_option(r)
    r.add_argument('--output', '-o', required=True, help='output bag (directory, or .mcap file)')
    add_namespace_option(
        r,
        'read NS/platform/... and write NS/legs/... (other topics are ignored; default: the '
        'root namespace)',
    )
    r.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Replay, print the summary; bad setpoints inside the bag are counted (exit 0)."""
    from stewart_dynamics.tools.replay import replay_bag

    summary = replay_bag(
        Path(args.input),
        Path(args.params),
        Path(args.output),
        namespace=args.namespace,
        keep_outputs=False,
    )
    for warning in summary.warnings:
        print(f'{PROG} replay: warning: {warning}', file=sys.stderr)
    print(summary.text())
    print(f'replay: wrote {summary.output}')
    print(summary.throughput())
    return 0

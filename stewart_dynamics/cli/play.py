"""``stewart-dynamics play``: publish a setpoint bag to a running node and record its outputs."""

from __future__ import annotations

import argparse
from pathlib import Path

from stewart_dynamics.cli.common import (
    add_namespace_option,
    EXIT_MISMATCH,
    non_negative,
    positive,
)

__all__ = ['add_parser', 'run', 'add_live_options']


def add_live_options(
    parser: argparse.ArgumentParser, timeout: float, grace: float = 5.0
) -> None:
    """Add the options of a live run: ``--rate-factor``, ``--timeout``, ``--grace``, namespace."""
    parser.add_argument(
        '--rate-factor',
        type=positive,
        default=1.0,
        help='playback speed factor (default: %(default)g)',
    )
    parser.add_argument(
        '--timeout',
        type=positive,
        default=timeout,
        help='wait at most this long for the node [s] (default: %(default)g)',
    )
    parser.add_argument(
        '--grace',
        type=non_negative,
        default=grace,
        help='after the last setpoint, wait at most this long for the node to settle: every '
        'output received, its /diagnostics counts final [s] (default: %(default)g)',
    )
    add_namespace_option(parser)


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``play`` verb to the subcommands ``sub``."""
    pl = sub.add_parser(
        'play',
        help='live: publish a setpoint bag to a running node and record its outputs',
        description="Publish the bag's input messages, as recorded, to a running "
        'stewart_feedforward node at their recorded timing (scaled by --rate-factor), record '
        'legs/feedforward and legs/effort_command to OUT, report the counts by reason from the '
        "node's /diagnostics, unanswered and lost setpoints and the latency. The bag is read "
        'and the recording written as the play goes (bounded memory). With --namespace NS the '
        'node is NS/stewart_feedforward and the bag is read under NS/platform/... (or, if it '
        'has none, the root names); the recording uses the names the bag was read under. An '
        'output that is the input, inside it or containing it is refused.',
    )
    pl.add_argument('input', help='setpoint bag')
    pl.add_argument('--output', '-o', required=True, help='recording (directory, or .mcap file)')
    add_live_options(pl, timeout=15.0)
    pl.add_argument(
        '--plant-log',
        metavar='BAG',
        help='also record the plant node (stewart_sim_node) in the namespace: '
        "motors/joint_states, legs/joint_states and platform/pose, as a robot's log for "
        '`identify`; waits --timeout for the plant node first',
    )
    pl.add_argument(
        '--strict',
        action='store_true',
        help='exit 1 if any setpoint of the bag got no output (refused, dropped or lost)',
    )
    pl.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """
    Play, print the report; exit 1 if the node answered none of the setpoints.

    ``--strict``: exit 1 as soon as one setpoint got no output.
    """
    import contextlib

    from stewart_dynamics.live.player import play
    from stewart_dynamics.paths import check_output_path

    plant_log = None
    if args.plant_log:
        from stewart_dynamics.live.closed_loop import recording_plant

        check_output_path(args.plant_log, [args.input, args.output])
        plant_log = recording_plant(args.plant_log, args.namespace, args.timeout)
    with plant_log or contextlib.nullcontext() as rec:
        report = play(
            Path(args.input),
            Path(args.output),
            rate_factor=args.rate_factor,
            discovery_timeout=args.timeout,
            grace=args.grace,
            namespace=args.namespace,
        )
        if rec is not None:
            complete = rec.wait_for_count(report.received, args.grace)
    print(report.text())
    if rec is not None:
        counts = ', '.join(f'{n} {k}' for k, n in rec.counts().items())
        print(f'  plant log: {counts} -> {args.plant_log}' + (
            '' if complete else f' (fewer than the {report.received} setpoints answered: '
            'the plant node lost commands or is not in lock-step)'))
    if report.answered_none or (args.strict and report.unanswered):
        return EXIT_MISMATCH
    return 0

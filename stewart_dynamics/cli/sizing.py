"""``stewart-dynamics sizing``: the merged sizing report of many bags (no output written)."""

from __future__ import annotations

import argparse

from stewart_dynamics.cli.common import add_fleet_options, add_namespace_option, add_params_option

__all__ = ['add_parser', 'run']


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``sizing`` verb to the subcommands ``sub``."""
    r = sub.add_parser(
        'sizing',
        help="offline: the actuator sizing of many bags through the node's pipeline, merged",
        description="Replay every bag (paths or glob patterns) through the node's pipeline, as "
        '`replay` does, without writing outputs, and print one merged report: the totals and '
        'the counts by reason over all bags, per leg and per motor the worst case over all bags '
        '(length range, peak and RMS force, peak power and rate; peak and RMS torque, peak '
        'speed, current and shaft power, the smallest joint-limit margins) with the bag and '
        'the stamp where it happened. A bag that fails (missing, corrupt, wrong topics) is '
        'reported with its reason and the others go on; exit 2 if any failed. In parallel with '
        '--jobs N (local cores) or --scheduler ADDRESS (a Dask cluster). See docs/fleet.md.',
    )
    r.add_argument('input', nargs='+', help='setpoint bags (paths or glob patterns)')
    add_params_option(r)
    add_namespace_option(r, 'read NS/platform/... (default: the root namespace)')
    add_fleet_options(r)
    r.add_argument(
        '--json',
        action='store_true',
        help='print the report as one JSON object on stdout (SI units, angles in rad, stamps in '
        'ns), for scripts, instead of the text',
    )
    r.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Replay the bags without output, print the merged report (exit 2 if any bag failed)."""
    from stewart_dynamics.cli.replay import run_fleet_command

    return run_fleet_command(args, None, 'sizing')

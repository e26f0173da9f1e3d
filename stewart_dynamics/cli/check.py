"""``stewart-dynamics check``: the first check of a parameter file (home, margins, mistakes)."""

from __future__ import annotations

import argparse
import sys

from stewart_dynamics.cli.common import add_params_option, EXIT_BAD_INPUT, PROG

__all__ = ['add_parser', 'run']


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``check`` verb to the subcommands ``sub``."""
    p = sub.add_parser(
        'check',
        help='check a parameter file: home pose, joint angles, conditioning, margins, mistakes',
        description='Print the machine at the home pose of the parameter file (home.position, '
        'home.orientation): leg lengths, U- and S-joint angles, static forces, conditioning and '
        'the margin to every limit. Exit 2 with one line per mistake on stderr for a file whose '
        'limits exclude its own home, an actuator.zero_length outside leg_length_limits, a '
        "screw lead or gear ratio outside any plausible range, or a name in the node's own "
        'section (key ending in stewart_feedforward) that is no parameter (a typo the node '
        "would only warn about); other nodes' sections are ignored.",
    )
    add_params_option(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the report; print the mistakes and return 2 if there are any."""
    from stewart_dynamics.errors import ToolError
    from stewart_dynamics.feedforward.param_file import load_config
    from stewart_dynamics.offline.machine import machine_report, parameter_file_problems

    config = load_config(args.params)
    problems = parameter_file_problems(args.params, config)
    try:
        print(machine_report(config).text())
    except ToolError:
        pass  # a home pose the model refuses is one of the problems
    for w in config.params.warnings:
        print(f'{PROG} check: warning: {w}', file=sys.stderr)
    for line in problems:
        print(f'{PROG} check: error: {line}', file=sys.stderr)
    if problems:
        return EXIT_BAD_INPUT
    print(f'check: {args.params}: ok')
    return 0

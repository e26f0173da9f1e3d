"""``stewart-dynamics compare``: two output bags, stamp by stamp."""

from __future__ import annotations

import argparse

from stewart_dynamics.tools.cli.common import CliError, EXIT_MISMATCH, non_negative

__all__ = ['add_parser', 'run']


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``compare`` verb to the subcommands ``sub``."""
    c = sub.add_parser(
        'compare',
        help='compare two output bags stamp by stamp',
        description='Compare /legs/feedforward of two bags by header.stamp (position, velocity, '
        'effort; names, frame) and /legs/effort_command in order. Exit 1 on any mismatch or '
        'missing stamp.',
    )
    c.add_argument('a', help='first output bag')
    c.add_argument('b', help='second output bag (the reference for rtol)')
    c.add_argument(
        '--rtol', type=non_negative, default=1e-6, help='relative tolerance (default: %(default)g)'
    )
    c.add_argument(
        '--atol', type=non_negative, default=1e-9, help='absolute tolerance (default: %(default)g)'
    )
    c.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Compare and print the report; exit 1 on a mismatch."""
    from stewart_dynamics.tools import bags
    from stewart_dynamics.tools.compare import compare_feedforward, format_compare

    a = bags.read_feedforward(args.a)
    b = bags.read_feedforward(args.b)
    for path, ff in ((args.a, a), (args.b, b)):
        if len(ff) == 0:  # two empty bags would trivially "match"
            raise CliError(f'{path}: /legs/feedforward holds no messages')
    res = compare_feedforward(a, b, args.rtol, args.atol)
    print(format_compare(res, str(args.a), str(args.b), args.rtol, args.atol))
    return 0 if res.ok else EXIT_MISMATCH

"""``stewart-dynamics compare``: two output bags, stamp by stamp."""

from __future__ import annotations

import argparse

from stewart_dynamics.cli.common import (
    add_namespace_option,
    CliError,
    EXIT_MISMATCH,
    non_negative,
)

__all__ = ['add_parser', 'run']


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``compare`` verb to the subcommands ``sub``."""
    c = sub.add_parser(
        'compare',
        help='compare two output bags stamp by stamp',
        description='Compare NS/legs/feedforward of two bags by header.stamp (position, '
        'velocity, effort; names, frame) and NS/legs/effort_command in order, and the motor '
        'outputs (NS/motors/...) that both bags carry alike. Exit 1 on any '
        'mismatch or missing stamp. Streams both bags (a merge by stamp): two one-hour bags '
        'compare in bounded memory.',
    )
    c.add_argument('a', help='first output bag')
    c.add_argument('b', help='second output bag (the reference for rtol)')
    c.add_argument(
        '--rtol', type=non_negative, default=1e-6, help='relative tolerance (default: %(default)g)'
    )
    c.add_argument(
        '--atol', type=non_negative, default=1e-9, help='absolute tolerance (default: %(default)g)'
    )
    add_namespace_option(c, 'compare NS/legs/... (default: the root namespace)')
    c.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Compare and print the report; exit 1 on a mismatch."""
    from stewart_dynamics.feedforward import topics
    from stewart_dynamics.offline.compare import compare_bags, format_compare

    res = compare_bags(args.a, args.b, args.rtol, args.atol, args.namespace)
    name = topics.absolute(topics.JOINT_STATE, args.namespace)
    for path, n in ((args.a, res.n_a), (args.b, res.n_b)):
        if n == 0:  # two empty bags would trivially "match"
            raise CliError(f'{path}: {name} holds no messages')
    print(format_compare(res, str(args.a), str(args.b), args.rtol, args.atol))
    return 0 if res.ok else EXIT_MISMATCH

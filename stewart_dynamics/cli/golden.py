"""``stewart-dynamics golden``: re-record the golden bag through the live node."""

from __future__ import annotations

import argparse
from pathlib import Path
import tempfile

from stewart_dynamics.cli.common import CliError, PROG
from stewart_dynamics.cli.demo import add_run_parser, run_live_from_args

__all__ = ['add_parser', 'run']

#: The recording must equal the offline replay to these tolerances to become the golden bag.
GOLDEN_RTOL = 1e-9
GOLDEN_ATOL = 1e-12


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``golden`` verb to the subcommands ``sub``."""
    text = 're-record the golden bag bags/paper_feedforward through the live node'
    more = (' The golden bag is replaced only if every setpoint was answered and the recording '
            'equals the offline replay within 1e-9 relative.')
    g = add_run_parser(sub, 'golden', text, more)
    g.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Record, check against the offline replay, replace the golden bag (or leave it)."""
    from stewart_dynamics.offline.compare import compare_bags, format_compare
    from stewart_dynamics.live.runs import replace_golden
    from stewart_dynamics.offline.replay import replay_bag

    golden = Path(args.golden)
    with tempfile.TemporaryDirectory(prefix='stewart_golden_') as tmp:
        tmpd = Path(tmp)
        report = run_live_from_args(args, tmpd / 'live', tmpd)
        print(report.text())
        if report.unanswered or report.unexpected or report.duplicates or report.lost:
            raise CliError(
                f'{len(report.unanswered)} setpoint(s) unanswered, {len(report.unexpected)} '
                f'unexpected: golden bag {golden} left unchanged'
            )
        replay_bag(Path(args.trajectory), Path(args.params), tmpd / 'replay')
        cmp = compare_bags(tmpd / 'live', tmpd / 'replay', GOLDEN_RTOL, GOLDEN_ATOL)
        print(format_compare(cmp, 'live', 'offline replay', GOLDEN_RTOL, GOLDEN_ATOL))
        if not cmp.ok:
            raise CliError(
                f'the live node disagrees with the offline replay: golden bag {golden} left '
                'unchanged'
            )
        replace_golden(tmpd / 'live', golden)
    print(f'{PROG} golden: wrote {golden}')
    return 0

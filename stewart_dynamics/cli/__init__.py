"""
The ``stewart-dynamics`` command: setpoint bags, offline replay, live play, compare, plot, demo.

Verbs (``stewart-dynamics VERB --help`` for each), one module each under this package::

    trajectory --output DIR|FILE.mcap [--rate HZ] [--duration S] [--message trajectory]
    replay IN [--params P.yaml] --output OUT     offline: the node's pipeline on every message
    replay BAG... --output-dir DIR [--jobs N | --scheduler ADDRESS]   many bags, one report
    sizing BAG... [--json] [--jobs N | --scheduler ADDRESS]   the merged sizing of many bags
    simulate IN [--params MODEL.yaml] [--plant PLANT.yaml] --output OUT [--kp KP --kd KD]
             [--no-feedforward] [--noise encoder=S,speed=S,torque=S,seed=N]   closed loop, MuJoCo
    play IN --output OUT [--rate-factor F]       live: through a running stewart_feedforward node
    compare A B [--rtol R] [--atol A]            two output bags, stamp by stamp
    plot SETPOINTS [--feedforward OUT] --output FIG.png
    demo                                         trajectory -> node -> record -> compare -> plot
    golden                                       re-record bags/paper_feedforward through the node
    identify LOG --params START --output ID.yaml [--validate LOG2]   parameters from a log
    urdf [--params P] [--output FILE]            the machine as a URDF (robot_description)
    check [--params P]                           home pose, margins, the file's mistakes
    show [--params P] [--pose X Y Z A B G] --output FIG.png   a picture of the machine

Exit status: 0 success; 1 ``compare``/``demo`` found a mismatch, or ``play --strict``: a setpoint
got no output; 2 bad input (missing path, corrupt bag, wrong topics or types, bad parameters, no
node answering, an output path that is an input, inside it or containing it) -- a one-line error on
stderr and no output file left behind; 130 interrupted; 141 stdout was closed by its reader (e.g.
``| head``: the command ends quietly, as if killed by SIGPIPE).

This module only assembles the parser and maps errors to exit codes; each verb module parses its
arguments and prints, the work is done by library functions
(:mod:`stewart_dynamics.offline.replay`, :mod:`~stewart_dynamics.offline.compare`,
:mod:`~stewart_dynamics.offline.sizing`, :mod:`~stewart_dynamics.live.runs`,
:mod:`stewart_dynamics.live.player`) that tests call directly.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Optional, Sequence

from stewart_dynamics.cli import (
    check,
    compare,
    demo,
    golden,
    identify,
    play,
    plot,
    replay,
    show,
    simulate,
    sizing,
    trajectory,
    urdf,
)
from stewart_dynamics.cli.common import (
    CliError,
    EXIT_BAD_INPUT,
    EXIT_BROKEN_PIPE,
    EXIT_INTERRUPTED,
    EXIT_MISMATCH,
    PROG,
)
from stewart_dynamics.errors import ToolError

__all__ = ['main', 'build_parser', 'CliError', 'PROG', 'EXIT_MISMATCH', 'EXIT_BAD_INPUT']

#: The verbs, in the order of ``--help``.
VERBS = (
    trajectory, replay, sizing, simulate, identify, play, compare, plot, demo, golden, urdf, check,
    show,
)


def build_parser() -> argparse.ArgumentParser:
    """Return the parser of every verb."""
    p = argparse.ArgumentParser(
        prog=PROG,
        description=(
            'Tools of the stewart_dynamics feedforward: setpoint bags, offline replay, live play '
            'through the stewart_feedforward node, comparison, plots and the demo. Bags are '
            'rosbag2 directories (metadata.yaml + one .mcap) or bare .mcap files, CDR with '
            'ros2msg schemas.'
        ),
        epilog='Exit status: 0 ok, 1 mismatch, 2 bad input, 130 interrupted.',
    )
    sub = p.add_subparsers(dest='command', metavar='COMMAND', required=True)
    for verb in VERBS:
        verb.add_parser(sub)
    return p


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the console script ``stewart-dynamics``; return the exit status."""
    args = build_parser().parse_args(argv)
    try:
        code = int(args.func(args) or 0)
        sys.stdout.flush()  # a closed pipe shows here, not at exit
        return code
    except BrokenPipeError:
        return _closed_stdout()
    except ToolError as exc:
        print(f'{PROG} {args.command}: error: {exc}', file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f'{PROG} {args.command}: interrupted', file=sys.stderr)
        return EXIT_INTERRUPTED


def _closed_stdout() -> int:
    """
    End quietly when the reader of stdout went away (``stewart-dynamics replay ... | head``).

    Python would report the BrokenPipeError again when it flushes stdout at exit: point stdout at
    /dev/null first. The exit status is the shell's for a command killed by SIGPIPE.
    """
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # no real file descriptor (captured output)
        pass
    return EXIT_BROKEN_PIPE

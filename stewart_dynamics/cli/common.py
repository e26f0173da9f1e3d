"""
What every verb of ``stewart-dynamics`` shares: errors, exit codes, argument types, default files.

The argument types are written once, on the core's one checked-number helper
(:func:`~stewart_dynamics.model.parameters.checked_number`), so that an option and a parameter are
refused by the same rule. No verb imports ROS, mcap or matplotlib at module level: ``--help`` and
the offline verbs stay light.
"""

from __future__ import annotations

import argparse
import re
from typing import Callable, Optional

from stewart_dynamics.errors import ToolError
from stewart_dynamics.feedforward.topics import normalize_namespace
from stewart_dynamics.model.parameters import checked_number, ParameterError
from stewart_dynamics.paths import default_params

__all__ = [
    'PROG',
    'EXIT_OK',
    'EXIT_MISMATCH',
    'EXIT_BAD_INPUT',
    'EXIT_INTERRUPTED',
    'EXIT_BROKEN_PIPE',
    'CliError',
    'number_type',
    'positive',
    'positive_int',
    'non_negative',
    'namespace_type',
    'add_params_option',
    'add_namespace_option',
    'scheduler_address',
    'add_fleet_options',
]

PROG = 'stewart-dynamics'
#: Exit codes (docs/tools.md): success, a mismatch (compare, demo, play --strict), bad input.
EXIT_OK = 0
EXIT_MISMATCH = 1
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130
#: stdout closed by its reader (``| head``): quiet, as a command killed by SIGPIPE.
EXIT_BROKEN_PIPE = 141


class CliError(ToolError):
    """A user-facing error of a command (one line, exit status 2)."""


def number_type(
    what: str,
    min_value: Optional[float] = None,
    exclusive_min: bool = False,
    integer: bool = False,
) -> Callable[[str], float]:
    """
    Return an argparse ``type=`` that reads a finite number (or integer) checked by the core.

    ``what`` completes "must be ..." in the error (e.g. ``'a positive number'``).
    """

    def parse(text: str) -> float:
        try:
            value = int(text) if integer else float(text)
        except ValueError:
            kind = 'an integer' if integer else 'a number'
            raise argparse.ArgumentTypeError(f'{text!r} is not {kind}') from None
        try:
            checked_number('argument', value, '', min_value, None, exclusive_min)
        except ParameterError:
            raise argparse.ArgumentTypeError(f'{text!r} must be {what}') from None
        return value

    return parse


positive = number_type('a positive number', 0.0, exclusive_min=True)
positive_int = number_type('a positive integer', 1, integer=True)
non_negative = number_type('a non-negative number', 0.0)


def namespace_type(text: str) -> str:
    """Read a ROS namespace (``''`` or ``/`` the root, ``/a/b``) as ``''`` or ``'/a/b'``."""
    try:
        return normalize_namespace(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_params_option(parser: argparse.ArgumentParser, default: bool = True) -> None:
    """Add ``--params`` (a ROS 2 parameter file of the node; default: the package's)."""
    if default:
        parser.add_argument(
            '--params',
            default=str(default_params()),
            help='ROS 2 parameter file of the node (default: %(default)s)',
        )
    else:
        parser.add_argument(
            '--params',
            help='ROS 2 parameter file of the node (default: config/stewart_platform.yaml)',
        )


def add_namespace_option(parser: argparse.ArgumentParser, text: Optional[str] = None) -> None:
    """Add ``--namespace NS`` (the node's ROS namespace; the root by default)."""
    parser.add_argument(
        '--namespace',
        metavar='NS',
        type=namespace_type,
        default='',
        help=text
        or 'ROS namespace of the node: its topics are NS/platform/... and NS/legs/... '
        '(default: the root namespace)',
    )


_ADDRESS = re.compile(r'^((tcp|tls|ucx|ws|wss)://)?[A-Za-z0-9_.\-\[\]:]+:[0-9]{1,5}$')


def scheduler_address(text: str) -> str:
    """Read a Dask scheduler address (``tcp://host:8786``, ``host:8786``, ``tls://...``)."""
    if not _ADDRESS.match(text.strip()):
        raise argparse.ArgumentTypeError(
            f'{text!r} is not a scheduler address (tcp://HOST:PORT or HOST:PORT)'
        )
    return text.strip()


def add_fleet_options(parser: argparse.ArgumentParser) -> None:
    """Add ``--jobs N`` and ``--scheduler ADDRESS`` (many bags in parallel, docs/fleet.md)."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument(
        '--jobs',
        '-j',
        type=positive_int,
        metavar='N',
        help='replay the bags on N local worker processes (a Dask local cluster; default: one '
        'bag after the other in this process)',
    )
    group.add_argument(
        '--scheduler',
        type=scheduler_address,
        metavar='ADDRESS',
        help='replay the bags on the workers of a running Dask scheduler (tcp://HOST:PORT); the '
        'workers need this package and must see the bags (and --output-dir) at the same paths',
    )

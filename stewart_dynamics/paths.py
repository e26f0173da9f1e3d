"""
The package's files and the rule that an output never replaces an input (no ROS, no NumPy).

:func:`check_output_path` is the one output guard: every verb and every library function that
writes a file or a bag checks its output with it first. :func:`default_file` finds a file of the
package (``config/stewart_platform.yaml``) in the source checkout, else in the installed share.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Iterable, Optional, Union

from stewart_dynamics.errors import ToolError

__all__ = [
    'OutputPathError',
    'check_output_path',
    'repo_root',
    'default_file',
    'default_params',
]

PathLike = Union[str, 'os.PathLike[str]']


class OutputPathError(ToolError):
    """An output path that is an input, inside one or contains one (one line, exit 2)."""


def _same_file(a: Path, b: Path) -> bool:
    if a == b:
        return True
    if a.exists() and b.exists():
        try:
            return os.path.samefile(a, b)
        except OSError:
            return False
    return False


def _real(path: PathLike) -> Path:
    return Path(os.path.realpath(os.path.abspath(os.fspath(path))))


def check_output_path(
    output: PathLike, inputs: Iterable[Optional[PathLike]], file_output: bool = False
) -> None:
    """
    Refuse ``output`` if it is an input, inside one, contains one, or of the wrong kind.

    Paths are compared after resolving symbolic links (and, for existing files, by identity, so a
    hard link is the same file); an input that is None is skipped. The kind: with
    ``file_output`` the output is one file (a figure, a parameter file), else a bag: a bare
    ``.mcap`` file or a rosbag2 directory. An existing path of the other kind (a directory for a
    file, a file for a directory bag) and a parent that is not a directory are refused too.
    Raises :class:`OutputPathError`; nothing is touched.
    """
    out = _real(output)
    for inp in inputs:
        if inp is None:
            continue
        src = _real(inp)
        if _same_file(out, src):
            raise OutputPathError(f'output {output} is the input {inp}: refused (input untouched)')
        if src in out.parents:
            raise OutputPathError(
                f'output {output} is inside the input {inp}: refused (input untouched)'
            )
        if out in src.parents:
            raise OutputPathError(
                f'output {output} contains the input {inp}: refused (input untouched)'
            )
    wants_file = file_output or out.suffix == '.mcap'
    if wants_file and out.is_dir():
        raise OutputPathError(
            f'output {output} is an existing directory, not a file: refused (untouched)'
        )
    if not wants_file and out.exists() and not out.is_dir():
        raise OutputPathError(
            f'output {output} is an existing file, not a bag directory: refused (untouched)'
        )
    parent = out.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise OutputPathError(f'output {output}: {parent} is not a directory: refused')


def repo_root() -> Path:
    """Return the source checkout this module lives in (``stewart_dynamics/..``)."""
    return Path(__file__).resolve().parents[1]


def _share_dir() -> Optional[Path]:
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory('stewart_dynamics'))
    except Exception:  # noqa: BLE001 - not installed / no AMENT_PREFIX_PATH
        return None


def default_file(rel: str) -> Path:
    """Return ``rel`` (``config/stewart_platform.yaml``) in the checkout, else in the share."""
    p = repo_root() / rel
    if p.exists():
        return p
    share = _share_dir()
    if share is not None and (share / rel).exists():
        return share / rel
    return p


def default_params() -> Path:
    """Return the default parameter file, ``config/stewart_platform.yaml``."""
    return default_file('config/stewart_platform.yaml')

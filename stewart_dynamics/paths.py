"""
The package's files and the rule that an output never replaces an input (no ROS, no NumPy).

:func:`check_output_path` is the one output guard: every verb and every library function that
writes a file or a bag checks its output with it first; :func:`atomic_write` writes a text file
so that a reader sees the old file or the new one, never a part. :func:`default_file` finds a
file of the package (``config/stewart_platform.yaml``) in the source checkout, else in the
installed share.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Iterable, Optional, Union

from stewart_dynamics.errors import ToolError

__all__ = [
    'OutputPathError',
    'check_output_path',
    'atomic_write',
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
    Refuse ``output`` if it is one of ``inputs``, lies inside one or contains one.

    Paths are compared after resolving symbolic links (and, for existing files, by identity, so a
    hard link is the same file); an input that is None is skipped. With ``file_output`` (the
    output is one file, e.g. a parameter file) an existing directory at ``output`` is refused too.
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
    if file_output and out.is_dir():
        raise OutputPathError(
            f'output {output} is an existing directory, not a file: refused (untouched)'
        )


def atomic_write(path: PathLike, text: str) -> None:
    """
    Write ``text`` to the file ``path`` atomically: a temporary file beside it, then a rename.

    The parent directories are created. On any error the temporary file is removed and the
    previous file at ``path`` (if any) is untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f'.{path.name}.tmp{os.getpid()}')
    try:
        tmp.write_text(text)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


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

"""
The package's files, the rule that an output never replaces an input, the atomic write (no ROS).

:func:`check_output_path` is the one output guard: every verb and every library function that
writes a file or a bag checks its output with it first. :func:`atomic_path` is the one atomic
write: a file or a directory is written to a temporary sibling and renamed into place
(:func:`temporary_sibling`, :func:`replace_path`), so that a reader never sees half an output and
an error leaves nothing behind. :func:`default_file` finds a file of the package
(``config/stewart_platform.yaml``) in the source checkout, else in the installed share.
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path
import shutil
import tempfile
from typing import Iterable, Iterator, Optional, Union

from stewart_dynamics.errors import ToolError

__all__ = [
    'OutputPathError',
    'atomic_path',
    'check_output_path',
    'checked_output_dir',
    'replace_path',
    'temporary_sibling',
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


def checked_output_dir(output: PathLike) -> Path:
    """Return the directory ``output`` goes to; raise OutputPathError when it does not exist."""
    output = Path(output)
    parent = output.parent if str(output.parent) else Path('.')
    if not parent.is_dir():
        raise OutputPathError(f'{output}: output directory {parent} does not exist')
    return parent


def temporary_sibling(output: PathLike, directory: bool = False) -> Path:
    """
    Create and return a hidden temporary file (or ``directory``) next to ``output``.

    Its mode follows the umask, as a plain file or directory created there would have it. Raises
    OutputPathError when the directory of ``output`` does not exist.
    """
    output = Path(output)
    parent = checked_output_dir(output)
    prefix = f'.{output.name}.'
    if directory:
        tmp = Path(tempfile.mkdtemp(prefix=prefix, suffix='.tmp', dir=parent))
        mode = 0o777
    else:
        fd, name = tempfile.mkstemp(prefix=prefix, suffix='.tmp', dir=parent)
        os.close(fd)
        tmp, mode = Path(name), 0o666
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, mode & ~umask)
    return tmp


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    elif os.path.lexists(path):
        path.unlink()


def replace_path(src: PathLike, output: PathLike) -> Path:
    """
    Move ``src`` (a file or a directory) to ``output`` in one rename, replacing what is there.

    An existing directory at ``output`` is moved aside first, and back if the rename fails.
    """
    src, output = Path(src), Path(output)
    old = None
    if output.is_dir() and not output.is_symlink():
        old = output.with_name(f'.{output.name}.old.{os.getpid()}')
        os.rename(output, old)
    try:
        os.replace(src, output)
    except BaseException:
        if old is not None:
            os.rename(old, output)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return output


@contextlib.contextmanager
def atomic_path(output: PathLike, directory: bool = False) -> Iterator[Path]:
    """
    Yield a temporary sibling of ``output`` to write; on a clean exit it replaces ``output``.

    ``directory``: the sibling is an (empty) directory, else an (empty) file. On an exception it
    is removed and ``output`` is untouched.
    """
    tmp = temporary_sibling(output, directory)
    try:
        yield tmp
        replace_path(tmp, output)
    finally:
        _remove(tmp)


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

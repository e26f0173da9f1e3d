"""
The one atomic write (stewart_dynamics.paths): all of an output or nothing, never a temporary left.

A file and a directory are written through :func:`atomic_path`; an existing output (a file, a
directory bag) is replaced whole; an error inside the block, or a failing rename, leaves the old
output as it was and no temporary sibling.
"""

import os

import pytest

from stewart_dynamics import paths


def test_a_file_and_a_directory_are_written_whole(tmp_path):
    with paths.atomic_path(tmp_path / 'a.txt') as tmp:
        assert tmp.parent == tmp_path and tmp.name.startswith('.a.txt.') and tmp.is_file()
        assert not (tmp_path / 'a.txt').exists()
        tmp.write_text('one')
    assert (tmp_path / 'a.txt').read_text() == 'one'
    umask = os.umask(0)
    os.umask(umask)
    assert (tmp_path / 'a.txt').stat().st_mode & 0o777 == 0o666 & ~umask
    old = tmp_path / 'bag'
    old.mkdir()
    (old / 'old_0.mcap').write_text('old')
    with paths.atomic_path(old, directory=True) as tmp:
        assert tmp.is_dir()
        (tmp / 'new_0.mcap').write_text('new')
    assert sorted(os.listdir(old)) == ['new_0.mcap']
    assert sorted(os.listdir(tmp_path)) == ['a.txt', 'bag']


def test_an_error_leaves_the_old_output_and_no_temporary(tmp_path, monkeypatch):
    out = tmp_path / 'a.txt'
    out.write_text('old')
    with pytest.raises(RuntimeError):
        with paths.atomic_path(out) as tmp:
            tmp.write_text('half')
            raise RuntimeError('boom')
    assert out.read_text() == 'old' and os.listdir(tmp_path) == ['a.txt']
    bag = tmp_path / 'bag'
    bag.mkdir()
    (bag / 'x').write_text('old')

    def refuse(src, dst):
        raise OSError('disk full')

    monkeypatch.setattr(paths.os, 'replace', refuse)
    with pytest.raises(OSError, match='disk full'):
        with paths.atomic_path(bag, directory=True) as tmp:
            (tmp / 'x').write_text('new')
    assert (bag / 'x').read_text() == 'old'  # moved aside and back
    assert sorted(os.listdir(tmp_path)) == ['a.txt', 'bag']


def test_a_missing_output_directory_is_refused(tmp_path):
    with pytest.raises(paths.OutputPathError, match='output directory .* does not exist'):
        with paths.atomic_path(tmp_path / 'no' / 'a.txt'):
            pass  # pragma: no cover

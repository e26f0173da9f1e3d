"""
The docs and docstrings name what exists: modules, functions and test files that moved are found.

Every dotted name ``stewart_dynamics.x.y`` in the package's docstrings and comments, the docs, the
README, the tests and the benchmarks resolves to a module or an attribute; every path
``test/.../name.py`` they cite is a file of the repository; the user docs cite no issue numbers
(what an issue asked is said in words, the issue tracker is not the user's).
"""

import importlib
from pathlib import Path
import re

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOTTED = re.compile(r'(?<![\w/.])(stewart_dynamics(?:\.[A-Za-z_][A-Za-z0-9_]*)+)')
TEST_PATH = re.compile(r'(?<![\w/])(test/[A-Za-z0-9_/]+\.py)')
ISSUE = re.compile(r'(?<!scipy )\b[Ii]ssues? ?#?\d+')  # another project's tracker may be cited
#: Names written on purpose for something that does not exist (a test's own example).
NOT_REFERENCES = {
    'stewart_dynamics.model.bad',  # test_layers.py's example of a bad module
    'stewart_dynamics.x.y',
    'stewart_dynamics.kinematics.MIN_LEG_LENGTH',  # this file's examples of names that moved
    'stewart_dynamics.model.kinematics.NO_SUCH_NAME',
}


def _texts():
    files = sorted(
        list((ROOT / 'stewart_dynamics').rglob('*.py'))
        + list((ROOT / 'test').rglob('*.py'))
        + list((ROOT / 'benchmarks').glob('*.py'))
        + list((ROOT / 'docs').glob('*.md'))
        + [ROOT / 'README.md']
    )
    return [(f.relative_to(ROOT).as_posix(), f.read_text()) for f in files]


def resolves(name: str) -> bool:
    """Tell whether ``a.b.c`` is a module or an attribute chain under the longest module prefix."""
    parts = name.split('.')
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module('.'.join(parts[:i]))
        except ImportError:
            continue
        try:
            for attr in parts[i:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return False
        return True
    return False


def test_resolves_tells_a_moved_name_from_a_real_one():
    assert resolves('stewart_dynamics.model.kinematics.MIN_LEG_LENGTH')
    assert resolves('stewart_dynamics.paths')
    assert not resolves('stewart_dynamics.kinematics.MIN_LEG_LENGTH')  # the core before the move
    assert not resolves('stewart_dynamics.model.kinematics.NO_SUCH_NAME')


@pytest.mark.parametrize('where,text', _texts(), ids=lambda x: x if len(x) < 80 else '')
def test_every_dotted_name_resolves(where, text):
    names = {m.group(1).rstrip('.') for m in DOTTED.finditer(text)} - NOT_REFERENCES
    assert sorted(n for n in names if not resolves(n)) == [], where


@pytest.mark.parametrize('where,text', _texts(), ids=lambda x: x if len(x) < 80 else '')
def test_every_cited_test_file_exists(where, text):
    cited = {m.group(1) for m in TEST_PATH.finditer(text)}
    assert sorted(p for p in cited if not (ROOT / p).is_file()) == [], where


USER_DOCS = sorted(
    p.relative_to(ROOT).as_posix() for p in [ROOT / 'README.md', *(ROOT / 'docs').glob('*.md')]
)


@pytest.mark.parametrize('path', USER_DOCS)
def test_user_docs_cite_no_issue_numbers(path):
    found = ISSUE.findall((ROOT / path).read_text())
    assert found == [], f'{path}: {found}'


#: A file path in backticks: `offline/replay.py`, `test/offline/test_fleet.py`, `drive.py`.
BACKTICK_PATH = re.compile(r'`([A-Za-z0-9_./]+\.py)[`:\'\s]')


def _exists(path: str) -> bool:
    """Tell whether ``path`` is a file of the repository, the package or the suite."""
    if '/' in path:
        return any((ROOT / base / path).is_file() for base in ('.', 'stewart_dynamics', 'test'))
    if (ROOT / path).is_file():
        return True
    bases = ('stewart_dynamics', 'test', 'benchmarks', 'launch')
    return any(any((ROOT / base).rglob(path)) for base in bases)


@pytest.mark.parametrize('path', USER_DOCS)
def test_every_file_the_docs_name_exists(path):
    """A module that moved or merged (``tools/replay.py``, ``plot_stream.py``) is found stale."""
    named = {m.group(1) for m in BACKTICK_PATH.finditer((ROOT / path).read_text())}
    assert sorted(p for p in named if not _exists(p)) == [], path


def test_the_path_check_knows_the_old_layout():
    assert _exists('offline/replay.py') and _exists('drive.py') and _exists('setup.py')
    assert not _exists('tools/replay.py') and not _exists('plot_stream.py')


LINK = re.compile(r'\]\(([A-Za-z0-9_./-]*\.md)?#([^)\s]+)\)')


def slug(heading: str) -> str:
    """Return GitHub's anchor of a Markdown heading (lower case, punctuation out, '-' for ' ')."""
    text = re.sub(r'[^\w\- ]', '', heading.strip().lower())
    return text.replace(' ', '-')


def _anchors(path: Path) -> set:
    return {slug(h) for h in re.findall(r'^#+ (.+)$', path.read_text(), flags=re.M)}


def test_slug_is_githubs():
    assert slug('Bags: at the speed of the disk') == 'bags-at-the-speed-of-the-disk'
    assert slug('`replay BAG... --output-dir DIR`') == 'replay-bag---output-dir-dir'


@pytest.mark.parametrize('path', USER_DOCS)
def test_every_anchor_link_names_a_heading(path):
    src = ROOT / path
    broken = []
    for target, anchor in LINK.findall(src.read_text()):
        doc = (src.parent / target) if target else src
        if not doc.is_file() or anchor not in _anchors(doc):
            broken.append(f'{target}#{anchor}')
    assert broken == [], path

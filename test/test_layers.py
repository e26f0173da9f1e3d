"""
The folders of docs/architecture.md: imports go one way, rclpy only in ``node/`` and ``live/``.

Every import of every module is read with ``ast``, at module level and inside functions and
methods alike, and checked against what its folder may import: the package's folders below it
and the third-party packages of its capability. Two folders of one rank (``bags`` and
``trajectories``; ``offline``, ``simulation`` and ``identification``) do not import each other.
test_imports.py checks what importing actually loads.
"""

import ast
from pathlib import Path
import sys

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / 'stewart_dynamics'

#: The folders, lowest first, with their rank; a folder imports only folders of a lower rank.
#: ``base`` is the package's top-level modules (``errors``, ``paths``, ``progress``; the package's
#: ``__init__`` re-exports the model and is checked apart).
RANK = {
    'base': 0,
    'model': 1,
    'feedforward': 2,
    'bags': 3,
    'trajectories': 3,
    'offline': 4,
    'simulation': 4,
    'identification': 4,
    'node': 5,
    'live': 6,
    'cli': 7,
}
ROS = {'rclpy', 'builtin_interfaces', 'diagnostic_msgs', 'geometry_msgs', 'lifecycle_msgs',
       'rcl_interfaces', 'rosgraph_msgs', 'sensor_msgs', 'std_msgs', 'trajectory_msgs',
       'visualization_msgs', 'ament_index_python'}
#: Third-party packages each folder may import (besides the stdlib), at any depth.
THIRD_PARTY = {
    'base': {'ament_index_python'},
    'model': {'numpy', 'numba', 'yaml'},
    'feedforward': {'numpy'},
    'bags': {'numpy', 'yaml', 'mcap', 'mcap_ros2', 'rosbags', 'zstandard', 'lz4'},
    'trajectories': {'numpy'},
    'offline': {'numpy', 'matplotlib', 'dask', 'distributed'},
    'simulation': {'numpy', 'scipy', 'mujoco', 'yaml', 'matplotlib'},
    'identification': {'numpy', 'scipy', 'yaml', 'cvxpy'},
    'node': {'numpy', 'yaml', 'mujoco'} | ROS,
    'live': {'numpy', 'yaml'} | ROS,
    'cli': {'numpy', 'yaml', 'matplotlib', 'dask', 'distributed'},
}
BASE_MODULES = {'errors', 'paths', 'progress'}


def _modules():
    for path in sorted(PKG.rglob('*.py')):
        rel = path.relative_to(ROOT).with_suffix('')
        parts = rel.parts
        if parts[-1] == '__init__':
            parts = parts[:-1]
        yield path, '.'.join(parts)


def _folder(module: str) -> str:
    parts = module.split('.')
    if len(parts) == 1:
        return 'root'
    return 'base' if parts[1] in BASE_MODULES else parts[1]


def _imports(path: Path):
    """Yield ``(line, module)`` of every import in ``path``, in function bodies too."""
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                raise AssertionError(f'{path}:{node.lineno}: relative import')
            if node.module != '__future__':
                for alias in node.names:  # a name or a module: _graph keeps the longest module
                    yield node.lineno, f'{node.module}.{alias.name}'


def _violations(path: Path, module: str):
    folder = _folder(module)
    for line, name in _imports(path):
        top = name.split('.')[0]
        if top == 'stewart_dynamics':
            target = _folder(name)
            if folder == 'root':
                ok = target in ('root', 'model')
            else:
                ok = target == folder or target != 'root' and RANK[target] < RANK[folder]
            if not ok:
                yield f'{path.name}:{line}: {module} ({folder}) imports {name}'
        elif top not in sys.stdlib_module_names and folder != 'root':
            if top not in THIRD_PARTY[folder]:
                yield f'{path.name}:{line}: {module} ({folder}) imports {name}'


@pytest.mark.parametrize('path,module', list(_modules()), ids=lambda x: str(x))
def test_imports_go_one_way_at_every_depth(path, module):
    assert list(_violations(path, module)) == []


def test_every_folder_is_ranked():
    folders = {p.name for p in PKG.iterdir() if p.is_dir() and p.name != '__pycache__'}
    modules = {p.stem for p in PKG.glob('*.py')} - {'__init__'}
    assert folders == set(RANK) - {'base'}
    assert modules == BASE_MODULES


def _graph():
    """Return ``{module: {package modules it imports}}`` (every depth; a package: its __init__)."""
    names = {module for _, module in _modules()}
    graph = {}
    for path, module in _modules():
        deps = set()
        for _, name in _imports(path):
            while name and name not in names:
                name = name.rpartition('.')[0]
            if name and name != module and name != 'stewart_dynamics':
                deps.add(name)
        graph[module] = deps
    return graph


def _cycle(graph):
    """Return one import cycle of ``graph`` as a list of modules, or [] if there is none."""
    state, stack = {}, []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for d in sorted(graph.get(m, ())):
            if state.get(d) == 1:
                return stack[stack.index(d):] + [d]
            if d not in state:
                found = visit(d)
                if found:
                    return found
        state[m] = 2
        stack.pop()
        return []

    for m in sorted(graph):
        if m not in state:
            found = visit(m)
            if found:
                return found
    return []


def test_no_import_cycle_at_any_depth():
    """No module reaches itself through imports, counting those inside functions."""
    assert _cycle(_graph()) == []


def test_the_cycle_check_finds_a_cycle():
    assert _cycle({'a': {'b'}, 'b': {'c'}, 'c': {'a'}, 'd': set()}) == ['a', 'b', 'c', 'a']


def test_the_check_sees_a_function_level_import(tmp_path):
    """A wrong import inside a function body is reported (the check reads every depth)."""
    bad = tmp_path / 'bad.py'
    bad.write_text('def f():\n    from stewart_dynamics.cli import main\n    import rclpy\n')
    found = list(_violations(bad, 'stewart_dynamics.model.bad'))
    assert len(found) == 2 and 'stewart_dynamics.cli' in found[0] and 'rclpy' in found[1]

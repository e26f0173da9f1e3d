"""
The layers of docs/architecture.md: imports only go down, and the ROS layer is one folder.

Order: core <- feedforward <- tools <- ros. The tools reach the ROS layer only inside a live
command (an import in a function body), so importing any tool never loads rclpy.

Every module's top-level imports (the ones that run when it is imported) are read with ``ast`` and
checked against what its layer may import; test_imports.py checks what importing actually loads.
"""

import ast
from pathlib import Path
import sys

import pytest

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / 'stewart_dynamics'

#: Third-party top-level packages each layer may import at module level (besides the stdlib).
THIRD_PARTY = {
    'core': {'numpy', 'numba', 'yaml'},
    'feedforward': {'numpy'},
    'ros': {'numpy', 'rclpy', 'builtin_interfaces', 'diagnostic_msgs', 'geometry_msgs',
            'lifecycle_msgs', 'rcl_interfaces', 'rosgraph_msgs', 'sensor_msgs', 'std_msgs',
            'trajectory_msgs'},
    'tools': {'numpy', 'scipy', 'yaml', 'mcap', 'mcap_ros2', 'rosbags', 'matplotlib', 'mujoco'},
}
#: Package layers each layer may import (its own included), in the order of the table.
LAYERS = {
    'core': {'core'},
    'feedforward': {'core', 'feedforward'},
    'tools': {'core', 'feedforward', 'tools'},
    'ros': {'core', 'feedforward', 'tools', 'ros'},
}


def _modules():
    for path in sorted(PKG.rglob('*.py')):
        rel = path.relative_to(ROOT).with_suffix('')
        parts = rel.parts
        if parts[-1] == '__init__':
            parts = parts[:-1]
        yield path, '.'.join(parts)


def _layer(module: str) -> str:
    parts = module.split('.')
    return parts[1] if len(parts) > 1 else 'root'


def _top_level_imports(path: Path):
    """Yield the modules imported when ``path`` is imported (not those inside functions)."""
    tree = ast.parse(path.read_text())
    body = list(tree.body)
    while body:
        node = body.pop(0)
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                raise AssertionError(f'{path}: relative import; the package imports absolutely')
            if node.module != '__future__':
                yield node.module
        elif isinstance(node, (ast.If, ast.Try)):
            body = list(getattr(node, 'body', [])) + list(getattr(node, 'orelse', [])) + [
                n for h in getattr(node, 'handlers', []) for n in h.body
            ] + list(getattr(node, 'finalbody', [])) + body
        elif isinstance(node, ast.ClassDef):
            body = list(node.body) + body


@pytest.mark.parametrize('path,module', list(_modules()), ids=lambda x: str(x))
def test_imports_go_down_the_layers(path, module):
    layer = _layer(module)
    if layer == 'root':
        allowed_layers, allowed_third = {'core'}, set()
    else:
        allowed_layers, allowed_third = LAYERS[layer], THIRD_PARTY[layer]
    for name in _top_level_imports(path):
        top = name.split('.')[0]
        if top == 'stewart_dynamics':
            parts = name.split('.')
            target = parts[1] if len(parts) > 1 else 'root'
            assert target in allowed_layers, f'{module} ({layer}) imports {name}'
        elif top in sys.stdlib_module_names:
            continue
        else:
            assert top in allowed_third, f'{module} ({layer}) imports {name} at module level'

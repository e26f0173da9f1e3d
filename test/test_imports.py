"""
What importing the package loads: no ROS, no bag or plot library, outside the ROS layer.

``import stewart_dynamics`` loads neither rclpy, message packages, mcap, rosbags nor matplotlib;
no module outside ``stewart_dynamics/node/`` and ``stewart_dynamics/live/`` loads rclpy or a
message package when imported (the command's verbs import the live player when they run). Checked
in fresh interpreters, since this test process has imported everything already.
"""

import json
from pathlib import Path
import subprocess
import sys

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / 'stewart_dynamics'

_PROBE = (
    'import importlib, json, sys\n'
    'for name in sys.argv[1:]:\n'
    '    importlib.import_module(name)\n'
    'print(json.dumps(sorted(sys.modules)))\n'
)


def loaded_after_import(*modules):
    """Return the module names loaded by a fresh interpreter after importing ``modules``."""
    p = subprocess.run(
        [sys.executable, '-c', _PROBE, *modules],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
    )
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1])


def is_ros(name):
    top = name.split('.')[0]
    return top in ('rclpy', 'rpyutils', 'rosidl_runtime_py') or top.endswith('_msgs')


def module_names(exclude=()):
    out = []
    for path in sorted(PACKAGE.rglob('*.py')):
        rel = path.relative_to(ROOT).with_suffix('')
        parts = list(rel.parts)
        if parts[-1] == '__main__':
            continue
        if parts[-1] == '__init__':
            parts = parts[:-1]
        name = '.'.join(parts)
        if not any(name == e or name.startswith(e + '.') for e in exclude):
            out.append(name)
    return out


def test_import_stewart_dynamics_loads_no_ros_no_bags_no_plots():
    loaded = loaded_after_import('stewart_dynamics')
    assert [m for m in loaded if is_ros(m)] == []
    heavy = ('mcap', 'mcap_ros2', 'rosbags', 'matplotlib')
    assert [m for m in loaded if m.split('.')[0] in heavy] == []


def test_no_module_outside_node_and_live_loads_rclpy_or_a_message_package():
    names = module_names(exclude=('stewart_dynamics.node', 'stewart_dynamics.live'))
    assert 'stewart_dynamics.cli.play' in names and 'stewart_dynamics.offline.replay' in names
    loaded = loaded_after_import(*names)
    assert [m for m in loaded if is_ros(m)] == []
    assert 'stewart_dynamics.live.player' not in loaded

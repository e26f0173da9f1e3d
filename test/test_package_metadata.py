"""Checks of the ament_python package metadata (no ROS needed)."""

import ast
import configparser
import os
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PKG = 'stewart_dynamics'

REQUIRED_EXEC_DEPENDS = {
    'rclpy',
    'geometry_msgs',
    'sensor_msgs',
    'std_msgs',
    'trajectory_msgs',
    'diagnostic_msgs',
    'python3-numpy',
    'python3-yaml',
}
CONSOLE_SCRIPTS = {
    'feedforward_node': 'stewart_dynamics.ros.node:main',
    'stewart-dynamics': 'stewart_dynamics.tools.cli:main',
}


@pytest.fixture(scope='module')
def package_xml():
    return ET.parse(os.path.join(ROOT, 'package.xml')).getroot()


def test_package_xml_format3(package_xml):
    assert package_xml.tag == 'package'
    assert package_xml.get('format') == '3'
    assert package_xml.findtext('name') == PKG
    assert package_xml.findtext('version') == '0.1.0'
    assert package_xml.findtext('license') == 'Apache-2.0'
    assert package_xml.find('maintainer') is not None
    assert package_xml.find('maintainer').get('email')
    assert 'Stewart' in package_xml.findtext('description')


def test_package_xml_depends(package_xml):
    exec_deps = {e.text.strip() for e in package_xml.findall('exec_depend')}
    missing = REQUIRED_EXEC_DEPENDS - exec_deps
    assert not missing, f'missing exec_depend: {sorted(missing)}'
    test_deps = {e.text.strip() for e in package_xml.findall('test_depend')}
    assert 'python3-pytest' in test_deps


def test_package_xml_build_type(package_xml):
    assert package_xml.findtext('export/build_type') == 'ament_python'


def test_setup_cfg_script_dirs():
    cfg = configparser.ConfigParser()
    assert cfg.read(os.path.join(ROOT, 'setup.cfg'))
    assert cfg.get('develop', 'script_dir') == '$base/lib/' + PKG
    assert cfg.get('install', 'install_scripts') == '$base/lib/' + PKG


def test_resource_marker_exists():
    marker = os.path.join(ROOT, 'resource', PKG)
    assert os.path.isfile(marker)


def _setup_call():
    tree = ast.parse(open(os.path.join(ROOT, 'setup.py')).read())
    calls = [
        n
        for n in ast.walk(tree)
        if isinstance(n, ast.Call) and getattr(n.func, 'id', None) == 'setup'
    ]
    assert len(calls) == 1
    return {kw.arg: kw.value for kw in calls[0].keywords}


def test_setup_py_entry_points_ast():
    kwargs = _setup_call()
    entry_points = ast.literal_eval(kwargs['entry_points'])
    scripts = {}
    for spec in entry_points['console_scripts']:
        name, target = (s.strip() for s in spec.split('=', 1))
        scripts[name] = target
    for name, target in CONSOLE_SCRIPTS.items():
        assert scripts.get(name) == target


def test_setup_py_egg_info_entry_points(tmp_path):
    """Run `setup.py egg_info` into a temp dir and read entry_points.txt."""
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE='1')
    proc = subprocess.run(
        [sys.executable, 'setup.py', '-q', 'egg_info', '--egg-base', str(tmp_path)],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    egg_infos = list(tmp_path.glob('*.egg-info'))
    assert len(egg_infos) == 1
    ep = configparser.ConfigParser()
    ep.read(egg_infos[0] / 'entry_points.txt')
    scripts = dict(ep.items('console_scripts'))
    for name, target in CONSOLE_SCRIPTS.items():
        assert scripts.get(name) == target
    requires = (egg_infos[0] / 'requires.txt').read_text().split()
    assert 'numpy' in requires and 'pyyaml' in requires


def _run_setup_capture(monkeypatch, root):
    """Execute setup.py with setuptools.setup() replaced by a recorder."""
    import runpy
    import setuptools

    captured = {}
    monkeypatch.setattr(setuptools, 'setup', lambda **kw: captured.update(kw))
    monkeypatch.chdir(root)
    runpy.run_path(os.path.join(root, 'setup.py'), run_name='__main__')
    return captured


def test_setup_py_data_files(monkeypatch):
    kwargs = _run_setup_capture(monkeypatch, ROOT)
    # Every folder of the package that holds an __init__.py (the layers) is installed, nothing else.
    expected = sorted(
        os.path.relpath(d, ROOT).replace(os.sep, '.')
        for d, _, files in os.walk(os.path.join(ROOT, PKG))
        if '__init__.py' in files
    )
    assert sorted(kwargs['packages']) == expected
    assert PKG + '.core' in expected and PKG + '.ros' in expected
    data = dict(kwargs['data_files'])
    assert data['share/ament_index/resource_index/packages'] == ['resource/' + PKG]
    assert data['share/' + PKG] == ['package.xml']
    assert 'share/%s/config' % PKG in data
    for dest, files in kwargs['data_files']:
        for f in files:
            assert os.path.isfile(os.path.join(ROOT, f)), f


def test_setup_py_bags_recursive(monkeypatch, tmp_path):
    """bags/** goes to share/<pkg>/bags/<subdir>; empty/missing bags/ is ok."""
    import shutil

    shutil.copy(os.path.join(ROOT, 'setup.py'), tmp_path / 'setup.py')
    kwargs = _run_setup_capture(monkeypatch, str(tmp_path))  # no bags/
    assert not [d for d, _ in kwargs['data_files'] if '/bags' in d]
    (tmp_path / 'bags').mkdir()
    (tmp_path / 'bags' / '.gitkeep').write_text('')
    kwargs = _run_setup_capture(monkeypatch, str(tmp_path))  # empty bags/
    assert not [d for d, _ in kwargs['data_files'] if '/bags' in d]
    (tmp_path / 'bags' / 'run1' / 'sub').mkdir(parents=True)
    (tmp_path / 'bags' / 'top.mcap').write_text('x')
    (tmp_path / 'bags' / 'run1' / 'metadata.yaml').write_text('x')
    (tmp_path / 'bags' / 'run1' / 'run1_0.mcap').write_text('x')
    (tmp_path / 'bags' / 'run1' / 'sub' / 'a.db3').write_text('x')
    kwargs = _run_setup_capture(monkeypatch, str(tmp_path))
    bags = {d: sorted(f) for d, f in kwargs['data_files'] if '/bags' in d}
    assert bags == {
        'share/%s/bags' % PKG: ['bags/top.mcap'],
        'share/%s/bags/run1' % PKG: ['bags/run1/metadata.yaml', 'bags/run1/run1_0.mcap'],
        'share/%s/bags/run1/sub' % PKG: ['bags/run1/sub/a.db3'],
    }

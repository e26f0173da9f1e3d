"""Check the ament_python package metadata (no ROS needed)."""

import ast
import configparser
import os
import pathlib
import re
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PKG = 'stewart_dynamics'

REQUIRED_EXEC_DEPENDS = {
    'rclpy',
    'ament_index_python',
    'builtin_interfaces',
    'rcl_interfaces',
    'geometry_msgs',
    'sensor_msgs',
    'std_msgs',
    'trajectory_msgs',
    'diagnostic_msgs',
    'lifecycle_msgs',
    'python3-numpy',
    'python3-yaml',
    'python3-matplotlib',
    'python3-numba',
    'python3-scipy',
    'mcap-ros2-support',
}
# ROS packages the code may import: the package name is the module name and the rosdep key.
ROS_PACKAGES = {
    'rclpy',
    'ament_index_python',
    'builtin_interfaces',
    'rcl_interfaces',
    'geometry_msgs',
    'sensor_msgs',
    'std_msgs',
    'trajectory_msgs',
    'rosgraph_msgs',
    'diagnostic_msgs',
    'lifecycle_msgs',
    'visualization_msgs',
}
# requirements.txt distribution -> rosdep key (rosdistro rosdep/python.yaml, checked at commit
# 8468e88ccd523427f9131e39d2af0938f1c298b2), or None where rosdistro has no key: package.xml must
# then say so in a comment naming the distribution, and declare the key that brings it.
REQUIREMENT_KEYS = {
    'numpy': 'python3-numpy',
    'pyyaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib',
    'numba': 'python3-numba',
    'scipy': 'python3-scipy',
    'llvmlite': None,
    'mcap-ros2-support': 'mcap-ros2-support',  # a pip key
    'mcap': None,
    'rosbags': 'python3-rosbags-pip',  # a pip key
    'mujoco': 'python3-mujoco-pip',  # a pip key
    'dask': None,  # optional, no key: OPTIONAL_WITHOUT_KEY
}
# optional distributions without a rosdep key, imported only inside the functions of one feature:
# package.xml must name them in a comment (how to install them), no key is declared
OPTIONAL_WITHOUT_KEY = {'dask'}
# distribution without a key -> the key of the package that depends on it
BROUGHT_BY = {'llvmlite': 'python3-numba', 'mcap': 'mcap-ros2-support'}
# import name -> requirements.txt distribution, where they differ
MODULE_DISTRIBUTIONS = {'yaml': 'pyyaml', 'mcap_ros2': 'mcap-ros2-support'}
# build and test tooling imported by the tests: import name -> rosdep key
TOOLING_KEYS = {
    'pytest': 'python3-pytest',
    'setuptools': 'python3-setuptools',
    'ament_flake8': 'ament_flake8',
    'ament_pep257': 'ament_pep257',
    'pinocchio': 'pinocchio',  # pin on PyPI (requirements-dev.txt), ros-jazzy-pinocchio on apt
}
CONSOLE_SCRIPTS = {
    'feedforward_node': 'stewart_dynamics.node.node:main',
    'feedforward_lifecycle_node': 'stewart_dynamics.node.lifecycle_node:main',
    'stewart-dynamics': 'stewart_dynamics.cli:main',
    'stewart_sim_node': 'stewart_dynamics.node.sim_node:main',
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


def _depends(package_xml, *tags):
    return {e.text.strip() for tag in tags for e in package_xml.findall(tag)}


def _requirements():
    """Distribution names of requirements.txt, normalised (lower case, '-' for '_' and '.')."""
    names = []
    for line in open(os.path.join(ROOT, 'requirements.txt')):
        line = line.split('#', 1)[0].strip()
        if line:
            names.append(re.sub(r'[-_.]+', '-', re.split(r'[\s\[=<>!~;]', line, 1)[0]).lower())
    return names


def _third_party_imports(folder):
    """Top-level modules imported by the .py files under ROOT/folder: not stdlib, not local."""
    local = {PKG} | {f.stem for f in pathlib.Path(ROOT, folder).rglob('*.py')}
    found = {}
    for path in sorted(pathlib.Path(ROOT, folder).rglob('*.py')):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [node.module]
            else:
                continue
            for name in names:
                top = name.split('.')[0]
                if top not in sys.stdlib_module_names and top not in local:
                    found.setdefault(top, path.relative_to(ROOT).as_posix())
    return found


def test_every_requirement_is_declared_in_package_xml(package_xml):
    """
    Check that each requirements.txt entry has its rosdep key in package.xml, or a comment.

    A new requirement must be added to REQUIREMENT_KEYS with its rosdep key (or None) and to
    package.xml. Where rosdistro has no key, package.xml must say so in a comment naming it.
    """
    declared = _depends(package_xml, 'exec_depend', 'test_depend', 'depend')
    comments = ' '.join(
        c.lower()
        for c in re.findall(r'<!--(.*?)-->', open(os.path.join(ROOT, 'package.xml')).read(), re.S)
    )
    requirements = _requirements()
    assert 'numba' in requirements and 'mcap-ros2-support' in requirements
    for dist in requirements:
        assert dist in REQUIREMENT_KEYS, f'{dist}: add its rosdep key to package.xml and here'
        key = REQUIREMENT_KEYS[dist]
        if key is None:
            assert re.search(rf'\b{re.escape(dist)}\b[^.]*\bno rosdep\s+key', comments), (
                f'{dist} has no rosdep key: package.xml must say so in a comment'
            )
            if dist in OPTIONAL_WITHOUT_KEY:
                continue
            key = BROUGHT_BY[dist]
        assert key in declared, f'{dist}: package.xml does not declare {key}'


def test_every_import_of_the_package_is_an_exec_depend(package_xml):
    """
    Check that every third-party module stewart_dynamics imports is an exec_depend.

    A ROS package by its name, a Python package through requirements.txt and its rosdep key (or the
    key of the package that brings it, for those without one).
    """
    exec_deps = _depends(package_xml, 'exec_depend', 'depend')
    requirements = _requirements()
    imports = _third_party_imports(PKG)
    assert {'numpy', 'numba', 'rclpy', 'mcap_ros2'} <= set(imports)  # the scan works
    for module, where in imports.items():
        if module in ROS_PACKAGES:
            assert module in exec_deps, f'{where} imports {module}: add <exec_depend>{module}'
            continue
        dist = MODULE_DISTRIBUTIONS.get(module, module)
        assert dist in requirements, (
            f'{where} imports {module}: a ROS package goes to ROS_PACKAGES and package.xml, a '
            f'Python one to requirements.txt, REQUIREMENT_KEYS and package.xml'
        )
        if dist in OPTIONAL_WITHOUT_KEY:
            continue  # checked by test_every_requirement_is_declared_in_package_xml
        key = REQUIREMENT_KEYS.get(dist) or BROUGHT_BY.get(dist)
        assert key in exec_deps, f'{where} imports {module}: package.xml needs <exec_depend>{key}'


def test_every_import_of_the_tests_is_declared(package_xml):
    """Check that every third-party module the tests import is a declared dependency."""
    declared = _depends(
        package_xml, 'exec_depend', 'test_depend', 'depend', 'build_depend', 'buildtool_depend'
    )
    requirements = _requirements()
    for module, where in _third_party_imports('test').items():
        if module in ROS_PACKAGES:
            key = module
        elif module in TOOLING_KEYS:
            key = TOOLING_KEYS[module]
        else:
            dist = MODULE_DISTRIBUTIONS.get(module, module)
            assert dist in requirements, f'{where} imports {module}: add {dist} to requirements'
            if dist in OPTIONAL_WITHOUT_KEY:
                continue
            key = REQUIREMENT_KEYS.get(dist) or BROUGHT_BY.get(dist)
        assert key in declared, f'{where} imports {module}: package.xml must declare {key}'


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
    # Every folder of the package that holds an __init__.py (the layers) is installed, nothing
    # else.
    expected = sorted(
        os.path.relpath(d, ROOT).replace(os.sep, '.')
        for d, _, files in os.walk(os.path.join(ROOT, PKG))
        if '__init__.py' in files
    )
    assert sorted(kwargs['packages']) == expected
    assert {PKG + '.model', PKG + '.node', PKG + '.bags.cdr', PKG + '.live'} <= set(expected)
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


LAUNCH_FILE = os.path.join(ROOT, 'launch', 'stewart_feedforward.launch.py')


def _launch_constants():
    """Return the module-level string constants of the launch file (it parses: no launch here)."""
    tree = ast.parse(open(LAUNCH_FILE).read())
    return {
        t.id: n.value.value
        for n in tree.body
        if isinstance(n, ast.Assign) and isinstance(n.value, ast.Constant)
        for t in n.targets
    }, tree


def test_launch_file_is_installed(monkeypatch):
    kwargs = _run_setup_capture(monkeypatch, ROOT)
    data = dict(kwargs['data_files'])
    assert data['share/%s/launch' % PKG] == [
        'launch/stewart_feedforward.launch.py', 'launch/stewart_view.launch.py']
    assert data['share/%s/rviz' % PKG] == ['rviz/stewart_view.rviz']


def test_view_launch_file_names_installed_files(monkeypatch):
    """launch/stewart_view.launch.py parses and names what the package installs."""
    import yaml

    path = os.path.join(ROOT, 'launch', 'stewart_view.launch.py')
    tree = ast.parse(open(path).read())
    consts = {
        t.id: n.value.value
        for n in tree.body
        if isinstance(n, ast.Assign) and isinstance(n.value, ast.Constant)
        for t in n.targets
    }
    assert consts['PACKAGE'] == PKG and consts['NODE_NAME'] == 'stewart_feedforward'
    assert {consts['PLAIN_EXECUTABLE'], consts['URDF_EXECUTABLE']} <= set(CONSOLE_SCRIPTS)
    data = dict(_run_setup_capture(monkeypatch, ROOT)['data_files'])
    assert 'config/' + consts['PARAMS_FILE'] in data['share/%s/config' % PKG]
    assert 'rviz/' + consts['RVIZ_CONFIG'] in data['share/%s/rviz' % PKG]
    rviz = yaml.safe_load(open(os.path.join(ROOT, 'rviz', consts['RVIZ_CONFIG'])))
    displays = {d['Class']: d for d in rviz['Visualization Manager']['Displays']}
    assert displays['rviz_default_plugins/MarkerArray']['Topic']['Value'] == 'legs/markers'
    assert rviz['Visualization Manager']['Global Options']['Fixed Frame'] == 'stewart_base'
    declared = {
        n.args[0].value
        for n in ast.walk(tree)
        if isinstance(n, ast.Call) and getattr(n.func, 'id', None) == 'DeclareLaunchArgument'
    }
    assert declared == {'namespace', 'params_file', 'use_sim_time', 'frame_prefix', 'rviz'}
    text = open(path).read()
    # robot_state_publisher draws the node's setpoint/joint_states with the generated URDF
    assert "('joint_states', 'setpoint/joint_states')" in text
    assert "' urdf --params '" in text and 'Command(' in text
    for switch in ('outputs.setpoint_joint_states', 'outputs.markers'):
        assert f"'{switch}': True" in text


def test_launch_file_names_installed_executables_and_parameter_file(monkeypatch):
    consts, tree = _launch_constants()
    assert consts['PACKAGE'] == PKG and consts['NODE_NAME'] == 'stewart_feedforward'
    executables = {v for k, v in consts.items() if k.endswith('_EXECUTABLE')}
    assert executables and executables <= set(CONSOLE_SCRIPTS)
    kwargs = _run_setup_capture(monkeypatch, ROOT)
    installed = dict(kwargs['data_files'])['share/%s/config' % PKG]
    assert 'config/' + consts['PARAMS_FILE'] in installed
    funcs = [n.name for n in tree.body if isinstance(n, ast.FunctionDef)]
    assert funcs == ['generate_launch_description']
    # every launch argument the issue asks for is declared
    declared = {
        n.args[0].value
        for n in ast.walk(tree)
        if isinstance(n, ast.Call) and getattr(n.func, 'id', None) == 'DeclareLaunchArgument'
    }
    assert declared == {'namespace', 'params_file', 'use_sim_time', 'managed'}


def test_shipped_parameter_file_applies_in_any_namespace():
    import yaml

    doc = yaml.safe_load(open(os.path.join(ROOT, 'config', 'stewart_platform.yaml')))
    assert list(doc) == ['/**/stewart_feedforward']

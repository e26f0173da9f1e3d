"""``urdf``, ``check`` and ``show``: the first look at a parameter file (issue 19)."""

from pathlib import Path
import xml.etree.ElementTree as ET

import pytest

from stewart_dynamics import cli
from stewart_dynamics.paths import default_params
import yaml


def _write(tmp_path: Path, **section) -> Path:
    """Return a parameter file: the default file's node section updated with ``section``."""
    doc = yaml.safe_load(Path(default_params()).read_text())
    params = doc['/**/stewart_feedforward']['ros__parameters']
    for key, value in section.items():
        node = params
        *parents, last = key.split('.')
        for p in parents:
            node = node.setdefault(p, {})
        node[last] = value
    path = tmp_path / 'machine.yaml'
    path.write_text(yaml.safe_dump(doc))
    return path


def test_check_accepts_the_default_file(capsys):
    assert cli.main(['check']) == 0
    out = capsys.readouterr().out
    assert 'conditioning of J^-1: 1.844' in out and out.rstrip().endswith(': ok')


@pytest.mark.parametrize(
    'section, needle',
    [
        ({'home.position': [0.0, 0.0, 0.5]}, 'home pose is beyond leg_length_limits[0]'),
        ({'joint_limits.base_max_angle': 0.3}, 'home pose is beyond joint_limits.base_max_angle'),
        ({'home.position': [0.0, 0.0, 0.0]},
         'home pose (home.position, home.orientation): the model refuses the pose'),
        ({'actuator.zero_length': 1.5}, 'actuator.zero_length 1.5 m is outside leg_length_limits'),
        ({'actuator.screw_lead': 5.0}, 'actuator.screw_lead 5 m per screw revolution is outside'),
        ({'actuator.gear_ratio': 2000.0}, 'actuator.gear_ratio 2000 motor revolutions'),
        ({'platfrom.mass': 5.0}, "'platfrom.mass' is no parameter of stewart_feedforward "
                                 '(did you mean platform.mass?)'),
    ],
)
def test_check_refuses_each_mistake_with_one_line(tmp_path, capsys, section, needle):
    path = _write(tmp_path, **section)
    assert cli.main(['check', '--params', str(path)]) == 2
    errors = [ln for ln in capsys.readouterr().err.splitlines() if ': error: ' in ln]
    assert len(errors) == 1 and needle in errors[0], errors


def test_check_ignores_other_nodes_sections(tmp_path, capsys):
    path = _write(tmp_path)
    doc = yaml.safe_load(path.read_text())
    doc['robot_state_publisher'] = {'ros__parameters': {'publish_frequency': 50.0}}
    doc['/**'] = {'ros__parameters': {'use_sim_time': False, 'some_other.flag': True}}
    path.write_text(yaml.safe_dump(doc))
    assert cli.main(['check', '--params', str(path)]) == 0, capsys.readouterr().err


def test_check_uses_the_home_pose_of_the_file(tmp_path, capsys):
    """A 0.45 m high machine: its home in its own limits is fine, the paper's is not."""
    low = {'home.position': [0.0, 0.0, 0.45], 'leg_length_limits': [0.4, 0.7],
           'actuator.zero_length': 0.55}
    assert cli.main(['check', '--params', str(_write(tmp_path, **low))]) == 0
    assert 'C = [0, 0, 0.45] m' in capsys.readouterr().out
    del low['home.position']
    assert cli.main(['check', '--params', str(_write(tmp_path, **low))]) == 2
    assert 'leg_length_limits[1]' in capsys.readouterr().err


def test_urdf_to_stdout_and_file(tmp_path, capsys):
    assert cli.main(['urdf']) == 0
    root = ET.fromstring(capsys.readouterr().out)
    assert root.find("./link[@name='stewart_platform']/inertial/mass").get('value') == '3.0'
    out = tmp_path / 'm.urdf'
    assert cli.main(['urdf', '--output', str(out), '--max-force', '500']) == 0
    limit = ET.parse(out).getroot().find("./joint[@name='leg_1']/limit")
    assert (limit.get('lower'), limit.get('upper'), limit.get('effort')) == ('0.6', '1.1', '500.0')


def test_urdf_and_show_refuse_to_overwrite_the_parameter_file(tmp_path, capsys):
    path = _write(tmp_path)
    before = path.read_text()
    assert cli.main(['urdf', '--params', str(path), '--output', str(path)]) == 2
    assert cli.main(['show', '--params', str(path), '--output', str(path)]) == 2
    assert path.read_text() == before


def test_show_draws_a_png_at_a_pose(tmp_path, capsys):
    out = tmp_path / 'm.png'
    assert cli.main(['show', '--pose', '0.02', '0', '0.8', '0.1', '0', '0',
                     '--output', str(out)]) == 0
    assert out.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    text = capsys.readouterr().out
    assert 'C = [0.02, 0, 0.8] m' in text and 'margin' in text

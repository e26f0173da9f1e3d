"""
The one parameter-file module (model/param_files.py): rcl's precedence, the atomic write.

The key rules themselves (``*``, ``**``, rooted bare keys) are tested against rcl over DDS in
test/node/test_node_param_files.py; here the merge order of several matching sections and the
writer's round trip, pure Python.
"""

import os

import pytest
from stewart_dynamics.model.param_files import node_parameters, write_parameter_file
from stewart_dynamics.model.parameters import ParameterError
from stewart_dynamics.paths import OutputPathError
import yaml

SECTIONS = (
    '/robot/stewart_feedforward:\n  ros__parameters:\n    a: 4\n'
    '/**:\n  ros__parameters:\n    a: 1\n    b: 1\n    c: 1\n    d: 1\n'
    '/robot/*:\n  ros__parameters:\n    a: 3\n    b: 3\n    c: 3\n'
    '/**/stewart_feedforward:\n  ros__parameters:\n    a: 2\n    b: 2\n'
    'other:\n  ros__parameters:\n    e: 9\n'
)


def test_the_more_specific_section_wins_whatever_the_file_order(tmp_path):
    f = tmp_path / 'p.yaml'
    f.write_text(SECTIONS)
    # /** < /**/name < /robot/* < /robot/name (literal tokens, then ** before *); 'other' never
    # applies
    assert node_parameters(f, '/robot/stewart_feedforward') == {'a': 4, 'b': 3, 'c': 3, 'd': 1}
    assert node_parameters(f, 'stewart_feedforward') == {'a': 2, 'b': 2, 'c': 1, 'd': 1}
    assert node_parameters(f, '/robot/other_node') == {'a': 3, 'b': 3, 'c': 3, 'd': 1}
    assert node_parameters(f, 'other') == {'a': 1, 'b': 1, 'c': 1, 'd': 1, 'e': 9}


def test_a_plain_key_does_not_reach_a_node_in_a_namespace(tmp_path):
    f = tmp_path / 'p.yaml'
    f.write_text('stewart_feedforward:\n  ros__parameters:\n    a: 1\n')
    assert node_parameters(f, '/stewart_feedforward') == {'a': 1}
    with pytest.raises(ParameterError, match='has no section for /robot/stewart_feedforward'):
        node_parameters(f, '/robot/stewart_feedforward')


def test_write_sets_the_most_specific_section_and_keeps_the_rest(tmp_path):
    template = tmp_path / 'template.yaml'
    template.write_text(SECTIONS)
    out = tmp_path / 'sub' / 'out.yaml'
    values = {'geometry.base_anchors': [1.0, 2.0], 'a': 7}
    assert write_parameter_file(out, template, '/robot/stewart_feedforward', values,
                                header=['first', 'second']) == out
    text = out.read_text()
    assert text.startswith('# first\n# second\n')
    doc = yaml.safe_load(text)
    assert doc['/robot/stewart_feedforward']['ros__parameters'] == {
        'a': 7, 'geometry': {'base_anchors': [1.0, 2.0]}
    }
    assert doc['/**']['ros__parameters'] == {'a': 1, 'b': 1, 'c': 1, 'd': 1}  # untouched
    assert node_parameters(out, '/robot/stewart_feedforward') == {
        'a': 7, 'b': 3, 'c': 3, 'd': 1, 'geometry.base_anchors': [1.0, 2.0]
    }
    assert os.listdir(out.parent) == ['out.yaml']  # no temporary file left
    # /** applies to every node: a node without a section of its own gets its values there
    write_parameter_file(out, template, 'lonely', {'x': 1.5})
    assert yaml.safe_load(out.read_text())['/**']['ros__parameters']['x'] == 1.5
    # no section applies: a new one under the node's name
    plain = tmp_path / 'plain.yaml'
    plain.write_text('other:\n  ros__parameters:\n    e: 9\n')
    write_parameter_file(out, plain, 'lonely', {'x': 1.5})
    assert yaml.safe_load(out.read_text()) == {
        'other': {'ros__parameters': {'e': 9}}, 'lonely': {'ros__parameters': {'x': 1.5}}
    }


def test_a_failed_write_leaves_the_old_file_and_no_temporary_one(tmp_path):
    out = tmp_path / 'out.yaml'
    out.write_text('old\n')
    with pytest.raises(ParameterError, match='does not exist'):
        write_parameter_file(out, tmp_path / 'missing.yaml', 'n', {'x': 1.0})
    assert out.read_text() == 'old\n'
    template = tmp_path / 't.yaml'
    template.write_text('n:\n  ros__parameters: {}\n')
    target = tmp_path / 'dir'
    target.mkdir()
    (target / 'keep').write_text('x')
    with pytest.raises(OutputPathError, match='existing directory'):
        write_parameter_file(target, template, 'n', {'x': 1.0})
    with pytest.raises(OutputPathError, match='is the input'):
        write_parameter_file(template, template, 'n', {'x': 1.0})
    assert template.read_text() == 'n:\n  ros__parameters: {}\n'
    assert sorted(os.listdir(tmp_path)) == ['dir', 'out.yaml', 't.yaml']
    assert os.listdir(target) == ['keep']

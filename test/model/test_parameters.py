"""The parameter loader and validator: Table 1 loads, every rule names its parameter."""

import math
from pathlib import Path
import re

import numpy as np
import pytest

from stewart_dynamics import ParameterError, PlatformModel, PlatformParameters
from stewart_dynamics.model.param_files import node_parameters
from stewart_dynamics.model.parameters import (
    default_parameter_values,
    PARAMETER_SPECS,
    validate_parameters,
)

CONFIG = Path(__file__).resolve().parents[2] / 'config' / 'stewart_platform.yaml'
#: The node whose section of the parameter file holds the model (the feedforward node).
NODE = 'stewart_feedforward'


def test_config_file_holds_table1_and_the_default_geometry():
    """Source of the numbers: the paper's Table 1 and the geometry stated in the core issue."""
    p = PlatformParameters.from_yaml(CONFIG, NODE)
    assert (p.cylinder_mass, p.piston_mass, p.platform_mass) == (0.5, 1.0, 3.0)
    np.testing.assert_array_equal(p.cylinder_inertia, [0.0002, 0.0038, 0.0038])
    np.testing.assert_allclose(p.piston_inertia, 1e-4 * np.array([13, 6.25, 6.25]), rtol=1e-15)
    assert p.piston_inertia_length_coeff == pytest.approx(830e-4, rel=1e-15)
    assert p.piston_inertia_length_ref == 0.83
    np.testing.assert_array_equal(p.platform_inertia, [0.375, 0.1875, 0.1875])
    for anchors, radius, degrees in (
        (p.base_anchors, 0.5, [-15, 15, 105, 135, 225, 255]),
        (p.platform_anchors, 0.3, [-45, 45, 75, 165, 195, 285]),
    ):
        a = np.radians(degrees)
        expected = np.stack([radius * np.cos(a), radius * np.sin(a), np.zeros(6)], axis=1)
        np.testing.assert_allclose(anchors, expected, rtol=0, atol=1e-15)  # 17 printed digits
    assert p.base_frame == 'stewart_base' and p.joint_names == tuple(
        f'leg_{i}' for i in range(1, 7)
    )
    # Passive-joint axes: base z and platform z (issue 10). Drive: the example values of the
    # issue's brief (lead 5 mm, direct drive, eta 0.9, rotor 1e-4 kg m^2, v_c 1 mm/s, zero_length
    # = the home-pose leg length 0.82981467 m rounded to 1 um).
    np.testing.assert_array_equal(p.base_joint_axes, np.tile([0.0, 0.0, 1.0], (6, 1)))
    np.testing.assert_array_equal(p.platform_joint_axes, np.tile([0.0, 0.0, 1.0], (6, 1)))
    assert (p.actuator_screw_lead, p.actuator_gear_ratio, p.actuator_efficiency) == (0.005, 1, 0.9)
    assert (p.actuator_rotor_inertia, p.actuator_screw_inertia) == (1e-4, 5e-6)
    assert (p.actuator_viscous_friction, p.actuator_coulomb_friction) == (20.0, 5.0)
    assert (p.actuator_coulomb_velocity, p.actuator_torque_constant) == (0.001, 0.1)
    assert p.actuator_zero_length == 0.829815
    # the Stribeck term is off by default (static_friction 0): the drive law is unchanged
    assert (p.actuator_static_friction, p.actuator_stribeck_velocity) == (0.0, 0.01)
    assert p.actuator_joint_names == tuple(f'motor_{i}' for i in range(1, 7))
    # The file and the built-in defaults are the same model.
    d = PlatformParameters.default()
    for name, value in p.to_flat_dict().items():
        if isinstance(value, str) or (isinstance(value, list) and isinstance(value[0], str)):
            assert value == d.to_flat_dict()[name]
        else:
            np.testing.assert_allclose(
                value, d.to_flat_dict()[name], rtol=1e-15, atol=1e-16, err_msg=name
            )


def test_table1_piston_breaks_the_triangle_inequality_and_still_loads():
    p = PlatformParameters.default()
    assert len(p.warnings) == 1 and 'piston.inertia' in p.warnings[0]


def test_every_spec_has_a_description_with_a_unit_or_frame():
    for spec in PARAMETER_SPECS:
        assert spec.description
        if spec.kind.startswith('double'):
            assert '[' in spec.description, spec.name  # a unit in brackets


@pytest.mark.parametrize(
    'name, value, words',
    [
        ('cylinder.mass', 0.0, 'must be > 0'),
        ('piston.mass', -1.0, 'must be > 0'),
        ('platform.inertia', [0.1, 0.0, 0.1], 'element 1 must be > 0'),
        ('piston.inertia', [1e-3, 1e-3], 'must have 3 numbers, got 2'),
        ('gravity', [0.0, 0.0, math.nan], 'must be finite'),
        ('geometry.base_anchors', [0.0] * 17, 'must have 18 numbers'),
        ('cylinder.com', -0.1, 'must be >= 0'),
        ('platform.mass', True, 'must be a number'),
        ('platform.mass', '3.0', 'must be a number'),
        ('actuator.rotor_inertia', '5e-05', r'as text: write 5\.0e-05\)$'),
        ('platform.mass', [3.0], 'single number'),
        ('joint_names', ['a', 'b', 'c', 'd', 'e'], 'must have 6 entries'),
        ('joint_names', ['a', 'a', 'c', 'd', 'e', 'f'], 'distinct'),
        ('base_frame', 3, 'must be a string'),
        ('piston.massss', 1.0, 'unknown parameter'),
        ('actuator.screw_lead', 0.0, 'must be > 0'),
        ('actuator.gear_ratio', -2.0, 'must be > 0'),
        ('actuator.efficiency', 0.0, 'must be > 0'),
        ('actuator.efficiency', 1.01, 'must be <= 1'),
        ('actuator.rotor_inertia', -1e-6, 'must be >= 0'),
        ('actuator.screw_inertia', math.inf, 'must be finite'),
        ('actuator.viscous_friction', -1.0, 'must be >= 0'),
        ('actuator.coulomb_friction', -0.5, 'must be >= 0'),
        ('actuator.coulomb_velocity', 0.0, 'must be > 0'),
        ('actuator.static_friction', 4.999, 'must be 0 .* or >= actuator.coulomb_friction'),
        ('actuator.static_friction', -1.0, 'must be >= 0'),
        ('actuator.stribeck_velocity', 0.0, 'must be > 0'),
        ('actuator.torque_constant', 0.0, 'must be > 0'),
        ('actuator.zero_length', -0.1, 'must be >= 0'),
        ('actuator.zero_length', [0.8], 'single number'),
        ('actuator.joint_names', ['m1', 'm2'], 'must have 6 entries'),
        ('actuator.joint_names', ['m', 'm', 'a', 'b', 'c', 'd'], 'distinct'),
        ('geometry.base_joint_axes', [0.0, 0.0, 1.0] * 5, 'must have 18 numbers, got 15'),
        ('geometry.platform_joint_axes', [0.0, 0.0, math.nan] * 6, 'must be finite'),
        ('geometry.base_joint_axes', [0.0, 0.0, 1.0] * 5 + [0.0] * 3, 'axis 6 .* zero vector'),
        ('geometry.platform_joint_axes', [0.0] * 3 + [1.0] * 15, 'axis 1 .* zero vector'),
    ],
)
def test_each_rule_names_the_parameter(name, value, words):
    with pytest.raises(ParameterError, match=words) as info:
        PlatformParameters.from_flat_dict({name: value})
    assert info.value.parameter == name
    assert f"'{name}'" in str(info.value)


def test_joint_axes_are_normalised_by_the_loader():
    """Any non-zero vector is accepted and normalised; [3, 4, 0] -> [0.6, 0.8, 0] (by hand)."""
    axes = [3.0, 4.0, 0.0, 0.0, 0.0, 2.0, 1e-300, 0.0, -1e-300, 1e300, 1e300, 1e300]
    axes += [0.0, -7.0, 0.0, 1.0, 1.0, 1.0]
    p = PlatformParameters.from_flat_dict({'geometry.base_joint_axes': axes})
    s2, s3 = math.sqrt(0.5), math.sqrt(1.0 / 3.0)
    expected = [[0.6, 0.8, 0], [0, 0, 1], [s2, 0, -s2], [s3, s3, s3], [0, -1, 0], [s3, s3, s3]]
    np.testing.assert_allclose(p.base_joint_axes, expected, rtol=1e-15, atol=1e-16)
    np.testing.assert_array_equal(p.platform_joint_axes, np.tile([0.0, 0.0, 1.0], (6, 1)))
    assert not p.base_joint_axes.flags.writeable


def test_normalised_joint_axes_round_trip_exactly():
    """Normalising twice changes no bit: the node compares flat dicts to reuse its model."""
    rng = np.random.default_rng(31)
    for _ in range(200):
        axes = rng.normal(size=(6, 3)) * 10.0 ** rng.uniform(-8, 8, (6, 1))
        p = PlatformParameters.default().replace(platform_joint_axes=axes)
        flat = p.to_flat_dict()
        assert PlatformParameters.from_flat_dict(flat).to_flat_dict() == flat
        np.testing.assert_allclose(np.linalg.norm(p.platform_joint_axes, axis=1), 1.0, rtol=1e-15)


def test_coincident_anchors_are_refused():
    anchors = default_parameter_values()['geometry.base_anchors']
    anchors[3:6] = anchors[0:3]
    with pytest.raises(ParameterError, match='anchors 1 and 2 coincide') as info:
        PlatformParameters.from_flat_dict({'geometry.base_anchors': anchors})
    assert info.value.parameter == 'geometry.base_anchors'


def test_degenerate_geometry_is_refused():
    """All platform anchors on one line through C: rotation about that line is not controlled."""
    line = []
    for k in range(6):
        line += [0.05 * (k - 2.5), 0.0, 0.0]
    with pytest.raises(ParameterError, match='degenerate geometry'):
        PlatformParameters.from_flat_dict({'geometry.platform_anchors': line})


def test_yaml_integers_are_accepted_for_doubles(tmp_path):
    """`0` for `0.0` is the classic ROS 2 YAML trap: the loader converts exact integers."""
    text = CONFIG.read_text()
    text, n_com = re.subn(r'com: \[0\.0, 0\.0, 0\.0\]', 'com: [0, 0, 0]', text)
    text, n_mass = re.subn(r'mass: 1\.0\b', 'mass: 1', text)
    assert n_com == 1 and n_mass == 1
    f = tmp_path / 'ints.yaml'
    f.write_text(text)
    p = PlatformParameters.from_yaml(f, NODE)
    assert p.piston_mass == 1.0 and isinstance(p.piston_mass, float)
    np.testing.assert_array_equal(p.platform_com, [0.0, 0.0, 0.0])


def test_wildcard_section_and_node_section_merge(tmp_path):
    f = tmp_path / 'p.yaml'
    f.write_text(
        '/**:\n  ros__parameters:\n    platform:\n      mass: 5.0\n    piston:\n      mass: 2.0\n'
        'stewart_feedforward:\n  ros__parameters:\n    piston:\n      mass: 3.0\n'
        '    max_condition_number: 100.0\n'
    )
    flat = node_parameters(f, NODE)
    assert flat == {
        'platform.mass': 5.0,
        'piston.mass': 3.0,
        'max_condition_number': 100.0,
    }  # node section wins
    p = PlatformParameters.from_yaml(f, NODE)  # node-only names left out
    assert (p.platform_mass, p.piston_mass) == (5.0, 3.0)
    f.write_text('/**/stewart_feedforward:\n  ros__parameters:\n    piston:\n      mass: 4.0\n')
    assert node_parameters(f, NODE) == {'piston.mass': 4.0}  # the key for a node in a namespace
    assert node_parameters(f, '/robot/stewart_feedforward') == {'piston.mass': 4.0}


@pytest.mark.parametrize(
    'content, words',
    [
        (
            'other_node:\n  ros__parameters: {}\n',
            'has no section for /stewart_feedforward',
        ),
        ('stewart_feedforward: [1, 2]\n', "must contain 'ros__parameters'"),
        ('stewart_feedforward: {ros__parameters: {a: [}\n', 'not valid YAML'),
    ],
)
def test_malformed_parameter_files_are_refused(tmp_path, content, words):
    f = tmp_path / 'bad.yaml'
    f.write_text(content)
    with pytest.raises(ParameterError, match=words):
        PlatformParameters.from_yaml(f, NODE)


def test_missing_parameter_file_is_refused(tmp_path):
    with pytest.raises(ParameterError, match='does not exist'):
        PlatformParameters.from_yaml(tmp_path / 'nope.yaml', NODE)


def test_replace_validates_and_round_trips():
    p = PlatformParameters.default()
    q = p.replace(piston_mass=2, platform_com=np.array([0.0, 0.01, 0.0]))
    assert q.piston_mass == 2.0 and p.piston_mass == 1.0
    np.testing.assert_array_equal(q.platform_com, [0.0, 0.01, 0.0])
    with pytest.raises(ParameterError, match='piston.mass'):
        p.replace(piston_mass=0.0)
    with pytest.raises(TypeError, match='unknown field'):
        p.replace(piston_weight=1.0)
    assert PlatformParameters.from_flat_dict(q.to_flat_dict()).to_flat_dict() == q.to_flat_dict()


def test_parameter_arrays_are_read_only():
    p = PlatformParameters.default()
    with pytest.raises(ValueError):
        p.base_anchors[0, 0] = 1.0


def test_validate_returns_canonical_floats():
    canonical, _ = validate_parameters({'piston.mass': 2, 'gravity': [0, 0, -10]})
    assert canonical['piston.mass'] == 2.0 and type(canonical['piston.mass']) is float
    assert all(type(x) is float for x in canonical['gravity'])


def test_model_from_parameters_uses_the_flat_names():
    m = PlatformModel.from_parameters({'platform.mass': 4.0}, backend='numpy')
    assert m.params.platform_mass == 4.0

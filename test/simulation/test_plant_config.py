"""
The plant node's parameter table (simulation/plant_config.py), no ROS: one batch, one reason.

The drives' default gains come from the model (``model_file``, else the plant), through the one
``resolve_gains`` that ``simulate`` uses; every bad value is refused with its parameter named.
"""

import math

import numpy as np
import pytest
from stewart_dynamics.feedforward.param_file import load_config, ParameterFileError
from stewart_dynamics.model.parameters import ParameterError
from stewart_dynamics.paths import default_params
from stewart_dynamics.simulation.drives import default_gains, resolve_gains
from stewart_dynamics.simulation.plant_config import (
    PLANT_NODE_PARAMETER_SPECS,
    PlantNodeConfig,
)
from stewart_dynamics.trajectories.paper import paper_trajectory
import yaml

DEFAULT = load_config(default_params()).params


def _heavier_model(tmp_path):
    """Write the shipped file with a rotor 4 times as heavy (other default gains); its path."""
    doc = yaml.safe_load(default_params().read_text())
    (section,) = doc.values()
    section['ros__parameters']['actuator']['rotor_inertia'] *= 4.0
    path = tmp_path / 'model.yaml'
    path.write_text(yaml.safe_dump(doc))
    return path


def test_defaults_are_the_shipped_plant_the_paper_start_and_its_default_gains():
    config = PlantNodeConfig.from_values({})
    assert set(config.values) == {s.name for s in PLANT_NODE_PARAMETER_SPECS}
    assert config.params.to_flat_dict() == DEFAULT.to_flat_dict()
    expected = default_gains(DEFAULT)
    assert (config.gains.kp, config.gains.kd) == (expected.kp, expected.kd)
    start = paper_trajectory(1000.0, 0.01)
    np.testing.assert_allclose(config.values['initial_position'], start.position[0],
                               rtol=0, atol=1e-15)
    q = np.asarray(config.values['initial_orientation'])
    np.testing.assert_allclose(abs(q @ start.orientation[0]), 1.0, rtol=0, atol=1e-14)
    assert not config.lockstep


def test_the_default_gains_are_the_models_as_in_simulate(tmp_path):
    model_file = _heavier_model(tmp_path)
    model = load_config(model_file).params
    config = PlantNodeConfig.from_values({'model_file': str(model_file), 'kd': -1.0})
    expected = resolve_gains(model)  # what simulate(model_params=model) uses
    assert (config.gains.kp, config.gains.kd) == (expected.kp, expected.kd)
    assert config.gains.kp > default_gains(DEFAULT).kp * 1.5  # the model's, not the plant's
    assert config.params.to_flat_dict() == DEFAULT.to_flat_dict()  # the plant stays the plant
    given = PlantNodeConfig.from_values({'model_file': str(model_file), 'kp': 2.5})
    assert (given.gains.kp, given.gains.kd) == (2.5, expected.kd)


def test_integers_are_accepted_for_doubles():
    config = PlantNodeConfig.from_values({'rate_hz': 500, 'clock': 'feedforward', 'kp': 2})
    assert config.values['rate_hz'] == 500.0 and isinstance(config.values['rate_hz'], float)
    assert config.gains.kp == 2.0 and config.lockstep


@pytest.mark.parametrize('name, value, words', [
    ('clock', 'bogus', "must be one of 'wall', 'feedforward'"),
    ('start', 'later', "must be one of 'first_command', 'pose'"),
    ('rate_hz', 0.0, 'must be > 0'),
    ('rate_hz', math.inf, 'must be finite'),
    ('queue_depth', 0, 'must be >= 1'),
    ('queue_depth', 1.5, 'must be an integer'),
    ('kp', 'abc', 'must be a number'),
    ('feedforward', 1, 'must be true or false'),
    ('initial_position', [0.0, 0.78], 'must have 3 numbers'),
    ('initial_orientation', [0.0, 0.0, 0.0, math.nan], 'element 3 must be finite'),
    ('clok', 'wall', 'is not a parameter of the plant node'),
])
def test_a_bad_value_names_its_parameter(name, value, words):
    with pytest.raises(ParameterError, match=words) as info:
        PlantNodeConfig.from_values({name: value})
    assert info.value.parameter == name


def test_a_missing_plant_file_is_refused(tmp_path):
    with pytest.raises(ParameterFileError, match='no such file'):
        PlantNodeConfig.from_values({'plant_file': str(tmp_path / 'nope.yaml')})

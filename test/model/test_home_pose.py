"""The home pose and the platform frame in the parameter table."""

import numpy as np
import pytest

from stewart_dynamics.model.parameters import ParameterError, PlatformParameters


def test_home_pose_defaults_and_round_trip():
    p = PlatformParameters.default()
    np.testing.assert_array_equal(p.home_position, [0.0, 0.0, 0.78])
    np.testing.assert_array_equal(p.home_orientation, [0.0, 0.0, 0.0])
    assert p.platform_frame == 'stewart_platform'
    q = p.replace(home_position=[0.1, 0.0, 0.45], platform_frame='top')
    assert q.to_flat_dict()['home.position'] == [0.1, 0.0, 0.45]
    assert PlatformParameters.from_flat_dict(q.to_flat_dict()).platform_frame == 'top'


def test_platform_frame_must_differ_from_base_frame():
    with pytest.raises(ParameterError, match='platform_frame'):
        PlatformParameters.from_flat_dict({'platform_frame': 'stewart_base'})

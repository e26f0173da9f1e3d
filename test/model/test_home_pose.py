"""The home pose parameters and the Bryan-angle conversions of eq. (1)."""

import numpy as np
import pytest

from stewart_dynamics.model.kinematics import (
    bryan_quaternions,
    quaternion_to_rotation,
    rotation_to_bryan,
)
from stewart_dynamics.model.parameters import ParameterError, PlatformParameters


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def test_bryan_quaternion_is_rx_ry_rz_and_inverts():
    angles = np.random.default_rng(19).uniform(-1.5, 1.5, (200, 3))
    R = quaternion_to_rotation(bryan_quaternions(*angles.T))
    for k in range(0, 200, 37):
        a, b, c = angles[k]
        np.testing.assert_allclose(R[k], _rx(a) @ _ry(b) @ _rz(c), rtol=0, atol=1e-14)
    np.testing.assert_allclose(rotation_to_bryan(R), angles, rtol=0, atol=1e-12)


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

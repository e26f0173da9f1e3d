"""
The paper's section 8 setpoint stream (stewart_dynamics.trajectories.paper).

Exact ends, consistent derivatives, the stated orientation (through the core's one quaternion
helper), sensible leg lengths, integer stamps, and the setpoint batch it is.
"""

import math

import numpy as np
import pytest

from stewart_dynamics.feedforward.setpoints import LAYOUT, SetpointBatch
from stewart_dynamics.model.kinematics import quaternion_to_rotation
from stewart_dynamics.trajectories.paper import (
    DEFAULT_START_NS,
    HOME_POSITION,
    paper_trajectory,
    quintic,
)


def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def test_orientation_is_rx_ry_rz_of_the_paper():
    s = paper_trajectory(100.0, 1.0)
    R = quaternion_to_rotation(s.orientation)
    expected = _rx(math.radians(15)) @ _ry(math.radians(10)) @ _rz(math.radians(5))
    np.testing.assert_allclose(R, np.broadcast_to(expected, R.shape), atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(s.orientation, axis=1), 1.0, atol=1e-15)
    assert np.all(s.angular_velocity == 0) and np.all(s.angular_acceleration == 0)


def test_stamps_are_integer_ns_one_per_setpoint():
    s = paper_trajectory(1000.0, 4.0)
    assert s.stamps.dtype == np.int64
    assert len(s) == 4001
    assert s.stamps[0] == DEFAULT_START_NS
    assert np.all(np.diff(s.stamps) == 1_000_000)
    s3 = paper_trajectory(
        300.0, 1.0
    )  # 1e9/300 is not an integer: rounded, still strictly increasing
    assert len(s3) == 301 and np.all(np.diff(s3.stamps) > 0)
    assert s3.stamps[-1] - s3.stamps[0] == 1_000_000_000


def test_smooth_start_and_stop_at_home():
    s = paper_trajectory(1000.0, 4.0)
    for k in (0, -1):
        np.testing.assert_allclose(s.position[k], HOME_POSITION, atol=1e-15)
        np.testing.assert_allclose(s.linear_velocity[k], 0.0, atol=1e-15)
        np.testing.assert_allclose(s.linear_acceleration[k], 0.0, atol=1e-15)
    # it does move: a few cm, and the extremes are the documented amplitudes
    dev = s.position - np.array(HOME_POSITION)
    np.testing.assert_allclose(np.abs(dev).max(axis=0), [0.04, 0.03, 0.02], rtol=1e-3)


def test_velocity_and_acceleration_are_the_derivatives():
    s = paper_trajectory(2000.0, 4.0)
    t = s.times
    h = t[1] - t[0]
    v_fd = (s.position[2:] - s.position[:-2]) / (2 * h)
    a_fd = (s.linear_velocity[2:] - s.linear_velocity[:-2]) / (2 * h)
    a_fd2 = (s.position[2:] - 2 * s.position[1:-1] + s.position[:-2]) / h**2
    vmax = np.abs(s.linear_velocity).max()
    amax = np.abs(s.linear_acceleration).max()
    assert vmax > 0.05 and amax > 0.2  # not a trivially zero profile
    np.testing.assert_allclose(s.linear_velocity[1:-1], v_fd, atol=1e-5 * vmax)
    np.testing.assert_allclose(s.linear_acceleration[1:-1], a_fd, atol=1e-5 * amax)
    np.testing.assert_allclose(s.linear_acceleration[1:-1], a_fd2, atol=1e-4 * amax)


def test_quintic_boundary_conditions():
    s, ds, dds = quintic(np.array([0.0, 0.5, 1.0]))
    np.testing.assert_allclose(s, [0, 0.5, 1])
    np.testing.assert_allclose(ds[[0, 2]], 0)
    np.testing.assert_allclose(dds, [0, 0, 0], atol=1e-12)
    assert ds[1] == pytest.approx(1.875)


def test_leg_lengths_stay_well_inside_the_default_limits():
    from stewart_dynamics.model.parameters import PlatformParameters

    p = PlatformParameters.default()
    s = paper_trajectory(200.0, 4.0)
    R = quaternion_to_rotation(s.orientation)
    B = s.position[:, None, :] + np.einsum('nij,kj->nki', R, p.platform_anchors)
    L = np.linalg.norm(B - p.base_anchors[None], axis=2)
    assert L.min() > 0.7 and L.max() < 0.95  # node limits are [0.6, 1.1] m
    assert (L.max(0) - L.min(0)).min() > 0.02  # every leg actually strokes


@pytest.mark.parametrize('rate,duration', [(0, 1), (-5, 1), (100, 0), (float('nan'), 1), (1, 0.1)])
def test_bad_rate_or_duration(rate, duration):
    with pytest.raises(ValueError):
        paper_trajectory(rate, duration)


def test_the_stream_is_a_setpoint_batch_with_increasing_stamps():
    s = paper_trajectory(10.0, 1.0, frame_id='base')
    assert isinstance(s, SetpointBatch) and s.frame_id == 'base'
    assert s.values.shape == (11, 19) and np.all(np.diff(s.stamps) > 0)
    start = 0
    for name, width in LAYOUT:  # the views are the columns of the one layout
        np.testing.assert_array_equal(getattr(s, name), s.values[:, start:start + width])
        start += width
    first = next(iter(s))
    assert first.stamp_ns == s.stamps[0] and first.values == tuple(s.values[0])
    assert first.frame_ids == ('base',)


def test_batch_validates_shapes():
    s = paper_trajectory(10.0, 1.0)
    with pytest.raises(ValueError, match='orientation'):
        SetpointBatch.from_vectors(
            s.stamps,
            s.position,
            s.orientation[:, :3],
            s.linear_velocity,
            s.angular_velocity,
            s.linear_acceleration,
            s.angular_acceleration,
        )
    with pytest.raises(ValueError, match='integer'):
        SetpointBatch(s.stamps.astype(float), s.values)

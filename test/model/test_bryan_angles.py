"""
The one Bryan-angle conversion (model/kinematics.py, eqs. 46 and 51).

Checked against the rotation matrices Rx Ry Rz written out here, against the exact derivative of
their product (omega~ = dR/dt R^T) and against a complex-step derivative of omega (exact to
round-off, no step-size error).
"""

import numpy as np
import pytest

from stewart_dynamics.model.kinematics import (
    bryan_angular_motion,
    bryan_quaternions,
    quaternion_to_rotation,
    rotation_to_bryan,
)


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _drx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[0, 0, 0], [0, -s, -c], [0, c, -s]])


def _dry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[-s, 0, c], [0, 0, 0], [-c, 0, -s]])


def _drz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[-s, -c, 0], [c, -s, 0], [0, 0, 0]])


def _angles(n, seed):
    return np.random.default_rng(seed).uniform(-1.5, 1.5, (n, 3))


@pytest.mark.parametrize('axis, rot', [(0, _rx), (1, _ry), (2, _rz)])
def test_single_axes(axis, rot):
    angles = [0.0, 0.0, 0.0]
    angles[axis] = 0.3
    q = bryan_quaternions(*angles)
    assert q.shape == (4,)
    np.testing.assert_allclose(quaternion_to_rotation(q), rot(0.3), rtol=0, atol=1e-15)


def test_the_batch_is_rx_ry_rz_and_unit():
    a = _angles(50, seed=4)
    q = bryan_quaternions(a[:, 0], a[:, 1], a[:, 2])
    assert q.shape == (50, 4)
    expected = np.stack([_rx(x) @ _ry(y) @ _rz(z) for x, y, z in a])
    np.testing.assert_allclose(quaternion_to_rotation(q), expected, rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, rtol=0, atol=1e-15)
    # a scalar broadcasts against arrays
    q0 = bryan_quaternions(a[:, 0], 0.0, a[:, 2])
    np.testing.assert_allclose(
        quaternion_to_rotation(q0), np.stack([_rx(x) @ _rz(z) for x, z in a[:, [0, 2]]]),
        rtol=0, atol=1e-15,
    )


def test_omega_is_the_derivative_of_r():
    a, da = _angles(40, seed=5), _angles(40, seed=6)
    omega, _ = bryan_angular_motion(a, da, np.zeros_like(a))
    for (x, y, z), (dx, dy, dz), w in zip(a, da, omega):
        R = _rx(x) @ _ry(y) @ _rz(z)
        dR = (
            dx * _drx(x) @ _ry(y) @ _rz(z)
            + dy * _rx(x) @ _dry(y) @ _rz(z)
            + dz * _rx(x) @ _ry(y) @ _drz(z)
        )
        W = dR @ R.T
        np.testing.assert_allclose(W, -W.T, rtol=0, atol=1e-14)
        np.testing.assert_allclose([W[2, 1], W[0, 2], W[1, 0]], w, rtol=0, atol=1e-14)


def test_domega_is_the_time_derivative_of_omega():
    """Complex step along angles(t) = a + da t + dda t^2 / 2 at t = 0: exact to round-off."""
    a, da, dda = _angles(40, seed=7), _angles(40, seed=8), _angles(40, seed=9)
    h = 1e-30
    omega, domega = bryan_angular_motion(a, da, dda)
    stepped, _ = bryan_angular_motion(a + 1j * h * da, da + 1j * h * dda, np.zeros_like(a))
    np.testing.assert_allclose(stepped.real, omega, rtol=0, atol=1e-15)
    np.testing.assert_allclose(stepped.imag / h, domega, rtol=0, atol=1e-13)


def test_rates_about_one_axis_only():
    a = _angles(10, seed=10)
    rate = np.zeros_like(a)
    rate[:, 0] = 2.0
    omega, domega = bryan_angular_motion(a, rate, np.zeros_like(a))
    np.testing.assert_array_equal(omega, np.tile([2.0, 0.0, 0.0], (10, 1)))
    np.testing.assert_array_equal(domega, np.zeros_like(a))


def test_rotation_to_bryan_inverts_the_conversion():
    """rotation_to_bryan(Rx(a) Ry(b) Rz(c)) = (a, b, c) for |b| < pi/2, |a|, |c| < pi."""
    angles = np.random.default_rng(19).uniform(-1.5, 1.5, (200, 3))
    R = np.array([_rx(a) @ _ry(b) @ _rz(c) for a, b, c in angles])
    np.testing.assert_allclose(rotation_to_bryan(R), angles, rtol=0, atol=1e-12)
    q = bryan_quaternions(angles[:, 0], angles[:, 1], angles[:, 2])
    np.testing.assert_allclose(rotation_to_bryan(quaternion_to_rotation(q)), angles,
                               rtol=0, atol=1e-12)

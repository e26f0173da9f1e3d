"""
Leg kinematics of the core (lengths, rates, accelerations) against geometry and finite differences.

Trajectory: reference_model.trajectory, p(t) = home + sinusoids (4 cm), R(t) = Rz(a)Ry(b)Rx(c) with
sinusoidal angles (up to ~11 deg), omega and alpha from the analytic derivative (themselves checked
against finite differences of R(t) in test_physics_selfcheck.py).
"""

import numpy as np
import pytest

import reference_model as rm

rm.add_paths()
from stewart_dynamics import PlatformModel, PlatformParameters  # noqa: E402

T0S = np.array([0.0, 0.33, 0.8, 1.45, 2.2])


@pytest.fixture(scope='module')
def core():
    model, _, rp = rm.make_models(PlatformModel, PlatformParameters)
    return model, rp


def _core_on_times(model, ts):
    r = rm.run_core(model, rm.trajectory_samples(np.asarray(ts).ravel()))
    sh = np.shape(ts) + (6,)
    return (
        np.asarray(r.lengths).reshape(sh),
        np.asarray(r.rates).reshape(sh),
        np.asarray(r.accelerations).reshape(sh),
    )


def test_home_pose_lengths(core):
    """
    Check the home-pose leg lengths of the contract (0.829815 m).

    Contract: home pose p_C=[0,0,0.78], identity -> all legs 0.83 m (exact value by the law of
    cosines, 0.829815 m; |l-0.83| < 5e-4).  Wrong anchor angles or a wrong leg pairing change it.
    """
    model, _ = core
    z = np.zeros((1, 3))
    r = model.inverse_dynamics(rm.HOME_POSITION[None], np.array([[0.0, 0, 0, 1]]), z, z, z, z)
    exact = np.sqrt(0.25 + 0.09 - 0.3 * np.cos(np.deg2rad(30)) + 0.78**2)
    np.testing.assert_allclose(np.asarray(r.lengths), exact * np.ones((1, 6)), rtol=0, atol=1e-12)
    assert np.all(np.abs(np.asarray(r.lengths) - 0.83) < 5e-4)
    np.testing.assert_allclose(np.asarray(r.rates), 0, atol=1e-15)
    np.testing.assert_allclose(np.asarray(r.accelerations), 0, atol=1e-15)


def test_lengths_match_geometry(core):
    """
    Check the leg lengths against |p_C + R b_i - A_i| computed here.

    l_i = |p_C + R b_i - A_i| computed here (quaternion x,y,z,w), on random poses (rot. <= 15 deg)
    and on the trajectory; 1e-12 m.  A transposed R or a (w,x,y,z) quaternion order fails.
    """
    model, rp = core
    rng = np.random.default_rng(101)
    st = rm.random_states(rng, 20)
    r = rm.run_core(model, st)
    mine = np.array([rm.lengths(rp, st[0][s], st[1][s]) for s in range(20)])
    np.testing.assert_allclose(np.asarray(r.lengths), mine, rtol=0, atol=1e-12)
    l, _, _ = _core_on_times(model, T0S)
    mine = np.array([rm.lengths(rp, *rm.trajectory(t)[:2]) for t in T0S])
    np.testing.assert_allclose(l, mine, rtol=0, atol=1e-12)


def test_rates_match_fd_of_lengths(core):
    """
    Check dl/dt against finite differences of the lengths.

    dl/dt = 8th-order central FD of the core's lengths (h=3e-3 s: truncation ~h^8 l^(9) < 1e-13,
    round-off ~eps*l/h ~ 1e-13; measured error on the reference ~5e-14 m/s) -> atol 1e-10 m/s,
    while rates are ~0.1-0.3 m/s, so a sign error or a missing omega x r term fails.
    """
    model, _ = core
    h = 3e-3
    ts = T0S[:, None] + h * rm.FD_OFFSETS[None, :]
    l, rates, _ = _core_on_times(model, ts)
    fd = (l * rm.FD1[None, :, None]).sum(axis=1) / h
    assert np.abs(rates[:, 4]).max() > 0.05
    np.testing.assert_allclose(rates[:, 4], fd, rtol=0, atol=1e-10)


def test_accelerations_match_fd(core):
    """
    Check d2l/dt2 against finite differences of lengths and rates.

    d2l/dt2 = 8th-order second central FD of the lengths (h=1e-2: error ~5e-12 on the reference;
    atol 1e-9 m/s^2) and = 8th-order FD of the core's rates (h=3e-3: error ~1e-13; atol 1e-10).
    Accelerations are ~0.5-1 m/s^2; a missing centripetal (|v|^2 - l'^2)/l term (~0.02) fails.
    """
    model, _ = core
    h = 1e-2
    ts = T0S[:, None] + h * rm.FD_OFFSETS[None, :]
    l, _, acc = _core_on_times(model, ts)
    fd = (l * rm.FD2[None, :, None]).sum(axis=1) / h**2
    assert np.abs(acc[:, 4]).max() > 0.3
    np.testing.assert_allclose(acc[:, 4], fd, rtol=0, atol=1e-9)
    h = 3e-3
    ts = T0S[:, None] + h * rm.FD_OFFSETS[None, :]
    _, rates, acc = _core_on_times(model, ts)
    fd = (rates * rm.FD1[None, :, None]).sum(axis=1) / h
    np.testing.assert_allclose(acc[:, 4], fd, rtol=0, atol=1e-10)

"""
Compare the core's inverse dynamics with the independent reference.

The reference is reference_model.ne_inverse_dynamics: a 78x78 Newton-Euler of the 13 bodies with
explicit joint reactions, itself checked against a virtual-power assembly, power balance and
virtual work in test_physics_selfcheck.py.

With the contract's conventions (piston inertia at the current length, no dI/dt term) the forces
are unique, so any correct formulation agrees to round-off: forces to 1e-9 of the force scale,
lengths/rates/accelerations to 1e-12.  Random states near home (+-5 cm, <= 15 deg), twists up to
0.3 m/s, 1 rad/s, accelerations up to 3 m/s^2, 10 rad/s^2: velocity-product terms are then ~1e-2 of
the forces, far above tolerance, so any sign error in them fails.  This is the test that catches
the terms the power balance cannot see (gyroscopic moments, the cylinder's centripetal force): see
test_physics_power.py.

The golden bag bags/paper_feedforward is the package's own output (the regression tests compare
with it); test_golden_bag_matches_the_reference_model checks a sample of it against the reference.
"""

import pathlib

import numpy as np
import pytest

import reference_model as rm

rm.add_paths()
from stewart_dynamics import PlatformModel, PlatformParameters  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[2]

CASES = {
    'table1': {},
    'k0': {'piston_inertia_length_coeff': 0.0},
    'com_offset_tilted_gravity': {
        'platform_com': [0.01, -0.02, 0.03],
        'gravity': [1.2, -0.8, -9.7],
    },
    'com_offset_tilted_gravity_k0': {
        'platform_com': [0.01, -0.02, 0.03],
        'gravity': [1.2, -0.8, -9.7],
        'piston_inertia_length_coeff': 0.0,
    },
    # amplified k: the length-dependent piston inertia dominates I2y, I2z
    'large_k': {'piston_inertia_length_coeff': 5.0},
    # unequal transverse moments: the leg frame's roll about n (Ry(beta) Rz(gamma)) matters, and
    # unequal platform moments expose a transposed R or swapped axes; other CoM distances
    'asymmetric_inertias': {
        'cylinder_inertia': [0.0002, 0.003, 0.006],
        'piston_inertia': [0.0013, 0.0004, 0.0011],
        'platform_inertia': [0.2, 0.3, 0.45],
        'cylinder_com': 0.2,
        'piston_com': 0.3,
        'platform_com': [-0.02, 0.015, -0.01],
    },
}


def test_default_parameters_are_contract_table1():
    """
    Check that the default parameters and the config file are Table 1 and the default geometry.

    PlatformParameters.default() and from_yaml(config/stewart_platform.yaml) must equal the
    contract's values, typed independently in reference_model.RefParams.
    """
    rm.assert_params_match(PlatformParameters.default(), rm.RefParams())
    yaml = ROOT / 'config' / 'stewart_platform.yaml'
    params = PlatformParameters.from_yaml(str(yaml), 'stewart_feedforward')
    rm.assert_params_match(params, rm.RefParams(), rtol=1e-12)


@pytest.mark.parametrize('case', list(CASES))
def test_core_matches_reference(case):
    """Forces, lengths, rates, accelerations of the core = reference, 12 random states."""
    model, _, rp = rm.make_models(PlatformModel, PlatformParameters, **CASES[case])
    rng = np.random.default_rng(300 + list(CASES).index(case))
    st = rm.random_states(rng, 12)
    r = rm.run_core(model, st)
    l, ld, ldd, G = rm.reference_batch(rp, *st)
    np.testing.assert_allclose(np.asarray(r.lengths), l, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.asarray(r.rates), ld, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.asarray(r.accelerations), ldd, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.asarray(r.forces), G, rtol=1e-9, atol=1e-9 * np.abs(G).max())


@pytest.mark.parametrize('kind', ['pure_translation', 'pure_rotation', 'fast'])
def test_core_matches_reference_special_motions(kind):
    """
    Compare with the reference on special motions.

    Pure translation (R = I, omega = alpha = 0), pure rotation about C (v = a = 0) and a fast
    motion (1 m/s, 4 rad/s: gyroscopic and centripetal terms of the legs are O(1) of the forces).
    """
    model, _, rp = rm.make_models(
        PlatformModel, PlatformParameters, platform_com=[0.01, -0.02, 0.03]
    )
    rng = np.random.default_rng({'pure_translation': 401, 'pure_rotation': 402, 'fast': 403}[kind])
    pos, quat, vel, omg, acc, alp = rm.random_states(rng, 8)
    if kind == 'pure_translation':
        quat = np.tile([0.0, 0, 0, 1], (8, 1))
        omg = 0 * omg
        alp = 0 * alp
    elif kind == 'pure_rotation':
        pos = np.tile(rm.HOME_POSITION, (8, 1))
        vel = 0 * vel
        acc = 0 * acc
    else:
        vel = vel / 0.3
        omg = omg * 4.0
        acc = acc * 3.0
        alp = alp * 3.0
    st = (pos, quat, vel, omg, acc, alp)
    r = rm.run_core(model, st)
    l, ld, ldd, G = rm.reference_batch(rp, *st)
    np.testing.assert_allclose(np.asarray(r.rates), ld, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.asarray(r.accelerations), ldd, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.asarray(r.forces), G, rtol=1e-9, atol=1e-9 * np.abs(G).max())


def test_condition_number_sane():
    """r.condition: shape (N,), finite, >= 1; well-conditioned (< 1e3) near home."""
    model, _, _ = rm.make_models(PlatformModel, PlatformParameters)
    st = rm.random_states(np.random.default_rng(500), 5)
    c = np.asarray(rm.run_core(model, st).condition)
    assert c.shape == (5,)
    assert np.all(np.isfinite(c)) and np.all(c >= 1.0 - 1e-12) and np.all(c < 1e3)


GOLDEN_BAG = ROOT / 'bags' / 'paper_feedforward'
TRAJECTORY_BAG = ROOT / 'bags' / 'paper_trajectory'


def _read_mcap(directory, topics):
    """Read a rosbag2 directory with mcap_ros2 alone: {stamp [ns]: {topic: msg}}."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter('ignore', DeprecationWarning)
        from mcap_ros2.reader import read_ros2_messages

    (mcap,) = directory.glob('*.mcap')
    out = {}
    for m in read_ros2_messages(str(mcap), topics=topics):
        stamp = m.ros_msg.header.stamp
        out.setdefault(stamp.sec * 10**9 + stamp.nanosec, {})[m.channel.topic] = m.ros_msg
    return out


def test_golden_bag_matches_the_reference_model():
    """
    Check 20 stamps spread over the golden bag against the reference model.

    bags/paper_feedforward is recorded through the node, so the regression tests that compare with
    it would keep a wrong output. Here the setpoints of bags/paper_trajectory (same stamps) go
    through reference_model with the contract's Table 1 parameters (= config/stewart_platform.yaml,
    test_default_parameters_are_contract_table1): lengths, rates and forces at rtol 1e-9. The bags
    are read with mcap_ros2, not with the package's bag tools.
    """
    topics = ['/platform/pose_setpoint', '/platform/twist_setpoint', '/platform/accel_setpoint']
    setpoints = _read_mcap(TRAJECTORY_BAG, topics)
    golden = _read_mcap(GOLDEN_BAG, ['/legs/feedforward'])
    assert sorted(golden) == sorted(setpoints) and len(golden) == 4001
    stamps = sorted(golden)
    sample = [stamps[k] for k in np.linspace(0, len(stamps) - 1, 20).round().astype(int)]

    def xyz(v):
        return np.array([v.x, v.y, v.z])

    rp = rm.RefParams()
    for stamp in sample:
        pose = setpoints[stamp]['/platform/pose_setpoint'].pose
        twist = setpoints[stamp]['/platform/twist_setpoint'].twist
        accel = setpoints[stamp]['/platform/accel_setpoint'].accel
        o = pose.orientation
        state = (
            xyz(pose.position),
            np.array([o.x, o.y, o.z, o.w]),
            xyz(twist.linear),
            xyz(twist.angular),
            xyz(accel.linear),
            xyz(accel.angular),
        )
        legs = rm.leg_state(rp, *state)['legs']
        forces = rm.ne_inverse_dynamics(rp, *state)
        js = golden[stamp]['/legs/feedforward']
        msg = f'stamp {stamp}'
        np.testing.assert_allclose(js.position, [x['l'] for x in legs], rtol=1e-9, err_msg=msg)
        np.testing.assert_allclose(
            js.velocity, [x['ld'] for x in legs], rtol=1e-9, atol=1e-12, err_msg=msg
        )
        np.testing.assert_allclose(
            js.effort, forces, rtol=1e-9, atol=1e-9 * np.abs(forces).max(), err_msg=msg
        )

"""
Passive-joint angles of the core (issue 10) against an independent reference and FD.

Contract: ``base_joint_angles[:, i]`` is the angle between the unit leg direction n_i (A_i to B_i,
in R_b) and the U joint's neutral axis a_i (``geometry.base_joint_axes``, in R_b);
``platform_joint_angles[:, i]`` the angle between n_i and R c_i (``geometry.platform_joint_axes``,
in R_p, R the platform orientation). Axes are any non-zero vectors, normalised by the loader.

The reference is ``reference_drive.joint_state`` (own inverse kinematics from the anchors, angle
``atan2(|u x v|, u . v)``, analytic rates). Geometry: anchors moved by up to 1 cm (seeded) from the
default circles, axes tilted by 0.25-0.6 rad from the home leg directions, each leg differently,
given unnormalised (scales 0.3-4), platform CoM offset. So neither the symmetric default geometry
nor the default axes can hide a leg permutation, a missing normalisation or a wrong frame.
"""

import numpy as np
import pytest

import reference_drive as rd
import reference_model as rm

rm.add_paths()
from stewart_dynamics import ParameterError, PlatformModel, PlatformParameters  # noqa: E402

BACKENDS = ('numpy', 'numba')
Z18 = [0.0, 0.0, 1.0] * 6

_rng = np.random.default_rng(1010)
BASE_ANCHORS = rm.RefParams().base_anchors + _rng.uniform(-0.01, 0.01, size=(6, 3))
PLATFORM_ANCHORS = rm.RefParams().platform_anchors + _rng.uniform(-0.01, 0.01, size=(6, 3))
MECH = {
    'geometry.base_anchors': BASE_ANCHORS.ravel().tolist(),
    'geometry.platform_anchors': PLATFORM_ANCHORS.ravel().tolist(),
    'platform.com': [0.012, -0.018, 0.025],
}
REF = rd.ref_params_from_flat(MECH)
_N_HOME = rd.leg_directions(REF, rm.HOME_POSITION, np.eye(3))
BASE_AXES = rd.tilted(_N_HOME, _rng.uniform(0.25, 0.6, size=6), _rng)
PLATFORM_AXES = rd.tilted(_N_HOME, _rng.uniform(0.25, 0.6, size=6), _rng)
BASE_SCALES = _rng.uniform(0.3, 4.0, size=6)
PLATFORM_SCALES = _rng.uniform(0.3, 4.0, size=6)
AXES = {
    rd.BASE_AXES_PARAM: (BASE_AXES * BASE_SCALES[:, None]).ravel().tolist(),
    rd.PLATFORM_AXES_PARAM: (PLATFORM_AXES * PLATFORM_SCALES[:, None]).ravel().tolist(),
}

_MODELS = {}


def model_for(flat, backend):
    """Build (and cache per test session) the core model of a flat parameter dict."""
    key = (repr(sorted(flat.items())), backend)
    if key not in _MODELS:
        _MODELS[key] = PlatformModel(PlatformParameters.from_flat_dict(flat), backend=backend)
    return _MODELS[key]


def angles(model, states):
    """Run the core and return (base, platform) joint angles as (N, 6) float arrays."""
    r = rm.run_core(model, states)
    base = np.asarray(r.base_joint_angles, float)
    plat = np.asarray(r.platform_joint_angles, float)
    n = len(states[0])
    assert base.shape == (n, 6) and plat.shape == (n, 6)
    return base, plat


def reference_angles(P, base_axes, platform_axes, states):
    """Return the reference (base, platform, base_rate, platform_rate), each (N, 6)."""
    rows = [
        rd.joint_state(P, base_axes, platform_axes, states[0][s], states[1][s], states[2][s],
                       states[3][s])
        for s in range(len(states[0]))
    ]
    return tuple(np.array([row[k] for row in rows])
                 for k in ('base', 'platform', 'base_rate', 'platform_rate'))


def static_states(pos, quat):
    """Return states (pos, quat, 0, 0, 0, 0) for (N, 3) positions and (N, 4) quaternions."""
    z = np.zeros((len(pos), 3))
    return np.asarray(pos, float), np.asarray(quat, float), z, z, z, z


# ------------------------------------------------------------------------- reference self-checks
def test_reference_rates_match_fd_of_reference_angles():
    """
    Check the reference's analytic rates against 8th-order FD of its own angles.

    Validates reference_drive.joint_state itself (no core involved). h = 3e-3 s: truncation
    ~h^8 phi^(9) < 1e-13, round-off ~eps phi / h ~ 1e-13; tolerance 1e-10 rad/s against rates of
    ~0.05-0.3 rad/s.
    """
    ts = np.array([0.1, 0.7, 1.3, 2.05, 2.9])
    h = 3e-3

    def ang(t):
        p, R, _, _, _, _ = rm.trajectory(t)
        s = rd.joint_state(REF, AXES[rd.BASE_AXES_PARAM], AXES[rd.PLATFORM_AXES_PARAM], p, R,
                           np.zeros(3), np.zeros(3))
        return np.concatenate([s['base'], s['platform']])

    for t in ts:
        p, R, v, w, _, _ = rm.trajectory(t)
        s = rd.joint_state(REF, AXES[rd.BASE_AXES_PARAM], AXES[rd.PLATFORM_AXES_PARAM], p, R, v, w)
        rate = np.concatenate([s['base_rate'], s['platform_rate']])
        assert np.abs(rate).max() > 0.05
        np.testing.assert_allclose(rm.fd1(ang, t, h), rate, rtol=0, atol=1e-10)


def test_reference_angle_formula_closed_forms():
    """
    Check reference_drive.angle_between on exact cases: 0, pi/2, pi, 1e-9 rad, and 2.9 rad.

    Exact values by construction (unit vectors at a chosen angle), tolerance 1e-15 rad absolute,
    i.e. full precision even at 1e-9 rad and near pi, where arccos of the dot product fails.
    """
    ex, ey = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    for ang in (0.0, 1e-9, 0.5 * np.pi, 2.9, np.pi - 1e-9, np.pi):
        v = np.cos(ang) * ex + np.sin(ang) * ey
        assert abs(rd.angle_between(ex, 7.0 * v) - ang) <= 1e-15


# ----------------------------------------------------------------------------- core vs reference
@pytest.mark.parametrize('backend', BACKENDS)
def test_angles_match_reference_on_random_states(backend):
    """
    Compare the core's angles with the reference on 30 random poses (seeded), 1e-12 rad.

    Perturbed anchors, tilted and unnormalised axes. A leg permutation of the axes, a base axis
    rotated with the platform, R^T instead of R for the platform axis, a missing normalisation or a
    leg direction from B to A each change the angles by ~0.01-3 rad.
    """
    model = model_for({**MECH, **AXES}, backend)
    st = rm.random_states(np.random.default_rng(1011), 30, max_deg=20.0)
    base, plat = angles(model, st)
    rb, rp, _, _ = reference_angles(REF, AXES[rd.BASE_AXES_PARAM], AXES[rd.PLATFORM_AXES_PARAM],
                                    st)
    np.testing.assert_allclose(base, rb, rtol=0, atol=1e-12)
    np.testing.assert_allclose(plat, rp, rtol=0, atol=1e-12)


@pytest.mark.parametrize('backend', BACKENDS)
def test_default_axes_home_pose_closed_form(backend):
    """
    Check the default axes ([0, 0, 1] each) at the home pose against the law of cosines, 1e-12 rad.

    Default geometry: A_i on a 0.5 m circle, b_i on a 0.3 m circle, each leg's anchors 30 deg apart
    in azimuth (contract angles [-15, 15, 105, 135, 225, 255] and [-45, 45, 75, 165, 195, 285]
    deg),
    C at [0, 0, 0.78] m, R = I. Every leg leans from the vertical by
    atan2(sqrt(0.5^2 + 0.3^2 - 2 0.5 0.3 cos 30 deg), 0.78) = 0.3483 rad, at both joints. The same
    model with [0, 0, 1] given explicitly must give identical angles.
    """
    st = static_states(rm.HOME_POSITION[None], np.array([[0.0, 0.0, 0.0, 1.0]]))
    exact = np.arctan2(np.sqrt(0.25 + 0.09 - 0.3 * np.cos(np.deg2rad(30.0))), 0.78)
    base, plat = angles(model_for({}, backend), st)
    np.testing.assert_allclose(base, exact * np.ones((1, 6)), rtol=0, atol=1e-12)
    np.testing.assert_allclose(plat, exact * np.ones((1, 6)), rtol=0, atol=1e-12)
    explicit = model_for({rd.BASE_AXES_PARAM: Z18, rd.PLATFORM_AXES_PARAM: Z18}, backend)
    b2, p2 = angles(explicit, st)
    np.testing.assert_array_equal(b2, base)
    np.testing.assert_array_equal(p2, plat)


@pytest.mark.parametrize('backend', BACKENDS)
def test_default_axes_yaw_gives_equal_angles(backend):
    """
    Check base angle = platform angle for default axes when R is a pure rotation about z.

    Then R [0, 0, 1] = [0, 0, 1] = a_i, so both angles are the angle of n_i with the vertical,
    for any position (10 random positions and yaw angles, seeded, 1e-13 rad). A platform axis taken
    in R_b (no R) would also pass this case, so the next test rotates it.
    """
    rng = np.random.default_rng(1012)
    pos = rm.HOME_POSITION + rng.uniform(-0.05, 0.05, size=(10, 3))
    quat = np.array([rm.matrix_to_quat(rm.Rz(a)) for a in rng.uniform(-0.5, 0.5, size=10)])
    st = static_states(pos, quat)
    base, plat = angles(model_for(MECH, backend), st)
    n = np.array([rd.leg_directions(REF, pos[s], quat[s]) for s in range(10)])
    np.testing.assert_allclose(base, np.arctan2(np.hypot(n[..., 0], n[..., 1]), n[..., 2]),
                               rtol=0, atol=1e-13)
    np.testing.assert_allclose(plat, base, rtol=0, atol=1e-13)


def _aligned_pose():
    """Return a pose (position, quaternion, R) well away from home: 4 cm off, 17 deg rotation."""
    R = rm.rot_axis_angle(np.deg2rad(17.0) * np.array([0.48, -0.6, 0.64]))
    pos = rm.HOME_POSITION + np.array([0.03, -0.04, 0.02])
    return pos, rm.matrix_to_quat(R), R


@pytest.mark.parametrize('backend', BACKENDS)
def test_leg_along_neutral_axis_gives_zero_and_opposite_gives_pi(backend):
    """
    Check 0 when each axis is along its leg at a rotated pose, and pi when it is opposite.

    Axes a_i = s_i n_i and c_i = s_i R^T n_i (n_i from the reference at that pose, s_i positive
    scales 0.05-20): every angle is 0 (1e-12 rad). With c_i = -s_i R^T n_i and a_i = -s_i n_i every
    angle is pi. Using R^T or I instead of R for the platform axis gives a non-zero angle (twice or
    once the 17 deg rotation: up to 0.6 or 0.3 rad), and an angle between lines instead of vectors
    gives 0, not pi.
    """
    pos, q, R = _aligned_pose()
    n = rd.leg_directions(REF, pos, R)
    s = np.array([0.05, 0.3, 1.0, 2.5, 7.0, 20.0])[:, None]
    st = static_states(pos[None], q[None])
    for sign, expected in ((1.0, 0.0), (-1.0, np.pi)):
        flat = {**MECH,
                rd.BASE_AXES_PARAM: (sign * s * n).ravel().tolist(),
                rd.PLATFORM_AXES_PARAM: (sign * s * (R.T @ n.T).T).ravel().tolist()}
        base, plat = angles(model_for(flat, backend), st)
        np.testing.assert_allclose(base, expected * np.ones((1, 6)), rtol=0, atol=1e-12)
        np.testing.assert_allclose(plat, expected * np.ones((1, 6)), rtol=0, atol=1e-12)


@pytest.mark.parametrize('backend', BACKENDS)
def test_angles_keep_precision_near_zero_and_pi(backend):
    """
    Check exact small angles 1e-7..1e-3 rad (and pi minus them) to 1e-7 relative.

    Axes tilted from n_i (base) and R^T n_i (platform) by exactly delta_i = [1e-7, 1e-6, 1e-5,
    1e-4, 1e-3, 0.4] rad at the rotated pose of the previous test; the error of n_i itself is
    ~1e-16 rad. Numerical robustness, not physics: acos(n . a) is off by up to ~1.5e-8 rad here
    (1e-1 relative at 1e-7 rad), atan2(|n x a|, n . a) is exact to rounding.
    """
    pos, q, R = _aligned_pose()
    n = rd.leg_directions(REF, pos, R)
    delta = np.array([1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 0.4])
    st = static_states(pos[None], q[None])
    for sign, expected in ((1.0, delta), (-1.0, np.pi - delta)):
        a = rd.tilted(sign * n, delta, np.random.default_rng(1013))
        c = (R.T @ rd.tilted(sign * n, delta, np.random.default_rng(1014)).T).T
        flat = {**MECH,
                rd.BASE_AXES_PARAM: a.ravel().tolist(),
                rd.PLATFORM_AXES_PARAM: c.ravel().tolist()}
        base, plat = angles(model_for(flat, backend), st)
        np.testing.assert_allclose(base[0], expected, rtol=1e-7, atol=0)
        np.testing.assert_allclose(plat[0], expected, rtol=1e-7, atol=0)


@pytest.mark.parametrize('backend', BACKENDS)
def test_unnormalised_axes_give_normalised_angles(backend):
    """
    Check axes scaled by 1e-3..1e3 (per leg) give the angles of the unit axes, 1e-14 rad.

    The loader normalises; a core that used the raw vectors in u . v would be off by orders of
    magnitude (or out of [0, pi]).
    """
    st = rm.random_states(np.random.default_rng(1015), 8, max_deg=20.0)
    unit = {**MECH,
            rd.BASE_AXES_PARAM: BASE_AXES.ravel().tolist(),
            rd.PLATFORM_AXES_PARAM: PLATFORM_AXES.ravel().tolist()}
    k = np.array([1e-3, 0.02, 0.7, 3.0, 90.0, 1e3])[:, None]
    scaled = {**MECH,
              rd.BASE_AXES_PARAM: (BASE_AXES * k).ravel().tolist(),
              rd.PLATFORM_AXES_PARAM: (PLATFORM_AXES * k[::-1]).ravel().tolist()}
    b1, p1 = angles(model_for(unit, backend), st)
    b2, p2 = angles(model_for(scaled, backend), st)
    np.testing.assert_allclose(b2, b1, rtol=0, atol=1e-14)
    np.testing.assert_allclose(p2, p1, rtol=0, atol=1e-14)


# ----------------------------------------------------------------------------- finite differences
T0S = np.array([0.05, 0.45, 0.9, 1.35, 1.8, 2.3, 2.75, 3.2])
H = 3e-3


def _fd_of_core_angles(model):
    """Return 8th-order central FD (h = H) of the core's angles at T0S, and the centre angles."""
    ts = (T0S[:, None] + H * rm.FD_OFFSETS[None, :]).ravel()
    base, plat = angles(model, rm.trajectory_samples(ts))
    base = base.reshape(len(T0S), 9, 6)
    plat = plat.reshape(len(T0S), 9, 6)
    w = rm.FD1[None, :, None]
    return (base * w).sum(axis=1) / H, (plat * w).sum(axis=1) / H, base[:, 4], plat[:, 4]


@pytest.mark.parametrize('backend', BACKENDS)
def test_base_angle_rate_matches_fd(backend):
    """
    Check d/dt of the core's base angles (8th-order FD, h = 3e-3 s) = analytic rate, rtol 1e-7.

    Analytic: d phi/dt = -(dn/dt . a) / sin(phi), dn/dt = (v_B - (n . v_B) n) / l, v_B = v +
    omega x R b_i, with the trajectory's exact v and omega (reference_model.trajectory). FD error
    ~1e-13 rad/s (truncation h^8 phi^(9) and round-off eps phi / h), so rtol 1e-7 (+1e-10 rad/s)
    has a 1e3 margin, while a wrong frame or leg pairing changes the rate by ~10-100 %.
    """
    fd_b, _, base, _ = _fd_of_core_angles(model_for({**MECH, **AXES}, backend))
    _, _, rate, _ = reference_angles(REF, AXES[rd.BASE_AXES_PARAM], AXES[rd.PLATFORM_AXES_PARAM],
                                     rm.trajectory_samples(T0S))
    assert base.min() > 0.05 and base.max() < np.pi - 0.05
    assert np.abs(rate).max() > 0.05
    np.testing.assert_allclose(fd_b, rate, rtol=1e-7, atol=1e-10)


@pytest.mark.parametrize('backend', BACKENDS)
def test_platform_angle_rate_matches_fd(backend):
    """
    Check d/dt of the core's platform angles (8th-order FD) = analytic rate, rtol 1e-7.

    Analytic: d phi/dt = -(dn/dt . R c + n . (omega x R c)) / sin(phi): the axis R c_i turns with
    the platform (|omega| up to ~0.7 rad/s here). A platform axis left in R_b drops the second term
    and a transposed R turns it the wrong way; both fail by far more than the tolerance.
    """
    _, fd_p, _, plat = _fd_of_core_angles(model_for({**MECH, **AXES}, backend))
    _, _, _, rate = reference_angles(REF, AXES[rd.BASE_AXES_PARAM], AXES[rd.PLATFORM_AXES_PARAM],
                                     rm.trajectory_samples(T0S))
    assert plat.min() > 0.05 and plat.max() < np.pi - 0.05
    assert np.abs(rate).max() > 0.05
    np.testing.assert_allclose(fd_p, rate, rtol=1e-7, atol=1e-10)


# ----------------------------------------------------------------------------- parameters
@pytest.mark.parametrize('name', [rd.BASE_AXES_PARAM, rd.PLATFORM_AXES_PARAM])
def test_zero_axis_is_refused(name):
    """
    Refuse an axis that is the zero vector (contract: any non-zero vector), naming the parameter.

    The valid 18 numbers are loaded first, so an 'unknown parameter' error cannot pass for this.
    """
    PlatformParameters.from_flat_dict({name: Z18})
    axes = list(Z18)
    axes[9:12] = [0.0, 0.0, 0.0]
    with pytest.raises(ParameterError) as err:
        PlatformParameters.from_flat_dict({name: axes})
    assert err.value.parameter == name


@pytest.mark.parametrize('name', [rd.BASE_AXES_PARAM, rd.PLATFORM_AXES_PARAM])
def test_axis_list_of_wrong_length_is_refused(name):
    """Refuse 17 numbers instead of 18, naming the parameter (after accepting 18)."""
    PlatformParameters.from_flat_dict({name: Z18})
    with pytest.raises(ParameterError) as err:
        PlatformParameters.from_flat_dict({name: Z18[:-1]})
    assert err.value.parameter == name

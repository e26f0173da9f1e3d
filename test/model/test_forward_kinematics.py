"""
Forward kinematics (issue 12): the pose from six leg lengths, checked by the inverse kinematics.

The reference is the model's own inverse kinematics (eqs. 3-5, ``kinematics.inverse_kinematics``),
which the physics suite checks independently: a pose solves the forward kinematics exactly when
its legs are the given lengths.
"""

import numpy as np
import pytest

from stewart_dynamics import PlatformModel, PlatformParameters
from stewart_dynamics.model import forward_kinematics as fk
from stewart_dynamics.model.kinematics import inverse_kinematics, quaternion_to_rotation

HOME = np.array([0.0, 0.0, 0.78])
IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


@pytest.fixture(scope='module')
def model():
    return PlatformModel(PlatformParameters.default(), backend='numpy')


def random_poses(n, seed=0, dp=0.1, angle=0.35):
    rng = np.random.default_rng(seed)
    p = HOME + rng.uniform(-dp, dp, (n, 3))
    q = fk.rotation_vector_to_quaternion(rng.uniform(-angle, angle, (n, 3)))
    return p, q


def lengths_of(model, p, q):
    R = quaternion_to_rotation(q)
    return inverse_kinematics(model.params.base_anchors, model.params.platform_anchors, p, R)[1]


def guesses(n):
    return np.tile(HOME, (n, 1)), np.tile(IDENTITY, (n, 1))


def same_rotation(q1, q2):
    """Return the angle between the rotations of unit quaternions (N, 4) [rad] (atan2: exact)."""
    rel = fk.quaternion_multiply(q1 * np.array([-1.0, -1.0, -1.0, 1.0]), q2)
    return 2.0 * np.arctan2(np.linalg.norm(rel[:, :3], axis=1), np.abs(rel[:, 3]))


def test_round_trip_reproduces_random_poses_to_1e_12(model):
    """IK -> FK on 2000 random poses: the pose comes back to 1e-12 m and 1e-12 rad."""
    p, q = random_poses(2000)
    L = lengths_of(model, p, q)
    P, Q = model.forward_kinematics(L, *guesses(len(L)))
    assert P.shape == (2000, 3) and Q.shape == (2000, 4)
    assert np.abs(P - p).max() < 1e-12
    assert same_rotation(Q, q).max() < 1e-12
    assert np.abs(lengths_of(model, P, Q) - L).max() < 1e-12


def test_orientation_is_normalised_with_w_non_negative(model):
    p, q = random_poses(500, seed=1)
    q[::2] *= -1.0  # the same rotations with w < 0
    L = lengths_of(model, p, q)
    _, Q = model.forward_kinematics(L, *guesses(len(L)))
    assert (Q[:, 3] >= 0.0).all()
    assert np.abs(np.linalg.norm(Q, axis=1) - 1.0).max() < 1e-15
    assert np.abs(Q - np.where(q[:, 3:] < 0, -q, q)).max() < 1e-12


def test_warm_start_from_the_previous_sample_along_a_motion(model):
    """A continuous motion solved with the previous sample as the guess, one sample at a time."""
    t = np.linspace(0.0, 2.0, 200)
    p = HOME + np.stack([0.05 * np.sin(3 * t), 0.04 * np.cos(2 * t), 0.03 * np.sin(t)], axis=1)
    q = fk.rotation_vector_to_quaternion(np.stack([0.2 * np.sin(t), 0.1 * t, -0.2 * t], 1))
    L = lengths_of(model, p, q)
    guess_p, guess_q = HOME, IDENTITY
    for k in range(len(t)):
        P, Q = model.forward_kinematics(L[k:k + 1], guess_p[None], guess_q[None])
        guess_p, guess_q = P[0], Q[0]
        assert np.abs(P[0] - p[k]).max() < 1e-12
    series = fk.solve_forward_kinematics_series(
        model.params.base_anchors, model.params.platform_anchors, model.characteristic_length,
        L, HOME, IDENTITY, block=16)
    assert series.converged.all()
    assert np.abs(series.positions - p).max() < 1e-12
    assert series.iterations.max() <= 4  # warm started: quadratic convergence from close by


def test_a_far_guess_converges_to_a_solution_or_is_refused_cleanly(model):
    """
    From guesses 0.3 m and up to 2 rad away, each sample converges or raises a ValueError.

    A converged sample reproduces its legs to 1e-12 m (possibly another assembly mode); the
    non-raising solver reports the others with a reason.
    """
    p, q = random_poses(300, seed=2)
    L = lengths_of(model, p, q)
    rng = np.random.default_rng(3)
    gp = p + rng.uniform(-0.3, 0.3, p.shape)
    gq = fk.quaternion_multiply(fk.rotation_vector_to_quaternion(rng.uniform(-1.2, 1.2, (300, 3))),
                                q)
    sol = fk.solve_forward_kinematics(model.params.base_anchors, model.params.platform_anchors,
                                      model.characteristic_length, L, gp, gq)
    ok = sol.converged
    assert ok.mean() > 0.8
    assert np.abs(lengths_of(model, sol.positions[ok], sol.orientations[ok]) - L[ok]).max() < 1e-12
    assert all(r == '' for r in sol.reason[ok]) and all(r for r in sol.reason[~ok])
    if not ok.all():
        k = int(np.flatnonzero(~ok)[0])
        with pytest.raises(ValueError, match=f'sample {k}'):
            model.forward_kinematics(L, gp, gq)
    # The same samples from the home guess all converge to the true pose.
    P, _ = model.forward_kinematics(L, *guesses(300))
    assert np.abs(P - p).max() < 1e-12


def test_unreachable_lengths_are_refused(model):
    L = np.full((1, 6), 0.05)  # shorter than the anchor offsets: no pose has these legs
    with pytest.raises(ValueError, match='forward kinematics, sample 0'):
        model.forward_kinematics(L, *guesses(1))


def test_singular_pose_is_refused(model):
    """The platform in the base plane: every leg horizontal, no leg resists a vertical motion."""
    p = np.array([[0.0, 0.0, 0.0]])
    q = IDENTITY[None]
    L = lengths_of(model, p, q)
    sol = fk.solve_forward_kinematics(model.params.base_anchors, model.params.platform_anchors,
                                      model.characteristic_length, L, p, q)
    assert not sol.converged[0] and 'singular' in sol.reason[0]
    with pytest.raises(ValueError, match='singular'):
        model.forward_kinematics(L, p, q)
    # Close to it the conditioning is finite but above the threshold: still refused.
    p[0, 2] = 1e-7
    L = lengths_of(model, p, q)
    with pytest.raises(ValueError, match='singular pose'):
        model.forward_kinematics(L, p, q)


@pytest.mark.parametrize(
    'lengths, position, orientation, match',
    [
        (np.ones((2, 5)), np.zeros((2, 3)), np.tile(IDENTITY, (2, 1)), 'lengths must have shape'),
        (np.ones(6), np.zeros((1, 3)), IDENTITY[None], 'lengths must have shape'),
        (np.ones((2, 6)), np.zeros((1, 3)), np.tile(IDENTITY, (2, 1)), 'position_guess'),
        (np.ones((2, 6)), np.zeros((2, 3)), np.tile(IDENTITY, (1, 1)), 'orientation_guess'),
        (np.full((1, 6), np.nan), np.zeros((1, 3)), IDENTITY[None], 'non-finite'),
        (np.ones((1, 6)), np.full((1, 3), np.inf), IDENTITY[None], 'non-finite'),
        (np.ones((1, 6)), np.zeros((1, 3)), np.zeros((1, 4)), 'norm zero'),
        (np.ones((1, 6)), np.zeros((1, 3)), 2 * IDENTITY[None], 'norm 2'),
        (-np.ones((1, 6)), np.zeros((1, 3)), IDENTITY[None], 'not longer than'),
    ],
)
def test_bad_input_is_refused(model, lengths, position, orientation, match):
    with pytest.raises(ValueError, match=match):
        model.forward_kinematics(lengths, position, orientation)


def test_quaternion_helpers():
    """exp(theta/2) and the Hamilton product match the rotation matrices they stand for."""
    rng = np.random.default_rng(4)
    theta = rng.normal(0.0, 1.0, (50, 3))
    theta[0] = [1e-9, -2e-9, 0.0]  # the series branch
    q = fk.rotation_vector_to_quaternion(theta)
    assert np.abs(np.linalg.norm(q, axis=1) - 1.0).max() < 1e-15
    R = quaternion_to_rotation(q)
    # R maps theta to itself (the axis) and turns by |theta| (the angle: trace R = 1 + 2 cos)
    assert np.abs(np.einsum('nij,nj->ni', R, theta) - theta).max() < 1e-14
    angle = np.linalg.norm(theta, axis=1)
    np.testing.assert_allclose(np.trace(R, axis1=1, axis2=2), 1.0 + 2.0 * np.cos(angle),
                               rtol=0, atol=1e-14)
    q2 = fk.rotation_vector_to_quaternion(rng.normal(0.0, 1.0, (50, 3)))
    R12 = quaternion_to_rotation(fk.quaternion_multiply(q, q2))
    assert np.abs(R12 - R @ quaternion_to_rotation(q2)).max() < 1e-14
    assert (fk.canonical_quaternions(-q)[:, 3] >= 0).all()


def test_condition_measure_is_the_models():
    """``homogenised_condition`` is the model's ``condition`` (and inf where singular)."""
    m = PlatformModel(PlatformParameters.default(), backend='numpy')
    p, q = random_poses(20, seed=5)
    z = np.zeros((20, 3))
    cond = m.inverse_dynamics(p, q, z, z, z, z).condition
    R = quaternion_to_rotation(q)
    r_b, _, n = inverse_kinematics(m.params.base_anchors, m.params.platform_anchors, p, R)
    J_inv = np.concatenate([np.cross(r_b, n), n], axis=-1)
    np.testing.assert_allclose(fk.homogenised_condition(J_inv, m.characteristic_length), cond,
                               rtol=1e-12)
    assert fk.homogenised_condition(np.zeros((1, 6, 6)), 1.0)[0] == np.inf


def test_small_angle_series_is_sin_half_over_angle():
    """Below 1e-4 rad the series ``1/2 - x^2/48`` equals ``sin(x/2)/x`` to round-off."""
    angle = np.array([1e-6, 3e-5, 9.9e-5])
    theta = angle[:, None] * np.array([0.6, 0.0, 0.8])
    q = fk.rotation_vector_to_quaternion(theta)
    np.testing.assert_allclose(q[:, :3], theta * (np.sin(0.5 * angle) / angle)[:, None],
                               rtol=1e-15, atol=0)
    np.testing.assert_allclose(q[:, 3], np.cos(0.5 * angle), rtol=0, atol=1e-16)


def test_one_newton_step_is_limited_to_its_rotation_or_translation_bound(model):
    """
    One step from a guess far off moves by the tighter bound exactly.

    0.5 rad of rotation or 0.5 characteristic lengths of C: the scaled step reaches one of them.
    """
    p, q = random_poses(3, seed=7)
    L = lengths_of(model, p, q)
    gp = p + np.array([[0.6, 0.0, 0.0], [0.0, -0.5, 0.3], [0.0, 0.0, 0.0]])
    gq = fk.quaternion_multiply(
        fk.rotation_vector_to_quaternion(np.array([[0.0, 0.0, 0.0], [0.2, 0.0, 0.0],
                                                   [0.0, 1.5, 0.0]])), q)
    sol = fk.solve_forward_kinematics(model.params.base_anchors, model.params.platform_anchors,
                                      model.characteristic_length, L, gp, gq, max_iterations=1)
    assert (sol.iterations == 1).all() and not sol.converged.any()
    moved = np.linalg.norm(sol.positions - gp, axis=1) / (0.5 * model.characteristic_length)
    turned = same_rotation(sol.orientations, fk.canonical_quaternions(gq)) / 0.5
    np.testing.assert_allclose(np.maximum(moved, turned), 1.0, rtol=1e-12, atol=0)
    assert fk.FK_MAX_ROTATION_STEP == 0.5 and fk.FK_MAX_TRANSLATION_STEP == 0.5


def test_series_warm_starts_each_block_from_the_last_converged_sample(model):
    """
    Blocks of 2: the second block's samples equal the first block's last pose: no step needed.

    Started from the first sample's pose (0.1 m and 0.3 rad away) or the initial guess, they would
    take Newton steps.
    """
    p = np.array([HOME + [0.1, 0.0, 0.0], HOME + [0.0, 0.02, 0.0]])
    q = fk.rotation_vector_to_quaternion(np.array([[0.3, 0.0, 0.0], [0.0, 0.0, 0.01]]))
    L = lengths_of(model, p, q)
    series = fk.solve_forward_kinematics_series(
        model.params.base_anchors, model.params.platform_anchors, model.characteristic_length,
        L[[0, 1, 1, 1]], HOME + [0.1, 0.0, 0.0], q[0], block=2)
    assert series.converged.all()
    assert series.iterations[0] == 0 and series.iterations[1] >= 2
    assert (series.iterations[2:] == 0).all(), series.iterations
    np.testing.assert_allclose(series.positions[1:], p[[1, 1, 1]], rtol=0, atol=1e-12)


def test_tol_below_round_off_is_refused(model):
    """``tol`` under ``8 eps max L`` (about 1.5e-15 m here) could never be met: a ValueError."""
    p, q = random_poses(2, seed=8)
    L = lengths_of(model, p, q)
    floor = 8.0 * np.finfo(float).eps * L.max()
    with pytest.raises(ValueError, match='tol must be at least the round-off'):
        model.forward_kinematics(L, p, q, tol=0.5 * floor)
    with pytest.raises(ValueError, match='tol must be at least'):
        model.forward_kinematics(L, p, q, tol=float('nan'))
    P, _ = model.forward_kinematics(L, p, q, tol=floor)  # at round-off: allowed
    assert np.abs(P - p).max() < 1e-12

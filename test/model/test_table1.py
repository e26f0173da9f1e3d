"""
Back the figures of docs/paper-errata.md, "Table 1 as printed", by computation.

Each test recomputes one figure of that section with the package (default parameters = Table 1
and the package's default geometry) and asserts it to the precision printed there. A change of
the defaults or of the core that moves a figure fails here, and the doc must follow.
"""

import math

import numpy as np
import pytest

from stewart_dynamics import PlatformModel, PlatformParameters
from stewart_dynamics.model.kinematics import bryan_quaternions
from stewart_dynamics.trajectories.paper import HOME_POSITION, PAPER_ANGLES_DEG, paper_trajectory

#: Table 1's platform inertia with its symmetry axis moved from x_p to z_p.
SWAPPED_PLATFORM_INERTIA = [0.1875, 0.1875, 0.375]


@pytest.fixture(scope='module')
def printed_and_swapped():
    """Build models with Table 1's platform inertia and with it swapped to z_p."""
    params = PlatformParameters.default()
    swapped = params.replace(platform_inertia=SWAPPED_PLATFORM_INERTIA)
    return PlatformModel(params), PlatformModel(swapped)


def _paper_trajectory_args():
    s = paper_trajectory()
    return (
        s.position,
        s.orientation,
        s.linear_velocity,
        s.angular_velocity,
        s.linear_acceleration,
        s.angular_acceleration,
    )


def test_platform_inertia_is_a_uniform_disc_whose_axis_is_x_p():
    """
    Check diag(0.375, 0.1875, 0.1875) = a 3 kg disc of radius 0.5 m with its axis along x_p.

    Uniform disc: I_axis = m R^2 / 2, I_diameter = m R^2 / 4. Any flat plate has I_normal =
    I_in_plane_1 + I_in_plane_2 (perpendicular-axis theorem), and the printed tensor has it on x_p,
    while the platform anchors b_i lie in the x_p-y_p plane (z_p = 0).
    """
    p = PlatformParameters.default()
    m, radius = float(p.platform_mass), 0.5
    assert m == 3.0
    np.testing.assert_allclose(
        p.platform_inertia, [m * radius**2 / 2, m * radius**2 / 4, m * radius**2 / 4], rtol=1e-15
    )
    ix, iy, iz = p.platform_inertia
    assert ix == iy + iz  # a plate normal to x_p
    np.testing.assert_array_equal(np.asarray(p.platform_anchors)[:, 2], 0.0)
    np.testing.assert_allclose(np.linalg.norm(p.platform_anchors, axis=1), 0.3, rtol=1e-15)


def test_platform_inertia_does_not_enter_the_section_8_trajectory(printed_and_swapped):
    """
    Check that the swap changes nothing on the paper trajectory: 0 N, peak forces 28.6 N.

    Its orientation is constant (omega = alpha = 0), so I alpha + omega x I omega = 0 for any
    platform inertia.
    """
    printed, swapped = printed_and_swapped
    args = _paper_trajectory_args()
    assert not np.any(args[3]) and not np.any(args[5])
    forces = printed.inverse_dynamics(*args).forces
    np.testing.assert_allclose(swapped.inverse_dynamics(*args).forces, forces, rtol=0, atol=1e-12)
    assert round(float(np.abs(forces).max()), 1) == 28.6


def _swap_difference(printed, swapped, omega, alpha):
    """Gamma(printed) - Gamma(swapped) at rest at the home position, paper orientation: (N, 6)."""
    n = len(omega)
    zero = np.zeros((n, 3))
    position = np.tile(HOME_POSITION, (n, 1))
    q = np.tile(bryan_quaternions(*(math.radians(a) for a in PAPER_ANGLES_DEG)), (n, 1))
    args = (position, q, zero, omega, zero, alpha)
    return printed.inverse_dynamics(*args).forces - swapped.inverse_dynamics(*args).forces


def test_swapping_the_platform_inertia_on_a_rotating_platform(printed_and_swapped):
    """
    Check 0.43 N per rad/s^2 and 0.39 N per (rad/s)^2: the swap's worst-case effect.

    At the home position with the paper's orientation. The difference is linear in alpha
    (Delta I alpha), so its worst leg and direction is the largest row norm of the 6x3 map; it is
    quadratic in omega (omega x Delta I omega), so per leg it is a quadratic form whose largest
    |eigenvalue| is the worst direction (the form is rebuilt from e_j and e_j + e_k).
    """
    printed, swapped = printed_and_swapped
    eye, zero = np.eye(3), np.zeros((3, 3))
    per_alpha = _swap_difference(printed, swapped, zero, eye)  # (axis j, leg i)
    worst = float(np.linalg.norm(per_alpha, axis=0).max())
    assert round(worst, 2) == 0.43
    # the doc's example: 10 rad/s^2 moves a force by 4.3 N, 15% of the section 8 peak
    peak = float(np.abs(printed.inverse_dynamics(*_paper_trajectory_args()).forces).max())
    assert round(10 * worst, 1) == 4.3 and round(100 * 10 * worst / peak) == 15
    pairs = [(0, 1), (0, 2), (1, 2)]
    single = _swap_difference(printed, swapped, eye, zero)
    both = np.array([eye[j] + eye[k] for j, k in pairs])
    double = _swap_difference(printed, swapped, both, zero)
    form = np.zeros((6, 3, 3))
    for j in range(3):
        form[:, j, j] = single[j]
    for m, (j, k) in enumerate(pairs):
        form[:, j, k] = form[:, k, j] = (double[m] - single[j] - single[k]) / 2
    # it is a quadratic form: check it on a random direction before trusting its eigenvalues
    w = np.random.default_rng(7).normal(size=(1, 3))
    np.testing.assert_allclose(
        _swap_difference(printed, swapped, w, np.zeros((1, 3)))[0],
        np.einsum('j,ijk,k->i', w[0], form, w[0]),
        rtol=1e-9,
        atol=1e-12,
    )
    assert round(float(np.abs(np.linalg.eigvalsh(form)).max()), 2) == 0.39


def test_piston_inertia_is_no_rod_and_no_body_near_l0():
    """
    Check the piston figures: axial 13e-4 > transverse 6.25e-4, and no body within 17.4 mm of l0.

    A uniform rod (solid cylinder) of radius r and length L has I_axial = m r^2 / 2 and
    I_transverse = m (3 r^2 + L^2) / 12: the axial moment is the larger only if L < sqrt(3) r. The
    principal moments of a rigid body satisfy I_x <= I_y + I_z; with I_y = I_z = a(l) =
    6.25e-4 + k (l - l0)^2 that fails for |l - l0| < sqrt((13e-4 / 2 - 6.25e-4) / k). On the
    section 8 trajectory only leg 5 enters that band.
    """
    p = PlatformParameters.default()
    ix, iy, iz = p.piston_inertia
    np.testing.assert_allclose([ix, iy, iz], [13e-4, 6.25e-4, 6.25e-4], rtol=1e-15)
    assert ix > iy + iz
    k, l0 = float(p.piston_inertia_length_coeff), float(p.piston_inertia_length_ref)
    band = math.sqrt((ix / 2 - iy) / k)
    assert round(band * 1000, 1) == 17.4
    lengths = PlatformModel(p).inverse_dynamics(*_paper_trajectory_args()).lengths
    inside = (np.abs(lengths - l0) < band).any(axis=0)
    assert inside.tolist() == [False, False, False, False, True, False]


def test_home_pose_legs_are_close_to_l0():
    """Check that the home pose p_C = [0, 0, 0.78] m gives six legs of 0.8298 m (l0 = 0.83 m)."""
    z = np.zeros((1, 3))
    r = PlatformModel(PlatformParameters.default()).inverse_dynamics(
        np.array([HOME_POSITION]), np.array([[0.0, 0.0, 0.0, 1.0]]), z, z, z, z
    )
    assert np.round(r.lengths, 4).tolist() == [[0.8298] * 6]


def test_cylinder_inertia_is_a_rod():
    """
    Check that the cylinder's moments are a uniform rod of radius 28 mm and length 0.30 m.

    I_axial = m r^2 / 2 gives r, I_transverse = m (3 r^2 + L^2) / 12 gives L.
    """
    p = PlatformParameters.default()
    m = float(p.cylinder_mass)
    ix, iy, iz = p.cylinder_inertia
    assert m == 0.5 and iy == iz
    r = math.sqrt(2 * ix / m)
    length = math.sqrt(12 * iy / m - 3 * r**2)
    assert round(r * 1000) == 28 and round(length, 2) == 0.30

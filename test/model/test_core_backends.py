"""
The compiled kernel equals the NumPy reference; the core refuses bad input with a clear ValueError.

The NumPy reference (kinematics.py / dynamics.py) evaluates eq. (73) as a matrix factorisation and
the platform wrench with the spatial inertia about C; the kernel uses the closed forms (diagonal
M_i, wrench about the CoM). Agreement to round-off therefore checks both against each other; the
physics itself is checked against the independent formulations of test_physics_*.py.
"""

import dataclasses

import numpy as np
import pytest
import reference_model as rm

from stewart_dynamics import InverseDynamicsResult, PlatformModel, PlatformParameters
from stewart_dynamics.model.drive import load_forces
from stewart_dynamics.model.kinematics import QUATERNION_NORM_TOL

HOME = np.array([0.0, 0.0, 0.78])  # [m], default geometry (config/stewart_platform.yaml)
# Round-off: both backends compute O(100) operations in double precision on O(1) quantities.
RTOL = 1e-12


def random_rotation_quaternions(rng, n, max_angle):
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    angle = rng.uniform(-max_angle, max_angle, n)
    return np.concatenate([axis * np.sin(angle / 2)[:, None], np.cos(angle / 2)[:, None]], axis=1)


def random_setpoints(rng, n, scale=1.0):
    p = HOME + rng.uniform(-0.06, 0.06, (n, 3))
    q = random_rotation_quaternions(rng, n, np.radians(20))
    v, w, a, al = (scale * rng.normal(size=(n, 3)) for _ in range(4))
    return p, q, v, w, a, al


PARAMETER_CASES = {
    'table1': {},
    'com_offset_tilted_gravity': {
        'platform_com': [0.02, -0.01, 0.05],
        'gravity': [1.0, -2.0, -9.5],
    },
    'unequal_leg_inertias': {
        'cylinder_inertia': [0.001, 0.002, 0.005],
        'piston_inertia': [0.003, 0.0011, 0.0017],
        'cylinder_com': 0.2,
        'piston_com': 0.31,
        'piston_inertia_length_coeff': 2.0,
    },
    # a geared drive with large friction and tilted, non-unit joint axes (normalised by the loader)
    'geared_drive_tilted_joint_axes': {
        'actuator_screw_lead': 0.01,
        'actuator_gear_ratio': 3.5,
        'actuator_efficiency': 0.6,
        'actuator_rotor_inertia': 3e-5,
        'actuator_screw_inertia': 2e-4,
        'actuator_viscous_friction': 150.0,
        'actuator_coulomb_friction': 12.0,
        'actuator_coulomb_velocity': 0.3,
        'actuator_torque_constant': 0.07,
        'actuator_zero_length': 0.7,
        'base_joint_axes': np.random.default_rng(17).normal(size=(6, 3)) * [1.0, 2.0, 5.0],
        'platform_joint_axes': np.random.default_rng(18).normal(size=(6, 3)) * 3.0,
    },
    # the Stribeck term on, its speeds inside the range of the random leg rates (O(1) m/s)
    'stribeck_friction': {
        'actuator_coulomb_friction': 8.0,
        'actuator_coulomb_velocity': 0.05,
        'actuator_static_friction': 40.0,
        'actuator_stribeck_velocity': 0.5,
        'actuator_efficiency': 0.7,
    },
    # mirrored motors 2, 3, 5 and encoder offsets: every motor output of both backends
    'mirrored_motors_zero_offsets': {
        'actuator_motor_signs': [1.0, -1.0, -1.0, 1.0, -1.0, 1.0],
        'actuator_zero_offsets': [0.0, 1.5, -3.25, 12.0, 0.125, -0.5],
    },
}

#: Every (N, 6) field of InverseDynamicsResult, and the conditioning.
RESULT_FIELDS = (
    'lengths',
    'rates',
    'accelerations',
    'forces',
    'condition',
    'motor_positions',
    'motor_velocities',
    'motor_torques',
    'motor_currents',
    'base_joint_angles',
    'platform_joint_angles',
    'base_joint_cosines',
    'platform_joint_cosines',
)
#: Always computed, whatever is requested.
CORE = ('lengths', 'rates', 'accelerations', 'forces', 'condition')
#: Requests of outputs (``outputs=``): nothing beyond the core, each output alone, the node's
#: default configuration (the joint-limit check's cosines), and everything.
REQUESTS = {
    'core': (),
    **{name: (name,) for name in RESULT_FIELDS if name not in CORE},
    'node_default': ('base_joint_cosines', 'platform_joint_cosines'),
    'motors_and_cosines': (
        'motor_positions', 'motor_velocities', 'motor_torques', 'motor_currents',
        'base_joint_cosines', 'platform_joint_cosines',
    ),
    'all': tuple(RESULT_FIELDS),
}


@pytest.fixture(scope='module')
def models():
    out = {}
    for name, change in PARAMETER_CASES.items():
        params = PlatformParameters.default().replace(**change)
        out[name] = (
            PlatformModel(params, backend='numba'),
            PlatformModel(params, backend='numpy'),
        )
    return out


@pytest.mark.parametrize('case', PARAMETER_CASES)
def test_kernel_equals_numpy_reference(models, case):
    fast, ref = models[case]
    rng = np.random.default_rng(11)
    args = random_setpoints(rng, 300, scale=2.0)
    a, b = fast.inverse_dynamics(*args), ref.inverse_dynamics(*args)
    for field in RESULT_FIELDS:
        x, y = getattr(a, field), getattr(b, field)
        assert x.shape == y.shape
        np.testing.assert_allclose(x, y, rtol=RTOL, atol=RTOL * np.abs(y).max(), err_msg=field)
    # The data exercise both branches of the efficiency law (motor drives / load back-drives),
    # so a wrong branch in either backend would fail above.
    p = ref.params
    F_load = load_forces(
        b.forces,
        b.rates,
        p.actuator_viscous_friction,
        p.actuator_coulomb_friction,
        p.actuator_coulomb_velocity,
    )
    assert (F_load * b.rates > 0).sum() > 20 and (F_load * b.rates < 0).sum() > 20


def test_the_stribeck_term_changes_the_torques_equally_in_both_backends(models):
    """Without it the torques differ, so the backend equality above covers the Stribeck law."""
    args = random_setpoints(np.random.default_rng(12), 200, scale=2.0)
    on = models['stribeck_friction'][0].params
    off = PlatformModel(on.replace(actuator_static_friction=0.0), backend='numpy')
    for model in models['stribeck_friction']:
        tau_on = model.inverse_dynamics(*args).motor_torques
        tau_off = off.inverse_dynamics(*args).motor_torques
        # the excess torque reaches half its bound r (F_s - F_c) / eta somewhere in the data
        bound = 0.005 / (2 * np.pi) * (40.0 - 8.0) / 0.7
        assert 0.5 * bound < np.abs(tau_on - tau_off).max() <= bound * (1 + 1e-12)


@pytest.mark.parametrize('request_name', REQUESTS)
@pytest.mark.parametrize('case', ['table1', 'geared_drive_tilted_joint_axes'])
def test_requested_outputs_equal_between_backends_and_to_the_full_call(models, case, request_name):
    """
    A request computes exactly the fields it names (and the core), the same in both backends.

    Each computed field equals the kernel's own full call bit for bit (a request only skips
    work) and the NumPy reference to round-off; every field not requested is None in both.
    """
    fast, ref = models[case]
    outputs = REQUESTS[request_name]
    args = random_setpoints(np.random.default_rng(23), 200, scale=2.0)
    full = fast.inverse_dynamics(*args)
    a = fast.inverse_dynamics(*args, outputs=outputs)
    b = ref.inverse_dynamics(*args, outputs=outputs)
    for field in RESULT_FIELDS:
        x, y = getattr(a, field), getattr(b, field)
        if field in CORE or field in outputs:
            assert x is not None and y is not None, field
            np.testing.assert_array_equal(x, getattr(full, field), err_msg=field)
            np.testing.assert_allclose(
                x, y, rtol=RTOL, atol=RTOL * np.abs(y).max(), err_msg=field
            )
        else:
            assert x is None and y is None, field
    # a list, a frozenset and a tuple are the same request
    again = fast.inverse_dynamics(*args, outputs=list(outputs))
    other = fast.inverse_dynamics(*args, outputs=frozenset(outputs))
    for field in CORE + outputs:
        np.testing.assert_array_equal(getattr(again, field), getattr(a, field))
        np.testing.assert_array_equal(getattr(other, field), getattr(a, field))


def test_joint_cosines_are_the_cosines_of_the_joint_angles(models):
    """cos(phi) = n . a: agreement to round-off, and the angle back from the cosine."""
    from stewart_dynamics.model.kinematics import angle_from_cosine

    fast, _ = models['geared_drive_tilted_joint_axes']  # tilted, normalised axes
    r = fast.inverse_dynamics(*random_setpoints(np.random.default_rng(29), 300, scale=2.0))
    for joint in ('base', 'platform'):
        angles = getattr(r, f'{joint}_joint_angles')
        cosines = getattr(r, f'{joint}_joint_cosines')
        np.testing.assert_allclose(cosines, np.cos(angles), rtol=0, atol=4e-16)
        # acos amplifies the cosine's round-off by 1 / sin(phi): the digits lost near 0 and pi
        assert 0.01 < angles.min() and angles.max() < np.pi - 0.01
        error = np.abs(angle_from_cosine(cosines) - angles)
        assert (error <= 8 * np.finfo(float).eps / np.sin(angles)).all()


@pytest.mark.parametrize('backend', ['numba', 'numpy'])
def test_an_unknown_output_name_is_refused(backend):
    model = PlatformModel(PlatformParameters.default(), backend=backend)
    args = random_setpoints(np.random.default_rng(31), 2)
    with pytest.raises(ValueError, match="unknown output 'motor_torque'"):
        model.inverse_dynamics(*args, outputs=('forces', 'motor_torque'))
    with pytest.raises(ValueError, match="unknown output 'forces'"):
        model.inverse_dynamics(*args, outputs='forces')  # a name, not a sequence of names


def test_kernel_result_fields_are_views_into_one_buffer(models):
    """The kernel fills one (12, N, 6) buffer; the result fields are views, not copies."""
    fast, _ = models['table1']
    r = fast.inverse_dynamics(*random_setpoints(np.random.default_rng(19), 3))
    buffer = r.lengths.base
    assert buffer is not None and buffer.shape == (12, 3, 6)
    for field in RESULT_FIELDS:
        if field != 'condition':
            assert getattr(r, field).base is buffer, field
    # It is the same frozen dataclass as one built by its constructor.
    assert tuple(f.name for f in dataclasses.fields(r)) == RESULT_FIELDS
    rebuilt = InverseDynamicsResult(**{f: getattr(r, f) for f in RESULT_FIELDS})
    assert repr(rebuilt) == repr(r)
    with pytest.raises(dataclasses.FrozenInstanceError):
        r.forces = r.lengths
    # a request: one buffer of the requested rows only, in the same order
    r = fast.inverse_dynamics(
        *random_setpoints(np.random.default_rng(19), 3),
        outputs=('platform_joint_cosines', 'motor_torques'),
    )
    buffer = r.lengths.base
    assert buffer.shape == (6, 3, 6)
    for row, field in enumerate(
        ('lengths', 'rates', 'accelerations', 'forces', 'motor_torques', 'platform_joint_cosines')
    ):
        assert getattr(r, field).base is buffer
        np.testing.assert_array_equal(getattr(r, field), buffer[row])
    assert repr(InverseDynamicsResult(**{f: getattr(r, f) for f in RESULT_FIELDS})) == repr(r)


def test_single_setpoint_fast_path_equals_batch(models):
    fast, _ = models['table1']
    rng = np.random.default_rng(12)
    args = random_setpoints(rng, 20)
    batch = fast.inverse_dynamics(*args)
    for k in range(20):
        one = fast.inverse_dynamics(*(x[k:k + 1] for x in args))
        assert one.forces.shape == (1, 6) and one.condition.shape == (1,)
        for field in RESULT_FIELDS:
            np.testing.assert_array_equal(getattr(one, field)[0], getattr(batch, field)[k])


def test_quaternion_sign_and_small_norm_error_do_not_change_the_result(models):
    """
    Check that q and -q give the same result, and a small norm error is normalised away.

    q and -q are the same rotation; a norm error inside QUATERNION_NORM_TOL does not count.
    """
    for model in models['table1']:
        rng = np.random.default_rng(13)
        p, q, v, w, a, al = random_setpoints(rng, 10)
        base = model.inverse_dynamics(p, q, v, w, a, al).forces
        np.testing.assert_allclose(
            model.inverse_dynamics(p, -q, v, w, a, al).forces, base, rtol=1e-13, atol=1e-12
        )
        scaled = q * (1.0 + 0.5 * QUATERNION_NORM_TOL)
        np.testing.assert_allclose(
            model.inverse_dynamics(p, scaled, v, w, a, al).forces, base, rtol=1e-13, atol=1e-12
        )


def test_task_space_inertia_is_symmetric_positive_definite(models):
    _, ref = models['com_offset_tilted_gravity']
    rng = np.random.default_rng(14)
    p, q, *_ = random_setpoints(rng, 8)
    Lam = ref.task_space_inertia(p, q)
    assert Lam.shape == (8, 6, 6)
    np.testing.assert_allclose(Lam, np.swapaxes(Lam, 1, 2), rtol=0, atol=1e-13 * np.abs(Lam).max())
    assert (np.linalg.eigvalsh(Lam) > 0).all()


def test_task_space_inertia_is_the_acceleration_part_of_inverse_dynamics(models):
    """
    Check that Lambda is the slope of J_inv^t Gamma in the acceleration dV = [alpha; a_C].

    Gamma(dV1) - Gamma(dV0) = J^t Lambda (dV1 - dV0). J_inv is built from the independent
    reference model, not the package's kinematics: row i is dl_i/dt for each unit twist
    [omega; v_C] (reference_model.leg_state), so a wrong J_inv in the core cannot cancel out.
    """
    fast, ref = models['unequal_leg_inertias']
    rng = np.random.default_rng(15)
    p, q, v, w, a, al = random_setpoints(rng, 6)
    a2, al2 = rng.normal(size=(6, 3)), rng.normal(size=(6, 3))
    G1 = fast.inverse_dynamics(p, q, v, w, a, al).forces
    G2 = fast.inverse_dynamics(p, q, v, w, a2, al2).forces
    Lam = ref.task_space_inertia(p, q)
    rp = rm.RefParams().replace(**PARAMETER_CASES['unequal_leg_inertias'])
    rm.assert_params_match(ref.params, rp)
    J_inv = np.zeros((6, 6, 6))
    for k in range(6):
        for j, twist in enumerate(np.eye(6)):
            legs = rm.leg_state(rp, p[k], q[k], twist[3:], twist[:3])['legs']
            J_inv[k, :, j] = [leg['ld'] for leg in legs]
    dV = np.concatenate([al2 - al, a2 - a], axis=1)
    lhs = np.einsum('nji,nj->ni', J_inv, G2 - G1)
    np.testing.assert_allclose(
        lhs, np.einsum('nij,nj->ni', Lam, dV), rtol=1e-10, atol=1e-10 * np.abs(lhs).max()
    )


def test_condition_number_is_one_for_an_isotropic_matrix_and_grows_near_a_singularity(models):
    from stewart_dynamics.model.model import condition_number

    Q, _ = np.linalg.qr(np.random.default_rng(16).normal(size=(6, 6)))
    J_h = Q.copy()
    J_h[:, :3] *= 0.3  # condition_number divides the angular columns by L_char = 0.3
    np.testing.assert_allclose(condition_number(J_h[None], 0.3), [1.0], rtol=1e-12)
    fast, _ = models['table1']
    z = np.zeros((2, 3))
    q = np.tile([0.0, 0.0, 0.0, 1.0], (2, 1))
    # Legs nearly flat (platform 1 mm above the base plane): the vertical stiffness vanishes like
    # z / l, so the conditioning grows like 1 / z (measured: 1.84 at home, 156 at 1 mm).
    r = fast.inverse_dynamics(np.array([[0, 0, 0.78], [0, 0, 0.001]]), q, z, z, z, z)
    assert r.condition[0] < 3 and r.condition[1] > 50 * r.condition[0]


BAD_INPUTS = {
    'nan_position': (lambda s: s[0].__setitem__((0, 1), np.nan), 'non-finite'),
    'inf_acceleration': (lambda s: s[5].__setitem__((0, 2), np.inf), 'non-finite'),
    'zero_quaternion': (lambda s: s[1].__setitem__(0, 0.0), 'quaternion'),
    'quaternion_far_from_unit': (
        lambda s: s[1].__setitem__(0, s[1][0] * (1 + 2 * QUATERNION_NORM_TOL)),
        'quaternion',
    ),
    'nan_quaternion': (lambda s: s[1].__setitem__((0, 3), np.nan), 'non-finite'),
    'leg_of_zero_length': (
        lambda s: s[0].__setitem__(
            0,
            PlatformParameters.default().base_anchors[0]
            - PlatformParameters.default().platform_anchors[0],
        ),
        'shorter',
    ),
    'platform_in_base_plane': (lambda s: s[0].__setitem__(0, [0.0, 0.0, 0.0]), 'singular'),
    # finite, but omega x (omega x r) overflows double precision
    'huge_angular_velocity': (lambda s: s[3].__setitem__(0, [1e160, 0.0, 0.0]), 'not finite'),
}


@pytest.mark.parametrize('backend', ['numba', 'numpy'])
def test_a_drive_output_that_overflows_raises_instead_of_returning_inf(backend):
    """
    Valid but extreme drive parameters: r = 1e-300 / (2 pi 1e10) ~ 1.6e-311 m/rad (subnormal).

    Lengths, rates and forces are ordinary numbers; theta_m = (l - zero_length) / r overflows.
    """
    params = PlatformParameters.default().replace(
        actuator_screw_lead=1e-300, actuator_gear_ratio=1e10, actuator_zero_length=0.0
    )
    model = PlatformModel(params, backend=backend)
    z = np.zeros((1, 3))
    with pytest.raises(ValueError, match='not finite'):
        model.inverse_dynamics(HOME[None, :], np.array([[0.0, 0.0, 0.0, 1.0]]), z, z, z, z)
    # Not requested, theta_m is not computed: the rest of the model is fine.
    r = model.inverse_dynamics(
        HOME[None, :], np.array([[0.0, 0.0, 0.0, 1.0]]), z, z, z, z, outputs=('motor_torques',)
    )
    assert np.isfinite(r.forces).all() and r.motor_positions is None


@pytest.mark.parametrize('backend', ['numba', 'numpy'])
@pytest.mark.parametrize('case', BAD_INPUTS)
def test_bad_input_raises_a_clear_value_error(backend, case):
    model = PlatformModel(PlatformParameters.default(), backend=backend)
    z = np.zeros((2, 3))
    s = [
        np.array([HOME, HOME]),
        np.tile([0.0, 0.0, 0.0, 1.0], (2, 1)),
        z.copy(),
        z.copy(),
        z.copy(),
        z.copy(),
    ]
    corrupt, words = BAD_INPUTS[case]
    corrupt(s)
    with pytest.raises(ValueError, match=words):
        model.inverse_dynamics(*s)


def test_u_joint_singularity_is_refused():
    """A leg along the base y axis (the U joint's first axis) has an undefined dbeta/dt."""
    params = PlatformParameters.default()
    model = PlatformModel(params, backend='numba')
    ref = PlatformModel(params, backend='numpy')
    # Put B_1 exactly on the line through A_1 along e_y: p = A_1 + 0.8 e_y - b_1.
    p = (params.base_anchors[0] + [0.0, 0.8, 0.0] - params.platform_anchors[0])[None, :]
    args = (p, np.array([[0.0, 0.0, 0.0, 1.0]]), *(np.zeros((1, 3)) for _ in range(4)))
    for m in (model, ref):
        with pytest.raises(ValueError, match='U-joint singularity'):
            m.inverse_dynamics(*args)


@pytest.mark.parametrize('shape_case', ['1d_position', 'wrong_width', 'mismatched_n'])
def test_wrong_shapes_are_refused(shape_case):
    model = PlatformModel(PlatformParameters.default(), backend='numba')
    z = np.zeros((2, 3))
    args = [np.array([HOME, HOME]), np.tile([0.0, 0.0, 0.0, 1.0], (2, 1)), z, z, z, z]
    if shape_case == '1d_position':
        args[0] = HOME
    elif shape_case == 'wrong_width':
        args[1] = np.zeros((2, 3))
    else:
        args[4] = np.zeros((3, 3))
    with pytest.raises(ValueError, match='must have shape'):
        model.inverse_dynamics(*args)


def test_non_contiguous_and_integer_inputs_are_accepted_without_recompiling():
    """Check that the wrapper converts inputs: the kernel is compiled for C-contiguous float64."""
    from stewart_dynamics.model import _kernel

    model = PlatformModel(PlatformParameters.default(), backend='numba')
    n_signatures = len(_kernel.inverse_dynamics_batch.signatures)
    big = np.zeros((2, 6))
    big[:, 2] = 0.78
    q = np.asfortranarray(np.tile([0.0, 0.0, 0.0, 1.0], (2, 1)))
    r = model.inverse_dynamics(
        big[:, :3], q, np.zeros((2, 3), dtype=int), big[:, 3:], big[:, 3:], big[:, 3:]
    )
    assert np.isfinite(r.forces).all()
    for outputs in REQUESTS.values():  # a request is an integer argument: no new signature
        model.inverse_dynamics(big[:, :3], q, big[:, 3:], big[:, 3:], big[:, 3:], big[:, 3:],
                               outputs=outputs)
    assert len(_kernel.inverse_dynamics_batch.signatures) == n_signatures


def test_motor_signs_and_zero_offsets_map_each_motor(models):
    """
    Check theta_m = s_m theta_+ + theta_0, and omega_m, tau_m, i_m = s_m times the default mount.

    The leg-space outputs do not depend on the mounting; each motor output of a mirrored motor
    is minus the default one, exactly (the sign multiplies the same floating-point product).
    """
    case = PARAMETER_CASES['mirrored_motors_zero_offsets']
    s_m, theta_0 = np.array(case['actuator_motor_signs']), np.array(case['actuator_zero_offsets'])
    args = random_setpoints(np.random.default_rng(21), 50, scale=2.0)
    for mounted, plain in zip(models['mirrored_motors_zero_offsets'], models['table1']):
        a, b = mounted.inverse_dynamics(*args), plain.inverse_dynamics(*args)
        for field in ('lengths', 'rates', 'accelerations', 'forces', 'condition'):
            np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=field)
        np.testing.assert_allclose(a.motor_positions, s_m * b.motor_positions + theta_0,
                                   rtol=1e-12, atol=1e-9)
        for field in ('motor_velocities', 'motor_torques', 'motor_currents'):
            np.testing.assert_allclose(getattr(a, field), s_m * getattr(b, field),
                                       rtol=1e-12, atol=0, err_msg=field)


def test_motor_signs_must_be_plus_or_minus_one():
    with pytest.raises(ValueError, match='actuator.motor_signs'):
        PlatformParameters.default().replace(actuator_motor_signs=[1.0, 0.5, 1, 1, 1, 1])


def test_leg_lengths_invert_the_mounted_motor_positions(models):
    from stewart_dynamics.model.drive import leg_lengths

    fast, _ = models['mirrored_motors_zero_offsets']
    r = fast.inverse_dynamics(*random_setpoints(np.random.default_rng(22), 20))
    np.testing.assert_allclose(leg_lengths(fast.params, r.motor_positions), r.lengths,
                               rtol=0, atol=1e-12)

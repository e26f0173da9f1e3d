"""Round trips, massless-leg reduction, batching and shapes of the core."""

import numpy as np
import pytest

import reference_model as rm

rm.add_paths()
from stewart_dynamics import PlatformModel, PlatformParameters  # noqa: E402

CASES = {
    'table1': {},
    'com_offset_tilted_gravity': {
        'platform_com': [0.01, -0.02, 0.03],
        'gravity': [1.2, -0.8, -9.7],
    },
    'large_k': {'piston_inertia_length_coeff': 5.0},
}


@pytest.mark.parametrize('case', list(CASES))
def test_forward_of_inverse_returns_accelerations(case):
    """
    Check that forward dynamics inverts inverse dynamics.

    forward_dynamics(pose, twist, inverse_dynamics(...).forces) = input (a_C, alpha), rtol 1e-9,
    and forward_dynamics of the REFERENCE forces also returns them (ties forward dynamics to the
    independent physics, so a sign error shared by the core's inverse and forward fails here).
    """
    model, _, rp = rm.make_models(PlatformModel, PlatformParameters, **CASES[case])
    st = rm.random_states(np.random.default_rng(600 + list(CASES).index(case)), 9)
    pos, quat, vel, omg, acc, alp = st
    F = np.asarray(rm.run_core(model, st).forces)
    for forces in (F, rm.reference_batch(rp, *st)[3]):
        lin, ang = model.forward_dynamics(pos, quat, vel, omg, np.ascontiguousarray(forces))
        np.testing.assert_allclose(np.asarray(lin), acc, rtol=1e-9, atol=1e-9 * np.abs(acc).max())
        np.testing.assert_allclose(np.asarray(ang), alp, rtol=1e-9, atol=1e-9 * np.abs(alp).max())


def test_massless_legs_equal_rigid_platform():
    """
    Check the massless-leg limit against a rigid-platform model.

    Forces are linear in the leg inertial parameters, so 2*Gamma(legs x1) - Gamma(legs x2) is the
    massless-leg limit, which must equal the independent rigid-platform model: sum Gamma_i n_i = mp
    (a_G - g), sum (B_i - G) x Gamma_i n_i = Ip alpha + omega x Ip omega (Newton-Euler about the
    CoM G, g_p != 0).  A sign error in the gyroscopic or the a_G = a + alpha x r + omega x (omega x
    r) terms fails (they are ~1e-1 of the forces here).
    """
    _, cp, rp = rm.make_models(PlatformModel, PlatformParameters, platform_com=[0.01, -0.02, 0.03])
    st = rm.random_states(np.random.default_rng(700), 10)
    G1 = np.asarray(rm.run_core(PlatformModel(cp), st).forces)
    G2 = np.asarray(rm.run_core(PlatformModel(rm.core_scaled_legs(cp, 2.0)), st).forces)
    G0 = 2 * G1 - G2
    ref = np.array([rm.rigid_platform_forces(rp, *[x[s] for x in st]) for s in range(10)])
    np.testing.assert_allclose(G0, ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())


def test_batch_equals_single_calls():
    """Check that a batch of 7 samples equals 7 single-sample calls (to 1e-13 relative)."""
    model, _, _ = rm.make_models(
        PlatformModel, PlatformParameters, platform_com=[0.01, -0.02, 0.03]
    )
    st = rm.random_states(np.random.default_rng(800), 7)
    rb = rm.run_core(model, st)
    for s in range(7):
        r1 = rm.run_core(model, [x[s:s + 1] for x in st])
        for name in ('lengths', 'rates', 'accelerations', 'forces'):
            b, o = np.asarray(getattr(rb, name))[s], np.asarray(getattr(r1, name))[0]
            np.testing.assert_allclose(
                o, b, rtol=1e-13, atol=1e-13 * max(np.abs(b).max(), 1.0), err_msg=name
            )
        np.testing.assert_allclose(
            np.asarray(r1.condition)[0], np.asarray(rb.condition)[s], rtol=1e-12
        )
        lin1, ang1 = model.forward_dynamics(
            *[x[s:s + 1] for x in st[:4]], np.asarray(r1.forces)
        )
        np.testing.assert_allclose(
            np.asarray(lin1)[0], st[4][s], rtol=1e-9, atol=1e-9 * np.abs(st[4][s]).max()
        )
        np.testing.assert_allclose(
            np.asarray(ang1)[0], st[5][s], rtol=1e-9, atol=1e-9 * np.abs(st[5][s]).max()
        )


@pytest.mark.parametrize('N', [1, 7])
def test_output_shapes(N):
    """Check the shapes: inverse_dynamics (N, 6) and (N,), forward_dynamics (N, 3) twice."""
    model, _, _ = rm.make_models(PlatformModel, PlatformParameters)
    st = rm.random_states(np.random.default_rng(900 + N), N)
    r = rm.run_core(model, st)
    for name in ('lengths', 'rates', 'accelerations', 'forces'):
        assert np.asarray(getattr(r, name)).shape == (N, 6), name
    assert np.asarray(r.condition).shape == (N,)
    lin, ang = model.forward_dynamics(*st[:4], np.asarray(r.forces))
    assert np.asarray(lin).shape == (N, 3) and np.asarray(ang).shape == (N, 3)

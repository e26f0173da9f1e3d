"""
Core inverse dynamics against the independent 78-unknown Newton-Euler reference.

Core inverse dynamics vs. the independent reference (reference_model.ne_inverse_dynamics: 78x78
Newton-Euler of the 13 bodies with explicit joint reactions, itself checked against a virtual-power
assembly, power balance and virtual work in test_physics_selfcheck.py).

With the contract's conventions (piston inertia at the current length, no dI/dt term) the forces
are unique, so any correct formulation agrees to round-off: forces to 1e-9 of the force scale,
lengths/rates/accelerations to 1e-12.  Random states near home (+-5 cm, <= 15 deg), twists up to
0.3 m/s, 1 rad/s, accelerations up to 3 m/s^2, 10 rad/s^2: velocity-product terms are then ~1e-2 of
the forces, far above tolerance, so any sign error in them fails.
"""

import numpy as np
import pytest

import reference_model as rm

rm.add_paths()
from stewart_dynamics import PlatformModel, PlatformParameters  # noqa: E402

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
    Check that the default parameters are Table 1 and the contract geometry.

    PlatformParameters.default() and from_yaml(config/stewart_platform.yaml) equal Table 1 and the
    default geometry of the contract (values typed independently in reference_model.RefParams).
    """
    import pathlib

    rm.assert_params_match(PlatformParameters.default(), rm.RefParams())
    yaml = pathlib.Path(__file__).resolve().parents[1] / 'config' / 'stewart_platform.yaml'
    rm.assert_params_match(PlatformParameters.from_yaml(str(yaml)), rm.RefParams(), rtol=1e-12)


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
    Check the core against the reference on special motions.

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

"""
Leg drive of the core (issue 10): motor angle, speed, torque and current from the physics.

Each leg is a motor (rotor inertia), a gear (gear_ratio motor turns per screw turn) and a screw
(screw_lead of travel per turn, screw inertia, efficiency, viscous and smoothed Coulomb friction at
the leg). Per leg, r = lead / (2 pi gear), theta = (l - zero_length) / r, omega = l' / r,
alpha = l'' / r, J = J_rotor + J_screw / gear^2, F_load = Gamma + c l' + Fc tanh(l' / v_c),
tau = J alpha + r F_load / eta when F_load l' >= 0 (driving), J alpha + r F_load eta otherwise
(back-driven), current = tau / Kt; Gamma is unchanged.

The checks do not restate that formula where the physics gives another handle on it:

* power balance per leg, tau omega = F_load l' eta^-+1 + d/dt (J omega^2 / 2), with the kinetic
  energy differentiated numerically, along a trajectory with driving and back-driven phases;
* with a lossless screw, the whole machine: sum tau omega = d/dt (T + V + sum J omega^2 / 2) +
  friction power, with T + V of the 13 bodies from the independent reference_model (the core's
  Gamma does not enter);
* the reflected inertia J / r^2 as an inertia of the leg coordinate l, checked against the
  independent virtual-power (Kane) reference, and linearity of tau in the two inertias;
* FD of theta gives omega and alpha; Coulomb limits; current; parameter ranges.

Parameters (reference_drive.DRIVE): every value distinct and neither 0 nor 1, efficiency 0.83,
reflected mass 41.5 kg; platform CoM offset and tilted gravity; piston k = 0 where energy is used
(with k != 0 the model is not energy-conserving, docs/paper-errata.md).
"""

import numpy as np
import pytest

import reference_drive as rd
import reference_model as rm

rm.add_paths()
from stewart_dynamics import ParameterError, PlatformModel, PlatformParameters  # noqa: E402

BACKENDS = ('numpy', 'numba')
MECH = {
    'platform.com': [0.012, -0.018, 0.025],
    'gravity': [0.9, -0.6, -9.75],
    'piston.inertia_length_coeff': 0.0,
}
DRIVE = rd.DRIVE
LOSSLESS = {'actuator.efficiency': 1.0}
FRICTIONLESS = {'actuator.viscous_friction': 0.0, 'actuator.coulomb_friction': 0.0}

_MODELS = {}


def model_for(flat, backend):
    """Build (and cache per test session) the core model of a flat parameter dict."""
    key = (repr(sorted(flat.items())), backend)
    if key not in _MODELS:
        _MODELS[key] = PlatformModel(PlatformParameters.from_flat_dict(flat), backend=backend)
    return _MODELS[key]


def run(flat, backend, states):
    """Run the core; return a dict of (N, 6) float arrays: leg and motor outputs."""
    r = rm.run_core(model_for(flat, backend), states)
    out = {
        'l': r.lengths,
        'ld': r.rates,
        'ldd': r.accelerations,
        'gamma': r.forces,
        'theta': r.motor_positions,
        'omega': r.motor_velocities,
        'tau': r.motor_torques,
        'current': r.motor_currents,
    }
    out = {k: np.asarray(v, float) for k, v in out.items()}
    for k, v in out.items():
        assert v.shape == (len(states[0]), 6), k
        assert np.all(np.isfinite(v)), k
    return out


def fd_layout(t0s, h):
    """Return trajectory states at t0 + k h, k = -4..4, flattened as (len(t0s) * 9) samples."""
    return rm.trajectory_samples((np.asarray(t0s)[:, None] + h * rm.FD_OFFSETS[None, :]).ravel())


def fd_centre(x, m, h, order=1):
    """Return the 8th-order central derivative at the centre of (m * 9, ...) FD-layout samples."""
    x = np.asarray(x).reshape((m, 9) + np.shape(x)[1:])
    w = (rm.FD1 if order == 1 else rm.FD2).reshape((1, 9) + (1,) * (x.ndim - 2))
    return (x * w).sum(axis=1) / h**order


def static_states(n, rng):
    """Return n states at rest (v = omega = 0) with random poses and accelerations (seeded)."""
    pos, quat, vel, omg, acc, alp = rm.random_states(rng, n)
    return pos, quat, 0.0 * vel, 0.0 * omg, acc, alp


# ------------------------------------------------------------------------- reference self-checks
def test_reference_power_balance_on_reference_forces():
    """
    Check reference_drive.drive against the power balance, using reference_model forces only.

    Validates the reference itself (no core): per leg tau omega - J omega alpha = F_load l' / eta
    when driving, F_load l' eta when back-driven, to 1e-12 relative; and both phases occur.
    """
    st = rm.random_states(np.random.default_rng(2001), 12)
    rp = rd.ref_params_from_flat(MECH)
    l, ld, ldd, gam = rm.reference_batch(rp, *st, method='kane')
    d = rd.drive(DRIVE, l, ld, ldd, gam)
    J, eta = rd.motor_inertia(DRIVE), DRIVE['actuator.efficiency']
    p_load = d['load'] * ld
    p_screw = d['tau'] * d['omega'] - J * d['omega'] * d['alpha']
    assert (p_load > 0.1).sum() > 10 and (p_load < -0.1).sum() > 10
    expected = np.where(p_load >= 0, p_load / eta, p_load * eta)
    np.testing.assert_allclose(p_screw, expected, rtol=0, atol=1e-12 * np.abs(p_screw).max())


def test_reference_reflected_mass_is_not_a_piston_mass():
    """
    Check that the naive reading 'piston mass + J / r^2' differs from the drive model by far.

    Negative control for test_reflected_inertia_is_an_inertia_of_the_leg_coordinate: a piston mass
    also has transverse inertia and weight, so the 78-unknown Newton-Euler reference with the
    piston mass increased by J / r^2 gives forces that differ from Gamma + (J / r^2) l'' by more
    than 10 % of the largest force (measured ~5x), against that test's 1e-9. Here the rates are
    zero, so the whole difference is transverse inertia and weight of the added mass.
    """
    st = static_states(6, np.random.default_rng(2002))
    rp = rd.ref_params_from_flat(MECH)
    m_eff = rd.reflected_mass(DRIVE)
    _, _, ldd, gam = rm.reference_batch(rp, *st, method='kane')
    _, _, _, heavy = rm.reference_batch(rp.replace(piston_mass=rp.piston_mass + m_eff), *st)
    diff = np.abs(heavy - (gam + m_eff * ldd))
    assert diff.max() > 0.1 * np.abs(gam + m_eff * ldd).max()


# ----------------------------------------------------------------------------- contract values
@pytest.mark.parametrize('backend', BACKENDS)
def test_motor_outputs_match_reference_on_random_states(backend):
    """
    Compare the four motor outputs with reference_drive on 40 random states (seeded), 1e-12 rel.

    Inputs are the core's own l, l', l'', Gamma (checked elsewhere against geometry, FD and the
    Newton-Euler reference). Both branches occur. Catches any wrong factor (2 pi, gear, gear^2),
    a friction sign, the efficiency on the wrong branch or on the inertia term, and a leg mix-up.
    """
    st = rm.random_states(np.random.default_rng(2003), 40)
    o = run({**MECH, **DRIVE}, backend, st)
    d = rd.drive(DRIVE, o['l'], o['ld'], o['ldd'], o['gamma'])
    p_load = d['load'] * o['ld']
    assert (p_load > 0.1).sum() > 20 and (p_load < -0.1).sum() > 20
    for k, name in (('theta', 'theta'), ('omega', 'omega'), ('tau', 'tau'),
                    ('current', 'current')):
        np.testing.assert_allclose(o[k], d[name], rtol=1e-12, atol=1e-12 * np.abs(d[name]).max(),
                                   err_msg=k)


@pytest.mark.parametrize('backend', BACKENDS)
def test_leg_outputs_unchanged_by_the_drive(backend):
    """
    Check that lengths, rates, accelerations, forces and condition ignore the drive parameters.

    Contract: Gamma itself is unchanged. Same model without any actuator.* parameter, 1e-14
    relative; and Gamma equals the 78-unknown Newton-Euler reference to 1e-9 (as in
    test_physics_reference). Friction or inertia leaking into Gamma fails by ~1-40 N.
    """
    st = rm.random_states(np.random.default_rng(2004), 10)
    model = model_for({**MECH, **DRIVE}, backend)
    bare = model_for(dict(MECH), backend)
    r1, r0 = rm.run_core(model, st), rm.run_core(bare, st)
    for name in ('lengths', 'rates', 'accelerations', 'forces', 'condition'):
        np.testing.assert_allclose(np.asarray(getattr(r1, name)), np.asarray(getattr(r0, name)),
                                   rtol=1e-14, atol=0, err_msg=name)
    _, _, _, gam = rm.reference_batch(rd.ref_params_from_flat(MECH), *st)
    np.testing.assert_allclose(np.asarray(r1.forces), gam, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize('backend', BACKENDS)
def test_default_drive_gives_finite_outputs(backend):
    """
    Check the default table (no actuator.* given) loads and gives finite (N, 6) motor outputs.

    The contract gives no default drive values, so only: every output present, finite, and
    current = tau / Kt with the Kt the table reports (to_flat_dict), 1e-14 relative.
    """
    st = rm.random_states(np.random.default_rng(2015), 5)
    o = run({}, backend, st)
    kt = PlatformParameters.default().to_flat_dict()['actuator.torque_constant']
    np.testing.assert_allclose(o['current'], o['tau'] / kt, rtol=1e-14, atol=0)


# ----------------------------------------------------------------------------- power balance
P_T0S = np.linspace(0.05, 3.95, 40)
P_H = 1e-3


@pytest.mark.parametrize('backend', BACKENDS)
def test_power_balance_driving_and_back_driven(backend):
    """
    Check per leg tau omega = F_load l' / eta^(+-1) + d/dt (J omega^2 / 2) along a trajectory.

    40 times over 4 s of reference_model.trajectory, with driving (F_load l' > 0) and back-driven
    (< 0) phases on every leg. d/dt (J omega^2 / 2) is an 8th-order central FD (h = 1e-3 s) of the
    core's omega: FD error ~1e-12 W (round-off eps E / h, E up to ~2 J; measured 2e-12 W), so atol
    1e-9 x max |tau omega| (~15 W, so ~1.5e-8 W) is a 1e4 margin. With eta = 0.83, a swapped branch
    errs by |F_load l'| (1 / eta - eta) ~ 0.4 |F_load l'| (up to ~3.5 W here), the efficiency
    applied to J alpha by ~20 % of J omega alpha, a friction sign by 2 |c l'^2 + Fc l' tanh|.
    The screw never creates energy: the loss
    tau omega - d/dt (J omega^2 / 2) - F_load l' is >= 0 everywhere.
    """
    m = len(P_T0S)
    o = run({**MECH, **DRIVE}, backend, fd_layout(P_T0S, P_H))
    J, eta = rd.motor_inertia(DRIVE), DRIVE['actuator.efficiency']
    dkin = fd_centre(0.5 * J * o['omega'] ** 2, m, P_H)
    c = {k: v.reshape(m, 9, 6)[:, 4] for k, v in o.items()}
    p_load = rd.load_force(DRIVE, c['ld'], c['gamma']) * c['ld']
    p_motor = c['tau'] * c['omega']
    for leg in range(6):
        assert (p_load[:, leg] > 0.05).sum() >= 5 and (p_load[:, leg] < -0.05).sum() >= 5, leg
    atol = 1e-9 * np.abs(p_motor).max()
    expected = np.where(p_load >= 0, p_load / eta, p_load * eta)
    np.testing.assert_allclose(p_motor - dkin, expected, rtol=0, atol=atol)
    assert np.all(p_motor - dkin - p_load >= -atol)


@pytest.mark.parametrize('backend', BACKENDS)
def test_whole_machine_energy_balance_lossless_screw(backend):
    """
    Check sum tau omega = d/dt (T + V + sum J omega^2 / 2) + friction power, with eta = 1.

    T + V: kinetic and potential energy of the 13 bodies from reference_model.energy (k = 0, CoM
    offset, tilted gravity); the core's Gamma does not enter, so this checks tau end to end
    (Gamma, r, J, friction). Friction power sum (c l'^2 + Fc l' tanh(l' / v_c)) from the core's
    rates. FD h = 1e-3 s of E ~ 64 J: error ~1e-10 W (measured 2e-11 W); atol 1e-8 x the smallest
    sum |tau omega| (3.5 W, so 3.5e-8 W).
    """
    m = len(P_T0S)
    flat = {**MECH, **DRIVE, **LOSSLESS}
    o = run(flat, backend, fd_layout(P_T0S, P_H))
    rp = rd.ref_params_from_flat(flat)
    J = rd.motor_inertia(DRIVE)

    def energy(t):
        p, R, v, w, _, _ = rm.trajectory(t)
        T, V = rm.energy(rp, p, R, v, w)
        return T + V

    d_mech = np.array([rm.fd1(energy, t, P_H) for t in P_T0S])
    d_kin = fd_centre((0.5 * J * o['omega'] ** 2).sum(axis=1), m, P_H)
    c = {k: v.reshape(m, 9, 6)[:, 4] for k, v in o.items()}
    fric = (DRIVE['actuator.viscous_friction'] * c['ld'] ** 2
            + DRIVE['actuator.coulomb_friction'] * c['ld']
            * np.tanh(c['ld'] / DRIVE['actuator.coulomb_velocity'])).sum(axis=1)
    power = (c['tau'] * c['omega']).sum(axis=1)
    scale = np.abs(c['tau'] * c['omega']).sum(axis=1)
    assert scale.min() > 0.1
    np.testing.assert_allclose(power, d_mech + d_kin + fric, rtol=0, atol=1e-8 * scale.min())


# ----------------------------------------------------------------------------- reflected inertia
@pytest.mark.parametrize('backend', BACKENDS)
def test_reflected_inertia_identity(backend):
    """
    Check tau / r = Gamma + (J / r^2) l'' with no friction and eta = 1 (30 random states, 1e-12).

    r and J from the contract (r = 2.546e-4 m/rad, J / r^2 = 41.5 kg). A missing 2 pi in r, an
    unsquared gear ratio on the screw inertia, or alpha = l'' r fail by factors.
    """
    st = rm.random_states(np.random.default_rng(2005), 30)
    o = run({**MECH, **DRIVE, **LOSSLESS, **FRICTIONLESS}, backend, st)
    lhs = o['tau'] / rd.screw_radius(DRIVE)
    rhs = o['gamma'] + rd.reflected_mass(DRIVE) * o['ldd']
    np.testing.assert_allclose(lhs, rhs, rtol=1e-12, atol=1e-12 * np.abs(rhs).max())


@pytest.mark.parametrize('backend', BACKENDS)
def test_reflected_inertia_is_an_inertia_of_the_leg_coordinate(backend):
    """
    Check tau / r = the leg force of the platform whose legs carry kinetic energy m_eff l'^2 / 2.

    The drive adds m_eff (dl_i/dt)^2 / 2, m_eff = J / r^2, to the kinetic energy: an inertia of
    the joint coordinate l_i only, not a mass (a piston mass would also move sideways with the leg
    and weigh; see test_reference_reflected_mass_is_not_a_piston_mass). By virtual power its
    generalised force along l_i is m_eff l_i''. So with eta = 1 and no friction tau / r must equal
    the independent Kane reference force (virtual power of the 13 bodies, Table 1 k, CoM offset,
    tilted gravity) plus m_eff l'' with l'' from the reference's own kinematics; 1e-9 relative, as
    the reference comparison of test_physics_reference.
    """
    flat = {**MECH, 'piston.inertia_length_coeff': 0.083, **DRIVE, **LOSSLESS, **FRICTIONLESS}
    st = rm.random_states(np.random.default_rng(2006), 12)
    o = run(flat, backend, st)
    _, _, ldd, gam = rm.reference_batch(rd.ref_params_from_flat(flat), *st, method='kane')
    expected = gam + rd.reflected_mass(DRIVE) * ldd
    np.testing.assert_allclose(o['tau'] / rd.screw_radius(DRIVE), expected, rtol=1e-9,
                               atol=1e-9 * np.abs(expected).max())


@pytest.mark.parametrize('backend', BACKENDS)
@pytest.mark.parametrize('name, factor', [('actuator.rotor_inertia', 1.0),
                                          ('actuator.screw_inertia', 1.0 / 2.5 ** 2)])
def test_torque_is_linear_in_each_inertia(backend, name, factor):
    """
    Check d tau / d J_x = factor x l'' / r, outside the efficiency, with friction and eta = 0.83.

    Two models differing only in one inertia (by +7.3e-6 kg m^2). F_load, hence the branch, does
    not depend on the inertias, so tau_2 - tau_1 = dJ factor alpha exactly: factor 1 for the rotor,
    1 / gear^2 = 0.16 for the screw (its speed is omega / gear). Catches (J alpha + r F) / eta,
    the screw inertia times gear^2 or unreduced, and a sign of alpha. 1e-12 of max |tau|.
    """
    st = rm.random_states(np.random.default_rng(2007), 30)
    dj = 7.3e-6
    o1 = run({**MECH, **DRIVE}, backend, st)
    o2 = run({**MECH, **DRIVE, name: DRIVE[name] + dj}, backend, st)
    expected = dj * factor * o1['ldd'] / rd.screw_radius(DRIVE)
    np.testing.assert_allclose(o2['tau'] - o1['tau'], expected, rtol=0,
                               atol=1e-12 * np.abs(o1['tau']).max())


# ----------------------------------------------------------------------------- motor kinematics
K_T0S = np.array([0.1, 0.55, 1.2, 1.75, 2.4, 3.05])


@pytest.mark.parametrize('backend', BACKENDS)
def test_motor_velocity_is_fd_of_motor_position(backend):
    """
    Check omega = d theta / dt (8th-order FD, h = 3e-3 s) along the trajectory.

    theta ~ 1e2-1e3 rad: FD round-off ~eps theta / h ~ 1e-10 rad/s, truncation < 1e-10; atol
    1e-10 x max |omega| (~1e3 rad/s) is ~1e-7 rad/s, while omega is ~1e2-1e3 rad/s.
    """
    h = 3e-3
    o = run({**MECH, **DRIVE}, backend, fd_layout(K_T0S, h))
    fd = fd_centre(o['theta'], len(K_T0S), h)
    omega = o['omega'].reshape(len(K_T0S), 9, 6)[:, 4]
    assert np.abs(omega).max() > 100.0
    np.testing.assert_allclose(omega, fd, rtol=0, atol=1e-10 * np.abs(omega).max())


@pytest.mark.parametrize('backend', BACKENDS)
def test_motor_acceleration_in_torque_is_second_fd_of_motor_position(backend):
    """
    Check (tau - r Gamma) / J = d^2 theta / dt^2 (8th-order FD, h = 1e-2 s), eta = 1, no friction.

    Then tau = J alpha + r Gamma, so this is the alpha inside the torque. theta ~ 1e3 rad: FD
    error ~1e-7 rad/s^2 (round-off eps theta / h^2 x 6); alpha ~ 1e3-1e4 rad/s^2; atol 1e-9 x max
    |alpha|.
    """
    h = 1e-2
    o = run({**MECH, **DRIVE, **LOSSLESS, **FRICTIONLESS}, backend, fd_layout(K_T0S, h))
    fd = fd_centre(o['theta'], len(K_T0S), h, order=2)
    c = {k: v.reshape(len(K_T0S), 9, 6)[:, 4] for k, v in o.items()}
    alpha = (c['tau'] - rd.screw_radius(DRIVE) * c['gamma']) / rd.motor_inertia(DRIVE)
    assert np.abs(alpha).max() > 1e3
    np.testing.assert_allclose(alpha, fd, rtol=0, atol=1e-9 * np.abs(alpha).max())


@pytest.mark.parametrize('backend', BACKENDS)
def test_motor_position_from_screw_lead_and_gear(backend):
    """
    Check one screw lead of leg travel = gear_ratio motor turns, and theta = 0 at zero_length.

    zero_length set to the home leg length of the default geometry (law of cosines:
    sqrt(0.5^2 + 0.3^2 - 2 0.5 0.3 cos 30 deg + 0.78^2) = 0.829815 m), so theta = 0 at the home
    pose on every leg (1e-9 rad). On random poses theta differences equal 2 pi gear dl / lead
    (1e-12 relative). A missing 2 pi, gear or its inverse, or a sign of the offset fail.
    """
    home = np.sqrt(0.25 + 0.09 - 0.3 * np.cos(np.deg2rad(30.0)) + 0.78 ** 2)
    flat = {**MECH, **DRIVE, 'actuator.zero_length': float(home)}
    z = np.zeros((1, 3))
    o = run(flat, backend, (rm.HOME_POSITION[None], np.array([[0.0, 0.0, 0.0, 1.0]]), z, z, z, z))
    np.testing.assert_allclose(o['theta'], 0.0, rtol=0, atol=1e-9)
    o = run(flat, backend, rm.random_states(np.random.default_rng(2008), 10))
    turns = (o['theta'] - o['theta'][0]) / (2 * np.pi)
    dl = o['l'] - o['l'][0]
    np.testing.assert_allclose(turns, DRIVE['actuator.gear_ratio'] * dl
                               / DRIVE['actuator.screw_lead'], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(o['theta'], (o['l'] - home) / rd.screw_radius(DRIVE), rtol=1e-12,
                               atol=1e-9)


# ----------------------------------------------------------------------------- current
@pytest.mark.parametrize('backend', BACKENDS)
def test_current_is_torque_over_torque_constant(backend):
    """
    Check current = tau / Kt (1e-14 relative), and a doubled Kt halves the current, not the torque.

    Kt = 0.064 N m/A; a current of tau Kt or a torque scaled with Kt fails.
    """
    st = rm.random_states(np.random.default_rng(2009), 20)
    o = run({**MECH, **DRIVE}, backend, st)
    kt = DRIVE['actuator.torque_constant']
    np.testing.assert_allclose(o['current'], o['tau'] / kt, rtol=1e-14, atol=0)
    o2 = run({**MECH, **DRIVE, 'actuator.torque_constant': 2 * kt}, backend, st)
    np.testing.assert_array_equal(o2['tau'], o['tau'])
    np.testing.assert_allclose(o2['current'], 0.5 * o['current'], rtol=1e-14, atol=0)


# -------------------------------------------------------------------------- Coulomb and branches
@pytest.mark.parametrize('backend', BACKENDS)
def test_at_rest_friction_vanishes_and_the_motor_drives(backend):
    """
    Check tau = J alpha + r Gamma / eta at rest (l' = 0), whatever the friction (1e-13 relative).

    At rest tanh(0) = 0 and c l' = 0, so F_load = Gamma, and F_load l' = 0 >= 0 is the driving
    branch of the contract (division by eta = 0.83, not multiplication). 20 random poses and
    accelerations at zero velocity; a model with 10x the friction gives the same torques.
    """
    st = static_states(20, np.random.default_rng(2010))
    o = run({**MECH, **DRIVE}, backend, st)
    np.testing.assert_array_equal(o['ld'], 0.0)
    r, eta = rd.screw_radius(DRIVE), DRIVE['actuator.efficiency']
    expected = rd.motor_inertia(DRIVE) * o['ldd'] / r + r * o['gamma'] / eta
    np.testing.assert_allclose(o['tau'], expected, rtol=1e-13, atol=1e-15)
    rough = {**MECH, **DRIVE,
             'actuator.viscous_friction': 10 * DRIVE['actuator.viscous_friction'],
             'actuator.coulomb_friction': 10 * DRIVE['actuator.coulomb_friction']}
    np.testing.assert_allclose(run(rough, backend, st)['tau'], o['tau'], rtol=1e-14, atol=0)


@pytest.mark.parametrize('backend', BACKENDS)
def test_coulomb_is_a_sign_far_above_the_smoothing_speed(backend):
    """
    Check F_load = Gamma + c l' + Fc sign(l') when |l'| >> v_c (v_c = 1e-7 m/s, |l'| > 1e-4).

    Reference written with np.sign, not tanh (tanh(1e3) = 1 in double precision). 40 random
    states, both signs of l', 1e-12 relative. A friction opposing the wrong way, or Fc applied
    with the sign of F_load, fails by ~2 Fc r / eta.
    """
    rng = np.random.default_rng(2011)
    st = rm.random_states(rng, 40)
    flat = {**MECH, **DRIVE, 'actuator.coulomb_velocity': 1e-7}
    o = run(flat, backend, st)
    keep = np.abs(o['ld']) > 1e-4
    assert (o['ld'][keep] > 0).sum() > 50 and (o['ld'][keep] < 0).sum() > 50
    f = (o['gamma'] + DRIVE['actuator.viscous_friction'] * o['ld']
         + DRIVE['actuator.coulomb_friction'] * np.sign(o['ld']))
    r, eta, J = rd.screw_radius(DRIVE), DRIVE['actuator.efficiency'], rd.motor_inertia(DRIVE)
    tau = J * o['ldd'] / r + np.where(f * o['ld'] >= 0, r * f / eta, r * f * eta)
    np.testing.assert_allclose(o['tau'][keep], tau[keep], rtol=1e-12,
                               atol=1e-12 * np.abs(tau).max())


@pytest.mark.parametrize('backend', BACKENDS)
def test_coulomb_is_viscous_far_below_the_smoothing_speed(backend):
    """
    Check Fc tanh(l' / v_c) ~ (Fc / v_c) l' when |l'| << v_c (v_c = 1e4 m/s, |l'| < 1 m/s).

    Fc = 400 N, against a model with no Coulomb term and viscous friction c + Fc / v_c: the
    difference is Fc (l' / v_c)^3 / 3 < 2e-10 N (r times that in tau, ~1e-14 N m), while the term
    itself is up to 0.04 N; atol 1e-10 x max |tau|. Catches Fc tanh(l' v_c) and Fc tanh(v_c / l')
    (both ~Fc = 400 N).
    """
    st = rm.random_states(np.random.default_rng(2012), 20)
    fc, vc = 400.0, 1e4
    o1 = run({**MECH, **DRIVE, 'actuator.coulomb_friction': fc,
              'actuator.coulomb_velocity': vc}, backend, st)
    o2 = run({**MECH, **DRIVE, 'actuator.coulomb_friction': 0.0,
              'actuator.viscous_friction': DRIVE['actuator.viscous_friction'] + fc / vc},
             backend, st)
    assert np.abs(o1['ld']).max() < 1.0
    np.testing.assert_allclose(o1['tau'], o2['tau'], rtol=1e-10,
                               atol=1e-10 * np.abs(o2['tau']).max())


@pytest.mark.parametrize('backend', BACKENDS)
def test_ideal_massless_drive_is_a_pure_ratio(backend):
    """
    Check tau = r Gamma exactly for eta = 1, no inertia, no friction (boundary values accepted).

    efficiency = 1 and zero inertias and frictions are inside the contract ranges ((0, 1], >= 0).
    30 random states, 1e-13 relative.
    """
    flat = {**MECH, **DRIVE, **LOSSLESS, **FRICTIONLESS,
            'actuator.rotor_inertia': 0.0, 'actuator.screw_inertia': 0.0}
    o = run(flat, backend, rm.random_states(np.random.default_rng(2013), 30))
    np.testing.assert_allclose(o['tau'], rd.screw_radius(DRIVE) * o['gamma'], rtol=1e-13,
                               atol=1e-16)


# ----------------------------------------------------------------------------- parameters
BAD = [
    ('actuator.screw_lead', 0.0),
    ('actuator.screw_lead', -0.004),
    ('actuator.screw_lead', float('nan')),
    ('actuator.gear_ratio', 0.0),
    ('actuator.gear_ratio', -2.5),
    ('actuator.efficiency', 0.0),
    ('actuator.efficiency', -0.5),
    ('actuator.efficiency', 1.0 + 1e-9),
    ('actuator.rotor_inertia', -1e-9),
    ('actuator.screw_inertia', -1e-9),
    ('actuator.viscous_friction', -1e-6),
    ('actuator.coulomb_friction', -1e-6),
    ('actuator.coulomb_velocity', 0.0),
    ('actuator.coulomb_velocity', -0.006),
    ('actuator.torque_constant', 0.0),
    ('actuator.torque_constant', -0.064),
    ('actuator.zero_length', float('inf')),
    ('actuator.joint_names', ['m1', 'm2', 'm3', 'm4', 'm5']),
]


@pytest.mark.parametrize('name, value', BAD)
def test_out_of_range_drive_parameter_is_refused(name, value):
    """
    Refuse each value outside the contract range, with a ParameterError naming the parameter.

    The valid DRIVE set is loaded first, so an 'unknown parameter' error cannot pass for a refusal.
    """
    PlatformParameters.from_flat_dict({**DRIVE,
                                       rd.JOINT_NAMES_PARAM: list(rd.DEFAULT_MOTOR_NAMES)})
    with pytest.raises(ParameterError) as err:
        PlatformParameters.from_flat_dict({**DRIVE, name: value})
    assert err.value.parameter == name


def test_motor_joint_names_default_and_round_trip():
    """
    Check actuator.joint_names defaults to motor_1..motor_6 and round-trips.

    The leg joint names (joint_names, leg_1..leg_6) are a different parameter and stay.
    """
    flat = PlatformParameters.default().to_flat_dict()
    assert list(flat[rd.JOINT_NAMES_PARAM]) == list(rd.DEFAULT_MOTOR_NAMES)
    assert list(flat['joint_names']) == [f'leg_{i}' for i in range(1, 7)]
    names = ['m_a', 'm_b', 'm_c', 'm_d', 'm_e', 'm_f']
    back = PlatformParameters.from_flat_dict({rd.JOINT_NAMES_PARAM: names}).to_flat_dict()
    assert list(back[rd.JOINT_NAMES_PARAM]) == names


def test_drive_parameters_round_trip_and_survive_replace():
    """
    Check to_flat_dict returns the drive values, and replace() of a mechanical field keeps them.

    replace() rebuilds through to_flat_dict; a table that dropped the actuator.* names there would
    silently reset the drive to its defaults. Compared through the torques (numpy backend).
    """
    params = PlatformParameters.from_flat_dict({**MECH, **DRIVE})
    flat = params.to_flat_dict()
    for name, value in DRIVE.items():
        assert flat[name] == pytest.approx(value, rel=1e-15), name
    st = rm.random_states(np.random.default_rng(2014), 5)
    replaced = PlatformModel(params.replace(platform_mass=3.4), backend='numpy')
    direct = PlatformModel(PlatformParameters.from_flat_dict({**MECH, **DRIVE,
                                                              'platform.mass': 3.4}),
                           backend='numpy')
    np.testing.assert_array_equal(np.asarray(rm.run_core(replaced, st).motor_torques),
                                  np.asarray(rm.run_core(direct, st).motor_torques))

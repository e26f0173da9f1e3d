"""
The MuJoCo plant against the core, with the motion prescribed (issue 11, part A.1).

The plant (stewart_dynamics.simulation.plant) builds its own bodies and joints and lets
MuJoCo compute the dynamics; the core computes the paper's model. Both get the same parameters
with k = 0 (the plant cannot have a length-dependent inertia) and a physical piston inertia.

Figures asserted here (docs/simulation.md):

* MuJoCo's inverse dynamics of the tree, closed by the exact S-joint constraint forces, gives the
  core's leg forces to 1e-12 relative (measured: 8e-16 rigid, 4e-16 with the drive);
* through MuJoCo's soft-constraint solver (RK4, 1 ms, constraint time constant 2 ms), the core's
  forces applied open loop move the plant along a 1 s fast rotating motion to 2 um of leg length
  (measured 1.15 um; 0.29 um at 0.5 ms: the error is the integrator's, O(dt^2)); the S joints
  stay closed to 30 nm (measured 22 nm).
"""

import math

import mujoco
import numpy as np
import pytest

from stewart_dynamics.model.kinematics import quaternion_to_rotation
from stewart_dynamics.model.model import PlatformModel
from stewart_dynamics.model.parameters import PlatformParameters
from stewart_dynamics.simulation.plant import (
    leg_coordinates,
    physical_inertia,
    PlantOptions,
    reflected_inertia,
    StewartPlant,
    transmission_ratio,
)
from stewart_dynamics.trajectories.rotating import rotating_trajectory


def _rigid(params: PlatformParameters) -> PlatformParameters:
    """Return ``params`` with k = 0 and the piston inertia the plant uses (as physical)."""
    return params.replace(
        piston_inertia_length_coeff=0.0,
        piston_inertia=physical_inertia(params.piston_inertia)[0],
    )


TABLE1 = _rigid(PlatformParameters.default())
# A platform that is not a disc about its origin: CoM offset, three different moments, heavier
# legs with unequal moments and other CoM distances.
GENERAL = _rigid(
    PlatformParameters.default().replace(
        platform_com=[0.02, -0.015, 0.03],
        platform_inertia=[0.21, 0.26, 0.33],
        platform_mass=4.5,
        cylinder_inertia=[0.0004, 0.0041, 0.0045],
        cylinder_com=0.18,
        piston_inertia=[0.0006, 0.0009, 0.0011],
        piston_com=0.31,
        piston_mass=1.3,
    )
)


def _sampled(rate: float = 1000.0, duration: float = 2.0, every: int = 20):
    s = rotating_trajectory(rate, duration)
    return s.select(np.arange(0, len(s), every))


# --- the plant's inverse kinematics -----------------------------------------------------------


def test_leg_coordinates_rebuild_the_leg_vectors_and_match_finite_differences():
    s = rotating_trajectory(2000.0, 2.0)
    p = TABLE1
    R = quaternion_to_rotation(np.asarray(s.orientation))
    legs = leg_coordinates(
        p.base_anchors, p.platform_anchors, s.position, R, s.linear_velocity,
        s.angular_velocity, s.linear_acceleration, s.angular_acceleration,
    )
    length, beta, gamma = legs.q[..., 0], legs.q[..., 1], legs.q[..., 2]
    d = s.position[:, None, :] + np.einsum('nij,kj->nki', R, p.platform_anchors) - p.base_anchors
    rebuilt = length[..., None] * np.stack(
        [np.cos(gamma) * np.cos(beta), np.sin(gamma), -np.cos(gamma) * np.sin(beta)], axis=-1
    )
    np.testing.assert_allclose(rebuilt, d, atol=1e-15)
    h = 1.0 / 2000.0
    inner = slice(2, -2)
    fd_rate = _derivative(legs.q, h)
    fd_acc = _derivative(legs.q_dot, h)
    # fourth-order central differences at 0.5 ms: truncation ~1e-10 of the signal
    assert np.abs(fd_rate - legs.q_dot[inner]).max() <= 1e-8 * np.abs(legs.q_dot).max()
    assert np.abs(fd_acc - legs.q_ddot[inner]).max() <= 1e-8 * np.abs(legs.q_ddot).max()


def _derivative(f: np.ndarray, h: float) -> np.ndarray:
    """Return the fourth-order central difference of ``f`` (N, ...) on samples 2..N-3."""
    return (-f[4:] + 8.0 * f[3:-1] - 8.0 * f[1:-3] + f[:-4]) / (12.0 * h)


def test_leg_coordinates_refuse_the_u_joint_singularity():
    A = np.zeros((6, 3))
    b = np.zeros((6, 3))
    b[:, 1] = 1.0  # every leg along the base y axis
    z = np.zeros((1, 3))
    with pytest.raises(ValueError, match='U-joint singularity'):
        leg_coordinates(A, b, z, np.eye(3)[None], z, z)


# --- the generated model ---------------------------------------------------------------------


def test_the_mjcf_carries_the_parameters_and_the_drive():
    p = PlatformParameters.default()
    plant = StewartPlant(p)
    m = plant.model
    r = p.actuator_screw_lead / (2 * math.pi * p.actuator_gear_ratio)
    J_m = p.actuator_rotor_inertia + p.actuator_screw_inertia / p.actuator_gear_ratio**2
    assert transmission_ratio(p) == pytest.approx(r, rel=1e-15)
    assert reflected_inertia(p) == pytest.approx(J_m, rel=1e-15)
    np.testing.assert_allclose(m.dof_armature[plant.slide_dof], J_m / r**2, rtol=1e-14)
    assert J_m / r**2 == pytest.approx(165.8, abs=0.1)  # docs/drive.md: 166 kg
    np.testing.assert_allclose(m.dof_damping[plant.slide_dof], p.actuator_viscous_friction)
    np.testing.assert_allclose(m.dof_frictionloss[plant.slide_dof], p.actuator_coulomb_friction)
    np.testing.assert_allclose(m.actuator_gear[:, 0], 1.0 / r, rtol=1e-14)
    np.testing.assert_allclose(m.opt.gravity, p.gravity)
    names = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, i): i for i in range(m.nbody)}
    for k in range(1, 7):
        np.testing.assert_allclose(m.body_mass[names[f'cylinder_{k}']], p.cylinder_mass)
        np.testing.assert_allclose(m.body_ipos[names[f'cylinder_{k}']], [p.cylinder_com, 0, 0])
        np.testing.assert_allclose(m.body_mass[names[f'piston_{k}']], p.piston_mass)
        np.testing.assert_allclose(m.body_ipos[names[f'piston_{k}']], [-p.piston_com, 0, 0])
    np.testing.assert_allclose(m.body_mass[names['platform']], p.platform_mass)
    np.testing.assert_allclose(m.body_inertia[names['platform']], p.platform_inertia)
    assert m.neq == 6 and m.nv == 24 and m.nu == 6
    assert m.ngeom == 0  # no contacts
    bare = StewartPlant(p, PlantOptions(drive=False)).model
    assert not bare.dof_armature.any() and not bare.dof_damping.any()
    assert not bare.dof_frictionloss.any()


def test_the_plant_says_where_it_departs_from_the_parameters():
    notes = StewartPlant(PlatformParameters.default()).notes
    assert any('k = 0' in n for n in notes)
    assert any('piston.inertia' in n and '0.00065' in n for n in notes)
    assert StewartPlant(TABLE1).notes == []
    np.testing.assert_array_equal(physical_inertia([13e-4, 6.25e-4, 6.25e-4])[0],
                                  [13e-4, 6.5e-4, 6.5e-4])
    fixed, changed = physical_inertia([1.0, 3.0, 1.0])
    assert changed and fixed[1] == pytest.approx(fixed[0] + fixed[2])
    assert physical_inertia([0.375, 0.1875, 0.1875])[1] is False  # a flat plate: kept


def test_set_state_closes_every_s_joint_in_position_and_velocity():
    p = GENERAL
    plant = StewartPlant(p)
    s = rotating_trajectory(1000.0, 2.0)
    k = 700  # moving and rotating
    x = s.values[k]
    plant.set_state(x[0:3], x[3:7], x[7:10], x[10:13])
    assert plant.closure_gaps().max() <= 1e-14
    m, d = plant.model, plant.data
    jB, jb = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    for i in range(6):
        mujoco.mj_jacSite(m, d, jB, None, int(plant.site_B[i]))
        mujoco.mj_jacSite(m, d, jb, None, int(plant.site_b[i]))
        assert np.abs((jB - jb) @ d.qvel).max() <= 1e-14  # relative velocity at the S joint
        # the cylinder frame is R_bi = Ry(beta) Rz(gamma): its x axis is the leg direction
        n = d.site_xpos[plant.site_B[i]] - p.base_anchors[i]
        xmat = d.xmat[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f'cylinder_{i + 1}')]
        np.testing.assert_allclose(xmat.reshape(3, 3)[:, 0], n / np.linalg.norm(n), atol=1e-15)
        assert xmat.reshape(3, 3)[1, 2] == pytest.approx(0.0, abs=1e-15)  # z_bi _|_ base y
    st = plant.read()
    np.testing.assert_allclose(st.position, x[0:3], atol=1e-15)
    assert abs(abs(st.orientation @ x[3:7]) - 1.0) <= 1e-15
    np.testing.assert_allclose(st.linear_velocity, x[7:10], atol=1e-15)
    np.testing.assert_allclose(st.angular_velocity, x[10:13], atol=1e-14)
    ff = PlatformModel(p).inverse_dynamics(*s.select([k]).model_inputs())
    np.testing.assert_allclose(st.leg_lengths, ff.lengths[0], atol=1e-14)
    np.testing.assert_allclose(st.leg_rates, ff.rates[0], atol=1e-14)
    np.testing.assert_allclose(st.motor_positions, ff.motor_positions[0], atol=1e-9)
    np.testing.assert_allclose(st.motor_velocities, ff.motor_velocities[0], atol=1e-10)


# --- the agreement: inverse dynamics with the motion prescribed -----------------------------


@pytest.mark.parametrize('params', [TABLE1, GENERAL], ids=['table1', 'general'])
def test_mujoco_inverse_dynamics_gives_the_core_leg_forces(params):
    """
    Check the leg forces that make MuJoCo's plant follow the motion against the core's Gamma.

    Figure: agreement to 1e-12 of the peak force, i.e. round-off (measured 8e-16).
    """
    s = _sampled()
    plant = StewartPlant(params, PlantOptions(drive=False))
    qpos, qvel, qacc = plant.generalized_motion(*s.model_inputs())
    forces = np.array(
        [plant.actuator_forces_for_motion(qpos[k], qvel[k], qacc[k])[0] for k in range(len(s))]
    )
    core = PlatformModel(params).inverse_dynamics(*s.model_inputs()).forces
    scale = np.abs(core).max()
    assert scale > 20.0  # a real load: gravity and inertia
    assert np.abs(forces - core).max() <= 1e-12 * scale


def test_mujoco_inverse_dynamics_with_the_drive_gives_the_core_motor_torques():
    """
    Check the slide force with armature and damping against the core's ``tau_m / r``.

    The core's drive with efficiency 1 and no Coulomb friction (the plant's dry friction is a
    constraint, not part of the tree's inverse dynamics): ``tau_m / r = (J_m / r^2) d2l/dt2 +
    Gamma + viscous dl/dt``.
    """
    params = GENERAL.replace(actuator_efficiency=1.0, actuator_coulomb_friction=0.0)
    s = _sampled()
    plant = StewartPlant(params, PlantOptions(efficiency='ideal'))
    qpos, qvel, qacc = plant.generalized_motion(*s.model_inputs())
    forces = np.array(
        [plant.actuator_forces_for_motion(qpos[k], qvel[k], qacc[k])[0] for k in range(len(s))]
    )
    core = PlatformModel(params).inverse_dynamics(*s.model_inputs())
    expected = core.motor_torques / plant.ratio
    assert np.abs(forces - expected).max() <= 1e-12 * np.abs(expected).max()
    # the drive dominates: the reflected inertia is 166 kg against a 1.3 kg piston
    assert np.abs(expected - core.forces).max() > 5 * np.abs(core.forces).max()


def _open_loop(params, rate, options_kw, duration=1.0, drive=False, plant_params=None):
    """
    Apply the core's forces (at the interval midpoints) open loop; return errors and gaps.

    ``plant_params``: the machine's parameters if not the core's.
    """
    s = rotating_trajectory(rate, 2.0)
    mid = rotating_trajectory(2 * rate, 2.0)
    model = PlatformModel(params)
    ref = model.inverse_dynamics(*s.model_inputs())
    at_mid = model.inverse_dynamics(*mid.model_inputs())
    plant = StewartPlant(
        params if plant_params is None else plant_params,
        PlantOptions(max_timestep=1.0 / rate, drive=drive, efficiency='ideal', **options_kw),
    )
    torques = (at_mid.motor_torques if drive else at_mid.forces * plant.ratio)[1::2]
    x = s.values[0]
    plant.set_state(x[0:3], x[3:7], x[7:10], x[10:13])
    n = int(round(duration * rate))
    gap = 0.0
    for k in range(n):
        plant.apply_motor_torques(torques[k])
        plant.advance(1.0 / rate)
        gap = max(gap, plant.closure_gaps().max())
    st = plant.read()
    leg = np.abs(st.leg_lengths - ref.lengths[n]).max()
    pos = np.abs(st.position - s.position[n]).max()
    return leg, pos, gap


def test_the_core_forces_drive_the_plant_along_the_motion_through_the_solver():
    """
    Check that MuJoCo's constrained forward dynamics, fed the core's forces, follows the motion.

    Open loop over 1 s of the fast rotating motion (a neutrally stable system: any force error
    grows as t^2). Figures: leg-length error <= 2 um at 1 ms (1.15 um measured), S-joint gap <=
    30 nm; halving the step divides the error by about 4 (RK4, forces at the interval midpoints),
    so no floor of the constraint solver shows at this level.
    """
    leg1, pos1, gap1 = _open_loop(TABLE1, 1000.0, {})
    leg2, pos2, gap2 = _open_loop(TABLE1, 2000.0, {})
    assert leg1 <= 2e-6 and pos1 <= 2e-6
    assert gap1 <= 30e-9
    assert leg2 <= leg1 / 3 and gap2 <= gap1 / 3


def test_the_core_motor_torques_drive_the_plant_with_its_drive():
    """The same with the armature and damping of the drive and the core's motor torques."""
    params = TABLE1.replace(actuator_efficiency=1.0, actuator_coulomb_friction=0.0)
    leg, pos, gap = _open_loop(params, 1000.0, {}, drive=True)
    assert leg <= 1e-6 and pos <= 2e-6 and gap <= 30e-9


def test_the_plant_applies_the_cores_stribeck_friction():
    """
    The core's torques with the Stribeck term on move the plant with it along the motion.

    F_s = 10 N over F_c = 0 (no MuJoCo dry friction), v_s = 20 mm/s, v_c = 5 mm/s; about a
    quarter of the rotating motion's leg rates are below v_s. The plant applies the excess from
    the step's initial joint velocity, held over the step: the error is first order in the step.
    A plant without the term, fed the same torques, must leave the motion much further
    (docs/simulation.md gives the measured figures).
    """
    on = TABLE1.replace(actuator_efficiency=1.0, actuator_coulomb_friction=0.0,
                        actuator_coulomb_velocity=0.005, actuator_static_friction=10.0,
                        actuator_stribeck_velocity=0.02)
    leg1, pos1, gap1 = _open_loop(on, 1000.0, {}, drive=True)
    leg2, _, _ = _open_loop(on, 2000.0, {}, drive=True)
    assert leg1 <= 3e-6 and pos1 <= 6e-6 and gap1 <= 30e-9
    assert leg2 <= 0.6 * leg1
    off, _, _ = _open_loop(on, 1000.0, {}, drive=True,
                           plant_params=on.replace(actuator_static_friction=0.0))
    assert off >= 20 * leg1


def _lossy_open_loop(rate, law, efficiency='model', duration=1.0):
    """
    Drive the lossy plant (eta = 0.9, no Coulomb) open loop; leg error after 1 s.

    ``law='core'``: the core's motor torques (``r F_load / eta`` driving, ``r F_load eta``
    back-driven). ``law='plant'``: the same with the screw-friction plant's back-drive law,
    ``r F_load / (2 - eta)`` (docs/simulation.md). ``efficiency``: the plant's loss law
    (:class:`PlantOptions`). Returns the largest leg-length error [m] and the share of the
    (interval, leg) pairs where the motor drives (the rest is back-driven).
    """
    params = TABLE1.replace(actuator_coulomb_friction=0.0)
    eta = params.actuator_efficiency
    s = rotating_trajectory(rate, 2.0)
    mid = rotating_trajectory(2 * rate, 2.0)
    model = PlatformModel(params)
    ref = model.inverse_dynamics(*s.model_inputs())
    m = model.inverse_dynamics(*mid.model_inputs())
    plant = StewartPlant(params, PlantOptions(max_timestep=1.0 / rate, efficiency=efficiency))
    r = plant.ratio
    load = m.forces + params.actuator_viscous_friction * m.rates
    drives = load * m.rates >= 0.0
    torques = m.motor_torques
    if law == 'plant':
        torques = torques + np.where(drives, 0.0, r * load * (1.0 / (2.0 - eta) - eta))
    torques = torques[1::2]
    x = s.values[0]
    plant.set_state(x[0:3], x[3:7], x[7:10], x[10:13])
    n = int(round(duration * rate))
    for k in range(n):
        plant.apply_motor_torques(torques[k])
        plant.advance(1.0 / rate)
    return np.abs(plant.read().leg_lengths - ref.lengths[n]).max(), drives[1::2].mean()


def test_the_lossy_plant_is_the_cores_machine_open_loop():
    """
    The plant's efficiency law is the core's: its motor torques drive it as the lossless drive.

    eta = 0.9, both branches (a third of the pairs back-driven). The plant switches armature and
    gear by the branch before every step; with the core's torques held over 1 ms the legs follow
    to 1 um after 1 s and converge at half the step (the integrator's order, as the lossless
    drive: test_the_core_motor_torques_drive_the_plant_with_its_drive). A branch decided from the
    previous step's acceleration instead left the motion by 20 um, first order in the step.
    """
    leg_1, driving = _lossy_open_loop(1000.0, 'core')
    leg_2, _ = _lossy_open_loop(2000.0, 'core')
    assert 0.2 <= driving <= 0.8
    assert leg_1 <= 1e-6 and leg_2 <= 0.4 * leg_1


def test_the_screw_friction_plant_is_not_the_cores_machine_open_loop():
    """
    The screw-friction plant (a machine outside the model), fed the core's torques, leaves it.

    Two departures (docs/simulation.md gives the measured figures): back-driven, the plant needs
    ``F_load / (2 - eta)`` where the core gives ``eta F_load`` (1 % apart): an error that a finer
    step does not reduce; and the loss uses the previous step's acceleration: with the plant's own
    back-drive law the error is first order in the step.
    """
    core_1, _ = _lossy_open_loop(1000.0, 'core', 'screw_friction')
    core_2, _ = _lossy_open_loop(2000.0, 'core', 'screw_friction')
    assert 100e-6 <= core_1 <= 1e-3 and core_2 >= 0.8 * core_1
    plant_1, _ = _lossy_open_loop(1000.0, 'plant', 'screw_friction')
    plant_2, _ = _lossy_open_loop(2000.0, 'plant', 'screw_friction')
    assert plant_1 <= 0.6 * core_1 and plant_2 <= 0.6 * plant_1

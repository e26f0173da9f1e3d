"""
The simulated machine: a MuJoCo model of the 6-UPS platform generated from a parameter file.

MuJoCo computes the plant's dynamics from its own bodies and joints; nothing here calls the
core's dynamics (``stewart_dynamics.model``). Only the parameter set (:class:`PlatformParameters`)
is shared: the plant reads the same file as the model, or a different one (a heavier payload, a
different drive). ``docs/simulation.md`` describes the plant and what differs from the model.

Bodies and joints (leg i = 1..6, all in the base frame ``R_b`` = MuJoCo's world frame):

* ``cylinder_i`` at ``A_i`` with two hinges, the U joint of the model's contract: ``beta_i``
  about the base y axis, then ``gamma_i`` about the leg's z axis. MuJoCo composes them in order,
  so the body frame is ``R_bi = Ry(beta_i) Rz(gamma_i)``, its x axis the leg direction ``n_i``
  (as ``core.kinematics.leg_frames``). Mass ``cylinder.mass``, CoM at ``cylinder.com`` along x,
  principal inertia ``cylinder.inertia`` in leg axes.
* ``piston_i``, child of ``cylinder_i``, on a slide joint along x whose position is the leg
  length ``l_i`` itself (the body origin is ``B_i = A_i + l_i n_i``). CoM at ``-piston.com``
  along x, inertia ``piston.inertia``. The slide joint carries the drive: ``armature =
  J_m / r^2`` (rotor and screw inertia reflected to the leg, ``J_m = rotor_inertia +
  screw_inertia / gear_ratio^2``, ``r = screw_lead / (2 pi gear_ratio)``), ``damping =
  viscous_friction`` and ``frictionloss = coulomb_friction``: MuJoCo's dry friction, a
  constraint with stiction, not the model's ``tanh``. A motor actuator with gear ``1/r`` turns
  the leg-direction torque ``s_i tau_i`` (the control ``tau_i``, N m, times the mounting sign
  ``actuator.motor_signs``) into the leg force ``s_i tau_i / r``.
* ``platform`` on a free joint: origin ``C``, frame ``R_p``, CoM ``platform.com``, principal
  inertia ``platform.inertia`` in ``R_p`` axes. Six ``connect`` equality constraints join site
  ``B_i`` of each piston to site ``b_i`` of the platform: the S joints.
* gravity ``gravity``; no geoms, so no contacts.

Departures from the model (each is reported in :attr:`StewartPlant.notes`):

* **k = 0.** A MuJoCo body has a constant inertia: the length-dependent piston inertia
  ``piston.inertia_length_coeff (l - l0)^2`` cannot be expressed; the plant uses
  ``piston.inertia`` (the value at ``l = l0``) at every length.
* **Physical inertias.** MuJoCo refuses principal moments that break the triangle inequality
  (``I_x <= I_y + I_z``), as Table 1's piston does (13e-4 > 2 x 6.25e-4). The plant raises the
  two smaller moments by the least amount that makes the body physical (Table 1's piston:
  ``diag(13, 6.5, 6.5) 1e-4 kg m^2``) instead of MuJoCo's ``balanceinertia`` (which would set all
  three to their mean).
* **Efficiency: the model's law, switched at every step.** The model's motor torque is
  ``tau = J_m alpha + r e F_load``, ``e = 1 / efficiency`` while the motor drives the load
  (``F_load dl/dt >= 0``) and ``e = efficiency`` while the load back-drives it, ``F_load`` the
  force the leg delivers (mechanism plus friction). Divided by ``r e`` this is the slide joint's
  equation with armature ``J_m / (r^2 e)`` and actuator gear ``1 / (r e)``: the plant sets both
  before every step from the branch, decided by the sign of ``F_s dl/dt``, ``F_s = tau / r -
  (J_m / r^2) d2l/dt2`` (``= e F_load``), from the previous step's acceleration. Between two
  changes of branch the plant's drive is the model's exactly; where the branch changes,
  ``F_load`` is near zero and both branches give nearly the same torque. The rotor inertia
  carries no loss, as in the model. ``PlantOptions(efficiency='screw_friction')`` is a machine
  outside the model: the loss is a dry friction ``frictionloss = coulomb_friction + (1 -
  efficiency) |F_s|`` from the previous step, which gives the model's ``F_s = F_load /
  efficiency`` driving but ``F_load / (2 - efficiency)`` back-driven (the model: ``efficiency
  F_load``, 1 % apart at 0.9). ``'ideal'`` turns the loss off.
* **Stribeck friction as an applied force.** MuJoCo has no Stribeck law. With
  ``actuator.static_friction`` set, the excess ``(F_s - F_c) exp(-(dl/dt / v_s)^2) tanh(dl/dt /
  v_c)`` of :func:`stewart_dynamics.model.drive.friction_forces` opposes each slide joint as a
  generalized force (``qfrc_applied``), computed from the joint velocity at the start of every
  step and held over it; ``frictionloss`` keeps the Coulomb part. Off (0) applies nothing.
* **Soft constraints.** MuJoCo's constraints are soft, and its constraint model omits the
  velocity-product term ``dJ/dt qdot``: the S joints open by a small gap under load and speed
  (:meth:`StewartPlant.closure_gaps`; ``docs/simulation.md`` gives the figure).

State (MuJoCo's ``qpos``/``qvel``): per leg ``[beta_i, gamma_i, l_i]`` [rad, rad, m] and their
rates, then the platform's free joint ``[p_C, q_wxyz]`` and ``[v_C (R_b), omega (R_p axes)]``.
Public methods take and return ROS conventions: quaternions (x, y, z, w), angular velocities in
``R_b``, legs in order 1..6.

:func:`plant_xml` writes this model as MJCF text from the parameters (with the step and solver
settings of :class:`PlantOptions`); the drive helpers give the transmission ``r`` [m/rad] and the
reflected inertia ``J_m`` [kg m^2 at the motor] through :mod:`stewart_dynamics.model.drive`.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field
import math
from typing import Iterator, Sequence

import mujoco
import numpy as np

from stewart_dynamics.model import drive
from stewart_dynamics.model.kinematics import quaternion_to_rotation
from stewart_dynamics.model.parameters import PlatformParameters

__all__ = [
    'EFFICIENCY_LAWS',
    'PlantOptions',
    'LegCoordinates',
    'PlantState',
    'StewartPlant',
    'transmission_ratio',
    'reflected_inertia',
    'physical_inertia',
    'leg_coordinates',
    'plant_xml',
    'quiet_mujoco',
]


def transmission_ratio(params: PlatformParameters) -> float:
    """Return ``r = screw_lead / (2 pi gear_ratio)`` [m/rad] of ``params`` (:mod:`core.drive`)."""
    return drive.transmission_ratio(params.actuator_screw_lead, params.actuator_gear_ratio)


def reflected_inertia(params: PlatformParameters) -> float:
    """Return ``J_m = rotor_inertia + screw_inertia / gear_ratio^2`` [kg m^2 at the motor]."""
    return drive.reflected_inertia(
        params.actuator_rotor_inertia, params.actuator_screw_inertia, params.actuator_gear_ratio
    )


def physical_inertia(moments: Sequence[float]) -> tuple[np.ndarray, bool]:
    """
    Return principal moments (3,) [kg m^2] obeying the triangle inequality, and if they changed.

    For each moment larger than the sum of the other two, the other two are raised by the same
    amount until it equals their sum: the least change that leaves the largest moment as given.
    ``[13, 6.25, 6.25]`` becomes ``[13, 6.5, 6.5]``. A relative excess below 1e-12 is kept (round-
    off), MuJoCo accepts it.
    """
    inertia = np.array(moments, dtype=float).reshape(3)
    changed = False
    for k in range(3):
        others = [j for j in range(3) if j != k]
        excess = inertia[k] - inertia[others].sum()
        if excess > 1e-12 * inertia[k]:
            inertia[others] += 0.5 * excess
            changed = True
    return inertia, changed


#: The plant's drive-loss laws (:class:`PlantOptions`, module docstring).
EFFICIENCY_LAWS = ('model', 'screw_friction', 'ideal')


@dataclass(frozen=True)
class PlantOptions:
    """
    Numerical and modelling settings of the plant (defaults: those of ``docs/simulation.md``).

    ``max_timestep`` [s]: the plant never steps longer; an interval between two setpoints is cut
    into ``ceil(interval / max_timestep)`` equal steps. ``integrator``: MuJoCo's ``RK4`` (the
    semi-implicit ``implicitfast`` is first order, its open-loop drift much larger:
    docs/simulation.md).
    ``iterations``, ``ls_iterations``, ``tolerance``: MuJoCo's Newton constraint solver.
    ``eq_solref``, ``eq_solimp``: the S-joint constraints (MuJoCo's ``solref``/``solimp``); the
    default ``solref`` (None) is ``(2 max_timestep, 1)``, the stiffest time constant MuJoCo
    accepts at that step, critically damped, and the impedance 0.9999 makes the constraints
    nearly hard. ``friction_solref``, ``friction_solimp``: the dry-friction constraints of the
    drives. ``drive``: False leaves out armature, damping, friction and losses (the bare rigid
    body). ``efficiency``: ``'model'`` (the model's law, module docstring),
    ``'screw_friction'`` (a dry-friction loss, outside the model) or ``'ideal'`` (no loss).
    """

    max_timestep: float = 1e-3
    integrator: str = 'RK4'
    iterations: int = 50
    ls_iterations: int = 50
    tolerance: float = 1e-10
    eq_solref: tuple[float, float] | None = None
    eq_solimp: tuple[float, float, float, float, float] = (0.9999, 0.9999, 0.001, 0.5, 2.0)
    friction_solref: tuple[float, float] = (0.002, 1.0)
    friction_solimp: tuple[float, float, float, float, float] = (0.9, 0.95, 0.001, 0.5, 2.0)
    drive: bool = True
    efficiency: str = 'model'

    def __post_init__(self) -> None:
        if not (math.isfinite(self.max_timestep) and self.max_timestep > 0):
            raise ValueError(f'max_timestep must be > 0, got {self.max_timestep!r}')
        if self.integrator not in ('Euler', 'implicit', 'implicitfast', 'RK4'):
            raise ValueError(f'unknown integrator {self.integrator!r}')
        if self.efficiency not in EFFICIENCY_LAWS:
            raise ValueError(
                f'efficiency must be one of {", ".join(EFFICIENCY_LAWS)}, got {self.efficiency!r}'
            )


def _fmt(values) -> str:
    return ' '.join(repr(float(v)) for v in np.asarray(values, dtype=float).reshape(-1))


def plant_xml(params: PlatformParameters, options: PlantOptions | None = None) -> tuple[str, list]:
    """
    Generate the MJCF text of the plant from ``params``; return ``(xml, notes)``.

    ``notes`` lists the departures from the parameters (k = 0, raised inertias) as sentences.
    The bodies, joints and constraints are those of the module docstring; the platform starts at
    the centre of the base anchors, 1 m up (the state is set by :meth:`StewartPlant.set_state`).
    """
    opt = options or PlantOptions()
    notes: list[str] = []
    if params.piston_inertia_length_coeff != 0.0:
        notes.append(
            f'piston.inertia_length_coeff = {params.piston_inertia_length_coeff:g} kg ignored: a '
            'MuJoCo body has a constant inertia, the plant uses k = 0 (piston.inertia at every '
            'length)'
        )
    inertias = {}
    for name, moments in (
        ('cylinder', params.cylinder_inertia),
        ('piston', params.piston_inertia),
        ('platform', params.platform_inertia),
    ):
        fixed, changed = physical_inertia(moments)
        inertias[name] = fixed
        if changed:
            notes.append(
                f'{name}.inertia {_fmt(moments)} breaks the triangle inequality of principal '
                f'moments; the plant uses {_fmt(fixed)} kg m^2'
            )
    r = transmission_ratio(params)
    if opt.drive:
        armature = reflected_inertia(params) / r**2
        damping = params.actuator_viscous_friction
        friction = params.actuator_coulomb_friction
    else:
        armature = damping = friction = 0.0
    eq_solref = (2.0 * opt.max_timestep, 1.0) if opt.eq_solref is None else opt.eq_solref
    A = params.base_anchors
    b = params.platform_anchors
    start = A.mean(axis=0) - b.mean(axis=0) + np.array([0.0, 0.0, 1.0])
    legs = []
    sites = []
    connects = []
    motors = []
    for i in range(6):
        k = i + 1
        legs.append(
            f"""
    <body name="cylinder_{k}" pos="{_fmt(A[i])}">
      <joint name="beta_{k}" type="hinge" axis="0 1 0"/>
      <joint name="gamma_{k}" type="hinge" axis="0 0 1"/>
      <inertial pos="{params.cylinder_com!r} 0 0" mass="{params.cylinder_mass!r}"
                diaginertia="{_fmt(inertias['cylinder'])}"/>
      <body name="piston_{k}">
        <joint name="slide_{k}" type="slide" axis="1 0 0" armature="{armature!r}"
               damping="{damping!r}" frictionloss="{friction!r}"
               solreffriction="{_fmt(opt.friction_solref)}"
               solimpfriction="{_fmt(opt.friction_solimp)}"/>
        <inertial pos="{-params.piston_com!r} 0 0" mass="{params.piston_mass!r}"
                  diaginertia="{_fmt(inertias['piston'])}"/>
        <site name="B_{k}"/>
      </body>
    </body>"""
        )
        sites.append(f'      <site name="b_{k}" pos="{_fmt(b[i])}"/>')
        connects.append(
            f'    <connect name="S_{k}" site1="B_{k}" site2="b_{k}" '
            f'solref="{_fmt(eq_solref)}" solimp="{_fmt(opt.eq_solimp)}"/>'
        )
        motors.append(f'    <motor name="motor_{k}" joint="slide_{k}" gear="{1.0 / r!r}"/>')
    xml = f"""<mujoco model="stewart_plant">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{opt.max_timestep!r}" gravity="{_fmt(params.gravity)}"
          integrator="{opt.integrator}" solver="Newton" iterations="{opt.iterations}"
          ls_iterations="{opt.ls_iterations}" tolerance="{opt.tolerance!r}"/>
  <worldbody>{''.join(legs)}
    <body name="platform" pos="{_fmt(start)}">
      <freejoint name="platform"/>
      <inertial pos="{_fmt(params.platform_com)}" mass="{params.platform_mass!r}"
                diaginertia="{_fmt(inertias['platform'])}"/>
{chr(10).join(sites)}
    </body>
  </worldbody>
  <equality>
{chr(10).join(connects)}
  </equality>
  <actuator>
{chr(10).join(motors)}
  </actuator>
</mujoco>
"""
    return xml, notes


#: |cos(gamma_i)| below this: the leg lies along the base y axis, the U joint is singular.
U_JOINT_SINGULARITY_TOL = 1e-9


@contextlib.contextmanager
def quiet_mujoco() -> Iterator[None]:
    """
    Keep MuJoCo from printing warnings and from writing ``MUJOCO_LOG.TXT`` into the cwd.

    The plant detects a diverged state itself (:meth:`StewartPlant.advance` raises); MuJoCo's own
    log would be a stray file. MuJoCo's log settings are process-wide: they are restored on exit.
    """
    saved = mujoco.MjLogConfig.get()
    to_file, to_console = saved.logto_file, saved.logto_console
    quiet = mujoco.MjLogConfig.get()
    quiet.logto_file = False
    quiet.logto_console = False
    quiet.set()
    try:
        yield
    finally:
        restore = mujoco.MjLogConfig.get()
        restore.logto_file = to_file
        restore.logto_console = to_console
        restore.set()


@dataclass(frozen=True)
class LegCoordinates:
    """
    Joint coordinates of the six legs from a platform motion (the plant's inverse kinematics).

    ``q`` (N, 6, 3): ``[l_i, beta_i, gamma_i]`` [m, rad, rad]; ``q_dot`` (N, 6, 3) their rates;
    ``q_ddot`` (N, 6, 3) their accelerations (None when no acceleration was given).
    """

    q: np.ndarray
    q_dot: np.ndarray
    q_ddot: np.ndarray | None


def leg_coordinates(
    base_anchors: np.ndarray,
    platform_anchors: np.ndarray,
    position: np.ndarray,
    rotation: np.ndarray,
    linear_velocity: np.ndarray,
    angular_velocity: np.ndarray,
    linear_acceleration: np.ndarray | None = None,
    angular_acceleration: np.ndarray | None = None,
) -> LegCoordinates:
    """
    Return the U-joint angles and leg lengths, with rates and accelerations, of a platform motion.

    Inputs: ``base_anchors`` A_i (6, 3) in R_b, ``platform_anchors`` b_i (6, 3) in R_p;
    ``position`` p_C (N, 3), ``rotation`` R (N, 3, 3), ``linear_velocity`` v_C (N, 3),
    ``angular_velocity`` omega (N, 3), and optionally ``linear_acceleration`` a_C (N, 3),
    ``angular_acceleration`` alpha (N, 3), all in R_b, SI units.

    The leg vector ``d_i = p_C + R b_i - A_i`` is, in the joint coordinates of the plant's legs,
    ``d = l [cos(gamma) cos(beta), sin(gamma), -cos(gamma) sin(beta)]`` (``R_bi e_x`` with
    ``R_bi = Ry(beta) Rz(gamma)``), so ``l = |d|``, ``beta = atan2(-d_z, d_x)``,
    ``gamma = atan2(d_y, hypot(d_x, d_z))``. With ``J = dd/dq`` (3 x 3, det ``l^2 cos(gamma)``):
    ``J q_dot = v_B`` and ``J q_ddot = a_B - sum_jk (d2d/dq_j dq_k) q_dot_j q_dot_k``, where
    ``v_B = v_C + omega x R b_i`` and ``a_B = a_C + alpha x R b_i + omega x (omega x R b_i)``.
    Raises ValueError at the U-joint singularity (``cos(gamma) ~ 0``) or for a zero-length leg.
    """
    A = np.asarray(base_anchors, dtype=float)
    b = np.asarray(platform_anchors, dtype=float)
    p = np.asarray(position, dtype=float)
    R = np.asarray(rotation, dtype=float)
    rb = np.einsum('nij,kj->nki', R, b)  # C -> B_i in R_b, (N, 6, 3)
    d = p[:, None, :] + rb - A[None, :, :]
    dx, dy, dz = d[..., 0], d[..., 1], d[..., 2]
    rho = np.hypot(dx, dz)
    length = np.sqrt(rho**2 + dy**2)
    if not (length > 1e-9).all():
        raise ValueError('a leg has zero length: its direction is undefined')
    if not (rho > U_JOINT_SINGULARITY_TOL * length).all():
        raise ValueError("a leg lies along the U joint's first axis (base y): U-joint singularity")
    beta = np.arctan2(-dz, dx)
    gamma = np.arctan2(dy, rho)
    cb, sb, cg, sg = np.cos(beta), np.sin(beta), np.cos(gamma), np.sin(gamma)
    zero = np.zeros_like(cb)
    u = np.stack([cg * cb, sg, -cg * sb], axis=-1)  # dd/dl
    u_b = np.stack([-cg * sb, zero, -cg * cb], axis=-1)  # (1/l) dd/dbeta
    u_g = np.stack([-sg * cb, cg, sg * sb], axis=-1)  # (1/l) dd/dgamma
    L = length[..., None]
    J = np.stack([u, L * u_b, L * u_g], axis=-1)  # columns dd/dl, dd/dbeta, dd/dgamma
    w = np.asarray(angular_velocity, dtype=float)[:, None, :]
    v_B = np.asarray(linear_velocity, dtype=float)[:, None, :] + np.cross(w, rb)
    q_dot = np.linalg.solve(J, v_B[..., None])[..., 0]
    q = np.stack([length, beta, gamma], axis=-1)
    if linear_acceleration is None or angular_acceleration is None:
        return LegCoordinates(q, q_dot, None)
    al = np.asarray(angular_acceleration, dtype=float)[:, None, :]
    a_B = (
        np.asarray(linear_acceleration, dtype=float)[:, None, :]
        + np.cross(al, rb)
        + np.cross(w, np.cross(w, rb))
    )
    ld, bd, gd = q_dot[..., 0:1], q_dot[..., 1:2], q_dot[..., 2:3]
    # second partial derivatives of d(l, beta, gamma)
    d_bb = L * np.stack([-cg * cb, zero, cg * sb], axis=-1)
    d_bg = L * np.stack([sg * sb, zero, sg * cb], axis=-1)
    d_gg = L * np.stack([-cg * cb, -sg, cg * sb], axis=-1)
    h = 2.0 * ld * (bd * u_b + gd * u_g) + bd * bd * d_bb + 2.0 * bd * gd * d_bg + gd * gd * d_gg
    q_ddot = np.linalg.solve(J, (a_B - h)[..., None])[..., 0]
    return LegCoordinates(q, q_dot, q_ddot)


@dataclass(frozen=True)
class PlantState:
    """
    What the plant's sensors (and ground truth) show at one instant.

    ``time`` [s] since :meth:`StewartPlant.set_state`; ``leg_lengths``, ``leg_rates`` (6,) [m,
    m/s] (the slide joints); ``motor_positions`` (6,) ``theta = s_m (l - zero_length) / r +
    theta_0`` [rad], ``motor_velocities`` (6,) ``omega = s_m (dl/dt) / r`` [rad/s] (the plant's
    own ``r``, ``zero_length`` and mounting ``s_m``, ``theta_0``: what its drives report, as
    :mod:`stewart_dynamics.model.drive`); ``position`` p_C (3,) [m], ``orientation`` (4,)
    (x, y, z, w), ``linear_velocity`` v_C (3,) [m/s] and ``angular_velocity`` omega (3,)
    [rad/s], all in R_b.
    """

    time: float
    leg_lengths: np.ndarray
    leg_rates: np.ndarray
    motor_positions: np.ndarray
    motor_velocities: np.ndarray
    position: np.ndarray
    orientation: np.ndarray
    linear_velocity: np.ndarray
    angular_velocity: np.ndarray


@dataclass
class StewartPlant:
    """
    The MuJoCo plant of one parameter set: build, set a state, apply motor torques, step, read.

    ``StewartPlant(params, options)`` compiles :func:`plant_xml`. ``model``/``data`` are MuJoCo's
    ``MjModel``/``MjData``; ``notes`` the departures from the parameters. Index arrays:
    ``slide_qpos``/``slide_dof`` (6,) of the slide joints, ``free_qpos``/``free_dof`` the first
    address of the platform's free joint, ``leg_dofs`` (6, 3) the ``[beta, gamma, l]`` DOFs of each
    leg. Typical loop: :meth:`set_state`, then per control period :meth:`read`,
    :meth:`apply_motor_torques`, :meth:`advance`.
    """

    params: PlatformParameters
    options: PlantOptions = field(default_factory=PlantOptions)

    def __post_init__(self) -> None:
        self.xml, self.notes = plant_xml(self.params, self.options)
        try:
            self.model = mujoco.MjModel.from_xml_string(self.xml)
        except ValueError as exc:  # MuJoCo's compiler error: a bad parameter
            raise ValueError(f'the MuJoCo plant does not compile: {exc}') from None
        self.data = mujoco.MjData(self.model)
        m = self.model

        def jid(name: str) -> int:
            return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)

        self.slide_qpos = np.array([m.jnt_qposadr[jid(f'slide_{k}')] for k in range(1, 7)])
        self.slide_dof = np.array([m.jnt_dofadr[jid(f'slide_{k}')] for k in range(1, 7)])
        self.leg_dofs = np.array(
            [
                [m.jnt_dofadr[jid(f'{n}_{k}')] for n in ('beta', 'gamma', 'slide')]
                for k in range(1, 7)
            ]
        )
        self.leg_qpos = np.array(
            [
                [m.jnt_qposadr[jid(f'{n}_{k}')] for n in ('beta', 'gamma', 'slide')]
                for k in range(1, 7)
            ]
        )
        self.free_qpos = int(m.jnt_qposadr[jid('platform')])
        self.free_dof = int(m.jnt_dofadr[jid('platform')])
        self.site_B = np.array(
            [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f'B_{k}') for k in range(1, 7)]
        )
        self.site_b = np.array(
            [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f'b_{k}') for k in range(1, 7)]
        )
        self.ratio = transmission_ratio(self.params)
        self.zero_length = self.params.actuator_zero_length
        self.signs = np.asarray(self.params.actuator_motor_signs, dtype=float)
        self.zero_offsets = np.asarray(self.params.actuator_zero_offsets, dtype=float)
        self.armature = float(m.dof_armature[self.slide_dof[0]])
        self._coulomb = float(m.dof_frictionloss[self.slide_dof[0]])
        self._gear = float(m.actuator_gear[0, 0])
        self._efficiency = (
            self.params.actuator_efficiency
            if self.options.drive and self.options.efficiency != 'ideal' else 1.0
        )
        self._stribeck = (
            drive.stribeck_amplitude(self.params.actuator_static_friction,
                                     self.params.actuator_coulomb_friction)
            if self.options.drive else 0.0
        )
        self._torque = np.zeros(6)
        self.time = 0.0

    # --- state -----------------------------------------------------------------------------------
    def set_state(self, position, orientation, linear_velocity, angular_velocity) -> None:
        """
        Put the platform at a pose and twist, the legs where the inverse kinematics puts them.

        ``position`` p_C (3,) [m], ``orientation`` (4,) (x, y, z, w) (normalised here),
        ``linear_velocity`` v_C (3,) [m/s], ``angular_velocity`` omega (3,) [rad/s], in R_b. The
        U-joint angles, leg lengths and their rates come from :func:`leg_coordinates`, so every S
        joint is closed and its relative velocity is zero at this instant. Resets time, torques
        and the friction state; raises ValueError at a singular or degenerate pose.
        """
        p = np.asarray(position, dtype=float).reshape(3)
        q = np.asarray(orientation, dtype=float).reshape(4)
        q = q / np.linalg.norm(q)
        v = np.asarray(linear_velocity, dtype=float).reshape(3)
        w = np.asarray(angular_velocity, dtype=float).reshape(3)
        R = quaternion_to_rotation(q)
        legs = leg_coordinates(
            self.params.base_anchors, self.params.platform_anchors, p[None], R[None], v[None],
            w[None],
        )
        d = self.data
        mujoco.mj_resetData(self.model, d)
        # [l, beta, gamma] -> qpos order [beta, gamma, l]
        d.qpos[self.leg_qpos] = legs.q[0][:, [1, 2, 0]]
        d.qvel[self.leg_dofs] = legs.q_dot[0][:, [1, 2, 0]]
        f = self.free_qpos
        d.qpos[f:f + 3] = p
        d.qpos[f + 3:f + 7] = [q[3], q[0], q[1], q[2]]
        d.qvel[self.free_dof:self.free_dof + 3] = v
        d.qvel[self.free_dof + 3:self.free_dof + 6] = R.T @ w  # MuJoCo: body-frame omega
        self._torque = np.zeros(6)
        self.model.dof_frictionloss[self.slide_dof] = self._coulomb
        self.model.dof_armature[self.slide_dof] = self.armature
        self.model.actuator_gear[:, 0] = self._gear
        self.time = 0.0
        mujoco.mj_forward(self.model, d)

    def generalized_motion(
        self, position, orientation, linear_velocity, angular_velocity,
        linear_acceleration, angular_acceleration,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """
        Return MuJoCo's ``(qpos (N, nq), qvel (N, nv), qacc (N, nv))`` of a prescribed motion.

        Inputs (N, 3) and (N, 4) as :meth:`set_state`, plus ``linear_acceleration`` a_C and
        ``angular_acceleration`` alpha (N, 3) in R_b. The legs follow from
        :func:`leg_coordinates`; the free joint's angular rates are in body axes
        (``R^T omega``, ``R^T alpha``: ``d/dt (R^T omega) = R^T alpha``).
        """
        p = np.asarray(position, dtype=float)
        q = np.asarray(orientation, dtype=float)
        q = q / np.linalg.norm(q, axis=-1, keepdims=True)
        R = quaternion_to_rotation(q)
        w = np.asarray(angular_velocity, dtype=float)
        al = np.asarray(angular_acceleration, dtype=float)
        legs = leg_coordinates(
            self.params.base_anchors, self.params.platform_anchors, p, R,
            linear_velocity, w, linear_acceleration, al,
        )
        n = p.shape[0]
        qpos = np.zeros((n, self.model.nq))
        qvel = np.zeros((n, self.model.nv))
        qacc = np.zeros((n, self.model.nv))
        order = [1, 2, 0]
        qpos[:, self.leg_qpos] = legs.q[:, :, order]
        qvel[:, self.leg_dofs] = legs.q_dot[:, :, order]
        qacc[:, self.leg_dofs] = legs.q_ddot[:, :, order]
        f, g = self.free_qpos, self.free_dof
        qpos[:, f:f + 3] = p
        qpos[:, f + 3:f + 7] = q[:, [3, 0, 1, 2]]
        qvel[:, g:g + 3] = linear_velocity
        qvel[:, g + 3:g + 6] = np.einsum('nji,nj->ni', R, w)
        qacc[:, g:g + 3] = linear_acceleration
        qacc[:, g + 3:g + 6] = np.einsum('nji,nj->ni', R, al)
        return qpos, qvel, qacc

    # --- actuation and stepping ------------------------------------------------------------------
    def apply_motor_torques(self, torques) -> None:
        """
        Hold the motor torques ``tau_m`` (6,) [N m] until changed: leg force ``s_m tau_m / r``.

        ``tau_m`` as the plant's drives take it (their mounting ``s_m``); the slide joints receive
        the leg-direction torque ``s_m tau_m``.
        """
        tau_m = np.asarray(torques, dtype=float).reshape(6)
        self._torque = self.signs * tau_m
        self.data.ctrl[:] = self._torque

    def leg_motion(self, theta_m, omega_m, tau_m) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """
        Return the leg ``l`` [m], ``dl/dt`` [m/s], ``s_m tau_m / r`` [N] of motor readings.

        ``theta_m`` [rad], ``omega_m`` [rad/s], ``tau_m`` [N m], (6,) or (N, 6), as the plant's
        drives report them: ``l = zero_length + r s_m (theta_m - theta_0)`` (the inverse of
        :meth:`read`), ``dl/dt = s_m r omega_m`` and the motor torque referred to the leg. Same
        shape as the arguments.
        """
        theta_m = np.asarray(theta_m, dtype=float)
        lengths = drive.leg_lengths(self.params, theta_m.reshape(-1, 6)).reshape(theta_m.shape)
        rates = self.signs * self.ratio * np.asarray(omega_m, dtype=float)
        forces = self.signs * np.asarray(tau_m, dtype=float) / self.ratio
        return lengths, rates, forces

    def _switch_efficiency_branch(self) -> None:
        """
        Set each drive's branch ``e`` before a step: armature ``J_m/(r^2 e)``, gear ``1/(r e)``.

        The branch is the sign of ``F_s dl/dt`` (module docstring) with ``F_s`` from the current
        state's acceleration under the branch held so far and ``dl/dt`` predicted to the middle of
        the step. A branch that changes is re-evaluated once under the new branch (the
        acceleration depends on it); if the two disagree the second evaluation's is kept.
        """
        m, d = self.model, self.data
        eta = self._efficiency
        for _ in range(2):
            mujoco.mj_forward(m, d)
            acc = d.qacc[self.slide_dof]
            screw = self._torque / self.ratio - self.armature * acc
            rate = d.qvel[self.slide_dof] + 0.5 * m.opt.timestep * acc
            e = np.where(screw * rate >= 0.0, 1.0 / eta, eta)
            armature = self.armature / e
            if np.array_equal(armature, m.dof_armature[self.slide_dof]):
                return
            m.dof_armature[self.slide_dof] = armature
            m.actuator_gear[:, 0] = self._gear / e

    def _update_losses(self) -> None:
        if self._efficiency < 1.0:
            if self.options.efficiency == 'model':
                self._switch_efficiency_branch()
            else:
                acc = self.data.qacc[self.slide_dof]
                screw = self._torque / self.ratio - self.armature * acc
                friction = self._coulomb + (1.0 - self._efficiency) * np.abs(screw)
                self.model.dof_frictionloss[self.slide_dof] = friction
        if self._stribeck:
            p = self.params
            rate = self.data.qvel[self.slide_dof][None]
            excess = drive.friction_forces(rate, 0.0, 0.0, p.actuator_coulomb_velocity,
                                           self._stribeck, p.actuator_stribeck_velocity)
            self.data.qfrc_applied[self.slide_dof] = -excess[0]

    def advance(self, duration: float) -> int:
        """
        Step the plant by ``duration`` [s] with the held torques; return the number of steps.

        The duration is cut into ``ceil(duration / max_timestep)`` equal steps of MuJoCo's
        integrator. Raises :class:`FloatingPointError` if the state diverges (MuJoCo would
        otherwise reset it to the model's rest configuration and carry on).
        """
        if not duration > 0:
            raise ValueError(f'duration must be > 0, got {duration!r}')
        steps = max(1, math.ceil(duration / self.options.max_timestep - 1e-9))
        m, d = self.model, self.data
        dt = duration / steps
        m.opt.timestep = dt
        for _ in range(steps):
            self._update_losses()
            before = d.time
            mujoco.mj_step(m, d)
            # MuJoCo resets the data (time 0) instead of failing when the state blows up.
            if not d.time > before + 0.5 * dt:
                raise FloatingPointError(
                    f'the plant diverged at t = {self.time:.6g} s (MuJoCo found a bad '
                    'position, velocity or acceleration); check the gains and the parameters'
                )
        if not np.isfinite(d.qpos).all():
            raise FloatingPointError(f'the plant state is not finite at t = {self.time:.6g} s')
        self.time += duration
        return steps

    # --- readout ---------------------------------------------------------------------------------
    def read(self) -> PlantState:
        """Return the current :class:`PlantState` (true values; the caller adds sensor noise)."""
        d = self.data
        f, g = self.free_qpos, self.free_dof
        length = d.qpos[self.slide_qpos].copy()
        rate = d.qvel[self.slide_dof].copy()
        wq = d.qpos[f + 3:f + 7]
        q = np.array([wq[1], wq[2], wq[3], wq[0]])
        q /= np.linalg.norm(q)
        R = quaternion_to_rotation(q)
        return PlantState(
            time=self.time,
            leg_lengths=length,
            leg_rates=rate,
            motor_positions=drive.motor_positions(
                length[None], self.zero_length, self.ratio, self.signs, self.zero_offsets
            )[0],
            motor_velocities=drive.motor_velocities(rate[None], self.ratio, self.signs)[0],
            position=d.qpos[f:f + 3].copy(),
            orientation=q,
            linear_velocity=d.qvel[g:g + 3].copy(),
            angular_velocity=R @ d.qvel[g + 3:g + 6],
        )

    def closure_gaps(self) -> np.ndarray:
        """Return the S-joint gaps ``|B_i(piston) - b_i(platform)|`` (6,) [m], current state."""
        mujoco.mj_kinematics(self.model, self.data)
        x = self.data.site_xpos
        return np.linalg.norm(x[self.site_B] - x[self.site_b], axis=1)

    # --- the prescribed-motion check -------------------------------------------------------------
    def actuator_forces_for_motion(self, qpos, qvel, qacc) -> tuple[np.ndarray, np.ndarray]:
        """
        Return the leg forces (6,) [N] and S-joint forces (6, 3) [N] that produce a motion exactly.

        MuJoCo's inverse dynamics of the open tree (``mj_inverse`` with the constraints disabled)
        gives ``tau_tree = M(q) qacc + c(q, qvel) - qfrc_passive`` (its own mass matrix with the
        armature, Coriolis, gravity and damping, from its bodies and joints). The closed chain
        needs ``tau_tree = S^T F + J_S^T lambda``: ``F`` the six slide-joint forces, ``lambda_i``
        the force the platform applies to piston i at ``B_i`` (R_b), ``J_S`` the 18 x nv Jacobian
        of the S-joint gaps (``mj_jacSite`` of ``B_i`` minus that of ``b_i``). The square
        system is solved exactly: no constraint softness enters. Dry friction is a constraint
        in MuJoCo and is not included.
        """
        m, d = self.model, self.data
        saved = m.opt.disableflags
        m.opt.disableflags = saved | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
        try:
            d.qpos[:] = qpos
            d.qvel[:] = qvel
            d.qacc[:] = qacc
            mujoco.mj_inverse(m, d)
            tau = d.qfrc_inverse.copy()
        finally:
            m.opt.disableflags = saved
        nv = m.nv
        A = np.zeros((nv, nv))
        A[self.slide_dof, np.arange(6)] = 1.0
        jB = np.zeros((3, nv))
        jb = np.zeros((3, nv))
        for i in range(6):
            mujoco.mj_jacSite(m, d, jB, None, int(self.site_B[i]))
            mujoco.mj_jacSite(m, d, jb, None, int(self.site_b[i]))
            A[:, 6 + 3 * i:9 + 3 * i] = (jB - jb).T
        sol = np.linalg.solve(A, tau)
        return sol[:6], sol[6:].reshape(6, 3)

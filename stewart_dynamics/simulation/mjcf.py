"""
The MJCF of the plant, generated from a parameter set, and the options of its solver.

:func:`plant_xml` writes the MuJoCo model of a
:class:`~stewart_dynamics.model.parameters.PlatformParameters` (R_b = MuJoCo's world frame; the
bodies, joints, drives and S-joint equalities of :mod:`stewart_dynamics.simulation.plant`'s
docstring), :class:`PlantOptions` holds the step and solver settings, and the drive helpers give
the transmission ``r`` [m/rad] and the reflected inertia ``J_m / r^2`` [kg]. Split out of
``plant.py`` (no module over 500 lines); ``plant`` re-exports every name.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Sequence

import numpy as np

from stewart_dynamics.model import drive
from stewart_dynamics.model.parameters import PlatformParameters

__all__ = [
    'PlantOptions',
    'transmission_ratio',
    'reflected_inertia',
    'physical_inertia',
    'plant_xml',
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
    body). ``efficiency``: ``'screw_friction'`` (module docstring) or
    ``'ideal'`` (no loss).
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
    efficiency: str = 'screw_friction'

    def __post_init__(self) -> None:
        if not (math.isfinite(self.max_timestep) and self.max_timestep > 0):
            raise ValueError(f'max_timestep must be > 0, got {self.max_timestep!r}')
        if self.integrator not in ('Euler', 'implicit', 'implicitfast', 'RK4'):
            raise ValueError(f'unknown integrator {self.integrator!r}')
        if self.efficiency not in ('screw_friction', 'ideal'):
            raise ValueError(
                f"efficiency must be 'screw_friction' or 'ideal', got {self.efficiency!r}"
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

"""
Independent reference of the leg drive and of the passive-joint angles (issue 10).

Written from the contract of issue 10 and from the physics only, never from the core package's
source, so that the tests built on it do not share the core's mistakes. Plain NumPy; the
platform kinematics and energies come from the equally independent ``reference_model``.

Drive (per leg, from l, dl/dt, d2l/dt2 and the actuator force Gamma):

* ``r = screw_lead / (2 pi gear_ratio)`` [m/rad]: one screw revolution (``screw_lead`` of travel)
  is ``gear_ratio`` motor revolutions;
* ``theta = (l - zero_length) / r``, ``omega = (dl/dt) / r``, ``alpha = (d2l/dt2) / r``;
* ``J = rotor_inertia + screw_inertia / gear_ratio**2`` (the screw turns ``gear_ratio`` times
  slower than the motor, so its kinetic energy ``screw_inertia (omega / gear_ratio)**2 / 2`` is
  that of an inertia ``screw_inertia / gear_ratio**2`` at the motor);
* ``F_load = Gamma + viscous_friction dl/dt + coulomb_friction tanh((dl/dt) / coulomb_velocity)``;
* ``tau = J alpha + r F_load / efficiency`` where ``F_load dl/dt >= 0`` (the motor drives the
  load), else ``tau = J alpha + r F_load efficiency`` (the load back-drives the motor);
* ``current = tau / torque_constant``.

Passive joints: the base angle of leg i is the angle between the unit leg direction ``n_i`` (A_i to
B_i, in R_b) and the U joint's neutral axis ``a_i`` (in R_b); the platform angle is the angle
between ``n_i`` and ``R c_i`` (``c_i`` the S joint's neutral axis in R_p). Angles are computed as
``atan2(|u x v|, u . v)``, which keeps full relative precision near 0 and near pi (``arccos`` of
the dot product loses half the digits there). Their time derivatives are analytic:
``d phi/dt = -(du/dt . v + u . dv/dt) / sin(phi)`` for unit vectors u, v, with
``dn/dt = (v_B - (n . v_B) n) / l``, ``v_B = v + omega x R b_i`` and ``d(R c)/dt = omega x R c``.
"""

from __future__ import annotations

import math

import numpy as np

import reference_model as rm

# Flat parameter names of the contract (issue 10), in the one parameter table.
DRIVE_NAMES = (
    'actuator.screw_lead',
    'actuator.gear_ratio',
    'actuator.efficiency',
    'actuator.rotor_inertia',
    'actuator.screw_inertia',
    'actuator.viscous_friction',
    'actuator.coulomb_friction',
    'actuator.coulomb_velocity',
    'actuator.torque_constant',
    'actuator.zero_length',
)
JOINT_NAMES_PARAM = 'actuator.joint_names'
BASE_AXES_PARAM = 'geometry.base_joint_axes'
PLATFORM_AXES_PARAM = 'geometry.platform_joint_axes'
DEFAULT_MOTOR_NAMES = tuple(f'motor_{i}' for i in range(1, 7))

# A drive whose values are all distinct and none 0 or 1, so that no factor can be dropped or
# confused with another without changing the torques (r = 2.546e-4 m/rad, J = 2.692e-6 kg m^2,
# reflected mass J / r^2 = 41.5 kg, comparable to the platform; efficiency < 1, so the branch
# matters).
DRIVE = {
    'actuator.screw_lead': 0.004,
    'actuator.gear_ratio': 2.5,
    'actuator.efficiency': 0.83,
    'actuator.rotor_inertia': 2.1e-6,
    'actuator.screw_inertia': 3.7e-6,
    'actuator.viscous_friction': 28.0,
    'actuator.coulomb_friction': 3.3,
    'actuator.coulomb_velocity': 0.006,
    'actuator.torque_constant': 0.064,
    'actuator.zero_length': 0.81,
}

# ROS parameter names of the mechanical parameters <-> reference_model.RefParams fields.
MECHANICAL_NAMES = {
    'geometry.base_anchors': 'base_anchors',
    'geometry.platform_anchors': 'platform_anchors',
    'gravity': 'gravity',
    'cylinder.mass': 'cylinder_mass',
    'cylinder.com': 'cylinder_com',
    'cylinder.inertia': 'cylinder_inertia',
    'piston.mass': 'piston_mass',
    'piston.com': 'piston_com',
    'piston.inertia': 'piston_inertia',
    'piston.inertia_length_coeff': 'piston_inertia_length_coeff',
    'piston.inertia_length_ref': 'piston_inertia_length_ref',
    'platform.mass': 'platform_mass',
    'platform.com': 'platform_com',
    'platform.inertia': 'platform_inertia',
}


def ref_params_from_flat(flat):
    """
    Build the reference_model parameters from the mechanical part of a flat ROS dict.

    Names missing from ``flat`` keep the contract defaults of ``reference_model.RefParams``;
    drive and joint-axis names are ignored here.
    """
    kw = {}
    for name, fieldname in MECHANICAL_NAMES.items():
        if name in flat:
            v = np.asarray(flat[name], float)
            if fieldname in ('base_anchors', 'platform_anchors'):
                v = v.reshape(6, 3)
            kw[fieldname] = float(v) if v.ndim == 0 else v
    return rm.RefParams().replace(**kw)


# ----------------------------------------------------------------------------- drive
def screw_radius(d):
    """Return r = screw_lead / (2 pi gear_ratio), the leg travel per motor radian [m/rad]."""
    return d['actuator.screw_lead'] / (2.0 * math.pi * d['actuator.gear_ratio'])


def motor_inertia(d):
    """Return J = rotor_inertia + screw_inertia / gear_ratio^2, seen at the motor [kg m^2]."""
    gear = d['actuator.gear_ratio']
    return d['actuator.rotor_inertia'] + d['actuator.screw_inertia'] / gear**2


def reflected_mass(d):
    """Return J / r^2, the drive inertia seen as a mass on the leg coordinate l [kg]."""
    return motor_inertia(d) / screw_radius(d) ** 2


def load_force(d, rates, forces):
    """Return F_load = Gamma + c dl/dt + Fc tanh((dl/dt) / v_c), the force the screw supplies."""
    ld = np.asarray(rates, float)
    return (
        np.asarray(forces, float)
        + d['actuator.viscous_friction'] * ld
        + d['actuator.coulomb_friction'] * np.tanh(ld / d['actuator.coulomb_velocity'])
    )


def drive(d, lengths, rates, accelerations, forces):
    """
    Evaluate the drive of the contract, elementwise on arrays of leg quantities.

    Returns a dict with ``theta``, ``omega``, ``alpha`` [rad, rad/s, rad/s^2], ``tau`` [N m],
    ``current`` [A], ``load`` (F_load) [N] and ``driving`` (True where F_load dl/dt >= 0).
    """
    r = screw_radius(d)
    J = motor_inertia(d)
    eta = d['actuator.efficiency']
    ld = np.asarray(rates, float)
    alpha = np.asarray(accelerations, float) / r
    F = load_force(d, ld, forces)
    driving = F * ld >= 0.0
    tau = J * alpha + np.where(driving, r * F / eta, r * F * eta)
    return {
        'theta': (np.asarray(lengths, float) - d['actuator.zero_length']) / r,
        'omega': ld / r,
        'alpha': alpha,
        'tau': tau,
        'current': tau / d['actuator.torque_constant'],
        'load': F,
        'driving': driving,
    }


# ----------------------------------------------------------------------------- joint angles
def unit_rows(axes):
    """Return the (6, 3) rows of an 18-number (or (6, 3)) axis list, each normalised."""
    a = np.asarray(axes, float).reshape(6, 3)
    return a / np.linalg.norm(a, axis=1, keepdims=True)


def angle_between(u, v):
    """Return the angle between vectors u and v (rows), atan2(|u x v|, u . v), in [0, pi]."""
    u = np.asarray(u, float)
    v = np.asarray(v, float)
    return np.arctan2(np.linalg.norm(np.cross(u, v), axis=-1), np.sum(u * v, axis=-1))


def joint_state(P, base_axes, platform_axes, p, orientation, v, w):
    """
    Compute the passive-joint angles of one pose and their exact time derivatives.

    ``P`` is a ``reference_model.RefParams`` (anchors), ``base_axes`` / ``platform_axes`` the 18
    numbers of the contract (any non-zero vectors), ``orientation`` a (x, y, z, w) quaternion or a
    3x3 matrix. Returns a dict of (6,) arrays: ``base``, ``platform`` [rad] and ``base_rate``,
    ``platform_rate`` [rad/s], plus the unit leg directions ``n`` and platform axes ``u`` (6, 3).
    """
    R = rm._as_R(orientation)
    A = np.asarray(P.base_anchors, float)
    rb = (R @ np.asarray(P.platform_anchors, float).T).T
    d = np.asarray(p, float) + rb - A
    ln = np.linalg.norm(d, axis=1)
    n = d / ln[:, None]
    vB = np.asarray(v, float) + np.cross(np.asarray(w, float), rb)
    nd = (vB - np.sum(n * vB, axis=1)[:, None] * n) / ln[:, None]
    a = unit_rows(base_axes)
    u = (R @ unit_rows(platform_axes).T).T
    ud = np.cross(np.asarray(w, float), u)
    base = angle_between(n, a)
    plat = angle_between(n, u)
    return {
        'base': base,
        'platform': plat,
        'base_rate': -np.sum(nd * a, axis=1) / np.sin(base),
        'platform_rate': -(np.sum(nd * u, axis=1) + np.sum(n * ud, axis=1)) / np.sin(plat),
        'n': n,
        'u': u,
    }


def leg_directions(P, p, orientation):
    """Return the (6, 3) unit leg directions n_i = (p + R b_i - A_i) / l_i in R_b."""
    return joint_state(P, np.tile([0.0, 0.0, 1.0], 6), np.tile([0.0, 0.0, 1.0], 6), p,
                       orientation, np.zeros(3), np.zeros(3))['n']


def tilted(n, angle, rng):
    """Return unit vectors at exactly ``angle`` [rad] from each unit row of n, in random planes."""
    n = np.asarray(n, float)
    out = np.empty_like(n)
    for i, ni in enumerate(n):
        e = np.cross(ni, rng.normal(size=3))
        e /= np.linalg.norm(e)
        ang = angle[i] if np.ndim(angle) else angle
        out[i] = math.cos(ang) * ni + math.sin(ang) * e
    return out

"""
Drive model of the legs: motor, gear and ball screw behind each prismatic joint (issue 10).

Batched NumPy reference implementation; ``_kernel.py`` computes the same numbers in its leg loop
and is tested equal to this module. The paper stops at the actuator force ``Gamma_i`` (eq. 97) of
an ideal prismatic joint; this module maps it, with the leg motion, to the motor of leg i. All six
drives are identical. One formula per function; the derivation, a figure and a worked example are
in ``docs/drive.md``.

Symbols (per leg i, SI units). The motor symbols carry an ``_m`` in the code: the paper's
``theta_i^a`` is the leg length, and its ``omega``, ``alpha`` are platform velocities.

=====================  ===============================================  =====================
symbol (code)          meaning                                          unit
=====================  ===============================================  =====================
``r``                  transmission ratio, leg extension per motor     m/rad
                       radian, ``screw_lead / (2 pi gear_ratio)``
``s_m``                motor mounting sign, +1 or -1 (``motor_signs``)  -
``theta_0``            motor angle at ``l = zero_length``               rad
                       (``zero_offsets``)
``theta_m``            motor angle, ``theta_0`` at ``l = zero_length``  rad
``omega_m``            motor angular velocity                          rad/s
``alpha_m``            motor angular acceleration                      rad/s^2
``J_m``                drive inertia reflected to the motor            kg m^2
``F_load``             force the screw applies along the leg           N
``tau_m``              motor torque                                    N m
``i_m``                motor current                                   A
=====================  ===============================================  =====================

Signs: with ``s_m = +1`` (the default) a positive motor angle, velocity, torque or current extends
the leg, as a positive ``Gamma_i`` does; ``s_m = -1`` (a mirrored mounting, the other screw hand)
flips every motor quantity of that leg. The friction, efficiency and power-direction rules act on
the leg motion and do not depend on ``s_m``.

Shapes: per-leg quantities are ``(N, 6)``, batch first, legs 1..6; drive parameters are scalars,
``motor_signs`` and ``zero_offsets`` scalars or (6,) per leg.
Every function checks the shapes of its array arguments at entry and raises ValueError.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from stewart_dynamics.model.parameters import PlatformParameters

__all__ = [
    'transmission_ratio',
    'reflected_inertia',
    'motor_positions',
    'leg_lengths',
    'motor_velocities',
    'motor_accelerations',
    'stribeck_on',
    'stribeck_amplitude',
    'friction_forces',
    'load_forces',
    'motor_torques',
    'motor_currents',
    'DriveState',
    'drive_state',
]


def _legs(name: str, x: np.ndarray, like: np.ndarray | None = None) -> np.ndarray:
    """Check a per-leg array: (N, 6) float, and the shape of ``like`` if given."""
    x = np.asarray(x, dtype=float)
    if x.ndim != 2 or x.shape[1] != 6:
        raise ValueError(f'{name} must have shape (N, 6), got {x.shape}')
    if like is not None and x.shape != like.shape:
        raise ValueError(f'{name} must have shape {like.shape}, got {x.shape}')
    return x


def transmission_ratio(screw_lead: float, gear_ratio: float) -> float:
    """
    Transmission ratio ``r = screw_lead / (2 pi gear_ratio)`` [m/rad].

    ``screw_lead`` [m per screw revolution] and ``gear_ratio`` [motor revolutions per screw
    revolution] are both > 0. The leg extends by ``r`` per radian of the motor:
    ``dl = r dtheta_m``.
    """
    return screw_lead / (2.0 * math.pi * gear_ratio)


def reflected_inertia(rotor_inertia: float, screw_inertia: float, gear_ratio: float) -> float:
    """
    Drive inertia at the motor, ``J_m = rotor_inertia + screw_inertia / gear_ratio^2`` [kg m^2].

    The screw turns ``1 / gear_ratio`` times as fast as the motor, so its kinetic energy
    ``screw_inertia (omega_m / gear_ratio)^2 / 2`` is that of an inertia
    ``screw_inertia / gear_ratio^2`` on the motor shaft. Seen from the leg, ``J_m`` is a mass
    ``J_m / r^2`` [kg] (158 kg for the default rotor alone).
    """
    return rotor_inertia + screw_inertia / (gear_ratio * gear_ratio)


def motor_positions(
    lengths: np.ndarray, zero_length: float, r: float, signs=1.0, zero_offsets=0.0
) -> np.ndarray:
    """
    Motor angles ``theta_m = s_m (l - zero_length) / r + theta_0`` (N, 6) [rad], lengths [m].

    ``zero_length`` [m] is the leg length at motor angle ``theta_0 = zero_offsets`` [rad] (scalar
    or (6,)); ``r`` [m/rad] from :func:`transmission_ratio`; ``signs`` ``s_m`` +1 or -1 (scalar or
    (6,)).
    """
    lengths = _legs('lengths', lengths)
    return signs * ((lengths - zero_length) / r) + zero_offsets


def leg_lengths(params: PlatformParameters, theta_m: np.ndarray) -> np.ndarray:
    """
    Leg lengths ``l = zero_length + r s_m (theta_m - theta_0)`` (N, 6) [m] from motor angles [rad].

    The inverse of :func:`motor_positions` with the ``actuator.*`` parameters of ``params``
    (``s_m = 1 / s_m`` for signs of +1 or -1).
    """
    theta_m = _legs('theta_m', theta_m)
    p = params
    r = transmission_ratio(p.actuator_screw_lead, p.actuator_gear_ratio)
    unsigned = p.actuator_motor_signs * (theta_m - p.actuator_zero_offsets)
    return p.actuator_zero_length + r * unsigned


def motor_velocities(rates: np.ndarray, r: float, signs=1.0) -> np.ndarray:
    """Motor angular velocities ``omega_m = s_m (dl/dt) / r`` (N, 6) [rad/s], rates [m/s]."""
    rates = _legs('rates', rates)
    return signs * (rates / r)


def motor_accelerations(accelerations: np.ndarray, r: float, signs=1.0) -> np.ndarray:
    """Motor angular accelerations ``alpha_m = s_m (d2l/dt2) / r`` (N, 6) [rad/s^2], [m/s^2]."""
    accelerations = _legs('accelerations', accelerations)
    return signs * (accelerations / r)


def stribeck_on(static_friction: float) -> bool:
    """Return whether the Stribeck term is on: ``static_friction`` F_s [N at the leg] set (> 0)."""
    return static_friction != 0.0


def stribeck_amplitude(static_friction: float, coulomb_friction: float) -> float:
    """
    Stribeck amplitude ``F_s - F_c`` [N at the leg]; 0 when ``static_friction`` is 0 (off).

    ``static_friction`` F_s and ``coulomb_friction`` F_c [N] are the ``actuator.*`` parameters;
    the loader guarantees ``F_s >= F_c`` when ``F_s`` is set (:func:`stribeck_on`).
    """
    return static_friction - coulomb_friction if stribeck_on(static_friction) else 0.0


def friction_forces(
    rates: np.ndarray,
    viscous_friction: float,
    coulomb_friction: float,
    coulomb_velocity: float,
    stribeck_amplitude: float = 0.0,
    stribeck_velocity: float = 1.0,
) -> np.ndarray:
    """
    Leg friction ``b v + (F_c + (F_s - F_c) exp(-(v / v_s)^2)) tanh(v / v_c)`` (N, 6) [N].

    ``rates`` v = dl/dt (N, 6) [m/s]; ``b = viscous_friction`` [N s/m], ``F_c =
    coulomb_friction`` [N], ``v_c = coulomb_velocity`` [m/s] > 0, ``stribeck_amplitude`` F_s -
    F_c [N] from :func:`stribeck_amplitude` (0: no Stribeck term) and ``stribeck_velocity`` v_s
    [m/s] > 0, all referred to the leg. The Stribeck excess is smoothed through zero by the same
    ``tanh(v / v_c)`` as the Coulomb term, so the friction is 0 at rest, odd in v, and linear in
    ``b``, ``F_c`` and ``F_s - F_c`` (regressor columns) at given ``v_c`` and ``v_s``.
    """
    dry = coulomb_friction
    if stribeck_amplitude != 0.0:
        dry = dry + stribeck_amplitude * np.exp(-np.square(rates / stribeck_velocity))
    return viscous_friction * rates + dry * np.tanh(rates / coulomb_velocity)


def load_forces(
    forces: np.ndarray,
    rates: np.ndarray,
    viscous_friction: float,
    coulomb_friction: float,
    coulomb_velocity: float,
    stribeck_amplitude: float = 0.0,
    stribeck_velocity: float = 1.0,
) -> np.ndarray:
    """
    Screw force ``F_load = Gamma + F_f(dl/dt)`` (N, 6) [N], ``F_f`` of :func:`friction_forces`.

    ``forces`` (N, 6) are the rigid-body actuator forces ``Gamma_i`` of eq. (97) [N], ``rates``
    (N, 6) the leg rates [m/s]; the friction parameters, referred to the leg, are those of
    :func:`friction_forces` (without ``stribeck_amplitude`` the law is ``b dl/dt + F_c
    tanh((dl/dt) / v_c)``). The friction opposes the leg motion, so the screw must push
    ``Gamma`` plus the friction. ``tanh`` smooths the dry friction over ``|dl/dt| ~ v_c``; it is
    0 at rest.
    """
    forces = _legs('forces', forces)
    rates = _legs('rates', rates, forces)
    return forces + friction_forces(
        rates, viscous_friction, coulomb_friction, coulomb_velocity,
        stribeck_amplitude, stribeck_velocity,
    )


def motor_torques(
    alpha_m: np.ndarray,
    J_m: float,
    r: float,
    F_load: np.ndarray,
    rates: np.ndarray,
    efficiency: float,
    signs=1.0,
) -> np.ndarray:
    """
    Motor torques ``tau_m = J_m alpha_m + s_m r F_load / eta`` or ``... s_m r F_load eta`` [N m].

    ``alpha_m`` (N, 6) [rad/s^2] from :func:`motor_accelerations` (with the same ``signs``),
    ``J_m`` [kg m^2] from :func:`reflected_inertia`, ``r`` [m/rad], ``F_load`` (N, 6) [N] from
    :func:`load_forces`, ``rates`` (N, 6) [m/s], ``eta = efficiency`` in (0, 1], ``signs`` ``s_m``
    +1 or -1 (scalar or (6,)). Where ``F_load dl/dt >= 0`` the motor
    drives the load and the losses add to its torque (``/ eta``); elsewhere the load back-drives
    the motor and the losses relieve it (``* eta``). At ``dl/dt = 0`` (holding) the driving form
    is used; the torque therefore jumps by ``r F_load (1/eta - eta)`` when ``dl/dt`` changes sign
    under load. Returns (N, 6).
    """
    alpha_m = _legs('alpha_m', alpha_m)
    F_load = _legs('F_load', F_load, alpha_m)
    rates = _legs('rates', rates, alpha_m)
    drives = F_load * rates >= 0.0
    screw = np.where(drives, r * F_load / efficiency, r * F_load * efficiency)
    return J_m * alpha_m + signs * screw


def motor_currents(tau_m: np.ndarray, torque_constant: float) -> np.ndarray:
    """Motor currents ``i_m = tau_m / K_t`` (N, 6) [A] from torques [N m], ``K_t`` [N m/A] > 0."""
    tau_m = _legs('tau_m', tau_m)
    return tau_m / torque_constant


@dataclass(frozen=True)
class DriveState:
    """
    Drive quantities of the six legs, each (N, 6), SI units (see the module docstring).

    ``positions`` theta_m [rad], ``velocities`` omega_m [rad/s], ``accelerations`` alpha_m
    [rad/s^2], ``load_forces`` F_load [N], ``torques`` tau_m [N m], ``currents`` i_m [A].
    """

    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    load_forces: np.ndarray
    torques: np.ndarray
    currents: np.ndarray


def drive_state(
    params: PlatformParameters,
    lengths: np.ndarray,
    rates: np.ndarray,
    accelerations: np.ndarray,
    forces: np.ndarray,
) -> DriveState:
    """
    Apply the drive model to the leg motion and the actuator forces ``Gamma`` of eq. (97).

    ``lengths`` [m], ``rates`` [m/s], ``accelerations`` [m/s^2] and ``forces`` [N] are (N, 6),
    legs 1..6; ``params`` supplies the ``actuator.*`` parameters (with the per-motor signs and zero
    offsets). Chains
    :func:`transmission_ratio`, :func:`reflected_inertia`, :func:`motor_positions`,
    :func:`motor_velocities`, :func:`motor_accelerations`, :func:`load_forces`,
    :func:`motor_torques` and :func:`motor_currents`.
    """
    lengths = _legs('lengths', lengths)
    for name, x in (('rates', rates), ('accelerations', accelerations), ('forces', forces)):
        _legs(name, x, lengths)
    p = params
    r = transmission_ratio(p.actuator_screw_lead, p.actuator_gear_ratio)
    J_m = reflected_inertia(
        p.actuator_rotor_inertia, p.actuator_screw_inertia, p.actuator_gear_ratio
    )
    s_m = p.actuator_motor_signs
    alpha_m = motor_accelerations(accelerations, r, s_m)
    F_load = load_forces(
        forces,
        rates,
        p.actuator_viscous_friction,
        p.actuator_coulomb_friction,
        p.actuator_coulomb_velocity,
        stribeck_amplitude(p.actuator_static_friction, p.actuator_coulomb_friction),
        p.actuator_stribeck_velocity,
    )
    tau_m = motor_torques(alpha_m, J_m, r, F_load, rates, p.actuator_efficiency, s_m)
    return DriveState(
        positions=motor_positions(
            lengths, p.actuator_zero_length, r, s_m, p.actuator_zero_offsets
        ),
        velocities=motor_velocities(rates, r, s_m),
        accelerations=alpha_m,
        load_forces=F_load,
        torques=tau_m,
        currents=motor_currents(tau_m, p.actuator_torque_constant),
    )

"""
The servo drives in the loop: cyclic synchronous position (CSP) mode with a torque offset.

Per motor, what a servo drive (CiA 402 CSP, the target position, velocity offset and torque
offset written each cycle) does with the model's ``motors/feedforward``:

    tau = tau_ff + kp (theta_ref - theta) + kd (omega_ref - omega)                [N m]

``theta_ref``, ``omega_ref``, ``tau_ff`` are the model's ``motor_positions``,
``motor_velocities``, ``motor_torques`` of the setpoint; ``theta``, ``omega`` the drive's
measured motor angle and speed (encoder) at the same instant. The torque is computed once per
setpoint and held until the next one (zero-order hold at the setpoint rate). Without feedforward,
``tau_ff = 0``. Gains are at the motor: ``kp`` [N m/rad], ``kd`` [N m s/rad]. An optional
``torque_limit`` [N m] saturates the command, as a drive's peak torque does.

Shapes: per-motor quantities are (6,) (one cycle) or (N, 6) (batch first, legs next).
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from stewart_dynamics.model.parameters import PlatformParameters
from stewart_dynamics.simulation.plant import reflected_inertia, transmission_ratio

__all__ = [
    'DEFAULT_BANDWIDTH_HZ',
    'DEFAULT_DAMPING_RATIO',
    'ServoGains',
    'servo_torque',
    'load_inertia_at_motor',
    'default_gains',
    'resolve_gains',
    'CspServo',
]

#: Closed-loop bandwidth of the default gains [Hz]: a stiff but ordinary position loop.
DEFAULT_BANDWIDTH_HZ = 20.0
#: Damping ratio of the default gains [-]: critically damped.
DEFAULT_DAMPING_RATIO = 1.0


def _per_motor(name: str, value) -> np.ndarray:
    try:
        a = np.broadcast_to(np.asarray(value, dtype=float), (6,)).copy()
    except (TypeError, ValueError):
        raise ValueError(f'{name} must be one number or six, got {value!r}') from None
    if not (np.isfinite(a).all() and (a >= 0).all()):
        raise ValueError(f'{name} must be finite and >= 0, got {value!r}')
    return a


@dataclass(frozen=True)
class ServoGains:
    """
    Position-loop gains of the six drives, at the motor: ``kp`` [N m/rad], ``kd`` [N m s/rad].

    Each is a scalar (the same for all motors) or six values; both must be finite and >= 0 (the
    constructor raises ValueError). :attr:`kp_array`, :attr:`kd_array` are the (6,) arrays.
    """

    kp: float | tuple = 0.0
    kd: float | tuple = 0.0

    def __post_init__(self) -> None:
        for name in ('kp', 'kd'):
            value = getattr(self, name)
            _per_motor(name, value)
            # canonical form: a float, or a tuple of six floats (hashable, comparable)
            canonical = (
                float(value) if np.ndim(value) == 0 else tuple(float(v) for v in value)
            )
            object.__setattr__(self, name, canonical)

    @property
    def kp_array(self) -> np.ndarray:
        """Return kp as a (6,) array [N m/rad]."""
        return _per_motor('kp', self.kp)

    @property
    def kd_array(self) -> np.ndarray:
        """Return kd as a (6,) array [N m s/rad]."""
        return _per_motor('kd', self.kd)


def servo_torque(theta_ref, omega_ref, tau_ff, theta, omega, kp, kd, torque_limit=None):
    """
    Return ``tau = tau_ff + kp (theta_ref - theta) + kd (omega_ref - omega)`` [N m].

    Arguments broadcast against each other ((6,) or (N, 6)); angles [rad], speeds [rad/s],
    torques [N m], ``kp`` [N m/rad], ``kd`` [N m s/rad]. With ``torque_limit`` [N m] the result
    is clipped to ``[-torque_limit, torque_limit]``.
    """
    tau = (
        np.asarray(tau_ff, dtype=float)
        + kp * (np.asarray(theta_ref) - np.asarray(theta))
        + kd * (np.asarray(omega_ref) - np.asarray(omega))
    )
    if torque_limit is not None:
        tau = np.clip(tau, -torque_limit, torque_limit)
    return tau


def load_inertia_at_motor(params: PlatformParameters) -> float:
    """
    Return the inertia one motor accelerates, ``J = J_m + r^2 (m_piston + m_platform / 6)``.

    [kg m^2]. ``J_m = rotor_inertia + screw_inertia / gear_ratio^2`` is the drive's own inertia,
    ``r = screw_lead / (2 pi gear_ratio)`` [m/rad]; the piston and a sixth of the platform are the
    load the leg moves (a rough share: the platform's inertia couples the legs).
    """
    r = transmission_ratio(params)
    J_m = reflected_inertia(params)
    return J_m + r**2 * (params.piston_mass + params.platform_mass / 6.0)


def default_gains(
    params: PlatformParameters,
    bandwidth_hz: float = DEFAULT_BANDWIDTH_HZ,
    damping_ratio: float = DEFAULT_DAMPING_RATIO,
) -> ServoGains:
    """
    Return PD gains that place the position loop at ``bandwidth_hz`` with ``damping_ratio``.

    With ``J`` = :func:`load_inertia_at_motor` and ``w = 2 pi bandwidth_hz``, the loop
    ``J theta'' = kp (theta_ref - theta) + kd (omega_ref - omega)`` has the natural frequency
    ``w`` and damping ``zeta`` for ``kp = J w^2`` [N m/rad] and ``kd = 2 zeta J w`` [N m s/rad].
    Default drive: ``J = 1.0595e-4 kg m^2``, 20 Hz, ``zeta = 1``: ``kp = 1.673 N m/rad``,
    ``kd = 0.02663 N m s/rad`` (at the leg: ``kp / r^2 = 2.64e6 N/m``).
    """
    if not (math.isfinite(bandwidth_hz) and bandwidth_hz > 0):
        raise ValueError(f'bandwidth_hz must be > 0, got {bandwidth_hz!r}')
    if not (math.isfinite(damping_ratio) and damping_ratio >= 0):
        raise ValueError(f'damping_ratio must be >= 0, got {damping_ratio!r}')
    J = load_inertia_at_motor(params)
    w = 2.0 * math.pi * bandwidth_hz
    return ServoGains(kp=J * w * w, kd=2.0 * damping_ratio * J * w)


def resolve_gains(params: PlatformParameters, kp=None, kd=None) -> ServoGains:
    """
    Return ``kp`` [N m/rad] and ``kd`` [N m s/rad] as given, a missing one from ``params``.

    The missing gain is that of :func:`default_gains` of ``params``: pass the MODEL's, as a
    drive is tuned on the model, not on the machine.
    """
    defaults = default_gains(params)
    return ServoGains(kp=defaults.kp if kp is None else kp, kd=defaults.kd if kd is None else kd)


class CspServo:
    """
    Six CSP drives with torque offset: the law of :func:`servo_torque` and a zero-order hold.

    :meth:`update` is called once per setpoint with the references and the measured state; it
    computes the torque and holds it (:attr:`torque`) until the next call. ``feedforward=False``
    drops ``tau_ff`` (PD alone).
    """

    def __init__(self, gains: ServoGains, feedforward: bool = True, torque_limit=None):
        self.gains = gains
        self.kp = gains.kp_array
        self.kd = gains.kd_array
        self.feedforward = bool(feedforward)
        if torque_limit is not None and not (math.isfinite(torque_limit) and torque_limit > 0):
            raise ValueError(f'torque_limit must be > 0, got {torque_limit!r}')
        self.torque_limit = torque_limit
        self.torque = np.zeros(6)

    def update(self, theta_ref, omega_ref, tau_ff, theta, omega) -> np.ndarray:
        """Compute, hold and return the six motor torques (6,) [N m] of one control cycle."""
        self.torque = servo_torque(
            theta_ref,
            omega_ref,
            tau_ff if self.feedforward else 0.0,
            theta,
            omega,
            self.kp,
            self.kd,
            self.torque_limit,
        )
        return self.torque

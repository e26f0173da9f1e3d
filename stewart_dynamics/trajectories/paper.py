"""
The paper's section 8 setpoint stream, as a setpoint batch (pure NumPy).

:func:`paper_trajectory` returns a
:class:`~stewart_dynamics.feedforward.setpoints.SetpointBatch`: one setpoint per integer-nanosecond
stamp, stamps strictly increasing, everything in the base frame ``R_b`` (header frame id
``frame_id``), SI units.

Paper trajectory (section 8 of Fried, Djouani, Borojeni, Iqbal). The paper states the constant
orientation (alpha = 15 deg, beta = 10 deg, gamma = 5 deg, ``R = Rx(alpha) Ry(beta) Rz(gamma)``)
and the home pose ``p_C = [0, 0, 0.78] m`` but gives no numbers for the Cartesian motion, so this
module chooses one (documented in docs/tools.md):

    tau = t / T in [0, 1],   s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5   (quintic, "minimum jerk")
    theta(t) = 2 pi s(t / T)                                          (one loop, rad)
    x = p_C,x + a_x sin(theta)
    y = p_C,y + a_y sin(2 theta)
    z = p_C,z + a_z (1 - cos(theta)) / 2

a figure-of-eight in x-y that rises by ``a_z`` half way, with ``a = (0.04, 0.03, 0.02) m`` by
default. The path is closed, starts and stops at the home pose; since ``dtheta/dt`` and
``d2theta/dt2`` vanish at t = 0 and t = T, velocity and acceleration are exactly zero at both ends.
Velocity and acceleration are the analytic chain-rule derivatives (``p' = p_theta theta'``, ``p'' =
p_thetatheta theta'^2 + p_theta theta''``), mutually consistent to rounding. The orientation is
constant: zero angular velocity and acceleration.
"""

from __future__ import annotations

import math
from typing import Iterator, Optional, Sequence, Tuple

import numpy as np

from stewart_dynamics.feedforward.setpoints import SetpointBatch
from stewart_dynamics.feedforward.stamps import NS_PER_S
from stewart_dynamics.model.kinematics import bryan_quaternions

__all__ = [
    'HOME_POSITION',
    'PAPER_ANGLES_DEG',
    'DEFAULT_AMPLITUDE',
    'DEFAULT_RATE_HZ',
    'DEFAULT_DURATION_S',
    'DEFAULT_START_NS',
    'DEFAULT_FRAME_ID',
    'quintic',
    'step_count',
    'paper_trajectory',
    'paper_trajectory_blocks',
]

#: Home position p_C of the platform origin C in R_b [m] (paper section 8).
HOME_POSITION = (0.0, 0.0, 0.78)
#: Constant orientation of the paper: alpha, beta, gamma [deg], R = Rx(alpha) Ry(beta) Rz(gamma).
PAPER_ANGLES_DEG = (15.0, 10.0, 5.0)
#: Amplitudes (a_x, a_y, a_z) of the figure-of-eight [m].
DEFAULT_AMPLITUDE = (0.04, 0.03, 0.02)
#: Setpoint rate [Hz] and duration [s] of the default stream (4001 setpoints).
DEFAULT_RATE_HZ = 1000.0
DEFAULT_DURATION_S = 4.0
#: First stamp of generated streams [ns since the epoch]: fixed, so that generated bags are
#: reproducible (2023-11-14T22:13:20Z; any non-zero stamp would do).
DEFAULT_START_NS = 1_700_000_000 * NS_PER_S
#: Header frame id of generated setpoints (the default ``base_frame``).
DEFAULT_FRAME_ID = 'stewart_base'


def quintic(tau: np.ndarray) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    Return s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 (quintic time scaling), s' and s''.

    s(0) = 0, s(1) = 1, s' = s'' = 0 at both ends. ``tau`` is clipped to [0, 1].
    """
    t = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    s = t**3 * (10.0 - 15.0 * t + 6.0 * t * t)
    ds = 30.0 * t**2 * (1.0 - t) ** 2
    dds = 60.0 * t * (1.0 - t) * (1.0 - 2.0 * t)
    return s, ds, dds


def step_count(rate_hz: float, duration_s: float) -> int:
    """
    Return the number of sample intervals of ``duration_s`` [s] at ``rate_hz`` [Hz] (at least 1).

    Raises ValueError unless both are positive finite numbers and give two setpoints or more.
    """
    for name, v in (('rate_hz', rate_hz), ('duration_s', duration_s)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f'{name} must be a positive finite number, got {v!r}')
    n_steps = int(round(duration_s * rate_hz))
    if n_steps < 1:
        raise ValueError(f'duration {duration_s} s at {rate_hz} Hz gives fewer than two setpoints')
    return n_steps


def paper_trajectory(
    rate_hz: float = DEFAULT_RATE_HZ,
    duration_s: float = DEFAULT_DURATION_S,
    *,
    amplitude: Sequence[float] = DEFAULT_AMPLITUDE,
    home: Sequence[float] = HOME_POSITION,
    angles_deg: Sequence[float] = PAPER_ANGLES_DEG,
    start_ns: int = DEFAULT_START_NS,
    frame_id: str = DEFAULT_FRAME_ID,
) -> SetpointBatch:
    """
    Return the section 8 setpoint stream (module docstring) at ``rate_hz`` for ``duration_s``.

    Setpoint k has stamp ``start_ns + round(k * 1e9 / rate_hz)`` for k = 0..K with K =
    round(duration_s * rate_hz): both ends (t = 0 and t = duration_s, rest at the home pose) are
    included. Positions in R_b [m], velocities [m/s], accelerations [m/s^2]; the orientation is the
    constant ``Rx Ry Rz`` of ``angles_deg``; header frame id ``frame_id``. Raises ValueError for a
    non-positive or non-finite rate or duration, or fewer than two samples.
    """
    (batch,) = paper_trajectory_blocks(
        rate_hz,
        duration_s,
        block=None,
        amplitude=amplitude,
        home=home,
        angles_deg=angles_deg,
        start_ns=start_ns,
        frame_id=frame_id,
    )
    return batch


def paper_trajectory_blocks(
    rate_hz: float = DEFAULT_RATE_HZ,
    duration_s: float = DEFAULT_DURATION_S,
    *,
    block: Optional[int] = 10_000,
    amplitude: Sequence[float] = DEFAULT_AMPLITUDE,
    home: Sequence[float] = HOME_POSITION,
    angles_deg: Sequence[float] = PAPER_ANGLES_DEG,
    start_ns: int = DEFAULT_START_NS,
    frame_id: str = DEFAULT_FRAME_ID,
) -> Iterator[SetpointBatch]:
    """
    Yield :func:`paper_trajectory` in consecutive blocks of ``block`` setpoints (None: one block).

    Every number is computed from its own sample index, so the blocks joined are the whole stream
    bit for bit; memory is one block whatever the duration. The arguments are checked before the
    first block.
    """
    n_steps = step_count(rate_hz, duration_s)
    if not isinstance(start_ns, (int, np.integer)) or start_ns < 0:
        raise ValueError('start_ns must be a non-negative integer [ns]')
    return _blocks(
        rate_hz, n_steps, block or n_steps + 1, amplitude, home, angles_deg, start_ns, frame_id
    )


def _blocks(
    rate_hz: float,
    n_steps: int,
    block: int,
    amplitude: Sequence[float],
    home: Sequence[float],
    angles_deg: Sequence[float],
    start_ns: int,
    frame_id: str,
) -> Iterator[SetpointBatch]:
    q = bryan_quaternions(*(math.radians(a) for a in angles_deg))
    for first in range(0, n_steps + 1, block):
        k = np.arange(first, min(first + block, n_steps + 1), dtype=np.int64)
        yield _samples(k, rate_hz, n_steps, amplitude, home, q, start_ns, frame_id)


def _samples(
    k: np.ndarray,
    rate_hz: float,
    n_steps: int,
    amplitude: Sequence[float],
    home: Sequence[float],
    q: np.ndarray,
    start_ns: int,
    frame_id: str,
) -> SetpointBatch:
    """Return the samples ``k`` (indices 0..n_steps) of the stream (module docstring)."""
    offsets = np.rint(k * (1e9 / rate_hz)).astype(np.int64)
    stamps = np.int64(start_ns) + offsets
    T = n_steps / rate_hz  # the exact span of the samples [s]
    t = offsets.astype(float) / NS_PER_S

    s, ds, dds = quintic(t / T)
    theta = 2.0 * math.pi * s
    dtheta = 2.0 * math.pi * ds / T
    ddtheta = 2.0 * math.pi * dds / (T * T)

    ax, ay, az = (float(a) for a in amplitude)
    sn, cs = np.sin(theta), np.cos(theta)
    # path p(theta) - home and its theta-derivatives
    sn2, cs2 = np.sin(2.0 * theta), np.cos(2.0 * theta)
    p = np.stack([ax * sn, ay * sn2, az * (1.0 - cs) / 2.0], axis=1)
    p1 = np.stack([ax * cs, 2.0 * ay * cs2, az * sn / 2.0], axis=1)
    p2 = np.stack([-ax * sn, -4.0 * ay * sn2, az * cs / 2.0], axis=1)

    position = np.asarray(home, dtype=float)[None, :] + p
    velocity = p1 * dtheta[:, None]
    acceleration = p2 * (dtheta**2)[:, None] + p1 * ddtheta[:, None]
    n = len(stamps)
    zeros = np.zeros((n, 3))
    return SetpointBatch.from_vectors(
        stamps,
        position,
        np.tile(q, (n, 1)),
        velocity,
        zeros,
        acceleration,
        zeros,
        frame_id=frame_id,
    )

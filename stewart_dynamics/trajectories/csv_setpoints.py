"""
Setpoints from a CSV file of time and pose, with twist and acceleration given or derived.

The file has a header row naming its columns (any order, extra columns ignored), one setpoint per
row, SI units, everything in the base frame R_b:

* ``t`` time [s], strictly increasing;
* ``x, y, z`` the position of C [m];
* the orientation of R_p: either ``qx, qy, qz, qw`` (a quaternion, normalised here) or
  ``alpha, beta, gamma`` (the paper's Bryan angles of eq. 1, R = Rx Ry Rz [rad]);
* optional ``vx, vy, vz`` (v_C [m/s]) and ``wx, wy, wz`` (omega [rad/s]), then optional
  ``ax, ay, az`` (a_C [m/s^2]) and ``dwx, dwy, dwz`` (alpha [rad/s^2]): a group given is used, a
  group missing is derived from the one before it by second-order finite differences
  (``numpy.gradient`` on the times): v from x, a from v; omega from the quaternions,
  ``omega = 2 vec(dq/dt q^*)`` in R_b, and alpha from omega.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Dict, Sequence

import numpy as np

from stewart_dynamics.feedforward.setpoints import SetpointBatch
from stewart_dynamics.model.forward_kinematics import quaternion_multiply
from stewart_dynamics.model.kinematics import bryan_quaternions, normalize_quaternions

__all__ = ['read_csv_setpoints', 'derived_angular_velocity']

_GROUPS = (
    ('vx', 'vy', 'vz'),
    ('wx', 'wy', 'wz'),
    ('ax', 'ay', 'az'),
    ('dwx', 'dwy', 'dwz'),
)


def derived_angular_velocity(t: np.ndarray, q: np.ndarray) -> np.ndarray:
    """
    Return omega (N, 3) [rad/s] in R_b of unit quaternions ``q`` (N, 4) sampled at ``t`` (N,).

    ``omega = 2 vec(dq/dt q^*)``, dq/dt by second-order finite differences after making the
    signs of consecutive quaternions continuous (q and -q are the same rotation).
    """
    q = np.array(q, dtype=float)
    for k in range(1, len(q)):
        if np.dot(q[k], q[k - 1]) < 0.0:
            q[k] = -q[k]
    dq = np.gradient(q, t, axis=0)
    conj = q * np.array([-1.0, -1.0, -1.0, 1.0])
    return 2.0 * quaternion_multiply(dq, conj)[:, :3]


def read_csv_setpoints(
    path: Path, start_ns: int, frame_id: str = '', time_offset: bool = True
) -> SetpointBatch:
    """
    Read the CSV ``path`` (module docstring) as a :class:`SetpointBatch`.

    Stamps are ``start_ns + round((t - t_0) 1e9)`` [ns] (``time_offset``; else ``t`` is taken as
    seconds since ``start_ns``). Raises ValueError naming the file and the problem: a missing
    column, a non-number, fewer than 3 rows, times not strictly increasing.
    """
    path = Path(path)
    try:
        with path.open(newline='') as f:
            rows = list(csv.reader(f))
    except OSError as exc:
        raise ValueError(f'{path}: {exc.strerror}') from None
    if len(rows) < 4:
        raise ValueError(f'{path}: a header row and at least 3 setpoints are needed')
    header = [h.strip() for h in rows[0]]
    index = {name: i for i, name in enumerate(header)}
    try:
        data = np.array([[float(v) for v in r] for r in rows[1:] if r], dtype=float)
    except ValueError as exc:
        raise ValueError(f'{path}: {exc}') from None
    if data.ndim != 2 or data.shape[1] != len(header):
        raise ValueError(f'{path}: every row must have {len(header)} values, as the header')
    if not np.isfinite(data).all():
        raise ValueError(f'{path}: a value is not finite')

    def cols(names: Sequence[str]) -> np.ndarray:
        missing = [n for n in names if n not in index]
        if missing:
            raise ValueError(f'{path}: missing column(s) {", ".join(missing)}')
        return data[:, [index[n] for n in names]]

    t = cols(['t'])[:, 0]
    if not (np.diff(t) > 0).all():
        raise ValueError(f'{path}: the times t must be strictly increasing')
    position = cols(['x', 'y', 'z'])
    if all(n in index for n in ('qx', 'qy', 'qz', 'qw')):
        q = normalize_quaternions(cols(['qx', 'qy', 'qz', 'qw']))
    elif all(n in index for n in ('alpha', 'beta', 'gamma')):
        q = bryan_quaternions(*cols(['alpha', 'beta', 'gamma']).T)
    else:
        raise ValueError(f'{path}: an orientation is needed: qx, qy, qz, qw or alpha, beta, gamma')
    given: Dict[str, np.ndarray] = {
        g[0]: cols(g) for g in _GROUPS if all(n in index for n in g)
    }
    v = given['vx'] if 'vx' in given else np.gradient(position, t, axis=0)
    w = given['wx'] if 'wx' in given else derived_angular_velocity(t, q)
    a = given['ax'] if 'ax' in given else np.gradient(v, t, axis=0)
    dw = given['dwx'] if 'dwx' in given else np.gradient(w, t, axis=0)
    offsets = np.rint(((t - t[0]) if time_offset else t) * 1e9).astype(np.int64)
    return SetpointBatch.from_vectors(np.int64(start_ns) + offsets, position, q, v, w, a, dw,
                                      frame_id=frame_id)

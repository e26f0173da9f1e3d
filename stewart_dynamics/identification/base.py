"""
The base parameters of a stacked regressor: rank, representatives, what they absorb.

Step 5 of :mod:`stewart_dynamics.identification`: QR with column pivoting of the
column-scaled regressor (SI parameters, per motor or leg rows), the structural base parameters of
the model and the condition number of the regressor at a state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg

from stewart_dynamics.model import drive, regressor
from stewart_dynamics.model.forward_kinematics import (
    quaternion_multiply,
    rotation_vector_to_quaternion,
)
from stewart_dynamics.model.parameters import PlatformParameters

__all__ = [
    'BASE_RANK_TOL',
    'BaseParameters',
    'base_parameters',
    'structural_base_parameters',
    'regressor_condition',
]

#: Rank tolerance of the base parameters on ``|R_kk| / |R_00|`` of the column-equilibrated
#: regressor: structural dependencies give round-off (~1e-15), anything the motion excites at
#: all is far above.
BASE_RANK_TOL = 1e-8


@dataclass(frozen=True)
class BaseParameters:
    """
    The base parameters of a stacked regressor: the combinations of ``phi`` it determines.

    ``names`` (P,) the parameter names; ``independent`` (r,) the indices of the base parameters'
    representatives (the first independent columns in parameter order), ``dependent`` (P - r,)
    the others; ``beta`` (r, P - r) with ``Y[:, dependent] = Y[:, independent] beta``, so
    ``Y phi = Y[:, independent] phi_b`` with ``phi_b = phi[independent] + beta phi[dependent]``;
    ``labels`` (r,) each base parameter written out, e.g. ``platform.m + 6 piston.M``;
    ``rank`` r; ``tolerance`` the rank tolerance on ``|R_kk| / |R_00|``; ``r_diagonal`` (P,) those
    ratios in pivot order, ``pivots`` (P,) the pivot order; ``condition`` the 2-norm condition
    number of the column-equilibrated base regressor; ``column_norms`` (P,) the norms used.
    """

    names: tuple
    independent: np.ndarray
    dependent: np.ndarray
    beta: np.ndarray
    labels: tuple
    rank: int
    tolerance: float
    r_diagonal: np.ndarray
    pivots: np.ndarray
    condition: float
    column_norms: np.ndarray

    def base_vector(self, phi: np.ndarray) -> np.ndarray:
        """Return ``phi_b = phi[independent] + beta phi[dependent]`` (r,) from ``phi`` (P,)."""
        phi = np.asarray(phi, dtype=float)
        return phi[self.independent] + self.beta @ phi[self.dependent]

    def full_vector(self, phi_b: np.ndarray, phi_ref: np.ndarray) -> np.ndarray:
        """Return a ``phi`` (P,) of base parameters ``phi_b``, dependent ones from ``phi_ref``."""
        phi = np.array(phi_ref, dtype=float)
        phi[self.independent] = np.asarray(phi_b) - self.beta @ phi[self.dependent]
        return phi


def _label(names, i, dep, coeffs) -> str:
    text = names[i]
    for d, c in zip(dep, coeffs):
        if c == 0.0:
            continue
        sign = '-' if c < 0 else '+'
        mag = f'{abs(c):.6g}'
        text += f' {sign} {names[d]}' if mag == '1' else f' {sign} {mag} {names[d]}'
    return text


def base_parameters(Y, names, scales=None, tol: float = BASE_RANK_TOL) -> BaseParameters:
    """
    Find the base parameters of a stacked regressor ``Y`` (M, P) by QR with column pivoting.

    The units of the parameters differ, so the columns are scaled first: by ``scales`` (P,) when
    given, the plausible size of each parameter (:func:`~stewart_dynamics.model.regressor.
    parameter_scales`), which makes each column the output change of a plausible parameter
    change, so that a column the motion leaves at round-off or noise level stays small; else by
    the inverse of the column norms (equilibration). The pivoted QR ``Y_s Pi = Q R`` gives the
    rank r (``|R_kk| > tol |R_00|``). Since ``Y_s`` and ``C = R Pi^t`` have the same column
    dependencies, the representatives are chosen on the small ``C``: the first columns in
    parameter order that raise the rank; ``beta`` solves ``C_I beta_s = C_D`` and is scaled back
    (entries below 1e-9 of the scaled problem are zeros of round-off and set to 0). ``condition``
    is that of the equilibrated representative columns. ``names`` (P,) label the columns.
    """
    Y = np.asarray(Y, dtype=float)
    if Y.ndim != 2 or Y.shape[1] != len(names):
        raise ValueError(f'Y must have shape (M, {len(names)}), got {Y.shape}')
    P = Y.shape[1]
    norms = np.linalg.norm(Y, axis=0)
    if scales is None:
        w = 1.0 / np.where(norms > 0, norms, 1.0)
    else:
        w = np.asarray(scales, dtype=float)
        if w.shape != (P,) or not (w > 0).all():
            raise ValueError(f'scales must be {P} positive numbers')
    _, R, piv = linalg.qr(Y * w, mode='economic', pivoting=True)
    d = np.abs(np.diag(R))
    ratio = d / d[0] if d[0] > 0 else d
    rank = int(np.sum(ratio > tol))
    C = np.zeros((R.shape[0], P))
    C[:, piv] = R
    selected: list[int] = []
    for k in range(P):
        if len(selected) == rank:
            break
        trial = selected + [k]
        r_k = linalg.qr(C[:, trial], mode='r')[0]
        if np.abs(np.diag(r_k)).min() > tol * d[0]:
            selected = trial
    rank = len(selected)
    independent = np.array(selected, dtype=int)
    dependent = np.array([k for k in range(P) if k not in selected], dtype=int)
    if dependent.size:
        beta_s = np.linalg.lstsq(C[:, independent], C[:, dependent], rcond=None)[0]
        beta_s[np.abs(beta_s) < 1e-9] = 0.0
        beta = beta_s * w[independent][:, None] / w[dependent][None, :]
    else:
        beta = np.zeros((rank, 0))
    C_I = C[:, independent]
    s = np.linalg.svd(C_I / np.linalg.norm(C_I, axis=0), compute_uv=False)
    labels = tuple(_label(names, i, dependent, beta[k]) for k, i in enumerate(independent))
    return BaseParameters(
        names=tuple(names), independent=independent, dependent=dependent, beta=beta,
        labels=labels, rank=rank, tolerance=tol, r_diagonal=ratio, pivots=piv,
        condition=float(s[0] / s[-1]), column_norms=norms,
    )


def _random_states(center_p, center_q, n: int, seed: int):
    rng = np.random.default_rng(seed)
    p = center_p + rng.uniform(-0.05, 0.05, (n, 3))
    q = quaternion_multiply(rotation_vector_to_quaternion(rng.uniform(-0.2, 0.2, (n, 3))),
                            np.broadcast_to(center_q, (n, 4)))
    v, w, a, al = (rng.normal(0.0, s, (n, 3)) for s in (0.2, 1.0, 2.0, 10.0))
    return p, q, v, w, a, al


def structural_base_parameters(
    params: PlatformParameters,
    with_drive: bool = True,
    center=None,
    samples: int = 200,
    seed: int = 0,
    stribeck: bool = False,
) -> BaseParameters:
    """
    Return the base parameters of the model itself, from random generic states around a pose.

    What any motion can at best determine (the structural identifiability): random poses within
    5 cm and 0.2 rad of ``center`` ``(position (3,), quaternion (4,))`` (default: level, above the
    anchors as in :func:`states_from_lengths`) with random velocities and accelerations. A log
    whose rank is lower is poorly excited. ``stribeck`` (with the drive): the regressor's 24th
    column, the Stribeck excess at START's ``v_s``, is included.
    """
    if center is None:
        c = params.base_anchors.mean(0) - params.platform_anchors.mean(0)
        span = np.linalg.norm(params.base_anchors - params.base_anchors.mean(0), axis=1).mean()
        center = (c + np.array([0.0, 0.0, 1.5 * span]), np.array([0.0, 0.0, 0.0, 1.0]))
    state = _random_states(np.asarray(center[0], float), np.asarray(center[1], float), samples,
                           seed)
    if with_drive:
        Y = regressor.motor_torque_regressor(params, *state, stribeck=stribeck)
    else:
        Y = regressor.leg_force_regressor(params, *state)
    stribeck = stribeck and with_drive
    return base_parameters(Y.reshape(-1, Y.shape[-1]),
                           regressor.parameter_names(with_drive, stribeck),
                           regressor.parameter_scales(params, with_drive, stribeck))


def regressor_condition(params: PlatformParameters, state, with_drive: bool = True,
                        stride: int = 5) -> tuple[float, int]:
    """
    Return ``(condition, rank)`` of the base regressor of a sampled motion (every ``stride``-th).

    ``state`` is the six arrays of ``inverse_dynamics``; the efficiency branch is that of
    ``params``. The condition number is that of the column-equilibrated base regressor
    (:func:`base_parameters`); the excitation generator reports it. With the drive and the
    Stribeck term on in ``params``, the regressor has its 24th column, as ``identify`` fits it.
    """
    state = tuple(np.asarray(x)[::stride] for x in state)
    stribeck = with_drive and drive.stribeck_on(params.actuator_static_friction)
    if with_drive:
        Y = regressor.motor_torque_regressor(params, *state, stribeck=stribeck)
    else:
        Y = regressor.leg_force_regressor(params, *state)
    base = base_parameters(Y.reshape(-1, Y.shape[-1]),
                           regressor.parameter_names(with_drive, stribeck),
                           regressor.parameter_scales(params, with_drive, stribeck))
    return base.condition, base.rank

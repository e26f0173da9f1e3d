"""
Forward kinematics: the platform pose from the six leg lengths (issue 12).

Newton iteration on the inverse kinematics of eqs. (3)-(5), batched over N samples (NumPy only).
The unknown pose is ``(p_C, R)``; the residual is ``e_i = L_i - l_i(p_C, R)`` with ``L`` the given
lengths and ``l_i = |p_C + R b_i - A_i|``. A small pose change ``[dtheta; dp]`` (a rotation vector
``dtheta`` in R_b and a displacement ``dp`` of C in R_b) changes the legs by
``dl = J_inv [dtheta; dp]`` to first order, with ``J_inv`` the inverse Jacobian of eq. (9): its
row i is ``[(r_b,i x n_i)^T, n_i^T]``. One Newton step solves ``J_inv [dtheta; dp] = e`` and
updates

* ``p_C <- p_C + dp``,
* ``q <- exp(dtheta / 2) * q`` (the rotation ``R <- exp(dtheta~) R`` on SO(3): the quaternion stays
  a unit quaternion, no angle parametrisation and no singularity).

Convergence is quadratic; a sample has converged when ``max_i |e_i| <= tol`` (default
:data:`FK_LENGTH_TOL`), and Newton then goes on until the residual reaches round-off (``8 eps
max_i L_i``) or stops halving, so that the pose is exact to round-off, not to ``tol``. A step
is limited to :data:`FK_MAX_ROTATION_STEP` rad and :data:`FK_MAX_TRANSLATION_STEP` times the
characteristic length, which only acts far from the solution and keeps a bad guess from jumping
to nonsense. A sample is refused (``converged`` False)
when it does not converge within ``max_iterations``, when a leg of an iterate degenerates, or when
the pose it reaches is singular: the homogenised condition number of ``J_inv``
(:func:`stewart_dynamics.model.model.condition_number`) above ``max_condition``. Near a singularity
the lengths do not determine the pose: a length error ``de`` moves the pose by up to about
``condition * |de|``.

The six lengths generally have several solutions (assembly modes). Newton finds the one its guess
leads to; warm starting from the previous sample of a continuous motion keeps the branch.

Quaternions are ROS ordered ``(x, y, z, w)`` and returned with ``w >= 0``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stewart_dynamics.model.kinematics import (
    inverse_jacobian,
    MIN_LEG_LENGTH,
    normalize_quaternions,
    quaternion_to_rotation,
)

__all__ = [
    'FK_LENGTH_TOL',
    'FK_MAX_ITERATIONS',
    'FK_MAX_CONDITION',
    'FK_MAX_ROTATION_STEP',
    'FK_MAX_TRANSLATION_STEP',
    'ForwardKinematicsSolution',
    'quaternion_multiply',
    'rotation_vector_to_quaternion',
    'canonical_quaternions',
    'homogenised_condition',
    'leg_lengths',
    'solve_forward_kinematics',
    'solve_forward_kinematics_series',
]

#: Convergence test on the leg residual ``max_i |L_i - l_i|`` [m].
FK_LENGTH_TOL = 1e-12
#: Newton iterations per sample before the sample is refused.
FK_MAX_ITERATIONS = 50
#: Homogenised condition number of the inverse Jacobian above which a pose is refused as singular.
FK_MAX_CONDITION = 1e6
#: Largest rotation of one Newton step [rad].
FK_MAX_ROTATION_STEP = 0.5
#: Largest translation of one Newton step, in characteristic lengths (RMS platform-anchor radius).
FK_MAX_TRANSLATION_STEP = 0.5


@dataclass(frozen=True)
class ForwardKinematicsSolution:
    """
    Result of :func:`solve_forward_kinematics`, N samples.

    Attributes: positions (N, 3) p_C in R_b [m]; orientations (N, 4) unit quaternions (x, y, z,
    w) of R_p in R_b, ``w >= 0``; converged (N,) bool, False for a refused sample; residual (N,)
    ``max_i |L_i - l_i|`` of the final iterate [m]; condition (N,) homogenised condition number
    of ``J_inv`` at the final iterate (inf where a leg degenerated); iterations (N,) Newton steps
    taken; reason (N,) object array: '' for a converged sample, else why it was refused. The pose
    of a refused sample is the last iterate, for diagnosis only.
    """

    positions: np.ndarray
    orientations: np.ndarray
    converged: np.ndarray
    residual: np.ndarray
    condition: np.ndarray
    iterations: np.ndarray
    reason: np.ndarray


def quaternion_multiply(q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """
    Hamilton product ``q1 * q2`` of quaternions (..., 4), (x, y, z, w) order.

    ``R(q1 * q2) = R(q1) R(q2)``.
    """
    x1, y1, z1, w1 = np.moveaxis(np.asarray(q1, dtype=float), -1, 0)
    x2, y2, z2, w2 = np.moveaxis(np.asarray(q2, dtype=float), -1, 0)
    return np.stack(
        [
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        ],
        axis=-1,
    )


def rotation_vector_to_quaternion(theta: np.ndarray) -> np.ndarray:
    """
    Return the unit quaternion ``exp(theta / 2)`` (..., 4), (x, y, z, w), of rotation vectors.

    ``[sin(|theta| / 2) theta / |theta|, cos(|theta| / 2)]``; the series ``sin(x/2)/x = 1/2 -
    x^2/48`` is used below 1e-4 rad, where it is exact to round-off. ``theta`` (..., 3) [rad].
    """
    theta = np.asarray(theta, dtype=float)
    angle = np.linalg.norm(theta, axis=-1)
    small = angle < 1e-4
    safe = np.where(small, 1.0, angle)
    half_sinc = np.where(small, 0.5 - angle**2 / 48.0, np.sin(0.5 * safe) / safe)
    return np.concatenate([theta * half_sinc[..., None], np.cos(0.5 * angle)[..., None]], axis=-1)


def canonical_quaternions(q: np.ndarray) -> np.ndarray:
    """Return unit quaternions (N, 4) with ``w >= 0`` (``q`` and ``-q`` are the same rotation)."""
    q = np.asarray(q, dtype=float)
    return np.where(q[..., 3:4] < 0.0, -q, q)


def homogenised_condition(J_inv: np.ndarray, L_char: float) -> np.ndarray:
    """
    Homogenised Frobenius condition number of ``J_inv`` (N, 6, 6) -> (N,), inf where singular.

    The measure of :func:`stewart_dynamics.model.model.condition_number`,
    ``||J_h||_F ||J_h^-1||_F / 6`` with ``J_h = J_inv diag(1/L, 1/L, 1/L, 1, 1, 1)``, computed
    from the singular values so that an exactly singular matrix gives inf instead of an error.
    """
    J_h = np.array(J_inv, dtype=float)
    J_h[..., :3] /= L_char
    s = np.linalg.svd(J_h, compute_uv=False)
    with np.errstate(divide='ignore', invalid='ignore'):
        cond = np.sqrt(np.sum(s**2, axis=-1) * np.sum(1.0 / s**2, axis=-1)) / 6.0
    return np.where(np.isfinite(cond), cond, np.inf)


def leg_lengths(A: np.ndarray, b: np.ndarray, positions: np.ndarray, orientations: np.ndarray):
    """
    Eqs. (3)-(5) without refusal: ``(r_b, d, l)`` for poses (N, 3), (N, 4) unit (x, y, z, w).

    ``r_b = R b_i`` (N, 6, 3), ``d = p_C + r_b - A_i`` (N, 6, 3) the leg vectors in R_b [m] and
    ``l = |d|`` (N, 6) [m]. ``A`` (6, 3) in R_b, ``b`` (6, 3) in R_p.
    """
    R = quaternion_to_rotation(orientations)
    r_b = np.einsum('nij,kj->nki', R, b)
    d = positions[:, None, :] + r_b - A[None, :, :]
    return r_b, d, np.linalg.norm(d, axis=-1)


def _checked(name: str, x, width: int, n: int | None) -> np.ndarray:
    a = np.array(x, dtype=float)
    if a.ndim != 2 or a.shape[1] != width or (n is not None and a.shape[0] != n):
        want = f'({"N" if n is None else n}, {width})'
        raise ValueError(f'{name} must have shape {want}, got {a.shape}')
    if not np.isfinite(a).all():
        k = int(np.flatnonzero(~np.isfinite(a).all(axis=1))[0])
        raise ValueError(f'{name}: sample {k} contains a non-finite number')
    return a


def solve_forward_kinematics(
    A: np.ndarray, b: np.ndarray, L_char: float, lengths, position_guess, orientation_guess,
    tol: float = FK_LENGTH_TOL,
    max_iterations: int = FK_MAX_ITERATIONS,
    max_condition: float = FK_MAX_CONDITION,
) -> ForwardKinematicsSolution:
    """
    Solve ``l(p_C, R) = L`` for N samples by Newton iteration (module docstring); never raises.

    ``A`` (6, 3) base anchors in R_b [m], ``b`` (6, 3) platform anchors in R_p [m], ``L_char``
    the characteristic length of the conditioning measure [m]; ``lengths`` (N, 6) [m];
    ``position_guess`` (N, 3) in R_b [m] and ``orientation_guess`` (N, 4) (x, y, z, w, norm within
    :data:`~stewart_dynamics.model.kinematics.QUATERNION_NORM_TOL` of 1) one starting pose per
    sample. ``tol`` [m] must not be below the round-off of the lengths, ``8 eps max L`` (a
    residual below it cannot be reached). Raises ValueError only for bad shapes, non-finite
    numbers, a length ``<=`` :data:`~stewart_dynamics.model.kinematics.MIN_LEG_LENGTH`, a bad
    guess quaternion or such a ``tol``; a sample that cannot be solved is reported in
    :class:`ForwardKinematicsSolution`, not raised.
    """
    L = _checked('lengths', lengths, 6, None)
    n = L.shape[0]
    p = _checked('position_guess', position_guess, 3, n)
    q = normalize_quaternions(_checked('orientation_guess', orientation_guess, 4, n))
    if not (L > MIN_LEG_LENGTH).all():
        k, i = np.argwhere(~(L > MIN_LEG_LENGTH))[0]
        raise ValueError(
            f'lengths: sample {k}, leg {i + 1} is not longer than {MIN_LEG_LENGTH:g} m')
    A = np.asarray(A, dtype=float)
    b = np.asarray(b, dtype=float)
    max_dp = FK_MAX_TRANSLATION_STEP * L_char

    floor = 8.0 * np.finfo(float).eps * L.max(axis=1)  # round-off of |d| for legs of length L
    if n and not tol >= floor.max():
        raise ValueError(
            f'tol must be at least the round-off of the leg lengths, 8 eps max L = '
            f'{floor.max():.3g} m, got {tol!r}: a residual below it cannot be reached')
    residual = np.full(n, np.inf)
    iterations = np.zeros(n, dtype=np.int64)
    degenerate = np.zeros(n, dtype=bool)
    singular_step = np.zeros(n, dtype=bool)
    done = np.zeros(n, dtype=bool)
    active = np.arange(n)
    for _ in range(max_iterations + 1):
        r_b, d, legs = leg_lengths(A, b, p[active], q[active])
        e = L[active] - legs
        res = np.abs(e).max(axis=1)
        previous = residual[active]
        residual[active] = res
        short = ~(legs > MIN_LEG_LENGTH).all(axis=1)
        degenerate[active[short]] = True
        # Within tol, Newton goes on to round-off: it stops at the floor or when a step no longer
        # halves the residual.
        conv = (res <= tol) & ((res <= floor[active]) | (res > 0.5 * previous)) & ~short
        done[active[conv]] = True
        keep = ~conv & ~short & (iterations[active] < max_iterations)
        if not keep.any():
            break
        active, r_b, d, legs, e = active[keep], r_b[keep], d[keep], legs[keep], e[keep]
        u = d / legs[..., None]
        J_inv = inverse_jacobian(r_b, u)
        try:
            step = np.linalg.solve(J_inv, e[..., None])[..., 0]
        except np.linalg.LinAlgError:
            step = np.stack([np.linalg.lstsq(J, r, rcond=None)[0] for J, r in zip(J_inv, e)])
        bad = ~np.isfinite(step).all(axis=1)
        singular_step[active[bad]] = True
        step[bad] = 0.0
        dtheta, dp = step[:, :3], step[:, 3:]
        angle = np.linalg.norm(dtheta, axis=1)
        dist = np.linalg.norm(dp, axis=1)
        scale = np.minimum(1.0, np.minimum(
            FK_MAX_ROTATION_STEP / np.maximum(angle, 1e-300), max_dp / np.maximum(dist, 1e-300)
        ))
        p[active] += scale[:, None] * dp
        dq = rotation_vector_to_quaternion(scale[:, None] * dtheta)
        q_new = quaternion_multiply(dq, q[active])
        q[active] = q_new / np.linalg.norm(q_new, axis=1, keepdims=True)
        iterations[active] += 1
        # A sample whose step was not finite stops here (refused below).
        iterations[active[bad]] = max_iterations

    r_b, d, legs = leg_lengths(A, b, p, q)
    ok_len = (legs > MIN_LEG_LENGTH).all(axis=1)
    degenerate |= ~ok_len
    u = d / np.where(legs > MIN_LEG_LENGTH, legs, 1.0)[..., None]
    J_inv = inverse_jacobian(r_b, u)
    J_inv[~ok_len] = 0.0  # condition inf
    cond = homogenised_condition(J_inv, L_char)
    singular = ~(cond <= max_condition)
    converged = done & ~singular & ~degenerate & ~singular_step
    reason = np.full(n, '', dtype=object)
    reason[~done] = f'no convergence in {max_iterations} Newton iterations'
    reason[singular_step] = 'singular inverse Jacobian during the iteration'
    reason[degenerate] = f'a leg of an iterate is shorter than {MIN_LEG_LENGTH:g} m'
    reason[done & singular] = [
        f'singular pose (conditioning {c:.3g} above {max_condition:g})'
        for c in cond[done & singular]
    ]
    return ForwardKinematicsSolution(
        positions=p,
        orientations=canonical_quaternions(q),
        converged=converged,
        residual=residual,
        condition=cond,
        iterations=iterations,
        reason=reason,
    )


def solve_forward_kinematics_series(
    A: np.ndarray, b: np.ndarray, L_char: float, lengths, position_guess, orientation_guess,
    block: int = 32,
    tol: float = FK_LENGTH_TOL,
    max_iterations: int = FK_MAX_ITERATIONS,
    max_condition: float = FK_MAX_CONDITION,
) -> ForwardKinematicsSolution:
    """
    Solve the forward kinematics of a time series of lengths (N, 6), warm started sample to sample.

    ``position_guess`` (3,) and ``orientation_guess`` (4,) (x, y, z, w) are the guess for the first
    sample. The samples are solved in consecutive blocks of ``block``; every sample of a block
    starts from the solution of the last converged sample before the block (the previous sample
    for ``block=1``; a block spans ``block / rate`` seconds of motion, 64 ms at 500 Hz for the
    default, over which the pose moves little). A block is vectorised, so a 20000-sample log costs
    a few hundred small batched solves instead of 20000 Python iterations. A refused sample does
    not move the warm start. Other arguments and the result as in
    :func:`solve_forward_kinematics`.
    """
    L = _checked('lengths', lengths, 6, None)
    n = L.shape[0]
    if block < 1:
        raise ValueError(f'block must be >= 1, got {block}')
    p0 = _checked('position_guess', np.reshape(position_guess, (1, -1)), 3, 1)[0]
    q0 = _checked('orientation_guess', np.reshape(orientation_guess, (1, -1)), 4, 1)
    q0 = normalize_quaternions(q0)[0]
    parts = []
    for start in range(0, n, block):
        stop = min(n, start + block)
        m = stop - start
        sol = solve_forward_kinematics(
            A, b, L_char, L[start:stop], np.tile(p0, (m, 1)), np.tile(q0, (m, 1)),
            tol=tol, max_iterations=max_iterations, max_condition=max_condition,
        )
        parts.append(sol)
        ok = np.flatnonzero(sol.converged)
        if ok.size:
            p0, q0 = sol.positions[ok[-1]], sol.orientations[ok[-1]]
    return ForwardKinematicsSolution(
        **{
            f: np.concatenate([getattr(s, f) for s in parts])
            for f in ForwardKinematicsSolution.__dataclass_fields__
        }
    )

"""
A physically consistent parameter set near an estimate, as one convex problem.

Step 7 of :mod:`stewart_dynamics.identification`. Weighted least squares over the regressor's
parameter vector ``phi`` (SI; the platform about C in R_p axes, the legs about A_i and B_i in
R_bi axes) subject to each body's pseudo-inertia being positive semidefinite (Wensing, Bhashkar
and Kim, "Linear Matrix Inequalities for Physically Consistent Inertial Parameter
Identification", 2017), the drive's reflected inertia at least the screw's and its frictions
non-negative (the Stribeck excess ``F_s - F_c`` too, where fitted). The directions the log does
not determine are held near START by a small regulariser in plausible sizes. The problem is
convex, so its solution is the global one (cvxpy, Clarabel, SCS as fallback); cvxpy is imported
inside the functions that need it.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from stewart_dynamics.identification.base import BaseParameters
from stewart_dynamics.model import regressor
from stewart_dynamics.model.parameters import PlatformParameters

__all__ = [
    'ConsistentSet',
    'consistent_parameters',
    'consistent_warnings',
    'DEVIATION_WARNING',
    'REGULARISATION',
    'RESOLUTION',
]

#: Weight of the pull to START per parameter, in squared plausible sizes, against a data term in
#: squared standard deviations: a base parameter with a standard deviation of ``s`` plausible
#: sizes moves by about ``REGULARISATION s^2`` of its standard deviation.
REGULARISATION = 1e-4
#: A written base parameter further than this many standard deviations from the estimate is
#: named in a warning.
DEVIATION_WARNING = 3.0
#: Resolution of the consistent set, in plausible sizes: the information of the estimate is
#: capped at a standard deviation of this many plausible sizes (a noise-free log's are 1e-12,
#: beyond what a conic solver resolves), and the deviations are taken against
#: ``sqrt(std^2 + (RESOLUTION size)^2)``.
RESOLUTION = 1e-7
#: Smallest eigenvalue of each pseudo-inertia, relative to the body's plausible size: keeps the
#: written bodies strictly rigid (a flat body would sit on the triangle inequality).
_MARGIN = 1e-6


@dataclass(frozen=True)
class ConsistentSet:
    """
    The consistent set of :func:`consistent_parameters`.

    ``params`` the :class:`PlatformParameters` to write (START with the fitted values);
    ``phi`` (P,) its parameter vector, ``base`` (r,) its base parameters, ``deviation`` (r,)
    ``(base - estimate) / std`` (NaN where the log does not determine the parameter),
    ``margins`` the smallest pseudo-inertia eigenvalues of ``params`` per body (platform,
    cylinder, piston; kg m^2 and kg mixed, > 0), ``solver`` the solver that solved it.
    """

    params: PlatformParameters
    phi: np.ndarray
    base: np.ndarray
    deviation: np.ndarray
    margins: dict
    solver: str


def _base_matrix(base: BaseParameters, P: int) -> np.ndarray:
    """Return ``B`` (r, P) with ``B phi = base.base_vector(phi)``."""
    B = np.zeros((base.rank, P))
    B[np.arange(base.rank), base.independent] = 1.0
    if len(base.dependent):
        B[:, base.dependent] = base.beta
    return B


def _pseudo_map() -> np.ndarray:
    """
    Return ``L`` (16, 10): ``vec(pseudo_inertia) = L [m, s (3), Ixx, Ixy, Ixz, Iyy, Iyz, Izz]``.

    The pseudo-inertia ``[[tr(I_O)/2 U - I_O, s], [s^t, m]]`` (4, 4) of a body about O
    (:func:`~stewart_dynamics.model.regressor.pseudo_inertia`) is linear in its ten parameters;
    ``vec`` is column-major (symmetric, so either order).
    """
    L = np.zeros((16, 10))
    for k in range(10):
        e = np.zeros(10)
        e[k] = 1.0
        I_O = np.array([[e[4], e[5], e[6]], [e[5], e[7], e[8]], [e[6], e[8], e[9]]])
        L[:, k] = regressor.pseudo_inertia(e[0], e[1:4], I_O).ravel(order='F')
    return L


def _psd(cp, L, p10, eps):
    """Return the constraints ``pseudo(p10) - diag(eps) >> 0`` as a PSD variable and a vec."""
    X = cp.Variable((4, 4), PSD=True)
    return [cp.vec(X, order='F') == L @ p10 - np.diag(eps).ravel(order='F')]


def _solve(cp, objective, constraints):
    import warnings

    problem = cp.Problem(cp.Minimize(objective), constraints)
    for solver in ('CLARABEL', 'SCS'):
        try:
            with warnings.catch_warnings():  # 'inaccurate' is judged by the deviations
                warnings.simplefilter('ignore', UserWarning)
                problem.solve(solver=solver)
        except cp.error.SolverError:
            continue
        if problem.status == 'optimal':
            return solver
        if problem.status == 'optimal_inaccurate':
            return f'{solver} (inaccurate)'
    raise RuntimeError(f'the consistent set is not found (status {problem.status})')


def _problem(cp, start, B, U, estimate, free, with_drive, com, hold_excess=False):
    """
    Build and solve the problem; ``com`` (3,) fixes the platform's CoM in R_p, else free.

    ``hold_excess``: the Stribeck excess (24th entry) is START's, the log does not determine it
    (its column is then at round-off on the rows kept, and its grouping coefficients mean
    nothing).

    The variables are well scaled: ``phi = size (x_est + A z + N z_0)`` with ``x_est`` the
    estimate's full vector in plausible sizes, ``M = U B diag(size)`` the whitened data map,
    ``A`` its pseudo-inverse (so ``z`` is the whitened deviation: the data term is ``|z|^2``,
    one unit per standard deviation) and ``N`` an orthonormal basis of its null space (what the
    log does not see, held near START by the regulariser alone).

    With a fixed CoM ``g`` the platform is the model's own: mass ``m`` and principal moments
    ``d`` in R_p, ``phi_platform = [m, m g, diag(d) + m (|g|^2 U - g g^t)]`` (equality
    constraints, linear in ``(m, d)``); its pseudo-inertia is positive semidefinite iff ``m > 0``
    and the second moments about G ``tr(d)/2 - d`` are non-negative.
    """
    stribeck = B.shape[1] == 24
    size = regressor.parameter_scales(start, with_drive, stribeck)
    phi_start = regressor.parameter_vector(start, with_drive, stribeck)
    phi_est = np.asarray(estimate, dtype=float)
    M = U @ B[free] * size[None, :]
    W, S, Vt = np.linalg.svd(M, full_matrices=True)
    rank = int(np.sum(S > S[0] * 1e-12)) if S.size else 0
    A = (Vt[:rank].T / S[:rank]) @ W[:, :rank].T  # pinv(M) (P, f): M A = U_f
    N = Vt[rank:].T  # (P, P - rank)
    x_est = phi_est / size
    z = cp.Variable(M.shape[0])
    z0 = cp.Variable(N.shape[1]) if N.shape[1] else None
    x = x_est + A @ z + (N @ z0 if z0 is not None else 0.0)
    phi = cp.multiply(size, x)
    m1 = cp.Variable()  # the cylinder mass: only m1 c1 enters phi, kept near START's
    m1_start = start.cylinder_mass
    L = _pseudo_map()
    constraints = []
    if com is None:
        constraints += _psd(cp, L, phi[:10], _MARGIN * np.array([size[4]] * 3 + [size[0]]))
    else:
        g = np.asarray(com, dtype=float)
        md = cp.Variable(4)  # m, then the principal moments d in R_p
        par = g @ g * np.eye(3) - np.outer(g, g)
        G = np.zeros((10, 4))  # phi_platform = G [m, d]
        G[:, 0] = [1.0, *g, par[0, 0], par[0, 1], par[0, 2], par[1, 1], par[1, 2], par[2, 2]]
        G[[4, 7, 9], [1, 2, 3]] = 1.0
        second = np.array([[-1.0, 1.0, 1.0], [1.0, -1.0, 1.0], [1.0, 1.0, -1.0]]) / 2.0
        constraints += [phi[:10] == G @ md, md[0] >= _MARGIN * size[0],
                        second @ md[1:] >= _MARGIN * size[4]]
    legs = phi[10:]
    # [m, s, Ixx, Ixy, Ixz, Iyy, Iyz, Izz] of the links from (m1, legs): the cylinder about A_i,
    # the piston about B_i, both diagonal in the leg frame with the first moment along x.
    C = np.zeros((10, legs.shape[0] + 1))
    C[0, -1] = 1.0
    C[[1, 4, 7, 9], [0, 1, 2, 3]] = 1.0
    Pm = np.zeros((10, legs.shape[0]))
    Pm[[0, 1, 4, 7, 9], [4, 5, 6, 7, 8]] = 1.0
    constraints += _psd(cp, L, C @ cp.hstack([legs, cp.reshape(m1, (1,), order='C')]),
                        _MARGIN * np.array([size[11]] * 3 + [m1_start]))
    constraints += _psd(cp, L, Pm @ legs, _MARGIN * np.array([size[16]] * 3 + [size[14]]))
    constraints.append(legs[9] >= 0.0)  # k: the transverse piston inertia grows with (l - l0)^2
    if with_drive:
        screw = start.actuator_screw_inertia / start.actuator_gear_ratio**2
        constraints += [legs[10] >= screw, legs[11] >= 0.0, legs[12] >= 0.0]
        if stribeck:  # the parameter table's static_friction >= coulomb_friction
            constraints.append(legs[13] >= 0.0)
            if hold_excess:
                constraints.append(legs[13] == phi_start[23])
    objective = (cp.sum_squares(z) + REGULARISATION * cp.sum_squares(x - phi_start / size)
                 + REGULARISATION * cp.square((m1 - m1_start) / m1_start))
    solver = _solve(cp, objective, constraints)
    return np.asarray(phi.value, dtype=float), float(m1.value), solver


def _platform_mass(phi1, base, std, free) -> float:
    """
    Return the platform mass that the products of inertia about C of ``phi1`` (P,) imply.

    The model's platform inertia is principal in R_p, so its products about C are
    ``-s_i s_j / m`` (``s = m g`` the first moments): with ``w = 1 / m`` they are linear in
    ``w``, whose weighted least-squares value (weights ``1 / std^2`` of the products' base
    parameters) gives ``m``. This splits ``platform.m + 6 piston.M`` by the data where the CoM is
    off the axes; where the products do not determine ``w`` (relative standard deviation above
    0.5, or ``w <= 0``), the mass of ``phi1`` is kept.
    """
    s1 = phi1[1:4]
    q = -np.array([s1[0] * s1[1], s1[0] * s1[2], s1[1] * s1[2]])
    products = phi1[[5, 6, 8]]
    index = {int(i): k for k, i in enumerate(base.independent)}
    sd = np.array([std[index[i]] if i in index and free[index[i]] else np.inf
                   for i in (5, 6, 8)], dtype=float)
    info = float(np.sum(q**2 / sd**2))
    if not info > 0.0:
        return float(phi1[0])
    w = float(np.sum(q * products / sd**2)) / info
    if w <= 0.0 or 1.0 / math.sqrt(info) > 0.5 * w:
        return float(phi1[0])
    total = float(phi1[0] + 6.0 * phi1[14])
    return float(np.clip(1.0 / w, 1e-3 * total, (1.0 - 1e-3) * total))


def consistent_parameters(
    start: PlatformParameters,
    base: BaseParameters,
    estimate: np.ndarray,
    information_root: np.ndarray,
    std: np.ndarray,
    free: np.ndarray | None = None,
    with_drive: bool = True,
) -> ConsistentSet:
    """
    Return the physically consistent parameter set nearest to ``estimate`` (module docstring).

    Minimises ``|U (B phi - estimate)|^2 + REGULARISATION |(phi - phi_START) / size|^2`` over
    ``phi`` (P,) = (23,), (24,) with the Stribeck excess ``F_s - F_c`` (``base.names`` say which)
    or (20,) without the drive, ``B phi`` the base parameters (r,), ``U``
    (f, f) ``information_root`` with ``U^t U = Cov^-1`` of the ``free`` (r,) ones (those the log
    determines; ``estimate`` (r,) and ``std`` (r,) the fit's), ``size`` the plausible sizes
    (:func:`~stewart_dynamics.model.regressor.parameter_scales`), subject to: the pseudo-inertias
    of the platform about C, the cylinder about A_i (with its mass ``m1`` a variable kept near
    START's, since only ``m1 c1`` enters) and the piston about B_i positive semidefinite, ``k >=
    0``, ``J_m >=`` the screw's reflected inertia, ``b, F_c >= 0`` and ``F_s - F_c >= 0`` (the
    written ``actuator.static_friction`` is ``F_c + (F_s - F_c)``; START's excess where the log
    does not determine it). The model's platform inertia
    is principal moments in R_p axes, so a second solve fixes the platform's CoM at the first
    one's and takes its mass and principal moments as variables; that set is the one returned,
    with its distance to the estimate in standard deviations.
    """
    import cvxpy as cp

    P = len(base.names)
    stribeck = P == 24
    free = np.ones(base.rank, dtype=bool) if free is None else np.asarray(free, dtype=bool)
    estimate = np.asarray(estimate, dtype=float)
    B = _base_matrix(base, P)
    size_b = regressor.parameter_scales(start, with_drive, stribeck)[base.independent][free]
    # The information in plausible sizes, U diag(size_b) = W S V^t, capped: the covariance
    # V S^-2 V^t + RESOLUTION^2 I has the inverse root diag(S / sqrt(1 + RESOLUTION^2 S^2)) V^t.
    _, S, Vt = np.linalg.svd(np.asarray(information_root, dtype=float) * size_b[None, :],
                             full_matrices=False)
    U = (S / np.sqrt(1.0 + (RESOLUTION * S) ** 2))[:, None] * Vt / size_b[None, :]
    phi_est = base.full_vector(estimate, regressor.parameter_vector(start, with_drive, stribeck))
    hold = stribeck and 23 not in np.asarray(base.independent)[free]
    phi1, _, _ = _problem(cp, start, B, U, phi_est, free, with_drive, None, hold)
    com = phi1[1:4] / _platform_mass(phi1, base, std, free)
    phi, m1, solver = _problem(cp, start, B, U, phi_est, free, with_drive, com, hold)
    reference = start.replace(cylinder_mass=m1)
    values = regressor.physical_values(phi, reference).values
    values['platform_com'] = com
    values['cylinder_mass'] = m1
    if with_drive:  # the solver's tolerance may leave a round-off below the bound
        values['actuator_rotor_inertia'] = max(values['actuator_rotor_inertia'], 0.0)
        for key in ('actuator_viscous_friction', 'actuator_coulomb_friction'):
            values[key] = max(values[key], 0.0)
        if stribeck:
            values['actuator_static_friction'] = (values['actuator_coulomb_friction']
                                                  + max(float(phi[23]), 0.0))
    values['piston_inertia_length_coeff'] = max(values['piston_inertia_length_coeff'], 0.0)
    params = start.replace(**values)
    phi_w = regressor.parameter_vector(params, with_drive, stribeck)
    written = B @ phi_w
    deviation = np.full(base.rank, np.nan)
    std_eff = np.hypot(np.asarray(std, dtype=float)[free], RESOLUTION * size_b)
    deviation[free] = (written - estimate)[free] / std_eff
    return ConsistentSet(params=params, phi=phi_w, base=written, deviation=deviation,
                         margins=regressor.physical_values(phi_w, params).margins, solver=solver)


def consistent_warnings(labels, cons: ConsistentSet, estimate_margins: dict) -> list:
    """
    Return what the user must know about the written set: one line per fact.

    ``labels`` (r,) the base parameters' labels, ``cons`` from :func:`consistent_parameters`,
    ``estimate_margins`` the pseudo-inertia margins of the unconstrained estimate (its
    :class:`~stewart_dynamics.model.regressor.PhysicalValues` ``margins``). Names every base
    parameter written further than :data:`DEVIATION_WARNING` standard deviations from its
    estimate, and the bodies whose estimate no rigid body can have (negative margin).
    """
    out = []
    bad = [body for body, m in estimate_margins.items() if m < 0.0]
    if bad:
        text = ', '.join(f'{body} {estimate_margins[body]:.3g}' for body in bad)
        out.append(f'the unconstrained estimate is no rigid body (smallest pseudo-inertia '
                   f'eigenvalue: {text}); the file has the nearest consistent set')
    with np.errstate(invalid='ignore'):
        far = np.flatnonzero(np.abs(cons.deviation) > DEVIATION_WARNING)
    if far.size:
        text = ', '.join(f'{labels[k]} ({cons.deviation[k]:+.2f} sigma)' for k in far)
        out.append(f'the written set differs from the estimate by more than '
                   f'{DEVIATION_WARNING:g} standard deviations: {text}. The log asks for values '
                   'no rigid body with this drive has: check the log (units, torque sign, '
                   "--effort-hold), START's known constants (gear ratio, lead, efficiency, v_c) "
                   'and the friction law, or record an optimised excitation (stewart-dynamics '
                   'trajectory --profile excitation --optimize)')
    return out

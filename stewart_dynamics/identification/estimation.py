"""
Least squares on the base parameters of a log, weighted per motor or leg.

Step 6 of :mod:`stewart_dynamics.identification`: unweighted then weighted fit, standard
deviations, undetermined base parameters held at START, the efficiency branch iterated, and the
log entry points (motor torques [N m] or leg forces [N]).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import math
import time

import numpy as np
from scipy import linalg, ndimage

from stewart_dynamics.identification.base import (
    base_parameters,
    BASE_RANK_TOL,
    structural_base_parameters,
)
from stewart_dynamics.identification.consistent import (
    consistent_parameters,
    consistent_warnings,
)
from stewart_dynamics.identification.log_states import (
    DEFAULT_POLYORDER,
    DEFAULT_WINDOW_SECONDS,
    LogStates,
    savgol,
    states_from_lengths,
)
from stewart_dynamics.identification.matched import (
    as_raw_noise,
    fit_covariance,
    LOW_SPEED_FACTOR,
    low_speed_rows,
    matched_accelerations,
    matched_rates,
    matched_series,
    rest_correction,
)
from stewart_dynamics.identification.result import IdentificationResult
from stewart_dynamics.model import drive, regressor
from stewart_dynamics.model.parameters import PlatformParameters

__all__ = [
    'POOR_EXCITATION_CONDITION',
    'DETERMINED_RATIO',
    'POORLY_DETERMINED_RATIO',
    'branch_change_rows',
    'identify_states',
    'identify_motor_log',
    'identify_force_log',
]

#: Condition number of the column-equilibrated base regressor above which a log is reported as
#: poorly excited. The default multi-sine (:mod:`stewart_dynamics.identification.excitation`) gives
#: about 50; the same motion at a tenth of its amplitude about 600.
POOR_EXCITATION_CONDITION = 200.0
#: A base parameter whose standard deviation exceeds this many times its plausible size is not
#: determined by the log and is held at START's value (an unexcited direction with noisy encoders
#: has hundreds; the weakest leg parameters of a good excitation a few).
DETERMINED_RATIO = 10.0
#: A platform or drive base parameter whose standard deviation exceeds this many times its
#: plausible size makes the log poorly excited.
POORLY_DETERMINED_RATIO = 1.0
#: A cycle of the efficiency branch is resolved by leaving out the rows whose branch flips (at
#: ``F_load dl/dt ~ 0`` the torque is continuous); it is a warning only when they are more than
#: this share of the (sample, motor) rows, which a wrong efficiency in START would cause.
CYCLE_WARNING_SHARE = 1e-3


def branch_change_rows(drives: np.ndarray, window: int) -> np.ndarray:
    """
    Return (N, 6) bool: the rows within ``window`` samples of a change of a motor's branch.

    ``drives`` (N, 6) bool, per sample and motor whether the motor drives its load (efficiency
    ``1 / eta``) or is back-driven (``eta``). A change lies between two samples; the rows on both
    sides of it are marked, each with the ``window`` rows beyond it (``window`` 0: the two rows
    of the change alone), since a matched torque there mixes both branches.
    """
    drives = np.asarray(drives, dtype=bool)
    switch = np.zeros(drives.shape, dtype=bool)
    switch[1:] = drives[1:] != drives[:-1]  # the row after the change
    switch[:-1] |= switch[1:]  # and the row before it
    if window <= 0:
        return switch
    return ndimage.maximum_filter1d(switch, size=2 * window + 1, axis=0, mode='nearest')


def _fit(A: np.ndarray, b: np.ndarray, dof: float):
    """Least squares ``A x = b`` with equilibrated columns; returns x, residual, R (of A), s^2."""
    norms = np.linalg.norm(A, axis=0)
    norms = np.where(norms > 0, norms, 1.0)
    Q, R = linalg.qr(A / norms, mode='economic')
    x = linalg.solve_triangular(R, Q.T @ b) / norms
    res = b - A @ x
    return x, res, R * norms[None, :], float(res @ res) / max(dof, 1.0)


def _compress(Y: np.ndarray, y: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """
    Return ``R_j`` (6, P + 1, P + 1): the triangular factor of ``[Y[:, j], y[:, j]]`` per channel.

    Only the rows ``keep[:, j]`` of channel j enter. With ``[Y_j, y_j] = Q_j R_j`` (``Q_j``
    orthonormal), ``|y_j - Y_j[:, c] x|^2 = |z_j - R_j[:, c] x|^2`` for any columns ``c`` (``z_j``
    the last column of ``R_j``, whose last entry is the residual of the full fit). Every fit of
    the identification, weighted per channel or with some parameters fixed, then runs on the
    6 (P + 1) rows instead of the 6 N.
    """
    n, _, P = Y.shape
    out = np.zeros((6, P + 1, P + 1))
    for j in range(6):
        rows = keep[:, j]
        R = np.linalg.qr(np.concatenate([Y[rows, j, :], y[rows, j:j + 1]], axis=1), mode='r')
        out[j, :R.shape[0]] = R
    return out


@dataclass(frozen=True)
class _Fit:
    estimate: np.ndarray  # (r,), START's value where not determined
    std: np.ndarray  # (r,), NaN where not determined: HAC (or OLS when hac is False)
    ols_std: np.ndarray  # (r,), the ordinary s^2 (A^t A)^-1 ones, NaN where not determined
    free: np.ndarray  # (r,) bool
    sigma: np.ndarray  # (6,) the weights' noise, from the unweighted fit
    residual_ss: np.ndarray  # (6,) sum of squared residuals of the weighted fit, output units
    information_root: np.ndarray  # (f, f) U, U^t U = Cov^-1 of the free ones
    condition: float
    bandwidth: float | None  # the HAC bandwidth [samples]


def _weighted_fit(Rc, counts, columns, start_b, scale_b, ratio, y_ms, full=None,
                  bandwidth=None):
    """
    Two-stage least squares on the base columns of the compressed regressor ``Rc``.

    ``Rc`` from :func:`_compress`, ``counts`` (6,) its rows per channel, ``columns`` (r,) the base
    representatives. Unweighted fit, residual standard deviation per channel, fit weighted by its
    inverse, covariance ``s^2 (A^t A)^-1`` or, with ``full = (Y, y, keep)`` (the rows themselves),
    the HAC one (:func:`fit_covariance`, ``bandwidth`` None: Andrews'). A base parameter whose
    standard deviation exceeds ``ratio`` times its plausible size is not determined by the log: the
    worst is held at START's value and the rest refitted, until every free one is determined.
    """
    P = Rc.shape[-1] - 1
    Yb = Rc[:, :, columns]  # (6, P + 1, r)
    z = Rc[:, :, P]  # (6, P + 1)
    r = len(columns)
    free = np.ones(r, dtype=bool)
    counts = np.asarray(counts, dtype=float)
    total = float(counts.sum())
    L = None
    while True:
        f = int(free.sum())
        Af = Yb[..., free]
        b = z - Yb[..., ~free] @ start_b[~free]
        x0, res0, _, _ = _fit(Af.reshape(-1, f), b.reshape(-1), total - f)
        dof = np.maximum(counts - f / 6.0, 1.0)
        sigma = np.sqrt(np.sum(res0.reshape(6, -1) ** 2, axis=1) / dof)
        sigma = np.maximum(sigma, 1e-12 * y_ms + 1e-300)
        A = (Af / sigma[:, None, None]).reshape(-1, f)
        x, res, R_A, s2 = _fit(A, (b / sigma[:, None]).reshape(-1), total - f)
        R_inv = linalg.solve_triangular(R_A, np.eye(f))
        ols = np.sqrt(np.sum(R_inv**2, axis=1) * s2)
        if full is None:
            std, info = ols, R_A / math.sqrt(s2)
        else:
            cov, L = fit_covariance(*full, columns, sigma, x, free, start_b, bandwidth)
            std = np.sqrt(np.diag(cov))
            d = std
            info = linalg.cholesky(linalg.inv(cov / np.outer(d, d)), lower=False) / d[None, :]
        excess = std / (ratio * scale_b[free])
        if excess.max() <= 1.0 or f == 1:
            break
        free[np.flatnonzero(free)[int(np.argmax(excess))]] = False
    estimate = start_b.copy()
    estimate[free] = x
    std_all = np.full(r, np.nan)
    std_all[free] = std
    ols_all = np.full(r, np.nan)
    ols_all[free] = ols
    A_all = (Yb / sigma[:, None, None]).reshape(-1, r)
    R_all = np.linalg.qr(A_all / np.linalg.norm(A_all, axis=0), mode='r')
    return _Fit(estimate=estimate, std=std_all, ols_std=ols_all, free=free, sigma=sigma,
                residual_ss=np.sum(res.reshape(6, -1) ** 2, axis=1) * sigma**2,
                information_root=info, condition=float(np.linalg.cond(R_all)), bandwidth=L)


def identify_states(
    start: PlatformParameters,
    state,
    observed,
    kind: str = 'motor_torques',
    rates=None,
    rank_tol: float = BASE_RANK_TOL,
    determined_ratio: float = DETERMINED_RATIO,
    poorly_determined: float = POORLY_DETERMINED_RATIO,
    poor_condition: float = POOR_EXCITATION_CONDITION,
    max_branch_iterations: int = 10,
    consistent: bool = True,
    exclude=None,
    friction_basis=None,
    hac: bool = True,
    bandwidth: float | None = None,
    branch_window: int = 0,
    rest_correction=None,
    leg_accelerations=None,
) -> IdentificationResult:
    """
    Identify the base parameters from platform states and the measured motor torques or forces.

    ``state``: the six arrays of ``inverse_dynamics`` (N samples, R_b, SI), for instance
    :meth:`LogStates.state` of the valid rows; ``observed`` (N, 6): motor torques [N m]
    (``kind='motor_torques'``) or leg forces Gamma [N] (``kind='leg_forces'``); ``rates`` (N, 6)
    optional measured leg rates [m/s] for the friction and branch terms (motor torques only).
    START supplies the known constants and the values of what the log cannot determine. Steps
    4-7 of the module docstring; ``determined_ratio`` is the largest standard deviation, in
    plausible sizes, of a base parameter the log determines, ``poorly_determined`` the largest of
    a platform or drive one in a log that is not poorly excited.

    ``exclude`` (N, 6) bool: (sample, channel) rows left out of the fit (e.g. near a standstill
    of that leg, :func:`~stewart_dynamics.identification.matched.low_speed_rows`);
    ``friction_basis`` (N, 6, 2): what the viscous and Coulomb columns multiply instead of
    ``[dl/dt, tanh(dl/dt / v_c)]`` (their matched means, motor torques only); (N, 6, 3) with the
    Stribeck column's ``exp(-(dl/dt / v_s)^2) tanh(dl/dt / v_c)`` third. The Stribeck column
    (``regressor.STRIBECK_PARAMETER``, the excess ``F_s - F_c`` at START's known ``v_s``) is
    fitted when START has the term on (:func:`~stewart_dynamics.model.drive.stribeck_on`), like
    any drive parameter; off, the 23 columns are those of before. ``hac``: standard
    deviations from the Newey-West covariance of the scores (``bandwidth`` [samples], None:
    Andrews' plug-in), else the ordinary least-squares ones (both are in the result).
    ``branch_window`` [rows] > 0 (matched efforts, efficiency below 1): a motor's rows within it
    of a change of its efficiency branch are left out too, since the matched torque there mixes
    both branches (``e`` jumps from ``1 / eta`` to ``eta``). ``rest_correction``: ``dY_F (N, 6,
    20)`` added to the force regressor: the matched mean minus the sample value of its
    acceleration-free part (:func:`identify_motor_log`). ``leg_accelerations`` (N, 6) [m/s^2]:
    what the drive's inertia column multiplies instead of the legs' accelerations of ``state``
    (a log of lengths: their own SG second derivative, exactly the matched mean; motor torques
    only).
    """
    t0 = time.perf_counter()
    if kind not in ('motor_torques', 'leg_forces'):
        raise ValueError(f"kind must be 'motor_torques' or 'leg_forces', got {kind!r}")
    with_drive = kind == 'motor_torques'
    stribeck = with_drive and drive.stribeck_on(start.actuator_static_friction)
    state = tuple(np.asarray(x, dtype=float) for x in state)
    y = np.asarray(observed, dtype=float)
    n = state[0].shape[0]
    if y.shape != (n, 6) or not np.isfinite(y).all():
        raise ValueError(f'observed must be finite with shape ({n}, 6), got {y.shape}')
    names = regressor.parameter_names(with_drive, stribeck)
    if n * 6 < 2 * len(names):
        raise ValueError(f'{n} samples are too few to identify {len(names)} parameters')
    keep = np.ones((n, 6), dtype=bool)
    if exclude is not None:
        exclude = np.asarray(exclude, dtype=bool)
        if exclude.shape != (n, 6):
            raise ValueError(f'exclude must have shape ({n}, 6), got {exclude.shape}')
        keep = ~exclude
    given_keep = keep
    counts = keep.sum(axis=0)
    if counts.min() * 6 < len(names):
        raise ValueError(f'too few rows are left per channel ({counts.tolist()}) to identify '
                         f'{len(names)} parameters')
    if friction_basis is not None:
        friction_basis = np.asarray(friction_basis, dtype=float)
        width = 3 if stribeck else 2
        if friction_basis.shape != (n, 6, width) or not np.isfinite(friction_basis).all():
            raise ValueError(f'friction_basis must be finite with shape ({n}, 6, {width}), got '
                             f'{friction_basis.shape}')
    phi_start = regressor.parameter_vector(start, with_drive, stribeck)
    scales = regressor.parameter_scales(start, with_drive, stribeck)
    t1 = time.perf_counter()
    Y_F = regressor.leg_force_regressor(start, *state)
    if rest_correction is not None:
        Y_F = Y_F + rest_correction
    timings = {'regressor': time.perf_counter() - t1}
    structural = structural_base_parameters(
        start, with_drive, center=(np.median(state[0], axis=0), state[1][n // 2]),
        stribeck=stribeck)

    phi = phi_start
    drives = None
    changes: list[int] = []
    if with_drive:
        _, kin_rates, kin_acc = regressor.leg_motion(start, *state)
        if leg_accelerations is not None:
            kin_acc = np.asarray(leg_accelerations, dtype=float)
            if kin_acc.shape != (n, 6) or not np.isfinite(kin_acc).all():
                raise ValueError('leg_accelerations must be finite with shape '
                                 f'({n}, 6), got {kin_acc.shape}')
        r_used = kin_rates if rates is None else np.asarray(rates, dtype=float)
        if r_used.shape != (n, 6) or not np.isfinite(r_used).all():
            raise ValueError(f'rates must be finite with shape ({n}, 6), got {r_used.shape}')
    timings['fit'] = 0.0
    y_ms = np.sqrt(np.mean(y**2, axis=0))
    history: list[np.ndarray] = []  # the efficiency branches of every fit, in order
    ambiguous = np.zeros((n, 6), dtype=bool)
    branch_note = None
    converged = True
    for _ in range(max(1, max_branch_iterations)):
        t1 = time.perf_counter()
        if with_drive:
            F_load = drive.load_forces(Y_F @ phi[:20], r_used, phi[21], phi[22],
                                       start.actuator_coulomb_velocity,
                                       phi[23] if stribeck else 0.0,
                                       start.actuator_stribeck_velocity)
            new = F_load * r_used >= 0.0
            if drives is not None and (new == drives).all():
                break
            seen = [k for k, old in enumerate(history) if (old == new).all()]
            if seen:
                # A cycle: the branches of the fits since then repeat. The rows whose branch
                # flips within it are at F_load dl/dt ~ 0, where the torque is continuous, so
                # leaving them out decides nothing; one more fit without them ends the loop.
                cycle = history[seen[-1]:]
                for old in cycle:
                    ambiguous |= old != new
                flips = int(ambiguous.sum())
                branch_note = ''  # resolved: the flipping rows decide nothing
                if flips > CYCLE_WARNING_SHARE * ambiguous.size:
                    branch_note = (
                        f'the efficiency branch cycled with period {len(cycle)} after '
                        f'{len(history)} fits; the {flips} rows whose branch flips '
                        f'({100 * flips / ambiguous.size:.2g} % of them) were left out and the '
                        'fit repeated once: check the efficiency in START')
            changes.append(int(np.sum(new != drives)) if drives is not None else 0)
            drives = new
            history.append(new)
            keep = given_keep & ~ambiguous
            if branch_window > 0 and start.actuator_efficiency != 1.0:
                keep = keep & ~branch_change_rows(drives, branch_window)
            counts = keep.sum(axis=0)
            Y = regressor.torque_regressor_from_forces(start, Y_F, r_used, kin_acc, drives,
                                                       stribeck, friction_basis)
        else:
            Y = Y_F
            changes.append(0)
        timings['regressor'] += time.perf_counter() - t1
        t1 = time.perf_counter()
        Rc = _compress(Y, y, keep)
        P = len(names)
        base = base_parameters(Rc[:, :, :P].reshape(-1, P), names, scales, rank_tol)
        scale_b = scales[base.independent]
        fit = _weighted_fit(Rc, counts, base.independent, base.base_vector(phi_start), scale_b,
                            determined_ratio, y_ms, full=(Y, y, keep) if hac else None,
                            bandwidth=bandwidth)
        phi = base.full_vector(fit.estimate, phi_start)
        timings['fit'] += time.perf_counter() - t1
        if not with_drive:
            break
        if branch_note is not None:
            break  # the one fit without the flipping rows after a cycle
    else:
        if with_drive:
            converged = False
            branch_note = (f'the efficiency branch did not converge in {len(history)} fits '
                           f'(max_branch_iterations); {changes[-1]} rows changed at the last')
    noise_std = np.sqrt(fit.residual_ss / np.maximum(counts - base.rank / 6.0, 1.0))
    relative_rms = np.sqrt(fit.residual_ss / counts) / np.maximum(y_ms, 1e-300)
    warnings = []
    # The Stribeck excess is reported on its own (_stribeck_warning): an excitation does not
    # determine it, slow rows do.
    s_col = len(names) - 1 if stribeck else -1
    deficit = structural.rank - base.rank - int(s_col in structural.independent
                                                and s_col not in base.independent)
    if deficit > 0:
        lost = [structural.labels[k] for k, i in enumerate(structural.independent)
                if i not in base.independent and i != s_col]
        warnings.append(f'rank {base.rank} below the structural rank {structural.rank}: the log '
                        f'does not excite {", ".join(lost) or "some combinations"}')
    if fit.condition > poor_condition:
        warnings.append(f'condition number {fit.condition:.4g} above {poor_condition:g}')
    essential = np.array([names[i].split('.')[0] in ('platform', 'drive') and i != s_col
                          for i in base.independent])
    lost = np.flatnonzero(essential & ~fit.free)
    if lost.size:
        text = ', '.join(base.labels[k] for k in lost)
        warnings.append(f'the log does not determine {text} (standard deviation above '
                        f'{determined_ratio:g} plausible sizes; held at START)')
    with np.errstate(invalid='ignore'):
        poor = np.flatnonzero(essential & fit.free & (fit.std > poorly_determined * scale_b))
    if poor.size:
        text = ', '.join(f'{base.labels[k]} ({fit.std[k] / scale_b[k]:.2g})' for k in poor)
        warnings.append(f'the log determines {text} poorly (standard deviation in plausible '
                        'sizes)')
    t1 = time.perf_counter()
    cons = cons_set = None
    if consistent:
        cons_set = consistent_parameters(start, base, fit.estimate, fit.information_root,
                                         fit.std, fit.free, with_drive)
        cons = cons_set.params
    physical = regressor.physical_values(phi, start)
    cons_text = () if cons_set is None else tuple(
        consistent_warnings(base.labels, cons_set, physical.margins))
    if stribeck:
        cons_text += _stribeck_warning(start, base, fit, s_col, scales[s_col])
    cons_text += _negative_friction_warning(base, fit)
    if branch_note:
        cons_text = (branch_note,) + cons_text
    timings['consistent'] = time.perf_counter() - t1
    timings['total'] = time.perf_counter() - t0
    return IdentificationResult(
        kind=kind, names=names, base=base, structural=structural, estimate=fit.estimate,
        std=fit.std, determined=fit.free, start=base.base_vector(phi_start),
        scale=scales[base.independent], condition=fit.condition, poorly_excited=bool(warnings),
        excitation_warnings=tuple(warnings), noise_std=noise_std, relative_rms=relative_rms,
        phi=phi, physical=physical, consistent=cons, fit_warnings=cons_text,
        consistent_base=None if cons_set is None else cons_set.base,
        consistent_deviation=None if cons_set is None else cons_set.deviation,
        consistent_margins=None if cons_set is None else cons_set.margins,
        consistent_solver=None if cons_set is None else cons_set.solver, samples=n,
        used=np.ones(n, dtype=bool), refused=np.zeros(0, dtype=int), refusal_reasons=(),
        window=None, window_seconds=None, polyorder=None, cutoff_hz=None,
        branch_iterations=len(changes), branch_changes=tuple(changes), timings=timings,
        branch_converged=converged,
        ols_std=fit.ols_std, hac_bandwidth=fit.bandwidth,
        excluded_rows=int(n * 6 - counts.sum()), rows=int(counts.sum()), kept=keep,
        branch_rows=int(np.sum(given_keep & ~keep)),
        named=essential & (~fit.free | np.isin(np.arange(fit.std.size), poor)),
    )


def _stribeck_warning(start: PlatformParameters, base, fit: _Fit, column: int,
                      size: float) -> tuple:
    """
    Return the line on a Stribeck excess ``F_s - F_c`` the rows do not determine, or ().

    Not determined (not a base parameter, or held at START) or poorly determined (standard
    deviation above its plausible size): usually ``v_s`` is below the speeds of the rows kept
    (those near a standstill are left out, ``low_speed_factor`` times ``v_c``). ``column`` the
    Stribeck column's index, ``size`` its plausible size [N].
    """
    where = np.flatnonzero(np.asarray(base.independent) == column)
    if where.size and fit.free[where[0]] and fit.std[where[0]] <= POORLY_DETERMINED_RATIO * size:
        return ()
    state = ('held at START' if not where.size or not fit.free[where[0]]
             else f'standard deviation {fit.std[where[0]]:.3g} N')
    return (f'the Stribeck excess {regressor.STRIBECK_PARAMETER.name} is not determined by the '
            f'rows of the fit ({state}): the rows near a standstill are left out, and with v_s '
            f'= {start.actuator_stribeck_velocity:g} m/s the excess acts mostly there. Keep '
            "more slow rows (identify --low-speed-factor, 0 keeps every row) or keep START's "
            'static_friction',)


def _with_log(result: IdentificationResult, states: LogStates, rows: np.ndarray, timings: dict):
    refused = np.flatnonzero(~states.fk.converged)
    return dataclasses.replace(result, **{
        'samples': states.valid.size,
        'used': rows.copy(),
        'refused': refused,
        'refusal_reasons': tuple(states.fk.reason[refused]),
        'window': states.window,
        'window_seconds': states.window_seconds,
        'polyorder': states.polyorder,
        'cutoff_hz': states.cutoff_hz,
        'timings': {**timings, **result.timings},
    })


def _negative_friction_warning(base, fit) -> tuple:
    """
    Return a line when the log's viscous or Coulomb friction is negative beyond 3 sigma.

    No drive has a negative friction; the consistent set writes 0, and the deviation warning
    names it among others. The usual causes are the pairing of efforts and states (the effort
    hold) or the torque's sign, so this says it plainly.
    """
    bad = []
    for label in ('drive.b', 'drive.Fc'):
        if label in base.labels:
            k = base.labels.index(label)
            if fit.free[k] and fit.estimate[k] < -3.0 * fit.std[k]:
                bad.append(f'{label} {fit.estimate[k]:.4g} +- {fit.std[k]:.2g}')
    if not bad:
        return ()
    return (f'the log gives a negative friction ({", ".join(bad)}), which no drive has (the '
            'file has 0): check the effort hold (--effort-hold zoh for a command held from its '
            'stamp, sample for a torque measured at it) and the torque sign',)


def identify_motor_log(
    start: PlatformParameters,
    rate: float,
    motor_positions,
    motor_torques,
    motor_velocities=None,
    window_seconds: float = DEFAULT_WINDOW_SECONDS,
    polyorder: int = DEFAULT_POLYORDER,
    initial_pose=None,
    hold: str | None = 'sample',
    low_speed_factor: float | None = LOW_SPEED_FACTOR,
    **options,
) -> IdentificationResult:
    """
    Identify the parameters from a log of motor angles and torques at a fixed rate.

    ``motor_positions`` (N, 6) theta_m [rad], ``motor_torques`` (N, 6) tau_m [N m],
    ``motor_velocities`` (N, 6) omega_m [rad/s] or None, motors 1..6, sampled at ``rate`` [Hz].
    The legs are ``l = zero_length + r s_m (theta_m - theta_0)`` with START's drive (its motor
    signs and zero offsets); measured velocities, when
    given, are the leg rates ``r omega_m`` of the friction and efficiency-branch terms (the
    kinematics uses the differentiated poses either way); without them the rates are the
    Savitzky-Golay derivatives of the legs. ``hold``: how a torque relates to its stamp
    (``'zoh'`` held to the next stamp, ``'sample'`` measured at it): the torques and the
    friction columns are taken through the differentiator's own kernel
    (:func:`~stewart_dynamics.identification.matched.matched_series`); None pairs each raw
    torque with its sample's state (a smooth log only). ``low_speed_factor``: the rows of a
    motor whose window reaches a leg speed below this many ``v_c`` are left out (None: none
    are). ``options`` go to :func:`identify_states`. Returns an :class:`IdentificationResult`
    whose ``used`` marks the samples of the fit.
    """
    t0 = time.perf_counter()
    theta = np.asarray(motor_positions, dtype=float)
    tau = np.asarray(motor_torques, dtype=float)
    if theta.ndim != 2 or theta.shape[1] != 6 or tau.shape != theta.shape:
        raise ValueError(f'motor_positions and motor_torques must both be (N, 6), got '
                         f'{theta.shape} and {tau.shape}')
    r = drive.transmission_ratio(start.actuator_screw_lead, start.actuator_gear_ratio)
    # The fit works in the leg-extending convention (motor signs +1): a mounted motor's torque
    # and speed are s_m times it.
    s_m = start.actuator_motor_signs
    tau = s_m * tau
    lengths = drive.leg_lengths(start, theta)
    states = states_from_lengths(start, lengths, rate, window_seconds, polyorder, initial_pose)
    timings = {'kinematics': time.perf_counter() - t0}
    rows = states.valid & np.isfinite(tau).all(axis=1)
    omega = None
    if motor_velocities is not None:
        omega = np.asarray(motor_velocities, dtype=float)
        if omega.shape != theta.shape:
            raise ValueError(f'motor_velocities must be {theta.shape}, got {omega.shape}')
        omega = s_m * omega
        rows &= np.isfinite(omega).all(axis=1)
    h = states.window // 2
    leg_rates = (r * omega if omega is not None
                 else savgol(lengths, states.window, polyorder, 1, 1.0 / rate))
    basis = exclude = low_speed = rest = leg_acc = None
    observed = tau
    if hold is not None:
        observed = matched_series(tau, states.window, polyorder, hold)
        rest = rest_correction(start, states, polyorder)
        # The matched mean of a leg's acceleration is the SG second derivative of its length,
        # exactly; through the platform's states it would carry the variation of the legs'
        # directions within the window, times the large reflected inertia.
        leg_acc = matched_accelerations(lengths, states.window, polyorder, 1.0 / rate)
        rows &= np.isfinite(rest).all(axis=(1, 2)) & np.isfinite(leg_acc).all(axis=1)
        # The viscous column from the lengths and rates (exact under a held torque's kinked
        # rate); the Coulomb (and Stribeck) columns' tanh is saturated on the rows kept, the
        # cubic rule holds.
        dry = regressor.friction_basis(start, leg_rates,
                                       drive.stribeck_on(start.actuator_static_friction))[..., 1:]
        basis = np.concatenate([
            matched_rates(lengths, leg_rates, states.window, polyorder, 1.0 / rate)[..., None],
            matched_series(dry, states.window, polyorder, 'sample'),
        ], axis=-1)
        rows &= np.isfinite(observed).all(axis=1) & np.isfinite(basis).all(axis=(1, 2))
    if low_speed_factor is not None:
        low_speed = low_speed_factor * start.actuator_coulomb_velocity
        exclude = low_speed_rows(leg_rates, start.actuator_coulomb_velocity,
                                 h + 1 if hold is not None else 0, low_speed_factor)
    if rows.sum() == 0:
        raise ValueError('no sample of the log is usable (forward kinematics refused them all, '
                         'they are not finite or the log is shorter than two windows)')
    rates = None if omega is None else r * omega[rows]
    result = identify_states(
        start, states.state(rows), observed[rows], 'motor_torques', rates=rates,
        exclude=None if exclude is None else exclude[rows],
        friction_basis=None if basis is None else basis[rows],
        branch_window=h + 1 if hold is not None else 0,
        rest_correction=None if rest is None else rest[rows],
        leg_accelerations=None if leg_acc is None else leg_acc[rows], **options)
    result = as_raw_noise(dataclasses.replace(result, hold=hold, low_speed=low_speed),
                          states.window, polyorder)
    return _with_log(result, states, rows, timings)


def identify_force_log(
    start: PlatformParameters,
    rate: float,
    lengths,
    forces,
    window_seconds: float = DEFAULT_WINDOW_SECONDS,
    polyorder: int = DEFAULT_POLYORDER,
    initial_pose=None,
    hold: str | None = 'sample',
    **options,
) -> IdentificationResult:
    """
    Identify the platform and leg parameters from a log of leg lengths and forces (no drive).

    ``lengths`` (N, 6) [m] and ``forces`` (N, 6) Gamma [N], legs 1..6, at ``rate`` [Hz]; as
    :func:`identify_motor_log` otherwise (``hold`` matches the forces to the window; no drive
    friction, so no rows are left out).
    """
    t0 = time.perf_counter()
    forces = np.asarray(forces, dtype=float)
    states = states_from_lengths(start, lengths, rate, window_seconds, polyorder, initial_pose)
    timings = {'kinematics': time.perf_counter() - t0}
    if forces.shape != states.valid.shape + (6,):
        raise ValueError(f'forces must be {states.valid.shape + (6,)}, got {forces.shape}')
    observed = forces
    rest = None
    if hold is not None:
        observed = matched_series(forces, states.window, polyorder, hold)
        rest = rest_correction(start, states, polyorder)
    rows = states.valid & np.isfinite(observed).all(axis=1)
    if rest is not None:
        rows &= np.isfinite(rest).all(axis=(1, 2))
        options['rest_correction'] = rest[rows]
    if rows.sum() == 0:
        raise ValueError('no sample of the log is usable')
    result = identify_states(start, states.state(rows), observed[rows], 'leg_forces',
                             **options)
    result = as_raw_noise(dataclasses.replace(result, hold=hold), states.window, polyorder)
    return _with_log(result, states, rows, timings)

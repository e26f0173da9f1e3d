"""
The public model: :class:`PlatformModel` computes the inverse dynamic model of the paper, eq. (97).

Inputs of every call are batches, batch axis first, in the base frame R_b, SI units:

=====================  ======  ===================================================
argument               shape   meaning
=====================  ======  ===================================================
position               (N, 3)  p_C, the platform origin C [m]
orientation            (N, 4)  unit quaternion (x, y, z, w) of R_p in R_b
linear_velocity        (N, 3)  v_C = dp_C/dt [m/s]
angular_velocity       (N, 3)  omega [rad/s]
linear_acceleration    (N, 3)  a_C = dv_C/dt [m/s^2]
angular_acceleration   (N, 3)  alpha = domega/dt [rad/s^2]
=====================  ======  ===================================================

Outputs are ``(N, 6)`` arrays, legs in order 1..6, and a conditioning measure ``(N,)``: the leg
motion and the actuator forces (eq. 97), the motor of each leg (drive model,
:mod:`stewart_dynamics.model.drive`), the passive joint angles
(:func:`~stewart_dynamics.model.kinematics.base_joint_angles`,
:func:`~stewart_dynamics.model.kinematics.platform_joint_angles`) and their cosines; see
:class:`InverseDynamicsResult` and ``docs/drive.md``. The caller names the outputs it reads
(``outputs=``, :data:`OUTPUT_FIELDS`); the others are not computed (``None``). The leg motion,
the forces and the conditioning (:data:`CORE_FIELDS`) are always computed.
"""

from __future__ import annotations

from dataclasses import dataclass
import logging
from pathlib import Path
from typing import Any, Iterable, Mapping, NamedTuple, Optional

import numpy as np

from stewart_dynamics.model import drive, dynamics, forward_kinematics as fk, kinematics
from stewart_dynamics.model.kinematics import (
    MIN_LEG_LENGTH,
    QUATERNION_NORM_TOL,
    SINGULAR_CONDITION,
    U_JOINT_SINGULARITY_TOL,
)
from stewart_dynamics.model.parameters import PlatformParameters

__all__ = [
    'PlatformModel',
    'InverseDynamicsResult',
    'OUTPUT_FIELDS',
    'CORE_FIELDS',
    'QUATERNION_NORM_TOL',
    'condition_number',
]

_log = logging.getLogger(__name__)

# The compiled kernel is optional at import time; asking for it without numba fails loudly.
try:
    from stewart_dynamics.model import _kernel
except ImportError:  # pragma: no cover - numba is a pinned requirement of the venv
    _kernel = None


@dataclass(frozen=True)
class InverseDynamicsResult:
    """
    Joint-space outputs of :meth:`PlatformModel.inverse_dynamics`, legs in order 1..6.

    Attributes
    ----------
    lengths: (N, 6) leg lengths l_i = |A_i B_i| [m].
    rates: (N, 6) dl_i/dt [m/s].
    accelerations: (N, 6) d2l_i/dt2 [m/s^2].
    forces: (N, 6) actuator forces Gamma_i along n_i [N]; positive extends the leg. The
        rigid-body force of eq. (97): the drive model does not change it.
    condition: (N,) homogenised Frobenius condition number of the inverse Jacobian (see
        :func:`condition_number`); 1 is isotropic, it grows without bound near a singularity.
    motor_positions: (N, 6) motor angles theta_m = s_m (l_i - zero_length) / r + theta_0 [rad],
        with r = screw_lead / (2 pi gear_ratio) [m/rad], s_m = actuator.motor_signs[i] (+1 or
        -1) and theta_0 = actuator.zero_offsets[i] [rad].
    motor_velocities: (N, 6) omega_m = s_m (dl_i/dt) / r [rad/s].
    motor_torques: (N, 6) tau_m = J_m alpha_m + s_m r F_load / eta when the motor drives the
        load (F_load dl_i/dt >= 0), J_m alpha_m + s_m r F_load eta when the load back-drives it
        [N m]; F_load = Gamma_i + drive.friction_forces (viscous, Coulomb, Stribeck), alpha_m
        = s_m (d2l_i/dt2) / r.
    motor_currents: (N, 6) tau_m / torque_constant [A].
    base_joint_angles: (N, 6) U-joint angles angle(n_i, a_i) in [0, pi] [rad].
    platform_joint_angles: (N, 6) S-joint angles angle(n_i, R c_i) in [0, pi] [rad].
    base_joint_cosines: (N, 6) cos(base_joint_angles) = n_i . a_i [-] (no arctangent).
    platform_joint_cosines: (N, 6) cos(platform_joint_angles) = n_i . R c_i [-].

    With s_m = +1 positive motor quantities extend the leg. The fields after ``condition`` are
    ``None`` when the call did not request them (``outputs=`` of
    :meth:`PlatformModel.inverse_dynamics`). With the numba backend all (N, 6) fields are views
    into one buffer filled by the kernel.

    """

    lengths: np.ndarray
    rates: np.ndarray
    accelerations: np.ndarray
    forces: np.ndarray
    condition: np.ndarray
    motor_positions: Optional[np.ndarray] = None
    motor_velocities: Optional[np.ndarray] = None
    motor_torques: Optional[np.ndarray] = None
    motor_currents: Optional[np.ndarray] = None
    base_joint_angles: Optional[np.ndarray] = None
    platform_joint_angles: Optional[np.ndarray] = None
    base_joint_cosines: Optional[np.ndarray] = None
    platform_joint_cosines: Optional[np.ndarray] = None


def condition_number(J_inv: np.ndarray, L_char: float) -> np.ndarray:
    """
    Homogenised Frobenius condition number of the inverse Jacobian (eq. 9), (N, 6, 6) -> (N,).

    The angular columns of ``J_inv`` carry metres, the linear ones none; dividing the angular
    columns by a characteristic length ``L_char`` (the RMS platform-anchor radius) makes the matrix
    dimensionless, ``J_h = J_inv diag(1/L, 1/L, 1/L, 1, 1, 1)``. The measure is
    ``kappa = ||J_h||_F ||J_h^-1||_F / 6``, which is >= 1, equals 1 for an isotropic matrix and
    bounds the 2-norm condition number: ``kappa_2 / 6 <= kappa <= kappa_2``.
    """
    J_h = J_inv.copy()
    J_h[..., :3] /= L_char
    return (
        np.linalg.norm(J_h, axis=(-2, -1)) * np.linalg.norm(np.linalg.inv(J_h), axis=(-2, -1))
    ) / 6.0


class PlatformModel:
    """
    Inverse (and forward) dynamic model of a 6-UPS Gough-Stewart platform.

    ``backend``: ``"numpy"`` runs the reference implementation
    (:mod:`stewart_dynamics.model.dynamics`); ``"numba"`` the compiled kernel
    (:mod:`stewart_dynamics.model._kernel`), compiled here by a warm-up call so that no compilation
    happens on the first real setpoint; ``"auto"`` (default) picks numba when it is installed and
    logs a warning otherwise. Both give the same numbers to round-off.

    The model is immutable: a parameter change builds a new model.
    """

    def __init__(self, params: PlatformParameters, backend: str = 'auto'):
        if not isinstance(params, PlatformParameters):
            raise TypeError(
                'params must be a PlatformParameters (see PlatformParameters.from_yaml)'
            )
        if backend not in ('auto', 'numpy', 'numba'):
            raise ValueError(f"backend must be 'auto', 'numpy' or 'numba', got {backend!r}")
        if backend == 'auto':
            if _kernel is None:
                _log.warning(
                    'numba is not installed: using the NumPy reference '
                    '(much slower per setpoint: docs/benchmarks.md)'
                )
            backend = 'numpy' if _kernel is None else 'numba'
        if backend == 'numba' and _kernel is None:
            raise ImportError("backend='numba' needs the numba package (pip install numba)")
        self._params = params
        self._backend = backend
        #: characteristic length [m] of the conditioning measure: RMS platform-anchor radius
        self.characteristic_length = kinematics.characteristic_length(params.platform_anchors)
        self._A = params.base_anchors
        self._b = params.platform_anchors
        self._plan_all = _output_plan(OUTPUT_FIELDS)
        self._plans = {None: self._plan_all}
        if backend == 'numba':
            p = params
            self._constants = _kernel.pack_constants(
                p.base_anchors,
                p.platform_anchors,
                self.characteristic_length,
                p.gravity,
                [
                    p.cylinder_mass,
                    p.cylinder_com,
                    *p.cylinder_inertia,
                    p.piston_mass,
                    p.piston_com,
                    *p.piston_inertia,
                    p.piston_inertia_length_coeff,
                    p.piston_inertia_length_ref,
                ],
                [p.platform_mass, *p.platform_com, *p.platform_inertia],
                QUATERNION_NORM_TOL,
                MIN_LEG_LENGTH,
                U_JOINT_SINGULARITY_TOL,
                SINGULAR_CONDITION,
                p.base_joint_axes,
                p.platform_joint_axes,
                [
                    drive.transmission_ratio(p.actuator_screw_lead, p.actuator_gear_ratio),
                    drive.reflected_inertia(
                        p.actuator_rotor_inertia, p.actuator_screw_inertia, p.actuator_gear_ratio
                    ),
                    p.actuator_viscous_friction,
                    p.actuator_coulomb_friction,
                    p.actuator_coulomb_velocity,
                    p.actuator_efficiency,
                    p.actuator_torque_constant,
                    p.actuator_zero_length,
                    *p.actuator_motor_signs,
                    *p.actuator_zero_offsets,
                    drive.stribeck_amplitude(
                        p.actuator_static_friction, p.actuator_coulomb_friction
                    ),
                    p.actuator_stribeck_velocity,
                ],
            )
            self._warm_up()

    # --- construction ----------------------------------------------------------------------------
    @classmethod
    def from_yaml(cls, path: str | Path, node: str, backend: str = 'auto') -> 'PlatformModel':
        """Build a model from the model parameters a parameter file gives the ROS node ``node``."""
        return cls(PlatformParameters.from_yaml(path, node), backend=backend)

    @classmethod
    def from_parameters(cls, values: Mapping[str, Any], backend: str = 'auto') -> 'PlatformModel':
        """Build a model from a flat ``{ros_parameter_name: value}`` dict (missing: defaults)."""
        return cls(PlatformParameters.from_flat_dict(values), backend=backend)

    @property
    def params(self) -> PlatformParameters:
        """Return the validated parameters of this model."""
        return self._params

    @property
    def backend(self) -> str:
        """``"numba"`` or ``"numpy"``."""
        return self._backend

    def _warm_up(self) -> None:
        z = np.zeros((1, 3))
        q = np.array([[0.0, 0.0, 0.0, 1.0]])
        # A pose high above the base anchors keeps every leg well defined for any geometry.
        p = (self._A.mean(0) - self._b.mean(0) + [0.0, 0.0, 1.0])[None, :]
        try:
            self._run_kernel(self._plan_all, p, q, z, z, z, z)
        except ValueError:
            # The call compiled the kernel, which is all the warm-up is for. Valid but extreme
            # parameters (e.g. a subnormal transmission ratio) can overflow even here; the
            # setpoints will then be refused one by one, the model itself is fine.
            pass

    # --- inverse dynamics ------------------------------------------------------------------------
    def inverse_dynamics(
        self,
        position, orientation, linear_velocity, angular_velocity, linear_acceleration,
        angular_acceleration,
        outputs: Optional[Iterable[str]] = None,
    ) -> InverseDynamicsResult:
        """
        Eqs. (3)-(97) and the drive: leg motion, forces, motors and joint angles of N setpoints.

        Arguments are described in the module docstring (shapes (N, 3) and (N, 4), frame R_b, SI).
        ``outputs``: the names of :data:`OUTPUT_FIELDS` the caller reads (a tuple or frozenset
        is looked up once and remembered); ``None`` (default) computes every field. The fields of
        :data:`CORE_FIELDS` and ``condition`` are always computed; every other field not named
        is ``None`` in the result, and costs nothing. Quaternions within
        :data:`QUATERNION_NORM_TOL` of unit norm are normalised. Raises ValueError for wrong
        shapes, non-finite numbers, a bad quaternion, a degenerate leg (length below
        :data:`~stewart_dynamics.model.kinematics.MIN_LEG_LENGTH`), a U-joint singularity, a
        singular inverse Jacobian or an unknown output name; it never returns NaN (in a computed
        field).
        The fields of the result are listed in :class:`InverseDynamicsResult`.
        """
        try:
            plan = self._plans[outputs]  # None: every output
        except (KeyError, TypeError):
            plan = self._plan(outputs)
        numba = self._backend == 'numba'
        args = _check_inputs(
            position, orientation, linear_velocity, angular_velocity, linear_acceleration,
            angular_acceleration,
            check_finite=not numba,
        )
        if numba:
            return self._run_kernel(plan, *args)
        return self._inverse_dynamics_numpy(plan, *args)

    def _plan(self, outputs) -> '_OutputPlan':
        """Plan a request not seen before; remember it when it is hashable."""
        plan = _output_plan(outputs)
        try:
            self._plans[outputs] = plan
        except TypeError:  # not hashable (a list): planned again at every call
            pass
        return plan

    def _run_kernel(self, plan: '_OutputPlan', p, q, v, w, a, al) -> InverseDynamicsResult:
        n = p.shape[0]
        out = np.empty((len(plan.names), n, 6))  # rows: plan.names
        cond = np.empty(n)
        status = np.empty(n, dtype=np.int64)
        if _kernel.inverse_dynamics_batch(
            self._constants, p, q, v, w, a, al, plan.flags, out, cond, status
        ):
            k = int(np.flatnonzero(status)[0])
            raise ValueError(_status_message(int(status[k]), k, q[k]))
        return _result_from_buffer(plan, out, cond)

    def _inverse_dynamics_numpy(
        self, plan: '_OutputPlan', p, q, v, w, a, al
    ) -> InverseDynamicsResult:
        want = set(plan.names)
        R = kinematics.quaternion_to_rotation(kinematics.normalize_quaternions(q))
        with np.errstate(over='ignore', invalid='ignore'):
            kin = kinematics.segment_kinematics(self._A, self._b, p, R, v, w, a, al)
        J_inv = kinematics.inverse_jacobian(kin.r_b, kin.n)
        try:
            cond = condition_number(J_inv, self.characteristic_length)
        except np.linalg.LinAlgError:
            cond = np.full(p.shape[0], np.inf)  # exactly singular somewhere; located below
        bad = ~(cond <= SINGULAR_CONDITION)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise ValueError(_status_message(5, k, q[k]))
        fields = {}
        with np.errstate(
            over='ignore', invalid='ignore'
        ):  # overflow is detected below and raised as ValueError
            wrench = dynamics.total_wrench(self._params, kin, R, w, a, al)
            Gamma = dynamics.actuator_forces(J_inv, wrench)
            lengths, rates, acc = kin.l, kin.Q_dot[..., 0], kin.Q_ddot[..., 0]
            if want & set(_DRIVE_FIELDS):
                motors = drive.drive_state(self._params, lengths, rates, acc, Gamma)
                fields.update(zip(_DRIVE_FIELDS, (
                    motors.positions, motors.velocities, motors.torques, motors.currents
                )))
        axes_b, axes_c = self._params.base_joint_axes, self._params.platform_joint_axes
        joints = {
            'base_joint_angles': lambda: kinematics.base_joint_angles(kin.n, axes_b),
            'platform_joint_angles': lambda: kinematics.platform_joint_angles(kin.n, R, axes_c),
            'base_joint_cosines': lambda: kinematics.base_joint_cosines(kin.n, axes_b),
            'platform_joint_cosines': lambda: kinematics.platform_joint_cosines(kin.n, R, axes_c),
        }
        fields.update({name: f() for name, f in joints.items() if name in want})
        fields.update(lengths=lengths, rates=rates, accelerations=acc, forces=Gamma)
        result = InverseDynamicsResult(
            condition=cond, **{name: fields[name] for name in plan.names}
        )
        computed = [fields[name] for name in plan.names]
        finite = np.isfinite(np.concatenate(computed, axis=1)).all(1)
        if not finite.all():  # finite inputs can still overflow (e.g. |omega| ~ 1e160)
            raise ValueError(_status_message(6, int(np.flatnonzero(~finite)[0]), q[0]))
        return result

    # --- forward kinematics ----------------------------------------------------------------------
    def forward_kinematics(
        self,
        lengths,
        position_guess,
        orientation_guess,
        *,
        tol: float = fk.FK_LENGTH_TOL,
        max_iterations: int = fk.FK_MAX_ITERATIONS,
        max_condition: float = fk.FK_MAX_CONDITION,
    ):
        """
        Return the platform poses that give the leg lengths: ``(positions, orientations)``.

        ``lengths`` (N, 6) [m], legs 1..6; ``position_guess`` (N, 3) p_C in R_b [m] and
        ``orientation_guess`` (N, 4) unit quaternions (x, y, z, w) of R_p in R_b: one starting
        pose per sample (for a log, the previous sample's pose). Newton iteration on the inverse
        kinematics (eqs. 3-5) with the inverse Jacobian (eq. 9) and rotation updates
        ``q <- exp(dtheta / 2) q`` on SO(3) (:mod:`stewart_dynamics.model.forward_kinematics`).
        Returns ``positions`` (N, 3) [m] and ``orientations`` (N, 4) (x, y, z, w) with ``w >=
        0``, whose inverse kinematics reproduces ``lengths`` to ``tol`` (default 1e-12 m). Raises
        ValueError for a ``tol`` below the round-off of the lengths (``8 eps max L``), naming
        the first sample for bad shapes or non-finite input, and where a sample
        does not converge within ``max_iterations`` or reaches a pose whose conditioning
        (:func:`condition_number`) exceeds ``max_condition`` (default 1e6: the lengths no longer
        determine the pose). The solution is the assembly mode the guess leads to.
        """
        sol = fk.solve_forward_kinematics(
            self._A,
            self._b,
            self.characteristic_length,
            lengths,
            position_guess,
            orientation_guess,
            tol=tol,
            max_iterations=max_iterations,
            max_condition=max_condition,
        )
        if not sol.converged.all():
            k = int(np.flatnonzero(~sol.converged)[0])
            raise ValueError(
                f'forward kinematics, sample {k}: {sol.reason[k]} '
                f'(leg residual {sol.residual[k]:.3g} m)'
            )
        return sol.positions, sol.orientations

    # --- task-space inertia and forward dynamics -------------------------------------------------
    def task_space_inertia(self, position, orientation) -> np.ndarray:
        """
        Task-space inertia ``Lambda`` (N, 6, 6) about C in R_b for ``dV = [alpha; a_C]``.

        ``J_inv^t Gamma = Lambda dV + b``; see
        :func:`stewart_dynamics.model.dynamics.task_space_inertia`. Depends on the pose only (the
        piston inertia depends on the leg length).
        """
        z = np.zeros(np.shape(position))
        p, q, *_ = _check_inputs(position, orientation, z, z, z, z)
        R = kinematics.quaternion_to_rotation(kinematics.normalize_quaternions(q))
        kin = kinematics.segment_kinematics(self._A, self._b, p, R, z, z, z, z)
        return dynamics.task_space_inertia(self._params, kin, R)

    def forward_dynamics(self, position, orientation, linear_velocity, angular_velocity, forces):
        """
        Compute the platform accelerations produced by actuator forces.

        The inverse of :meth:`inverse_dynamics`.
        ``forces`` (N, 6) [N]; the state arguments as for :meth:`inverse_dynamics`. Solves
        ``Lambda dV = J_inv^t Gamma - b``, with ``b`` the wrench of eqs. (88)-(96) at zero
        acceleration. Returns ``(linear_acceleration, angular_acceleration)``, each (N, 3) in R_b
        [m/s^2, rad/s^2]. Uses the NumPy reference.
        """
        z = np.zeros(np.shape(position))
        p, q, v, w, _, _ = _check_inputs(
            position, orientation, linear_velocity, angular_velocity, z, z
        )
        forces = _as_batch('forces', forces, 6, p.shape[0])
        R = kinematics.quaternion_to_rotation(kinematics.normalize_quaternions(q))
        kin = kinematics.segment_kinematics(self._A, self._b, p, R, v, w, z, z)
        J_inv = kinematics.inverse_jacobian(kin.r_b, kin.n)
        bias = dynamics.total_wrench(self._params, kin, R, w, z, z)
        Lambda = dynamics.task_space_inertia(self._params, kin, R)
        rhs = np.einsum('nji,nj->ni', J_inv, forces) - bias
        V_dot = np.linalg.solve(Lambda, rhs[..., None])[..., 0]
        return V_dot[:, 3:], V_dot[:, :3]

    def __repr__(self) -> str:
        return f'PlatformModel(backend={self._backend!r}, params={self._params!r})'


#: The (N, 6) fields of :class:`InverseDynamicsResult` (the names ``outputs=`` takes), in the
#: order of the class, which is the kernel's row order (``_kernel.OUTPUT_FIELDS``; the kernel
#: needs numba, which is optional: the assertion below keeps the two in step).
OUTPUT_FIELDS = tuple(f for f in InverseDynamicsResult.__dataclass_fields__ if f != 'condition')
#: The fields computed whatever is requested (with ``condition``): the model itself.
CORE_FIELDS = OUTPUT_FIELDS[:4]
_DRIVE_FIELDS = OUTPUT_FIELDS[4:8]
if _kernel is not None:
    assert _kernel.OUTPUT_FIELDS == OUTPUT_FIELDS and _kernel.CORE_FIELDS == CORE_FIELDS


class _OutputPlan(NamedTuple):
    """A request of outputs: the kernel's ``flags`` and the names of the computed fields."""

    flags: int
    names: tuple


def _output_plan(outputs: Iterable[str]) -> _OutputPlan:
    """Check the requested names (:data:`OUTPUT_FIELDS`) and plan them, the core fields added."""
    want = set(outputs)
    if isinstance(outputs, str) or not want <= set(OUTPUT_FIELDS) | {'condition'}:
        unknown = [outputs] if isinstance(outputs, str) else sorted(
            want - set(OUTPUT_FIELDS) - {'condition'}
        )
        raise ValueError(
            f'outputs: unknown output {unknown[0]!r}; the outputs are {", ".join(OUTPUT_FIELDS)}'
        )
    names = tuple(f for f in OUTPUT_FIELDS if f in CORE_FIELDS or f in want)
    flags = sum(1 << j for j, f in enumerate(OUTPUT_FIELDS) if f in names)
    return _OutputPlan(flags, names)


def _result_from_buffer(
    plan: _OutputPlan, out: np.ndarray, condition: np.ndarray
) -> InverseDynamicsResult:
    """
    Wrap the kernel's buffer ``out`` (M, N, 6), rows ``plan.names``, and ``condition`` (N,).

    The fields are the row views of ``out`` (no copy); one not requested is not set, so it reads
    the class attribute the dataclass default leaves, ``None`` (``getattr``, ``repr``,
    ``dataclasses.fields`` and equality see the same object as the constructor builds). The frozen
    dataclass ``__init__`` sets each of the 13 fields through ``object.__setattr__``, which
    costs a sizeable part of a single-setpoint call; filling the instance dict directly gives the
    same object (the class has no ``__post_init__``) at a fraction of that. The NumPy path uses
    the ordinary constructor.
    """
    result = object.__new__(InverseDynamicsResult)
    fields = result.__dict__
    fields.update(zip(plan.names, out))
    fields['condition'] = condition
    return result  # a field not requested reads its class default, None


def _status_message(status: int, k: int, q: np.ndarray) -> str:
    reasons = {
        1: 'non-finite number in the setpoint',
        2: f'orientation quaternion norm {np.linalg.norm(q):.6g} is not within '
        f'{QUATERNION_NORM_TOL:g} of 1',
        3: f'a leg is shorter than {MIN_LEG_LENGTH:g} m; its direction is undefined',
        4: "a leg is aligned with the U joint's first axis (base y): U-joint singularity",
        5: f'the inverse Jacobian is singular (conditioning above {SINGULAR_CONDITION:g}: '
        'platform singularity)',
        6: 'the result is not finite (the inputs are too large for double precision)',
    }
    return f'setpoint {k}: {reasons[status]}'


def _as_batch(
    name: str, x, width: int, n: int | None = None, check_finite: bool = True
) -> np.ndarray:
    """Return ``x`` as a C-contiguous float64 (N, width) array (the kernel's only layout)."""
    a = np.ascontiguousarray(x, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != width or (n is not None and a.shape[0] != n):
        want = f'({"N" if n is None else n}, {width})'
        raise ValueError(f'{name} must have shape {want}, got {a.shape}')
    if check_finite and not np.isfinite(a).all():
        k = int(np.flatnonzero(~np.isfinite(a).all(axis=1))[0])
        raise ValueError(f'{name}: setpoint {k} contains a non-finite number')
    return a


def _check_inputs(
    position, orientation, linear_velocity, angular_velocity, linear_acceleration,
    angular_acceleration,
    check_finite: bool = True,
):
    p = _as_batch('position', position, 3, None, check_finite)
    n = p.shape[0]
    return (
        p,
        _as_batch('orientation', orientation, 4, n, check_finite),
        _as_batch('linear_velocity', linear_velocity, 3, n, check_finite),
        _as_batch('angular_velocity', angular_velocity, 3, n, check_finite),
        _as_batch('linear_acceleration', linear_acceleration, 3, n, check_finite),
        _as_batch('angular_acceleration', angular_acceleration, 3, n, check_finite),
    )

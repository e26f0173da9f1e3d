"""
Identification of the inertial and friction parameters from a log of the machine moving.

The inverse dynamic model is linear in its inertial and friction parameters
(:mod:`stewart_dynamics.model.regressor`): ``tau_m = Y_tau(state) phi`` per motor, or
``Gamma = Y_F(state) phi`` per leg. The geometry and the drive's kinematic constants (lead, gear
ratio, efficiency, zero length, torque constant, smoothing speed) are those of START, the parameter
set the caller gives, and are taken as known. From a log at a fixed rate:

1. leg lengths from the motor angles, ``l = zero_length + r theta_m`` (known drive kinematics);
2. the platform pose of every sample by forward kinematics, warm started along the log
   (:func:`stewart_dynamics.model.forward_kinematics.solve_forward_kinematics_series`); samples
   where it does not converge or the pose is singular are refused and reported;
3. the twist and acceleration by a Savitzky-Golay differentiator (zero phase, :func:`savgol`, with
   weights computed on a scaled abscissa) on the pose series:
   ``v_C = dp/dt``, ``a_C = d2p/dt2``, ``omega = 2 vec(dq/dt q^*)``,
   ``alpha = 2 vec(d2q/dt2 q^*)``;
   the window spans ``window_seconds`` (default 0.1 s, so ``round(0.1 rate)`` samples, odd) with a
   polynomial of order 6; half a window at each end of every run of valid samples is dropped;
4. the regressor of every sample, stacked (6 N rows, one per motor and sample); the torques, the
   friction columns and the acceleration-free part of the regressor are taken through the
   differentiator's own kernel (the SG acceleration is an exact kernel mean of the true one,
   :func:`matched_series`; the viscous column's from the lengths and rates,
   :func:`~stewart_dynamics.identification.matched.matched_rates`; the drive's inertia column
   multiplies the SG second derivative of the lengths), and a motor's rows whose window
   reaches a leg speed below a few ``v_c`` (or an efficiency-branch change) are left out
   (:func:`low_speed_rows`);
5. the base parameters: QR with column pivoting of the stacked regressor, its columns scaled by
   the plausible size of each parameter (``regressor.parameter_scales``), gives the rank
   (tolerance :data:`BASE_RANK_TOL` on ``|R_kk| / |R_00|``); the base parameters are the first
   independent columns in the order of the parameter vector, each with the combination of
   dependent parameters it absorbs (:class:`BaseParameters`); the condition number is that of the
   equilibrated base regressor;
6. least squares on the base parameters, first unweighted, then weighted per motor by the inverse
   of that motor's residual standard deviation; the Newey-West covariance of the scores
   (:func:`hac_covariance`, Bartlett weights, Andrews' bandwidth) gives the standard deviation of
   each estimate, since the residuals of a log are correlated in time. A base parameter whose
   standard deviation exceeds :data:`DETERMINED_RATIO` (10) times its plausible size is not
   determined by the log and is held at START's value; if START is within one plausible size of the
   truth, this biases the estimates correlated with it by at most about a tenth of their standard
   deviation. For motor torques the efficiency branch (``/ eta`` where the motor drives the load,
   ``* eta`` where it is back-driven) depends on the sign of ``F_load dl/dt``, which depends on the
   parameters: it is taken from START, then from each new estimate, until it no longer changes. The
   log is reported poorly excited when its rank is below the structural rank, its condition number
   above :data:`POOR_EXCITATION_CONDITION` or a platform or drive base parameter has a standard
   deviation above :data:`POORLY_DETERMINED_RATIO` (1) times its plausible size;
7. a physically consistent parameter set near the estimate, as one convex problem
   (:mod:`.consistent`): weighted least squares on the parameter vector (in standard
   deviations of the estimate) subject to each body's pseudo-inertia being positive
   semidefinite, ``k``, friction and rotor inertia >= 0, with a small pull to START in
   plausible sizes for what the log does not determine; then once more with the model's own
   platform (principal inertia in R_p). Its distance to the estimate is reported per base
   parameter and every base parameter moved by more than 3 standard deviations is named.

``docs/identification.md`` describes the method and the figures of the synthetic tests.
The steps live in submodules, re-exported here: :mod:`.log_states` (1-3), :mod:`.base` (5),
:mod:`.estimation` (4, 6), :mod:`.consistent` (7), :mod:`.matched` (4, 6) and :mod:`.result`.
"""

from stewart_dynamics.identification.base import (
    base_parameters,
    BASE_RANK_TOL,
    BaseParameters,
    regressor_condition,
    structural_base_parameters,
)
from stewart_dynamics.identification.consistent import (
    consistent_parameters,
)
from stewart_dynamics.identification.estimation import (
    DETERMINED_RATIO,
    identify_force_log,
    identify_motor_log,
    identify_states,
    POOR_EXCITATION_CONDITION,
    POORLY_DETERMINED_RATIO,
)
from stewart_dynamics.identification.log_states import (
    DEFAULT_POLYORDER,
    DEFAULT_WINDOW_SECONDS,
    LogStates,
    savgol,
    savgol_coefficients,
    savgol_window,
    StateArrays,
    states_from_lengths,
)
from stewart_dynamics.identification.matched import (
    hac_covariance,
    low_speed_rows,
    matched_series,
)
from stewart_dynamics.identification.result import (
    IdentificationResult,
)

__all__ = [
    'BASE_RANK_TOL', 'POOR_EXCITATION_CONDITION', 'DETERMINED_RATIO', 'POORLY_DETERMINED_RATIO',
    'DEFAULT_WINDOW_SECONDS', 'DEFAULT_POLYORDER', 'savgol_window', 'savgol_coefficients',
    'savgol', 'LogStates', 'StateArrays', 'states_from_lengths', 'BaseParameters',
    'base_parameters', 'structural_base_parameters', 'IdentificationResult', 'identify_states',
    'identify_motor_log', 'identify_force_log', 'consistent_parameters', 'regressor_condition',
    'matched_series', 'low_speed_rows', 'hac_covariance',
]

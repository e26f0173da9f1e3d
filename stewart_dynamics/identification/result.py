"""
What an identification found: :class:`IdentificationResult` and its report.

Built by :func:`stewart_dynamics.identification.identify_states`; all per-channel arrays
are legs/motors 1..6, SI units.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from stewart_dynamics.identification.base import BaseParameters
from stewart_dynamics.model import regressor
from stewart_dynamics.model.parameters import PlatformParameters

__all__ = [
    'IdentificationResult',
]

#: The unit of every regressor parameter, the optional Stribeck excess included.
_UNITS = {p.name: p.unit
          for p in regressor.TORQUE_PARAMETERS + (regressor.STRIBECK_PARAMETER,)}


@dataclass(frozen=True)
class IdentificationResult:
    """
    Everything :func:`identify_states` found; all per-channel arrays are legs/motors 1..6.

    * ``kind``: ``'motor_torques'`` [N m] or ``'leg_forces'`` [N]; ``names`` (P,) the parameters.
    * ``base``: :class:`BaseParameters` of the log; ``structural``: those of the model itself
      (:func:`structural_base_parameters`).
    * ``estimate`` (r,) the base parameters (SI units of the representative parameter), ``std``
      (r,) their standard deviations, ``determined`` (r,) bool: False for a base parameter the
      log leaves undetermined (``std`` above ``determined_ratio`` times its plausible size
      ``scale``), which is then held at START's value (``std`` NaN); ``start`` (r,) START's base
      parameters; ``scale`` (r,) the plausible sizes
      (:func:`~stewart_dynamics.model.regressor.parameter_scales` of the representatives).
    * ``condition``: condition number of the column-equilibrated weighted base regressor.
    * ``poorly_excited`` and ``excitation_warnings`` (why): rank below the structural rank,
      condition above :data:`POOR_EXCITATION_CONDITION`, or a platform or drive base parameter
      undetermined or with a standard deviation above :data:`POORLY_DETERMINED_RATIO` times its
      plausible size (the leg parameters have small effects and often are poorly determined;
      that does not make the log poorly excited).
    * ``noise_std`` (6,) residual standard deviation per channel after the weighted fit (the
      weights are the inverse of the unweighted fit's), ``relative_rms`` (6,) residual RMS over
      signal RMS per channel.
    * ``phi`` (P,) the full vector: base parameters from the log, dependent ones from START.
    * ``physical``: :class:`~stewart_dynamics.model.regressor.PhysicalValues` of ``phi`` (the
      one-to-one map, unconstrained).
    * ``consistent``: a physically consistent PlatformParameters reproducing the estimate
      (:func:`consistent_parameters`), ``consistent_base`` (r,) its base parameters and
      ``consistent_deviation`` (r,) their distance to the estimate in standard deviations
      (NaN where not determined), ``consistent_margins`` the smallest pseudo-inertia eigenvalue
      of each body of the written set (> 0), ``consistent_solver`` the conic solver used,
      ``fit_warnings`` the lines the user must read besides the excitation warnings (a base
      parameter of the written set further than 3 standard deviations from its estimate, named;
      an estimate no rigid body has; an efficiency-branch iteration that cycled or did not
      converge).
    * ``samples`` N, ``used`` (N,) bool the samples that entered the fit, ``refused`` (k,) the
      samples the forward kinematics refused and ``refusal_reasons`` (k,) why.
    * ``window`` [samples], ``window_seconds``, ``polyorder``, ``cutoff_hz``: the differentiator
      (None when the states were given).
    * ``branch_iterations`` fits until the efficiency branch stopped changing, ``branch_changes``
      how many (sample, motor) branches changed at each (the first against START's);
      ``branch_converged`` False when it did not stop (a cycle that persisted, or the cap).
    * ``timings`` seconds per stage.
    * ``ols_std`` (r,) the ordinary least-squares standard deviations ``s^2 (A^t A)^-1`` (``std``
      is the HAC one unless the fit was asked for OLS), ``hac_bandwidth`` the Newey-West
      bandwidth [samples] (None without HAC); ``rows`` the (sample, channel) rows of the fit,
      ``excluded_rows`` those left out (near a standstill, ``low_speed`` [m/s] the speed below
      which a leg's rows within a window were excluded, None when none were); ``hold`` how the
      efforts were matched to the differentiator's window (``'zoh'``, ``'sample'``, None for
      :func:`identify_states` on given states); ``kept`` (n, 6) bool the rows of the fit among
      the ``used`` samples, ``branch_rows`` how many of the excluded ones were left out for a
      change of the efficiency branch within their window.
    * ``named`` (r,) bool: the base parameters the excitation warnings name (a platform or drive
      parameter not determined, or determined poorly), None when unknown.
    """

    kind: str
    names: tuple
    base: BaseParameters
    structural: BaseParameters
    estimate: np.ndarray
    std: np.ndarray
    determined: np.ndarray
    start: np.ndarray
    scale: np.ndarray
    condition: float
    poorly_excited: bool
    excitation_warnings: tuple
    noise_std: np.ndarray
    relative_rms: np.ndarray
    phi: np.ndarray
    physical: regressor.PhysicalValues
    consistent: PlatformParameters | None
    consistent_base: np.ndarray | None
    consistent_deviation: np.ndarray | None
    samples: int
    used: np.ndarray
    refused: np.ndarray
    refusal_reasons: tuple
    window: int | None
    window_seconds: float | None
    polyorder: int | None
    cutoff_hz: float | None
    branch_iterations: int
    branch_changes: tuple
    timings: dict = field(default_factory=dict)
    ols_std: np.ndarray | None = None
    hac_bandwidth: float | None = None
    excluded_rows: int = 0
    rows: int = 0
    hold: str | None = None
    low_speed: float | None = None
    kept: np.ndarray | None = None
    branch_rows: int = 0
    named: np.ndarray | None = None
    consistent_margins: dict | None = None
    consistent_solver: str | None = None
    fit_warnings: tuple = ()
    branch_converged: bool = True

    def summary(self) -> dict:
        """
        Return the result as plain Python data (JSON or YAML ready).

        Keys: ``kind``, ``samples``, ``used``, ``refused`` (list of ``[index, reason]``),
        ``window`` and ``window_seconds``, ``condition``, ``rank`` and ``structural_rank``,
        ``poorly_excited``, ``warnings``, ``noise_std`` (per channel), ``relative_rms``,
        ``base`` (list of dicts: ``label``, ``estimate``, ``std`` (None if not determined),
        ``start``, ``consistent``, ``deviation`` (in standard deviations), ``unit``),
        ``consistent`` (the flat ROS parameter dict of the consistent set, or None), ``margins``
        and ``consistent_margins`` (pseudo-inertia margins per body of the estimate and of the
        consistent set), ``fit_warnings``, ``timings``, ``hold``, ``rows``,
        ``excluded_rows``,
        ``low_speed`` and ``hac_bandwidth``.
        """
        unit = _UNITS
        base = []
        for k, label in enumerate(self.base.labels):
            base.append({
                'label': label,
                'estimate': float(self.estimate[k]),
                'std': float(self.std[k]) if self.determined[k] else None,
                'start': float(self.start[k]),
                'consistent': (None if self.consistent_base is None
                               else float(self.consistent_base[k])),
                'deviation': (None if self.consistent_deviation is None
                              or not np.isfinite(self.consistent_deviation[k])
                              else float(self.consistent_deviation[k])),
                'unit': unit[self.names[self.base.independent[k]]],
            })
        return {
            'kind': self.kind,
            'samples': int(self.samples),
            'used': int(np.sum(self.used)),
            'refused': [[int(k), str(r)] for k, r in zip(self.refused, self.refusal_reasons)],
            'window': self.window,
            'window_seconds': self.window_seconds,
            'condition': float(self.condition),
            'rank': int(self.base.rank),
            'structural_rank': int(self.structural.rank),
            'poorly_excited': bool(self.poorly_excited),
            'warnings': list(self.excitation_warnings),
            'noise_std': [float(x) for x in self.noise_std],
            'relative_rms': [float(x) for x in self.relative_rms],
            'base': base,
            'consistent': None if self.consistent is None else self.consistent.to_flat_dict(),
            'margins': {k: float(v) for k, v in self.physical.margins.items()},
            'consistent_margins': (None if self.consistent_margins is None else
                                   {k: float(v) for k, v in self.consistent_margins.items()}),
            'fit_warnings': list(self.fit_warnings),
            'timings': {k: float(v) for k, v in self.timings.items()},
            'hold': self.hold,
            'rows': int(self.rows),
            'excluded_rows': int(self.excluded_rows),
            'low_speed': self.low_speed,
            'hac_bandwidth': self.hac_bandwidth,
        }

    def table(self) -> str:
        """
        Return the base parameters as a plain-text table.

        One row per base parameter: label, estimate, standard deviation, relative standard
        deviation ``rel`` = std / max(|estimate|, plausible size ``scale``) (``START`` where the
        log does not determine it: held at START's value), START's value, the consistent set's
        value, its distance ``dev`` to the estimate in standard deviations, unit; then a line
        saying what ``rel`` and ``dev`` are and the bodies' pseudo-inertia margins; with the
        Stribeck excess, a line with the static friction ``F_s = F_c + (F_s - F_c)`` [N] of the
        consistent set (written as ``actuator.static_friction``) and START's known ``v_s``. The
        plausible size keeps ``rel`` finite and meaningful for a parameter that is zero (a
        product of inertia, a centred mass).
        """
        unit = _UNITS
        rows = [f'{"base parameter":52s} {"estimate":>12s} {"std":>10s} {"rel":>8s} '
                f'{"START":>12s} {"consistent":>12s} {"dev":>6s} unit']
        for k, label in enumerate(self.base.labels):
            est, sd = self.estimate[k], self.std[k]
            if self.determined[k]:
                rel = f'{100 * sd / max(abs(est), self.scale[k]):7.2f}%'
                sd_text = f'{sd:10.3g}'
            else:
                rel, sd_text = '   START', '         -'
            cons = '' if self.consistent_base is None else f'{self.consistent_base[k]:12.6g}'
            dev = (self.consistent_deviation[k] if self.consistent_deviation is not None
                   else np.nan)
            dev_text = f'{dev:+6.2f}' if np.isfinite(dev) else '     -'
            name = self.names[self.base.independent[k]]
            rows.append(f'{label[:52]:52s} {est:12.6g} {sd_text} {rel} '
                        f'{self.start[k]:12.6g} {cons:>12s} {dev_text} {unit[name]}')
        rows.append('rel: std / max(|estimate|, plausible size); dev: (consistent - estimate) '
                    '/ std')
        margins = ', '.join(f'{b} {v:.3g}' for b, v in self.physical.margins.items())
        line = ('pseudo-inertia margins (smallest eigenvalue, < 0: no rigid body): estimate '
                + margins)
        if self.consistent_margins is not None:
            line += '; consistent ' + ', '.join(f'{b} {v:.3g}'
                                                for b, v in self.consistent_margins.items())
        rows.append(line)
        if regressor.STRIBECK_PARAMETER.name in self.names and self.consistent is not None:
            c = self.consistent
            rows.append(f'Stribeck: static friction F_s = F_c + (F_s - F_c) = '
                        f'{c.actuator_static_friction:.6g} N written '
                        f'(actuator.static_friction); v_s = {c.actuator_stribeck_velocity:g} '
                        "m/s known (START's)")
        return '\n'.join(rows)

    def method(self) -> str:
        """Return one line: the matching of the efforts, the rows left out, the covariance."""
        parts = []
        if self.hold is not None:
            parts.append(f'efforts matched to the {self.window}-sample window ({self.hold})')
        if self.low_speed is not None:
            share = self.excluded_rows / max(self.rows + self.excluded_rows, 1)
            text = (f'{self.excluded_rows} of {self.rows + self.excluded_rows} rows '
                    f'({100 * share:.1f} %) left out near a standstill (|dl/dt| < '
                    f'{self.low_speed:.3g} m/s within the window)')
            if self.branch_rows:
                text += f', {self.branch_rows} of them across an efficiency-branch change'
            parts.append(text)
        if self.hac_bandwidth is not None:
            ratio = self.std / self.ols_std
            parts.append(f'std: Newey-West (Bartlett kernel, bandwidth {self.hac_bandwidth:.1f} '
                         f'samples), {np.nanmin(ratio):.3g} to {np.nanmax(ratio):.3g} x the '
                         'naive OLS std')
        else:
            parts.append('std: ordinary least squares')
        return 'fit: ' + '; '.join(parts)

#!/usr/bin/env python3
"""
The residual floor of the demo's closed-loop logs with and without the Stribeck column (issue 20).

Usage: ``.venv/bin/python benchmarks/bench_stribeck_floor.py LOG_FF LOG_PD [--params FILE]``,
with the logs of ``make demo`` (``demo_output/closed_loop_ff``, ``closed_loop_pd``) or of
``stewart-dynamics simulate bags/paper_trajectory`` with and without ``--no-feedforward``.

Prints the figures of ``docs/identification.md`` (worked example 1): START's residual as
``identify`` computes it (:func:`~stewart_dynamics.identification.log.predict_log`), then an
ordinary least-squares fit of the 23-column regressor and of the 24-column one (the Stribeck
excess ``F_s - F_c`` at a given ``v_s``) on the fit log, with its residual on both logs, once on
every row and once without the rows slower than 5 mm/s (``identify``'s default exclusion), and
START with only the fitted excess added, through the model.
"""

from __future__ import annotations

import argparse

import numpy as np

from stewart_dynamics import identification
from stewart_dynamics.feedforward.param_file import load_config
from stewart_dynamics.identification.log import held_to_midpoints, predict_log, read_joint_log
from stewart_dynamics.model import drive, regressor as rg
from stewart_dynamics.paths import default_params

#: Stribeck speeds tried [m/s]
SPEEDS = (0.0001, 0.0002, 0.0003, 0.0005, 0.0007, 0.001, 0.002, 0.005, 0.01, 0.02)


def _rows(path, start):
    """Return the log (midpoints), the states of its valid samples and their torques."""
    log = held_to_midpoints(read_joint_log(path, start))
    lengths = drive.leg_lengths(start, log.positions)
    states = identification.states_from_lengths(start, lengths, log.rate,
                                                identification.DEFAULT_WINDOW_SECONDS,
                                                identification.DEFAULT_POLYORDER)
    return log, states.state(states.valid), log.efforts[states.valid]


def _relative(residual, measured) -> float:
    return float(np.sqrt(np.mean(residual**2) / np.mean(measured**2)))


def _lstsq(Y, y, keep):
    """Column-equilibrated least squares of ``Y[keep] phi = y[keep]``."""
    A = Y[keep]
    s = np.linalg.norm(A, axis=0)
    s[s == 0] = 1.0
    phi, *_ = np.linalg.lstsq(A / s, y[keep], rcond=1e-10)
    return phi / s


def main() -> None:
    """Print the residuals; see the module docstring."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('fit_log')
    ap.add_argument('validation_log')
    ap.add_argument('--params', default=str(default_params()))
    args = ap.parse_args()
    start = load_config(args.params).params
    fit_log, fit_state, fit_y = _rows(args.fit_log, start)
    val_log, val_state, val_y = _rows(args.validation_log, start)
    print(f'START (identify residual): fit {100 * predict_log(start, fit_log, start).rms:.3f} %, '
          f'validation {100 * predict_log(start, val_log, start).rms:.3f} %')
    rates = rg.leg_motion(start, *fit_state)[1]
    selections = (('every row', np.ones(fit_y.shape, bool)),
                  ('|dl/dt| >= 5 mm/s', np.abs(rates) >= 0.005))
    for label, keep in selections:
        Y = rg.motor_torque_regressor(start, *fit_state)
        phi = _lstsq(Y, fit_y, keep)
        Yv = rg.motor_torque_regressor(start, *val_state)
        print(f'[{label}] 23 columns: fit {100 * _relative(Y @ phi - fit_y, fit_y):.3f} %, '
              f'validation {100 * _relative(Yv @ phi - val_y, val_y):.3f} %, '
              f'F_c {phi[22]:.3f} N')
        for v_s in SPEEDS:
            p = start.replace(actuator_stribeck_velocity=v_s)
            Y = rg.motor_torque_regressor(p, *fit_state, stribeck=True)
            seen = np.abs(Y[..., 23][keep]).max() / np.abs(Y[..., 23]).max()
            if seen < 1e-3:
                print(f'[{label}] 24 columns, v_s {1e3 * v_s:g} mm/s: the column is at most '
                      f'{seen:.1e} of its peak on these rows: F_s - F_c not determined')
                continue
            phi = _lstsq(Y, fit_y, keep)
            Yv = rg.motor_torque_regressor(p, *val_state, stribeck=True)
            line = (f'[{label}] 24 columns, v_s {1e3 * v_s:g} mm/s: fit '
                    f'{100 * _relative(Y @ phi - fit_y, fit_y):.3f} %, validation '
                    f'{100 * _relative(Yv @ phi - val_y, val_y):.3f} %, F_c {phi[22]:.3f} N, '
                    f'F_s - F_c {phi[23]:.4g} N')
            if keep.all():
                rest = fit_y - Y[..., :23] @ rg.parameter_vector(start)
                excess = float(np.sum(Y[..., 23] * rest) / np.sum(Y[..., 23] ** 2))
                q = p.replace(actuator_static_friction=start.actuator_coulomb_friction + excess)
                line += (f'; START + F_s - F_c {excess:.4g} N alone (model): fit '
                         f'{100 * predict_log(q, fit_log, start).rms:.3f} %, validation '
                         f'{100 * predict_log(q, val_log, start).rms:.3f} %')
            print(line)


if __name__ == '__main__':
    main()

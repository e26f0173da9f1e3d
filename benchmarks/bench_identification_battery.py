#!/usr/bin/env python3
"""
The identification's battery of test machines (issue 20): coverage and prediction, full length.

Usage: ``.venv/bin/python benchmarks/bench_identification_battery.py [--duration 40]
[--machines 0,1,2,3] [--json OUT] [--plant-step 1e-3]``.

For each machine of ``test/support/identification_battery.py`` (the MuJoCo plant in closed loop
along START's excitation), noise-free and with the issue's sensor noise: the condition number,
the largest |z| = |estimate - truth| / std over the base parameters the log determines, the
share within 1, 2 and 3 sigma, the largest distance of the written set from the estimate [sigma],
and the written file's RMS error on an unseen motion (motor torques, leg forces) against the
truth's model. The figures go to docs/identification.md (the table of test machines).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys
import time

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'test' / 'support'))

import identification_battery as battery  # noqa: E402, I100

from stewart_dynamics.simulation.plant import PlantOptions  # noqa: E402, I100


def main() -> int:
    """Run the battery and print one line per machine and log."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--duration', type=float, default=40.0, help='log length [s]')
    parser.add_argument('--machines', default='0,1,2,3', help='indices into the battery')
    parser.add_argument('--json', help='write the figures to this file')
    parser.add_argument('--plant-step', type=float, default=1e-3,
                        help="the plant's largest step [s] (the noise-free logs need 0.25 ms: "
                             'docs/identification.md)')
    args = parser.parse_args()
    rows = []
    machines = battery.machines()
    options = PlantOptions(max_timestep=args.plant_step)
    for i in (int(k) for k in args.machines.split(',')):
        m = machines[i]
        for noisy in (False, True):
            t0 = time.perf_counter()
            log = battery.record(m, args.duration, noisy, options=options)
            t1 = time.perf_counter()
            o = battery.identify(m, log)
            t2 = time.perf_counter()
            r = o.result
            z = np.abs(o.z[np.isfinite(o.z)])
            dev = np.abs(r.consistent_deviation[np.isfinite(r.consistent_deviation)])
            worst = r.base.labels[int(np.nanargmax(np.abs(o.z)))]
            row = {
                'machine': m.name, 'noisy': noisy, 'rate': m.rate, 'condition': r.condition,
                'determined': int(r.determined.sum()), 'rank': int(r.base.rank),
                'max_z': float(z.max()), 'worst': worst,
                'within': [float(np.mean(z <= k)) for k in (1, 2, 3)],
                'max_deviation': float(dev.max()),
                'torque_error': o.torque_error, 'force_error': o.force_error,
                'fit_warnings': list(r.fit_warnings),
                'simulate_s': t1 - t0, 'identify_s': t2 - t1,
                'z': {lab: float(v) for lab, v in zip(r.base.labels, o.z)},
            }
            rows.append(row)
            print(f'{m.name:38s} {"noisy" if noisy else "clean":5s} cond {r.condition:6.1f} '
                  f'max|z| {row["max_z"]:6.2f} ({worst}) within 1/2/3 sigma '
                  f'{"/".join(f"{100 * w:.0f}%" for w in row["within"])} '
                  f'max dev {row["max_deviation"]:.2f} torque {100 * o.torque_error:.3f}% '
                  f'force {100 * o.force_error:.3f}% ({t2 - t1:.1f} s)', flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())

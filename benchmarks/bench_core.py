#!/usr/bin/env python3
"""
Benchmark of the inverse dynamic model core: single-setpoint latency, batch throughput, one core.

Usage: ``make bench`` or ``.venv/bin/python benchmarks/bench_core.py [--batch 100000] [--single
20000]``.

Reports medians (timings on a shared 2-core machine are noisy) and, as baselines measured in the
same run, the NumPy reference and an empty numba call with the same argument list (the dispatch
floor). The process is pinned to one core and BLAS to one thread before NumPy is imported.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time

os.environ.setdefault('OMP_NUM_THREADS', '1')
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
os.environ.setdefault('NUMBA_NUM_THREADS', '1')
if hasattr(os, 'sched_setaffinity'):
    os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})

import numba  # noqa: E402
import numpy as np  # noqa: E402

from stewart_dynamics import PlatformModel, PlatformParameters  # noqa: E402


@numba.njit(cache=True)
def _empty_kernel(c, p, q, v, w, a, al, out, cond, status):  # same signature as the real kernel
    return 0


def setpoints(n: int, seed: int = 0):
    """Random setpoints near the home pose (m, rad, SI), as in the tests."""
    rng = np.random.default_rng(seed)
    p = np.array([0.0, 0.0, 0.78]) + rng.uniform(-0.05, 0.05, (n, 3))
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    ang = rng.uniform(-0.25, 0.25, n)
    q = np.concatenate([axis * np.sin(ang / 2)[:, None], np.cos(ang / 2)[:, None]], axis=1)
    return (p, q, *(rng.normal(size=(n, 3)) for _ in range(4)))


def single_latency(fn, args, n: int) -> np.ndarray:
    """Per-call wall time [s] of ``fn`` on one setpoint at a time, ``n`` calls."""
    rows = [tuple(x[k % x.shape[0]:k % x.shape[0] + 1] for x in args) for k in range(n)]
    out = np.empty(n)
    for k, row in enumerate(rows):
        t0 = time.perf_counter()
        fn(*row)
        out[k] = time.perf_counter() - t0
    return out


def batch_rate(fn, args, repeats: int) -> float:
    """Median setpoints per second of ``fn`` on the whole batch."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn(*args)
        times.append(time.perf_counter() - t0)
    return args[0].shape[0] / float(np.median(times))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--batch', type=int, default=100_000, help='batch size N (default 100000)')
    ap.add_argument(
        '--single', type=int, default=20_000, help='single-setpoint calls (default 20000)'
    )
    ap.add_argument('--repeats', type=int, default=7, help='batch repetitions (default 7)')
    args = ap.parse_args(argv)

    params = PlatformParameters.default()
    t0 = time.perf_counter()
    fast = PlatformModel(params, backend='numba')
    build = time.perf_counter() - t0
    ref = PlatformModel(params, backend='numpy')

    batch = setpoints(args.batch)
    one = setpoints(1000, seed=1)
    fast.inverse_dynamics(*one)  # first real call after construction: must not compile
    c = fast._constants
    empty = np.empty((4, 1, 6)), np.empty(1), np.empty(1, dtype=np.int64)
    _empty_kernel(c, *(x[:1] for x in one), *empty)

    lat_fast = single_latency(fast.inverse_dynamics, one, args.single)
    lat_ref = single_latency(ref.inverse_dynamics, one, max(args.single // 20, 200))
    lat_empty = single_latency(lambda *r: _empty_kernel(c, *r, *empty), one, args.single)
    rate_fast = batch_rate(fast.inverse_dynamics, batch, args.repeats)
    rate_ref = batch_rate(ref.inverse_dynamics, tuple(x[: args.batch // 10] for x in batch), 3)

    us = 1e6
    print(
        f'machine: {platform.machine()} {platform.processor() or ""} '
        f'python {platform.python_version()} '
        f'numpy {np.__version__} numba {numba.__version__}, pinned to 1 core'
    )
    print(f'model construction (numba kernel load/compile + warm-up): {build:.2f} s')
    print('single setpoint, PlatformModel.inverse_dynamics with (1, .) arrays:')
    print(
        f'  numba kernel      median {np.median(lat_fast) * us:7.2f} us   '
        f'p99 {np.percentile(lat_fast, 99) * us:7.2f} us'
        f'   (target <= 25 us median)'
    )
    print(
        f'  NumPy reference   median {np.median(lat_ref) * us:7.2f} us   '
        f'p99 {np.percentile(lat_ref, 99) * us:7.2f} us'
    )
    print(
        f'  empty numba call  median {np.median(lat_empty) * us:7.2f} us   '
        '(dispatch floor, same arguments)'
    )
    print(f'  ratio reference / kernel: {np.median(lat_ref) / np.median(lat_fast):.0f}x')
    print(f'batch N = {args.batch}:')
    print(f'  numba kernel      {rate_fast / 1e6:6.3f} M setpoints/s   (target >= 1.0 M/s)')
    print(f'  NumPy reference   {rate_ref / 1e6:6.3f} M setpoints/s   (N = {args.batch // 10})')
    print(f'  ratio kernel / reference: {rate_fast / rate_ref:.0f}x')
    return 0


if __name__ == '__main__':
    sys.exit(main())

#!/usr/bin/env python3
"""
Benchmark of the inverse dynamic model core against a baseline tree, timed alternately in one run.

Usage: ``make bench`` or ``.venv/bin/python benchmarks/bench_core.py [--baseline REF|DIR]
[--rounds 5] [--batch 100000] [--single 20000]``.

Two worker processes, pinned to the same core with BLAS on one thread, each import
``stewart_dynamics`` from their own tree: this one and the baseline (by default the commit before
the drive model and the joint angles came in, :data:`BASELINE_COMMIT`, extracted once with ``git
archive`` into ``build/bench_baseline/``). The parent asks them in turn, round after round (the
order swapped every round), for:

* single setpoint: the median time of ``PlatformModel.inverse_dynamics`` on (1, .) arrays;
* batch: setpoints per second on one (N, .) batch (median of the repetitions);

each with the outputs of the node's default configuration (the leg outputs and the joint-limit
check's cosines: ``FeedforwardConfig.model_outputs``) and with every output, and for this tree
alone each output on its own on top of the core (what every output costs). Reported: the median
over the rounds and the ratio of the medians, this tree / baseline. The baseline computes only
its own four leg outputs whatever is asked. The NumPy reference and the dispatch floor (an empty
numba call with the kernel's arguments) are measured once, in this tree.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
from pathlib import Path
import platform
import subprocess
import sys
import time

os.environ.setdefault('OMP_NUM_THREADS', '1')
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
os.environ.setdefault('NUMBA_NUM_THREADS', '1')
if hasattr(os, 'sched_setaffinity'):
    os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
#: The main line's last commit before "Merge drive" (the drive model and the joint angles).
BASELINE_COMMIT = '53f0417a807e0530bb6959503b912da9f3cb6250'
#: The node's default configuration reads these besides the core (FeedforwardConfig.model_outputs
#: of the default parameter file; the worker of this tree checks that they agree).
NODE_DEFAULT = ('base_joint_cosines', 'platform_joint_cosines')


def setpoints(n: int, seed: int = 0):
    """Random setpoints near the home pose (m, rad, SI), as in the tests."""
    rng = np.random.default_rng(seed)
    p = np.array([0.0, 0.0, 0.78]) + rng.uniform(-0.05, 0.05, (n, 3))
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    ang = rng.uniform(-0.25, 0.25, n)
    q = np.concatenate([axis * np.sin(ang / 2)[:, None], np.cos(ang / 2)[:, None]], axis=1)
    return (p, q, *(rng.normal(size=(n, 3)) for _ in range(4)))


#: Single calls timed together on the ``cpu`` clock (its reading is a system call).
BLOCK = 100


def single_latency(fn, args, n: int, kwargs, clock: str = 'wall') -> np.ndarray:
    """
    Time [s] of ``fn(*row, **kwargs)`` on one setpoint at a time, ``n`` calls.

    ``wall``: each call on ``perf_counter``; ``cpu``: the thread's CPU time per call of each block
    of :data:`BLOCK` calls (time the scheduler gave to other processes is not counted).
    """
    rows = [tuple(x[k % x.shape[0]:k % x.shape[0] + 1] for x in args) for k in range(n)]
    gc.collect()
    gc.disable()
    try:
        if clock == 'cpu':
            out = np.empty(max(n // BLOCK, 1))
            for b in range(out.shape[0]):
                block = rows[b * BLOCK:(b + 1) * BLOCK]
                t0 = time.thread_time()
                for row in block:
                    fn(*row, **kwargs)
                out[b] = (time.thread_time() - t0) / len(block)
            return out
        out = np.empty(n)
        for k, row in enumerate(rows):
            t0 = time.perf_counter()
            fn(*row, **kwargs)
            out[k] = time.perf_counter() - t0
    finally:
        gc.enable()
    return out


def batch_rate(fn, args, repeats: int, kwargs, clock: str = 'wall') -> float:
    """Median setpoints per second of ``fn(*args, **kwargs)`` on the whole batch."""
    now = time.thread_time if clock == 'cpu' else time.perf_counter
    times = []
    gc.collect()
    for _ in range(repeats):
        t0 = now()
        fn(*args, **kwargs)
        times.append(now() - t0)
    return args[0].shape[0] / float(np.median(times))


# --- worker (one per tree) --------------------------------------------------------------------
def worker() -> int:
    """Answer JSON requests on stdin, one per line, with one JSON line each on stdout."""
    import inspect

    import numba

    import stewart_dynamics
    from stewart_dynamics import PlatformModel, PlatformParameters

    params = PlatformParameters.default()
    t0 = time.perf_counter()
    fast = PlatformModel(params, backend='numba')
    build = time.perf_counter() - t0
    requests = 'outputs' in inspect.signature(fast.inverse_dynamics).parameters
    if requests:  # the node's default request, from its configuration
        from stewart_dynamics.feedforward.config import FeedforwardConfig

        config = FeedforwardConfig.from_values({})
        assert set(config.model_outputs) == set(NODE_DEFAULT), config.model_outputs
    data = {}
    hello = {
        'tree': str(Path(stewart_dynamics.__file__).resolve().parents[1]),
        'requests': requests,
        'build_s': build,
        'numpy': np.__version__,
        'numba': numba.__version__,
    }
    print(json.dumps(hello), flush=True)
    for line in sys.stdin:
        req = json.loads(line)
        if req['op'] == 'quit':
            break
        kwargs = {}
        if requests and req.get('outputs') is not None:
            kwargs = {'outputs': tuple(req['outputs'])}
        key = (req['op'], req['n'])
        if key not in data:
            data[key] = setpoints(req['n'], seed=1 if req['op'] == 'single' else 0)
        if req['op'] == 'single':
            lat = single_latency(
                fast.inverse_dynamics, data[key], req['calls'], kwargs, req['clock']
            )
            reply = {'median': float(np.median(lat)), 'min': float(np.min(lat))}
        elif req['op'] == 'batch':
            times = [
                req['n'] / batch_rate(fast.inverse_dynamics, data[key], 1, kwargs, req['clock'])
                for _ in range(req['repeats'])
            ]
            reply = {'rate': req['n'] / float(np.median(times)), 'best': req['n'] / min(times)}
        else:  # 'reference': the NumPy reference and the dispatch floor, once
            reply = _reference(params, fast, req)
        print(json.dumps(reply), flush=True)
    return 0


def _reference(params, fast, req):
    import numba

    from stewart_dynamics import PlatformModel

    @numba.njit
    def empty(c, p, q, v, w, a, al, flags, out, cond, status):  # the kernel's argument list
        return 0

    one = setpoints(1000, seed=1)
    c = fast._constants
    bufs = np.empty((6, 1, 6)), np.empty(1), np.empty(1, dtype=np.int64)
    empty(c, *(x[:1] for x in one), 0, *bufs)
    floor = single_latency(lambda *r: empty(c, *r, 0, *bufs), one, req['calls'], {})
    ref = PlatformModel(params, backend='numpy')
    lat = single_latency(ref.inverse_dynamics, one, max(req['calls'] // 20, 200), {})
    batch = setpoints(req['n'] // 10)
    return {
        'floor': float(np.median(floor)),
        'numpy_single': float(np.median(lat)),
        'numpy_rate': batch_rate(ref.inverse_dynamics, batch, 3, {}),
    }


class Worker:
    """A worker process over one tree (``PYTHONPATH`` = the tree)."""

    def __init__(self, tree: Path):
        env = dict(os.environ, PYTHONPATH=str(tree))
        self.proc = subprocess.Popen(
            [sys.executable, str(Path(__file__).resolve()), '--worker'],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            env=env,
            cwd=str(tree),
            text=True,
        )
        self.hello = json.loads(self.proc.stdout.readline())
        if Path(self.hello['tree']) != tree.resolve():
            raise RuntimeError(f'worker imported {self.hello["tree"]}, not {tree}')

    def ask(self, **req):
        """Send one request; return its reply."""
        self.proc.stdin.write(json.dumps(req) + '\n')
        self.proc.stdin.flush()
        return json.loads(self.proc.stdout.readline())

    def close(self):
        """Stop the worker."""
        self.proc.stdin.write(json.dumps({'op': 'quit'}) + '\n')
        self.proc.stdin.flush()
        self.proc.wait(timeout=30)


def baseline_tree(spec: str) -> Path:
    """Return a tree of ``spec``: a directory as it is, or a commit extracted with git archive."""
    if Path(spec).is_dir():
        return Path(spec).resolve()
    sha = subprocess.run(
        ['git', '-C', str(ROOT), 'rev-parse', '--verify', spec + '^{commit}'],
        check=True, capture_output=True, text=True,
    ).stdout.strip()
    tree = ROOT / 'build' / 'bench_baseline' / sha
    if not (tree / 'stewart_dynamics' / '__init__.py').exists():
        tree.mkdir(parents=True, exist_ok=True)
        archive = subprocess.run(
            ['git', '-C', str(ROOT), 'archive', sha, 'stewart_dynamics', 'config'],
            check=True, capture_output=True,
        ).stdout
        subprocess.run(['tar', '-x', '-C', str(tree)], input=archive, check=True)
    return tree


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--baseline', default=BASELINE_COMMIT,
                    help='baseline commit or directory (default: the commit before the drive)')
    ap.add_argument('--rounds', type=int, default=5, help='alternating rounds (default 5)')
    ap.add_argument('--batch', type=int, default=100_000, help='batch size N (default 100000)')
    ap.add_argument('--single', type=int, default=20_000,
                    help='single-setpoint calls per measurement (default 20000)')
    ap.add_argument('--repeats', type=int, default=5, help='batch repetitions (default 5)')
    ap.add_argument('--clock', choices=('wall', 'cpu'), default='wall',
                    help="wall (default): elapsed time; cpu: the worker thread's CPU time, "
                    'which leaves out the time other processes had the core (a loaded machine)')
    ap.add_argument('--worker', action='store_true', help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        return worker()

    from stewart_dynamics.model.model import CORE_FIELDS, OUTPUT_FIELDS

    base = Worker(baseline_tree(args.baseline))
    cur = Worker(ROOT)
    assert cur.hello['requests'], 'this tree has no outputs= request'
    h = cur.hello
    load = os.getloadavg()[0] if hasattr(os, 'getloadavg') else float('nan')
    print(
        f'machine: {platform.machine()} {platform.processor() or ""} python '
        f'{platform.python_version()} numpy {h["numpy"]} numba {h["numba"]}, pinned to 1 core, '
        f'load {load:.1f}'
    )
    print(f'this tree: {cur.hello["tree"]} (model construction {cur.hello["build_s"]:.2f} s)')
    print(f'baseline:  {base.hello["tree"]} (model construction {base.hello["build_s"]:.2f} s)')

    compared = {'node default': list(NODE_DEFAULT), 'all outputs': None}
    # each output alone on top of the core (lengths, rates, accelerations, forces, condition)
    alone = {'core only': []}
    alone.update({name: [name] for name in OUTPUT_FIELDS if name not in CORE_FIELDS})
    single = {(who, k): [] for who in ('base', 'cur') for k in compared}
    single.update({('cur', k): [] for k in alone})
    rate = {key: [] for key in single}
    fastest = {key: [] for key in single}  # (fastest single call or block [s], best rate [1/s])
    workers = {'base': base, 'cur': cur}
    for rnd in range(args.rounds):
        order = ('base', 'cur') if rnd % 2 == 0 else ('cur', 'base')
        for name, outputs in list(compared.items()) + list(alone.items()):
            for who in order:
                if (who, name) not in single:
                    continue
                w = workers[who]
                one = w.ask(
                    op='single', n=1000, calls=args.single, outputs=outputs, clock=args.clock
                )
                many = w.ask(
                    op='batch', n=args.batch, repeats=args.repeats, outputs=outputs,
                    clock=args.clock,
                )
                single[who, name].append(one['median'])
                rate[who, name].append(many['rate'])
                fastest[who, name].append((one['min'], many['best']))
        print(f'  round {rnd + 1}/{args.rounds} done', flush=True)
    ref = cur.ask(op='reference', n=args.batch, calls=args.single)
    base.close()
    cur.close()

    def med(x):
        return float(np.median(x))

    us = 1e6
    per = 'call' if args.clock == 'wall' else f'block of {BLOCK} call'
    print(f'\n{args.clock} clock; medians of {args.rounds} alternating rounds; single = median '
          f'over the {per}s of {args.single} calls, batch N = {args.batch} = median of '
          f'{args.repeats} calls')
    print(f'{"":24s} {"single [us]":>22s} {"batch [M setpoints/s]":>28s}')
    print(f'{"":24s} {"baseline":>7s} {"now":>7s} {"ratio":>6s} '
          f'{"baseline":>9s} {"now":>7s} {"ratio":>6s}   (single target <= 1.15x, batch >= 0.9x)')
    for name in compared:
        sb, sc = med(single['base', name]), med(single['cur', name])
        rb, rc = med(rate['base', name]), med(rate['cur', name])
        print(f'{name:24s} {sb * us:7.2f} {sc * us:7.2f} {sc / sb:5.2f}x '
              f'{rb / 1e6:9.3f} {rc / 1e6:7.3f} {rc / rb:5.2f}x')
    print('median of the per-round ratios now / baseline (each pair timed back to back):')
    for name in compared:
        s = [c / b for c, b in zip(single['cur', name], single['base', name])]
        r = [c / b for c, b in zip(rate['cur', name], rate['base', name])]
        print(f'  {name:22s} single {med(s):.2f}x (rounds {min(s):.2f}..{max(s):.2f}), '
              f'batch {med(r):.2f}x (rounds {min(r):.2f}..{max(r):.2f})')
    print('fastest over all rounds (the least disturbed; a check of the medians on a loaded '
          'machine), now / baseline:')
    for name in compared:
        sb = min(x[0] for x in fastest['base', name])
        sc = min(x[0] for x in fastest['cur', name])
        rb = max(x[1] for x in fastest['base', name])
        rc = max(x[1] for x in fastest['cur', name])
        print(f'  {name:22s} single {sb * us:.2f} -> {sc * us:.2f} us ({sc / sb:.2f}x), batch '
              f'{rb / 1e6:.3f} -> {rc / 1e6:.3f} M/s ({rc / rb:.2f}x)')
    print('\nwhat each output costs (this tree, that output alone on top of the core; the extra '
          'is the median over the rounds of the difference to the core of the same round):')
    print(f'{"":24s} {"single [us]":>12s} {"+us":>6s} {"batch [ns/setpoint]":>20s} {"+ns":>6s}')
    core_s, core_t = single['cur', 'core only'], [1e9 / x for x in rate['cur', 'core only']]
    for name in list(alone) + list(compared):
        s, t = single['cur', name], [1e9 / x for x in rate['cur', name]]
        extra = extra_t = ''
        if name != 'core only':
            extra = f'{med([a - b for a, b in zip(s, core_s)]) * us:+6.2f}'
            extra_t = f'{med([a - b for a, b in zip(t, core_t)]):+6.0f}'
        best_s = min(x[0] for x in fastest['cur', name])
        best_t = 1e9 / max(x[1] for x in fastest['cur', name])
        print(f'{name:24s} {med(s) * us:12.2f} {extra:>6s} {med(t):20.0f} {extra_t:>6s}'
              f'   fastest {best_s * us:5.2f} us {best_t:5.0f} ns')
    print(f'\nNumPy reference: single {ref["numpy_single"] * us:.1f} us, batch '
          f'{ref["numpy_rate"] / 1e6:.3f} M setpoints/s (N = {args.batch // 10}); '
          f'empty numba call with the kernel\'s arguments {ref["floor"] * us:.2f} us')
    return 0


if __name__ == '__main__':
    sys.exit(main())

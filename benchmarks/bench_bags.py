#!/usr/bin/env python3
"""
Benchmark of bag reading/writing at the speed of the disk (issue 9), stage by stage, one core.

Usage: ``.venv/bin/python benchmarks/bench_bags.py [--seconds 300] [--minutes 60] [--repeat 3]
[--stages raw,replay,decode,encode]``.

Generates a three-topic setpoint bag (PoseStamped, TwistStamped, AccelStamped at ``--rate`` Hz,
valid setpoints near the home pose, rosbag2 MCAP with zstd chunks as tools.bags writes it) in a
temporary directory, then runs each stage in its own subprocess (so each has its own peak RSS) on
the same input, ``--repeat`` times in turn (raw, replay, ..., raw, replay, ...), in one run:

* ``raw``: ``rosbags`` iterating the raw records of the input (the reference: no decoding), wall
  time of the work only;
* ``replay``: ``stewart-dynamics replay IN --output OUT`` end to end, process start included (the
  issue's figure: at most 5x ``raw``, goal 3x), its peak RSS (the child's ``ru_maxrss``);
* ``decode``: :class:`~stewart_dynamics.bags.BagSource` chunks + the vectorised CDR decode
  (:func:`stewart_dynamics.bags.cdr.decode`) of every record;
* ``encode``: encode one JointState + one Float64MultiArray per setpoint with the vectorised
  encoder and write them (BagWriter, zstd) block by block, as replay streams its outputs.

Prints per stage the median wall time over the repeats, records per second, the ratio of the
medians to ``raw`` and the peak RSS; with ``--minutes`` a second, longer input gives the same
table (the RSS of replay must not grow with the bag's length). Timings on a shared machine are
noisy: compare ratios from one run, never absolute times.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

if hasattr(os, 'sched_setaffinity'):  # one core, inherited by the stage subprocesses
    os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})

REPO = Path(__file__).resolve().parents[1]
T0 = 1_700_000_000 * 10**9
BLOCK = 10_000


def _status(key: str) -> int:
    """Return a /proc/self/status value in bytes (0 where there is no /proc)."""
    try:
        with open('/proc/self/status') as f:
            for line in f:
                if line.startswith(key):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 if key == 'VmHWM:' else 0


# ------------------------------------------------------------------------------------- the input


def make_bag(path: Path, seconds: float, rate: float) -> int:
    """Write the three-topic setpoint bag, block by block; return the number of setpoints."""
    import numpy as np

    from stewart_dynamics.feedforward import topics
    from stewart_dynamics import bags
    from stewart_dynamics.bags import cdr

    n = int(round(seconds * rate))
    dt = int(round(1e9 / rate))
    pose_t, twist_t, accel_t = (topics.absolute(t) for t in topics.SETPOINT_PARTS)
    rng = np.random.default_rng(0)
    with bags.BagWriter(path, bags.topic_map(topics.SETPOINT_PARTS)) as w:
        for start in range(0, n, BLOCK):
            k = min(BLOCK, n - start)
            st = T0 + dt * np.arange(start, start + k, dtype=np.int64)
            p = np.array([0.0, 0.0, 0.78]) + 0.01 * rng.normal(size=(k, 3))
            q = np.tile([0.0, 0.0, 0.0, 1.0], (k, 1))
            pose = cdr.encode_pose_stamped(st, 'stewart_base', p, q)
            twist = cdr.encode_twist_stamped(
                st, 'stewart_base', 0.1 * rng.normal(size=(k, 3)), 0.1 * rng.normal(size=(k, 3))
            )
            accel = cdr.encode_accel_stamped(
                st, 'stewart_base', rng.normal(size=(k, 3)), rng.normal(size=(k, 3))
            )
            w.write_rows(st, [(pose_t, pose), (twist_t, twist), (accel_t, accel)])
    return n


# ---------------------------------------------------------------------------------------- stages


def stage_raw(bag: Path, work: Path) -> dict:
    """Iterate every raw record with rosbags (nothing decoded)."""
    from rosbags.rosbag2 import Reader

    t0 = time.perf_counter()
    n = 0
    with Reader(bag) as r:
        for _ in r.messages():
            n += 1
    return {'seconds': time.perf_counter() - t0, 'records': n}


def stage_decode(bag: Path, work: Path) -> dict:
    """Read the setpoint topics with BagSource and decode every record with the fast codec."""
    from stewart_dynamics.feedforward import topics
    from stewart_dynamics.bags import cdr
    from stewart_dynamics.bags import BagSource

    t0 = time.perf_counter()
    n = fallback = 0
    t_decode = 0.0
    with BagSource(bag, [topics.absolute(t) for t in topics.INPUTS]) as src:
        for ch in src.chunks():
            t1 = time.perf_counter()
            for _, (ty, _, data) in ch.by_topic().items():
                b = cdr.decode(ty, data)
                n += len(b)
                fallback += b.fallback
            t_decode += time.perf_counter() - t1
    return {
        'seconds': time.perf_counter() - t0,
        'records': n,
        'decode_seconds': t_decode,
        'fallback': fallback,
    }


def stage_encode(bag: Path, work: Path, setpoints: int = 0) -> dict:
    """Encode a JointState and a Float64MultiArray per setpoint and write them, block by block."""
    import numpy as np

    from stewart_dynamics.feedforward import topics
    from stewart_dynamics import bags
    from stewart_dynamics.bags import cdr

    rng = np.random.default_rng(1)
    names = [f'leg_{i}' for i in range(1, 7)]
    js_t, ef_t = (topics.absolute(t) for t in topics.OUTPUTS)
    out = work / 'encoded'
    t_enc = t_write = 0.0
    t0 = time.perf_counter()
    with bags.BagWriter(out, bags.topic_map(topics.OUTPUTS)) as w:
        for start in range(0, setpoints, BLOCK):
            k = min(BLOCK, setpoints - start)
            st = T0 + 10**6 * np.arange(start, start + k, dtype=np.int64)
            L, V, F = (rng.normal(size=(k, 6)) for _ in range(3))
            t1 = time.perf_counter()
            js = cdr.encode_joint_state(st, 'stewart_base', names, L, V, F)
            ef = cdr.encode_float64_multi_array(F)
            t2 = time.perf_counter()
            w.write_rows(st, [(js_t, js), (ef_t, ef)])
            t3 = time.perf_counter()
            t_enc += t2 - t1
            t_write += t3 - t2
    return {
        'seconds': time.perf_counter() - t0,
        'records': 2 * setpoints,
        'encode_seconds': t_enc,
        'write_seconds': t_write,
    }


def stage_replay(bag: Path, work: Path) -> dict:
    """Run ``stewart-dynamics replay`` end to end, process start included: the issue's figure."""
    exe = Path(sys.executable).with_name('stewart-dynamics')
    params = REPO / 'config' / 'stewart_platform.yaml'
    out = work / 'replayed'
    shutil.rmtree(out, ignore_errors=True)
    cmd = [str(exe), 'replay', str(bag), '--params', str(params), '--output', str(out)]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _, status, usage = os.wait4(proc.pid, 0)
    seconds = time.perf_counter() - t0
    stdout, stderr = proc.stdout.read(), proc.stderr.read()
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise RuntimeError(f'replay failed ({proc.returncode}): {stderr.strip()[-500:]}')
    head = stdout.splitlines()[0]
    if ' 0 rejected, 0 dropped' not in head:
        raise RuntimeError(f'replay refused setpoints of the benchmark input: {head}')
    return {
        'seconds': seconds,
        'records': int(head.split('(')[1].split()[0]),
        'peak_rss': usage.ru_maxrss * 1024,
        'base_rss': 0,
        'note': stdout.splitlines()[-1],
    }


STAGES = {'raw': stage_raw, 'decode': stage_decode, 'encode': stage_encode, 'replay': stage_replay}


#: Modules each stage imports before its baseline RSS is taken (so the growth is the work's).
PRELOAD = {
    'raw': ['rosbags.rosbag2'],
    'decode': ['stewart_dynamics.bags', 'stewart_dynamics.bags.cdr'],
    'encode': ['stewart_dynamics.bags', 'stewart_dynamics.bags.cdr'],
    'replay': [],
}


def _child(stage: str, bag: Path, work: Path, setpoints: int) -> None:
    import importlib

    for name in PRELOAD[stage]:
        importlib.import_module(name)
    if stage in ('decode', 'encode'):
        from stewart_dynamics.bags import cdr

        cdr.typestore()  # rosbags' type store: loaded once per process, not per chunk
    base = _status('VmRSS:')
    if stage == 'encode':
        result = STAGES[stage](bag, work, setpoints)
    else:
        result = STAGES[stage](bag, work)
    if stage != 'replay':  # replay's peak is its own process's (stage_replay)
        result['peak_rss'] = _status('VmHWM:')
        result['base_rss'] = base
    print(json.dumps(result))


def run_stage(stage: str, bag: Path, work: Path, setpoints: int) -> dict:
    """Run one stage in a fresh interpreter and return its JSON result."""
    env = dict(os.environ)
    env.setdefault('OMP_NUM_THREADS', '1')
    proc = subprocess.run(
        [sys.executable, __file__, '--child', stage, '--bag', str(bag), '--work', str(work),
         '--setpoints', str(setpoints)],
        capture_output=True, text=True, env=env,
    )
    if proc.returncode != 0:
        raise RuntimeError(f'stage {stage} failed: {proc.stderr.strip()[-2000:]}')
    return json.loads(proc.stdout.strip().splitlines()[-1])


def bench(seconds: float, rate: float, stages: list[str], keep: bool, repeat: int) -> list[dict]:
    """Generate one input and run the stages on it ``repeat`` times; print and return medians."""
    tmp = Path(tempfile.mkdtemp(prefix='bench_bags.'))
    rows = []
    try:
        bag = tmp / 'setpoints'
        t0 = time.perf_counter()
        n = make_bag(bag, seconds, rate)
        size = sum(f.stat().st_size for f in bag.iterdir())
        print(f'\ninput: {seconds:g} s at {rate:g} Hz = {n} setpoints, {3 * n} records, '
              f'{size / 2**20:.1f} MiB ({time.perf_counter() - t0:.1f} s to generate), '
              f'{repeat} run(s) of each stage in turn')
        runs: dict[str, list[dict]] = {s: [] for s in stages}
        for _ in range(repeat):
            for stage in stages:
                runs[stage].append(run_stage(stage, bag, tmp, n))
        raw_s = statistics.median(r['seconds'] for r in runs['raw']) if 'raw' in runs else None
        for stage in stages:
            rs = runs[stage]
            r = dict(rs[-1])
            r['stage'] = stage
            r['seconds'] = statistics.median(x['seconds'] for x in rs)
            r['all_seconds'] = [x['seconds'] for x in rs]
            r['peak_rss'] = max(x['peak_rss'] for x in rs)
            r['ratio'] = r['seconds'] / raw_s if raw_s else None
            r['input_setpoints'] = n
            rows.append(r)
            rate_s = f'{r["records"] / r["seconds"]:>12,.0f}' if r.get('records') else ' ' * 12
            ratio = f'{r["ratio"]:6.2f}x' if r['ratio'] is not None else '      -'
            extra = ''
            if 'decode_seconds' in r:
                extra = (f'  (decode {r["decode_seconds"]:.2f} s = '
                         f'{r["records"] / max(r["decode_seconds"], 1e-9):,.0f} rec/s, '
                         f'fallback {r["fallback"]})')
            if 'encode_seconds' in r:
                extra = (f'  (encode {r["encode_seconds"]:.2f} s = '
                         f'{r["records"] / max(r["encode_seconds"], 1e-9):,.0f} msg/s, '
                         f'write {r["write_seconds"]:.2f} s)')
            if stage == 'replay':
                extra = f'  ({n / r["seconds"]:,.0f} setpoints/s end to end)'
            growth = (
                f'(+{(r["peak_rss"] - r["base_rss"]) / 2**20:.1f} over imports)'
                if r.get('base_rss') else '(whole process)'
            )
            runs_s = ', '.join(f'{x:.2f}' for x in r['all_seconds'])
            print(f'  {stage:<7} {r["seconds"]:7.2f} s {rate_s} rec/s  {ratio} of raw  '
                  f'peak RSS {r["peak_rss"] / 2**20:7.1f} MiB {growth}{extra}  [runs: {runs_s}]')
    finally:
        if keep:
            print(f'kept {tmp}')
        else:
            shutil.rmtree(tmp, ignore_errors=True)
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0].strip())
    ap.add_argument('--seconds', type=float, default=300.0, help='input length [s] (300)')
    ap.add_argument('--minutes', type=float, default=None,
                    help='also run a second input of this length [min] (e.g. 60)')
    ap.add_argument('--rate', type=float, default=1000.0, help='setpoint rate [Hz] (1000)')
    ap.add_argument('--stages', default='raw,replay,decode,encode',
                    help=f'comma-separated, from {",".join(STAGES)} (raw for the ratios)')
    ap.add_argument('--repeat', type=int, default=3, help='runs of each stage (medians; 3)')
    ap.add_argument('--keep', action='store_true', help='keep the temporary bags')
    ap.add_argument('--child', help=argparse.SUPPRESS)
    ap.add_argument('--bag', help=argparse.SUPPRESS)
    ap.add_argument('--work', help=argparse.SUPPRESS)
    ap.add_argument('--setpoints', type=int, default=0, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        _child(args.child, Path(args.bag), Path(args.work), args.setpoints)
        return 0
    stages = [s.strip() for s in args.stages.split(',') if s.strip()]
    unknown = [s for s in stages if s not in STAGES]
    if unknown:
        ap.error(f'unknown stage(s) {unknown}')
    print(f'bench_bags: python {sys.version.split()[0]}, one core, stages {", ".join(stages)}')
    bench(args.seconds, args.rate, stages, args.keep, args.repeat)
    if args.minutes:
        bench(args.minutes * 60.0, args.rate, stages, args.keep, args.repeat)
    return 0


if __name__ == '__main__':
    sys.exit(main())

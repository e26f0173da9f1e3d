#!/usr/bin/env python3
"""
Benchmark of a fleet's replay: 2 Dask workers against 1, and the per-bag overhead.

Usage: ``.venv/bin/python benchmarks/bench_fleet.py [--bags 8] [--seconds 30] [--repeat 3]
[--small 16]``.

Writes ``--bags`` copies of the paper trajectory at 1 kHz over ``--seconds`` (three-topic
rosbag2 MCAP bags, as ``stewart-dynamics trajectory`` writes them) and ``--small`` bags of
0.05 s (51 setpoints), then, with a ``dask.distributed.LocalCluster`` of 1 and one of 2
single-threaded worker processes started once (their start timed apart) and warmed up (the
numba kernel loaded in every worker):

* ``replay``: :func:`~stewart_dynamics.offline.fleet.run_fleet` of the large bags with outputs
  (``--output-dir``), in this process (no dask), on 1 worker and on 2 workers, ``--repeat`` times
  in turn; the median wall time, setpoints/s and the ratio 1 worker / 2 workers;
* ``per bag``: the small bags, in this process and on 1 worker: wall time per bag (what a bag
  costs besides its setpoints: opening, the output's metadata and rename, the task's round trip),
  and the CPU time per bag in this process; the round trip of an empty task on the cluster;
* the CPU time of the runs in this process (less dependent on the machine's load than the wall
  time), with outputs and without (``sizing``).

Prints a table and one JSON line. Timings on a shared machine are noisy: compare ratios from one
run; the 1-minute load average is printed with them.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import shutil
import statistics
import sys
import tempfile
import time

REPO = Path(__file__).resolve().parents[1]
PARAMS = REPO / 'config' / 'stewart_platform.yaml'


def make_bags(work: Path, n: int, seconds: float, prefix: str) -> list:
    """Write ``n`` copies of the paper trajectory at 1 kHz over ``seconds``; return their paths."""
    from stewart_dynamics import cli

    first = work / f'{prefix}_0.mcap'
    assert cli.main(['trajectory', '--output', str(first), '--rate', '1000',
                     '--duration', str(seconds)]) == 0
    paths = [first]
    for k in range(1, n):
        paths.append(work / f'{prefix}_{k}.mcap')
        shutil.copyfile(first, paths[-1])
    return paths


def _noop() -> None:
    return None


def timed_run(bags_, config, out, client=None) -> dict:
    """Run the fleet once (outputs to ``out`` when given); return wall time and setpoints."""
    from stewart_dynamics.offline.fleet import run_fleet

    if out is not None:
        shutil.rmtree(out, ignore_errors=True)
        out.mkdir()
    t0, c0 = time.perf_counter(), time.process_time()
    report = run_fleet(bags_, config, out, scheduler=client, timeout=3600)
    seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
    assert not report.failed, report.failed
    return {'seconds': seconds, 'cpu_s': cpu, 'setpoints': report.setpoints}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--bags', type=int, default=8)
    ap.add_argument('--seconds', type=float, default=30.0)
    ap.add_argument('--repeat', type=int, default=3)
    ap.add_argument('--small', type=int, default=16)
    args = ap.parse_args(argv)

    from dask.distributed import Client

    from stewart_dynamics.feedforward.param_file import load_config
    from stewart_dynamics.offline.fleet import local_cluster

    config = load_config(PARAMS)
    work = Path(tempfile.mkdtemp(prefix='bench_fleet_'))
    clusters = []
    try:
        large = make_bags(work, args.bags, args.seconds, 'large')
        small = make_bags(work, args.small, 0.05, 'small')
        clients = {}
        start_s = {}
        for n in (1, 2):
            t0 = time.perf_counter()
            cluster = local_cluster(n)
            client = Client(cluster, timeout=60)
            client.wait_for_workers(n, timeout=60)
            start_s[n] = time.perf_counter() - t0
            clusters.append((client, cluster))
            clients[n] = client
            timed_run(small[:2 * n], config, None, client)  # warm-up: imports, kernel in workers
        timed_run(small[:2], config, None)  # and in this process
        load = os.getloadavg()[0]
        runs = {'process': [], 'workers_1': [], 'workers_2': []}
        sizing_cpu = []
        for _ in range(args.repeat):
            sizing_cpu.append(timed_run(large, config, None)['cpu_s'])
            runs['process'].append(timed_run(large, config, work / 'out'))
            runs['workers_1'].append(timed_run(large, config, work / 'out', clients[1]))
            runs['workers_2'].append(timed_run(large, config, work / 'out', clients[2]))
        med = {k: statistics.median(r['seconds'] for r in v) for k, v in runs.items()}
        setpoints = runs['process'][0]['setpoints']
        small_runs = [timed_run(small, config, work / 'out') for _ in range(args.repeat)]
        per_bag = {
            'process': statistics.median(r['seconds'] for r in small_runs) / len(small),
            'process_cpu': statistics.median(r['cpu_s'] for r in small_runs) / len(small),
            'workers_1': statistics.median(
                timed_run(small, config, work / 'out', clients[1])['seconds']
                for _ in range(args.repeat)
            ) / len(small),
        }
        t0 = time.perf_counter()
        clients[1].gather([clients[1].submit(_noop, pure=False) for _ in range(100)])
        noop_ms = (time.perf_counter() - t0) / 100 * 1e3
        load_end = os.getloadavg()[0]
    finally:
        for client, cluster in clusters:
            client.close()
            cluster.close()
        shutil.rmtree(work, ignore_errors=True)

    print(f'fleet: {args.bags} bags x {args.seconds:g} s at 1 kHz = {setpoints} setpoints, '
          f'{os.cpu_count()} cores, load {load:.2f} -> {load_end:.2f}')
    print(f'{"run":<12} {"median [s]":>10} {"setpoints/s":>12}  runs [s]')
    for k, v in runs.items():
        print(f'{k:<12} {med[k]:10.2f} {setpoints / med[k]:12,.0f}  '
              + ', '.join(f'{r["seconds"]:.2f}' for r in v))
    ratio = med['workers_1'] / med['workers_2']
    print(f'2 workers against 1: {ratio:.2f}x; 1 worker against this process: '
          f'{med["process"] / med["workers_1"]:.2f}x')
    print(f'cluster start: 1 worker {start_s[1]:.2f} s, 2 workers {start_s[2]:.2f} s')
    print(f'per bag (51 setpoints): this process {per_bag["process"] * 1e3:.0f} ms '
          f'({per_bag["process_cpu"] * 1e3:.0f} ms CPU), 1 worker '
          f'{per_bag["workers_1"] * 1e3:.0f} ms; empty task round trip {noop_ms:.1f} ms')
    cpu = statistics.median(r['cpu_s'] for r in runs['process'])
    print(f'CPU in this process: {setpoints / cpu:,.0f} setpoints per CPU second with outputs, '
          f'{setpoints / statistics.median(sizing_cpu):,.0f} without (sizing)')
    print(json.dumps({
        'bags': args.bags, 'seconds_per_bag': args.seconds, 'setpoints': setpoints,
        'median_s': med, 'ratio_2_over_1': ratio, 'cluster_start_s': start_s,
        'per_bag_s': per_bag, 'noop_task_ms': noop_ms, 'load': [load, load_end],
        'process_cpu_s': [r['cpu_s'] for r in runs['process']], 'sizing_cpu_s': sizing_cpu,
        'runs_s': {k: [r['seconds'] for r in v] for k, v in runs.items()},
    }))
    return 0


if __name__ == '__main__':
    sys.exit(main())

#!/usr/bin/env python3
"""
End-to-end benchmark of the ``stewart_feedforward`` node over DDS (rclpy, Fast DDS, one machine).

The node under test runs as a subprocess: the feedforward node (``--target``), the echo baseline
(``--baseline``, benchmarks/echo_node.py: same subscriptions, pairing by stamp, QoS and output
sizes, no dynamics), or both, alternating (default). ``--reference DIR`` adds a third target,
``reference``: the feedforward node run from another source tree (``PYTHONPATH=DIR``, e.g. a
``git archive`` of an older commit), measured in the same session for a before/after figure.

In this process a *driver* thread publishes setpoints (a slow sine near the home pose, frame
``stewart_base``) at ``--rate`` Hz on absolute ``time.monotonic_ns`` deadlines, and a *receiver*
records every legs/feedforward JointState arrival. ``--input three-topics`` (default): pose, twist
and accel with one header.stamp; ``--input trajectory``: one 1-point
trajectory_msgs/MultiDOFJointTrajectory per setpoint on platform/trajectory_setpoint (the echo
baseline then subscribes to that topic instead). The receiver is a separate process by default
(``--receiver process``; ``thread`` = an executor thread in this process). Both sides use
CLOCK_MONOTONIC, which is system-wide on Linux, so the latencies compare directly.

Measures: latency = JointState arrival - the instant just before ``publish()`` of the LAST of the
three messages of the stamp, or of the single trajectory message (send table keyed by stamp).
Drops = setpoints sent - distinct stamps received (within a 2 s drain). RSS (VmRSS) of the node at
start, after warm-up (the pre-roll and 2 s of load) and at the end. CPU: the node's utime + stime
during the measured phase, as seconds and as a share of one core; the summary gives the **CPU
time ratio** node / echo (medians over the alternating runs, and the median of the ratios of the
runs paired by repeat) next to the p99 ratio.

Usage (repo root)::

    .venv/bin/python benchmarks/bench_node.py --quick              # smoke: node + echo, 3 s
    .venv/bin/python benchmarks/bench_node.py --duration 10 --repeat 5   # CPU ratio, p99 ratio
    .venv/bin/python benchmarks/bench_node.py --target --duration 110 --repeat 1   # RSS
    .venv/bin/python benchmarks/bench_node.py --sweep [--input trajectory]   # 1..3 kHz
    .venv/bin/python benchmarks/bench_node.py --executors single,multi,events --duration 10
    .venv/bin/python benchmarks/bench_node.py --load [--help]   # with a CPU hog on one core

``--load`` (first argument) runs benchmarks/bench_load.py: 1 kHz three-topic input and 50-point
trajectory chunks every 50 ms, each with and without a busy loop pinned to one core, node against
echo (drops, p50/p99 latency, recovery time after the hog stops; docs/benchmarks.md, "Under load").

``--executor`` single|multi|events: the executor of the node under test. ``single`` runs the real
``feedforward_node`` console script (rclpy.spin = SingleThreadedExecutor); ``multi``/``events``
run the same FeedforwardNode class under MultiThreadedExecutor(2) /
rclpy.experimental.EventsExecutor through a wrapper in this file (the node itself has no executor
option). Every wait is bounded; subprocesses are stopped (SIGINT, then SIGKILL) on exit and on
Ctrl-C. Set ROS_DOMAIN_ID (default here: 77). The parts: bench_common.py (measures, results,
receiver), bench_drivers.py (setpoint drivers), bench_session.py (one run).
"""

from __future__ import annotations

import argparse
from dataclasses import asdict
import json
import os
from pathlib import Path
import platform
import sys
from typing import Dict, List, Optional, Sequence, Tuple

from bench_common import (
    loadavg,
    median,
    PhaseResult,
    receiver_main,
    SUSTAINED_P50_MS,
    WARMUP_S,
)
from bench_session import run_session

SWEEP_RATES = (1000, 1500, 2000, 2500, 3000)
#: A pair of runs is "quiet" when other processes used less than this [% of one core] in both.
QUIET_PCT = 15.0


def serve_feedforward(executor_kind: str) -> int:
    """Run FeedforwardNode under another executor (``--_serve EXECUTOR --ros-args ...``)."""
    import rclpy

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from echo_node import spin
    from stewart_dynamics.node.node import FeedforwardNode

    rclpy.init(args=sys.argv)
    return spin(FeedforwardNode, executor_kind)


# reporting
# --------------------------------------------------------------------------------------------
HEADER = (
    f'{"target":<12}{"exec":<7}{"rate":>6}{"dur":>5}{"sent":>8}{"recv":>8}{"drops":>7}'
    f'{"p50ms":>8}{"p95ms":>8}{"p99ms":>8}{"maxms":>8}{"txHz":>8}{"late":>6}{"cpu%":>6}'
    f'{"cpu_s":>7}{"rss0":>8}{"rssW":>8}{"rssE":>8}{"warn":>5}{"oth%":>6}{"hrn%":>6}{"stl%":>6}'
    '  load'
)


def row(r: PhaseResult) -> str:
    """Return one line of the run table."""
    def f(v):
        return '-' if v is None else str(v)

    return (
        f'{r.target:<12}{r.executor:<7}{r.rate_hz:>6.0f}{r.duration_s:>5.0f}{r.sent:>8}'
        f'{r.received:>8}{r.drops:>7}{r.p50_ms:>8.2f}{r.p95_ms:>8.2f}{r.p99_ms:>8.2f}'
        f'{r.max_ms:>8.1f}{r.send_rate_hz:>8.0f}{r.late_ticks:>6}{r.node_cpu_pct:>6.0f}'
        f'{r.node_cpu_s:>7.2f}{f(r.rss_start_kib):>8}{f(r.rss_warm_kib):>8}{f(r.rss_end_kib):>8}'
        f'{r.node_warnings:>5}{r.foreign_cpu_pct:>6.0f}{r.harness_cpu_pct:>6.0f}'
        f'{r.steal_pct:>6.0f}  {r.load}'
    )


def _medians(rs: List[PhaseResult]) -> dict:
    return {
        'drops': median([x.drops for x in rs]),
        'p50': median([x.p50_ms for x in rs]),
        'p95': median([x.p95_ms for x in rs]),
        'p99': median([x.p99_ms for x in rs]),
        'mx': median([x.max_ms for x in rs]),
        'cpu': median([x.node_cpu_pct for x in rs]),
        'cpu_s': median([x.node_cpu_s for x in rs]),
        'ok': all(x.sustained for x in rs),
        'oth': median([x.foreign_cpu_pct for x in rs]),
        'stl': median([x.steal_pct for x in rs]),
    }


def ratio_lines(
    groups: Dict[Tuple[str, str, float], List[PhaseResult]],
    med: Dict[Tuple[str, str, float], dict],
    target: str,
) -> List[str]:
    """
    Return the lines ``target`` / echo of every executor and rate both were measured at.

    CPU: the ratio of the median CPU seconds, and the median of the ratios of the runs paired by
    repeat (run k of the target against run k of echo, measured one after the other, so a slow
    drift of the machine's load cancels out), also over the pairs where other processes used less
    than :data:`QUIET_PCT` of a core during both runs (contention changes how an rclpy node
    batches its work, and so its CPU time); the target is <= 1.15. Latency: p50, p95, p99 (the
    target p99 <= 1.5x the echo's).
    """
    out = []
    for (t, e, rate), m in med.items():
        b = med.get(('echo', e, rate))
        if t != target or b is None:
            continue
        pairs = [
            (x.node_cpu_s / y.node_cpu_s, max(x.foreign_cpu_pct, y.foreign_cpu_pct))
            for x, y in zip(groups[(t, e, rate)], groups[('echo', e, rate)])
            if y.node_cpu_s > 0
        ]
        cpu, paired = m['cpu_s'] / b['cpu_s'], median([r for r, _ in pairs])
        quiet = [r for r, other in pairs if other < QUIET_PCT]
        quiet_text = f'{median(quiet):.2f}x of {len(quiet)}' if quiet else 'none'
        out.append(
            f'  {e:<7}{rate:>6.0f} Hz: CPU time {m["cpu_s"]:.2f} s / {b["cpu_s"]:.2f} s = '
            f'{cpu:.2f}x (runs paired: {paired:.2f}x; quiet pairs: {quiet_text}; target <= 1.15: '
            f'{"met" if max(cpu, paired) <= 1.15 else "MISSED"})'
        )
        out.append(
            f'  {"":<7}{"":>6}    drops {m["drops"]:.0f} / {b["drops"]:.0f}; '
            f'p50 {m["p50"] / b["p50"]:.2f}x  p95 {m["p95"] / b["p95"]:.2f}x  '
            f'p99 {m["p99"] / b["p99"]:.2f}x (target p99 <= 1.5x: '
            f'{"met" if m["p99"] <= 1.5 * b["p99"] else "MISSED"})'
        )
    return out


def summarize(all_results: List[PhaseResult], sweep: bool) -> None:
    """Print every run, the medians per configuration, the ratios to echo, rates and RSS."""
    print('\n== all runs (latency ms; RSS KiB: start / after warm-up / end) ==')
    print(HEADER)
    for r in all_results:
        print(row(r))
    groups: Dict[Tuple[str, str, float], List[PhaseResult]] = {}
    for r in all_results:
        groups.setdefault((r.target, r.executor, r.rate_hz), []).append(r)
    print('\n== medians over repeats ==')
    print(
        f'{"target":<12}{"exec":<7}{"rate":>6}{"runs":>5}{"drops":>7}{"p50ms":>8}{"p95ms":>8}'
        f'{"p99ms":>8}{"maxms":>8}{"cpu%":>6}{"cpu_s":>7}{"oth%":>6}{"stl%":>6}{"sustained":>10}'
    )
    med = {key: _medians(rs) for key, rs in groups.items()}
    for key, m in med.items():
        print(
            f'{key[0]:<12}{key[1]:<7}{key[2]:>6.0f}{len(groups[key]):>5}{m["drops"]:>7.0f}'
            f'{m["p50"]:>8.2f}{m["p95"]:>8.2f}{m["p99"]:>8.2f}{m["mx"]:>8.1f}{m["cpu"]:>6.0f}'
            f'{m["cpu_s"]:>7.2f}{m["oth"]:>6.0f}{m["stl"]:>6.0f}{"yes" if m["ok"] else "NO":>10}'
        )
    for target in ('feedforward', 'reference'):
        lines = ratio_lines(groups, med, target)
        if lines:
            print(f'\n== ratio {target} / echo (medians) ==')
            print('\n'.join(lines))
    if sweep:
        print(
            f'\n== highest sustained rate (0 drops, p50 <= {SUSTAINED_P50_MS:g} ms, '
            'every repeat) =='
        )
        for t, e in sorted({(k[0], k[1]) for k in med}):
            rates = sorted(k[2] for k in med if k[:2] == (t, e))
            best = None
            for rate in rates:
                if not med[(t, e, rate)]['ok']:
                    break
                best = rate
            tried = ', '.join(f'{x:.0f}' for x in rates)
            print(f'  {t:<12}{e:<7}{"none" if best is None else f"{best:.0f} Hz"} (tried {tried})')
    for r in all_results:
        if len(r.rss_series) > 3 and r.sent >= 50_000:
            warm = [kib for n, kib in r.rss_series if n >= WARMUP_S * r.rate_hz] or [r.rss_end_kib]
            print(
                f'\nRSS {r.target}/{r.executor} over {r.sent} setpoints: start {r.rss_start_kib} '
                f'KiB, after warm-up {r.rss_warm_kib} KiB, end {r.rss_end_kib} KiB; after warm-up '
                f'min {min(warm)} max {max(warm)} '
                f'(growth {(r.rss_end_kib or 0) - (r.rss_warm_kib or 0):+d} KiB)'
            )


def main(argv: Optional[Sequence[str]] = None) -> int:
    ap = argparse.ArgumentParser(
        description='End-to-end DDS benchmark of the feedforward node vs an echo node.'
    )
    ap.add_argument(
        '--rate', type=float, default=1000.0, help='setpoints per second [Hz] (default 1000)'
    )
    ap.add_argument(
        '--duration', type=float, default=30.0, help='measured seconds per run (default 30)'
    )
    ap.add_argument(
        '--repeat', type=int, default=3, help='runs per configuration (default 3; medians)'
    )
    g = ap.add_mutually_exclusive_group()
    g.add_argument('--baseline', action='store_true', help='only the echo baseline node')
    g.add_argument('--target', action='store_true', help='only the feedforward node')
    ap.add_argument(
        '--targets',
        type=str,
        default=None,
        help="comma list of feedforward, echo, echo_mimic (echo with the node's entity count), "
        'reference (see --reference)',
    )
    ap.add_argument(
        '--reference',
        type=Path,
        default=None,
        help='source tree of a reference feedforward node (PYTHONPATH; e.g. a git archive of an '
        'older commit): adds the target "reference", run between feedforward and echo',
    )
    ap.add_argument(
        '--sweep',
        action='store_true',
        help=f'rate sweep {SWEEP_RATES} Hz, 10 s each (see --duration)',
    )
    ap.add_argument('--rates', type=str, default=None, help='comma list of sweep rates [Hz]')
    ap.add_argument('--quick', action='store_true', help='smoke run: 1 kHz, 3 s, 1 repeat')
    ap.add_argument('--executor', choices=('single', 'multi', 'events'), default='single')
    ap.add_argument(
        '--executors', type=str, default=None, help='comma list, e.g. single,multi,events'
    )
    ap.add_argument('--receiver', choices=('process', 'thread'), default='process')
    ap.add_argument(
        '--input',
        choices=('three-topics', 'trajectory'),
        default='three-topics',
        help='three-topics: pose+twist+accel per setpoint (default); trajectory: one 1-point '
        'MultiDOFJointTrajectory per setpoint on platform/trajectory_setpoint (echo likewise)',
    )
    ap.add_argument(
        '--no-raw',
        action='store_true',
        help='driver/receiver use message objects, not pre-serialized CDR (more harness CPU)',
    )
    ap.add_argument(
        '--param',
        action='append',
        default=[],
        help='extra -p NAME:=VALUE for the feedforward node, e.g. outputs.effort_command:=false',
    )
    ap.add_argument(
        '--qos-depth',
        type=int,
        default=1000,
        help='setpoint/output KEEP_LAST depth (default 1000)',
    )
    ap.add_argument('--domain', type=int, default=int(os.environ.get('ROS_DOMAIN_ID', '77')))
    ap.add_argument(
        '--quiet-wait',
        type=float,
        default=30.0,
        help='before each run wait at most this long [s] for the machine to be < 25%% busy',
    )
    ap.add_argument('--json', type=str, default=None, help='write all results to this JSON file')
    ap.add_argument('--verbose', action='store_true', help='print the tail of the node log')
    args = ap.parse_args(argv)
    os.environ['ROS_DOMAIN_ID'] = str(args.domain)
    if args.quick:
        args.duration, args.repeat = 3.0, 1
    targets = (
        ['echo'] if args.baseline else ['feedforward'] if args.target else ['feedforward', 'echo']
    )
    if args.targets:
        targets = args.targets.split(',')
    if args.reference is not None and 'reference' not in targets:
        targets.insert(1 if targets[:1] == ['feedforward'] else 0, 'reference')
    executors = args.executors.split(',') if args.executors else [args.executor]
    if args.sweep:
        rates = [float(x) for x in args.rates.split(',')] if args.rates else list(SWEEP_RATES)
        duration = args.duration if '--duration' in (argv or sys.argv) else 10.0
        phases = [(r, duration) for r in rates]
    else:
        phases = [(args.rate, args.duration)]
    rmw = os.environ.get('RMW_IMPLEMENTATION', 'default (Fast DDS)')
    print(
        f'machine: {platform.node()} nproc {os.cpu_count()} {_cpu_model()}; load {loadavg()}; '
        f'python {platform.python_version()}; ROS_DOMAIN_ID {args.domain}; receiver '
        f'{args.receiver}; qos depth {args.qos_depth}; input {args.input}; node params '
        f'{args.param}; RMW {rmw}; reference {args.reference}'
    )
    results: List[PhaseResult] = []
    try:
        for rep in range(args.repeat):
            for e in executors:
                for t in targets:
                    print(
                        f'-- run {rep + 1}/{args.repeat}: {t} executor={e} phases={phases}',
                        flush=True,
                    )
                    try:
                        rs = run_session(t, e, phases, args)
                    except RuntimeError as exc:
                        print(f'   FAILED: {exc}', flush=True)
                        continue
                    for r in rs:
                        print('   ' + row(r), flush=True)
                    results += rs
    except KeyboardInterrupt:
        print('interrupted; partial results:')
    summarize(results, args.sweep)
    if args.json:
        Path(args.json).write_text(json.dumps([asdict(r) for r in results], indent=1))
    return 0


def _cpu_model() -> str:
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


if __name__ == '__main__':
    if len(sys.argv) >= 3 and sys.argv[1] == '--_receiver':
        depth = int(sys.argv[4]) if len(sys.argv) >= 5 and sys.argv[3] == '--qos-depth' else 1000
        sys.exit(receiver_main(sys.argv[2], depth, '--no-raw' not in sys.argv))
    if len(sys.argv) >= 3 and sys.argv[1] == '--_serve':
        sys.exit(serve_feedforward(sys.argv[2]))
    if len(sys.argv) >= 2 and sys.argv[1] == '--load':  # under load: benchmarks/bench_load.py
        from bench_load import main as load_main

        sys.exit(load_main(sys.argv[2:]))
    sys.exit(main())

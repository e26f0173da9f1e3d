#!/usr/bin/env python3
"""
The measuring session of the node benchmark: node under test, drivers, one phase after another.

:func:`node_command` starts the feedforward node, a reference copy of it (another source tree on
``PYTHONPATH``) or the echo baseline; :class:`Session` runs the phases against one node subprocess
with a driver (benchmarks/bench_drivers.py) and measures it; :func:`run_session` is one run of
bench_node.py.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
import sys
import threading
import time
from typing import Dict, List, Optional, Sequence, Tuple

from bench_common import (
    BENCH_SCRIPT,
    Child,
    cpu_s,
    cpu_total,
    DRAIN_S,
    loadavg,
    NS,
    PARAMS_FILE,
    percentile,
    PhaseResult,
    PREROLL,
    Recorder,
    REPO,
    rss_kib,
    STARTUP_TIMEOUT_S,
    VENV_BIN,
    wait_quiet,
    WARMUP_S,
)
from bench_drivers import Driver, TrajectoryDriver

#: Targets that run the feedforward node (``reference``: from another source tree).
FEEDFORWARD_TARGETS = ('feedforward', 'reference')


def node_command(
    target: str,
    executor: str,
    depth: int,
    extra: Sequence[str] = (),
    input_mode: str = 'three-topics',
) -> List[str]:
    if target in ('echo', 'echo_mimic'):
        cmd = [
            sys.executable,
            str(REPO / 'benchmarks' / 'echo_node.py'),
            '--executor',
            executor,
            '--input',
            input_mode,
        ]
        cmd += (['--mimic-entities'] if target == 'echo_mimic' else []) + ['--ros-args']
    elif executor == 'single':
        exe = VENV_BIN / 'feedforward_node'
        if exe.exists() and target == 'feedforward':
            cmd = [str(exe)]
        else:  # the reference runs from PYTHONPATH: the module, not the installed script
            cmd = [sys.executable, '-m', 'stewart_dynamics.node.node']
        cmd += ['--ros-args', '--params-file', str(PARAMS_FILE)]
    else:
        cmd = [
            sys.executable,
            str(BENCH_SCRIPT),
            '--_serve',
            executor,
            '--ros-args',
            '--params-file',
            str(PARAMS_FILE),
        ]
    cmd += ['-p', f'qos.setpoint_depth:={depth}']
    for e in extra if target in FEEDFORWARD_TARGETS else ():
        cmd += ['-p', e]
    return cmd


class Session:
    """One node-under-test subprocess + receiver + driver; phases run one after the other."""

    def __init__(
        self,
        target: str,
        executor: str,
        depth: int,
        receiver: str,
        domain: int,
        raw: bool = True,
        node_params: Sequence[str] = (),
        input_mode: str = 'three-topics',
        source: Optional[Path] = None,
    ):
        import rclpy
        from rclpy.context import Context

        self.target, self.executor, self.input_mode = target, executor, input_mode
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node_proc = Child(
            node_command(target, executor, depth, node_params, input_mode),
            f'{target}_{executor}',
            # python -m puts the working directory first on sys.path: run in the other tree
            env=None if source is None else {'PYTHONPATH': str(source)},
            cwd=source,
        )
        self.recorder = Recorder(receiver, depth, raw)
        self.driver: Optional[Driver] = None
        try:
            self.node_proc.wait_for_text('ready:', STARTUP_TIMEOUT_S)
            self.pid = self.node_proc.proc.pid
            self.recorder.start(self.context)
            self.driver = (TrajectoryDriver if input_mode == 'trajectory' else Driver)(
                self.context, depth, raw
            )
            if not self.driver.wait_matched(STARTUP_TIMEOUT_S):
                raise RuntimeError('the node did not subscribe to the setpoint topics')
            time.sleep(0.5)
            self.rss_start = rss_kib(self.pid)
            self._publish(
                200.0, PREROLL, record=False
            )  # first-call costs, discovery of the outputs
            time.sleep(0.5)
        except BaseException:
            self.close()
            raise

    def _publish(self, rate: float, n: int, record: bool, on_tick=None) -> dict:
        out: dict = {}
        th = threading.Thread(target=self.driver.run, args=(rate, n, record, out), daemon=True)
        th.start()
        limit = time.monotonic() + n / rate * 1.5 + 30
        try:
            while th.is_alive():
                th.join(timeout=0.25)
                if on_tick is not None:
                    on_tick()
                if time.monotonic() > limit:
                    self.driver.stop_event.set()
        except BaseException:
            self.driver.stop_event.set()
            th.join(timeout=5)
            raise
        return out

    def phase(self, rate: float, duration: float) -> PhaseResult:
        n = int(round(rate * duration))
        r = PhaseResult(
            self.target,
            self.executor,
            rate,
            duration,
            load=loadavg(),
            rss_start_kib=self.rss_start,
            input_mode=self.input_mode,
        )
        self.driver.sent = {}
        base = self.driver.count
        series: List[Tuple[int, int]] = []
        warm_at = int(WARMUP_S * rate)
        next_sample = [time.monotonic()]

        def tick():
            now = time.monotonic()
            if now >= next_sample[0]:
                next_sample[0] = now + 1.0
                done = self.driver.count - base
                kib = rss_kib(self.pid)
                if kib is not None:
                    series.append((done, kib))
                    if r.rss_warm_kib is None and done >= warm_at:
                        r.rss_warm_kib = kib

        ours = [self.pid, os.getpid()] + (
            [self.recorder._child.proc.pid] if self.recorder._child else []
        )
        cpu0, w0, (all0, st0) = cpu_s(self.pid), time.monotonic(), cpu_total()
        own0 = sum(cpu_s(p) or 0.0 for p in ours)
        out = self._publish(rate, n, record=True, on_tick=tick)
        cpu1, w1, (all1, st1) = cpu_s(self.pid), time.monotonic(), cpu_total()
        own1 = sum(cpu_s(p) or 0.0 for p in ours)
        r.steal_pct = 100.0 * (st1 - st0) / (w1 - w0)
        r.harness_cpu_pct = 100.0 * ((own1 - own0) - ((cpu1 or 0) - (cpu0 or 0))) / (w1 - w0)
        r.foreign_cpu_pct = max(0.0, 100.0 * ((all1 - all0) - (own1 - own0)) / (w1 - w0))
        sent = self.driver.sent
        # drain: wait until everything arrived (thread mode) or DRAIN_S
        deadline = time.monotonic() + DRAIN_S
        while time.monotonic() < deadline:
            if self.recorder.mode == 'thread' and all(
                s in self.recorder.arrivals for s in list(sent)[-50:]
            ):
                if len(self.recorder.arrivals.keys() & sent.keys()) == len(sent):
                    break
            time.sleep(0.05)
        r.rss_end_kib = rss_kib(self.pid)
        series.append((self.driver.count - base, r.rss_end_kib or 0))
        r.rss_series = series
        r.sent = len(sent)
        r.late_ticks = out.get('late', 0)
        r.publish_max_ms = out.get('pub_max_ns', 0) / 1e6
        r.publish_slow = out.get('pub_slow', 0)
        r.send_rate_hz = r.sent / (out.get('elapsed_ns', 1) / NS) if r.sent else math.nan
        if cpu0 is not None and cpu1 is not None:
            r.node_cpu_s = cpu1 - cpu0
            r.node_cpu_pct = 100.0 * (cpu1 - cpu0) / (w1 - w0)
        self._pending_sent = sent
        return r

    def finish(self, results: List[PhaseResult], sents: List[Dict[int, int]]) -> None:
        arrivals = self.recorder.collect()
        for r, sent in zip(results, sents):
            lat = sorted((arrivals[s] - t) / 1e6 for s, t in sent.items() if s in arrivals)
            r.received = len(lat)
            r.drops = r.sent - r.received
            if lat:
                r.p50_ms, r.p95_ms, r.p99_ms, r.max_ms = (
                    percentile(lat, 50),
                    percentile(lat, 95),
                    percentile(lat, 99),
                    lat[-1],
                )
        log = self.node_proc.log()
        n_warn = sum(1 for line in log.splitlines() if 'WARN' in line or 'ERROR' in line)
        for r in results:
            r.node_warnings = n_warn

    def close(self) -> None:
        import rclpy

        try:
            self.recorder.stop()
        finally:
            if self.driver is not None:
                self.driver.destroy()
            self.node_proc.stop()
            rclpy.try_shutdown(context=self.context)


def run_session(
    target: str, executor: str, phases: Sequence[Tuple[float, float]], args
) -> List[PhaseResult]:
    if args.quiet_wait > 0:
        busy = wait_quiet(args.quiet_wait)
        print(
            f'   machine busy before the run: {busy:.0f}% of one core (load {loadavg()})',
            flush=True,
        )
    s = Session(
        target,
        executor,
        args.qos_depth,
        args.receiver,
        args.domain,
        not args.no_raw,
        args.param,
        args.input,
        source=args.reference.resolve() if target == 'reference' else None,
    )
    results, sents = [], []
    try:
        for rate, duration in phases:
            results.append(s.phase(rate, duration))
            sents.append(s._pending_sent)
            time.sleep(0.5)
        s.finish(results, sents)
        if args.verbose:
            print(s.node_proc.log()[-2000:])
    finally:
        s.close()
    return results

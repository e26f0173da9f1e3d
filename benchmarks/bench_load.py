#!/usr/bin/env python3
"""
The node under load (issue 18): each input with and without a CPU hog on one core, node vs echo.

Run through ``bench_node.py --load`` (or this file). Cases, each against the feedforward node and
the echo baseline (benchmarks/echo_node.py), one subprocess per run:

* ``three-topics``: pose + twist + accel at ``--rate`` Hz (default 1000; bench_drivers.Driver),
  latency = legs/feedforward arrival - the publish of the last part (monotonic clock);
* ``chunks``: a MultiDOFJointTrajectory of ``--chunk-points`` points (1 ms apart; default 50)
  every ``--chunk-period`` s (default 0.05), header stamp ``--chunk-lead`` s (default 0.1) ahead
  of its send; the node with ``outputs.leg_trajectory:=true`` and the timed outputs off (a JTC
  setup); latency = legs/joint_trajectory arrival - the publish. A chunk that reaches the node
  after its last point is refused (``trajectory_ended``, as JTC would) and counts as a drop.

With ``--hog`` cases, a busy loop (``python -c 'while 1: pass'``, pinned with ``taskset -c
--hog-core``, default 1) runs from ``--hog-start`` s into the measured phase until ``--hog-stop``
s before its end. Reported per run: sent, received, drops (sent - distinct answered within a 2 s
drain), p50 / p99 / max latency [ms] over the whole phase and during the hog, and the recovery
time [ms]: from the hog's end to the send of the last message whose latency exceeded the larger of
``--recovered-ms`` and 1.5 x the p99 before the hog started (0 when none did after the hog's end),
or that was lost. The load of the machine (other
processes, as a share of one core) is printed with each run: on a shared machine the figures are
only comparable within one session. Every wait is bounded; children are stopped on exit.
"""

from __future__ import annotations

import argparse
from dataclasses import asdict, dataclass, field
import json
import os
from pathlib import Path
import subprocess
import sys
import threading
import time
from typing import Dict, List, Optional, Sequence

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_common import (  # noqa: E402
    _qos,
    BASE_FRAME,
    Child,
    cpu_total,
    DRAIN_S,
    loadavg,
    NS,
    PARAMS_FILE,
    percentile,
    Recorder,
    REPO,
    STARTUP_TIMEOUT_S,
)
from bench_drivers import Driver  # noqa: E402

CASES = ('three-topics', 'chunks')


@dataclass
class LoadResult:
    """One run: target, input, hog or not, and the figures of the module docstring."""

    target: str
    input_mode: str
    hog: bool
    sent: int = 0
    received: int = 0
    drops: int = 0
    p50_ms: float = 0.0
    p99_ms: float = 0.0
    max_ms: float = 0.0
    hog_p50_ms: Optional[float] = None
    hog_p99_ms: Optional[float] = None
    recovery_ms: Optional[float] = None
    other_cpu_pct: float = 0.0
    load: str = ''
    notes: List[str] = field(default_factory=list)


def node_cmd(target: str, input_mode: str, depth: int, extra: Sequence[str]) -> List[str]:
    """Return the command line of the node under test."""
    if target == 'echo':
        return [sys.executable, str(REPO / 'benchmarks' / 'echo_node.py'), '--input', input_mode,
                '--ros-args', '-p', f'qos.setpoint_depth:={depth}']
    cmd = [sys.executable, '-m', 'stewart_dynamics.node.node', '--ros-args', '--params-file',
           str(PARAMS_FILE), '-p', f'qos.setpoint_depth:={depth}']
    if input_mode == 'chunks':  # what a joint_trajectory_controller setup switches on
        cmd += ['-p', 'outputs.leg_trajectory:=true', '-p', 'outputs.joint_state:=false',
                '-p', 'outputs.effort_command:=false']
    for e in extra:
        cmd += ['-p', e]
    return cmd


class ChunkDriver:
    """Publisher of trajectory chunks and a receiver of legs/joint_trajectory (own threads)."""

    def __init__(self, context, depth: int, points: int):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory

        self.node = rclpy.create_node('bench_chunk_driver', context=context)
        self.pub = self.node.create_publisher(
            MultiDOFJointTrajectory, 'platform/trajectory_setpoint', _qos(depth)
        )
        self.points = points
        self.sent: Dict[int, int] = {}
        self.arrivals: Dict[int, int] = {}
        self.stop_event = threading.Event()
        self.node.create_subscription(JointTrajectory, 'legs/joint_trajectory', self._on_jt,
                                      _qos(depth))
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self._spin = threading.Thread(target=self._spin_loop, daemon=True)
        self._spin.start()

    def _spin_loop(self) -> None:
        while not self.stop_event.is_set():
            self.executor.spin_once(timeout_sec=0.05)

    def _on_jt(self, msg) -> None:
        key = msg.header.stamp.sec * NS + msg.header.stamp.nanosec
        self.arrivals.setdefault(key, time.monotonic_ns())

    def wait_matched(self, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.pub.get_subscription_count() >= 1 and self.node.count_publishers(
                'legs/joint_trajectory'
            ) >= 1:
                return True
            time.sleep(0.05)
        return False

    def message(self, start_ns: int):
        """Return a chunk of the benchmark's slow sine near home, ``self.points`` at 1 kHz."""
        import math

        from geometry_msgs.msg import Transform, Twist
        from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

        msg = MultiDOFJointTrajectory()
        msg.header.frame_id = BASE_FRAME
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(start_ns, NS)
        msg.joint_names = ['platform']
        w, A = 2 * math.pi * 0.5, 0.01
        for k in range(self.points):
            t = (start_ns + k * 1_000_000) / NS
            pt = MultiDOFJointTrajectoryPoint()
            tf = Transform()
            tf.translation.z = 0.78 + A * math.sin(w * t)
            tf.rotation.w = 1.0
            v, a = Twist(), Twist()
            v.linear.z = A * w * math.cos(w * t)
            a.linear.z = -A * w * w * math.sin(w * t)
            pt.transforms, pt.velocities, pt.accelerations = [tf], [v], [a]
            pt.time_from_start.nanosec = k * 1_000_000
            msg.points.append(pt)
        return msg

    def run(self, period_s: float, n: int, lead_s: float = 0.1) -> None:
        """Publish ``n`` chunks ``period_s`` apart on absolute deadlines, ``lead_s`` ahead."""
        t0 = time.monotonic_ns() + 1_000_000
        for k in range(n):
            if self.stop_event.is_set():
                break
            d = t0 + int(k * period_s * NS) - time.monotonic_ns()
            if d > 0:
                time.sleep(d / NS)
            msg = self.message(time.time_ns() + int(lead_s * NS))
            key = msg.header.stamp.sec * NS + msg.header.stamp.nanosec
            self.sent[key] = time.monotonic_ns()
            self.pub.publish(msg)

    def close(self) -> None:
        self.stop_event.set()
        self._spin.join(timeout=2)
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()


def _hog(core: int) -> subprocess.Popen:
    cmd = [sys.executable, '-c', 'while 1: pass']
    if core >= 0:
        cmd = ['taskset', '-c', str(core)] + cmd
    return subprocess.Popen(cmd, start_new_session=True)


def _stop(proc: Optional[subprocess.Popen]) -> None:
    if proc is not None and proc.poll() is None:
        proc.kill()
        proc.wait(timeout=5)


def run_one(target: str, input_mode: str, hog: bool, args) -> LoadResult:
    """One run of the module docstring; raises RuntimeError when the node does not start."""
    import rclpy
    from rclpy.context import Context

    r = LoadResult(target, input_mode, hog, load=loadavg())
    ctx = Context()
    rclpy.init(context=ctx, domain_id=args.domain)
    child = Child(node_cmd(target, input_mode, args.qos_depth, args.param),
                  f'load_{target}_{input_mode}')
    driver = recorder = hog_proc = None
    try:
        child.wait_for_text('ready', STARTUP_TIMEOUT_S)
        if input_mode == 'three-topics':
            recorder = Recorder('process', args.qos_depth, True)
            recorder.start(ctx)
            driver = Driver(ctx, args.qos_depth, True)
            if not driver.wait_matched(STARTUP_TIMEOUT_S):
                raise RuntimeError('the node did not subscribe')
            time.sleep(0.5)
            driver.run(200.0, 200, False, {})  # pre-roll: discovery of the outputs, first calls
            time.sleep(0.5)
            driver.sent = {}
            n = int(round(args.rate * args.duration))
            work = threading.Thread(target=driver.run, args=(args.rate, n, True, {}), daemon=True)
        else:
            driver = ChunkDriver(ctx, args.qos_depth, args.chunk_points)
            if not driver.wait_matched(STARTUP_TIMEOUT_S):
                raise RuntimeError('the node did not subscribe / publish legs/joint_trajectory')
            driver.run(args.chunk_period, 5)  # pre-roll
            time.sleep(0.5)
            driver.sent, driver.arrivals = {}, {}
            n = int(round(args.duration / args.chunk_period))
            work = threading.Thread(
                target=driver.run, args=(args.chunk_period, n, args.chunk_lead), daemon=True
            )
        all0, _ = cpu_total()
        w0 = time.monotonic()
        work.start()
        hog_on = hog_off = None
        if hog:
            time.sleep(args.hog_start)
            hog_on = time.monotonic_ns()
            hog_proc = _hog(args.hog_core)
            time.sleep(max(0.0, args.duration - args.hog_start - args.hog_stop))
            _stop(hog_proc)
            hog_off = time.monotonic_ns()
        work.join(timeout=args.duration * 2 + 30)
        time.sleep(DRAIN_S)
        all1, _ = cpu_total()
        own = 100.0 if hog else 0.0  # the hog itself
        r.other_cpu_pct = max(0.0, 100.0 * (all1 - all0) / (time.monotonic() - w0) - own)
        sent = dict(driver.sent)
        arrivals = recorder.collect() if recorder is not None else dict(driver.arrivals)
        lat = {s: (arrivals[s] - t) / 1e6 for s, t in sent.items() if s in arrivals}
        r.sent, r.received = len(sent), len(lat)
        r.drops = r.sent - r.received
        vals = sorted(lat.values())
        if vals:
            r.p50_ms, r.p99_ms, r.max_ms = percentile(vals, 50), percentile(vals, 99), vals[-1]
        if hog:
            during = sorted(v for s, v in lat.items() if hog_on <= sent[s] <= hog_off)
            if during:
                r.hog_p50_ms, r.hog_p99_ms = percentile(during, 50), percentile(during, 99)
            before = sorted(v for s, v in lat.items() if sent[s] < hog_on)
            limit = max(args.recovered_ms, 1.5 * percentile(before, 99) if before else 0.0)
            slow = [sent[s] for s, v in lat.items() if sent[s] > hog_off and v > limit]
            lost_after = [t for s, t in sent.items() if s not in lat and t > hog_off]
            last = max(slow + lost_after, default=None)
            r.recovery_ms = 0.0 if last is None else (last - hog_off) / 1e6
    finally:
        _stop(hog_proc)
        if driver is not None:
            if isinstance(driver, ChunkDriver):
                driver.close()
            else:
                driver.destroy()
        if recorder is not None:
            recorder.stop()
        code = child.stop()
        if code not in (0, None, -2):
            r.notes.append(f'node exit {code}')
        warnings = child.log().count('WARN')
        if warnings:
            r.notes.append(f'{warnings} warnings in the node log')
        rclpy.try_shutdown(context=ctx)
    return r


def _f(v: Optional[float]) -> str:
    return '-' if v is None else f'{v:.2f}'


def main(argv: Optional[Sequence[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--cases', default=','.join(CASES), help='comma list of ' + ', '.join(CASES))
    ap.add_argument('--targets', default='feedforward,echo')
    ap.add_argument('--hog-modes', default='off,on', help='comma list of off, on')
    ap.add_argument('--rate', type=float, default=1000.0, help='three-topic rate [Hz]')
    ap.add_argument('--duration', type=float, default=12.0, help='measured seconds per run')
    ap.add_argument('--repeat', type=int, default=1)
    ap.add_argument('--chunk-points', type=int, default=50)
    ap.add_argument('--chunk-period', type=float, default=0.05, help='[s] between chunks')
    ap.add_argument('--chunk-lead', type=float, default=0.1,
                    help="[s] from a chunk's send to its first point")
    ap.add_argument('--hog-core', type=int, default=1, help='taskset core (-1: not pinned)')
    ap.add_argument('--hog-start', type=float, default=2.0, help='[s] into the phase')
    ap.add_argument('--hog-stop', type=float, default=4.0, help='[s] before its end')
    ap.add_argument('--recovered-ms', type=float, default=10.0,
                    help='latency below which the stream counts as recovered [ms]')
    ap.add_argument('--qos-depth', type=int, default=1000)
    ap.add_argument('--param', action='append', default=[], help='-p NAME:=VALUE for the node')
    ap.add_argument('--domain', type=int, default=int(os.environ.get('ROS_DOMAIN_ID', '78')))
    ap.add_argument('--json', default=None)
    args = ap.parse_args(argv)
    os.environ['ROS_DOMAIN_ID'] = str(args.domain)
    print(f'nproc {os.cpu_count()}; load {loadavg()}; hog on core {args.hog_core} from '
          f'{args.hog_start} s to {args.duration - args.hog_stop} s of {args.duration} s; node '
          f'params {args.param}', flush=True)
    header = (f'{"target":<12}{"input":<14}{"hog":<5}{"sent":>7}{"recv":>7}{"drops":>6}'
              f'{"p50ms":>8}{"p99ms":>8}{"maxms":>8}{"hogp50":>8}{"hogp99":>8}{"recov_ms":>9}'
              f'{"oth%":>6}  load')
    print(header, flush=True)
    results = []
    for _ in range(args.repeat):
        for case in args.cases.split(','):
            for hog in [m == 'on' for m in args.hog_modes.split(',')]:
                for target in args.targets.split(','):
                    try:
                        r = run_one(target, case, hog, args)
                    except RuntimeError as exc:
                        print(f'{target} {case} hog={hog}: FAILED {exc}', flush=True)
                        continue
                    results.append(r)
                    print(f'{r.target:<12}{r.input_mode:<14}{"on" if r.hog else "off":<5}'
                          f'{r.sent:>7}{r.received:>7}{r.drops:>6}{r.p50_ms:>8.2f}'
                          f'{r.p99_ms:>8.2f}{r.max_ms:>8.1f}{_f(r.hog_p50_ms):>8}'
                          f'{_f(r.hog_p99_ms):>8}{_f(r.recovery_ms):>9}{r.other_cpu_pct:>6.0f}'
                          f'  {r.load} {"; ".join(r.notes)}', flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps([asdict(r) for r in results], indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())

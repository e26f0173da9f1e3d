#!/usr/bin/env python3
"""End-to-end benchmark of the ``stewart_feedforward`` node over DDS (rclpy, Fast DDS, one machine).

The node under test runs as a subprocess: the feedforward node (``--target``, default) or the echo baseline
(``--baseline``, benchmarks/echo_node.py: same subscriptions, pairing by stamp, QoS and output sizes, no
dynamics). In this process a *driver* thread publishes setpoints (a slow sine near the home pose, frame
``stewart_base``) at ``--rate`` Hz on absolute ``time.monotonic_ns`` deadlines, and a *receiver* records
every legs/feedforward JointState arrival. ``--input three-topics`` (default): pose, twist and accel with one
header.stamp; ``--input trajectory``: one 1-point trajectory_msgs/MultiDOFJointTrajectory per setpoint on
platform/trajectory_setpoint (the echo baseline then subscribes to that topic instead). The
receiver is a separate process by default (``--receiver process``; ``thread`` = an executor thread in this
process). Both sides use CLOCK_MONOTONIC, which is system-wide on Linux, so the latencies compare directly.

Latency = JointState arrival - the instant just before ``publish()`` of the LAST of the three messages of
the stamp, or of the single trajectory message (send table keyed by stamp). Drops = setpoints sent - distinct stamps received (within a 2 s
drain). RSS (VmRSS of /proc/<pid>/status) of the node at start (ready, nothing sent), after warm-up (the
pre-roll and 2 s of load) and at the end; the node's CPU share (utime+stime) during the run.

Usage (repo root)::

    .venv/bin/python benchmarks/bench_node.py --quick                # smoke: node + echo, 1 kHz, 3 s
    .venv/bin/python benchmarks/bench_node.py                        # node + echo, 1 kHz, 30 s
    .venv/bin/python benchmarks/bench_node.py --target --duration 110 --repeat 1   # >= 100k setpoints
    .venv/bin/python benchmarks/bench_node.py --sweep                # 1..3 kHz, 10 s each, node + echo
    .venv/bin/python benchmarks/bench_node.py --sweep --input trajectory   # the same, one message per setpoint
    .venv/bin/python benchmarks/bench_node.py --executors single,multi,events --duration 10

``--baseline`` / ``--target`` restrict to the echo node / the feedforward node (default: both).
``--executor`` single|multi|events: the executor of the node under test. ``single`` runs the real
``feedforward_node`` console script (rclpy.spin = SingleThreadedExecutor); ``multi``/``events`` run the
same FeedforwardNode class under MultiThreadedExecutor(2) / rclpy.experimental.EventsExecutor through a
wrapper in this file (the node itself has no executor option). Every wait is bounded; subprocesses are
stopped (SIGINT, then SIGKILL) on exit and on Ctrl-C. Set ROS_DOMAIN_ID (default here: 77).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

REPO = Path(__file__).resolve().parents[1]
PARAMS_FILE = REPO / 'config' / 'stewart_platform.yaml'
VENV_BIN = Path(sys.executable).parent
NS = 1_000_000_000
STARTUP_TIMEOUT_S = 60.0
DRAIN_S = 2.0
WARMUP_S = 2.0
PREROLL = 200  # setpoints at 200 Hz before every measured phase (discovery, first-call costs)
BASE_FRAME = 'stewart_base'
SWEEP_RATES = (1000, 1500, 2000, 2500, 3000)
#: A rate is "sustained" when nothing is dropped and the MEDIAN latency stays below this [ms] (no standing
#: backlog). Not the p99: on this VM a plain Python 1 ms sleep loop alone sees 20-200 ms scheduling stalls.
SUSTAINED_P50_MS = 5.0


# --------------------------------------------------------------------------------------------------
# helpers without ROS
# --------------------------------------------------------------------------------------------------
def rss_kib(pid: int) -> Optional[int]:
    try:
        for line in Path(f'/proc/{pid}/status').read_text().splitlines():
            if line.startswith('VmRSS:'):
                return int(line.split()[1])
    except OSError:
        return None
    return None


def cpu_s(pid: int) -> Optional[float]:
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')
    except (OSError, IndexError, ValueError):
        return None


def cpu_total() -> Tuple[float, float]:
    """(busy, steal) CPU seconds of the whole machine, all cores (/proc/stat; steal = taken by the host)."""
    v = [int(x) for x in Path('/proc/stat').read_text().splitlines()[0].split()[1:]]
    tick = os.sysconf('SC_CLK_TCK')
    busy = v[0] + v[1] + v[2] + v[5] + v[6]  # user nice system irq softirq (guest is inside user)
    return busy / tick, (v[7] if len(v) > 7 else 0) / tick


def wait_quiet(max_wait: float, threshold_pct: float = 25.0) -> float:
    """Wait (at most ``max_wait`` s) until the machine is below ``threshold_pct`` busy (percent of ONE core)
    over 1 s; returns the last measured busy percent."""
    deadline = time.monotonic() + max_wait
    while True:
        b0, _ = cpu_total()
        time.sleep(1.0)
        b1, _ = cpu_total()
        busy = 100.0 * (b1 - b0)
        if busy < threshold_pct or time.monotonic() >= deadline:
            return busy


def loadavg() -> str:
    try:
        return ' '.join(Path('/proc/loadavg').read_text().split()[:3])
    except OSError:
        return '?'


def percentile(sorted_vals: Sequence[float], q: float) -> float:
    if not sorted_vals:
        return math.nan
    k = min(len(sorted_vals) - 1, max(0, int(math.ceil(q / 100.0 * len(sorted_vals))) - 1))
    return sorted_vals[k]


def median(vals: Sequence[float]) -> float:
    v = sorted(x for x in vals if x == x)
    if not v:
        return math.nan
    n = len(v)
    return v[n // 2] if n % 2 else 0.5 * (v[n // 2 - 1] + v[n // 2])


class Child:
    """A subprocess with its output in a temp file; stop() = SIGINT, bounded wait, then SIGKILL."""

    def __init__(self, cmd: List[str], name: str, stdout_pipe: bool = False):
        self.name = name
        self.log_path = Path(tempfile.mkstemp(prefix=f'bench_{name}_', suffix='.log')[1])
        self._log = open(self.log_path, 'wb')
        env = dict(os.environ, PYTHONUNBUFFERED='1', RCUTILS_LOGGING_BUFFERED_STREAM='0')
        env.pop(
            '_ROS_WHEELS_BOOTSTRAP_COMPLETE', None
        )  # let the child compute its own LD_LIBRARY_PATH
        self.proc = subprocess.Popen(
            cmd,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            env=env,
            cwd=str(REPO),
            start_new_session=True,
        )  # Ctrl-C reaches us only; we stop it ourselves

    def log(self) -> str:
        try:
            return self.log_path.read_text(errors='replace')
        except OSError:
            return ''

    def wait_for_text(self, text: str, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if text in self.log():
                return
            if self.proc.poll() is not None:
                raise RuntimeError(
                    f'{self.name} exited with {self.proc.returncode}:\n{self.log()[-3000:]}'
                )
            time.sleep(0.05)
        raise RuntimeError(f"{self.name}: no '{text}' after {timeout} s:\n{self.log()[-3000:]}")

    def stop(self, timeout: float = 8.0) -> Optional[int]:
        if self.proc.poll() is None:
            try:
                self.proc.send_signal(signal.SIGINT)
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                try:
                    self.proc.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    pass
        self._log.close()
        return self.proc.returncode


# --------------------------------------------------------------------------------------------------
# results
# --------------------------------------------------------------------------------------------------
@dataclass
class PhaseResult:
    target: str
    executor: str
    rate_hz: float
    duration_s: float
    input_mode: str = 'three-topics'
    sent: int = 0
    received: int = 0
    drops: int = 0
    p50_ms: float = math.nan
    p95_ms: float = math.nan
    p99_ms: float = math.nan
    max_ms: float = math.nan
    send_rate_hz: float = math.nan
    late_ticks: int = 0  # driver ticks started more than one period late
    node_cpu_pct: float = math.nan
    rss_start_kib: Optional[int] = None
    rss_warm_kib: Optional[int] = None
    rss_end_kib: Optional[int] = None
    rss_series: List[Tuple[int, int]] = field(default_factory=list)  # (setpoints sent, RSS KiB)
    load: str = ''
    foreign_cpu_pct: float = (
        math.nan
    )  # CPU used by other processes during the phase [% of one core]
    publish_max_ms: float = math.nan  # longest setpoint publish (3 messages or 1 trajectory) [ms]
    publish_slow: int = 0  # setpoint publishes longer than 2 ms
    steal_pct: float = (
        math.nan
    )  # CPU time stolen by the hypervisor during the phase [% of one core]
    harness_cpu_pct: float = math.nan  # driver + receiver CPU [% of one core]
    node_warnings: int = 0

    @property
    def sustained(self) -> bool:
        return self.sent > 0 and self.drops == 0 and self.p50_ms <= SUSTAINED_P50_MS


# --------------------------------------------------------------------------------------------------
# ROS parts (imported lazily so that --help works without a sourced ROS)
# --------------------------------------------------------------------------------------------------
def _qos(depth: int):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )


class Recorder:
    """JointState arrivals: stamp [ns] -> first arrival (monotonic ns). In-process thread or subprocess."""

    def __init__(self, mode: str, depth: int, raw: bool = True):
        self.raw = raw
        self.mode = mode
        self.depth = depth
        self._child: Optional[Child] = None
        self._out: Optional[Path] = None
        self.arrivals: Dict[int, int] = {}

    # thread mode ---------------------------------------------------------------------------------
    def start(self, context) -> None:
        if self.mode == 'process':
            fd, name = tempfile.mkstemp(prefix='bench_rx_', suffix='.json')
            os.close(fd)
            self._out = Path(name)
            self._child = Child(
                [
                    sys.executable,
                    str(Path(__file__).resolve()),
                    '--_receiver',
                    name,
                    '--qos-depth',
                    str(self.depth),
                ]
                + ([] if self.raw else ['--no-raw']),
                'receiver',
            )
            self._child.wait_for_text('receiver-ready', STARTUP_TIMEOUT_S)
            return
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from sensor_msgs.msg import JointState

        self._node = rclpy.create_node('bench_receiver', context=context)
        arrivals = self.arrivals
        mono = time.monotonic_ns

        def on_js(msg, arrivals=arrivals, mono=mono):
            t = mono()
            s = msg.header.stamp
            arrivals.setdefault(s.sec * NS + s.nanosec, t)

        self._sub = self._node.create_subscription(
            JointState, 'legs/feedforward', on_js, _qos(self.depth)
        )
        self._exec = SingleThreadedExecutor(context=context)
        self._exec.add_node(self._node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()
        deadline = time.monotonic() + STARTUP_TIMEOUT_S
        while self._node.count_publishers('legs/feedforward') < 1 and time.monotonic() < deadline:
            time.sleep(0.05)

    def _spin(self) -> None:
        try:
            self._exec.spin()
        except Exception:  # noqa: BLE001 - shutdown races
            pass

    def collect(self) -> Dict[int, int]:
        """Arrivals so far (process mode: stops the receiver, which writes its table)."""
        if self.mode == 'process':
            if self._child is not None:
                self._child.stop()
                self._child = None
                try:
                    data = json.loads(self._out.read_text() or '[]')
                except (OSError, ValueError):
                    data = []
                self.arrivals = {int(s): int(t) for s, t in data}
        return self.arrivals

    def stop(self) -> None:
        if self._child is not None:
            self._child.stop()
            self._child = None
        if self.mode == 'thread' and hasattr(self, '_exec'):
            self._exec.shutdown(timeout_sec=2.0)
            self._node.destroy_node()


def receiver_main(out: str, depth: int, raw: bool = True) -> int:
    """``--_receiver OUT``: subscribe to legs/feedforward, on SIGINT write [[stamp, arrival], ...] to OUT."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from sensor_msgs.msg import JointState

    rclpy.init()
    signal.signal(signal.SIGTERM, lambda *_: signal.raise_signal(signal.SIGINT))
    node = rclpy.create_node('bench_receiver')
    arrivals: Dict[int, int] = {}
    mono = time.monotonic_ns

    unpack = struct.Struct('<iI').unpack_from

    def on_raw(
        data: bytes,
    ):  # CDR: 4-byte encapsulation header, then header.stamp (int32 sec, uint32 ns)
        t = mono()
        sec, nsec = unpack(data, 4)
        arrivals.setdefault(sec * NS + nsec, t)

    def on_js(msg):
        t = mono()
        s = msg.header.stamp
        arrivals.setdefault(s.sec * NS + s.nanosec, t)

    if raw:
        node.create_subscription(JointState, 'legs/feedforward', on_raw, _qos(depth), raw=True)
    else:
        node.create_subscription(JointState, 'legs/feedforward', on_js, _qos(depth))
    deadline = time.monotonic() + STARTUP_TIMEOUT_S
    while node.count_publishers('legs/feedforward') < 1 and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    print('receiver-ready', flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        Path(out).write_text(json.dumps(list(arrivals.items())))
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def serve_feedforward(executor_kind: str) -> int:
    """``--_serve EXECUTOR --ros-args ...``: FeedforwardNode under another executor (the node has no option)."""
    import rclpy

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from echo_node import spin
    from stewart_dynamics.ros.node import FeedforwardNode

    rclpy.init(args=sys.argv)
    return spin(FeedforwardNode, executor_kind)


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
        cmd = [str(exe)] if exe.exists() else [sys.executable, '-m', 'stewart_dynamics.ros.node']
        cmd += ['--ros-args', '--params-file', str(PARAMS_FILE)]
    else:
        cmd = [
            sys.executable,
            str(Path(__file__).resolve()),
            '--_serve',
            executor,
            '--ros-args',
            '--params-file',
            str(PARAMS_FILE),
        ]
    cmd += ['-p', f'qos.setpoint_depth:={depth}']
    for e in extra if target == 'feedforward' else ():
        cmd += ['-p', e]
    return cmd


class Driver:
    """Publishers of the setpoint topic(s) and the precise publishing loop (own thread).

    ``input_mode`` ``three-topics``: pose + twist + accel per setpoint; ``trajectory``: one 1-point
    MultiDOFJointTrajectory per setpoint on platform/trajectory_setpoint (see TrajectoryDriver)."""

    def __init__(self, context, depth: int, raw: bool = True):
        import rclpy
        from geometry_msgs.msg import AccelStamped, PoseStamped, TwistStamped

        self.node = rclpy.create_node('bench_driver', context=context)
        q = _qos(depth)
        self._init_common(raw)
        self._init_topics(PoseStamped, TwistStamped, AccelStamped, q)

    def _init_common(self, raw: bool) -> None:
        self.sent: Dict[int, int] = {}  # stamp [ns] -> monotonic ns just before the last publish
        self.last_stamp = time.time_ns()
        self.stop_event = threading.Event()
        self.count = 0
        self.raw = raw

    def _init_topics(self, PoseStamped, TwistStamped, AccelStamped, q) -> None:
        raw = self.raw
        self.pubs = [
            self.node.create_publisher(PoseStamped, 'platform/pose_setpoint', q),
            self.node.create_publisher(TwistStamped, 'platform/twist_setpoint', q),
            self.node.create_publisher(AccelStamped, 'platform/accel_setpoint', q),
        ]
        self.msgs = [PoseStamped(), TwistStamped(), AccelStamped()]
        for m in self.msgs:
            m.header.frame_id = BASE_FRAME
        if raw:  # pre-serialized CDR templates; the varying fields are patched in place (offsets found below)
            from rclpy.serialization import serialize_message

            pose, twist, accel = self.msgs
            pose.pose.position.z, pose.pose.orientation.z, pose.pose.orientation.w = (
                101.5,
                102.5,
                103.5,
            )
            twist.twist.linear.z, twist.twist.angular.z = 104.5, 105.5
            accel.accel.linear.z, accel.accel.angular.z = 106.5, 107.5
            self.bufs = [bytearray(serialize_message(m)) for m in self.msgs]
            off = lambda b, v: b.find(struct.pack('<d', v))  # noqa: E731
            self.offsets = [
                off(self.bufs[0], 101.5),
                off(self.bufs[0], 102.5),
                off(self.bufs[0], 103.5),
                off(self.bufs[1], 104.5),
                off(self.bufs[1], 105.5),
                off(self.bufs[2], 106.5),
                off(self.bufs[2], 107.5),
            ]
            assert min(self.offsets) > 12, self.offsets

    def wait_matched(self, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if all(p.get_subscription_count() >= 1 for p in self.pubs):
                return True
            time.sleep(0.05)
        return False

    def run(self, rate: float, n: int, record: bool, out: dict) -> None:
        """Publish ``n`` setpoints at ``rate`` Hz (absolute deadlines; sleep, no busy-wait)."""
        pose, twist, accel = self.msgs
        pp, tp, ap = self.pubs
        period = NS / rate
        mono, sleep = time.monotonic_ns, time.sleep
        w = 2 * math.pi * 0.5  # 0.5 Hz sine: 10 mm heave, 0.02 rad yaw (valid near home)
        A, Y = 0.01, 0.02
        stamp0 = max(time.time_ns(), self.last_stamp + NS // 1000)
        t0 = mono() + 1_000_000
        late = 0
        pub_max = pub_slow = 0
        sent = self.sent
        raw = self.raw
        if raw:
            bufs = self.bufs
            b0, b1, b2 = bufs
            targets = list(zip((b0, b0, b0, b1, b1, b2, b2), self.offsets))
            pack_stamp = struct.Struct('<iI').pack_into
            pack_d = struct.Struct('<d').pack_into
        for k in range(n):
            if self.stop_event.is_set():
                break
            deadline = t0 + int(k * period)
            d = deadline - mono()
            if d > 0:
                sleep(d / NS)
            elif -d > period:
                late += 1
            stamp_ns = stamp0 + int(k * period)
            t = (stamp_ns - stamp0) / NS
            s, c = math.sin(w * t), math.cos(w * t)
            sec, nsec = divmod(stamp_ns, NS)
            yaw = Y * s
            if raw:
                vals = (
                    0.78 + A * s,
                    math.sin(yaw / 2),
                    math.cos(yaw / 2),
                    A * w * c,
                    Y * w * c,
                    -A * w * w * s,
                    -Y * w * w * s,
                )
                for b in bufs:
                    pack_stamp(b, 4, sec, nsec)
                for (b, o), v in zip(targets, vals):
                    pack_d(b, o, v)
                t_first = mono()
                pp.publish(bytes(b0))
                tp.publish(bytes(b1))
                t_last = mono()
                ap.publish(bytes(b2))
                t_end = mono()
                if t_end - t_first > pub_max:
                    pub_max = t_end - t_first
                if t_end - t_first > 2_000_000:
                    pub_slow += 1
                if record:
                    sent[stamp_ns] = t_last
                self.last_stamp = stamp_ns
                self.count += 1
                continue
            for m in self.msgs:
                m.header.stamp.sec = sec
                m.header.stamp.nanosec = nsec
            pose.pose.position.z = 0.78 + A * s
            pose.pose.orientation.z = math.sin(yaw / 2)
            pose.pose.orientation.w = math.cos(yaw / 2)
            twist.twist.linear.z = A * w * c
            twist.twist.angular.z = Y * w * c
            accel.accel.linear.z = -A * w * w * s
            accel.accel.angular.z = -Y * w * w * s
            pp.publish(pose)
            tp.publish(twist)
            t_last = mono()
            ap.publish(accel)
            if record:
                sent[stamp_ns] = t_last
            self.last_stamp = stamp_ns
            self.count += 1
        out['late'] = late
        out['pub_max_ns'], out['pub_slow'] = pub_max, pub_slow
        out['elapsed_ns'] = mono() - t0

    def destroy(self) -> None:
        self.node.destroy_node()


class TrajectoryDriver(Driver):
    """One ``trajectory_msgs/MultiDOFJointTrajectory`` per setpoint on ``platform/trajectory_setpoint``:
    header.stamp = setpoint stamp, frame ``stewart_base``, joint_names ['platform'], one point with
    time_from_start 0, one transform (translation = position, rotation = quaternion), one velocity Twist and
    one acceleration Twist. Same 0.5 Hz sine, same deadlines as the three-topic driver; latency runs from just
    before the single publish. ``raw``: a pre-serialized CDR template patched in place."""

    def __init__(self, context, depth: int, raw: bool = True):
        import rclpy
        from geometry_msgs.msg import Transform, Twist
        from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

        self.node = rclpy.create_node('bench_driver', context=context)
        self._init_common(raw)
        self.pubs = [
            self.node.create_publisher(
                MultiDOFJointTrajectory, 'platform/trajectory_setpoint', _qos(depth)
            )
        ]
        msg = MultiDOFJointTrajectory()
        msg.header.frame_id = BASE_FRAME
        msg.joint_names = ['platform']
        pt = MultiDOFJointTrajectoryPoint()
        tf = Transform()
        tf.rotation.w = 1.0
        pt.transforms, pt.velocities, pt.accelerations = [tf], [Twist()], [Twist()]
        msg.points = [pt]
        self.msg = msg
        if raw:
            from rclpy.serialization import serialize_message

            tf.translation.z, tf.rotation.z, tf.rotation.w = 101.5, 102.5, 103.5
            pt.velocities[0].linear.z, pt.velocities[0].angular.z = 104.5, 105.5
            pt.accelerations[0].linear.z, pt.accelerations[0].angular.z = 106.5, 107.5
            self.buf = bytearray(serialize_message(msg))
            self.offsets = [
                self.buf.find(struct.pack('<d', v))
                for v in (101.5, 102.5, 103.5, 104.5, 105.5, 106.5, 107.5)
            ]
            assert min(self.offsets) > 12, self.offsets
            tf.rotation.z, tf.rotation.w = 0.0, 1.0

    def run(self, rate: float, n: int, record: bool, out: dict) -> None:
        (pub,) = self.pubs
        msg = self.msg
        tf = msg.points[0].transforms[0]
        vel, acc = msg.points[0].velocities[0], msg.points[0].accelerations[0]
        period = NS / rate
        mono, sleep = time.monotonic_ns, time.sleep
        w = 2 * math.pi * 0.5
        A, Y = 0.01, 0.02
        stamp0 = max(time.time_ns(), self.last_stamp + NS // 1000)
        t0 = mono() + 1_000_000
        late = pub_max = pub_slow = 0
        sent = self.sent
        raw = self.raw
        if raw:
            buf, offsets = self.buf, self.offsets
            pack_stamp = struct.Struct('<iI').pack_into
            pack_d = struct.Struct('<d').pack_into
        for k in range(n):
            if self.stop_event.is_set():
                break
            deadline = t0 + int(k * period)
            d = deadline - mono()
            if d > 0:
                sleep(d / NS)
            elif -d > period:
                late += 1
            stamp_ns = stamp0 + int(k * period)
            t = (stamp_ns - stamp0) / NS
            s, c = math.sin(w * t), math.cos(w * t)
            sec, nsec = divmod(stamp_ns, NS)
            yaw = Y * s
            vals = (
                0.78 + A * s,
                math.sin(yaw / 2),
                math.cos(yaw / 2),
                A * w * c,
                Y * w * c,
                -A * w * w * s,
                -Y * w * w * s,
            )
            if raw:
                pack_stamp(buf, 4, sec, nsec)
                for o, v in zip(offsets, vals):
                    pack_d(buf, o, v)
                data = bytes(buf)
            else:
                msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
                tf.translation.z, tf.rotation.z, tf.rotation.w = vals[0], vals[1], vals[2]
                vel.linear.z, vel.angular.z, acc.linear.z, acc.angular.z = (
                    vals[3],
                    vals[4],
                    vals[5],
                    vals[6],
                )
                data = msg
            t_first = mono()
            pub.publish(data)
            t_end = mono()
            if t_end - t_first > pub_max:
                pub_max = t_end - t_first
            if t_end - t_first > 2_000_000:
                pub_slow += 1
            if record:
                sent[stamp_ns] = t_first
            self.last_stamp = stamp_ns
            self.count += 1
        out['late'] = late
        out['pub_max_ns'], out['pub_slow'] = pub_max, pub_slow
        out['elapsed_ns'] = mono() - t0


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
    ):
        import rclpy
        from rclpy.context import Context

        self.target, self.executor, self.input_mode = target, executor, input_mode
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node_proc = Child(
            node_command(target, executor, depth, node_params, input_mode), f'{target}_{executor}'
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


# --------------------------------------------------------------------------------------------------
# reporting
# --------------------------------------------------------------------------------------------------
HEADER = (
    f'{"target":<12}{"exec":<7}{"rate":>6}{"dur":>5}{"sent":>8}{"recv":>8}{"drops":>7}'
    f'{"p50ms":>8}{"p95ms":>8}{"p99ms":>8}{"maxms":>8}{"txHz":>8}{"late":>6}{"cpu%":>6}'
    f'{"rss0":>8}{"rssW":>8}{"rssE":>8}{"warn":>5}{"oth%":>6}{"hrn%":>6}{"stl%":>6}  load'
)


def row(r: PhaseResult) -> str:
    f = lambda v: '-' if v is None else str(v)  # noqa: E731
    return (
        f'{r.target:<12}{r.executor:<7}{r.rate_hz:>6.0f}{r.duration_s:>5.0f}{r.sent:>8}{r.received:>8}'
        f'{r.drops:>7}{r.p50_ms:>8.2f}{r.p95_ms:>8.2f}{r.p99_ms:>8.2f}{r.max_ms:>8.1f}{r.send_rate_hz:>8.0f}'
        f'{r.late_ticks:>6}{r.node_cpu_pct:>6.0f}{f(r.rss_start_kib):>8}{f(r.rss_warm_kib):>8}'
        f'{f(r.rss_end_kib):>8}{r.node_warnings:>5}{r.foreign_cpu_pct:>6.0f}{r.harness_cpu_pct:>6.0f}{r.steal_pct:>6.0f}  {r.load}'
    )


def summarize(all_results: List[PhaseResult], sweep: bool) -> None:
    print('\n== all runs (latency ms; RSS KiB: start / after warm-up / end) ==')
    print(HEADER)
    for r in all_results:
        print(row(r))
    groups: Dict[Tuple[str, str, float], List[PhaseResult]] = {}
    for r in all_results:
        groups.setdefault((r.target, r.executor, r.rate_hz), []).append(r)
    print('\n== medians over repeats ==')
    print(
        f'{"target":<12}{"exec":<7}{"rate":>6}{"runs":>5}{"drops":>7}{"p50ms":>8}{"p95ms":>8}{"p99ms":>8}{"maxms":>8}'
        f'{"cpu%":>6}{"oth%":>6}{"stl%":>6}{"sustained":>10}'
    )
    med: Dict[Tuple[str, str, float], dict] = {}
    for key, rs in groups.items():
        m = dict(
            drops=median([x.drops for x in rs]),
            p50=median([x.p50_ms for x in rs]),
            p95=median([x.p95_ms for x in rs]),
            p99=median([x.p99_ms for x in rs]),
            mx=median([x.max_ms for x in rs]),
            cpu=median([x.node_cpu_pct for x in rs]),
            ok=all(x.sustained for x in rs),
            oth=median([x.foreign_cpu_pct for x in rs]),
            stl=median([x.steal_pct for x in rs]),
        )
        med[key] = m
        print(
            f'{key[0]:<12}{key[1]:<7}{key[2]:>6.0f}{len(rs):>5}{m["drops"]:>7.0f}{m["p50"]:>8.2f}'
            f'{m["p95"]:>8.2f}{m["p99"]:>8.2f}{m["mx"]:>8.1f}{m["cpu"]:>6.0f}{m["oth"]:>6.0f}{m["stl"]:>6.0f}{"yes" if m["ok"] else "NO":>10}'
        )
    ratios = []
    for (t, e, rate), m in med.items():
        if t == 'feedforward' and ('echo', e, rate) in med:
            b = med[('echo', e, rate)]
            ratios.append(
                f'  {e:<7}{rate:>6.0f} Hz: p50 {m["p50"] / b["p50"]:.2f}x  p95 {m["p95"] / b["p95"]:.2f}x  p99 {m["p99"] / b["p99"]:.2f}x'
                f'  (target p99 <= 1.5x: {"met" if m["p99"] <= 1.5 * b["p99"] else "MISSED"})'
            )
    if ratios:
        print('\n== ratio feedforward / echo (medians) ==')
        print('\n'.join(ratios))
    if sweep:
        print(
            f'\n== highest sustained rate (0 drops, p50 <= {SUSTAINED_P50_MS:g} ms, every repeat) =='
        )
        for t, e in sorted({(k[0], k[1]) for k in med}):
            rates = sorted(k[2] for k in med if k[:2] == (t, e))
            best = None
            for rate in rates:
                if not med[(t, e, rate)]['ok']:
                    break
                best = rate
            print(
                f'  {t:<12}{e:<7}{"none" if best is None else f"{best:.0f} Hz"} (tried {", ".join(f"{x:.0f}" for x in rates)})'
            )
    for r in all_results:
        if len(r.rss_series) > 3 and r.sent >= 50_000:
            warm = [kib for n, kib in r.rss_series if n >= WARMUP_S * r.rate_hz] or [r.rss_end_kib]
            print(
                f'\nRSS {r.target}/{r.executor} over {r.sent} setpoints: start {r.rss_start_kib} KiB, after warm-up '
                f'{r.rss_warm_kib} KiB, end {r.rss_end_kib} KiB; after warm-up min {min(warm)} max {max(warm)} '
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
        help="comma list of feedforward, echo, echo_mimic (echo with the node's entity count)",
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
        help='driver/receiver use message objects instead of pre-serialized CDR (more harness CPU)',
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
    executors = args.executors.split(',') if args.executors else [args.executor]
    if args.sweep:
        rates = [float(x) for x in args.rates.split(',')] if args.rates else list(SWEEP_RATES)
        duration = args.duration if '--duration' in (argv or sys.argv) else 10.0
        phases = [(r, duration) for r in rates]
    else:
        phases = [(args.rate, args.duration)]
    print(
        f'machine: {platform.node()} nproc {os.cpu_count()} {_cpu_model()}; load {loadavg()}; '
        f'python {platform.python_version()}; ROS_DOMAIN_ID {args.domain}; receiver {args.receiver}; '
        f'qos depth {args.qos_depth}; input {args.input}; node params {args.param}; RMW {os.environ.get("RMW_IMPLEMENTATION", "default (Fast DDS)")}'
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
    sys.exit(main())

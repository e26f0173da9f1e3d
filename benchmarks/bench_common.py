#!/usr/bin/env python3
"""
Shared parts of the node benchmark (benchmarks/bench_node.py): measures, results, the receiver.

Helpers without ROS (process RSS and CPU time from /proc, machine load, percentiles), the
:class:`Child` subprocess wrapper, :class:`PhaseResult` (one measured phase), and the receiver of
legs/feedforward (:class:`Recorder`, in a thread or as ``bench_node.py --_receiver`` in its own
process). ROS modules are imported lazily, so that ``--help`` works without ROS.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import json
import math
import os
from pathlib import Path
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time
from typing import Dict, List, Optional, Sequence, Tuple

REPO = Path(__file__).resolve().parents[1]
PARAMS_FILE = REPO / 'config' / 'stewart_platform.yaml'
VENV_BIN = Path(sys.executable).parent
#: The benchmark's entry script: the receiver and the executor wrapper run it in subprocesses.
BENCH_SCRIPT = Path(__file__).resolve().parent / 'bench_node.py'
NS = 1_000_000_000
STARTUP_TIMEOUT_S = 60.0
DRAIN_S = 2.0
WARMUP_S = 2.0
PREROLL = 200  # setpoints at 200 Hz before every measured phase (discovery, first-call costs)
BASE_FRAME = 'stewart_base'
#: A rate is "sustained" when nothing is dropped and the MEDIAN latency stays below this [ms] (no
#: standing backlog). Not the p99: on this VM a plain Python 1 ms sleep loop alone sees 20-200 ms
#: scheduling stalls.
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
    """Return (busy, steal) CPU seconds of the machine, all cores (/proc/stat; steal: host's)."""
    v = [int(x) for x in Path('/proc/stat').read_text().splitlines()[0].split()[1:]]
    tick = os.sysconf('SC_CLK_TCK')
    busy = v[0] + v[1] + v[2] + v[5] + v[6]  # user nice system irq softirq (guest is inside user)
    return busy / tick, (v[7] if len(v) > 7 else 0) / tick


def wait_quiet(max_wait: float, threshold_pct: float = 25.0) -> float:
    """
    Wait (at most ``max_wait`` s) until the machine is below ``threshold_pct`` busy over 1 s.

    ``threshold_pct``: percent of ONE core. Returns the last measured busy percent.
    """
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

    def __init__(
        self,
        cmd: List[str],
        name: str,
        env: Optional[Dict[str, str]] = None,
        cwd: Optional[Path] = None,
    ):
        self.name = name
        self.log_path = Path(tempfile.mkstemp(prefix=f'bench_{name}_', suffix='.log')[1])
        self._log = open(self.log_path, 'wb')
        env = dict(
            os.environ, PYTHONUNBUFFERED='1', RCUTILS_LOGGING_BUFFERED_STREAM='0', **(env or {})
        )
        env.pop(
            '_ROS_WHEELS_BOOTSTRAP_COMPLETE', None
        )  # let the child compute its own LD_LIBRARY_PATH
        self.proc = subprocess.Popen(
            cmd,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            env=env,
            cwd=str(cwd or REPO),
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
    node_cpu_s: float = math.nan  # CPU time (user + system) of the node during the phase [s]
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
    """JointState arrivals: stamp [ns] -> first arrival (monotonic ns); a thread or a process."""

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
                    str(BENCH_SCRIPT),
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
    """Subscribe to legs/feedforward; on SIGINT write [[stamp, arrival], ...] to ``out``."""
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

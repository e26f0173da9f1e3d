"""The ``stewart-dynamics`` command: setpoint bags, offline replay, live play, compare, plot and the demo.

Subcommands (``stewart-dynamics SUBCOMMAND --help`` for each)::

    trajectory --output DIR|FILE.mcap [--rate HZ] [--duration S] [--message trajectory]
    replay IN --params P.yaml --output OUT          offline, no DDS: the core on every setpoint of IN
    play IN --output OUT [--rate-factor F]          live: through a running stewart_feedforward node
    compare A B [--rtol R] [--atol A]               two output bags, stamp by stamp
    plot SETPOINTS [--feedforward OUT] --output FIG.png
    demo                                            trajectory -> node -> record -> compare -> plot
    golden                                          re-record bags/paper_feedforward through the live node

Exit status: 0 success; 1 ``compare`` found a mismatch (or ``play`` lost setpoints with ``--strict``);
2 bad input (missing path, corrupt bag, wrong topics or types, unpaired stamps, bad parameters) -- a
one-line error on stderr and no output file left behind; 130 interrupted.

The pure parts (setpoint processing with the node's checks, the sizing report, the comparison) are plain
functions of arrays, tested without any file; the command functions only read, call them and write.
Stamps are integer nanoseconds; all setpoints are in the base frame R_b, SI units.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from stewart_dynamics.tools import bags
from stewart_dynamics.tools.bags import BagError
from stewart_dynamics.tools.trajectory import (
    DEFAULT_DURATION_S,
    DEFAULT_RATE_HZ,
    SetpointSeries,
    paper_trajectory,
)

PROG = 'stewart-dynamics'
EXIT_MISMATCH = 1
EXIT_BAD_INPUT = 2


class CliError(Exception):
    """A user-facing error: one line, exit status 2."""


# ------------------------------------------------------------------------------------------ locations


def repo_root() -> Path:
    """The source checkout this module lives in (``stewart_dynamics/..``)."""
    return Path(__file__).resolve().parents[3]


def _share_dir() -> Path | None:
    try:
        from ament_index_python.packages import get_package_share_directory

        return Path(get_package_share_directory('stewart_dynamics'))
    except Exception:  # noqa: BLE001 - not installed / no AMENT_PREFIX_PATH
        return None


def default_file(rel: str) -> Path:
    """``rel`` (e.g. ``config/stewart_platform.yaml``) in the source checkout, else in the package share."""
    p = repo_root() / rel
    if p.exists():
        return p
    share = _share_dir()
    if share is not None and (share / rel).exists():
        return share / rel
    return p


def default_params() -> Path:
    return default_file('config/stewart_platform.yaml')


# ---------------------------------------------------------------------------------- node parameters


def load_node_config(path: str | os.PathLike):
    """The model and the node's output-check limits from a ROS 2 parameter file.

    Returns ``(PlatformModel, OutputLimits, base_frame, joint_names)``; raises :class:`CliError` naming the
    bad parameter (ParameterError) or the unreadable file."""
    from stewart_dynamics.core.model import PlatformModel
    from stewart_dynamics.core.parameters import (
        ParameterError,
        PlatformParameters,
        load_parameter_file,
    )
    from stewart_dynamics.feedforward.checks import OutputLimits

    path = Path(path)
    if not path.is_file():
        raise CliError(f'parameter file {path}: no such file')
    try:
        params = PlatformParameters.from_yaml(path)
        section = load_parameter_file(
            path, model_only=False
        )  # the same section keys the node reads
        limits = OutputLimits.from_parameters(
            {k: section[k] for k in ('leg_length_limits', 'max_condition_number') if k in section}
        )
        model = PlatformModel(params)
    except ParameterError as exc:
        raise CliError(f'{path}: {exc}') from None
    return model, limits, params.base_frame, list(params.joint_names)


# ------------------------------------------------------------------------------- pure: processing


@dataclass
class ProcessResult:
    """Outcome of running setpoints through the node's checks and the core, in processing order.

    ``stamps`` (M,) int64 [ns] of the published setpoints; ``lengths``, ``rates``, ``accelerations``,
    ``forces`` (M, 6) [m, m/s, m/s^2, N]; ``total`` setpoints seen; ``rejected`` reason -> count and
    ``examples`` reason -> first detail (reasons are setpoint_checks.REJECT_REASONS)."""

    stamps: np.ndarray
    lengths: np.ndarray
    rates: np.ndarray
    accelerations: np.ndarray
    forces: np.ndarray
    condition: np.ndarray
    total: int
    rejected: Counter = field(default_factory=Counter)
    examples: dict = field(default_factory=dict)


def process_setpoints(
    raw: bags.RawSetpoints, model: Any, limits: Any, base_frame: str
) -> ProcessResult:
    """Apply the node's input checks, the core (batched) and the node's output checks to ``raw``.

    Setpoints are processed in arrival order (log time at which they were complete, then stamp), as the node
    sees them: :class:`~stewart_dynamics.setpoint_checks.StampOrder` refuses a stamp not newer than the
    last one (every consumed setpoint advances it, as in the node), :func:`check_input` refuses wrong
    frames, non-finite values and bad quaternions (near-unit quaternions are normalised), trajectory points
    of the wrong shape are ``malformed``, a setpoint the core refuses is ``model_error``, and
    :func:`output_rejections` refuses non-finite outputs, leg lengths outside the limits and bad
    conditioning.
    """
    from stewart_dynamics.feedforward.checks import (
        REJECT_MALFORMED,
        REJECT_MODEL_ERROR,
        Setpoint,
        SetpointRejected,
        StampOrder,
        check_input,
        output_rejections,
    )

    rejected: Counter = Counter()
    examples: dict = {}

    def reject(reason: str, detail: str) -> None:
        rejected[reason] += 1
        examples.setdefault(reason, detail)

    events = [(int(raw.arrival[k]), int(raw.stamps[k]), 0, k) for k in range(len(raw))]
    events += [(int(arr), int(s), 1, j) for j, (s, arr, _) in enumerate(raw.malformed)]
    events.sort()
    order = StampOrder()
    accepted: list[Setpoint] = []
    for _, stamp, is_malformed, k in events:
        try:
            order.check(stamp)
        except SetpointRejected as r:
            reject(r.reason, r.detail)
            continue
        order.accept(stamp)
        if is_malformed:
            reject(REJECT_MALFORMED, raw.malformed[k][2])
            continue
        sp = Setpoint(
            stamp_ns=stamp,
            position=raw.position[k],
            orientation=raw.orientation[k],
            linear_velocity=raw.linear_velocity[k],
            angular_velocity=raw.angular_velocity[k],
            linear_acceleration=raw.linear_acceleration[k],
            angular_acceleration=raw.angular_acceleration[k],
            frame_ids=tuple(raw.frame_ids[k]),
        )
        try:
            accepted.append(check_input(sp, base_frame))
        except SetpointRejected as r:
            reject(r.reason, r.detail)

    def run(sps: Sequence[Setpoint]):
        cols = [
            np.array([getattr(sp, n) for sp in sps], dtype=float).reshape(len(sps), -1)
            for n in Setpoint.VECTORS
        ]
        return model.inverse_dynamics(*cols)

    keep: list[Setpoint] = []
    res_rows: list[tuple] = []
    if accepted:
        try:
            r = run(accepted)
            keep = accepted
            res_rows = [(r.lengths, r.rates, r.accelerations, r.forces, r.condition)]
        except ValueError:
            # isolate the setpoint(s) the core refuses; the rest is computed in one batch again
            good = []
            for sp in accepted:
                try:
                    run([sp])
                    good.append(sp)
                except ValueError as exc:
                    reject(REJECT_MODEL_ERROR, str(exc))
            keep = good
            if good:
                r = run(good)
                res_rows = [(r.lengths, r.rates, r.accelerations, r.forces, r.condition)]
    if res_rows:
        L, V, A, F, C = (np.asarray(x) for x in res_rows[0])
    else:
        L = V = A = F = np.zeros((0, 6))
        C = np.zeros(0)
    stamps = np.array([sp.stamp_ns for sp in keep], dtype=np.int64)
    ok = np.ones(len(keep), dtype=bool)
    for i, rej in enumerate(output_rejections(L, V, A, F, C, limits) if len(keep) else []):
        if rej is not None:
            ok[i] = False
            reject(rej.reason, rej.detail)
    return ProcessResult(
        stamps=stamps[ok],
        lengths=L[ok],
        rates=V[ok],
        accelerations=A[ok],
        forces=F[ok],
        condition=C[ok],
        total=len(events),
        rejected=rejected,
        examples=examples,
    )


# ----------------------------------------------------------------------------- pure: sizing report


@dataclass(frozen=True)
class LegSizing:
    """Actuator sizing figures of one leg over a run: length range [m], peak |Gamma| [N], RMS Gamma [N],
    peak mechanical power |Gamma * dl/dt| [W], peak |dl/dt| [m/s]."""

    leg: int
    length_min: float
    length_max: float
    peak_force: float
    rms_force: float
    peak_power: float
    peak_rate: float


def sizing_report(lengths: np.ndarray, rates: np.ndarray, forces: np.ndarray) -> list[LegSizing]:
    """Per-leg sizing figures of (N, 6) lengths [m], rates [m/s] and forces [N] (empty list for N = 0)."""
    lengths, rates, forces = (
        np.asarray(x, dtype=float).reshape(-1, 6) for x in (lengths, rates, forces)
    )
    if lengths.shape[0] == 0:
        return []
    power = np.abs(forces * rates)
    return [
        LegSizing(
            i + 1,
            float(lengths[:, i].min()),
            float(lengths[:, i].max()),
            float(np.abs(forces[:, i]).max()),
            float(np.sqrt(np.mean(forces[:, i] ** 2))),
            float(power[:, i].max()),
            float(np.abs(rates[:, i]).max()),
        )
        for i in range(6)
    ]


def format_summary(
    total: int,
    published: int,
    rejected: Counter,
    examples: dict,
    sizing: list[LegSizing],
    title: str = 'replay',
) -> str:
    """The human-readable summary: setpoint counts, rejections by reason, the per-leg sizing table."""
    lines = [
        f'{title}: {total} setpoints, {published} published, {sum(rejected.values())} rejected'
    ]
    for reason, n in sorted(rejected.items()):
        lines.append(f'  rejected {reason}: {n} (first: {examples.get(reason, "")})')
    if sizing:
        lines.append(
            '  leg  length min..max [m]  peak |F| [N]  RMS F [N]  peak |F*dl/dt| [W]  peak |dl/dt| [m/s]'
        )
        for s in sizing:
            lines.append(
                f'  {s.leg:>3}  {s.length_min:8.4f}..{s.length_max:<8.4f}  {s.peak_force:12.3f}'
                f'  {s.rms_force:9.3f}  {s.peak_power:18.4f}  {s.peak_rate:18.4f}'
            )
    return '\n'.join(lines)


# ------------------------------------------------------------------------------- pure: comparison


@dataclass
class CompareResult:
    """Stamp-by-stamp comparison of two output bags. ``ok`` is true when nothing differs."""

    n_a: int
    n_b: int
    common: int
    missing_in_a: list
    missing_in_b: list
    problems: list
    mismatches: int
    worst: dict | None

    @property
    def ok(self) -> bool:
        return not (self.missing_in_a or self.missing_in_b or self.problems or self.mismatches)


def compare_feedforward(
    a: bags.FeedforwardSeries, b: bags.FeedforwardSeries, rtol: float = 1e-6, atol: float = 1e-9
) -> CompareResult:
    """Compare ``/legs/feedforward`` of A and B by header stamp: every stamp must be in both, once; joint
    names and frame ids equal; position, velocity and effort within ``|a - b| <= atol + rtol * |b|``.
    ``/legs/effort_command`` (no stamp) is compared in message order when both bags have it. ``worst`` is
    the element with the largest error relative to its tolerance."""
    problems: list[str] = []
    idx = []
    for name, s in (('A', a), ('B', b)):
        st = np.asarray(s.stamps, dtype=np.int64)
        uniq, counts = np.unique(st, return_counts=True)
        if (counts > 1).any():
            problems.append(
                f'{name} has {int((counts > 1).sum())} duplicate stamp(s), first '
                f'{bags._fmt_stamp(int(uniq[counts > 1][0]))}'
            )
        idx.append({int(x): i for i, x in enumerate(st)})
    ia, ib = idx
    missing_in_b = sorted(set(ia) - set(ib))
    missing_in_a = sorted(set(ib) - set(ia))
    common = sorted(set(ia) & set(ib))
    mismatches = 0
    worst = None
    ka = np.array([ia[s] for s in common], dtype=int)
    kb = np.array([ib[s] for s in common], dtype=int)
    for k_a, k_b, s in zip(ka, kb, common):
        if tuple(a.names[k_a]) != tuple(b.names[k_b]):
            problems.append(
                f'joint names differ at {bags._fmt_stamp(s)}: {list(a.names[k_a])} vs '
                f'{list(b.names[k_b])}'
            )
            break
    for k_a, k_b, s in zip(ka, kb, common):
        if a.frame_ids[k_a] != b.frame_ids[k_b]:
            problems.append(
                f"frame_id differs at {bags._fmt_stamp(s)}: '{a.frame_ids[k_a]}' vs "
                f"'{b.frame_ids[k_b]}'"
            )
            break

    def check(field_name: str, xa: np.ndarray, xb: np.ndarray, stamps: Sequence[int]) -> None:
        nonlocal mismatches, worst
        if xa.size == 0:
            return
        err = np.abs(xa - xb)
        tol = atol + rtol * np.abs(xb)
        with np.errstate(invalid='ignore', divide='ignore'):
            ratio = np.where(np.isfinite(err), err / tol, np.inf)
        bad = ~(err <= tol)
        mismatches += int(bad.sum())
        r, c = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
        if worst is None or ratio[r, c] > worst['ratio']:
            worst = {
                'field': field_name,
                'stamp': int(stamps[r]) if stamps is not None else None,
                'index': int(r),
                'leg': int(c) + 1,
                'a': float(xa[r, c]),
                'b': float(xb[r, c]),
                'error': float(err[r, c]),
                'ratio': float(ratio[r, c]),
            }

    for fname in ('lengths', 'rates', 'forces'):
        check(
            {'lengths': 'position', 'rates': 'velocity', 'forces': 'effort'}[fname],
            getattr(a, fname)[ka],
            getattr(b, fname)[kb],
            common,
        )
    ea, eb = a.effort_commands, b.effort_commands
    if len(ea) and len(eb):
        if len(ea) != len(eb):
            problems.append(f'effort_command count differs: {len(ea)} vs {len(eb)}')
        else:
            check('effort_command', ea, eb, None)
    return CompareResult(
        len(a), len(b), len(common), missing_in_a, missing_in_b, problems, mismatches, worst
    )


def format_compare(res: CompareResult, name_a: str, name_b: str, rtol: float, atol: float) -> str:
    """Report of :func:`compare_feedforward`: counts, missing stamps, problems, the worst error."""
    lines = [
        f'compare: {name_a} ({res.n_a} feedforward) vs {name_b} ({res.n_b}): {res.common} common stamps, '
        f'rtol={rtol:g} atol={atol:g}'
    ]
    for label, miss, where in (
        ('missing in B', res.missing_in_b, name_b),
        ('missing in A', res.missing_in_a, name_a),
    ):
        if miss:
            lines.append(
                f'  {len(miss)} stamp(s) {label} ({where}), first {bags._fmt_stamp(miss[0])}'
            )
    lines += [f'  {p}' for p in res.problems]
    if res.worst is not None:
        w = res.worst
        where = (
            f'stamp {bags._fmt_stamp(w["stamp"])}'
            if w['stamp'] is not None
            else f'message {w["index"]}'
        )
        lines.append(
            f'  worst error: {w["field"]} leg {w["leg"]} at {where}: A={w["a"]:.12g} B={w["b"]:.12g} '
            f'|A-B|={w["error"]:.3g} ({w["ratio"]:.3g} x tolerance)'
        )
    lines.append(
        f'  {res.mismatches} value(s) out of tolerance'
        if res.mismatches
        else '  all values within tolerance'
    )
    lines.append('compare: OK' if res.ok else 'compare: MISMATCH')
    return '\n'.join(lines)


# ------------------------------------------------------------------------------------ progress


class Progress:
    """A one-line progress indicator on stderr, only when stderr is a terminal."""

    def __init__(self, label: str, total: int, stream=None):
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = bool(getattr(self.stream, 'isatty', lambda: False)()) and total > 0
        self.label, self.total, self._last = label, total, -1

    def update(self, n: int) -> None:
        if not self.enabled:
            return
        pct = int(100 * n / self.total)
        if pct != self._last:
            self._last = pct
            self.stream.write(f'\r{self.label}: {n}/{self.total} ({pct}%)')
            self.stream.flush()

    def done(self) -> None:
        if self.enabled:
            self.stream.write('\r' + ' ' * (len(self.label) + 30) + '\r')
            self.stream.flush()


# ------------------------------------------------------------------------------------ commands


def _write_setpoint_bag(
    output: Path, series: SetpointSeries, message: str, points_per_message: int
) -> Path:
    if message == 'trajectory':
        msgs = bags.multidof_messages(series, points_per_message)
        topics = {bags.TRAJECTORY_TOPIC: bags.TRAJECTORY_TYPE}
    else:
        msgs = bags.setpoint_messages(series)
        topics = dict(bags.SETPOINT_TOPICS)
    return bags.write_bag(output, topics, msgs)


def cmd_trajectory(args: argparse.Namespace) -> int:
    try:
        series = paper_trajectory(args.rate, args.duration, frame_id=args.frame_id)
    except ValueError as exc:
        raise CliError(str(exc)) from None
    out = _write_setpoint_bag(Path(args.output), series, args.message, args.points_per_message)
    print(
        f'trajectory: {len(series)} setpoints at {args.rate:g} Hz over {args.duration:g} s -> {out}'
    )
    return 0


def replay_bag(inp: Path, params: Path, output: Path, *, stream=None) -> tuple[ProcessResult, str]:
    """Read, process and write; returns the result and its summary text. Raises BagError/CliError."""
    raw = bags.read_setpoints(inp)
    model, limits, base_frame, joint_names = load_node_config(params)
    res = process_setpoints(raw, model, limits, base_frame)
    msgs = list(
        bags.feedforward_messages(
            res.stamps, res.lengths, res.rates, res.forces, joint_names, base_frame
        )
    )
    prog = Progress(f'replay: writing {output}', len(msgs), stream)
    with bags.BagWriter(output, bags.OUTPUT_TOPICS) as w:
        for i, (topic, t, msg) in enumerate(msgs):
            w.write(topic, t, msg)
            if i % 200 == 0:
                prog.update(i)
    prog.done()
    summary = format_summary(
        res.total,
        len(res.stamps),
        res.rejected,
        res.examples,
        sizing_report(res.lengths, res.rates, res.forces),
    )
    return res, summary


def cmd_replay(args: argparse.Namespace) -> int:
    _, summary = replay_bag(Path(args.input), Path(args.params), Path(args.output))
    print(summary)
    print(f'replay: wrote {args.output}')
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    a = bags.read_feedforward(args.a)
    b = bags.read_feedforward(args.b)
    for path, ff in ((args.a, a), (args.b, b)):
        if len(ff) == 0:  # two empty bags would trivially "match"
            raise CliError(f'{path}: {bags.FEEDFORWARD_TOPIC} holds no messages')
    res = compare_feedforward(a, b, args.rtol, args.atol)
    print(format_compare(res, str(args.a), str(args.b), args.rtol, args.atol))
    return 0 if res.ok else EXIT_MISMATCH


def cmd_plot(args: argparse.Namespace) -> int:
    from stewart_dynamics.tools import plotting

    raw = bags.read_setpoints(args.setpoints)
    ff = bags.read_feedforward(args.feedforward) if args.feedforward else None
    model = load_node_config(args.params or default_params())[0]
    try:
        out = plotting.plot_figures(raw, ff, model, Path(args.output))
    except (
        ValueError
    ) as exc:  # the core refuses a setpoint (non-finite, bad quaternion, singular pose)
        raise CliError(f'{args.setpoints}: cannot plot: {exc}') from None
    print(f'plot: wrote {out}')
    return 0


# ------------------------------------------------------------------------------------ live (DDS)


@dataclass
class PlayReport:
    """Outcome of :func:`play`: setpoints sent, outputs received, lost/unexpected stamps, latencies [ns]
    (receive time of the JointState minus publish time of the message that completed its setpoint),
    the worst lateness of the publishing schedule [ns]."""

    sent: int
    received: int
    effort_commands: int
    lost: list
    unexpected: list
    latencies_ns: np.ndarray
    max_lateness_ns: int
    output: Path
    wall_s: float

    def text(self) -> str:
        lat = self.latencies_ns / 1e6
        lines = [
            f'play: {self.sent} setpoints sent in {self.wall_s:.2f} s, {self.received} feedforward and '
            f'{self.effort_commands} effort_command received -> {self.output}'
        ]
        lines.append(
            f'  lost (no output for the stamp): {len(self.lost)}'
            + (f', first {bags._fmt_stamp(self.lost[0])}' if self.lost else '')
        )
        if self.unexpected:
            lines.append(f'  unexpected stamps (not in the bag): {len(self.unexpected)}')
        if lat.size:
            lines.append(
                f'  latency [ms]: median {np.median(lat):.3f}, p95 {np.percentile(lat, 95):.3f}, '
                f'max {lat.max():.3f}'
            )
        lines.append(f'  publishing schedule: worst lateness {self.max_lateness_ns / 1e6:.3f} ms')
        return '\n'.join(lines)


def play(
    inp: Path,
    output: Path,
    *,
    rate_factor: float = 1.0,
    discovery_timeout: float = 15.0,
    grace: float = 2.0,
    node_process=None,
) -> PlayReport:
    """Publish the setpoint messages of ``inp`` (their recorded CDR bytes, at their recorded log-time
    spacing divided by ``rate_factor``) to the running node and record ``legs/feedforward`` and
    ``legs/effort_command`` (raw CDR, log time = receive time) to ``output`` (atomic).

    Waits at most ``discovery_timeout`` s for the node's subscriptions and publishers, and at most ``grace``
    s after the last setpoint for outstanding outputs. ``node_process`` (a Popen), when given, is watched:
    if it exits, :class:`CliError`. Every wait is bounded. Stamps are the recorded ones (the node echoes
    them), so the recording compares stamp by stamp with an offline replay or the golden bag."""
    import threading

    raw = bags.read_setpoints(inp)  # validates the bag (and gives the expected stamps)
    wanted = (
        {bags.TRAJECTORY_TOPIC: bags.TRAJECTORY_TYPE}
        if raw.source == 'trajectory'
        else dict(bags.SETPOINT_TOPICS)
    )
    msgs = list(bags.read_messages(inp, wanted))
    expected = set(int(s) for s in raw.stamps)

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.serialization import deserialize_message
    from geometry_msgs.msg import AccelStamped, PoseStamped, TwistStamped
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    types = {
        bags.POSE_TYPE: PoseStamped,
        bags.TWIST_TYPE: TwistStamped,
        bags.ACCEL_TYPE: AccelStamped,
        bags.TRAJECTORY_TYPE: MultiDOFJointTrajectory,
    }
    qos = QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=max(1000, len(msgs)),
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
    )
    lock = threading.Lock()
    js_rx: list[tuple[int, bytes]] = []
    ef_rx: list[tuple[int, bytes]] = []

    def on_js(data: bytes) -> None:  # keep the callbacks minimal: decoding happens after the run
        t = time.time_ns()
        with lock:
            js_rx.append((t, data))

    def on_ef(data: bytes) -> None:
        t = time.time_ns()
        with lock:
            ef_rx.append((t, data))

    own_context = not rclpy.ok()
    if own_context:
        rclpy.init()
    node = rclpy.create_node('stewart_dynamics_player')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    try:
        pubs = {
            t: node.create_publisher(types[ty], t.lstrip('/'), qos) for t, ty in wanted.items()
        }
        node.create_subscription(
            JointState, bags.FEEDFORWARD_TOPIC.lstrip('/'), on_js, qos, raw=True
        )
        node.create_subscription(
            Float64MultiArray, bags.EFFORT_TOPIC.lstrip('/'), on_ef, qos, raw=True
        )
        spinner.start()

        def node_alive() -> None:
            if node_process is not None and node_process.poll() is not None:
                raise CliError(
                    f'the node exited with status {node_process.returncode} (see its log)'
                )

        deadline = time.monotonic() + discovery_timeout
        while True:
            node_alive()
            subs_ok = all(p.get_subscription_count() > 0 for p in pubs.values())
            outs_ok = (
                node.count_publishers(bags.FEEDFORWARD_TOPIC) > 0
                and node.count_publishers(bags.EFFORT_TOPIC) > 0
            )
            if subs_ok and outs_ok:
                break
            if time.monotonic() > deadline:
                raise CliError(
                    f'no stewart_feedforward node answered within {discovery_timeout:g} s '
                    f'(ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")}); start it first'
                )
            time.sleep(0.05)
        time.sleep(0.5)  # let the reliable writers/readers finish matching both ways
        n_pub = node.count_publishers(bags.FEEDFORWARD_TOPIC)
        if n_pub > 1:
            raise CliError(
                f'{n_pub} nodes publish {bags.FEEDFORWARD_TOPIC} in ROS_DOMAIN_ID='
                f'{os.environ.get("ROS_DOMAIN_ID", "0")}; expected exactly one (use another domain)'
            )

        log0 = msgs[0].log_time
        sent_at: dict[int, int] = {}
        prog = Progress(f'play: {inp}', len(msgs))
        t_start = time.monotonic_ns()
        wall_start = time.time()
        max_late = 0
        for i, bm in enumerate(msgs):
            target = t_start + int((bm.log_time - log0) / rate_factor)
            now = time.monotonic_ns()
            if target > now:
                time.sleep((target - now) / 1e9)
            else:
                max_late = max(max_late, now - target)
            t_pub = (
                time.time_ns()
            )  # before publish(): the reply may be handled before publish() returns
            pubs[bm.topic].publish(bm.data)
            if bm.topic == bags.TRAJECTORY_TOPIC:
                t0 = bags.time_to_ns(bm.msg.header.stamp)
                for pt in bm.msg.points:
                    sent_at[t0 + bags.time_to_ns(pt.time_from_start)] = t_pub
            else:
                sent_at[bags.time_to_ns(bm.msg.header.stamp)] = (
                    t_pub  # last part completes the setpoint
                )
            if i % 100 == 0:
                prog.update(i)
                node_alive()
        prog.done()
        deadline = time.monotonic() + grace
        while time.monotonic() < deadline:
            with lock:
                if len(js_rx) >= len(expected) and len(ef_rx) >= len(js_rx):
                    break
            time.sleep(0.02)
        wall = time.time() - wall_start
    finally:
        executor.shutdown(timeout_sec=2.0)
        node.destroy_node()
        if own_context:
            rclpy.try_shutdown()
        spinner.join(timeout=2.0)

    with lock:
        js, ef = list(js_rx), list(ef_rx)
    got_c: dict[int, int] = {}
    for t, data in js:
        m = deserialize_message(data, JointState)
        got_c.setdefault(int(m.header.stamp.sec) * 1_000_000_000 + int(m.header.stamp.nanosec), t)
    with bags.BagWriter(output, bags.OUTPUT_TOPICS) as w:
        for t, data in js:
            w.write_raw(bags.FEEDFORWARD_TOPIC, t, data)
        for t, data in ef:
            w.write_raw(bags.EFFORT_TOPIC, t, data)
    lat = np.array([got_c[s] - sent_at[s] for s in got_c if s in sent_at], dtype=np.int64)
    return PlayReport(
        sent=len(expected),
        received=len(js),
        effort_commands=len(ef),
        lost=sorted(expected - set(got_c)),
        unexpected=sorted(set(got_c) - expected),
        latencies_ns=lat,
        max_lateness_ns=int(max_late),
        output=Path(output),
        wall_s=wall,
    )


class NodeProcess:
    """The feedforward node as a subprocess (``python -m stewart_dynamics.ros.node``), output to a
    log file; :meth:`stop` sends SIGINT, then SIGTERM, then SIGKILL, each wait bounded."""

    def __init__(self, params: Path, log_path: Path, env: dict | None = None):
        import subprocess

        self.log_path = log_path
        self._log = open(log_path, 'wb')
        cmd = [
            sys.executable,
            '-m',
            'stewart_dynamics.ros.node',
            '--ros-args',
            '--params-file',
            str(params),
        ]
        self.proc = subprocess.Popen(
            cmd,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            env=env,
            start_new_session=True,
        )

    def stop(self) -> int | None:
        import signal
        import subprocess

        try:
            for sig, wait in ((signal.SIGINT, 5.0), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
                if self.proc.poll() is not None:
                    break
                self.proc.send_signal(sig)
                try:
                    self.proc.wait(timeout=wait)
                except subprocess.TimeoutExpired:
                    continue
        finally:
            self._log.close()
        return self.proc.returncode

    def log_tail(self, n: int = 5) -> str:
        try:
            return ' | '.join(self.log_path.read_text(errors='replace').strip().splitlines()[-n:])
        except OSError:
            return ''


def _isolated_domain_env() -> dict:
    """``os.environ`` with a ROS_DOMAIN_ID: the caller's, or (unset) a random one in 100..232 (valid for
    Fast DDS), so that the demo does not talk to other ROS graphs on the machine; :func:`play` refuses a
    domain where another node also publishes the outputs. Also set in ``os.environ`` for the in-process
    player."""
    if 'ROS_DOMAIN_ID' not in os.environ:
        import random

        os.environ['ROS_DOMAIN_ID'] = str(random.SystemRandom().randint(100, 232))
    return dict(os.environ)


def _run_live(args: argparse.Namespace, output: Path, workdir: Path) -> PlayReport:
    """Ensure the trajectory bag, start the node, play it, stop the node (always)."""
    traj = Path(args.trajectory)
    if not traj.exists():
        series = paper_trajectory()
        _write_setpoint_bag(traj, series, 'three-topics', 100)
        print(f'{PROG}: generated {traj} ({len(series)} setpoints)')
    env = _isolated_domain_env()
    node = NodeProcess(Path(args.params), workdir / 'node.log', env)
    print(
        f'{PROG}: started stewart_feedforward (pid {node.proc.pid}, ROS_DOMAIN_ID={env["ROS_DOMAIN_ID"]}, '
        f'log {workdir / "node.log"})'
    )
    try:
        report = play(
            traj,
            output,
            rate_factor=args.rate_factor,
            discovery_timeout=args.timeout,
            node_process=node.proc,
        )
    except CliError as exc:
        raise CliError(f'{exc}; node log: {node.log_tail()}') from None
    finally:
        code = node.stop()
        print(f'{PROG}: stopped stewart_feedforward (exit status {code})')
    return report


def cmd_play(args: argparse.Namespace) -> int:
    report = play(
        Path(args.input),
        Path(args.output),
        rate_factor=args.rate_factor,
        discovery_timeout=args.timeout,
        grace=args.grace,
    )
    print(report.text())
    return EXIT_MISMATCH if (args.strict and report.lost) else 0


def cmd_demo(args: argparse.Namespace) -> int:
    """trajectory -> node -> record -> compare with golden (and with the offline replay) -> plot -> summary."""
    t0 = time.monotonic()
    workdir = Path(args.workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    live_out = workdir / 'paper_feedforward_live'
    report = _run_live(args, live_out, workdir)
    print(report.text())
    status = 0
    replay_out = workdir / 'paper_feedforward_replay'
    res, _ = replay_bag(Path(args.trajectory), Path(args.params), replay_out)
    live_ff = bags.read_feedforward(live_out)
    cmp_replay = compare_feedforward(
        live_ff, bags.read_feedforward(replay_out), args.rtol, args.atol
    )
    print(format_compare(cmp_replay, 'live', 'offline replay', args.rtol, args.atol))
    status |= 0 if cmp_replay.ok else EXIT_MISMATCH
    golden = Path(args.golden)
    if golden.exists():
        cmp_golden = compare_feedforward(
            live_ff, bags.read_feedforward(golden), args.rtol, args.atol
        )
        print(format_compare(cmp_golden, 'live', str(golden), args.rtol, args.atol))
        status |= 0 if cmp_golden.ok else EXIT_MISMATCH
    else:
        print(f'{PROG}: no golden bag at {golden}; record it with `stewart-dynamics golden`')
        status |= EXIT_MISMATCH
    from stewart_dynamics.tools import plotting

    model = load_node_config(args.params)[0]
    fig = plotting.plot_figures(
        bags.read_setpoints(args.trajectory), live_ff, model, workdir / 'paper_figures.png'
    )
    print(
        format_summary(
            report.sent,
            len(live_ff),
            Counter(),
            {},
            sizing_report(live_ff.lengths, live_ff.rates, live_ff.forces),
            title='actuator sizing (live node)',
        )
    )
    if report.lost:
        status |= EXIT_MISMATCH
    print(f'{PROG} demo: {"OK" if status == 0 else "FAILED"} in {time.monotonic() - t0:.1f} s')
    print(
        f'  setpoints      {args.trajectory}\n  live output    {live_out}\n  offline replay {replay_out}\n'
        f'  golden         {golden}\n  figure         {fig}\n  node log       {workdir / "node.log"}'
    )
    return status


def cmd_golden(args: argparse.Namespace) -> int:
    """Re-record the golden bag through the live node; replaced only if nothing was lost and the recording
    equals the offline replay within 1e-9 relative."""
    import tempfile

    golden = Path(args.golden)
    with tempfile.TemporaryDirectory(prefix='stewart_golden_') as tmp:
        tmpd = Path(tmp)
        report = _run_live(args, tmpd / 'live', tmpd)
        print(report.text())
        if report.lost or report.unexpected:
            raise CliError(
                f'{len(report.lost)} setpoint(s) lost: golden bag {golden} left unchanged'
            )
        replay_bag(Path(args.trajectory), Path(args.params), tmpd / 'replay')
        cmp = compare_feedforward(
            bags.read_feedforward(tmpd / 'live'),
            bags.read_feedforward(tmpd / 'replay'),
            1e-9,
            1e-12,
        )
        print(format_compare(cmp, 'live', 'offline replay', 1e-9, 1e-12))
        if not cmp.ok:
            raise CliError(
                f'the live node disagrees with the offline replay: golden bag {golden} left unchanged'
            )
        # re-write (not copy) so the golden bag gets its own name inside the directory; atomic
        live = bags.read_messages(tmpd / 'live')
        with bags.BagWriter(golden, bags.OUTPUT_TOPICS) as w:
            for m in live:
                w.write_raw(m.topic, m.log_time, m.data)
    print(f'{PROG} golden: wrote {golden}')
    return 0


def _checked(convert: type, ok, what: str):
    """An argparse ``type=`` that converts with ``convert`` and accepts only values for which ``ok`` holds."""

    def parse(v: str):
        try:
            x = convert(v)
        except ValueError:
            kind = 'an integer' if convert is int else 'a number'
            raise argparse.ArgumentTypeError(f'{v!r} is not {kind}') from None
        if not (math.isfinite(x) and ok(x)):
            raise argparse.ArgumentTypeError(f'{v!r} must be {what}')
        return x

    return parse


_positive = _checked(float, lambda x: x > 0, 'a positive number')
_positive_int = _checked(int, lambda x: x >= 1, 'a positive integer')
_nonneg = _checked(float, lambda x: x >= 0, 'a non-negative number')


def build_parser() -> argparse.ArgumentParser:
    """The argparse parser of every subcommand."""
    p = argparse.ArgumentParser(
        prog=PROG,
        description=(
            'Tools of the stewart_dynamics feedforward: setpoint bags, offline replay, live play through the '
            'stewart_feedforward node, comparison, plots and the demo. Bags are rosbag2 directories '
            '(metadata.yaml + one .mcap) or bare .mcap files, CDR with ros2msg schemas.'
        ),
        epilog='Exit status: 0 ok, 1 mismatch, 2 bad input, 130 interrupted.',
    )
    sub = p.add_subparsers(dest='command', metavar='COMMAND', required=True)

    t = sub.add_parser(
        'trajectory',
        help="write the paper's section 8 setpoint stream as a bag",
        description='Write the section 8 trajectory (constant orientation Rx(15)Ry(10)Rz(5) deg, '
        'figure-of-eight around p_C = [0, 0, 0.78] m with quintic timing; docs/tools.md) to a bag.',
    )
    t.add_argument(
        '--output',
        '-o',
        default=str(default_file('bags/paper_trajectory')),
        help='rosbag2 directory, or a bare .mcap file if it ends in .mcap (default: %(default)s)',
    )
    t.add_argument(
        '--rate',
        type=_positive,
        default=DEFAULT_RATE_HZ,
        help='setpoint rate [Hz] (default: %(default)g)',
    )
    t.add_argument(
        '--duration',
        type=_positive,
        default=DEFAULT_DURATION_S,
        help='duration [s] (default: %(default)g); rate*duration+1 setpoints',
    )
    t.add_argument(
        '--frame-id', default='stewart_base', help='header.frame_id (default: %(default)s)'
    )
    t.add_argument(
        '--message',
        choices=('three-topics', 'trajectory'),
        default='three-topics',
        help='three-topics: PoseStamped/TwistStamped/AccelStamped on /platform/{pose,twist,accel}_setpoint; '
        'trajectory: MultiDOFJointTrajectory on /platform/trajectory_setpoint (default: %(default)s)',
    )
    t.add_argument(
        '--points-per-message',
        type=_positive_int,
        default=100,
        help='setpoints per MultiDOFJointTrajectory message (default: %(default)s)',
    )
    t.set_defaults(func=cmd_trajectory)

    r = sub.add_parser(
        'replay',
        help="offline: run the core on a setpoint bag and write the node's outputs",
        description='Read setpoints (three topics paired by stamp, or /platform/trajectory_setpoint), '
        "apply the node's checks, run the core in one batch, write /legs/feedforward and "
        '/legs/effort_command, print the actuator sizing summary. No DDS.',
    )
    r.add_argument('input', help='setpoint bag (rosbag2 directory or .mcap)')
    r.add_argument(
        '--params',
        default=str(default_params()),
        help='ROS 2 parameter file (default: %(default)s)',
    )
    r.add_argument('--output', '-o', required=True, help='output bag (directory, or .mcap file)')
    r.set_defaults(func=cmd_replay)

    pl = sub.add_parser(
        'play',
        help='live: publish a setpoint bag to a running node and record its outputs',
        description="Publish the bag's setpoints to a running stewart_feedforward node at their "
        'recorded timing (scaled by --rate-factor), record legs/feedforward and legs/effort_command '
        'to OUT, report lost setpoints and latency.',
    )
    pl.add_argument('input', help='setpoint bag')
    pl.add_argument('--output', '-o', required=True, help='recording (directory, or .mcap file)')
    pl.add_argument(
        '--rate-factor',
        type=_positive,
        default=1.0,
        help='playback speed factor (default: %(default)g)',
    )
    pl.add_argument(
        '--timeout', type=_positive, default=15.0, help='wait at most this long for the node [s]'
    )
    pl.add_argument(
        '--grace', type=_nonneg, default=2.0, help='wait this long for the last outputs [s]'
    )
    pl.add_argument('--strict', action='store_true', help='exit 1 if any setpoint got no output')
    pl.set_defaults(func=cmd_play)

    c = sub.add_parser(
        'compare',
        help='compare two output bags stamp by stamp',
        description='Compare /legs/feedforward of two bags by header.stamp (position, velocity, effort; '
        'names, frame) and /legs/effort_command in order. Exit 1 on any mismatch or missing stamp.',
    )
    c.add_argument('a', help='first output bag')
    c.add_argument('b', help='second output bag (the reference for rtol)')
    c.add_argument(
        '--rtol', type=_nonneg, default=1e-6, help='relative tolerance (default: %(default)g)'
    )
    c.add_argument(
        '--atol', type=_nonneg, default=1e-9, help='absolute tolerance (default: %(default)g)'
    )
    c.set_defaults(func=cmd_compare)

    g = sub.add_parser(
        'plot',
        help="the paper's Figs. 3-9 from a setpoint bag (and its output bag)",
        description='Platform position, velocity, acceleration; leg lengths, rates, accelerations '
        'and forces against time. Leg accelerations (and, without --feedforward, everything in '
        'joint space) are recomputed with the core from the setpoints.',
    )
    g.add_argument('setpoints', help='setpoint bag')
    g.add_argument(
        '--feedforward', '-f', help='output bag of these setpoints (replay/play/golden)'
    )
    g.add_argument(
        '--params',
        help='parameter file for the recomputed quantities (default: config/stewart_platform.yaml)',
    )
    g.add_argument('--output', '-o', required=True, help='figure file (.png)')
    g.set_defaults(func=cmd_plot)

    for name, help_text, func in (
        (
            'demo',
            'trajectory -> node -> record -> compare with the golden bag -> plot -> sizing summary',
            cmd_demo,
        ),
        (
            'golden',
            're-record the golden bag bags/paper_feedforward through the live node',
            cmd_golden,
        ),
    ):
        d = sub.add_parser(
            name,
            help=help_text,
            description=help_text + '. Starts the node as a subprocess '
            'and stops everything it started, also on Ctrl-C or error.',
        )
        d.add_argument(
            '--params', default=str(default_params()), help='parameter file (default: %(default)s)'
        )
        d.add_argument(
            '--trajectory',
            default=str(default_file('bags/paper_trajectory')),
            help='setpoint bag; generated if missing (default: %(default)s)',
        )
        d.add_argument(
            '--golden',
            default=str(default_file('bags/paper_feedforward')),
            help='golden output bag (default: %(default)s)',
        )
        d.add_argument('--rate-factor', type=_positive, default=1.0, help='playback speed factor')
        d.add_argument(
            '--timeout',
            type=_positive,
            default=30.0,
            help='wait at most this long for the node [s]',
        )
        if name == 'demo':
            d.add_argument(
                '--workdir',
                default='demo_output',
                help='where the recording and the figure go (default: %(default)s)',
            )
            d.add_argument('--rtol', type=_nonneg, default=1e-6)
            d.add_argument('--atol', type=_nonneg, default=1e-9)
        d.set_defaults(func=func)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point ``stewart-dynamics``; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (BagError, CliError) as exc:
        print(f'{PROG} {args.command}: error: {exc}', file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f'{PROG} {args.command}: interrupted', file=sys.stderr)
        return 130


if __name__ == '__main__':  # pragma: no cover
    sys.exit(main())

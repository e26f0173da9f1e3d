"""
A fleet's logs: the replay of many bags, one bag per task, on local cores or a Dask cluster.

Replay is independent per bag: every bag goes through its own
:func:`~stewart_dynamics.offline.replay.replay_bag` (its own pipeline, as if the node had been
started for that recording), so the outputs of a bag do not depend on the other bags, nor on how
many workers ran them. :func:`run_fleet` maps :func:`replay_one` over the bags, in this process
(``jobs=None``, no scheduler) or on a ``dask.distributed`` cluster (``jobs=N``: a local cluster of
N single-threaded worker processes; ``scheduler=ADDRESS``: an existing cluster); it is the same
function on the same arguments either way. A bag that fails (missing, corrupt, wrong topics) is a
:class:`BagOutcome` with its reason and does not stop the others.

:func:`merge_outcomes` merges the answers into one :class:`FleetReport`: the counts by
/diagnostics key summed, and the leg and motor sizing merged from the accumulators' state
(:meth:`~stewart_dynamics.offline.sizing.SizingAccumulator.merge`), with the bag and the stamp of
each worst case. The merge is exact and independent of the order the bags finish in: counts and
extremes are exact, a tie goes to the earlier bag of the input list (then the earlier stamp), and
the RMS comes from the exactly rounded sum of the bags' sums of squares.

Dask is imported inside the functions that use it: importing this module does not load it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import glob
import io
import os
from pathlib import Path
import time
from typing import Any, Dict, Iterable, List, Optional, Sequence, TextIO
import uuid

from stewart_dynamics.errors import ToolError
from stewart_dynamics.feedforward import stamps
from stewart_dynamics.feedforward.config import FeedforwardConfig
from stewart_dynamics.feedforward.param_file import load_config
from stewart_dynamics.offline.replay import replay_bag, ReplaySummary
from stewart_dynamics.offline.sizing import (
    motor_sizing_table,
    MotorSizingAccumulator,
    sizing_json,
    sizing_table,
    SizingAccumulator,
)
from stewart_dynamics.offline.summary import CountsByReason, throughput_line
from stewart_dynamics.paths import check_output_path
from stewart_dynamics.progress import Progress

__all__ = [
    'FleetError',
    'BagOutcome',
    'FleetReport',
    'expand_inputs',
    'output_paths',
    'replay_one',
    'merge_outcomes',
    'run_fleet',
    'local_cluster',
]

#: Seconds to wait for a scheduler (``--scheduler``) or a local cluster's workers to answer.
CONNECT_TIMEOUT_S = 60.0


class FleetError(ToolError):
    """A fleet run that cannot start: two inputs with one output name, no input, no cluster."""


@dataclass
class BagOutcome:
    """
    The answer for one bag of a fleet: its replay summary, or the reason it failed.

    ``index``: its place in the input list; ``bag``, ``output``: the input and output paths
    (``output`` None when nothing was written); ``summary``: the :class:`ReplaySummary` (outputs
    not kept), None when the bag failed; ``error``: the one-line reason of the failure, else
    None.
    """

    index: int
    bag: str
    output: Optional[str] = None
    summary: Optional[ReplaySummary] = None
    error: Optional[str] = None

    @property
    def ok(self) -> bool:
        """Return True when the bag was replayed."""
        return self.error is None

    def failure(self) -> str:
        """Return the failure as one line that names the bag (``''`` when it was replayed)."""
        if self.error is None:
            return ''
        return self.error if self.bag in self.error else f'{self.bag}: {self.error}'


def expand_inputs(patterns: Iterable[str]) -> List[Path]:
    """
    Return the bags named by ``patterns``: paths or glob patterns, in order, each path once.

    A pattern that matches nothing is kept as it is written (its replay then fails as a missing
    bag, and is reported with the others). Matches of one pattern are sorted.
    """
    out: List[Path] = []
    seen = set()
    for pattern in patterns:
        text = os.fspath(pattern)
        matches = sorted(glob.glob(text)) if glob.has_magic(text) else []
        for p in [Path(m) for m in matches] or [Path(text)]:
            key = os.path.realpath(p)
            if key not in seen:
                seen.add(key)
                out.append(p)
    return out


def _output_name(path: Path) -> str:
    """Return the output name of the input ``path``: a bare .mcap for a file, else a directory."""
    if path.suffix == '.mcap':
        return path.name
    if path.is_file():  # a bare .db3 or another file: a rosbag2 directory after its stem
        return path.stem
    return path.name


def output_paths(inputs: Sequence[Path], output_dir: Path) -> List[Path]:
    """
    Return one output per input in ``output_dir``, named after it; refuse what would clash.

    ``DIR/run.mcap`` for ``.../run.mcap``, ``DIR/run`` (a rosbag2 directory) for a directory bag
    ``.../run`` or a bare ``run.db3``. Raises :class:`FleetError` when two inputs give one name,
    and :class:`~stewart_dynamics.paths.OutputPathError` (the output guard, per bag) when an
    output is an input, inside one or contains one; nothing is written.
    """
    out: List[Path] = []
    by_name: Dict[str, Path] = {}
    for inp in inputs:
        name = _output_name(Path(inp))
        if name in by_name:
            raise FleetError(
                f'{by_name[name]} and {inp} would both be written to {Path(output_dir) / name}: '
                'rename one'
            )
        by_name[name] = Path(inp)
        out.append(Path(output_dir) / name)
    for o in out:
        check_output_path(o, inputs)
    return out


def _reason(exc: BaseException) -> str:
    """Return the one-line reason of a failure (a tool error's own message, else its type)."""
    text = ' '.join(str(exc).split())
    if isinstance(exc, ToolError):
        return text
    return f'{type(exc).__name__}: {text}' if text else type(exc).__name__


def replay_one(
    index: int,
    input_path: str,
    config: FeedforwardConfig,
    output: Optional[str] = None,
    namespace: str = '',
    motor_feedforward: bool = False,
) -> BagOutcome:
    """
    Replay one bag of a fleet (a task: runs in a worker) and return its :class:`BagOutcome`.

    As :func:`~stewart_dynamics.offline.replay.replay_bag` with ``keep_outputs=False``: the
    summary carries counts and the sizing accumulators, not the rows. Any failure of the bag
    (a :class:`~stewart_dynamics.bags.BagError`, or a reader error of a damaged file) becomes the
    outcome's ``error``; no partial output is left behind.
    """
    try:
        summary = replay_bag(
            input_path,
            config,
            output,
            namespace=namespace,
            stream=io.StringIO(),  # no per-bag bar: the fleet has one
            motor_feedforward=motor_feedforward,
            keep_outputs=False,
        )
    except Exception as exc:  # noqa: BLE001 - a bad bag is reported, the others go on
        return BagOutcome(index, str(input_path), None, None, _reason(exc))
    out = str(summary.output) if summary.output is not None else None
    return BagOutcome(index, str(input_path), out, summary, None)


@dataclass
class FleetReport(CountsByReason):
    """
    The merged answer of a fleet: totals, counts by reason, sizing with where each worst case was.

    ``bags``: every :class:`BagOutcome`, in input order; ``messages``, ``setpoints``,
    ``published``: sums over the replayed bags; ``counts``: /diagnostics key -> sum over the bags
    (every key, in the diagnostics' order); ``examples``: key -> the first refusal's detail in the
    first bag (in input order) that has it; ``sizing``, ``motor_sizing``: the merged accumulators
    (:meth:`~stewart_dynamics.offline.sizing.SizingAccumulator.where` gives (bag index, stamp
    [ns]) of each extreme); ``seconds``, ``input_bytes``: wall time of the run and payload bytes.
    """

    bags: List[BagOutcome]
    messages: int = 0
    setpoints: int = 0
    published: int = 0
    counts: Dict[str, int] = field(default_factory=dict)
    examples: Dict[str, str] = field(default_factory=dict)
    sizing: SizingAccumulator = field(default_factory=SizingAccumulator)
    motor_sizing: MotorSizingAccumulator = field(default_factory=MotorSizingAccumulator)
    seconds: float = 0.0
    input_bytes: int = 0

    @property
    def failed(self) -> List[BagOutcome]:
        """Return the bags that failed, in input order."""
        return [b for b in self.bags if not b.ok]

    def where(self, motors: bool = False) -> Dict[str, List[Dict[str, Any]]]:
        """
        Return, per worst-case field, the six ``{'bag': input path, 'stamp_ns': stamp}``.

        Legs' fields (``length_min``, ``length_max``, ``peak_force``, ``peak_power``,
        ``peak_rate``), or with ``motors`` the motors' (``peak_torque``, ``peak_speed``,
        ``peak_current``, ``peak_power``, ``base_angle_max``, ``platform_angle_max``); {} when
        nothing was published.
        """
        acc = self.motor_sizing if motors else self.sizing
        if acc.n == 0:
            return {}
        return {
            name: [{'bag': self.bags[b].bag, 'stamp_ns': t} for b, t in rows]
            for name, rows in acc.where().items()
        }

    def json(self, config: FeedforwardConfig) -> Dict[str, Any]:
        """Return the report as JSON-able data (SI units, angles in rad, stamps in ns)."""
        motors = self.motor_sizing.report(config.limits, config.params.actuator_joint_names)
        return {
            'bags': len(self.bags),
            'failed': [{'bag': b.bag, 'reason': b.failure()} for b in self.failed],
            'outputs': [b.output for b in self.bags if b.output is not None],
            'setpoints': self.setpoints,
            'messages': self.messages,
            'published': self.published,
            'counts': self.reasons(),
            'sizing': sizing_json(self.sizing.report(), motors, config.limits),
            'worst_cases': {'legs': self.where(), 'motors': self.where(motors=True)},
        }

    def text(self, config: FeedforwardConfig, title: str = 'fleet') -> str:
        """Return the report: totals, failures, counts by reason, sizing, where the worst were."""
        ok = len(self.bags) - len(self.failed)
        lines = [
            f'{title}: {len(self.bags)} bags, {ok} replayed, {len(self.failed)} failed; '
            f'{self.setpoints} setpoints ({self.messages} messages), {self.published} published, '
            f'{self.rejected} rejected, {self.dropped} dropped'
        ]
        lines += [f'  failed: {b.failure()}' for b in self.failed]
        for key, n in self.reasons().items():
            lines.append(f'  {key}: {n} (first: {self.examples.get(key, "")})')
        lines += sizing_table(self.sizing.report())
        names = config.params.actuator_joint_names
        lines += motor_sizing_table(self.motor_sizing.report(config.limits, names))
        lines += self._where_lines()
        return '\n'.join(lines)

    def _where_lines(self) -> List[str]:
        """Return the lines naming the bag and stamp of each leg's and motor's worst case."""
        out = []
        for motors, what in ((False, 'leg'), (True, 'motor')):
            for name, rows in self.where(motors).items():
                cells = ', '.join(
                    f'{i} {Path(r["bag"]).name} @ {stamps.format_ns(r["stamp_ns"])}'
                    for i, r in enumerate(rows, 1)
                )
                out.append(f'  worst {what} {name}: {cells}')
        return out

    def throughput(self, title: str = 'fleet') -> str:
        """Return the throughput line: setpoints/s and MB/s of input over the run's wall time."""
        return throughput_line(title, self.setpoints, self.input_bytes, self.seconds)


def merge_outcomes(outcomes: Iterable[BagOutcome]) -> FleetReport:
    """
    Merge the outcomes of a fleet's bags (any order) into one :class:`FleetReport`.

    Exact and order-independent: the report of a permutation of ``outcomes`` is the same (the
    bags are put in input order by their ``index``; see the module's docstring for the sizing).
    """
    bags_ = sorted(outcomes, key=lambda b: b.index)
    report = FleetReport(bags_)
    for b in bags_:
        s = b.summary
        if s is None:
            continue
        report.messages += s.messages
        report.setpoints += s.setpoints
        report.published += s.published
        report.input_bytes += s.input_bytes
        for key, n in s.counts.items():
            report.counts[key] = report.counts.get(key, 0) + int(n)
        for key, detail in s.examples.items():
            report.examples.setdefault(key, f'{Path(b.bag).name}: {detail}')
        if s.sizing_acc is not None:
            report.sizing.merge(s.sizing_acc, bag=b.index)
        if s.motor_sizing_acc is not None:
            report.motor_sizing.merge(s.motor_sizing_acc, bag=b.index)
    return report


def local_cluster(jobs: int) -> Any:
    """
    Return a ``dask.distributed.LocalCluster`` of ``jobs`` single-threaded worker processes.

    Loopback only, no dashboard (the scheduler's HTTP server, which serves only its health and
    metrics routes then, listens on a free loopback port, not on 8787); close it (a context
    manager) when done.
    """
    from dask.distributed import LocalCluster

    return LocalCluster(**_local_cluster_options(jobs))


def _local_cluster_options(workers: int) -> Dict[str, Any]:
    """Return the ``LocalCluster`` keyword arguments of :func:`local_cluster`."""
    return {
        'n_workers': int(workers),
        'threads_per_worker': 1,
        'processes': True,
        'host': '127.0.0.1',
        'dashboard_address': None,
        'scheduler_kwargs': {'dashboard_address': '127.0.0.1:0'},
        'timeout': CONNECT_TIMEOUT_S,
    }


class _FleetProgress:
    """One bar over a fleet: bags done of all, with the setpoints and MB of the finished bags."""

    def __init__(self, total: int, stream: Optional[TextIO]):
        self.bar = Progress('fleet: bags', total, stream)
        self.done = self.setpoints = self.input_bytes = 0

    def __call__(self, outcome: BagOutcome) -> None:
        self.done += 1
        if outcome.summary is not None:
            self.setpoints += outcome.summary.setpoints
            self.input_bytes += outcome.summary.input_bytes
        self.bar.update(self.done, self.input_bytes, (self.setpoints, 'setpoints'))


def run_fleet(
    inputs: Sequence[Any],
    params: Any,
    output_dir: Optional[Any] = None,
    *,
    namespace: str = '',
    motor_feedforward: bool = False,
    jobs: Optional[int] = None,
    scheduler: Any = None,
    stream: Optional[TextIO] = None,
    timeout: Optional[float] = None,
) -> FleetReport:
    """
    Replay the bags ``inputs`` (paths) and merge their answers into one :class:`FleetReport`.

    ``params``: a parameter file path or a :class:`FeedforwardConfig` (read once, here; the
    workers receive the configuration itself). ``output_dir``: write each bag's outputs there,
    named after it (:func:`output_paths`); None writes nothing (the sizing report only).
    ``jobs=None`` and no ``scheduler``: one bag after the other in this process; ``jobs=N``: a
    :func:`local_cluster` of N workers; ``scheduler``: the address of a running Dask scheduler
    (``tcp://host:8786``), or a ``dask.distributed.Client``, whose workers have this package
    and read the bags at the same paths. One progress bar on ``stream`` (stderr, when a
    terminal). ``timeout`` [s]: the longest a cluster run may take (None: no bound); the bags not
    done by then are failed (``timeout``). Raises :class:`FleetError` before anything runs for
    clashing output names or an unreachable scheduler,
    :class:`~stewart_dynamics.feedforward.param_file.ParameterFileError` for a bad parameter
    file; a failing bag is in ``report.failed``.
    """
    t0 = time.perf_counter()
    paths = [Path(p) for p in inputs]
    if not paths:
        raise FleetError('no input bag')
    outs: List[Optional[str]] = [None] * len(paths)
    if output_dir is not None:
        if not Path(output_dir).is_dir():
            raise FleetError(f'output directory {output_dir} does not exist')
        outs = [str(p) for p in output_paths(paths, Path(output_dir))]
    config = params if isinstance(params, FeedforwardConfig) else load_config(params)
    progress = _FleetProgress(len(paths), stream)
    args = [(k, str(p), outs[k]) for k, p in enumerate(paths)]
    outcomes: List[BagOutcome] = []
    try:
        if jobs is None and scheduler is None:
            for k, p, o in args:
                outcomes.append(replay_one(k, p, config, o, namespace, motor_feedforward))
                progress(outcomes[-1])
        else:
            outcomes = _run_on_cluster(
                args, config, namespace, motor_feedforward, jobs, scheduler, progress, timeout
            )
    finally:
        progress.bar.done()
    report = merge_outcomes(outcomes)
    report.seconds = time.perf_counter() - t0
    return report


def _run_on_cluster(
    args, config, namespace, motor_feedforward, jobs, scheduler, progress, timeout
):
    """Map :func:`replay_one` over ``args`` on a Dask cluster; return the outcomes."""
    try:
        from dask.distributed import as_completed, Client
        from dask.distributed import TimeoutError as DaskTimeout
    except ImportError:
        raise FleetError(
            'parallel runs need dask.distributed: pip install "dask[distributed]" '
            '(requirements.txt pins it), or run without --jobs/--scheduler'
        ) from None

    own_cluster = own_client = None
    try:
        if scheduler is not None and not isinstance(scheduler, (str, os.PathLike)):
            client = scheduler  # a Client the caller owns
        else:
            try:
                if scheduler is None:
                    own_cluster = local_cluster(jobs)
                    own_client = Client(own_cluster, timeout=CONNECT_TIMEOUT_S)
                else:
                    own_client = Client(str(scheduler), timeout=CONNECT_TIMEOUT_S)
            except (OSError, TimeoutError, RuntimeError) as exc:  # no scheduler, workers died
                where = f'scheduler {scheduler}' if scheduler is not None else 'local cluster'
                raise FleetError(f'{where}: {_reason(exc)}') from None
            client = own_client
        shared = client.scatter(config, broadcast=True)
        run = uuid.uuid4().hex[:12]  # keys unique to this run: other runs share the scheduler
        futures = {}
        for k, p, o in args:
            fut = client.submit(
                replay_one, k, p, shared, o, namespace, motor_feedforward,
                key=f'replay-{k}-{os.path.basename(p)}-{run}', pure=False, retries=0,
            )
            futures[fut] = (k, p)
        outcomes: Dict[int, BagOutcome] = {}
        try:
            for fut in as_completed(list(futures), timeout=timeout):
                k, p = futures[fut]
                try:
                    outcome = fut.result()
                except Exception as exc:  # noqa: BLE001 - a lost worker: the bag failed
                    outcome = BagOutcome(k, p, None, None, f'worker: {_reason(exc)}')
                outcomes[k] = outcome
                progress(outcome)
        except (DaskTimeout, TimeoutError):
            for fut, (k, p) in futures.items():
                if k not in outcomes:
                    fut.cancel()
                    outcomes[k] = BagOutcome(k, p, None, None, f'timeout: not done in {timeout} s')
        return list(outcomes.values())
    finally:
        if own_client is not None:
            own_client.close()
        if own_cluster is not None:
            own_cluster.close()

"""
The one setpoint pipeline, shared by the node and the offline replay (pure Python, no ROS import).

Path of a setpoint (docs/architecture.md)::

    parts (pose, twist, accel) --> synchroniser -----------------+--> stamp order --> queue
    trajectory points --> playout (held until due, replanning) --+                      |
                                                   input checks -> model (batched) -> output checks
                                                                                   |
                                                  Outputs (stamps, InverseDynamicsResult rows)

Feeding (stream order, one message at a time): :meth:`FeedforwardPipeline.add_part` (one of the
three messages of a three-topic setpoint; ``now_ns`` is the receive time: the steady clock in the
node, the log time in a replay), :meth:`~FeedforwardPipeline.add_parts` (many part messages at
once, with exactly the decisions of one ``add_part`` each: :mod:`.batching`),
:meth:`~FeedforwardPipeline.add_trajectory` (a MultiDOFJointTrajectory: its points are held by a
:class:`~stewart_dynamics.feedforward.playout.TrajectoryPlayout` until their time comes),
:meth:`~FeedforwardPipeline.release` (the held points due at ``now_ns``: ROS time in the node,
the log time in a replay), :meth:`~FeedforwardPipeline.add_setpoint` (a complete setpoint) and
:meth:`~FeedforwardPipeline.expire` (timeouts of partial setpoints). Computing (batched):
:meth:`~FeedforwardPipeline.compute` takes every queued setpoint through the input checks, the
model in one batch and the output checks, and returns what may be published. Every refusal and drop
is counted in :attr:`~FeedforwardPipeline.statistics` and kept for
:meth:`~FeedforwardPipeline.take_refusals` (the node logs them). The node calls ``compute()`` after
each executor callback, the replay after each chunk of a bag: the same code decides, so both answer
the same stamps with the same values.

Trajectory outputs (``outputs.leg_trajectory``, ``outputs.motor_trajectory``, for
joint_trajectory_controller): :meth:`~FeedforwardPipeline.compute_trajectory` answers a whole
MultiDOFJointTrajectory at once, as one batch, without waiting for its points' times (the
controller does the timing) and without touching the stamp order of the timed path. If any point
is refused, the whole input is: a trajectory with a hole would make the controller interpolate
through the refused pose.

Streams (docs/node.md, "Streams and restarts"): a stamp older than the last accepted one by more
than ``sync.restart_threshold`` starts a new stream (:meth:`~FeedforwardPipeline.reset`, counted
``stream_restarts``); the node also resets on a backward jump of its ROS clock.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import time
from typing import Any, List, Optional, Sequence, Tuple, Union

import numpy as np

from stewart_dynamics.feedforward import stamps
from stewart_dynamics.feedforward.batching import regular_runs, SetpointBlock, stack_queue
from stewart_dynamics.feedforward.checks import input_rejections, output_rejections, StampOrder
from stewart_dynamics.feedforward.config import FeedforwardConfig
from stewart_dynamics.feedforward.playout import TrajectoryPlayout
from stewart_dynamics.feedforward.reasons import (
    Refusal,
    REJECT_DUPLICATE_STAMP,
    REJECT_MALFORMED,
    REJECT_MODEL_ERROR,
    REJECT_TRAJECTORY_ENDED,
    REJECT_TRAJECTORY_NOT_INCREASING,
    SetpointRejected,
)
from stewart_dynamics.feedforward.setpoints import (
    PART_SLICES,
    PARTS,
    Setpoint,
    trajectory_setpoints,
)
from stewart_dynamics.feedforward.statistics import FeedforwardStatistics
from stewart_dynamics.feedforward.sync import Drop, StampSynchronizer
from stewart_dynamics.model import drive
from stewart_dynamics.model.model import InverseDynamicsResult

__all__ = ['Outputs', 'TrajectoryAnswer', 'FeedforwardPipeline', 'take_rows']


def take_rows(result: InverseDynamicsResult, index: Any) -> InverseDynamicsResult:
    """Return the rows ``index`` (mask or indices) of every computed field of a model result."""
    fields = ((f.name, getattr(result, f.name)) for f in dataclasses.fields(result))
    return type(result)(**{name: x[index] for name, x in fields if x is not None})


@dataclass(frozen=True)
class Outputs:
    """
    The setpoints a :meth:`FeedforwardPipeline.compute` lets through, in stream order.

    ``stamps`` (M,) int64 [ns]; ``result``: the model's :class:`InverseDynamicsResult` for those M
    setpoints (``lengths``, ``rates``, ``accelerations``, ``forces`` (M, 6) legs 1..6 [m, m/s,
    m/s^2, N], ``condition`` (M,), and the outputs the pipeline requested; the others ``None``);
    ``values`` (M, 19) the setpoints themselves (R_b, SI, the columns of
    :data:`~stewart_dynamics.feedforward.setpoints.LAYOUT`, quaternion normalised).
    ``refused_stamps`` (K,), ``refused_values`` (K, 19) and ``refused_reasons`` (K,) the setpoints
    the output checks refused (their pose is valid: the robot-state outputs draw them).
    """

    stamps: np.ndarray
    result: Optional[InverseDynamicsResult]
    values: Optional[np.ndarray] = None
    refused_stamps: np.ndarray = dataclasses.field(
        default_factory=lambda: np.zeros(0, dtype=np.int64))
    refused_values: Optional[np.ndarray] = None
    refused_reasons: Tuple[str, ...] = ()

    def __len__(self) -> int:
        return int(self.stamps.shape[0])


_NO_OUTPUTS = Outputs(np.zeros(0, dtype=np.int64), None)


@dataclass(frozen=True)
class TrajectoryAnswer:
    """
    The model's answer to every point of one MultiDOFJointTrajectory, for a JointTrajectory out.

    ``header_stamp_ns`` [ns]: the input's header stamp (0 stays 0: "start now");
    ``times_from_start_ns`` (M,) int64 [ns]: the points' ``time_from_start``, strictly increasing;
    ``result``: the :class:`InverseDynamicsResult` of the M points (legs: ``lengths``, ``rates``,
    ``accelerations``, ``forces`` (M, 6) [m, m/s, m/s^2, N]; motors: ``motor_positions``,
    ``motor_velocities``, ``motor_torques`` (M, 6) [rad, rad/s, N m] with the mounting signs and
    zero offsets); ``motor_accelerations`` (M, 6) alpha_m = s_m (d2l/dt2) / r [rad/s^2].
    """

    header_stamp_ns: int
    times_from_start_ns: np.ndarray
    result: InverseDynamicsResult
    motor_accelerations: np.ndarray

    def __len__(self) -> int:
        return int(self.times_from_start_ns.shape[0])


class FeedforwardPipeline:
    """
    Stamp order, synchronisation, input checks, model, output checks and statistics (module doc).

    ``config``: the :class:`FeedforwardConfig` (swap it with :meth:`configure`); ``statistics``:
    where counts go (a new :class:`FeedforwardStatistics` by default); ``outputs``: the names of
    :data:`~stewart_dynamics.model.model.OUTPUT_FIELDS` the caller reads from
    :attr:`Outputs.result` besides those of the configuration
    (:attr:`FeedforwardConfig.model_outputs`; the replay passes them all). The model computes
    only those: a field neither names is ``None`` in the result. The published values do not
    depend on it. Not thread-safe: one thread (the node's single-threaded executor) calls it.
    """

    def __init__(
        self,
        config: FeedforwardConfig,
        statistics: Optional[FeedforwardStatistics] = None,
        outputs: Sequence[str] = (),
    ):
        self._extra_outputs = tuple(outputs)
        self._config = config
        self._outputs = self._model_outputs(config)
        self.statistics = statistics if statistics is not None else FeedforwardStatistics()
        self._sync = StampSynchronizer(PARTS, config.sync_capacity, config.sync_timeout_ns)
        self._order = StampOrder()
        self._playout = TrajectoryPlayout()
        self._queue: List[Union[Setpoint, SetpointBlock]] = []
        self._refusals: List[Refusal] = []
        self._notices: List[str] = []

    # configuration
    # ---------------------------------------------------------------------------------
    @property
    def config(self) -> FeedforwardConfig:
        """Return the configuration every setpoint is computed with."""
        return self._config

    def configure(self, config: FeedforwardConfig) -> None:
        """Make ``config`` active (between setpoints); a smaller sync buffer drops the oldest."""
        self._config = config
        self._outputs = self._model_outputs(config)
        self._record_drops(self._sync.configure(config.sync_capacity, config.sync_timeout_ns))

    @property
    def pending_count(self) -> int:
        """Partial setpoints waiting for their other parts."""
        return self._sync.pending_count

    @property
    def held_count(self) -> int:
        """Trajectory points held until their time comes."""
        return self._playout.pending_count

    @property
    def next_due_ns(self) -> Optional[int]:
        """Return the time [ns] of the earliest held trajectory point, ``None`` when none."""
        return self._playout.next_due_ns

    def missing_parts(self, stamp_ns: int) -> Tuple[str, ...]:
        """
        Return the parts the partial setpoint stamped ``stamp_ns`` [ns] still lacks.

        ``()`` when no partial setpoint has that stamp (it completed, was dropped or never began).
        The node takes only these from the middleware's queues after a part arrived.
        """
        return self._sync.missing(stamp_ns)

    # feeding, in stream order
    # ----------------------------------------------------------------------
    def add_part(
        self, part: str, stamp_ns: int, frame_id: str, values: Tuple[float, ...], now_ns: int
    ) -> None:
        """
        Add one part (``pose``, ``twist`` or ``accel``) of the setpoint stamped ``stamp_ns`` [ns].

        ``values``: the numbers the part carries (:func:`~stewart_dynamics.feedforward.setpoints.
        part_values`); ``frame_id``: its header frame id; ``now_ns``: receive time [ns] (steady
        clock in the node, log time offline) for the timeout of partial setpoints.
        """
        self._restart_if_older(stamp_ns)
        result = self._sync.add(part, stamp_ns, (frame_id, values), now_ns)
        if result.dropped:
            self._record_drops(result.dropped)
        if result.rejected is not None:
            self._refuse(
                result.rejected,
                f'{part} message: '
                + (
                    'duplicate of an already received stamp'
                    if result.rejected == REJECT_DUPLICATE_STAMP
                    else 'older than the last completed setpoint'
                ),
                stamp_ns,
            )
            return
        if result.complete is not None:
            parts = result.complete[1]
            (f_pose, pose), (f_twist, twist), (f_accel, accel) = (
                parts['pose'],
                parts['twist'],
                parts['accel'],
            )
            self.add_setpoint(Setpoint(stamp_ns, pose + twist + accel, (f_pose, f_twist, f_accel)))

    def add_parts(
        self,
        parts: np.ndarray,
        stamps_ns: np.ndarray,
        frame_ids: Sequence[str],
        values: np.ndarray,
        now_ns: np.ndarray,
    ) -> None:
        """
        Add N part messages in stream order: the same decisions as N :meth:`add_part` calls.

        ``parts`` (N,) int index into ``PARTS`` (0 pose, 1 twist, 2 accel); ``stamps_ns`` (N,)
        int64 [ns]; ``frame_ids`` N header frame ids; ``values`` (N, 7) float64, the part's numbers
        first (7 for a pose, 6 for a twist or an accel, the rest ignored); ``now_ns`` (N,) int64
        receive times [ns]. Runs of regular triples (:mod:`~stewart_dynamics.feedforward.batching`)
        are queued as blocks while no partial setpoint is pending and their first stamp is new to
        the synchroniser and the stamp order; every other message goes through :meth:`add_part`.
        """
        parts = np.asarray(parts, dtype=np.int64)
        stamps_ns = np.asarray(stamps_ns, dtype=np.int64)
        now_ns = np.asarray(now_ns, dtype=np.int64)
        values = np.asarray(values, dtype=np.float64)
        frames = np.asarray(frame_ids, dtype=object)
        n = parts.shape[0]
        runs = regular_runs(parts, stamps_ns, now_ns, self._config.sync_timeout_ns)
        i = 0
        while i < n:
            due = self._playout.next_due_ns
            if due is not None and now_ns[i] >= due:  # as add_part's caller: release first
                self.release(int(now_ns[i]))
                due = self._playout.next_due_ns
            k = int(runs[i])
            if k and due is not None:  # a block ends before the next held point is due
                k = int(np.searchsorted(now_ns[i + 2:i + 3 * k:3], due, side='left'))
            if k and self._block_may_start(int(stamps_ns[i])):
                self._add_block(parts, stamps_ns, frames, values, i, k)
                i += 3 * k
                continue
            part = PARTS[int(parts[i])]
            width = PART_SLICES[part].stop - PART_SLICES[part].start
            self.add_part(
                part,
                int(stamps_ns[i]),
                frames[i],
                tuple(values[i, :width].tolist()),
                int(now_ns[i]),
            )
            i += 1

    def add_setpoint(self, setpoint: Setpoint) -> None:
        """Queue a complete setpoint for :meth:`compute` if its stamp is newer than the last."""
        self._restart_if_older(setpoint.stamp_ns)
        if self._accept_stamp(setpoint.stamp_ns):
            self._queue.append(setpoint)

    def add_trajectory(self, msg: Any, start_ns: int, now_ns: int) -> None:
        """
        Add the points of a MultiDOFJointTrajectory (any object shaped like the message) as a plan.

        ``start_ns`` [ns]: the header stamp, or "now" for a zero stamp (the caller decides);
        ``now_ns`` [ns]: the clock the points are due on (ROS time in the node, log time offline).
        The point times must strictly increase, else the message is refused
        (``trajectory_not_increasing``, once) and the current plan kept. Otherwise the points
        replace the held points from the first point's time on (``replaced_points``) and are held
        until due; the points already due (``late_points``) are released at once. A malformed point
        is held like the others and refused when released (it consumes its stamp: a later copy is
        a duplicate), unless its stamp cannot be a ROS time at all: then it is refused at once,
        without entering the plan.
        """
        held = []
        for stamp_ns, item in trajectory_setpoints(msg, start_ns):
            if isinstance(item, SetpointRejected):
                if not stamps.representable(stamp_ns):
                    self._refuse(item.reason, item.detail, stamp_ns)
                    continue
                item = _HeldRefusal(stamp_ns, item)
            held.append(item)
        if held:
            self._restart_if_older(held[0].stamp_ns)
        result = self._playout.insert(held, now_ns)
        if not result.accepted:
            self._refuse(REJECT_TRAJECTORY_NOT_INCREASING, result.detail, held[0].stamp_ns)
            return
        events = self.statistics.record_event
        if result.replaced:
            events('replaced_points', result.replaced)
        if result.late:
            events('late_points', result.late)
        self.release(now_ns)

    def release(self, now_ns: int) -> None:
        """Move the held trajectory points due at ``now_ns`` [ns] (time <= now) to the queue."""
        for item in self._playout.release(now_ns):
            self._take_point(item)

    def release_all(self) -> None:
        """Move every held trajectory point to the queue (the end of a replayed bag)."""
        for item in self._playout.release_all():
            self._take_point(item)

    def expire(self, now_ns: int) -> None:
        """Drop the partial setpoints older than ``sync.timeout`` at ``now_ns`` [ns]."""
        self._record_drops(self._sync.expire(now_ns))

    # computing, batched
    # ----------------------------------------------------------------------------
    def compute(self) -> Outputs:
        """
        Check, compute and check every queued setpoint; return those that may be published.

        Input checks (:func:`~stewart_dynamics.feedforward.checks.input_rejections`), the model in
        one batch (a setpoint the core refuses is ``model_error``; the others are still computed),
        the output checks (:func:`~stewart_dynamics.feedforward.checks.output_rejections`).
        Published setpoints are counted with the compute time of the model call.
        """
        queue, self._queue = self._queue, []
        if not queue:
            return _NO_OUTPUTS
        cfg = self._config
        stamps_, values, frame_ids = stack_queue(queue)
        values, rejected = input_rejections(values, frame_ids, cfg.params.base_frame)
        keep = self._indices_kept(stamps_, rejected)
        t0 = time.perf_counter_ns()
        result, keep = self._run_model(stamps_, values, keep)
        compute_ns = time.perf_counter_ns() - t0
        if result is None:
            return _NO_OUTPUTS
        rejected = _output_rejections(result, cfg)
        published = self._indices_kept(stamps_[keep], rejected)
        refused = {}
        if len(published) != len(keep):
            result = take_rows(result, published)
            out = [keep[k] for k, r in enumerate(rejected) if r is not None]
            refused = {'refused_stamps': stamps_[out], 'refused_values': values[out],
                       'refused_reasons': tuple(r.reason for r in rejected if r is not None)}
            keep = [keep[k] for k in published]
        self.statistics.record_published(
            compute_ns,
            result.lengths,
            result.condition,
            result.base_joint_cosines,
            result.platform_joint_cosines,
            result.motor_torques,
            result.motor_velocities,
        )
        return Outputs(stamps_[keep], result, values[keep], **refused)

    def compute_trajectory(self, msg: Any, now_ns: int) -> Optional[TrajectoryAnswer]:
        """
        Answer every point of a MultiDOFJointTrajectory as one batch, or refuse it as a whole.

        ``msg``: the message (any object shaped like it); ``now_ns`` [ns]: the clock the
        controller compares the trajectory's end with (ROS time in the node, log time offline).
        The checks are those of the timed path (malformed points, input checks, the model, the
        output checks) plus joint_trajectory_controller's: at least one point, strictly increasing
        ``time_from_start`` (``trajectory_not_increasing``), and, for a non-zero header stamp, an
        end ``header.stamp + time_from_start`` of the last point not before ``now_ns``
        (``trajectory_ended``). The first failing check refuses the whole input: each of its
        points is counted under that reason and one refusal is kept for the log; None is
        returned. Otherwise the answered points are counted as ``trajectory_points``.
        """
        header_ns = stamps.to_ns(msg.header.stamp)
        points = trajectory_setpoints(msg, header_ns)
        n = len(points)
        if n == 0:
            return self._refuse_trajectory(REJECT_MALFORMED, 'the trajectory has no points', 1)
        tfs = np.array([stamp_ns - header_ns for stamp_ns, _ in points], dtype=np.int64)
        for k, (_, item) in enumerate(points):
            if isinstance(item, SetpointRejected):
                return self._refuse_trajectory(item.reason, item.detail, n)
        if n > 1 and not (np.diff(tfs) > 0).all():
            k = int(np.flatnonzero(np.diff(tfs) <= 0)[0])
            return self._refuse_trajectory(
                REJECT_TRAJECTORY_NOT_INCREASING,
                f'time_from_start of point {k + 1} ({tfs[k + 1]} ns) is not after that of point '
                f'{k} ({tfs[k]} ns)',
                n,
            )
        if header_ns != 0 and header_ns + int(tfs[-1]) < now_ns:
            return self._refuse_trajectory(
                REJECT_TRAJECTORY_ENDED,
                f'it ends at {stamps.format_ns(header_ns + int(tfs[-1]))}, before now '
                f'{stamps.format_ns(now_ns)}',
                n,
            )
        cfg = self._config
        values = np.array([item.values for _, item in points], dtype=float)
        values, rejected = input_rejections(
            values, [item.frame_ids for _, item in points], cfg.params.base_frame
        )
        first = _first_rejection(rejected)
        if first is not None:
            k, rejection = first
            return self._refuse_trajectory(rejection.reason, f'point {k}: {rejection.detail}', n)
        try:
            result = cfg.model.inverse_dynamics(*_columns(values), outputs=self._outputs)
        except ValueError as exc:
            return self._refuse_trajectory(REJECT_MODEL_ERROR, str(exc), n)
        first = _first_rejection(_output_rejections(result, cfg))
        if first is not None:
            k, rejection = first
            return self._refuse_trajectory(rejection.reason, f'point {k}: {rejection.detail}', n)
        p = cfg.params
        alpha_m = drive.motor_accelerations(
            result.accelerations,
            drive.transmission_ratio(p.actuator_screw_lead, p.actuator_gear_ratio),
            p.actuator_motor_signs,
        )
        self.statistics.record_event('trajectory_points', n)
        return TrajectoryAnswer(header_ns, tfs, result, alpha_m)

    def take_refusals(self) -> List[Refusal]:
        """Return the refusals and drops since the last call (oldest first) and forget them."""
        out, self._refusals = self._refusals, []
        return out

    def take_notices(self) -> List[str]:
        """Return the stream events worth a log line since the last call (a restart) and forget."""
        out, self._notices = self._notices, []
        return out

    def reset(self) -> None:
        """
        Start a new stream: forget the stamp order, the partial setpoints and the held points.

        The partial setpoints are not counted; the held trajectory points count as
        ``replaced_points`` (the old plan gives way to the new stream's).
        """
        self._order.reset()
        self._sync.clear()
        cleared = self._playout.clear()
        if cleared:
            self.statistics.record_event('replaced_points', len(cleared))

    # internals
    # -------------------------------------------------------------------------------------
    def _model_outputs(self, config: FeedforwardConfig) -> frozenset:
        """Return the outputs the model computes: the configuration's and the caller's."""
        return frozenset(config.model_outputs + self._extra_outputs)

    def _block_may_start(self, stamp_ns: int) -> bool:
        """Tell whether a run of regular triples at ``stamp_ns`` decides as the parts would."""
        if self._sync.pending_count:
            return False
        last = self._sync.last_completed_ns
        if last is not None and stamp_ns <= last:
            return False
        return self._order.last_ns is None or stamp_ns > self._order.last_ns

    def _add_block(
        self,
        parts: np.ndarray,
        stamps_ns: np.ndarray,
        frames: np.ndarray,
        values: np.ndarray,
        i: int,
        k: int,
    ) -> None:
        """Queue the ``k`` setpoints of the run of regular triples at message ``i``."""
        rows = np.arange(i, i + 3 * k).reshape(k, 3)
        p = parts[rows]  # (k, 3): which message of each triple is which part
        order = np.argsort(p, axis=1, kind='stable')
        at = np.take_along_axis(rows, order, axis=1)  # (k, 3) message of pose, twist, accel
        block_values = np.concatenate(
            [values[at[:, 0], :7], values[at[:, 1], :6], values[at[:, 2], :6]], axis=1
        )
        block_frames = frames[at]
        block_stamps = stamps_ns[rows[:, 0]]
        last = int(block_stamps[-1])
        self._sync.mark_completed(last)
        self._order.accept(last)
        self._queue.append(SetpointBlock(block_stamps, block_values, block_frames))

    def _restart_if_older(self, stamp_ns: int) -> None:
        """Start a new stream if ``stamp_ns`` is older than the last by > restart_threshold."""
        last = self._order.last_ns
        if last is None or last - stamp_ns <= self._config.restart_threshold_ns:
            return
        self.reset()
        self.statistics.record_event('stream_restarts')
        self._notices.append(
            f'new stream: stamp {stamps.format_ns(stamp_ns)} is {(last - stamp_ns) * 1e-9:.3f} s '
            f'older than the last setpoint {stamps.format_ns(last)} (more than '
            f'sync.restart_threshold = {self._config.restart_threshold_ns * 1e-9:g} s)'
        )

    def _take_point(self, item: Any) -> None:
        """Queue a released trajectory point, or refuse a malformed one (its stamp consumed)."""
        if isinstance(item, _HeldRefusal):
            if self._accept_stamp(item.stamp_ns):
                self._refuse(item.rejection.reason, item.rejection.detail, item.stamp_ns)
        elif self._accept_stamp(item.stamp_ns):
            self._queue.append(item)

    def _accept_stamp(self, stamp_ns: int) -> bool:
        try:
            self._order.check(stamp_ns)
        except SetpointRejected as rejection:
            self._refuse(rejection.reason, rejection.detail, stamp_ns)
            return False
        self._order.accept(stamp_ns)
        return True

    def _indices_kept(
        self, stamps_ns: np.ndarray, rejected: Sequence[Optional[SetpointRejected]]
    ) -> List[int]:
        if rejected.count(None) == len(rejected):
            return list(range(len(rejected)))
        keep = []
        for k, rejection in enumerate(rejected):
            if rejection is None:
                keep.append(k)
            else:
                self._refuse(rejection.reason, rejection.detail, int(stamps_ns[k]))
        return keep

    def _run_model(
        self, stamps_ns: np.ndarray, values: np.ndarray, keep: List[int]
    ) -> Tuple[Optional[InverseDynamicsResult], List[int]]:
        """Run the model on the rows ``keep``; isolate the rows the core refuses (model_error)."""
        if not keep:
            return None, keep
        model, outputs = self._config.model, self._outputs
        rows = values if len(keep) == values.shape[0] else values[keep]
        try:
            return model.inverse_dynamics(*_columns(rows), outputs=outputs), keep
        except ValueError:
            pass
        good = []
        for k in keep:
            try:
                model.inverse_dynamics(*_columns(values[k:k + 1]), outputs=outputs)
                good.append(k)
            except ValueError as exc:
                self._refuse(REJECT_MODEL_ERROR, str(exc), int(stamps_ns[k]))
        if not good:
            return None, good
        return model.inverse_dynamics(*_columns(values[good]), outputs=outputs), good

    def _refuse(self, reason: str, detail: str, stamp_ns: Optional[int] = None) -> None:
        where = f' (stamp {stamp_ns} ns)' if stamp_ns is not None else ''
        self.statistics.record_rejected(reason, detail + where)
        self._refusals.append(Refusal(reason, detail, stamp_ns))

    def _refuse_trajectory(self, reason: str, detail: str, n: int) -> Optional[TrajectoryAnswer]:
        """Count the ``n`` points of a trajectory under ``reason``; keep one refusal to log."""
        text = f'trajectory of {n} point(s) refused as a whole: {detail}'
        for _ in range(n):
            self.statistics.record_rejected(reason, text)
        self._refusals.append(Refusal(reason, text, None))
        return None  # the caller returns this: nothing to publish

    def _record_drops(self, drops: Sequence[Drop]) -> None:
        for drop in drops:
            text = (
                f'partial setpoint stamp {drop.stamp_ns} ns with only {", ".join(drop.parts)} '
                f'dropped ({drop.reason})'
            )
            self.statistics.record_dropped(drop.reason, 1, text)
            self._refusals.append(Refusal(drop.reason, text, drop.stamp_ns, dropped=True))


@dataclass(frozen=True)
class _HeldRefusal:
    """A malformed trajectory point held in the plan like the others: refused when released."""

    stamp_ns: int
    rejection: SetpointRejected


def _output_rejections(
    result: InverseDynamicsResult, config: FeedforwardConfig
) -> List[Optional[SetpointRejected]]:
    """Apply :func:`~stewart_dynamics.feedforward.checks.output_rejections` to a model result."""
    return output_rejections(
        result.lengths,
        result.rates,
        result.accelerations,
        result.forces,
        result.condition,
        result.base_joint_cosines,
        result.platform_joint_cosines,
        config.limits,
    )


def _first_rejection(
    rejected: Sequence[Optional[SetpointRejected]],
) -> Optional[Tuple[int, SetpointRejected]]:
    """Return ``(index, rejection)`` of the first refused row, or None."""
    for k, rejection in enumerate(rejected):
        if rejection is not None:
            return k, rejection
    return None


def _columns(rows: np.ndarray) -> Tuple[np.ndarray, ...]:
    """Split (N, 19) setpoint rows into the model's six arguments (views)."""
    return (
        rows[:, 0:3],
        rows[:, 3:7],
        rows[:, 7:10],
        rows[:, 10:13],
        rows[:, 13:16],
        rows[:, 16:19],
    )

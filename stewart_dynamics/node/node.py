"""
ROS 2 node ``stewart_feedforward``: the inverse dynamic model feedforward of the Stewart platform.

The node only wires topics to plain objects: every setpoint goes through the one
:class:`~stewart_dynamics.feedforward.pipeline.FeedforwardPipeline` (joining by stamp, stamp order,
input checks, the model in one batch, output checks, counts), which the offline replay runs too.
The node feeds it the messages of each executor callback, publishes what
:meth:`~stewart_dynamics.feedforward.pipeline.FeedforwardPipeline.compute` lets through, logs the
refusals (throttled) and publishes /diagnostics once a second (steady clock: also under sim time
before any /clock). :mod:`stewart_dynamics.node.lifecycle_node` is the managed variant of this
class. Topics, parameters, QoS and the bad-input policy: docs/node.md.

Timed playout: the pipeline holds the points of the current trajectory plan
(:mod:`stewart_dynamics.feedforward.playout`); a one-shot timer on the node's clock (ROS time: it
follows /clock under use_sim_time) is armed for the earliest held point and publishes the points
due when it fires, never before their time. A backward jump of the ROS clock starts a new stream
(docs/node.md, "Trajectories" and "Streams and restarts").

Diagnostics: once a second, on a steady clock, the node polls the middleware's events (messages
lost, QoS and type incompatibilities), expires partial setpoints and publishes one
DiagnosticStatus: the statistics of the period (feedforward/statistics.py) and the limits in force
(docs/node.md, "Diagnostics").

Run::

    feedforward_node --ros-args --params-file config/stewart_platform.yaml

Frames: every setpoint is in the base frame R_b (frame id ``base_frame``; an empty frame_id counts
as ``base_frame``). Units SI. Threading: one SingleThreadedExecutor runs every callback
(setpoints, parameter services, timer) one at a time, so a parameter change always takes effect
between two setpoints.
"""

from __future__ import annotations

import functools
import math
import sys
import time
from types import SimpleNamespace
from typing import Any, Dict, List, Optional, Sequence, Tuple

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import AccelStamped, PoseStamped, TwistStamped
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType, JumpThreshold, TimeJump
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from stewart_dynamics.feedforward import stamps, topics
from stewart_dynamics.feedforward.config import FeedforwardConfig
from stewart_dynamics.feedforward.pipeline import FeedforwardPipeline, Outputs
from stewart_dynamics.feedforward.reasons import DROP_MIDDLEWARE_LOST, Refusal
from stewart_dynamics.feedforward.setpoints import part_values
from stewart_dynamics.feedforward.stale import StaleCommands
from stewart_dynamics.feedforward.statistics import ThrottledWarnings
from stewart_dynamics.node import events, messages
from stewart_dynamics.node.parameters import (
    declare_parameters,
    proposed_values,
    startup_warnings,
)
from stewart_dynamics.node.runner import run_node
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory
from visualization_msgs.msg import MarkerArray

__all__ = ['FeedforwardNode', 'StartupError', 'main', 'run_feedforward_node']

#: Period of the /diagnostics message [s] (diagnostic_updater's default).
DIAGNOSTICS_PERIOD_S = 1.0
#: Messages one executor callback takes from the queues at most (so a flood still lets the
#: timer and the parameter services run): 50 setpoints of three parts.
MAX_TAKES_PER_CALLBACK = 150
#: A part that waited longer than this in its queue (the middleware's receive time against the
#: system clock) means the node is behind: the callback then clears the backlog [s].
BACKLOG_S = 0.002
BACKLOG_NS = int(BACKLOG_S * 1e9)
#: At most one warning per refusal/drop reason per this period [s]; the others are counted.
WARN_THROTTLE_S = 1.0
#: Depth of the /diagnostics publisher (KEEP_LAST).
DIAGNOSTICS_QOS_DEPTH = 10
#: A backward jump of the ROS clock by more than this starts a new stream [ns]: any jump back.
CLOCK_JUMP_BACK_NS = 1
#: Shortest wait the playout timer is armed for [ns] (rcl refuses a zero period).
MIN_PLAYOUT_WAIT_NS = 1000

#: The unstamped command outputs the stale-command policy zeroes (``outputs.NAME``).
_COMMAND_OUTPUTS = ('effort_command', 'motor_effort_command', 'motor_current_command')

_MESSAGE_TYPES = {
    topics.POSE: PoseStamped,
    topics.TWIST: TwistStamped,
    topics.ACCEL: AccelStamped,
    topics.TRAJECTORY: MultiDOFJointTrajectory,
}


class StartupError(RuntimeError):
    """Invalid start-up configuration: the node logs it and exits non-zero."""


class FeedforwardNode(Node):
    """The ``stewart_feedforward`` node (see the module docstring and docs/node.md)."""

    def __init__(self, argv: Optional[Sequence[str]] = None, **kwargs: Any):
        """
        Declare the parameters, build the model, create the endpoints; raise StartupError.

        ``argv``: the process's arguments, read for ``--params-file`` (default ``sys.argv``; the
        node's own ``cli_args`` are added); ``kwargs`` go to rclpy's ``Node``.
        """
        super().__init__(topics.FEEDFORWARD_NODE, **kwargs)
        self._wire(self._build_config(self._declare(argv, kwargs.get('cli_args'))))

    def _declare(self, argv: Optional[Sequence[str]], cli_args: Any) -> Dict[str, Any]:
        """Declare the parameter table, log the start-up warnings, return the values."""
        self._log = self.get_logger()
        #: Every model warning already logged (each distinct text once per process).
        self._logged_warnings: set = set()
        self._wired = False
        argv = list(sys.argv if argv is None else argv) + list(cli_args or ())
        try:
            values = declare_parameters(self)
        except ValueError as exc:  # ParameterError: rclpy refused an override
            raise StartupError(f'invalid parameters, not starting: {exc}') from None
        for warning in startup_warnings(self, argv):
            self._log.warning(warning)
        return values

    @staticmethod
    def _build_config(values: Dict[str, Any]) -> FeedforwardConfig:
        """Validate the values as one batch and build the model; raise StartupError."""
        try:
            return FeedforwardConfig.from_values(values)
        except ValueError as exc:  # ParameterError, or the model refusing its warm-up pose
            raise StartupError(f'invalid parameters, not starting: {exc}') from None

    def _wire(self, config: FeedforwardConfig) -> None:
        """Create the pipeline, the parameter callbacks, the endpoints and the timer."""
        self._warn_once(config.params.warnings)
        self._pipeline = FeedforwardPipeline(config)
        self._statistics = self._pipeline.statistics
        self._outputs = messages.OutputMessages(
            config.params.base_frame,
            config.params.joint_names,
            config.params.actuator_joint_names,
            config=config,
        )
        self._staged: Optional[FeedforwardConfig] = None
        self._warn = ThrottledWarnings(self._log.warning, int(WARN_THROTTLE_S * stamps.NS_PER_S))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._on_parameters_set)

        # QoS (docs/node.md): setpoints RELIABLE so that no part of a triple is lost, KEEP_LAST
        # deep enough for 1 kHz x 3 topics between two executor passes, VOLATILE (a late joiner
        # must not act on old setpoints). Outputs: the same (a RELIABLE writer also serves
        # BEST_EFFORT readers).
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=config.setpoint_qos_depth,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.VOLATILE,
        )
        diag_qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=DIAGNOSTICS_QOS_DEPTH,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.VOLATILE,
        )
        # No event handlers in the wait sets: self._events polls them (ros/events.py).
        pub_events, sub_events = events.PUBLISHER_EVENTS_OFF, events.SUBSCRIPTION_EVENTS_OFF
        publishers = [
            self.create_publisher(
                JointState, topics.JOINT_STATE.name, qos, event_callbacks=pub_events
            ),
            self.create_publisher(
                Float64MultiArray, topics.EFFORT_COMMAND.name, qos, event_callbacks=pub_events
            ),
            self.create_publisher(
                DiagnosticArray, topics.DIAGNOSTICS.name, diag_qos, event_callbacks=pub_events
            ),
            # motor outputs: created always (a flag can be switched on at run time, like
            # outputs.joint_state), published only while their flag is on
            self.create_publisher(
                JointState, topics.MOTOR_FEEDFORWARD.name, qos, event_callbacks=pub_events
            ),
            self.create_publisher(
                Float64MultiArray,
                topics.MOTOR_EFFORT_COMMAND.name,
                qos,
                event_callbacks=pub_events,
            ),
            self.create_publisher(
                Float64MultiArray,
                topics.MOTOR_CURRENT_COMMAND.name,
                qos,
                event_callbacks=pub_events,
            ),
            # the robot state (docs/visualization.md), published only while switched on
            self.create_publisher(
                JointState, topics.SETPOINT_JOINT_STATES.name, qos, event_callbacks=pub_events
            ),
            self.create_publisher(
                MarkerArray, topics.MARKERS.name, qos, event_callbacks=pub_events
            ),
        ] + [  # the joint_trajectory_controller inputs, one per answered trajectory
            self.create_publisher(JointTrajectory, t.name, qos, event_callbacks=pub_events)
            for t in topics.TRAJECTORY_OUTPUTS
        ]
        (
            self._joint_state_pub,
            self._effort_pub,
            self._diag_pub,
            self._motor_state_pub,
            self._motor_effort_pub,
            self._motor_current_pub,
            self._robot_state_pub,
            self._markers_pub,
            self._leg_trajectory_pub,
            self._motor_trajectory_pub,
        ) = publishers
        #: The switched outputs: (publisher attribute, its ``outputs.NAME`` switch, its messages).
        self._switched = (
            ('_joint_state_pub', 'joint_state',
             lambda o: self._outputs.joint_states(o.stamps, o.result)),
            ('_effort_pub', 'effort_command',
             lambda o: self._outputs.effort_commands(o.result)),
            ('_motor_state_pub', 'motor_feedforward',
             lambda o: self._outputs.motor_states(o.stamps, o.result)),
            ('_motor_effort_pub', 'motor_effort_command',
             lambda o: self._outputs.motor_effort_commands(o.result)),
            ('_motor_current_pub', 'motor_current_command',
             lambda o: self._outputs.motor_current_commands(o.result)),
            ('_robot_state_pub', 'setpoint_joint_states',
             lambda o: self._outputs.robot_joint_states(o)),
            ('_markers_pub', 'markers', lambda o: self._outputs.leg_markers(o)),
        )
        #: The switched trajectory outputs: (publisher, switch, joint names of the config, space).
        self._switched_trajectories = (
            ('_leg_trajectory_pub', 'leg_trajectory', 'joint_names', 'legs'),
            ('_motor_trajectory_pub', 'motor_trajectory', 'actuator_joint_names', 'motors'),
        )
        subscriptions = [
            self.create_subscription(
                _MESSAGE_TYPES[topic],
                topic.name,
                functools.partial(self._on_part, topic.part),
                qos,
                event_callbacks=sub_events,
            )
            for topic in topics.SETPOINT_PARTS
        ]
        self._trajectory_sub = self.create_subscription(
            MultiDOFJointTrajectory,
            topics.TRAJECTORY.name,
            self._on_trajectory,
            qos,
            event_callbacks=sub_events,
        )
        # (handle, type) per part, for the drain's own take_message calls
        self._takers = {
            t.part: (s.handle, s.msg_type) for t, s in zip(topics.SETPOINT_PARTS, subscriptions)
        }
        self._events = events.EventPoll.for_endpoints(
            subscriptions + [self._trajectory_sub], publishers
        )
        # A steady (wall) clock: /diagnostics also before the first /clock under use_sim_time.
        self._diag_timer = self.create_timer(
            DIAGNOSTICS_PERIOD_S,
            self._on_diagnostics_timer,
            clock=Clock(clock_type=ClockType.STEADY_TIME),
        )
        self._last_report_ns = time.monotonic_ns()
        # The stale-command policy (commands.timeout, read-only): hold, or hold then zero.
        self._stale = StaleCommands(config.command_timeout_ns)
        period = self._stale.check_period_s()
        self._stale_timer = None if period is None else self.create_timer(
            period, self._on_stale_timer, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )
        self._start_playout()
        self._own_subscriptions = subscriptions + [self._trajectory_sub]
        self._own_publishers = publishers
        self._wired = True
        self._log.info(self.ready_line(subscriptions, publishers))

    def _unwire(self) -> None:
        """Destroy what :meth:`_wire` created (idempotent); the parameters stay declared."""
        if not self._wired:
            return
        self._wired = False
        self.remove_on_set_parameters_callback(self._on_set_parameters)
        self.remove_post_set_parameters_callback(self._on_parameters_set)
        self._events.destroy()
        self._jump_handle.unregister()
        self.destroy_timer(self._diag_timer)
        self.destroy_timer(self._playout_timer)
        if self._stale_timer is not None:
            self.destroy_timer(self._stale_timer)
        for sub in self._own_subscriptions:
            self.destroy_subscription(sub)
        for pub in self._own_publishers:
            self.destroy_publisher(pub)
        self._own_subscriptions, self._own_publishers = [], []

    def ready_line(self, subscriptions: Sequence[Any], publishers: Sequence[Any]) -> str:
        """
        Return the start-up line: backend, frame and the RESOLVED (remapped) topic names.

        An output whose ``outputs.*`` switch is off is listed with ``(off: outputs.NAME)``.
        """
        cfg = self._pipeline.config
        subs = ', '.join(s.topic_name for s in list(subscriptions) + [self._trajectory_sub])
        off = {
            id(getattr(self, attr)): name
            for attr, name, *_ in self._switched + self._switched_trajectories
            if not getattr(cfg, f'publish_{name}')
        }
        pubs = ', '.join(
            p.topic_name + (f' (off: outputs.{off[id(p)]})' if id(p) in off else '')
            for p in publishers
        )
        return (
            f"ready: model backend '{cfg.model.backend}', base_frame '{cfg.params.base_frame}', "
            f'subscribed to {subs}; publishing {pubs}'
        )

    def _warn_once(self, warnings: Sequence[str]) -> None:
        """Log each model warning the first time its text (hence its values) is seen."""
        for warning in warnings:
            if warning not in self._logged_warnings:
                self._logged_warnings.add(warning)
                self._log.warning(warning)

    def destroy_node(self) -> None:
        """Release the polled events and the clock jump callback, then destroy the node."""
        if getattr(self, '_wired', False):
            self._events.destroy()
            self._jump_handle.unregister()
        super().destroy_node()

    # parameters
    # ------------------------------------------------------------------------------------
    # rclpy's own checks (the descriptor's range, type, read-only; an undeclared name) refuse a
    # request without calling the on-set-parameters callback, so the node hooks the two public
    # setters where every request, the parameter services' included, ends.
    def set_parameters(self, parameter_list: List[Any]) -> List[SetParametersResult]:
        """Set parameters one by one (rclpy); report each refusal, rclpy's own included."""
        results = self._reported_set(parameter_list, super().set_parameters)
        for p, r in zip(parameter_list, results):
            self._log_refusal([p], r)
        return results

    def set_parameters_atomically(self, parameter_list: List[Any]) -> SetParametersResult:
        """Set parameters as one batch (rclpy, the parameter services); report a refusal."""
        result = self._reported_set(parameter_list, super().set_parameters_atomically)
        self._log_refusal(parameter_list, result)
        return result

    def _reported_set(self, parameter_list: List[Any], setter: Any) -> Any:
        try:
            return setter(parameter_list)
        except Exception as exc:  # e.g. ParameterNotDeclaredException: reported, then raised
            refused = SetParametersResult(successful=False, reason=str(exc))
            self._log_refusal(parameter_list, refused)
            raise

    def _log_refusal(self, parameters: List[Any], result: SetParametersResult) -> None:
        """
        Count and log a refused change, whoever refused it.

        The refusals come from this node's validation (:meth:`_on_set_parameters`) or from rclpy
        itself (the descriptor's range, type or read-only check, an undeclared name), which never
        calls the node: hence the log here, where every set request ends.
        """
        if result.successful:
            return
        if getattr(self, '_wired', False):  # a managed node counts from configure on
            self._statistics.parameter_refusals += 1
        names = ', '.join(p.name for p in parameters)
        self._log.warning(f'parameter change refused ({names}): {result.reason}')

    def _on_set_parameters(self, parameters: List[Any]) -> SetParametersResult:
        """
        Validate the proposed values, merged with the current ones, as one batch; stage them.

        The ONE validation callback: :meth:`FeedforwardConfig.from_values` checks the whole batch
        and builds the new configuration (a new model only if a model parameter changed). Refused:
        the reason names the parameter, the running configuration is untouched.
        """
        current = self._pipeline.config
        values, ours = proposed_values(parameters, current.values)
        self._staged = None
        if not ours:
            return SetParametersResult(successful=True)
        try:
            self._staged = FeedforwardConfig.from_values(values, current)
        except ValueError as exc:  # ParameterError, or the new model refusing its warm-up
            return SetParametersResult(successful=False, reason=str(exc))  # logged by the setter
        return SetParametersResult(successful=True)

    def _on_parameters_set(self, parameters: List[Any]) -> None:
        """Post-set: the staged configuration becomes active (between two setpoints)."""
        staged, self._staged = self._staged, None
        if staged is None:
            return
        model_changed = staged.model is not self._pipeline.config.model
        self._pipeline.configure(staged)
        self._outputs = messages.OutputMessages(
            staged.params.base_frame,
            staged.params.joint_names,
            staged.params.actuator_joint_names,
            config=staged,
        )
        self._statistics.parameter_updates += 1
        self._warn_once(staged.params.warnings)
        self._log.info(
            f'parameters updated: {", ".join(p.name for p in parameters)}'
            + ('; new model active' if model_changed else '')
        )
        self._log_refusals(self._pipeline.take_refusals())

    # inputs: executor callbacks
    # ------------------------------------------------------------------------------------
    def _on_part(self, part: str, msg: Any, info: Dict[str, Any]) -> None:
        """
        Add the part, take the parts its setpoint still lacks, publish; catch up if behind.

        A part taken by the drain that waited in its queue longer than :data:`BACKLOG_S` means
        the node is behind (a scheduling stall): then the callback also takes the next message of
        its own topic, and so on, so that one executor pass clears a backlog, at most
        :data:`MAX_TAKES_PER_CALLBACK` messages, and one ``compute()`` answers all of it.
        """
        budget = [MAX_TAKES_PER_CALLBACK]
        self._oldest_rx_ns = info['received_timestamp']
        stamp_ns = self._add_part(part, msg)
        while self._drain_parts(stamp_ns, budget) > BACKLOG_NS and budget[0] > 0:
            taken = self._take(part, budget)
            if taken is None:
                break
            stamp_ns = self._add_part(part, taken[0])
        self._publish(self._pipeline.compute())
        # receive (middleware, system clock) to publish, of the oldest message of the callback
        self._statistics.record_receive(
            time.time_ns() - self._oldest_rx_ns, MAX_TAKES_PER_CALLBACK - budget[0] + 1
        )

    def _on_trajectory(self, msg: MultiDOFJointTrajectory) -> None:
        """Add the trajectory and the ones queued behind it, publish the due points, arm."""
        self._add_trajectory(msg)
        handle, msg_type = self._trajectory_sub.handle, self._trajectory_sub.msg_type
        for _ in range(MAX_TAKES_PER_CALLBACK):
            with handle:
                taken = handle.take_message(msg_type, False)
            if taken is None:
                break
            self._add_trajectory(taken[0])
        self._publish(self._pipeline.compute())
        self._arm_playout()

    def _take(self, part: str, budget: List[int]) -> Optional[Tuple[Any, Dict[str, Any]]]:
        """Take one message of ``part`` from its queue: ``(message, info)`` or None if empty."""
        budget[0] -= 1
        handle, msg_type = self._takers[part]
        with handle:
            taken = handle.take_message(msg_type, False)
        if taken is not None:
            self._oldest_rx_ns = min(self._oldest_rx_ns, taken[1]['received_timestamp'])
        return taken

    def _add_part(self, part: str, msg: Any) -> int:
        header = msg.header
        stamp_ns = stamps.to_ns(header.stamp)
        self._pipeline.add_part(
            part, stamp_ns, header.frame_id, part_values(part, msg), time.monotonic_ns()
        )
        return stamp_ns

    def _add_trajectory(self, msg: MultiDOFJointTrajectory) -> None:
        start_ns = stamps.to_ns(msg.header.stamp)
        now_ns = self._now_ns()
        if start_ns == 0:  # trajectory_msgs convention: a zero stamp means "start now"
            start_ns = now_ns
        cfg = self._pipeline.config
        if cfg.timed_outputs:  # else nothing would publish the timed playout's answers
            self._pipeline.add_trajectory(msg, start_ns, now_ns)
        on = [t for t in self._switched_trajectories if getattr(cfg, f'publish_{t[1]}')]
        if on:  # at once, as one batch: joint_trajectory_controller does the timing
            answer = self._pipeline.compute_trajectory(msg, now_ns)
            if answer is not None:
                for attr, _, names, space in on:
                    getattr(self, attr).publish(
                        messages.joint_trajectory(answer, getattr(cfg.params, names), space)
                    )

    def _drain_parts(self, stamp_ns: int, budget: List[int]) -> int:
        """
        Take from the queues only the parts the setpoint stamped ``stamp_ns`` still lacks.

        rclpy's executor builds a wait set and a task for every message it delivers. The three
        parts of a setpoint arrive together, so taking the other two here, with the
        ``take_message`` call the executor uses, serves a setpoint in one executor pass; an empty
        queue ends the drain (the executor delivers that part when it comes), and a queue that
        held a part of another stamp makes the next round look for that one. Order within a
        topic is kept; across topics it does not matter (parts are joined by stamp). ``budget``:
        messages this callback may still take. Returns how long the last part taken had waited
        in its queue [ns] (0 if none was taken).
        """
        pipeline = self._pipeline
        waited_ns = 0
        while budget[0] > 0:
            missing = pipeline.missing_parts(stamp_ns)
            if not missing:
                break
            took = None
            for part in missing:
                taken = self._take(part, budget)
                if taken is not None:
                    took = self._add_part(part, taken[0])
                    waited_ns = time.time_ns() - taken[1]['received_timestamp']
            if took is None:
                break
            if not pipeline.missing_parts(stamp_ns):
                stamp_ns = took
        return waited_ns

    # timed playout
    # ---------------------------------------------------------------------------------------
    def _start_playout(self) -> None:
        """
        Create the playout timer (stopped) and the callback of backward ROS clock jumps.

        The timer runs on the node's clock (ROS time: it follows /clock under use_sim_time) and is
        armed as a one-shot for the earliest held trajectory point (:meth:`_arm_playout`).
        """
        self._playout_timer = self.create_timer(1.0, self._on_playout_timer, autostart=False)
        self._jump_handle = self.get_clock().create_jump_callback(
            JumpThreshold(
                min_forward=None,
                min_backward=Duration(nanoseconds=-CLOCK_JUMP_BACK_NS),
                on_clock_change=True,
            ),
            post_callback=self._on_clock_jump,
        )

    def _arm_playout(self) -> None:
        """Arm the playout timer for the earliest held trajectory point (stop it when none)."""
        due_ns = self._pipeline.next_due_ns
        timer = self._playout_timer
        if due_ns is None:
            timer.cancel()
            return
        timer.timer_period_ns = max(due_ns - self._now_ns(), MIN_PLAYOUT_WAIT_NS)
        timer.reset()

    def _on_playout_timer(self) -> None:
        """Publish the held trajectory points due now on the node's clock, re-arm for the next."""
        self._pipeline.release(self._now_ns())
        self._publish(self._pipeline.compute())
        self._arm_playout()

    def _on_clock_jump(self, jump: TimeJump) -> None:
        """Start a new stream on a backward jump of the ROS clock (a looping bag, a new run)."""
        self._pipeline.reset()
        self._statistics.record_event('clock_jumps')
        self._log.warning(
            f'ROS clock jumped by {jump.delta.nanoseconds * 1e-9:.3f} s ({jump.clock_change}): '
            'new stream (stamp order, partial setpoints and held trajectory points forgotten)'
        )
        self._arm_playout()

    # diagnostics
    # ---------------------------------------------------------------------------------------
    def _on_diagnostics_timer(self) -> None:
        self.poll_events()
        self._pipeline.expire(time.monotonic_ns())
        self._log_refusals(self._pipeline.take_refusals())
        self._diag_pub.publish(self.diagnostics_message())

    def poll_events(self) -> None:
        """Count the messages the middleware lost; log the QoS and type incompatibilities."""
        for event in self._events.poll():
            if event.kind == events.MESSAGE_LOST:
                text = event.warning()
                self._statistics.record_dropped(DROP_MIDDLEWARE_LOST, event.count, text)
                self._warn(DROP_MIDDLEWARE_LOST, text)
            else:
                self._log.warning(event.warning())

    def diagnostics_message(self) -> DiagnosticArray:
        """
        Return the /diagnostics message of the period since the last one (resets the period).

        The rate divides by the measured period, not the timer's nominal one: a timer can fire
        late.
        """
        now_ns = time.monotonic_ns()
        period_s = max(now_ns - self._last_report_ns, 1) * 1e-9
        self._last_report_ns = now_ns
        cfg = self._pipeline.config
        level, message, values = self._statistics.report(
            period_s, self._pipeline.pending_count, cfg.latency_warn_ns, cfg.backlog_warn
        )
        values = values + [
            ('model backend', cfg.model.backend),
            ('base_frame', cfg.params.base_frame),
            (
                'leg_length_limits [m]',
                f'[{cfg.limits.leg_length_min:g}, {cfg.limits.leg_length_max:g}]',
            ),
            ('max_condition_number', f'{cfg.limits.max_condition_number:g}'),
            (
                'joint_limits base/platform [deg]',
                f'{math.degrees(cfg.limits.base_max_angle):.4g} / '
                f'{math.degrees(cfg.limits.platform_max_angle):.4g}',
            ),
            ('parameter warnings', '; '.join(cfg.params.warnings) or 'none'),
        ]
        name = f'{self.get_fully_qualified_name()}: inverse dynamics feedforward'
        return messages.diagnostic_array(
            self._now_ns(),
            [(name, level, message, cfg.params.base_frame, values)],
        )

    # outputs
    # ---------------------------------------------------------------------------------------
    def _publish(self, out: Outputs) -> None:
        """Publish every row of ``out``; record the latency; log the refusals of the callback."""
        if len(out) or len(out.refused_stamps):  # refused ones: drawn by legs/markers
            cfg = self._pipeline.config
            for attr, name, messages_of in self._switched:
                if getattr(cfg, f'publish_{name}'):
                    publish = getattr(self, attr).publish
                    for msg in messages_of(out):
                        publish(msg)
            if len(out):  # a refused setpoint answers nothing: the stale clock runs on
                self._stale.published(time.monotonic_ns())
            now_ns = self._now_ns()
            record = self._statistics.record_latency
            for stamp_ns in out.stamps.tolist():
                record(now_ns - stamp_ns)
        refusals = self._pipeline.take_refusals()
        if refusals:
            self._log_refusals(refusals)
        for text in self._pipeline.take_notices():  # a new stream: one line each
            self._log.warning(text)

    def _on_stale_timer(self) -> None:
        """Publish zero commands once no setpoint was answered for ``commands.timeout``."""
        if not self._stale.zero_due(time.monotonic_ns()):
            return
        cfg = self._pipeline.config
        zeros = SimpleNamespace(**{f: np.zeros((1, 6)) for f in
                                   ('forces', 'motor_torques', 'motor_currents')})
        for attr, name, messages_of in self._switched:
            if name in _COMMAND_OUTPUTS and getattr(cfg, f'publish_{name}'):
                for msg in messages_of(SimpleNamespace(result=zeros)):
                    getattr(self, attr).publish(msg)
        self._statistics.record_event('zeroed_commands')
        self._log.warning(
            f'no setpoint answered for commands.timeout = {cfg.command_timeout_ns * 1e-9:g} s: '
            'published zero effort commands'
        )

    def _now_ns(self) -> int:
        """Return the node clock's time [ns] (ROS time: simulated under use_sim_time)."""
        return self.get_clock().now().nanoseconds

    def _log_refusals(self, refusals: Sequence[Refusal]) -> None:
        for r in refusals:
            if r.dropped:
                self._warn(r.reason, r.detail)
            else:
                where = f' (stamp {r.stamp_ns} ns)' if r.stamp_ns is not None else ''
                self._warn(r.reason, f'setpoint rejected, {r.reason}: {r.detail}{where}')


def run_feedforward_node(
    node_class: type, args: Optional[Sequence[str]], help_text: Optional[str]
) -> int:
    """Run ``node_class`` (this node or its managed variant) as a process; :func:`run_node`."""
    return run_node(
        lambda: node_class(argv=sys.argv if args is None else args),
        topics.FEEDFORWARD_NODE,
        (StartupError,),
        args,
        help_text=help_text,
    )


def main(args: Optional[Sequence[str]] = None) -> int:
    """Run ``feedforward_node`` (console script): 0 on SIGINT/SIGTERM, 1 on invalid parameters."""
    return run_feedforward_node(FeedforwardNode, args, __doc__)


if __name__ == '__main__':
    sys.exit(main())

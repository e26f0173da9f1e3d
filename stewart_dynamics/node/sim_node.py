"""
``stewart_sim_node``: the MuJoCo plant and its six drives as a ROS 2 node, for closed-loop graphs.

Subscribes ``motors/feedforward`` (``sensor_msgs/JointState``, names ``actuator.joint_names``:
position theta_ref [rad], velocity omega_ref [rad/s], effort tau_ff [N m]); publishes
``motors/joint_states`` (theta, omega, the applied tau), ``legs/joint_states`` (names
``joint_names``: l [m], dl/dt [m/s], the motor torque referred to the leg tau / r [N], not the
leg force Gamma) and ``platform/pose`` (the true pose of R_p in R_b,
``geometry_msgs/PoseStamped``), frame id ``base_frame``. The plant and the drives are
:class:`~stewart_dynamics.simulation.loop.DriveLoop`, the same code as ``stewart-dynamics
simulate``.

The node's ROS parameters:

* ``plant_file`` (string): the machine, a parameter file of the feedforward node (default: the
  package's ``config/stewart_platform.yaml``).
* ``kp`` [N m/rad], ``kd`` [N m s/rad] at the motor; negative (the default): the plant's
  ``default_gains`` (20 Hz, critically damped). ``feedforward`` (bool, true): false drops tau_ff.
* ``initial_position`` [m] (3) and ``initial_orientation`` (x, y, z, w) (4): the start pose, at
  rest (default: the paper trajectory's start, ``(0, 0, 0.78)`` and Bryan angles (15, 10, 5) deg).
* ``start`` (string): ``first_command`` (default) - in lock-step, the plant is put in the state
  of the first command: the pose from the forward kinematics of its leg lengths (from the start
  pose as the guess), the twist from its rates, as ``simulate`` starts at the first setpoint, so
  no start-up transient; ``pose`` - it stays at the start pose, at rest. In wall mode the plant
  always starts at the start pose (it runs before any command).
* ``clock`` (string): ``wall`` - a wall timer at ``rate_hz`` steps the plant by ``1 / rate_hz``
  each tick (real time) and the messages carry the node's clock; ``feedforward`` - each
  ``motors/feedforward`` message steps the plant from the previous message's stamp to its own
  and the outputs carry that stamp (lock-step: the same sequence as ``simulate``, independent of
  the machine's speed).
* ``queue_depth`` (integer, 1000): the KEEP_LAST depth of the subscription and the publishers
  [messages]; in lock-step a message lost to a full queue would make the plant step across the
  gap under the held torque, so the queue holds a second of commands at 1 kHz.
* ``publish_clock`` (bool, false): publish ``/clock`` (rosgraph_msgs/Clock) with the plant's time
  (wall: start + k / rate_hz; lock-step: the stamps), so a graph with ``use_sim_time`` follows the
  plant.
"""

from __future__ import annotations

import math
import sys
from typing import Any, Optional, Sequence

from geometry_msgs.msg import PoseStamped
import numpy as np
from rclpy import logging as rclpy_logging
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from stewart_dynamics.errors import ToolError
from stewart_dynamics.feedforward import stamps, topics
from stewart_dynamics.node.messages import ns_to_stamp
from stewart_dynamics.node.runner import run_node

__all__ = ['SIM_NODE_NAME', 'StewartSimNode', 'main']

SIM_NODE_NAME = 'stewart_sim'

#: The first command farther than this from the plant's start [m of leg length] is warned about.
FIRST_COMMAND_TOLERANCE_M = 1e-3


def _default_plant_file() -> str:
    from stewart_dynamics.paths import default_params

    return str(default_params())


def _default_orientation() -> list:
    from stewart_dynamics.model.kinematics import bryan_quaternions
    from stewart_dynamics.trajectories.paper import PAPER_ANGLES_DEG

    a = np.radians(np.asarray(PAPER_ANGLES_DEG, dtype=float)).reshape(3, 1)
    return bryan_quaternions(a[0], a[1], a[2])[0].tolist()


def _checked(name: str, value: Any, kind: type, length: Optional[int]) -> Any:
    """Return ``value`` of parameter ``name`` as ``kind`` (numbers as floats); raise ValueError."""
    def number(v: Any) -> bool:
        return isinstance(v, (int, float)) and not isinstance(v, bool)

    if kind is float and number(value):
        return float(value)
    if kind is list and isinstance(value, (list, tuple)) and len(value) == length and all(
        number(v) for v in value
    ):
        return [float(v) for v in value]
    if kind in (str, bool, int) and isinstance(value, kind) and not (
        kind is int and isinstance(value, bool)
    ):
        return value
    want = {float: 'a number', list: f'{length} numbers', str: 'a string', bool: 'true or false',
            int: 'an integer'}[kind]
    raise ValueError(f'parameter {name} must be {want}, got {value!r}')


class StewartSimNode(Node):
    """The plant node (module docstring); raises ValueError for bad parameters at start."""

    def __init__(self, **kwargs: Any):
        super().__init__(SIM_NODE_NAME, **kwargs)
        from stewart_dynamics.feedforward.param_file import load_config
        from stewart_dynamics.simulation.drives import default_gains, ServoGains
        from stewart_dynamics.simulation.loop import DriveLoop
        from stewart_dynamics.trajectories.paper import HOME_POSITION

        p = self._declare_parameters(HOME_POSITION)
        if p['start'] not in ('first_command', 'pose'):
            raise ValueError(f"start must be 'first_command' or 'pose', got {p['start']!r}")
        if p['clock'] not in ('wall', 'feedforward'):
            raise ValueError(f"clock must be 'wall' or 'feedforward', got {p['clock']!r}")
        if not (math.isfinite(p['rate_hz']) and p['rate_hz'] > 0):
            raise ValueError(f"rate_hz must be > 0, got {p['rate_hz']!r}")
        if p['queue_depth'] < 1:
            raise ValueError(f"queue_depth must be an integer >= 1, got {p['queue_depth']!r}")
        self.params = load_config(p['plant_file']).params
        defaults = default_gains(self.params)
        gains = ServoGains(
            kp=defaults.kp if p['kp'] < 0 else p['kp'], kd=defaults.kd if p['kd'] < 0 else p['kd']
        )
        self.loop = DriveLoop(
            self.params, gains, p['initial_position'], p['initial_orientation'],
            feedforward=bool(p['feedforward']),
        )
        self.motor_names = list(self.params.actuator_joint_names)
        self.leg_names = list(self.params.joint_names)
        self.frame_id = self.params.base_frame
        self.lockstep = p['clock'] == 'feedforward'
        self.start_at_first_command = self.lockstep and p['start'] == 'first_command'
        self.period_ns = int(round(1e9 / p['rate_hz']))
        self.last_stamp_ns: Optional[int] = None
        self.ticks = 0
        self.start_ns = self.get_clock().now().nanoseconds
        self.refused = 0
        self.commands = 0
        self.gaps = 0
        self.min_step_ns: Optional[int] = None
        depth = p['queue_depth']
        self.pub_motors = self.create_publisher(JointState, topics.MOTOR_STATES.name, depth)
        self.pub_legs = self.create_publisher(JointState, topics.LEG_STATES.name, depth)
        self.pub_pose = self.create_publisher(PoseStamped, topics.PLATFORM_POSE.name, depth)
        self.pub_clock = (
            self.create_publisher(Clock, '/clock', 10) if p['publish_clock'] else None
        )
        self.create_subscription(JointState, topics.PLANT_COMMAND.name, self._on_command, depth)
        if not self.lockstep:
            from rclpy.clock import Clock as RosClock
            from rclpy.clock import ClockType

            self.timer = self.create_timer(
                1.0 / p['rate_hz'], self._on_tick, clock=RosClock(clock_type=ClockType.STEADY_TIME)
            )
        self.get_logger().info(
            f'plant ready: {p["plant_file"]}, kp {gains.kp} N m/rad, kd {gains.kd} N m s/rad, '
            f'clock {p["clock"]}'
        )

    def _declare_parameters(self, home: Sequence[float]) -> dict:
        """
        Declare the parameters (module docstring); return their values, numbers as floats.

        Integers are accepted where a double is declared (``rate_hz:=500``); a value of the wrong
        type is a ValueError naming the parameter. Overrides that are not this node's (a typo such
        as ``clok``) are named in one warning.
        """
        from rcl_interfaces.msg import ParameterDescriptor
        from rclpy.exceptions import InvalidParameterTypeException

        from stewart_dynamics.node.parameters import unknown_overrides

        table = (
            ('plant_file', _default_plant_file(), str),
            ('kp', -1.0, float),
            ('kd', -1.0, float),
            ('feedforward', True, bool),
            ('initial_position', [float(v) for v in home], list),
            ('initial_orientation', _default_orientation(), list),
            ('clock', 'wall', str),
            ('rate_hz', 1000.0, float),
            ('publish_clock', False, bool),
            ('queue_depth', 1000, int),
            ('start', 'first_command', str),
        )
        values = {}
        for name, default, kind in table:
            numeric = kind in (float, list)
            try:
                value = self.declare_parameter(
                    name, default, ParameterDescriptor(dynamic_typing=numeric)
                ).value
            except InvalidParameterTypeException as exc:
                raise ValueError(f'parameter {name}: {exc}') from None
            values[name] = _checked(name, value, kind, len(default) if kind is list else None)
        unknown = unknown_overrides(getattr(self, '_parameter_overrides', {}),
                                    known=[name for name, _, _ in table])
        if unknown:
            self.get_logger().warning(
                f"ignoring {len(unknown)} parameter(s) that are not this node's (a typo?): "
                f'{", ".join(unknown)}; known: {", ".join(n for n, _, _ in table)}'
            )
        return values

    def _reference(self, msg: JointState) -> Optional[tuple]:
        """Return (theta, omega, tau) in ``actuator.joint_names`` order, or None (logged)."""
        try:
            index = [list(msg.name).index(n) for n in self.motor_names] if msg.name else range(6)
            ref = tuple(np.asarray([f[i] for i in index], dtype=float)
                        for f in (msg.position, msg.velocity, msg.effort))
            if not all(np.isfinite(v).all() for v in ref):
                raise ValueError('not finite')
            return ref
        except (ValueError, IndexError, TypeError) as exc:
            self.refused += 1
            self.get_logger().warning(
                f'motors/feedforward refused ({exc}): six finite positions, velocities and '
                f'efforts named {self.motor_names} are required', throttle_duration_sec=1.0
            )
            return None

    def _first_command(self, theta_ref: np.ndarray) -> None:
        """Warn once if the first command is far (> 1 mm of leg) from the plant's start."""
        plant = self.loop.plant
        gap = float(np.max(np.abs(plant.ratio * (theta_ref - plant.read().motor_positions))))
        if gap > FIRST_COMMAND_TOLERANCE_M:
            self.get_logger().warning(
                f'the first motors/feedforward is {gap * 1e3:.3g} mm of leg length from the '
                "plant's start pose: the drives will pull the platform there (a start-up "
                "transient); start the plant at the trajectory's first pose with "
                'initial_position and initial_orientation'
            )

    def _on_command(self, msg: JointState) -> None:
        ref = self._reference(msg)
        if ref is None:
            return
        stamp = stamps.to_ns(msg.header.stamp)
        if self.lockstep and self.last_stamp_ns is not None and stamp <= self.last_stamp_ns:
            self.refused += 1
            self.get_logger().warning(
                f'motors/feedforward at {stamps.format_ns(stamp)} refused: not later than '
                f'the last ({stamps.format_ns(self.last_stamp_ns)}); a lock-step plant runs '
                'one trajectory: restart it for the next', throttle_duration_sec=1.0
            )
            return
        self.commands += 1
        if self.commands == 1 and self.start_at_first_command:
            try:
                self.loop.start_at(ref[0], ref[1])
            except ValueError as exc:
                raise ValueError(f'the plant cannot start at the first command: {exc}') from None
        elif self.commands == 1:
            self._first_command(ref[0])
        if not self.lockstep:
            self.loop.set_reference(*ref)
            return
        if self.last_stamp_ns is not None:
            self._check_step(stamp - self.last_stamp_ns, stamp)
            self.loop.advance((stamp - self.last_stamp_ns) * 1e-9)
        self.last_stamp_ns = stamp
        self.loop.set_reference(*ref)
        self._cycle(stamp)

    def _check_step(self, step_ns: int, stamp_ns: int) -> None:
        """Count and warn about a lock-step step above 1.5 times the shortest one seen."""
        self.min_step_ns = step_ns if self.min_step_ns is None else min(self.min_step_ns, step_ns)
        if step_ns > 1.5 * self.min_step_ns:
            self.gaps += 1
            self.get_logger().warning(
                f'lock-step gap: {step_ns / 1e6:.3g} ms before {stamps.format_ns(stamp_ns)}, '
                f'the commands come every {self.min_step_ns / 1e6:.3g} ms: commands lost on the '
                'way (a full queue, a slow machine)? The plant crosses the gap under the held '
                'torque', throttle_duration_sec=1.0,
            )

    def destroy_node(self) -> None:
        """Log what the plant did (commands, refusals, lock-step gaps), then destroy the node."""
        # after SIGINT the context is shut down: a logger not tied to the node (its rosout fails)
        rclpy_logging.get_logger(f'{SIM_NODE_NAME}_summary').info(
            f'plant stopped: {self.commands} commands followed, {self.refused} refused, '
            f'{self.gaps} lock-step gaps, {self.loop.steps} plant steps'
        )
        super().destroy_node()

    def _on_tick(self) -> None:
        if self.ticks:
            self.loop.advance(self.period_ns * 1e-9)
        self.ticks += 1
        if self.pub_clock is not None:
            stamp = self.start_ns + (self.ticks - 1) * self.period_ns
        else:
            stamp = self.get_clock().now().nanoseconds
        self._cycle(stamp)

    def _cycle(self, stamp_ns: int) -> None:
        """Control one cycle and publish the measured state at ``stamp_ns``."""
        state, tau = self.loop.control()
        if self.pub_clock is not None:
            self.pub_clock.publish(Clock(clock=ns_to_stamp(stamp_ns)))
        r, l0 = self.loop.plant.ratio, self.loop.plant.zero_length
        header_stamp = ns_to_stamp(stamp_ns)
        m = JointState()
        m.header.stamp, m.header.frame_id = header_stamp, self.frame_id
        m.name = self.motor_names
        m.position = state.motor_positions.tolist()
        m.velocity = state.motor_velocities.tolist()
        m.effort = tau.tolist()
        g = JointState()
        g.header.stamp, g.header.frame_id = header_stamp, self.frame_id
        g.name = self.leg_names
        g.position = (l0 + r * state.motor_positions).tolist()
        g.velocity = (r * state.motor_velocities).tolist()
        g.effort = (tau / r).tolist()
        pose = PoseStamped()
        pose.header.stamp, pose.header.frame_id = header_stamp, self.frame_id
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = state.position.tolist()
        q = pose.pose.orientation
        q.x, q.y, q.z, q.w = state.orientation.tolist()
        self.pub_motors.publish(m)
        self.pub_legs.publish(g)
        self.pub_pose.publish(pose)


def main(args: Optional[Sequence[str]] = None) -> int:
    """
    Run ``stewart_sim_node`` (console script): 0 on SIGINT/SIGTERM, 1 on a fatal error.

    Fatal (logged in one line): bad parameters, and a plant that diverges (too high gains, or a
    lock-step gap the drives cannot bridge).
    """
    return run_node(
        StewartSimNode, SIM_NODE_NAME, (ValueError, ToolError, FloatingPointError), args,
        help_text=__doc__,
    )


if __name__ == '__main__':
    sys.exit(main())

"""
``stewart_sim_node``: the MuJoCo plant and its six drives as a ROS 2 node, for closed-loop graphs.

Subscribes ``motors/feedforward`` (``sensor_msgs/JointState``, names ``actuator.joint_names``:
position theta_ref [rad], velocity omega_ref [rad/s], effort tau_ff [N m]); publishes
``motors/joint_states`` (theta, omega, the applied tau, with the plant's mounting
``actuator.motor_signs`` s_m and ``actuator.zero_offsets``), ``legs/joint_states`` (names
``joint_names``: l [m], dl/dt [m/s], the motor torque referred to the leg s_m tau / r [N], not the
leg force Gamma) and ``platform/pose`` (the true pose of R_p in R_b,
``geometry_msgs/PoseStamped``), frame id ``base_frame``. The plant and the drives are
:class:`~stewart_dynamics.simulation.loop.DriveLoop`, the same code as ``stewart-dynamics
simulate``.

The node's ROS parameters (the plant file, the model the drives are tuned on, the gains, the
start pose, the clock mode, the queue depth, /clock): the table
:data:`~stewart_dynamics.simulation.plant_config.PLANT_NODE_PARAMETER_SPECS`, declared with the
feedforward node's descriptors and validated as one batch
(:class:`~stewart_dynamics.simulation.plant_config.PlantNodeConfig`); ``--help`` lists them. The
drives' default gains are those of ``stewart-dynamics simulate``: the default gains of the model.
"""

from __future__ import annotations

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
from stewart_dynamics.feedforward.config import unknown_overrides
from stewart_dynamics.node.messages import ns_to_stamp
from stewart_dynamics.node.parameters import declare_parameters
from stewart_dynamics.node.runner import run_node
from stewart_dynamics.simulation.plant_config import (
    PLANT_NODE_PARAMETER_SPECS,
    plant_parameter_help,
    PLANT_PARAMETERS_BY_NAME,
    PlantNodeConfig,
)

__all__ = ['StewartSimNode', 'main']

#: The first command farther than this from the plant's start [m of leg length] is warned about.
FIRST_COMMAND_TOLERANCE_M = 1e-3


class StewartSimNode(Node):
    """The plant node (module docstring); raises ValueError for bad parameters at start."""

    def __init__(self, **kwargs: Any):
        super().__init__(topics.PLANT_NODE, **kwargs)
        from stewart_dynamics.simulation.loop import DriveLoop

        config = self._configure()
        p = config.values
        self.params = config.params
        gains = config.gains
        self.loop = DriveLoop(
            self.params, gains, p['initial_position'], p['initial_orientation'],
            feedforward=p['feedforward'],
        )
        self.motor_names = list(self.params.actuator_joint_names)
        self.leg_names = list(self.params.joint_names)
        self.frame_id = self.params.base_frame
        self.lockstep = config.lockstep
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
            self.create_publisher(Clock, topics.CLOCK.name, 10) if p['publish_clock'] else None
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

    def _configure(self) -> PlantNodeConfig:
        """
        Declare the parameter table, validate it as one batch; raise ParameterError if invalid.

        Integers are accepted where a double is declared (``rate_hz:=500``). Overrides that are
        not this node's (a typo such as ``clok``) are named in one warning.
        """
        values = declare_parameters(self, PLANT_NODE_PARAMETER_SPECS)
        unknown = unknown_overrides(getattr(self, '_parameter_overrides', {}),
                                    known=PLANT_PARAMETERS_BY_NAME)
        if unknown:
            self.get_logger().warning(
                f"ignoring {len(unknown)} parameter(s) that are not this node's (a typo?): "
                f'{", ".join(unknown)}; known: {", ".join(PLANT_PARAMETERS_BY_NAME)}'
            )
        return PlantNodeConfig.from_values(values)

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
        rclpy_logging.get_logger(f'{topics.PLANT_NODE}_summary').info(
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
        lengths, rates, forces = self.loop.plant.leg_motion(
            state.motor_positions, state.motor_velocities, tau
        )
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
        g.position = lengths.tolist()
        g.velocity = rates.tolist()
        g.effort = forces.tolist()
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
        StewartSimNode, topics.PLANT_NODE, (ValueError, ToolError, FloatingPointError), args,
        help_text=f'{__doc__.strip()}\n\nParameters:\n\n{plant_parameter_help()}',
    )


if __name__ == '__main__':
    sys.exit(main())

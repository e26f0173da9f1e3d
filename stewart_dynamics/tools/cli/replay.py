"""``stewart-dynamics replay``: a setpoint bag offline through the node's pipeline (no DDS)."""

from __future__ import annotations

import argparse
from pathlib import Path

from stewart_dynamics.tools.cli.common import add_params_option

__all__ = ['add_parser', 'run']


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``replay`` verb to the subcommands ``sub``."""
    r = sub.add_parser(
        'replay',
        help="offline: run the node's pipeline on a setpoint bag and write its outputs",
        description='Feed the input messages of a bag (the three setpoint topics and/or '
        "/platform/trajectory_setpoint), in log-time order, to the node's pipeline (stamp "
        'order, synchronisation with the log time as receive time, input checks, the core, '
        'output checks), write /legs/feedforward and /legs/effort_command, print the counts by '
        'reason (the /diagnostics keys) and the actuator sizing summary: per leg, and per motor '
        '(peak and RMS torque, peak speed, peak current, peak shaft power, the smallest margins '
        'to the joint limits). No DDS.',
    )
    r.add_argument('input', help='setpoint bag (rosbag2 directory or .mcap)')
    add_params_option(r)
    r.add_argument('--output', '-o', required=True, help='output bag (directory, or .mcap file)')
    r.add_argument(
        '--motor-feedforward',
        action='store_true',
        help='also write /motors/feedforward (JointState: motor angle [rad], speed [rad/s], '
        'torque [N m], names actuator.joint_names)',
    )
    r.add_argument(
        '--json',
        action='store_true',
        help='print the counts and the sizing report as one JSON object on stdout (SI units, '
        'angles in rad), for scripts, instead of the text summary',
    )
    r.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Replay, print the summary; bad setpoints inside the bag are counted (exit 0)."""
    import json

    from stewart_dynamics.tools.params import load_config
    from stewart_dynamics.tools.replay import replay_bag
    from stewart_dynamics.tools.sizing import motor_sizing_report, motor_sizing_table, sizing_json

    config = load_config(Path(args.params))
    summary = replay_bag(
        Path(args.input), config, Path(args.output), motor_feedforward=args.motor_feedforward
    )
    motors = motor_sizing_report(
        summary.motor_velocities,
        summary.motor_torques,
        summary.motor_currents,
        summary.base_joint_angles,
        summary.platform_joint_angles,
        config.limits,
        config.params.actuator_joint_names,
    )
    if args.json:
        doc = {
            'setpoints': summary.setpoints,
            'messages': summary.messages,
            'published': summary.published,
            'counts': summary.reasons(),
            'output': str(summary.output),
            'sizing': sizing_json(summary.sizing(), motors, config.limits),
        }
        print(json.dumps(doc, indent=2))
        return 0
    print(summary.text())
    print('\n'.join(motor_sizing_table(motors)))
    print(f'replay: wrote {summary.output}')
    return 0

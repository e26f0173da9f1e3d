"""``stewart-dynamics replay``: a setpoint bag offline through the node's pipeline (no DDS)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys

from stewart_dynamics.cli.common import add_namespace_option, add_params_option, PROG

__all__ = ['add_parser', 'run']


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``replay`` verb to the subcommands ``sub``."""
    r = sub.add_parser(
        'replay',
        help="offline: run the node's pipeline on a setpoint bag and write its outputs",
        description='Feed the input messages of a bag (the three setpoint topics and/or '
        "NS/platform/trajectory_setpoint), in log-time order, to the node's pipeline (stamp "
        'order, synchronisation with the log time as receive time, input checks, the core, '
        'output checks), write NS/legs/feedforward and NS/legs/effort_command as they come, '
        'print the counts by reason (the /diagnostics keys), the actuator sizing summary (per '
        'leg, and per motor: peak and RMS torque, peak speed, peak current, peak shaft power, '
        'the smallest margins to the joint limits) and the throughput. No DDS. Any bag shape: '
        'a rosbag2 directory (mcap or sqlite3, split, compressed), a bare .mcap or .db3, an '
        'unfinished .mcap (what it holds, with a warning). '
        'An output that is the input, inside it or containing it is refused.',
    )
    r.add_argument('input', help='setpoint bag (rosbag2 directory, .mcap or .db3)')
    add_params_option(r)
    r.add_argument('--output', '-o', required=True, help='output bag (directory, or .mcap file)')
    add_namespace_option(
        r,
        'read NS/platform/... and write NS/legs/... (other topics are ignored; default: the '
        'root namespace)',
    )
    r.add_argument(
        '--motor-feedforward',
        action='store_true',
        help='also write NS/motors/feedforward (JointState: motor angle [rad], speed [rad/s], '
        'torque [N m], names actuator.joint_names)',
    )
    r.add_argument(
        '--robot-state',
        action='store_true',
        help='also write NS/setpoint/joint_states (every URDF joint), NS/legs/markers and the '
        'URDF on NS/robot_description (std_msgs/String), to watch the bag in Foxglove or RViz '
        '(docs/visualization.md); outputs.setpoint_joint_states and outputs.markers of --params '
        'turn on the first two as well',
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
    from stewart_dynamics.feedforward.param_file import load_config
    from stewart_dynamics.offline.replay import replay_bag
    from stewart_dynamics.offline.sizing import motor_sizing_table, sizing_json

    config = load_config(Path(args.params))
    summary = replay_bag(
        Path(args.input),
        config,
        Path(args.output),
        namespace=args.namespace,
        keep_outputs=False,
        motor_feedforward=args.motor_feedforward,
        robot_state=args.robot_state,
    )
    for warning in summary.warnings:
        print(f'{PROG} replay: warning: {warning}', file=sys.stderr)
    motors = summary.motor_sizing(config.limits, config.params.actuator_joint_names)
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
    print(summary.throughput())
    return 0

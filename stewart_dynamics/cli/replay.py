"""
``stewart-dynamics replay``: setpoint bags offline through the node's pipeline (no DDS).

One bag (``replay IN --output OUT``) as always; many (``replay BAG... --output-dir DIR`` or
``--sizing-only``, paths or glob patterns) through
:func:`~stewart_dynamics.offline.fleet.run_fleet`, one after the other or in parallel
(``--jobs N``, ``--scheduler ADDRESS``), with one merged report.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys

from stewart_dynamics.cli.common import (
    add_fleet_options,
    add_namespace_option,
    add_params_option,
    CliError,
    EXIT_BAD_INPUT,
    EXIT_OK,
    PROG,
)

__all__ = ['add_parser', 'run', 'run_fleet_command']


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
        'An output that is the input, inside it or containing it is refused. Many bags (paths '
        'or glob patterns) go with --output-dir (each output named after its input) or '
        '--sizing-only, one after the other or in parallel (--jobs, --scheduler), with one '
        'merged report: per leg and motor the worst case over all bags, with the bag and stamp '
        'where it happened, and the totals by reason; a bag that fails is reported and the '
        'others go on (exit 2 if any failed). See docs/fleet.md.',
    )
    r.add_argument(
        'input',
        nargs='+',
        help='setpoint bag(s) (rosbag2 directory, .mcap or .db3), or glob patterns',
    )
    add_params_option(r)
    r.add_argument(
        '--output', '-o', help='output bag of one input (directory, or .mcap file)'
    )
    r.add_argument(
        '--output-dir',
        metavar='DIR',
        help='write the outputs of every input into the existing directory DIR, named after it '
        '(DIR/NAME.mcap for NAME.mcap, DIR/NAME for a directory bag NAME or NAME.db3)',
    )
    r.add_argument(
        '--sizing-only',
        action='store_true',
        help='write no output, print the merged report (as the sizing verb)',
    )
    add_fleet_options(r)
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


def _is_fleet(args: argparse.Namespace) -> bool:
    """Return True for the many-bag form: several inputs, a pattern, or a fleet option."""
    from glob import has_magic

    return (
        len(args.input) > 1
        or has_magic(args.input[0])
        or args.output_dir is not None
        or args.sizing_only
        or args.jobs is not None
        or args.scheduler is not None
    )


def run(args: argparse.Namespace) -> int:
    """Replay, print the summary; bad setpoints inside a bag are counted (exit 0)."""
    if _is_fleet(args):
        if args.output is not None:
            raise CliError('--output takes one bag: use --output-dir DIR for several')
        if args.output_dir is None and not args.sizing_only:
            raise CliError('several bags need --output-dir DIR (or --sizing-only)')
        if args.output_dir is not None and args.sizing_only:
            raise CliError('--sizing-only writes no output: drop --output-dir')
        return run_fleet_command(args, args.output_dir, 'replay')
    if args.output is None:
        raise CliError('the output bag is missing: --output OUT (or --output-dir, --sizing-only)')
    return _run_one(args)


def run_fleet_command(args: argparse.Namespace, output_dir, verb: str) -> int:
    """
    Replay the bags of ``args.input`` (paths, patterns), print the merged report.

    Exit 0 when every bag was replayed, 2 (a line per failed bag on stderr) when any failed; the
    others are replayed and written all the same.
    """
    from stewart_dynamics.feedforward.param_file import load_config
    from stewart_dynamics.offline.fleet import expand_inputs, run_fleet

    config = load_config(Path(args.params))
    report = run_fleet(
        expand_inputs(args.input),
        config,
        Path(output_dir) if output_dir is not None else None,
        namespace=args.namespace,
        motor_feedforward=getattr(args, 'motor_feedforward', False),
        jobs=args.jobs,
        scheduler=args.scheduler,
    )
    for b in report.bags:
        for warning in b.summary.warnings if b.summary is not None else []:
            print(f'{PROG} {verb}: warning: {warning}', file=sys.stderr)
    if args.json:
        print(json.dumps(report.json(config), indent=2))
    else:
        print(report.text(config, verb))
        for b in report.bags:
            if b.output is not None:
                print(f'{verb}: wrote {b.output}')
        print(report.throughput(verb))
    for b in report.failed:
        print(f'{PROG} {verb}: error: {b.failure()}', file=sys.stderr)
    return EXIT_BAD_INPUT if report.failed else EXIT_OK


def _run_one(args: argparse.Namespace) -> int:
    """Replay one bag to ``args.output``, print its summary (the single-bag form)."""
    from stewart_dynamics.feedforward.param_file import load_config
    from stewart_dynamics.offline.replay import replay_bag
    from stewart_dynamics.offline.sizing import motor_sizing_table, sizing_json

    config = load_config(Path(args.params))
    summary = replay_bag(
        Path(args.input[0]),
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

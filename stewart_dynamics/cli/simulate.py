"""``stewart-dynamics simulate``: a setpoint bag in closed loop (feedforward, drives, MuJoCo)."""

from __future__ import annotations

import argparse
from pathlib import Path

from stewart_dynamics.cli.common import (
    add_namespace_option,
    add_params_option,
    CliError,
    non_negative,
)

__all__ = ['add_parser', 'run', 'noise_type']


def noise_type(text: str):
    """Read ``--noise encoder=S,speed=S,torque=S,seed=N`` as a ``SensorNoise``."""
    from stewart_dynamics.simulation.simulate import SensorNoise

    try:
        return SensorNoise.from_text(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``simulate`` verb to the subcommands ``sub``."""
    s = sub.add_parser(
        'simulate',
        help='closed loop: the setpoints through the feedforward, six servo drives and a MuJoCo '
        "plant; write a log bag like a robot's",
        description='Compute the feedforward of the setpoints with the MODEL parameters '
        '(--params), run six CSP drives (tau = tau_ff + kp (theta_ref - theta) + kd (omega_ref - '
        'omega), at the motor) on a MuJoCo plant of the PLANT parameters (--plant, default the '
        "same file), starting in the first setpoint's state; write /motors/joint_states, "
        '/legs/joint_states and /platform/pose (ground truth), stamped with the setpoint stamps; '
        'print the RMS and maximum leg-length and platform pose tracking errors. A setpoint the '
        "node's input checks refuse (wrong frame, non-finite, bad quaternion) refuses the whole "
        'bag (exit 2): a closed loop needs every setpoint.',
    )
    s.add_argument('input', help='setpoint bag (rosbag2 directory or .mcap)')
    add_params_option(s)
    s.add_argument(
        '--plant', help='parameter file of the machine (default: the --params file)'
    )
    s.add_argument('--output', '-o', required=True, help='log bag (directory, or .mcap file)')
    s.add_argument(
        '--kp', type=non_negative, help='position gain at the motor [N m/rad] (default: 20 Hz)'
    )
    s.add_argument(
        '--kd', type=non_negative,
        help='velocity gain at the motor [N m s/rad] (default: critically damped)',
    )
    s.add_argument(
        '--no-feedforward', dest='feedforward', action='store_false',
        help='PD alone (tau_ff = 0), same gains',
    )
    s.add_argument(
        '--noise', type=noise_type, default=None,
        help='sensor noise, standard deviations: encoder=RAD,speed=RAD_PER_S,torque=NM,seed=N '
        '(any subset; default: none)',
    )
    add_namespace_option(s)
    s.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Simulate, write the log, print the tracking errors; exit 2 on bad input."""
    from stewart_dynamics.simulation.run import simulate_bag
    from stewart_dynamics.simulation.simulate import SimulationError

    for name in ('params', 'plant'):
        path = getattr(args, name)
        if path is not None and not Path(path).is_file():
            raise CliError(f'parameter file {path}: no such file')
    try:
        result = simulate_bag(
            Path(args.input),
            Path(args.params),
            Path(args.output),
            plant_file=None if args.plant is None else Path(args.plant),
            namespace=args.namespace,
            kp=args.kp,
            kd=args.kd,
            feedforward=args.feedforward,
            noise=args.noise,
        )
    except SimulationError as exc:
        raise CliError(str(exc)) from None
    print(result.summary())
    print(f'simulate: wrote {args.output}')
    return 0

"""
``stewart-dynamics demo``: trajectory -> node -> record -> compare -> plot -> sizing summary.

Then the closed loop, offline and live. Offline: the trajectory through the MuJoCo plant with PD
alone and with PD + feedforward (exact plant and a 30 % heavier payload), the table and
``tracking_error.png``. Live: the trajectory through the feedforward node and the plant node
(:mod:`~stewart_dynamics.live.closed_loop`), PD alone and PD + feedforward, recorded as
a robot's log (``closed_loop_pd``, ``closed_loop_ff``) and drawn in ``closed_loop_live.png``.
"""

from __future__ import annotations

import argparse
from pathlib import Path
import time

from stewart_dynamics.cli.common import (
    add_params_option,
    EXIT_MISMATCH,
    non_negative,
    positive,
    PROG,
)
from stewart_dynamics.cli.play import add_live_options
from stewart_dynamics.paths import default_file

__all__ = ['add_parser', 'run', 'add_run_options']


def add_run_options(parser: argparse.ArgumentParser) -> None:
    """Add what ``demo`` and ``golden`` share: parameters, trajectory, golden bag, live options."""
    add_params_option(parser)
    parser.add_argument(
        '--trajectory',
        default=str(default_file('bags/paper_trajectory')),
        help='setpoint bag; generated if missing (default: %(default)s)',
    )
    parser.add_argument(
        '--golden',
        default=str(default_file('bags/paper_feedforward')),
        help='golden output bag (default: %(default)s)',
    )
    # a busy machine delivers the outputs of a chunked input seconds late; the wait ends as soon
    # as everything arrived, so a long grace costs nothing on a quiet one
    add_live_options(parser, timeout=30.0, grace=30.0)


def add_run_parser(
    sub: argparse._SubParsersAction, name: str, text: str, more: str = ''
) -> argparse.ArgumentParser:
    """Add the verb ``name`` that runs the live node: help ``text``, :func:`add_run_options`."""
    parser = sub.add_parser(
        name,
        help=text,
        description=text + '. Starts the node as a subprocess and stops everything it started, '
        'also on Ctrl-C or error.' + more,
    )
    add_run_options(parser)
    return parser


def run_live_from_args(args: argparse.Namespace, out: Path, workdir: Path):
    """
    Run the live node on ``args.trajectory`` with the options of :func:`add_run_options`.

    Records the feedforward to the bag ``out``, the node's files in ``workdir``; returns the
    :func:`stewart_dynamics.live.runs.run_live` report.
    """
    from stewart_dynamics.live.runs import run_live

    return run_live(
        Path(args.params), Path(args.trajectory), out, workdir, namespace=args.namespace,
        rate_factor=args.rate_factor, timeout=args.timeout, grace=args.grace,
        say=lambda text: print(f'{PROG}: {text}'),
    )


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add the ``demo`` verb to the subcommands ``sub``."""
    text = 'trajectory -> node -> record -> compare with the golden bag -> plot -> sizing summary'
    d = add_run_parser(sub, 'demo', text)
    d.add_argument(
        '--workdir',
        default='demo_output',
        help='where the recording and the figure go (default: %(default)s)',
    )
    d.add_argument(
        '--loop-rate-factor',
        type=positive,
        default=LOOP_RATE_FACTOR,
        help='playback speed of the live closed loop; the lock-step plant makes its result '
        'independent of it, and half speed keeps the three processes of the loop on two cores '
        '(default: %(default)g)',
    )
    d.add_argument(
        '--live-input',
        choices=('chunks', 'three-topics'),
        default='chunks',
        help='input of the live node run: chunks = the setpoints as MultiDOFJointTrajectory '
        f'messages of {CHUNK_POINTS} points (20 messages/s, sustained on a busy 2-core machine), '
        'three-topics = the bag as recorded, 3000 messages/s (drops when a core is taken by '
        'another process; docs/benchmarks.md, "Under load") (default: %(default)s)',
    )
    d.add_argument('--rtol', type=non_negative, default=1e-12)
    d.add_argument('--atol', type=non_negative, default=1e-12)
    d.set_defaults(func=run)


#: Points per trajectory message of the live run's chunked input (50 ms at 1 kHz).
CHUNK_POINTS = 50

#: The least RMS leg-error ratio PD alone / PD + FF the closed-loop part accepts (the measured
#: ratio is in docs/simulation.md).
MIN_FEEDFORWARD_GAIN = 10.0

#: The live closed loop's default playback speed (see ``--loop-rate-factor``).
LOOP_RATE_FACTOR = 0.5

#: The largest |l_live - l_offline| [m] the live loop may show against ``simulate``: the two agree
#: to round-off, a command lost on the way makes it micrometres.
LIVE_OFFLINE_ATOL = 1e-9


def _closed_loop(args: argparse.Namespace, workdir: Path) -> tuple:
    """
    Simulate the trajectory offline with PD alone and PD + FF (exact and 30 % heavier plant).

    Prints the table, writes ``tracking_error.png``; returns (figure path, exact-plant ratio).
    """
    from stewart_dynamics import bags
    from stewart_dynamics.feedforward.param_file import load_config
    from stewart_dynamics.simulation.comparison import write_comparison
    from stewart_dynamics.simulation.run import checked_setpoints

    model = load_config(args.params).params
    setpoints = checked_setpoints(bags.read_setpoints(args.trajectory), model.base_frame)
    figure = workdir / 'tracking_error.png'
    print(f'{PROG}: closed loop offline (MuJoCo plant, default gains), leg tracking error:')
    cmp = write_comparison(setpoints, model, figure, 'paper trajectory')
    return figure, cmp.ratio('exact')


def _live_closed_loop(args: argparse.Namespace, workdir: Path) -> tuple:
    """
    Run the live closed loop, PD alone and PD + FF; draw ``closed_loop_live.png``.

    Returns (figure path, ok): ok when every setpoint reached the plant, the live runs equal the
    offline ``simulate`` within :data:`LIVE_OFFLINE_ATOL` and the feedforward gains at least
    :data:`MIN_FEEDFORWARD_GAIN`.
    """
    from stewart_dynamics.simulation.comparison import leg_error_curve, plot_leg_errors
    from stewart_dynamics.live.closed_loop import run_live_loop

    print(f'{PROG}: closed loop live (stewart_feedforward -> stewart_sim, lock-step, '
          f'played at {args.loop_rate_factor:g}x):')
    runs = [
        run_live_loop(
            args.params, args.trajectory, workdir, feedforward=ff, namespace=args.namespace,
            rate_factor=args.loop_rate_factor, timeout=args.timeout, grace=args.grace,
            say=lambda text: print(f'{PROG}: {text}'),
        )
        for ff in (False, True)
    ]
    curves = [
        leg_error_curve('PD + feedforward' if r.feedforward else 'PD alone', r.log.stamps,
                        r.log.leg_lengths, r.reference_lengths)
        for r in runs
    ]
    figure = plot_leg_errors([('live closed loop: feedforward node + plant node', curves)],
                             workdir / 'closed_loop_live.png')
    ratio = runs[0].errors.leg_rms / runs[1].errors.leg_rms
    ok = ratio >= MIN_FEEDFORWARD_GAIN
    for r in runs:
        print(f'  {r.text()}')
        ok &= r.missing == 0 and r.offline_gap <= LIVE_OFFLINE_ATOL
    print(f'  PD alone / PD + feedforward (leg RMS): {ratio:.0f}x '
          f'({"OK" if ok else "FAILED"}: every setpoint reached the plant, live = offline within '
          f'{LIVE_OFFLINE_ATOL:g} m, at least {MIN_FEEDFORWARD_GAIN:g}x)')
    return figure, ok


def _chunked(trajectory: Path, workdir: Path) -> Path:
    """
    Write the setpoints of ``trajectory`` as MultiDOFJointTrajectory chunks; return the bag.

    :data:`CHUNK_POINTS` points per message, header stamp and log time = its first point's stamp,
    so every point keeps its stamp (header.stamp + time_from_start) and the node answers the same
    setpoints, with the same values, as from the three topics.
    """
    from stewart_dynamics import bags
    from stewart_dynamics.bags.setpoints import write_setpoint_bag
    from stewart_dynamics.live.runs import ensure_trajectory
    from stewart_dynamics.paths import check_output_path

    ensure_trajectory(trajectory)
    out = workdir / 'paper_trajectory_chunks'
    check_output_path(out, [trajectory])
    return write_setpoint_bag(out, bags.read_setpoints(trajectory), 'trajectory', CHUNK_POINTS)


def run(args: argparse.Namespace) -> int:
    """Run the demo; exit 1 if a setpoint got no output or a comparison fails."""
    from stewart_dynamics import bags
    from stewart_dynamics.offline.plot import plot_bags
    from stewart_dynamics.offline.compare import compare_bags, format_compare
    from stewart_dynamics.feedforward.param_file import load_config
    from stewart_dynamics.offline.replay import replay_bag
    from stewart_dynamics.offline.sizing import sizing_report, sizing_table

    t0 = time.monotonic()
    workdir = Path(args.workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    live_out = workdir / 'paper_feedforward_live'
    live_args = args
    if args.live_input == 'chunks':
        live_args = argparse.Namespace(**vars(args))
        live_args.trajectory = str(_chunked(Path(args.trajectory), workdir))
        print(f'{PROG}: live input: the setpoints of {args.trajectory} as trajectory chunks of '
              f'{CHUNK_POINTS} points ({live_args.trajectory}; --live-input three-topics plays '
              'the three topics at 1 kHz)')
    report = run_live_from_args(live_args, live_out, workdir)
    print(report.text())
    status = EXIT_MISMATCH if (report.unanswered or report.lost) else 0
    replay_out = workdir / 'paper_feedforward_replay'
    replay_bag(Path(args.trajectory), Path(args.params), replay_out)
    live_ff = bags.read_feedforward(live_out)
    for name, reference in (('offline replay', replay_out), (str(args.golden), args.golden)):
        if not Path(reference).exists():
            print(f'{PROG}: no golden bag at {reference}; record it with `{PROG} golden`')
            status = EXIT_MISMATCH
            continue
        cmp = compare_bags(live_out, reference, args.rtol, args.atol)
        print(format_compare(cmp, 'live', name, args.rtol, args.atol))
        status |= 0 if cmp.ok else EXIT_MISMATCH
    fig = plot_bags(
        args.trajectory, live_out, load_config(args.params).model, workdir / 'paper_figures.png'
    )
    tracking = _closed_loop(args, workdir)
    status |= 0 if tracking[1] >= MIN_FEEDFORWARD_GAIN else EXIT_MISMATCH
    live_loop = _live_closed_loop(live_args, workdir)  # the same live input
    status |= 0 if live_loop[1] else EXIT_MISMATCH
    print(f'actuator sizing (live node): {len(live_ff)} setpoints')
    print('\n'.join(sizing_table(sizing_report(live_ff.lengths, live_ff.rates, live_ff.forces))))
    print(f'{PROG} demo: {"OK" if status == 0 else "FAILED"} in {time.monotonic() - t0:.1f} s')
    print(
        f'  setpoints      {args.trajectory}\n  live output    {live_out}\n'
        f'  offline replay {replay_out}\n  golden         {args.golden}\n'
        f'  figure         {fig}\n  tracking error {tracking[0]}\n'
        f'  live loop      {live_loop[0]}, logs {workdir / "closed_loop_pd"}, '
        f'{workdir / "closed_loop_ff"}\n'
        f'  node log       {workdir / "node.log"}'
    )
    return status

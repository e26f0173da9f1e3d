"""
The closed loop live: setpoints -> ``stewart_feedforward`` -> ``stewart_sim_node`` -> a recording.

What ``demo`` runs to show the feedforward in a graph, not only offline. :func:`run_live_loop`
starts two nodes as subprocesses in an isolated ROS domain: the feedforward node with
``outputs.motor_feedforward:=true`` (MODEL's parameter file) and the plant node (PLANT's file)
in lock-step (``clock:=feedforward``: each ``motors/feedforward`` message steps the plant from
the previous stamp to its own, so the run does not depend on the machine's speed), started at
rest in the first setpoint's pose. The player publishes the setpoint bag to the feedforward node
at its recorded timing; a :class:`~stewart_dynamics.live.recorder.TopicRecorder` records the
plant's ``motors/joint_states``, ``legs/joint_states`` and ``platform/pose``. Both nodes are
stopped on every path.

The lock-step plant runs the same loop as the offline
:func:`~stewart_dynamics.simulation.simulate.simulate` (started at rest), and the node's
motor feedforward is the offline model's, so the recording equals ``simulate`` to round-off when
no message is lost: :attr:`LiveLoopRun.offline_gap` states by how much. ROS is imported when a
run starts (the tools layer imports the ROS layer only there).
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass
import os
from pathlib import Path
from typing import Any, Callable, Iterator, Optional, Sequence, Union

import numpy as np

from stewart_dynamics.errors import LiveError
from stewart_dynamics.feedforward import topics
from stewart_dynamics.feedforward.setpoints import SetpointBatch
from stewart_dynamics.model.parameters import PlatformParameters
from stewart_dynamics.simulation.simulate import tracking_errors, TrackingErrors

__all__ = [
    'PlantLog',
    'LiveLoopRun',
    'read_plant_log',
    'recording_plant',
    'run_live_loop',
    'node_overrides',
]

PathLike = Union[str, 'os.PathLike[str]']


@dataclass(frozen=True, eq=False)
class PlantLog:
    """
    The plant node's outputs by header stamp, N cycles (batch first, motors / legs 1..6 next).

    ``stamps`` (N,) int64 [ns], increasing; ``motor_positions`` theta [rad], ``motor_velocities``
    omega [rad/s], ``motor_torques`` the applied tau [N m] (N, 6) in ``actuator.joint_names``
    order; ``leg_lengths`` l [m], ``leg_rates`` dl/dt [m/s], ``leg_forces`` tau / r [N] (the
    motor torque referred to the leg, not the leg force Gamma) (N, 6) in ``joint_names`` order;
    ``position`` (N, 3) [m] and ``orientation`` (N, 4) (x, y, z, w): the true pose of R_p in R_b.
    """

    stamps: np.ndarray
    motor_positions: np.ndarray
    motor_velocities: np.ndarray
    motor_torques: np.ndarray
    leg_lengths: np.ndarray
    leg_rates: np.ndarray
    leg_forces: np.ndarray
    position: np.ndarray
    orientation: np.ndarray

    def __len__(self) -> int:
        return int(self.stamps.shape[0])


def _joint_states(data: list, names: tuple, what: str) -> tuple:
    """Return (stamps, position, velocity, effort) of the JointState CDR ``data``, ``names``."""
    from stewart_dynamics.bags import cdr

    b = cdr.decode(topics.JOINT_STATE.type, data)
    fields = [f.to_dense(6) for f in (b.position, b.velocity, b.effort)]
    rows = [tuple(row) for row in b.name]
    for k, row in enumerate(rows):
        if sorted(row) != sorted(names):
            raise LiveError(f'{what} message {k}: names {list(row)}, expected {list(names)}')
    if any(row != tuple(names) for row in rows):  # names in another order: message by message
        idx = np.array([[row.index(n) for n in names] for row in rows])
        fields = [np.take_along_axis(f, idx, axis=1) for f in fields]
    return (b.stamp, *fields)


def read_plant_log(
    path: PathLike, params: PlatformParameters, namespace: str = ''
) -> PlantLog:
    """
    Read the plant's three topics of the bag ``path`` (under ``namespace``) as a :class:`PlantLog`.

    The three topics must carry the same header stamps (one message each per cycle; the order of
    the bag does not matter). Raises :class:`~stewart_dynamics.errors.LiveError` otherwise.
    """
    from stewart_dynamics import bags
    from stewart_dynamics.bags import cdr

    names = {t: topics.absolute(t, namespace) for t in topics.PLANT_OUTPUTS}
    data = {n: [] for n in names.values()}
    for m in bags.read_messages(path, list(data)):
        data[m.topic].append(m.data)
    motors = _joint_states(data[names[topics.MOTOR_STATES]], params.actuator_joint_names,
                           names[topics.MOTOR_STATES])
    legs = _joint_states(data[names[topics.LEG_STATES]], params.joint_names,
                         names[topics.LEG_STATES])
    pose = cdr.decode(topics.POSE.type, data[names[topics.PLATFORM_POSE]])
    parts = (motors, legs, (pose.stamp, pose.position, pose.orientation))
    order = [np.argsort(p[0], kind='stable') for p in parts]
    stamp_sets = [p[0][o] for p, o in zip(parts, order)]
    if not all(np.array_equal(stamp_sets[0], s) for s in stamp_sets[1:]):
        counts = [len(s) for s in stamp_sets]
        raise LiveError(f'{path}: the plant topics do not carry the same stamps (counts {counts})')
    (_, th, om, tau), (_, l, dl, f), (_, pos, quat) = (
        tuple(a[o] for a in p) for p, o in zip(parts, order)
    )
    return PlantLog(stamp_sets[0], th, om, tau, l, dl, f, pos, quat)


def node_overrides(
    plant_file: PathLike, setpoints: SetpointBatch, feedforward: bool, gains: Any
) -> list:
    """
    Return the plant node's ``-p`` overrides: file, lock-step, feedforward, gains, start pose.

    The plant starts at rest at the start pose (``start:=pose``: exactly the pose given, so that
    the loop equals ``simulate(..., start_at_rest=True)`` to round-off).

    ``gains``: a :class:`~stewart_dynamics.simulation.drives.ServoGains` with one kp
    [N m/rad] and one kd [N m s/rad] for the six drives. The start pose is the first setpoint's
    position [m] and orientation (x, y, z, w) in R_b. Floats are written with ``repr`` (exact).
    """
    kp, kd = (np.unique(g) for g in (gains.kp_array, gains.kd_array))
    if kp.size != 1 or kd.size != 1:
        raise ValueError('the plant node takes one kp and one kd for the six drives')
    p, q = setpoints.position[0], setpoints.orientation[0]
    return [
        f'plant_file:={Path(plant_file).resolve()}',
        'clock:=feedforward',
        f'feedforward:={"true" if feedforward else "false"}',
        f'kp:={float(kp[0])!r}',
        f'kd:={float(kd[0])!r}',
        'start:=pose',
        f'initial_position:=[{", ".join(repr(float(v)) for v in p)}]',
        f'initial_orientation:=[{", ".join(repr(float(v)) for v in q)}]',
    ]


@dataclass(frozen=True, eq=False)
class LiveLoopRun:
    """
    One live closed-loop run of :func:`run_live_loop`.

    ``feedforward``: PD + feedforward (True) or PD alone; ``play``: the player's report (the
    feedforward node's side); ``recording``: the plant's bag; ``log``: it read back
    (:class:`PlantLog`); ``errors``: the :class:`TrackingErrors` of the recorded legs and pose
    against the setpoints; ``reference_lengths`` (N, 6) [m]: the MODEL's inverse kinematics of
    the setpoints at the log's stamps; ``missing``:
    setpoints without a plant output; ``offline_gap`` [m]: largest ``|l_live - l_offline|`` over
    legs and setpoints against :func:`~stewart_dynamics.simulation.simulate.simulate` of
    the same setpoints started at rest (``nan`` if outputs are missing).
    """

    feedforward: bool
    play: Any
    recording: Path
    log: PlantLog
    errors: TrackingErrors
    reference_lengths: np.ndarray
    missing: int
    offline_gap: float

    def text(self) -> str:
        """Return a line: the control, the figures, the recording."""
        e = self.errors
        label = 'PD + feedforward' if self.feedforward else 'PD alone        '
        return (
            f'{label}: {len(self.log)} plant cycles, leg error RMS {e.leg_rms * 1e6:.3f} um, '
            f'max {e.leg_max * 1e6:.2f} um; missing {self.missing}; live - offline '
            f'{self.offline_gap:.2g} m -> {self.recording}'
        )


def _offline_gap(
    setpoints: SetpointBatch, model: PlatformParameters, plant: PlatformParameters,
    log: PlantLog, feedforward: bool, gains: Any,
) -> float:
    from stewart_dynamics.simulation.simulate import simulate

    if not np.array_equal(log.stamps, setpoints.stamps):
        return float('nan')
    offline = simulate(setpoints, model, plant, kp=gains.kp, kd=gains.kd, feedforward=feedforward,
                       start_at_rest=True)
    return float(np.max(np.abs(log.leg_lengths - offline.leg_lengths)))


def run_live_loop(
    params: PathLike,
    trajectory: PathLike,
    workdir: PathLike,
    *,
    plant: Optional[PathLike] = None,
    kp: Optional[float] = None,
    kd: Optional[float] = None,
    feedforward: bool = True,
    namespace: str = '',
    rate_factor: float = 1.0,
    timeout: float = 30.0,
    grace: float = 5.0,
    say: Callable[[str], None] = print,
) -> LiveLoopRun:
    """
    Run the trajectory bag through the feedforward node and the plant node (module docstring).

    ``params``: MODEL's parameter file (the feedforward node); ``plant``: PLANT's (default the
    same); ``kp`` [N m/rad], ``kd`` [N m s/rad]: the drives' gains at the motor (default: those of
    :func:`~stewart_dynamics.simulation.drives.default_gains` of the MODEL, as ``simulate``
    takes them); ``feedforward=False``: the plant's drives drop tau_ff (PD alone on the node's
    theta_ref, omega_ref); ``namespace``: where both nodes run; ``rate_factor``: the player's speed
    (the lock-step result does not depend on it). The recording is ``workdir/closed_loop_ff``
    (``closed_loop_pd``), the node logs next to it. Raises
    :class:`~stewart_dynamics.errors.LiveError` (with the tail of a node's log) when a node
    does not come up or exits.
    """
    from stewart_dynamics.live.player import play
    from stewart_dynamics import bags
    from stewart_dynamics.live.processes import (
        enter_isolated_environment,
        NodeProcess,
        SIM_NODE_MODULE,
    )
    from stewart_dynamics.feedforward.param_file import load_config
    from stewart_dynamics.simulation.drives import resolve_gains
    from stewart_dynamics.simulation.run import checked_setpoints

    workdir = Path(workdir)
    plant = Path(plant if plant is not None else params)
    model_params = load_config(params).params
    plant_params = load_config(plant).params
    setpoints = checked_setpoints(bags.read_setpoints(trajectory), model_params.base_frame)
    gains = resolve_gains(model_params, kp, kd)
    tag = 'ff' if feedforward else 'pd'
    recording = workdir / f'closed_loop_{tag}'
    # Every queue on the way holds the whole run: the lock-step plant may lag the stream by
    # seconds on a busy machine, and a KEEP_LAST queue that overflows loses commands.
    depth = max(1000, len(setpoints) + 100)
    env = enter_isolated_environment()
    nodes = []
    try:
        nodes.append(NodeProcess(
            Path(params), workdir / f'node_closed_loop_{tag}.log', env, namespace,
            overrides=['outputs.motor_feedforward:=true', f'qos.setpoint_depth:={depth}'],
        ))
        nodes.append(NodeProcess(
            None, workdir / f'sim_node_{tag}.log', env, namespace, module=SIM_NODE_MODULE,
            overrides=node_overrides(plant, setpoints, feedforward, gains)
            + [f'queue_depth:={depth}'],
        ))
        say(f'closed loop ({"PD + feedforward" if feedforward else "PD alone"}): started '
            f'stewart_feedforward (pid {nodes[0].pid}) and stewart_sim (pid {nodes[1].pid}), '
            f'ROS_DOMAIN_ID={env["ROS_DOMAIN_ID"]}')
        with recording_plant(recording, namespace, timeout, nodes, depth) as rec:
            report = play(
                Path(trajectory), workdir / f'closed_loop_{tag}_feedforward',
                rate_factor=rate_factor, discovery_timeout=timeout, grace=grace,
                namespace=namespace, node_process=nodes[0].proc,
            )
            rec.wait_for_count(report.received, grace)
    except LiveError as exc:
        raise LiveError(f'{exc}; logs: {" || ".join(n.log_tail() for n in nodes)}') from None
    finally:
        for n in nodes:
            n.stop()
    log = read_plant_log(recording, plant_params, namespace)
    reference = _reference_lengths(setpoints, model_params)
    index = np.searchsorted(setpoints.stamps, log.stamps)
    errors = tracking_errors(
        log.leg_lengths, reference[index], log.position, setpoints.position[index],
        log.orientation, setpoints.orientation[index],
    )
    missing = len(setpoints) - len(np.intersect1d(log.stamps, setpoints.stamps))
    gap = _offline_gap(setpoints, model_params, plant_params, log, feedforward, gains)
    return LiveLoopRun(
        feedforward, report, recording, log, errors, reference[index], missing, gap
    )


def _reference_lengths(setpoints: SetpointBatch, model: PlatformParameters) -> np.ndarray:
    from stewart_dynamics.model.model import PlatformModel

    return PlatformModel(model).inverse_dynamics(*setpoints.model_inputs()).lengths


@contextlib.contextmanager
def recording_plant(
    output: PathLike,
    namespace: str = '',
    timeout: float = 30.0,
    processes: Sequence[Any] = (),
    depth: int = 1000,
) -> Iterator[Any]:
    """
    Record the plant node's three topics (in ``namespace``) to the bag ``output`` during the body.

    Waits at most ``timeout`` [s] for the plant node (its three publishers and its subscription
    to ``motors/feedforward``) first; ``processes`` (NodeProcess) are watched meanwhile;
    ``depth``: the recorder's KEEP_LAST depth [messages]. Yields
    the :class:`~stewart_dynamics.live.recorder.TopicRecorder`; the bag is kept when the body
    ends normally, removed otherwise. Raises :class:`~stewart_dynamics.errors.LiveError`
    when no plant node comes up.
    """
    from stewart_dynamics.live.recorder import TopicRecorder

    with TopicRecorder(output, topics.PLANT_OUTPUTS, namespace, depth=depth) as rec:
        _wait_for_plant(rec, processes, timeout, namespace)
        yield rec


def _wait_for_plant(rec: Any, nodes: Sequence[Any], timeout: float, namespace: str) -> None:
    """Wait until the plant node publishes its three topics and listens to the feedforward."""
    import time

    deadline = time.monotonic() + timeout
    command = topics.absolute(topics.PLANT_COMMAND, topics.normalize_namespace(namespace))
    node = rec.background.node
    while not (min(rec.publishers().values()) >= 1 and node.count_subscribers(command) >= 1):
        for n in nodes:
            if n.proc.poll() is not None:
                raise LiveError(f'{n.command[2]} exited with status {n.proc.returncode}')
        if time.monotonic() > deadline:
            raise LiveError(
                f'no plant node (stewart_sim_node) publishes {", ".join(rec.names)} and listens '
                f'to {command} within {timeout:g} s (ROS_DOMAIN_ID='
                f'{os.environ.get("ROS_DOMAIN_ID", "0")}); start it first'
            )
        time.sleep(0.05)

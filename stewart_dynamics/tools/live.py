"""
Live runs for ``demo`` and ``golden``: start the node, play a bag through it, stop it (always).

The player (:mod:`stewart_dynamics.ros.player`, rclpy) is imported when a run starts, not with
this module. The run uses an isolated environment
(:func:`~stewart_dynamics.tools.node_process.isolated_environment`: the caller's ROS domain or a
random one, localhost discovery), also set in ``os.environ`` for the in-process player.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Iterable, Optional

from stewart_dynamics.feedforward import topics
from stewart_dynamics.tools import bags
from stewart_dynamics.tools.errors import LiveError
from stewart_dynamics.tools.node_process import enter_isolated_environment, NodeProcess
from stewart_dynamics.tools.trajectory import paper_trajectory

__all__ = [
    'ensure_trajectory',
    'run_live',
    'replace_golden',
    'write_setpoint_bag',
    'write_setpoint_blocks',
]

#: Where a run tells what it does (``print`` in the CLI).
Say = Callable[[str], None]


def write_setpoint_bag(
    output: Path, batch: Any, message: str = 'three-topics', points_per_message: int = 100
) -> Path:
    """
    Write a setpoint batch as a bag: the three setpoint topics, or trajectory messages.

    ``message``: ``three-topics`` (PoseStamped, TwistStamped, AccelStamped per setpoint) or
    ``trajectory`` (MultiDOFJointTrajectory of ``points_per_message`` points).
    """
    return write_setpoint_blocks(output, [batch], message, points_per_message)


def write_setpoint_blocks(
    output: Path,
    blocks: Iterable[Any],
    message: str = 'three-topics',
    points_per_message: int = 100,
    namespace: str = '',
) -> Path:
    """
    Write consecutive setpoint batches as one bag, block by block (atomic, bounded memory).

    The messages are those of :func:`write_setpoint_bag`, encoded with the vectorised codec: per
    setpoint a PoseStamped, TwistStamped and AccelStamped with its stamp (log time = stamp), or
    MultiDOFJointTrajectory messages of ``points_per_message`` points (header stamp = the first
    point's stamp = log time, ``time_from_start`` the offset of each point, one DOF ``platform``);
    a message never spans two blocks unless blocks are multiples of ``points_per_message``
    (:func:`~stewart_dynamics.tools.trajectory.paper_trajectory_blocks` with such a block).
    """
    from stewart_dynamics.tools import cdr

    table = (topics.TRAJECTORY,) if message == 'trajectory' else topics.SETPOINT_PARTS
    names = [topics.absolute(t, namespace) for t in table]
    with bags.BagWriter(output, bags.topic_map(table, namespace)) as w:
        for b in blocks:
            if message != 'trajectory':
                st, f = b.stamps, b.frame_id
                w.write_rows(
                    st,
                    [
                        (names[0], cdr.encode_pose_stamped(st, f, b.position, b.orientation)),
                        (names[1], cdr.encode_twist_stamped(
                            st, f, b.linear_velocity, b.angular_velocity)),
                        (names[2], cdr.encode_accel_stamped(
                            st, f, b.linear_acceleration, b.angular_acceleration)),
                    ],
                )  # fmt: skip
                continue
            p = points_per_message
            full = len(b) // p * p
            for lo, hi, k in ((0, full, p), (full, len(b), len(b) - full)):
                if hi <= lo:
                    continue
                st = b.stamps[lo:hi].reshape(-1, k)
                v = b.values[lo:hi].reshape(-1, k, 19)
                data = cdr.encode_multidof_joint_trajectory(
                    st[:, 0], b.frame_id, ['platform'], st - st[:, :1],
                    v[:, :, 0:7], v[:, :, 7:13], v[:, :, 13:19],
                )  # fmt: skip
                w.write_batch(names[0], st[:, 0], data)
    return w.path


def ensure_trajectory(path: Path) -> Optional[int]:
    """Write the default paper trajectory to ``path`` if nothing is there; return its size."""
    if Path(path).exists():
        return None
    batch = paper_trajectory()
    write_setpoint_bag(Path(path), batch)
    return len(batch)


def run_live(
    params: Path,
    trajectory: Path,
    output: Path,
    workdir: Path,
    *,
    namespace: str = '',
    rate_factor: float = 1.0,
    timeout: float = 30.0,
    grace: float = 5.0,
    say: Say = print,
) -> Any:
    """
    Start the node (log ``workdir/node.log``), play ``trajectory`` to it, stop it; report.

    The trajectory bag is generated first if missing. The node is stopped on every path (error,
    Ctrl-C); a failure raises :class:`LiveError` with the tail of the node's log.
    """
    from stewart_dynamics.ros.player import play

    generated = ensure_trajectory(Path(trajectory))
    if generated is not None:
        say(f'generated {trajectory} ({generated} setpoints)')
    env = enter_isolated_environment()
    log = Path(workdir) / 'node.log'
    node = NodeProcess(Path(params), log, env, namespace=namespace)
    where = f', namespace {node.namespace}' if node.namespace else ''
    say(
        f'started stewart_feedforward (pid {node.pid}, ROS_DOMAIN_ID={env["ROS_DOMAIN_ID"]}'
        f'{where}, log {log})'
    )
    try:
        return play(
            Path(trajectory),
            Path(output),
            rate_factor=rate_factor,
            discovery_timeout=timeout,
            grace=grace,
            namespace=node.namespace,
            node_process=node.proc,
        )
    except LiveError as exc:
        raise LiveError(f'{exc}; node log: {node.log_tail()}') from None
    finally:
        code = node.stop()
        say(f'stopped stewart_feedforward (exit status {code})')


def replace_golden(recording: Path, golden: Path) -> Path:
    """
    Rewrite the recording ``recording`` as the golden bag ``golden`` (atomic replacement).

    Re-written, not copied, so that the golden bag's storage file gets its own name.
    """
    with bags.BagWriter(golden, bags.topic_map(topics.OUTPUTS)) as w:
        for m in bags.read_messages(recording):
            w.write_raw(m.topic, m.log_time, m.data)
    return w.path

"""
Live runs for ``demo`` and ``golden``: start the node, play a bag through it, stop it (always).

The player (:mod:`stewart_dynamics.live.player`, rclpy) is imported when a run starts, not with
this module. The run uses an isolated environment
(:func:`~stewart_dynamics.live.processes.isolated_environment`: the caller's ROS domain or a
random one, localhost discovery), also set in ``os.environ`` for the in-process player.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Optional

from stewart_dynamics import bags
from stewart_dynamics.bags.setpoints import write_setpoint_bag
from stewart_dynamics.errors import LiveError
from stewart_dynamics.feedforward import topics
from stewart_dynamics.live.processes import enter_isolated_environment, NodeProcess
from stewart_dynamics.trajectories.paper import paper_trajectory

__all__ = [
    'ensure_trajectory',
    'run_live',
    'replace_golden',
]

#: Where a run tells what it does (``print`` in the CLI).
Say = Callable[[str], None]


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
    from stewart_dynamics.live.player import play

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

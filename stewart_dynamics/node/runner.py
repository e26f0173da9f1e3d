"""
The one way the package's nodes run: as processes (:func:`run_node`) or inside a tool's process.

On Jazzy ``with rclpy.init():`` is unreliable, so the nodes' console scripts share this
try/except/finally: the node is built by ``make_node`` (after ``rclpy.init``), spun by a
SingleThreadedExecutor, destroyed, and rclpy shut down, whatever happened.
:class:`BackgroundNode` is the same for a tool (the player, the recorder): a node in its own
context, spun by a SingleThreadedExecutor in a daemon thread, closed in bounded steps.
"""

from __future__ import annotations

import sys
import threading
from typing import Any, Callable, Optional, Sequence, Tuple, Type

import rclpy
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.utilities import remove_ros_args

__all__ = ['run_node', 'BackgroundNode']


def run_node(
    make_node: Callable[[], Any],
    logger_name: str,
    fatal: Tuple[Type[BaseException], ...],
    args: Optional[Sequence[str]] = None,
    help_text: Optional[str] = None,
) -> int:
    """
    Run a node until SIGINT/SIGTERM; return 0, or 1 when building or spinning raised ``fatal``.

    An exception of ``fatal`` (invalid parameters, a bad file) is logged at FATAL under
    ``logger_name`` in one line. ``-h`` or ``--help`` before ``--ros-args`` prints ``help_text``
    (and how to pass ROS arguments) and returns 0 without starting anything.
    """
    argv = list(sys.argv if args is None else args)
    if help_text is not None and {'-h', '--help'} & set(remove_ros_args(argv)[1:]):
        print(f'{help_text.strip()}\n\nROS arguments: --ros-args -p NAME:=VALUE '
              '[--params-file FILE] [-r FROM:=TO] [-r __ns:=/NAMESPACE]')
        return 0
    rclpy.init(args=args)
    node: Any = None
    code = 0
    try:
        node = make_node()
        rclpy.spin(node)
    except fatal as exc:
        rclpy.logging.get_logger(logger_name).fatal(str(exc))
        code = 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        # rclpy's SIGINT/SIGTERM handler shuts the context down from the signal; if that lands
        # while the executor builds its wait set, rcl raises RCLError (a RuntimeError) instead of
        # ExternalShutdownException. That is a shutdown, not a failure; anything else is raised.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


class BackgroundNode:
    """
    A node ``name`` in ``namespace`` in a context of its own, spun in a daemon thread.

    Build its publishers and subscriptions on :attr:`node` first, then :meth:`start`; always
    :meth:`close` (also when building failed: it closes what exists).
    """

    def __init__(self, name: str, namespace: str = ''):
        self.context = Context()
        rclpy.init(context=self.context)
        self.executor: Optional[SingleThreadedExecutor] = None
        self.spinner: Optional[threading.Thread] = None
        try:
            self.node = rclpy.create_node(name, namespace=namespace or None,
                                          context=self.context)
        except BaseException:
            rclpy.try_shutdown(context=self.context)
            raise

    def start(self) -> None:
        """Start spinning the node in a daemon thread."""
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.spinner = threading.Thread(target=self.executor.spin, daemon=True)
        self.spinner.start()

    def close(self) -> None:
        """Stop spinning, destroy the node, shut the context down (each step bounded)."""
        try:
            if self.executor is not None:
                self.executor.shutdown(timeout_sec=2.0)
            self.node.destroy_node()
        finally:
            rclpy.try_shutdown(context=self.context)
            if self.spinner is not None:
                self.spinner.join(timeout=2.0)

"""
The one way the package's nodes run as processes: init, spin, a clean exit on SIGINT/SIGTERM.

On Jazzy ``with rclpy.init():`` is unreliable, so the nodes' console scripts share this
try/except/finally: the node is built by ``make_node`` (after ``rclpy.init``), spun by a
SingleThreadedExecutor, destroyed, and rclpy shut down, whatever happened.
"""

from __future__ import annotations

from typing import Any, Callable, Optional, Sequence, Tuple, Type

import rclpy
from rclpy.executors import ExternalShutdownException

__all__ = ['run_node']


def run_node(
    make_node: Callable[[], Any],
    logger_name: str,
    fatal: Tuple[Type[BaseException], ...],
    args: Optional[Sequence[str]] = None,
) -> int:
    """
    Run a node until SIGINT/SIGTERM; return 0, or 1 when building or spinning raised ``fatal``.

    An exception of ``fatal`` (invalid parameters, a bad file) is logged at FATAL under
    ``logger_name`` in one line.
    """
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
